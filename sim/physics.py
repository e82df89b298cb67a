"""The droplet's motion through a level and the milestones it passes, on fixed substeps.

`Body` owns the physical state (centre, velocity, contact radius) of the moving droplet as a
sphere in the level's boxes (see `sim.physics_kernel` for the model) and turns the per-substep
contacts into events: `on_ramp`, `on_slide`, `airborne`, `landed`, `reached_floor`, `stopped`,
`hit` (touching a wall-like face: a border or the side of a terrace). It knows nothing of
metaballs; `sim.world.World` couples it with the droplet shapes and handles merging.

Units: metres, seconds, device time in integer microseconds.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from sim.physics_kernel import STATE_SIZE, _contact_pass, run_substeps

DRAG = 1.0  # 1/s: viscous loss of a rolling droplet; terminal speed g*(sin a - mu cos a)/DRAG
DEBOUNCE_STEPS = 5  # a change of supporting surface counts once it holds this many substeps
STOP_SPEED = 0.02  # m/s: below this (supported, for STOP_HOLD_STEPS) the droplet has stopped
MOVE_SPEED = 0.1  # m/s: above this it is moving again (hysteresis for `stopped`)
STOP_HOLD_STEPS = 20
WALL_RELEASE_STEPS = 20  # substeps without wall contact before a new `hit` of the same wall


@dataclass(frozen=True)
class Event:
    """A milestone at device time t_us (microseconds) concerning `subject` (a solid or droplet)."""

    t_us: int
    kind: str
    subject: str


class Body:
    """The moving droplet as a sphere: state, contacts and events on fixed substeps."""

    def __init__(self, scene, substep_us: int = 1000, drag: float = DRAG):
        if substep_us <= 0:
            raise ValueError("substep_us must be positive")
        self.scene = scene
        self.substep_us = int(substep_us)
        self.dt = self.substep_us * 1e-6
        self.drag = float(drag)
        solids = scene.solids
        self.names = [s.name for s in solids]
        self.kinds = [s.kind for s in solids]
        self.centers = np.array([s.center for s in solids], dtype=np.float64).reshape(-1, 3)
        self.half = np.array([s.half_extents for s in solids], dtype=np.float64).reshape(-1, 3)
        self.rot = np.array([s.rotation for s in solids], dtype=np.float64).reshape(-1, 3, 3)
        self.bound = np.linalg.norm(self.half, axis=1) if len(solids) else np.zeros(0)
        self.friction = np.array([s.friction for s in solids], dtype=np.float64)
        self.contact_angles = np.array([s.contact_angle for s in solids], dtype=np.float64)
        specs = scene.static_droplets
        self.static_names = [d.name for d in specs]
        self.static_centers = np.array(
            [d.position + scene.solid(d.surface).top_normal() * d.radius for d in specs], dtype=np.float64
        ).reshape(-1, 3)
        self.static_radii = np.array([d.radius for d in specs], dtype=np.float64)
        self.static_active = np.ones(len(specs), dtype=np.uint8)
        self.state = np.zeros(STATE_SIZE, dtype=np.float64)
        self.state[0:3] = scene.start
        self.state[6] = scene.droplet_radius
        self.state[9] = 1.0
        self.state[10] = -1.0
        self.state[11] = -1.0
        self.events: list[Event] = []
        self._buffers(64)
        self.place(scene.start, np.zeros(3))

    def place(self, center, velocity) -> None:
        """Put the droplet at `center` (m) with `velocity` (m/s) and settle on what it touches.

        The surface found becomes the current one without events (as at the start).
        """
        self.state[0:3] = np.asarray(center, dtype=np.float64)
        self.state[3:6] = np.asarray(velocity, dtype=np.float64)
        up = np.array([0.0, 0.0, 1.0])
        sup, n0, n1, n2, _ = _contact_pass(self.state, up, self.centers, self.half, self.rot, self.bound)
        self.state[10] = sup
        if sup >= 0:
            self.state[7:10] = (n0, n1, n2)
        self.surface = int(sup)
        self.last_floor = self.surface if sup >= 0 and self.kinds[sup] == "floor" else -1
        self._candidate = self.surface
        self._candidate_t = 0
        self._candidate_count = DEBOUNCE_STEPS
        self._moving = bool(np.linalg.norm(self.state[3:6]) > MOVE_SPEED)
        self._slow_count = 0
        self._slow_t = 0
        self._wall = -1
        self._wall_free = 0

    def _buffers(self, n: int) -> None:
        self._support = np.empty(n, dtype=np.int64)
        self._walls = np.empty(n, dtype=np.int64)
        self._speeds = np.empty(n, dtype=np.float64)

    # --- physical quantities -------------------------------------------------------------
    @property
    def center(self) -> np.ndarray:
        """Centre of the droplet's sphere (3,), m, level frame."""
        return self.state[0:3].copy()

    @property
    def velocity(self) -> np.ndarray:
        """Velocity (3,), m/s, level frame."""
        return self.state[3:6].copy()

    @property
    def radius(self) -> float:
        """Contact radius (m): the radius of the sphere of the droplet's volume."""
        return float(self.state[6])

    @property
    def support(self) -> int:
        """Index of the solid the droplet touches from above at the last substep, -1 airborne."""
        return int(self.state[10])

    @property
    def surface_normal(self) -> np.ndarray:
        """Unit normal (3,) of the last supporting surface, level frame."""
        return self.state[7:10].copy()

    @property
    def contact_angle(self) -> float:
        """Contact angle (rad) of the surface under the droplet (the last one touched)."""
        idx = self.support if self.support >= 0 else self.surface
        return float(self.contact_angles[idx]) if idx >= 0 else float(np.pi / 2)

    def set_radius(self, radius: float) -> None:
        """Change the contact radius (m), e.g. after a merge, and push the sphere out of what it
        now reaches into (the state a substep would otherwise start inside a solid)."""
        self.state[6] = float(radius)
        self.settle()

    def settle(self, up=None) -> None:
        """Push the sphere out of every box it enters (two contact passes, as a substep ends
        with), keeping the support found; up: the direction against gravity (default +z)."""
        up = np.array([0.0, 0.0, 1.0]) if up is None else np.asarray(up, dtype=np.float64)
        best, b0, b1, b2, _w = _contact_pass(self.state, up, self.centers, self.half, self.rot, self.bound)
        best2, c0, c1, c2, _w2 = _contact_pass(self.state, up, self.centers, self.half, self.rot, self.bound)
        if best2 >= 0:
            best, b0, b1, b2 = best2, c0, c1, c2
        if best >= 0:
            self.state[10] = best
            self.state[7:10] = (b0, b1, b2)

    def stop(self) -> None:
        """Zero the velocity (the droplet holds still while it merges); no `stopped` follows."""
        self.state[3:6] = 0.0
        self._moving = False
        self._slow_count = 0

    # --- stepping -----------------------------------------------------------------------
    def run(self, gravity: np.ndarray, n_steps: int, t0_us: int) -> tuple[int, int]:
        """Advance n_steps substeps from device time t0_us under gravity (3,) m/s^2, level frame.

        Returns (substeps done, index of the static droplet touched or -1); it stops right
        after a touch so that the caller can merge.
        """
        if n_steps <= 0:
            return 0, -1
        if len(self._support) < n_steps:
            self._buffers(max(n_steps, 2 * len(self._support)))
        g = np.ascontiguousarray(gravity, dtype=np.float64)
        done, touched = run_substeps(
            self.state, g, self.dt, int(n_steps), self.centers, self.half, self.rot, self.bound,
            self.friction, self.drag, self.static_centers, self.static_radii, self.static_active,
            self._support, self._walls, self._speeds,
        )
        self._events(int(done), int(t0_us))
        return int(done), int(touched)

    def _events(self, done: int, t0_us: int) -> None:
        support = self._support[:done].tolist()
        walls = self._walls[:done].tolist()
        speeds = self._speeds[:done].tolist()
        step = self.substep_us
        for i in range(done):
            t = t0_us + (i + 1) * step
            s = support[i]
            if s != self._candidate:
                self._candidate, self._candidate_t, self._candidate_count = s, t, 1
            else:
                self._candidate_count += 1
            if self._candidate != self.surface and self._candidate_count >= DEBOUNCE_STEPS:
                self._surface_changed(self._candidate, self._candidate_t)
            w = walls[i]
            if w >= 0:
                if w != self._wall:
                    self.events.append(Event(t, "hit", self.names[w]))
                    self._wall = w
                self._wall_free = 0
            elif self._wall >= 0:
                self._wall_free += 1
                if self._wall_free >= WALL_RELEASE_STEPS:
                    self._wall = -1
            v = speeds[i]
            if v > MOVE_SPEED:
                self._moving = True
                self._slow_count = 0
            elif self._moving and s >= 0 and v < STOP_SPEED:
                if self._slow_count == 0:
                    self._slow_t = t
                self._slow_count += 1
                if self._slow_count >= STOP_HOLD_STEPS:
                    subject = self.names[w] if w >= 0 else self.names[s]
                    self.events.append(Event(self._slow_t, "stopped", subject))
                    self._moving = False
                    self._slow_count = 0
            else:
                self._slow_count = 0

    def _surface_changed(self, new: int, t: int) -> None:
        old = self.surface
        self.surface = new
        if new < 0:
            self.events.append(Event(t, "airborne", self.names[old] if old >= 0 else ""))
            return
        if old < 0:
            self.events.append(Event(t, "landed", self.names[new]))
        kind = self.kinds[new]
        if kind == "ramp":
            self.events.append(Event(t, "on_ramp", self.names[new]))
        elif kind == "slide":
            self.events.append(Event(t, "on_slide", self.names[new]))
        elif kind == "floor" and new != self.last_floor:
            if self.last_floor >= 0:
                self.events.append(Event(t, "reached_floor", self.names[new]))
            self.last_floor = new

    def deactivate_static(self, index: int) -> None:
        """The static droplet `index` has merged; it no longer triggers touches."""
        self.static_active[index] = 0

    def state_array(self) -> np.ndarray:
        """Float64 snapshot of everything that decides the future: for hashing."""
        counters = np.array(
            [self.surface, self.last_floor, self._candidate, self._candidate_t, self._candidate_count,
             self._moving, self._slow_count, self._slow_t, self._wall, self._wall_free],
            dtype=np.float64,
        )
        return np.concatenate([self.state, counters, self.static_active.astype(np.float64)])


def warm() -> None:
    """Compile the substep kernel into numba's on-disk cache."""
    state = np.zeros(STATE_SIZE)
    state[6] = 0.5
    state[10] = -1
    eye = np.eye(3).reshape(1, 3, 3)
    run_substeps(state, np.array([0.0, 0.0, -9.8]), 1e-3, 2, np.zeros((1, 3)), np.ones((1, 3)), eye,
                 np.ones(1), np.ones(1) * 0.03, 1.0, np.zeros((0, 3)), np.zeros(0), np.zeros(0, np.uint8),
                 np.empty(2, np.int64), np.empty(2, np.int64), np.empty(2))
