"""`droplet-rig bench movement | sinkin | statics`: the droplet's costs beside the thesis's.

- movement: one movement step of Following and of Interpolation (numba kernel in a compiled loop,
  and one call from Python), the NumPy reference of each as the peer, and the whole per-frame
  update of the moving droplet (movement, slope, frame, sink-in, ball layout).
- sinkin: one sink-in: the closed form, the thesis's normal search and step-wise lowering on a
  droplet mesh (numba and a NumPy peer), the search with its mesh extraction, and the moving
  droplet's frame with each method.
- statics: time until N static droplets stand sunk by their contact angle (and meshed) on the
  thesis level, N = 20, 100, 1000, radii and places from a seeded generator.

Times are medians of repeated runs (time.perf_counter; the benchmark is the only place a clock
is read).
"""
from __future__ import annotations

import argparse
import math
import statistics
import time

import numpy as np
from numba import njit

from rig.benchdoc import machine_line, update_section
from sim.contact import sink_by_normal_search, sink_closed_form, sphere_volume
from sim.contact.search import lower_step_by_step, match_height
from sim.movement import N_STATE, following_step, following_step_ref, interpolation_step, interpolation_step_ref

OMEGA, D_MAX = 12.0, 0.6
ALPHA, STEP, OPP, REFORM = math.radians(10), 1 / 60, math.radians(30), 0.15


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """No options beyond the common --quick and --no-write."""


def _median_time(fn, reps: int, inner: int = 1) -> float:
    """Median seconds per inner call of fn() over reps runs (one warm-up run first)."""
    fn()
    times = []
    for _ in range(reps):
        t0 = time.perf_counter()
        for _ in range(inner):
            fn()
        times.append((time.perf_counter() - t0) / inner)
    return statistics.median(times)


@njit(cache=True)
def _following_loop(n: int, dt: float) -> float:
    e = np.zeros(3)
    vt = np.zeros(3)
    v = np.zeros(3)
    for i in range(n):
        a = 0.001 * i
        v[0], v[1] = math.cos(a), math.sin(a)
        following_step(e, vt, v, dt, OMEGA, D_MAX)
    return e[0]


@njit(cache=True)
def _interpolation_loop(n: int, dt: float) -> float:
    s = np.zeros(N_STATE)
    s[0] = 1.0
    s[3] = 1.0
    w = np.zeros(3)
    for i in range(n):
        a = 0.002 * i
        w[0], w[1] = math.cos(a), math.sin(a)
        interpolation_step(s, w, True, dt, ALPHA, STEP, OPP, REFORM)
    return s[0]


def _fmt_us(seconds: float) -> str:
    return f"{seconds * 1e6:.3f}"


def _fmt_ms(seconds: float) -> str:
    return f"{seconds * 1e3:.3f}"


def bench_movement(quick: bool) -> str:
    from sim.droplet import MovingDroplet

    reps = 3 if quick else 9
    n = 20_000 if quick else 200_000
    rows = []
    for name, loop in (("following", _following_loop), ("interpolation", _interpolation_loop)):
        t_kernel = _median_time(lambda: loop(n, 0.005), reps) / n
        rows.append((f"{name}: numba kernel, compiled loop", t_kernel))
    e, vt, v = np.zeros(3), np.zeros(3), np.array([1.0, 0.2, 0.0])
    rows.append(("following: numba kernel, one call from Python",
                 _median_time(lambda: following_step(e, vt, v, 0.005, OMEGA, D_MAX), reps, 2000)))
    rows.append(("following: NumPy reference (peer)",
                 _median_time(lambda: following_step_ref(e, vt, v, 0.005, OMEGA, D_MAX), reps, 200)))
    s = np.zeros(N_STATE)
    s[0], s[3] = 1.0, 1.0
    w = np.array([0.0, 1.0, 0.0])
    rows.append(("interpolation: numba kernel, one call from Python",
                 _median_time(lambda: interpolation_step(s, w, True, 0.005, ALPHA, STEP, OPP, REFORM), reps, 2000)))
    rows.append(("interpolation: NumPy reference (peer)",
                 _median_time(lambda: interpolation_step_ref(s, w, True, 0.005, ALPHA, STEP, OPP, REFORM), reps, 200)))
    up = np.array([0.0, 0.0, 1.0])
    g = 9.80665 * np.array([math.sin(0.2), 0.0, -math.cos(0.2)])
    inputs = [(np.array([0.005 * i, 0.0, 0.5]), np.array([math.cos(0.01 * i), math.sin(0.01 * i), 0.0]))
              for i in range(4096)]
    for method in ("following", "interpolation"):
        d = MovingDroplet(np.array([0.0, 0.0, 0.5]), 0.5, method=method)
        state = {"i": 0}

        def frame(d=d, state=state):
            i = state["i"] = (state["i"] + 1) & 4095
            c, vel = inputs[i]
            d.advance(0.005, c, vel, up, 1.5, False, gravity=g)

        rows.append((f"{method}: whole droplet frame (MovingDroplet.advance: movement, slope, frame, sink-in)",
                     _median_time(frame, reps, 2000)))
    lines = ["## Droplet movement step", "",
             f"Command: `droplet-rig bench movement{' --quick' if quick else ''}`. Machine: {machine_line()}; "
             "medians of " + str(reps) + " runs; the machine was shared with other work while measuring.", "",
             "| what | time per step (us) |", "|---|---:|"]
    lines += [f"| {name} | {_fmt_us(t)} |" for name, t in rows]
    lines += ["| thesis, Following, on 2011 phones | 70-140 |", "| thesis, Interpolation, on 2011 phones | 10-40 |", ""]
    worst = {m: max(t for name, t in rows if name.startswith(m) and "numba" in name) for m in ("following", "interpolation")}
    verdict = ", ".join(f"{m} {_fmt_us(t)} us ({'reached' if t <= 5e-6 else 'NOT reached'})" for m, t in worst.items())
    lines.append(f"Goal: one movement step <= 5 us each: {verdict} (slowest numba row of each, the Python call included).")
    return "\n".join(lines)


def _numpy_match_height(vertices, normals, up, angle, tol):
    c = normals @ up / np.linalg.norm(normals, axis=1)
    sel = (c >= math.cos(min(angle + tol, math.pi))) & (c <= math.cos(max(angle - tol, 0.0)))
    return float((vertices[sel] @ up).mean()), int(sel.sum())


def _numpy_sink(volume, radius, vertices, normals, angle):
    up = np.array([0.0, 0.0, 1.0])
    height, _ = _numpy_match_height(vertices, normals, up, angle, math.radians(2))
    r, h = radius, 2.0 * radius
    while h > r * (1.0 - height):  # the same lowering, plain Python
        h *= 1.0 - 1.0 / 200
        r = volume / (math.pi * h * h) + h / 3.0
    return r, h - r


def bench_sinkin(quick: bool) -> str:
    from sim.droplet import MovingDroplet
    from sim.droplet.tables import surface_ratio, unit_sphere_mesh
    from sim.fields import Balls
    from sim.surface import extract

    reps = 3 if quick else 9
    angle = math.radians(80)
    r0 = 0.5
    vol = sphere_volume(r0)
    uv, un = unit_sphere_mesh("wyvill", 0.5)
    v, n = uv * r0, un
    up = np.array([0.0, 0.0, 1.0])
    rows = [("closed form (sim.contact.sink_closed_form)", _median_time(lambda: sink_closed_form(vol, angle), reps, 5000))]

    def thesis_numba():
        height, _ = match_height(v, n, np.zeros(3), up, angle, math.radians(2))
        return lower_step_by_step(vol, r0, height / r0, 200)

    rows.append((f"thesis method, numba: normal search over {len(v)} vertices + step-wise lowering", _median_time(thesis_numba, reps, 200)))
    rows.append(("thesis method, NumPy search + Python lowering (peer)", _median_time(lambda: _numpy_sink(vol, r0, v, n, angle), reps, 20)))
    rho = surface_ratio("wyvill", 0.5)
    balls = Balls(np.zeros((1, 3)), np.array([r0 / rho]), np.array([1.0]))

    def with_mesh():
        m = extract(balls, r0 / 8)
        return sink_by_normal_search(m.vertices, m.normals, np.zeros(3), up, angle, vol, r0)

    rows.append(("thesis method including the droplet's mesh extraction (8 cells per radius)", _median_time(with_mesh, reps, 5)))
    g = np.array([0.0, 0.0, -9.80665])
    inputs = [(np.array([0.001 * i, 0.0, r0]), angle + 0.001 * (i % 7)) for i in range(4096)]
    vel = np.array([0.2, 0.0, 0.0])
    for sink in ("closed", "thesis"):
        d = MovingDroplet(np.array([0.0, 0.0, r0]), r0, sink_method=sink)
        state = {"i": 0}

        def frame(d=d, state=state):
            i = state["i"] = (state["i"] + 1) & 4095
            c, a = inputs[i]
            d.advance(0.005, c, vel, up, a, False, gravity=g)

        rows.append((f"moving droplet, whole frame with sink-in every frame ({sink})", _median_time(frame, reps, 1000)))
    lines = ["## Sink-in by contact angle", "",
             f"Command: `droplet-rig bench sinkin{' --quick' if quick else ''}`. Machine: {machine_line()}; "
             f"droplet radius {r0} m, contact angle 80 deg; medians of {reps} runs; the machine was shared with other work.", "",
             "| what | time per sink-in (us) |", "|---|---:|"]
    lines += [f"| {name} | {_fmt_us(t)} |" for name, t in rows]
    lines += ["| thesis, static droplet, on 2011 phones | 13,000-21,000 |", ""]
    moving = max(t for name, t in rows if name.startswith("moving droplet"))
    worst = max(t for name, t in rows[:2])
    ok = max(moving, worst) <= 0.2e-3
    lines.append(f"Goal: one sink-in <= 0.2 ms, moving droplet included: {'reached' if ok else 'NOT reached'} "
                 f"(closed form and thesis method {_fmt_ms(worst)} ms at most, moving droplet frame {_fmt_ms(moving)} ms at most; "
                 "with a fresh mesh extraction the thesis method costs the extraction).")
    return "\n".join(lines)


def _specs(scene, count: int, seed: int):
    """count static droplet specs on the level's floors (seeded radii and places)."""
    from sim.scene import StaticDropletSpec

    rng = np.random.default_rng(seed)
    floors = [s for s in scene.solids if s.kind == "floor"]
    out = []
    for i in range(count):
        solid = floors[i % len(floors)]
        top = solid.center + solid.rotation[:, 2] * solid.half_extents[2]
        a, b = rng.uniform(-0.8, 0.8, size=2)
        pos = top + solid.rotation[:, 0] * a * solid.half_extents[0] + solid.rotation[:, 1] * b * solid.half_extents[1]
        out.append(StaticDropletSpec(f"s{i:04d}", pos, float(rng.uniform(0.15, 0.45)), solid.name))
    return out


def bench_statics(quick: bool) -> str:
    from sim.droplet import make_static_droplets, tables
    from sim.droplet import static as static_mod
    from sim.scene_file import load_scene

    scene = load_scene("thesis")
    reps = 3 if quick else 7
    counts = (20, 100) if quick else (20, 100, 1000)

    def ready(specs, sink, mesh, own):
        static_mod._unit_cap_mesh.cache_clear()
        tables.unit_sphere_mesh.cache_clear()
        statics = make_static_droplets(specs, scene, sink_method=sink)
        if mesh:
            for s in statics:
                s.mesh(s.default_cube_size() if own else None)
        return statics

    rows = []
    for n in counts:
        specs = _specs(scene, n, seed=n)
        row = [n]
        for sink, mesh, own in (("closed", False, False), ("thesis", False, False), ("closed", True, False),
                                ("thesis", True, False), ("closed", True, True)):
            if own and n > 100:
                row.append(None)
                continue
            r = max(1, reps if n <= 100 else 3)
            row.append(_median_time(lambda: ready(specs, sink, mesh, own), r))
        rows.append(row)
    lines = ["## Static droplets ready", "",
             f"Command: `droplet-rig bench statics{' --quick' if quick else ''}`. Machine: {machine_line()}; "
             "static droplets of radius 0.15-0.45 m (seeded) on the thesis level's four floors (contact angles 70, 85, "
             "95, 100 deg); from the specs to droplets sunk by their contact angle, then with every mesh; caches "
             "emptied before each run; medians; the machine was shared with other work.", "",
             "| droplets | sunk, closed form (ms) | sunk, thesis method (ms) | + meshes, closed (ms) | + meshes, thesis (ms) "
             "| + meshes each extracted on its own (peer, ms) |", "|---:|---:|---:|---:|---:|---:|"]
    for n, *ts in rows:
        lines.append(f"| {n} | " + " | ".join("-" if t is None else _fmt_ms(t) for t in ts) + " |")
    lines += ["| 20, thesis on 2011 phones | | | 12,000-21,000 | | |", ""]
    by_n = {row[0]: max(t for t in row[3:5] if t is not None) for row in rows}
    goal = [f"20: {_fmt_ms(by_n[20])} ms (goal 50 ms, {'reached' if by_n[20] <= 0.05 else 'NOT reached'})"]
    if 1000 in by_n:
        goal.append(f"1000: {by_n[1000]:.3f} s (goal 1 s, {'reached' if by_n[1000] <= 1.0 else 'NOT reached'})")
    lines.append("Goal, with meshes (the slower sink method): " + "; ".join(goal) + ". The default meshes are scaled "
                 "copies of one extracted unit cap per contact angle (resolution proportional to size makes them "
                 "exact copies); the last column extracts every droplet instead.")
    return "\n".join(lines)


BENCHES = {"movement": bench_movement, "sinkin": bench_sinkin, "statics": bench_statics}


def run(args: argparse.Namespace) -> int:
    """Run the benchmark args.bench, print its section, write it unless --no-write."""
    name = args.bench
    text = BENCHES[name](bool(getattr(args, "quick", False)))
    print(text)
    if not getattr(args, "no_write", False):
        update_section(name, text)
    return 0
