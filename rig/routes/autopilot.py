"""An autopilot that tilts the board to drive the droplet along a route, and records the tilt.

Closed loop at CONTROL_HZ: from the droplet's position and velocity (level frame) it chooses a
desired velocity toward the leg's target, turns the velocity error (plus a feed-forward for the
rolling resistance and drag) into the horizontal gravity component it needs, and that into pitch
and roll (gravity in the board frame is g (sin p, -sin r cos p, -cos r cos p)), limited to
MAX_TILT_DEG and MAX_RATE_DEG_S. Each decision becomes the keyframe one control period ahead,
so the trajectory is causal and piecewise linear; the world is fed SAMPLEs synthesised from that
very trajectory (Q14 gravity as `rig.synth` makes them) at the trace's rate. The trace starts
with LEAD_IN_S of a board lying still, for the firmware's gyro-bias learning. Angles are rounded
to MILLIDEGREE and times to the control grid so that the YAML written by `rig.script` loads back
to exactly the same keyframes.
"""
from __future__ import annotations

import fnmatch
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from rig import protocol as P
from rig.routes.catalog import ROUTES, Leg, Route
from rig.script import write_script
from rig.trajectory import G0, Keyframe, Trajectory

CONTROL_HZ = 20
RATE_HZ = 200  # SAMPLE rate of the written trace
MAX_TILT_DEG = 25.0
MAX_RATE_DEG_S = 60.0
MILLIDEGREE = 3  # decimals kept of each angle (degrees)
SPEED_GAIN = 2.5  # 1/s: acceleration per unit of velocity error
BRAKE_DECEL = 0.8  # m/s^2 planned for arriving at a stop
SETTLE_S = 1.0  # level board after the last leg, so the last events are seen
STOP_LEVEL_SPEED = 0.4  # m/s: near a stop target this slow, level the board and let friction stop it
LEAD_IN_S = 2.5  # board lying still first: the firmware learns its gyro bias in the first 2 s
TRACES_DIR = Path(__file__).resolve().parent / "traces"


class RouteFailed(RuntimeError):
    """The autopilot could not finish a leg in time, or the route's checks failed."""


@dataclass
class Drive:
    """Everything a drive produced: keyframes (rad), events, the centre's path (t s, x, y, z)."""

    route: Route
    keyframes: list[Keyframe]
    events: list
    path: np.ndarray
    state_hash: str
    duration: float


def sample_for(t_s: float, seq: int, gravity: np.ndarray) -> P.Sample:
    """A SAMPLE at time t_s (s) with the given board-frame gravity (unit), as rig.synth builds it."""
    q = np.clip(np.rint(gravity * P.Q14), -P.Q14, P.Q14).astype(int)
    return P.Sample(seq & 0xFFFF, int(round(t_s * 1e6)), tuple(q.tolist()), (0, 0, 0), (0, 0, 0), 0)


def event_matches(event, kind: str, pattern: str) -> bool:
    """Whether the event is of `kind` with a subject matching the fnmatch `pattern`."""
    return event.kind == kind and fnmatch.fnmatchcase(event.subject, pattern)


class Controller:
    """Tilt from droplet state for one leg at a time; keeps the rate limit across legs."""

    def __init__(self, gravity: float = G0, friction: float = 0.04, drag: float = 1.0):
        self.g = gravity
        self.friction = friction
        self.drag = drag
        self.pitch = 0.0  # degrees
        self.roll = 0.0

    def command(self, leg: Leg, position: np.ndarray, velocity: np.ndarray, stopping: bool) -> tuple[float, float]:
        """(pitch, roll) in degrees for this control period."""
        if leg.level or stopping:
            want_p, want_r = 0.0, 0.0
        else:
            error = np.asarray(leg.target, dtype=np.float64) - position[:2]
            dist = float(np.hypot(*error))
            direction = error / dist if dist > 1e-9 else np.zeros(2)
            speed = leg.speed
            if leg.until[0] == "stop":
                speed = min(speed, math.sqrt(2.0 * BRAKE_DECEL * dist))
            v_des = direction * speed
            accel = SPEED_GAIN * (v_des - velocity[:2])
            accel += direction * (self.friction * self.g + self.drag * speed) if speed > 0.05 else 0.0
            limit = self.g * math.sin(math.radians(MAX_TILT_DEG))
            norm = float(np.hypot(*accel))
            if norm > limit:
                accel *= limit / norm
            want_p = math.degrees(math.asin(accel[0] / self.g))
            want_r = math.degrees(math.asin(max(-1.0, min(1.0, -accel[1] / (self.g * math.cos(math.radians(want_p)))))))
        self.pitch = _limited(self.pitch, want_p)
        self.roll = _limited(self.roll, want_r)
        return self.pitch, self.roll


def _limited(now: float, want: float) -> float:
    """One control period from `now` toward `want` (deg): rate and tilt limits, millidegrees."""
    step = MAX_RATE_DEG_S / CONTROL_HZ
    moved = now + max(-step, min(step, want - now))
    return round(max(-MAX_TILT_DEG, min(MAX_TILT_DEG, moved)), MILLIDEGREE)


def _leg_done(leg: Leg, world, new_events, position, speed) -> bool:
    kind = leg.until[0]
    if kind == "near":
        return float(np.hypot(*(np.asarray(leg.target) - position[:2]))) <= leg.until[1]
    if kind == "event":
        _, ev_kind, subject = leg.until
        if ev_kind == "merged" and subject not in {s.name for s in world.statics} and not world.merging:
            return True  # merged already (touched on the way): nothing left to wait for
        return any(event_matches(e, ev_kind, subject) for e in new_events)
    if kind == "stop":
        near = float(np.hypot(*(np.asarray(leg.target) - position[:2]))) <= leg.until[1]
        return near and (speed < 0.02 or any(e.kind == "stopped" for e in new_events))
    raise ValueError(f"unknown leg condition {leg.until!r}")


def drive_world(route: Route, world) -> Drive:
    """Drive `world` along `route` in closed loop; returns keyframes, events and the path."""
    ctrl = Controller(gravity=world.scene.gravity)
    period = 1.0 / CONTROL_HZ
    per_tick = RATE_HZ // CONTROL_HZ
    tick = int(round(LEAD_IN_S * CONTROL_HZ))
    keyframes = [Keyframe(t=0.0), Keyframe(t=round(tick * period, 6))]
    seq = 0
    path = [(0.0, *world.droplet_position)]
    leg_index, leg_start, leg_events_from = 0, keyframes[-1].t, 0
    stopping = False
    settle_ticks = None
    pause_until = 0.0
    level = Leg((0.0, 0.0), ("near", 0.0), level=True)

    def feed(kf0: Keyframe, kf1: Keyframe, first: int, last: int) -> None:
        """Samples first..last-1 (indices at RATE_HZ) on the segment kf0 -> kf1."""
        nonlocal seq
        traj = Trajectory([kf0, kf1], interpolation="linear")
        times = np.arange(first, last) / float(RATE_HZ)
        truth = traj.truth(times)
        world.step(sample_for(float(t), seq + i, g) for i, (t, g) in enumerate(zip(times, truth.gravity)))
        seq += len(times)

    feed(keyframes[0], keyframes[1], 0, tick * per_tick)  # the board lies still first
    while True:
        t = round(tick * period, 6)
        position, velocity = world.droplet_position, world.droplet_velocity
        if settle_ticks is None:
            leg = route.legs[leg_index]
            new_events = world.events[leg_events_from:]
            if t < pause_until or world.merging:
                pass
            elif _leg_done(leg, world, new_events, position, float(np.linalg.norm(velocity))):
                leg_index += 1
                pause_until = t + leg.pause_s
                leg_start, leg_events_from, stopping = pause_until, len(world.events), False
                if leg_index == len(route.legs):
                    settle_ticks = int(SETTLE_S * CONTROL_HZ)
                else:
                    leg = route.legs[leg_index]
            elif t - leg_start > leg.timeout_s:
                raise RouteFailed(f"route {route.name}: leg {leg_index} {leg.until} not done after "
                                  f"{leg.timeout_s} s (droplet at {np.round(position, 2).tolist()})")
        if settle_ticks is not None:
            pitch, roll = ctrl.command(level, position, velocity, True)
            settle_ticks -= 1
        elif world.merging or t < pause_until:
            # a merge holds the droplet still: level the board meanwhile and for the leg's pause,
            # so that the next leg starts from rest whenever the merge ends exactly
            pitch, roll = ctrl.command(level, position, velocity, True)
        else:
            if leg.until[0] == "stop":
                near = float(np.hypot(*(np.asarray(leg.target) - position[:2]))) <= leg.until[1]
                stopping = stopping or (near and float(np.linalg.norm(velocity[:2])) < STOP_LEVEL_SPEED)
            pitch, roll = ctrl.command(leg, position, velocity, stopping)
        t_next = round((tick + 1) * period, 6)
        kf = Keyframe(t=t_next, pitch=math.radians(pitch), roll=math.radians(roll))
        feed(keyframes[-1], kf, tick * per_tick, (tick + 1) * per_tick)
        keyframes.append(kf)
        path.append((t_next, *world.droplet_position))
        tick += 1
        if settle_ticks is not None and settle_ticks <= 0:
            break
    # the trace's last SAMPLE lies at its duration: feed it too, as a replay will
    end = keyframes[-1]
    feed(keyframes[-2], end, tick * per_tick, tick * per_tick + 1)
    return Drive(route, keyframes, list(world.events), np.array(path), world.state_hash(), end.t)


def check_drive(route: Route, events, path: np.ndarray) -> list[str]:
    """Problems with a drive's events and path against the route's milestones and checks."""
    problems = []
    i = 0
    for e in events:
        if i < len(route.milestones) and event_matches(e, *route.milestones[i]):
            i += 1
    if i < len(route.milestones):
        problems.append(f"milestone {i} {route.milestones[i]} missing (events: "
                        f"{[(e.t_us, e.kind, e.subject) for e in events]})")
    for kind, pattern in route.forbidden:
        bad = [e for e in events if event_matches(e, kind, pattern)]
        if bad:
            problems.append(f"forbidden {kind} {pattern}: {[(e.t_us, e.subject) for e in bad]}")
    start = 0
    for x, y, tol in route.passes:
        d = np.hypot(path[start:, 1] - x, path[start:, 2] - y)
        hit = np.nonzero(d <= tol)[0]
        if len(hit) == 0:
            problems.append(f"never within {tol} m of ({x}, {y}) (closest {d.min():.2f} m)")
            break
        start += int(hit[0])
    if route.final is not None:
        x, y, tol = route.final
        d = float(np.hypot(path[-1, 1] - x, path[-1, 2] - y))
        if d > tol:
            problems.append(f"ended {d:.2f} m from ({x}, {y})")
    return problems


def drive(route, method: str | None = None, merge: str = "thesis"):
    """Drive a thesis route (a Route or its name) in the simulation: (keyframes, events).

    merge: the world's merge mode (sim.world.MERGE_MODES). Raises RouteFailed when a leg times
    out or the milestones are not produced in order.
    """
    from sim.world import World

    route = ROUTES[route] if isinstance(route, str) else route
    world = World.from_scene(route.scene, method=method or route.method, merge=merge)
    result = drive_world(route, world)
    problems = check_drive(route, result.events, result.path)
    if problems:
        raise RouteFailed(f"route {route.name}: " + "; ".join(problems))
    return result.keyframes, result.events


def write_trace(route, keyframes, path: Path | None = None) -> Path:
    """Write the keyframes as the scripted trace rig/routes/traces/<route>.yaml (or `path`)."""
    route = ROUTES[route] if isinstance(route, str) else route
    path = Path(path) if path is not None else TRACES_DIR / f"{route.name}.yaml"
    frames = [{"t": k.t, "pitch": round(math.degrees(k.pitch), MILLIDEGREE),
               "roll": round(math.degrees(k.roll), MILLIDEGREE)} for k in keyframes]
    return write_script(path, frames, name=f"route-{route.name}", rate_hz=RATE_HZ, seed=0,
                        duration=keyframes[-1].t, interpolation="linear")
