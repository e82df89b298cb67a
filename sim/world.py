"""The world: the level, the moving droplet, the static droplets, stepped on device time.

`World.step(samples)` consumes TiltSamples (only `t_us` and `gravity` are used). The level lies
in the board's frame, so the effective gravity in the level is `scene.gravity * sample.gravity`.
Time advances in fixed substeps (default 1 ms) on the samples' device time only; the tilt of a
sample holds until the next sample arrives (zero-order hold). Nothing here reads a clock or
draws a random number: the same samples give the same `state_hash()`.

Merging, two modes (`merge=`):
- "thesis" (appendix A.4, the default here, the routes' and experiments' model): when the moving
  droplet touches a static one it stops, `begin_merge`, and `merge_step(dt)` runs each substep
  until it reports True; then the static droplet is gone, `merged` is recorded with its name,
  and the physics sphere takes the merged radius, rested on the plane the droplet sat on and
  pushed out of any solid it reaches into.
- "momentum" (issue 16; `droplet-rig run`'s default): the touch is an inelastic collision. The
  body becomes the merged droplet at once (the two volumes' centre rested on the plane, the
  merged radius, the momentum kept: velocity times V_moving / V_total) and rolls on under the
  tilt; the two shapes blend over MERGE_BLEND_S, then `merged` is recorded.

`probe` (None, or a callable taking the world) runs after every stepped substep: the invariant
checks of sim.invariants use it. `meshes()` gives what is seen (sim.droplet.visible).
"""
from __future__ import annotations

import hashlib
import math
import struct

import numpy as np

from sim.physics import Body, Event
from sim.scene import Scene
from sim.scene_file import load_scene

__all__ = ["Event", "World", "warm"]

MERGE_MODES = ("thesis", "momentum")
MERGE_BLEND_S = 0.3  # momentum merges: the two shapes blend into one over this much device time
MAX_SUBSTEPS_PER_CALL = 4096  # long gaps between samples run in chunks (bounded buffers)
OUT_OF_LEVEL_M = 10.0  # a droplet this far outside the level's bounding box is put back at the start


class World:
    """Level + moving droplet + static droplets; see the module docstring."""

    def __init__(self, scene: Scene, method: str = "following", substep_us: int = 1000, merge: str = "thesis",
                 density: str = "wyvill", surface: str = "marching"):
        from sim.droplet import MovingDroplet, make_static_droplets

        if merge not in MERGE_MODES:
            raise ValueError(f"merge must be one of {MERGE_MODES}, got {merge!r}")
        self.scene = scene
        self.method = method
        self.merge_mode = merge
        self.body = Body(scene, substep_us=substep_us)
        self.substep_us = self.body.substep_us
        self.droplet = MovingDroplet(self.body.center, scene.droplet_radius, method=method, density=density,
                                     surface=surface)
        self.statics = list(make_static_droplets(list(scene.static_droplets), scene, density=density))
        self._static_index = {name: i for i, name in enumerate(self.body.static_names)}
        self.t_us: int | None = None  # device time of the last sample taken
        self.sim_t_us: int | None = None  # device time the physics has reached (substep grid)
        self.gravity_board = np.array([0.0, 0.0, -1.0])
        self.ignored_samples = 0  # samples out of time order or with an unusable gravity vector
        self._merging: int = -1  # index (body order) of the static droplet being merged, -1 none
        self._blending: int = -1  # momentum merges: index of the static droplet blending in, -1 none
        self._blend_end_us = 0  # device time its blend ends
        self._shape_t_us: int | None = None  # device time the droplet's shape was last advanced
        # probe(world) after every stepped substep (sim.invariants.Monitor.substep): the physics
        # then runs one substep per kernel call; None (the default) costs nothing
        self.probe = None
        self.last_fit = None  # sim.droplet.visible.Fit of the moving droplet's last mesh
        self._static_meshes: dict = {}  # (name, cube size) -> fitted mesh (a resting droplet never changes)
        corners = np.concatenate([s.corners() for s in scene.solids]) if scene.solids else scene.start[None, :]
        self._bounds = (corners.min(axis=0) - OUT_OF_LEVEL_M, corners.max(axis=0) + OUT_OF_LEVEL_M)
        self._advance_shape(0.0)

    @classmethod
    def from_scene(cls, path_or_name="thesis", method: str = "following", substep_us: int = 1000,
                   merge: str = "thesis", density: str = "wyvill", surface: str = "marching") -> World:
        """A world on the bundled level `path_or_name` ("thesis") or a scene file path; density: the
        droplets' metaball density (sim.fields.DENSITY_CODES), surface: "marching" or "octree"."""
        return cls(load_scene(path_or_name), method=method, substep_us=substep_us, merge=merge, density=density,
                   surface=surface)

    # --- what others read --------------------------------------------------------------
    @property
    def events(self) -> list[Event]:
        """Milestones so far: merged on_ramp airborne landed on_slide reached_floor stopped, and
        hit (touching a wall-like face) and respawned (put back after leaving the level)."""
        return self.body.events

    @property
    def droplet_position(self) -> np.ndarray:
        """Centre of the moving droplet (3,), m, level frame."""
        return self.body.center

    @property
    def droplet_velocity(self) -> np.ndarray:
        """Velocity of the moving droplet (3,), m/s, level frame."""
        return self.body.velocity

    @property
    def gravity_world(self) -> np.ndarray:
        """Effective gravity in the level frame (3,), m/s^2."""
        return self.scene.gravity * self.gravity_board

    @property
    def merging(self) -> bool:
        """True while the moving droplet is merging with a static one (either mode)."""
        return self._merging >= 0 or self._blending >= 0

    def meshes(self, cube_size=None) -> list:
        """[(name, Mesh)]: the moving droplet first, then the static droplets still there.

        Each is what is seen: cut at its contact plane, cut by any other solid it reaches into
        and scaled to hold its water (sim.droplet.visible; `last_fit` keeps what that did to the
        moving droplet's mesh)."""
        from sim.droplet.visible import fit_visible

        merging = self.droplet.merging_with  # already drawn inside the moving droplet's mesh
        water = self.droplet.volume
        planes = []
        plane = self.droplet.contact_plane()
        if plane is not None:
            planes.append(plane)
        if merging is not None:
            static = self._static_by_name(merging)
            water += static.volume
            if not planes:
                planes.append(static.contact_plane())
        self.last_fit = fit_visible(self.droplet.mesh(cube_size), self.scene, water, planes)
        out = [("droplet", self.last_fit.mesh)]
        for s in self.statics:
            if s.name == merging:
                continue
            key = (s.name, None if cube_size is None else float(cube_size))
            if key not in self._static_meshes:
                raw = s.mesh(cube_size)
                self._static_meshes[key] = fit_visible(raw, self.scene, s.volume, [s.contact_plane()]).mesh
            out.append((s.name, self._static_meshes[key]))
        return out

    # --- stepping -----------------------------------------------------------------------
    def step(self, samples) -> None:
        """Consume TiltSamples in order (uses t_us and gravity); see the module docstring."""
        for sample in samples:
            self.step_one(int(sample.t_us), sample.gravity)

    def step_one(self, t_us: int, gravity_board) -> None:
        """One sample: advance to device time t_us (us) under the previous tilt, then take this one."""
        g = np.asarray(gravity_board, dtype=np.float64).reshape(3)
        norm = math.sqrt(float(g @ g))
        if not math.isfinite(norm) or norm < 0.5 or (self.t_us is not None and t_us < self.t_us):
            self.ignored_samples += 1
            return
        if self.t_us is None:
            self.sim_t_us = t_us
            self._shape_t_us = t_us
        else:
            self._advance_to(t_us)
            self._respawn_if_lost()
        self.t_us = t_us
        self.gravity_board = g / norm

    def _respawn_if_lost(self) -> None:
        """A board held upside down lets the droplet fall out of the open level: put it back."""
        c = self.body.center
        if self._merging < 0 and self._blending < 0 and (np.any(c < self._bounds[0]) or np.any(c > self._bounds[1])):
            self.body.place(self.scene.start, np.zeros(3))
            self.body.events.append(Event(self.sim_t_us, "respawned", "start"))

    def _advance_to(self, t_us: int) -> None:
        step = self.substep_us
        gravity = self.gravity_world
        while self.sim_t_us + step <= t_us:
            n = min((t_us - self.sim_t_us) // step, MAX_SUBSTEPS_PER_CALL)
            if self.probe is not None:
                n = 1
            if self._merging >= 0:
                self.sim_t_us += step
                if self.droplet.merge_step(self.body.dt):
                    self._finish_merge(self.sim_t_us)
                if self.probe is not None:
                    self.probe(self)
                continue
            if self.droplet.held and self.body.support >= 0:
                # interpolation re-forms to a sphere before it turns back: it holds still meanwhile
                self.body.stop()
                self.sim_t_us += n * step
                continue
            done, touched = self.body.run(gravity, n, self.sim_t_us)
            self.sim_t_us += done * step
            if touched >= 0:
                self._begin_merge(touched)
            if self.probe is not None:
                self.probe(self)
        if self._merging < 0:
            dt = (self.sim_t_us - self._shape_t_us) * 1e-6
            if dt > 0:
                self._advance_shape(dt)
            if self._blending >= 0 and self.droplet.momentum_merge_done:
                self._finish_blend(self._blend_end_us)

    def _advance_shape(self, dt: float) -> None:
        if self.sim_t_us is not None:
            self._shape_t_us = self.sim_t_us
        self.droplet.advance(dt, self.body.center, self.body.velocity, self.body.surface_normal,
                             self.body.contact_angle, self.body.support < 0, gravity=self.gravity_world)

    def _static_by_name(self, name: str):
        for s in self.statics:
            if s.name == name:
                return s
        raise KeyError(name)

    def _begin_merge(self, index: int) -> None:
        if self.merge_mode == "momentum":
            self._begin_blend(index)
            return
        self.body.stop()
        self._merging = index
        self.droplet.begin_merge(self._static_by_name(self.body.static_names[index]))

    def _finish_merge(self, t_us: int) -> None:
        index, self._merging = self._merging, -1
        name = self.body.static_names[index]
        static = self._static_by_name(name)
        r_moving, r_static = self.body.radius, float(self.body.static_radii[index])
        w_moving, w_static = r_moving ** 3, r_static ** 3
        center = (self.body.center * w_moving + self.body.static_centers[index] * w_static) / (w_moving + w_static)
        if self.droplet.on_surface:  # the droplet rests the merged sphere on its plane: so does the body
            center = self.droplet.center
        self.body.state[0:3] = center
        self.body.set_radius(self.droplet.radius)  # and out of any solid it reaches into
        self.body.deactivate_static(index)
        self.statics.remove(static)
        self.body.events.append(Event(t_us, "merged", name))
        self._shape_t_us = t_us

    # --- merging with momentum (beyond the thesis) ---------------------------------------------
    def _begin_blend(self, index: int) -> None:
        """The touch is an inelastic collision: the body becomes the merged droplet at once (both
        volumes' centre, rested on the plane, the merged radius, momentum kept: the static one
        was at rest) and rolls on under the tilt; the shapes blend over MERGE_BLEND_S."""
        dt = (self.sim_t_us - self._shape_t_us) * 1e-6
        if dt > 0:
            self._advance_shape(dt)  # the shape up to the touch
        if self._blending >= 0:  # a second touch while blending: the first one completes now
            self._finish_blend(self.sim_t_us)
        static = self._static_by_name(self.body.static_names[index])
        v_m, v_s = self.droplet.volume, static.volume
        p_m = self.body.center
        p_s = self.body.static_centers[index]
        com = (p_m * v_m + p_s * v_s) / (v_m + v_s)
        if self.body.support >= 0:
            n = self.body.surface_normal
            plane_point = p_m - self.body.radius * n
        else:
            n = static.surface_normal
            plane_point = static.position
        r_new = (3.0 * (v_m + v_s) / (4.0 * math.pi)) ** (1.0 / 3.0)
        center = com - float((com - plane_point) @ n) * n + r_new * n
        v = self.body.velocity * (v_m / (v_m + v_s))
        self.body.state[0:3] = center
        self.body.state[3:6] = v - min(float(v @ n), 0.0) * n
        self.body.deactivate_static(index)
        self.body.set_radius(r_new)
        self._shape_t_us = self.sim_t_us
        self.droplet.begin_momentum_merge(static, center, n, MERGE_BLEND_S)
        self._blending = index
        self._blend_end_us = self.sim_t_us + int(round(MERGE_BLEND_S * 1e6))

    def _finish_blend(self, t_us: int) -> None:
        index, self._blending = self._blending, -1
        name = self.body.static_names[index]
        self.droplet.finish_momentum_merge(self.body.center)
        self.statics.remove(self._static_by_name(name))
        self.body.events.append(Event(t_us, "merged", name))

    # --- determinism ----------------------------------------------------------------------
    def state_hash(self) -> str:
        """SHA-256 (hex) of the full state in a canonical little-endian float64 serialisation."""
        h = hashlib.sha256()
        h.update(np.ascontiguousarray(self.body.state_array(), dtype="<f8").tobytes())
        h.update(np.ascontiguousarray(self.gravity_board, dtype="<f8").tobytes())
        times = [-1 if v is None else v for v in (self.t_us, self.sim_t_us, self._shape_t_us)]
        h.update(struct.pack("<4q", *times, self._merging))
        if self.merge_mode != "thesis":  # (the thesis mode hashes as it always did)
            h.update(struct.pack("<2q", self._blending, self._blend_end_us) + self.merge_mode.encode())
        h.update(np.ascontiguousarray(self.droplet.state_array(), dtype="<f8").tobytes())
        for s in self.statics:
            h.update(s.name.encode() + b"\0")
        for e in self.events:
            h.update(struct.pack("<q", e.t_us) + e.kind.encode() + b"\0" + e.subject.encode() + b"\0")
        return h.hexdigest()


def warm() -> None:
    """Compile the physics kernel and the droplet kernels into numba's on-disk cache."""
    from sim.droplet import warm as warm_droplet
    from sim.physics import warm as warm_physics

    warm_physics()
    warm_droplet()
