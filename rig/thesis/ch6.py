"""Chapter 6: static droplets.

6.1, time until ready against the number of static droplets (1 to 20, and on to 1000): from the
specs (seeded radii and places on the level's floors, rig.bench_sim._specs) to droplets sunk in
by their contact angle and meshed. "thesis way": the thesis's normal search and step-wise
lowering, each droplet's cap extracted on its own with the octree at its default cube size (the
thesis meshed statics with the octree); "ours": the closed-form sink and the shared unit cap
(sim.droplet.static). The thesis's number is the wall time until the moving droplet moved
smoothly again, in seconds: a different stopwatch around the same work.

6.2, sink-in time of one static droplet near the first ramp (the thesis's set-up): the thesis's
method on the cached unit mesh, the same with the unit mesh extracted first (cache emptied), and
the closed form.

6.3, merging: route (d) (the cluster of 20) replayed with the thesis's merge and with ours
(momentum; route d has its own trace for it, driven anew: the droplet rolls on after a merge);
and 100 droplets: a 10 x 10 grid of small droplets on the top floor driven through
by the autopilot, with each merge. Reported: merges, water kept (radius against the volumes'
sum), the mean world step per sample.
"""
from __future__ import annotations

import dataclasses
import time

import numpy as np

from rig.thesis.measure import repeat, stat
from rig.thesis.record import new_world, route_samples, summary

SINK_SPOT = (14.0, 7.0)  # on floor_4, just before ramp_air's foot (y = 8)
SINK_RADIUS = 0.35
MERGES = ("thesis", "momentum")


def _ready(scene, specs, way: str):
    from sim.contact.clip import clip_to_cap
    from sim.droplet import make_static_droplets, tables
    from sim.droplet import static as static_mod
    from sim.surface import extract

    static_mod._unit_cap_mesh.cache_clear()
    tables.unit_sphere_mesh.cache_clear()
    if way == "thesis":
        statics = make_static_droplets(specs, scene, sink_method="thesis")
        meshes = [clip_to_cap(extract(s.balls(), s.default_cube_size(), "octree"), *s.contact_plane()) for s in statics]
    else:
        statics = make_static_droplets(specs, scene, sink_method="closed")
        meshes = [s.mesh() for s in statics]
    return sum(len(m.triangles) for m in meshes)


def statics_ready(plan, progress) -> tuple[dict, dict]:
    from rig.bench_sim import _specs
    from sim.scene_file import load_scene

    scene = load_scene("thesis")
    times, det = {"thesis": {}, "ours": {}}, {"thesis": {}, "ours": {}}
    for n in plan.static_counts:
        specs = _specs(scene, n, seed=n)
        for way in ("thesis", "ours"):
            det[way][str(n)] = _ready(scene, specs, way)
            runs = plan.runs if n < 200 else min(plan.runs, plan.big_runs)
            times[way][str(n)] = repeat(lambda specs=specs, way=way: _ready(scene, specs, way), runs)
        progress.step(f"ch6: {n} static droplets")
    return times, det


def sink_in(plan) -> tuple[dict, dict]:
    from sim.contact import sink_closed_form, sphere_volume
    from sim.droplet import tables
    from sim.droplet.static import sink_thesis
    from sim.scene_file import load_scene

    scene = load_scene("thesis")
    angle = scene.solid("floor_4").contact_angle
    vol = sphere_volume(SINK_RADIUS)
    r, zc = sink_thesis(vol, SINK_RADIUS, angle, "wyvill", 0.5)

    def cold():
        tables.unit_sphere_mesh.cache_clear()
        sink_thesis(vol, SINK_RADIUS, angle, "wyvill", 0.5)

    out = {"thesis_cached_mesh": repeat(lambda: sink_thesis(vol, SINK_RADIUS, angle, "wyvill", 0.5), plan.runs, 50),
           "thesis_with_mesh": repeat(cold, plan.runs, 5),
           "closed_form": repeat(lambda: sink_closed_form(vol, angle), plan.runs, 1000)}
    rc, _h, zcc = sink_closed_form(vol, angle)
    det = {"thesis_r": round(float(r), 12), "thesis_zc": round(float(zc), 12),
           "closed_r": round(float(rc), 12), "closed_zc": round(float(zcc), 12), "spot": list(SINK_SPOT)}
    return out, det


def _merge_result(world, r0: float, statics_r: list[float], step_times: list[float]) -> tuple[dict, dict]:
    merged = [e for e in world.events if e.kind == "merged"]
    by_name = dict(statics_r)
    water = r0 ** 3 + sum(by_name[e.subject] ** 3 for e in merged)
    det = {"merged": len(merged), "radius": round(float(world.droplet.radius), 9),
           "radius_from_volumes": round(water ** (1 / 3), 9), **summary(world)}
    return det, stat(step_times)


def merge20(merge: str, runs: int) -> tuple[dict, dict]:
    samples = route_samples("d", merge)
    times, det = [], None
    for _ in range(runs):
        world = new_world("d", "following", merge)
        r0 = world.droplet.radius
        statics = [(s.name, s.radius) for s in world.statics]
        t0 = time.perf_counter()
        for s in samples:
            world.step((s,))
        times.append((time.perf_counter() - t0) / len(samples))
        det, _ = _merge_result(world, r0, statics, [1.0])
    return det, stat(times)


def grid100_scene():
    """The thesis level with 100 droplets of radius 0.1 m in a 10 x 10 grid on floor_4."""
    from sim.scene import StaticDropletSpec
    from sim.scene_file import load_scene

    scene = load_scene("thesis")
    top = 3.0
    specs = [StaticDropletSpec(f"g{r * 10 + c:03d}", np.array([1.5 + 0.7 * c, 1.2 + 0.7 * r, top]), 0.1, "floor_4")
             for r in range(10) for c in range(10)]
    return dataclasses.replace(scene, static_droplets=tuple(specs))


def grid100_route():
    from rig.routes.catalog import Leg, Route

    legs = []
    for r in range(10):
        cols = range(9, -1, -1) if r % 2 == 0 else range(10)
        legs += [Leg((1.5 + 0.7 * c, 1.2 + 0.7 * r), ("near", 0.35), speed=0.8, timeout_s=20.0) for c in cols]
    return Route(name="grid100", chapter="6.3", description="through a 10 x 10 grid of droplets",
                 legs=tuple(legs), milestones=())


def merge100(merge: str, runs: int) -> tuple[dict, dict]:
    from rig.routes.autopilot import drive_world

    times, det = [], None
    for _ in range(runs):
        scene = grid100_scene()
        world = new_world("d", "following", merge, scene=scene)
        r0 = world.droplet.radius
        statics = [(s.name, s.radius) for s in world.statics]
        t0 = time.perf_counter()
        error = None
        try:
            drive_world(grid100_route(), world)
        except Exception as exc:  # a leg that times out ends the drive; the merges so far count
            error = type(exc).__name__
        times.append((time.perf_counter() - t0) / max(1, (world.sim_t_us or 0) // 5000))
        det, _ = _merge_result(world, r0, statics, [1.0])
        det["ended_by"] = error
    return det, stat(times)


def run(plan, progress) -> dict:
    out = {"det": {}}
    out["ready"], out["det"]["ready_triangles"] = statics_ready(plan, progress)
    out["sink"], out["det"]["sink"] = sink_in(plan)
    progress.step("ch6: sink-in")
    out["merge"] = {}
    for n in plan.merge_counts:
        for mode in MERGES:
            fn = merge20 if n == 20 else merge100
            det, t = fn(mode, (plan.merge_runs or plan.runs) if n == 20 else 1)
            out["merge"][f"{n}_{mode}"] = {"step": t, **det}
            out["det"][f"merge_{n}_{mode}"] = det
            progress.step(f"ch6: merge {n} {mode}")
    return out
