"""Chapter 7: resolution against surface time.

7.1, octree depth 2 to 8: one static droplet (drop_a, the one at the start of the level), its
cap sphere's metaball extracted with the octree at each maximum depth; a run is one extraction
of a fresh Balls (the thesis computed a static's surface once, at the start), several of them
per run at the shallow depths (DEPTH_INNER), the mean of them a run's value.
7.2, cube size 0.2 to 0.02 m: the moving droplet's surface on every frame of route (a) with
marching cubes (following movement, as the thesis's 7.2), mean per frame per run.
"""
from __future__ import annotations

import time

from rig.thesis.ch4 import surface_per_frame
from rig.thesis.measure import stat
from rig.thesis.record import record, summary

# extractions per run by depth: one shallow extraction takes under a millisecond, where a single
# reading on a loaded machine is mostly scheduling noise (a run's value is their mean)
DEPTH_INNER = {2: 20, 3: 20, 4: 10, 5: 5, 6: 2}


def octree_depths(plan, progress) -> tuple[dict, dict]:
    from sim.droplet import make_static_droplets
    from sim.fields import Balls
    from sim.scene_file import load_scene
    from sim.surface import extract, extract_with_stats

    scene = load_scene("thesis")
    spec = [s for s in scene.static_droplets if s.name == "drop_a"]
    b0 = make_static_droplets(spec, scene)[0].balls()

    def fresh():
        return Balls(b0.centers.copy(), b0.radii.copy(), b0.q.copy(), density=b0.density, threshold=b0.threshold)

    times, det = {}, {}
    for d in plan.depths:
        m, st = extract_with_stats(fresh(), None, "octree", max_depth=d)
        det[str(d)] = {"triangles": len(m.triangles), "work_bytes": st.work_bytes}
        inner = DEPTH_INNER.get(d, 1)
        vals = []
        for _ in range(plan.runs):
            balls = [fresh() for _ in range(inner)]
            t0 = time.perf_counter()
            for b in balls:
                extract(b, None, "octree", max_depth=d)
            vals.append((time.perf_counter() - t0) / inner)
        times[str(d)] = stat(vals)
        progress.step(f"ch7: octree depth {d}")
    return times, det


def cube_sizes(plan, progress) -> tuple[dict, dict]:
    world, frames = record("a", "following", plan.surface_every)
    times, det = {}, {"route": summary(world), "frames": len(frames)}
    for h in plan.cube_sizes:
        t, d = surface_per_frame(frames, h, "marching", plan.runs)
        times[str(h)] = t
        det[str(h)] = d
        progress.step(f"ch7: cube size {h}")
    return times, det


def run(plan, progress) -> dict:
    out = {"det": {}}
    out["depth"], out["det"]["depth"] = octree_depths(plan, progress)
    out["cube"], out["det"]["cube"] = cube_sizes(plan, progress)
    return out
