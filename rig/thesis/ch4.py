"""Chapter 4: octree against marching cubes on route (a): surface time per frame, memory, and how
many static droplets fit in a fixed memory budget.

Route (a) is replayed once with the following movement (record); each run extracts the moving
droplet's surface of every frame with one method at the cube size plan.cube_ch4 (the octree's
finest cube is that size) and takes the mean time per frame, as the thesis's stopwatch did per
route. Memory per frame: the extraction's working buffers (ExtractStats.work_bytes) plus the
mesh. Static droplets: each extracted on its own at the same cube size, its buffers and mesh
kept (as a Unity object keeps its own); counted in the scene's order until the budget is full.
Beside them, the thesis's marching cubes as it describes it (a fixed grid around the droplet,
section 6.3): a dense grid over the support box, 16 bytes per corner (a float32 value and three
int32 edge-vertex slots) - a model, not a measurement.
"""
from __future__ import annotations

import math
import time

from rig.thesis.measure import stat
from rig.thesis.record import record, summary

METHODS = ("marching", "octree")
DENSE_BYTES_PER_CORNER = 16


def mesh_bytes(m) -> int:
    return int(m.vertices.nbytes + m.normals.nbytes + m.triangles.nbytes)


def dense_grid_bytes(balls, h: float) -> int:
    """The thesis-style dense grid over the balls' support box at cube size h (bytes)."""
    lo = (balls.centers - balls.radii[:, None]).min(axis=0)
    hi = (balls.centers + balls.radii[:, None]).max(axis=0)
    n = [math.ceil((b - a) / h) + 1 for a, b in zip(lo, hi)]
    return int(n[0] * n[1] * n[2] * DENSE_BYTES_PER_CORNER)


def surface_per_frame(frames, h: float, method: str, runs: int) -> tuple[dict, dict]:
    """(timing stat of the mean seconds per frame, det: triangles and peak memory)."""
    from sim.surface import extract, extract_with_stats

    tris, peak = 0, 0
    for f in frames:  # warm-up pass, also the deterministic counts
        m, st = extract_with_stats(f.balls, h, method, transform=f.transform)
        tris += len(m.triangles)
        peak = max(peak, st.work_bytes + mesh_bytes(m))
    times = []
    for _ in range(runs):
        t0 = time.perf_counter()
        for f in frames:
            extract(f.balls, h, method, transform=f.transform)
        times.append((time.perf_counter() - t0) / len(frames))
    return stat(times), {"triangles": tris, "peak_bytes": peak}


def statics_budget(scene_statics, h: float, budget: int) -> dict:
    """Bytes per static droplet with each method and how many fit in `budget` (scene order)."""
    from sim.contact.clip import clip_to_cap
    from sim.surface import extract_with_stats

    per = {m: [] for m in METHODS}
    per["thesis_dense_grid"] = []
    for s in scene_statics:
        b = s.balls()
        for m in METHODS:
            mesh, st = extract_with_stats(b, h, m)
            mesh = clip_to_cap(mesh, *s.contact_plane())
            per[m].append(st.work_bytes + mesh_bytes(mesh))
        per["thesis_dense_grid"].append(dense_grid_bytes(b, h))
    fit = {}
    for m, sizes in per.items():
        total, n = 0, 0
        while True:  # the scene's statics over and over until the budget is full
            size = sizes[n % len(sizes)]
            if total + size > budget:
                break
            total += size
            n += 1
        fit[m] = n
    mean = {m: sum(v) / len(v) for m, v in per.items()}
    return {"bytes_per_droplet": mean, "fit": fit, "budget_bytes": budget, "droplets": len(scene_statics)}


def run(plan, progress) -> dict:
    world, frames = record("a", "following", plan.surface_every)
    progress.step("ch4: route a recorded")
    out = {"det": {"route": summary(world), "frames": len(frames), "cube_size": plan.cube_ch4,
                   "surface_every": plan.surface_every}, "surface": {}}
    for m in METHODS:
        t, det = surface_per_frame(frames, plan.cube_ch4, m, plan.runs)
        out["surface"][m] = t
        out["det"][m] = det
        progress.step(f"ch4: {m} surface per frame")
    from sim.droplet import make_static_droplets
    from sim.scene_file import load_scene

    scene = load_scene("thesis")
    statics = make_static_droplets(list(scene.static_droplets), scene)
    out["statics"] = statics_budget(statics, plan.cube_ch4, plan.memory_budget_bytes)
    out["det"]["statics_fit"] = out["statics"]["fit"]
    progress.step("ch4: memory budget")
    return out
