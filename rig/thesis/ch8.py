"""Chapter 8: frame time per cube size, with following (Figure 8.1) and interpolation (8.2).

A frame is what the thesis's phone did between two pictures of the moving droplet: step the
world over the frame's samples (physics substeps, movement, shape) and extract the droplet's
surface with marching cubes at the cube size. Route (a) is replayed once per run and cube size,
frame_every samples per frame; a run's value is the mean frame time. The thesis's band: up to
18 ms felt smooth.
"""
from __future__ import annotations

import time

from rig.thesis.measure import stat
from rig.thesis.record import new_world, route_samples, summary

METHODS = ("following", "interpolation")
BAND_MS = 18.0


def frame_run(method: str, h: float, frame_every: int) -> tuple[float, dict]:
    """(mean seconds per frame, det) of one replay of route (a)."""
    from sim.surface import extract

    world = new_world("a", method)
    samples = route_samples("a")
    total, frames, tris = 0.0, 0, 0
    for i in range(0, len(samples), frame_every):
        chunk = samples[i:i + frame_every]
        t0 = time.perf_counter()
        world.step(chunk)
        d = world.droplet
        m = extract(d.balls(), h, transform=d.transform())
        total += time.perf_counter() - t0
        frames += 1
        tris += len(m.triangles)
    return total / frames, {"frames": frames, "triangles": tris, **summary(world)}


def run(plan, progress) -> dict:
    out = {"det": {"frame_every": plan.frame_every}, "frame": {}}
    for m in METHODS:
        out["frame"][m], out["det"][m] = {}, {}
        for h in plan.cube_sizes:
            frame_run(m, h, plan.frame_every)  # warm-up
            vals, det = [], None
            for _ in range(plan.runs):
                t, det = frame_run(m, h, plan.frame_every)
                vals.append(t)
            out["frame"][m][str(h)] = stat(vals)
            out["det"][m][str(h)] = det
            progress.step(f"ch8: {m} h={h}")
    return out
