"""Chapter 5: following against interpolation.

5.2, movement cost per step: route (c) (toward the ramps, right, back; the thesis's 5.2 route)
replayed with each method; the moving droplet's `advance` (movement step, slope, frame, sink-in,
ball layout: what the thesis's stopwatch around the movement saw) is timed at every call by a
wrapper on the instance (nothing in sim changes); a run's value is the mean per call.

5.1, the visual observations made measurable, on route (b) (ramp, fall, slide):
- on the ramp: the share of the droplet's surface (vertices of its unclipped mesh at the default
  cube size) still behind the ramp's foot when the body's centre is one radius up the ramp (a
  rigid sphere has ~0 there; a droplet whose tail stays on the ground has more);
- in the fall: the elongation, the ratio of the largest to the smallest principal standard
  deviation of those vertices (1 for a sphere), largest and mean over the airborne frames.
"""
from __future__ import annotations

import time

import numpy as np

from rig.thesis.measure import stat
from rig.thesis.record import new_world, route_samples, summary

METHODS = ("following", "interpolation")
RAMP = "ramp_air"  # route (b) climbs it along +y from its foot at y = 8 m (sim/scenes/thesis.yaml)
RAMP_FOOT_Y = 8.0


def movement_run(method: str) -> tuple[float, int, dict]:
    """(mean seconds per advance call, calls, summary) of one replay of route (c)."""
    world = new_world("c", method)
    d = world.droplet
    inner = d.advance
    acc = [0.0, 0]

    def timed(*a, **k):
        t0 = time.perf_counter()
        inner(*a, **k)
        acc[0] += time.perf_counter() - t0
        acc[1] += 1

    d.advance = timed
    for s in route_samples("c"):
        world.step((s,))
    return acc[0] / max(acc[1], 1), acc[1], summary(world)


def elongation(v: np.ndarray) -> float:
    c = v - v.mean(axis=0)
    w = np.linalg.eigvalsh(c.T @ c / len(c))
    return float(np.sqrt(w[-1] / max(w[0], 1e-18)))


def visual(method: str) -> dict:
    """The ramp share and the fall elongation of one replay of route (b)."""
    from sim.surface import extract

    world = new_world("b", method)
    share, share_t, el = None, None, []
    for s in route_samples("b"):
        world.step((s,))
        d = world.droplet
        on_ramp = any(e.kind == "on_ramp" for e in world.events)
        if share is None and on_ramp and world.droplet_position[1] >= RAMP_FOOT_Y + d.radius:
            m = extract(d.balls(), d.radius / 8, transform=d.transform())
            share = float(np.mean(m.vertices[:, 1] < RAMP_FOOT_Y))
            share_t = int(world.sim_t_us)
        airborne = any(e.kind == "airborne" for e in world.events) and not any(e.kind == "landed" for e in world.events)
        if airborne:
            m = extract(d.balls(), d.radius / 8, transform=d.transform())
            el.append(elongation(m.vertices.astype(np.float64)))
    return {"ramp_share_on_ground": share, "ramp_share_t_us": share_t,
            "fall_elongation_max": max(el) if el else None,
            "fall_elongation_mean": float(np.mean(el)) if el else None, "fall_frames": len(el),
            "route": summary(world)}


def run(plan, progress) -> dict:
    out = {"det": {}, "movement": {}, "visual": {}}
    for m in METHODS:
        movement_run(m)  # warm-up (compiles)
        vals, det = [], None
        for _ in range(plan.runs):
            t, calls, summ = movement_run(m)
            vals.append(t)
            det = {"calls": calls, **summ}
        out["movement"][m] = stat(vals)
        out["det"][f"movement_{m}"] = det
        progress.step(f"ch5: movement {m}")
    for m in METHODS:
        v = visual(m)
        out["visual"][m] = v
        out["det"][f"visual_{m}"] = {k: (round(x, 9) if isinstance(x, float) else x) for k, x in v.items()}
        progress.step(f"ch5: visual {m}")
    return out
