"""`droplet-rig bench surface`: our extraction against full-grid peers on the same field.

In one process and interleaved (each repetition runs every contender once, in a new seeded random order):
- ours: sim.surface.extract (surface-following marching cubes over bricks, method="marching",
  normals from the analytic field), with its default threads and on one thread;
- numba full-grid field (each ball added only inside its support, float32) + VTK
  vtkFlyingEdges3D with ComputeNormals on;
- the same grid + scikit-image marching_cubes (Lewiner), which returns normals too;
- the octree (sim.surface.extract method="octree") at depths 2 to 8.
Field: Wyvill, R = 1, q = 1, T0 = 0.5 (the anchors note's set-up). Beside the anchors note's three
workloads, seeded random clusters of 3 to 40 overlapping balls (radii 0.6 to 1, q 0.8 to 1.2),
the worst case of the brick flood (many balls reaching each brick), against VTK alone.
Peak extra memory: ours by explicit accounting of the work buffers (ExtractStats.work_bytes),
VTK: the float32 grid it needs (explicit; VTK's own
buffers are not visible from Python, so this is a lower bound); scikit-image: tracemalloc peak
(the grid included).
"""
from __future__ import annotations

import gc
import math
import time
import tracemalloc

import numpy as np
from numba import njit

from sim.fields import Balls
from sim.fields.density import density
from sim.surface import extract, extract_with_stats
from sim.surface.bricks import BRICK
from sim.surface.regions import PARALLEL_MIN_CELLS

CUBE_SIZES = (0.2, 0.1, 0.075, 0.05, 0.03, 0.02)
QUICK_CUBE_SIZES = (0.1, 0.05)
CLUSTER_BALLS = (3, 13, 40)
CLUSTER_CUBE_SIZES = (0.1, 0.08, 0.05, 0.03, 0.02)
QUICK_CLUSTERS = ((40, 0.1),)
DEPTHS = (2, 3, 4, 5, 6, 7, 8)
QUICK_DEPTHS = (3, 5)


def workloads() -> list[tuple[str, Balls]]:
    """The three workloads of the anchors note (20 balls: seeded, in a 3 x 3 x 1 box)."""
    rng = np.random.default_rng(2012)
    return [
        ("1 ball", Balls(np.zeros((1, 3)), np.ones(1), np.ones(1))),
        ("2 balls 0.8 apart", Balls(np.array([[0.0, 0, 0], [0.8, 0, 0]]), np.ones(2), np.ones(2))),
        ("20 balls 3x3x1", Balls(rng.uniform([0, 0, 0], [3, 3, 1], (20, 3)), np.ones(20), np.ones(20))),
    ]


def cluster(n: int, seed: int = 2012) -> Balls:
    """n overlapping balls (radii 0.6 to 1, q 0.8 to 1.2, Wyvill) with seeded random centres in a
    cube whose side grows as n^(1/3), so that each ball overlaps a few others."""
    rng = np.random.default_rng(seed + n)
    side = 0.9 * n ** (1.0 / 3.0)
    return Balls(rng.uniform(-0.5 * side, 0.5 * side, (n, 3)), rng.uniform(0.6, 1.0, n),
                 rng.uniform(0.8, 1.2, n))


@njit(cache=True)
def grid_field(kind, packed, origin, h, shape):
    """Float32 grid (nx, ny, nz) of the field at origin + h * (i, j, k): each ball is added only
    over the grid points inside its support."""
    out = np.zeros((shape[0], shape[1], shape[2]), np.float32)
    for b in range(packed.shape[0]):
        reach = math.sqrt(packed[b, 5])
        lo = np.empty(3, np.int64)
        hi = np.empty(3, np.int64)
        for a in range(3):
            lo[a] = max(0, int(math.ceil((packed[b, a] - reach - origin[a]) / h)))
            hi[a] = min(shape[a] - 1, int(math.floor((packed[b, a] + reach - origin[a]) / h)))
        for i in range(lo[0], hi[0] + 1):
            dx = origin[0] + i * h - packed[b, 0]
            for j in range(lo[1], hi[1] + 1):
                dy = origin[1] + j * h - packed[b, 1]
                dxy = dx * dx + dy * dy
                if dxy >= packed[b, 5]:
                    continue
                for k in range(lo[2], hi[2] + 1):
                    dz = origin[2] + k * h - packed[b, 2]
                    dd = dxy + dz * dz
                    if dd < packed[b, 5]:
                        out[i, j, k] += packed[b, 4] * density(kind, dd * packed[b, 3])
    return out


def grid_box(balls: Balls, h: float):
    """Origin and shape of the peers' grid: the supports' box plus one cell."""
    s = balls.support_radii()[:, None]
    lo = (balls.centers - s).min(axis=0) - h
    hi = (balls.centers + s).max(axis=0) + h
    shape = np.ceil((hi - lo) / h).astype(np.int64) + 1
    return lo, shape


def run_vtk(balls: Balls, h: float):
    """Full-grid field + vtkFlyingEdges3D with normals: returns (triangles, extra bytes)."""
    from vtkmodules.util.numpy_support import numpy_to_vtk
    from vtkmodules.vtkCommonDataModel import vtkImageData
    from vtkmodules.vtkFiltersCore import vtkFlyingEdges3D

    origin, shape = grid_box(balls, h)
    grid = grid_field(balls.kind, balls.packed(), origin, h, shape)
    image = vtkImageData()
    image.SetDimensions(int(shape[2]), int(shape[1]), int(shape[0]))  # VTK: x fastest
    image.SetSpacing(h, h, h)
    image.GetPointData().SetScalars(numpy_to_vtk(grid.ravel(), deep=0))
    fe = vtkFlyingEdges3D()
    fe.SetInputData(image)
    fe.SetValue(0, balls.threshold)
    fe.ComputeNormalsOn()
    fe.ComputeGradientsOff()
    fe.ComputeScalarsOff()
    fe.Update()
    return fe.GetOutput().GetNumberOfPolys(), grid.nbytes


def run_skimage(balls: Balls, h: float):
    """Full-grid field + skimage.measure.marching_cubes (Lewiner, normals): (triangles, bytes)."""
    from skimage.measure import marching_cubes

    origin, shape = grid_box(balls, h)
    grid = grid_field(balls.kind, balls.packed(), origin, h, shape)
    verts, faces, normals, _ = marching_cubes(grid, level=balls.threshold, spacing=(h, h, h))
    return len(faces), grid.nbytes


def run_ours(balls: Balls, h: float, threads: int | None = None):
    mesh, stats = extract_with_stats(balls, h, threads=threads)
    return len(mesh.triangles), stats.work_bytes


def run_octree(balls: Balls, depth: int):
    mesh, stats = extract_with_stats(balls, None, method="octree", max_depth=depth)
    return len(mesh.triangles), stats.work_bytes


def _measure(contenders: dict, reps_budget_s: float, min_reps: int, max_reps: int) -> dict:
    """Median ms of each contender, interleaved in a seeded random order; plus triangles and bytes."""
    names = list(contenders)
    first = {}
    for name in names:  # warm-up run (also sizes the repetitions)
        t = time.perf_counter()
        first[name] = contenders[name]()
        first[name] = (*first[name], time.perf_counter() - t)
    slowest = max(v[2] for v in first.values())
    reps = int(min(max_reps, max(min_reps, reps_budget_s / max(slowest, 1e-6))))
    times = {name: [] for name in names}
    # a new seeded order each repetition: with a fixed rotation each contender would always run
    # after the same one (and inherit its cache state: skimage's big arrays cost the next ~20%)
    rng = np.random.default_rng(2012)
    # the garbage collector off while timing, as timeit does: its passes (every ~700 allocations,
    # and then over every object of the process) would land on whichever contender ran then
    gc.collect()
    gc.disable()
    try:
        for _rep in range(reps):
            order = [names[i] for i in rng.permutation(len(names))]
            for name in order:
                t = time.perf_counter()
                contenders[name]()
                times[name].append(time.perf_counter() - t)
    finally:
        gc.enable()
    return {name: dict(ms=1e3 * float(np.median(times[name])), tris=first[name][0], bytes=first[name][1],
                       reps=reps) for name in names}


def _skimage_peak(balls: Balls, h: float) -> int:
    tracemalloc.start()
    try:
        run_skimage(balls, h)
        return tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()


GOALS_MS = {("1 ball", 0.075): 0.15, ("1 ball", 0.02): 1.5, ("20 balls 3x3x1", 0.075): 1.5,
            ("20 balls 3x3x1", 0.02): 15.0}


def _goal_lines(rows) -> list[str]:
    """The issue's absolute goals against the bricks times of this run (reached or not)."""
    out = []
    for name, h, res, _, _ in rows:
        goal = GOALS_MS.get((name, h))
        if goal is not None:
            ms, ms1 = res["bricks"]["ms"], res["bricks1"]["ms"]
            out.append(f"Goal {name} h = {h}: <= {goal} ms; bricks {ms:.3f} ms: "
                       f"{'reached' if ms <= goal else 'not reached'} (one thread {ms1:.3f} ms: "
                       f"{'reached' if ms1 <= goal else 'not reached'}).")
    return out


def _kib(n: int) -> str:
    return f"{n / 1024:.0f} KiB" if n < 10 * 1024 * 1024 else f"{n / 1024 / 1024:.1f} MiB"


def _peer_rows(sizes, budget, min_reps, max_reps):
    """The anchors note's workloads against VTK and scikit-image: (rows, table lines)."""
    rows = []
    lines = ["| workload | h | grid | bricks ms | bricks 1 thread ms | VTK flying edges ms | skimage ms | "
             "VTK / bricks | VTK / bricks 1 thread | triangles bricks / VTK / skimage | "
             "extra memory bricks / VTK grid / skimage peak | bricks / grid |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for name, balls in workloads():
        for h in sizes:
            res = _measure({
                "bricks": lambda b=balls, h=h: run_ours(b, h),
                "bricks1": lambda b=balls, h=h: run_ours(b, h, threads=1),
                "vtk": lambda b=balls, h=h: run_vtk(b, h),
                "skimage": lambda b=balls, h=h: run_skimage(b, h),
            }, budget, min_reps, max_reps)
            _, shape = grid_box(balls, h)
            grid_bytes = int(np.prod(shape)) * 4
            peak = _skimage_peak(balls, h)
            ratio = res["vtk"]["ms"] / res["bricks"]["ms"]
            rows.append((name, h, res, ratio, grid_bytes))
            lines.append(
                f"| {name} | {h} | {'x'.join(map(str, shape))} | {res['bricks']['ms']:.3f} | "
                f"{res['bricks1']['ms']:.3f} | {res['vtk']['ms']:.3f} | {res['skimage']['ms']:.3f} | "
                f"{ratio:.2f}x | {res['vtk']['ms'] / res['bricks1']['ms']:.2f}x | "
                f"{res['bricks']['tris']} / {res['vtk']['tris']} / {res['skimage']['tris']} | "
                f"{_kib(res['bricks']['bytes'])} / {_kib(grid_bytes)} / {_kib(peak)} | "
                f"{res['bricks']['bytes'] / grid_bytes:.2f} |")
            print(lines[-1], flush=True)
    return rows, lines


def _cluster_rows(cases, budget, min_reps, max_reps):
    """The random clusters against VTK: (rows (balls, h, grid points, VTK / ours), table lines)."""
    rows = []
    lines = ["| balls | h | grid | points | bricks ms | bricks 1 thread ms | VTK flying edges ms | "
             "VTK / bricks | VTK / bricks 1 thread | goal |", "|---|---|---|---|---|---|---|---|---|---|"]
    for n, h in cases:
        balls = cluster(n)
        res = _measure({"bricks": lambda b=balls, h=h: run_ours(b, h),
                        "bricks1": lambda b=balls, h=h: run_ours(b, h, threads=1),
                        "vtk": lambda b=balls, h=h: run_vtk(b, h)}, budget, min_reps, max_reps)
        _, shape = grid_box(balls, h)
        points = int(np.prod(shape))
        ratio = res["vtk"]["ms"] / res["bricks"]["ms"]
        goal = 3.0 if points >= 1_000_000 else 1.5
        rows.append((n, h, points, ratio, goal))
        lines.append(f"| {n} | {h} | {'x'.join(map(str, shape))} | {points:,} | {res['bricks']['ms']:.3f} | "
                     f"{res['bricks1']['ms']:.3f} | {res['vtk']['ms']:.3f} | {ratio:.2f}x | "
                     f"{res['vtk']['ms'] / res['bricks1']['ms']:.2f}x | "
                     f"{goal:.1f}x {'reached' if ratio >= goal else 'not reached'} |")
        print(lines[-1], flush=True)
    return rows, lines


def _octree_lines(depths, budget, max_reps):
    tree = ["| workload | depth | leaf cube | octree ms | triangles | extra memory |", "|---|---|---|---|---|---|"]
    for name, balls in workloads():
        s = balls.support_radii()[:, None]
        extent = float(np.max((balls.centers + s).max(axis=0) - (balls.centers - s).min(axis=0)))
        for depth in depths:
            res = _measure({"octree": lambda b=balls, d=depth: run_octree(b, d)}, budget / 2, 3, max_reps)["octree"]
            tree.append(f"| {name} | {depth} | {extent / 2**depth:.4f} | {res['ms']:.3f} | {res['tris']} | "
                        f"{_kib(res['bytes'])} |")
            print(tree[-1], flush=True)
    return tree


SETUP = [
    "Field: Wyvill, R = 1, q = 1, T0 = 0.5. Peers: numba full-grid float32 field (each ball only",
    "inside its support) + VTK vtkFlyingEdges3D (normals on) or + scikit-image marching_cubes (Lewiner).",
    "Ours: surface-following marching cubes (sim.surface.extract), vertices refined onto the",
    "analytic surface, analytic normals; \"bricks\": the default method=\"marching\" (sim.surface.bricks, the flood over",
    f"bricks of {BRICK}^3 cells, dense corner values per brick from the balls reaching it, vertex ids shared",
    "through per-face records; two threads, each flooding one half of space (cut across x, y or z at the brick",
    "plane that best halves the estimated surface) into its own rows of one set of mesh buffers, on surfaces of at least",
    f"{PARALLEL_MIN_CELLS} estimated cells (the area of the union of the balls' iso-spheres over h^2), as",
    "extract() does by default on a machine with two cores; brick corners in float32, as the peers' grids;",
    "\"bricks 1 thread\": the same with threads=1).",
    "VTK runs on one thread (the wheel's default Sequential backend, as in the anchors note). Memory: ours by explicit accounting of",
    "the work buffers (brick and edge-line tables, the face records in use at once, centre list,",
    "per-brick scratch, with two threads both regions' tables and scratch and the join's seam table,",
    "spare mesh capacity, ball index); VTK: its float32 grid (a lower",
    "bound); skimage: tracemalloc peak. Triangle counts differ: ours adds a centre vertex to strongly",
    "bent loops at coarse cube sizes.",
]


def _summary(rows, clusters) -> list[str]:
    worst = min(r[3] for r in rows)
    worst1 = min(r[2]["vtk"]["ms"] / r[2]["bricks1"]["ms"] for r in rows)
    reached3 = [f"{r[0]} {r[1]}" for r in rows if r[3] >= 3.0]
    goals = _goal_lines(rows)
    lean = [f"{r[0]} {r[1]}" for r in rows if r[2]["bricks"]["bytes"] <= 0.25 * r[4]]
    goals.append(f"Goal extra memory <= 1/4 of the float32 grid: bricks within it on {len(lean)} of {len(rows)} "
                 f"workloads ({', '.join(lean) or 'none'}).")
    missed = [f"{n} balls at {h} ({ratio:.2f}x)" for n, h, _, ratio, goal in clusters if ratio < goal]
    return [f"Slowest ratio VTK / ours in this run: bricks {worst:.2f}x, bricks on one thread {worst1:.2f}x "
            f"(goal: 3x on every workload; reached on {len(reached3)} of {len(rows)}: {', '.join(reached3) or 'none'}).",
            *goals,
            f"Clusters (goal: 1.5x VTK, 3x on grids of a million points or more): reached on "
            f"{len(clusters) - len(missed)} of {len(clusters)}" + (f"; missed: {', '.join(missed)}." if missed else ".")]


def run(args) -> int:
    """Run the benchmark, print the tables and (unless --no-write) update docs/benchmarks.md."""
    import rig.benchdoc as benchdoc

    quick = bool(getattr(args, "quick", False))
    sizes = QUICK_CUBE_SIZES if quick else CUBE_SIZES
    cases = QUICK_CLUSTERS if quick else [(n, h) for n in CLUSTER_BALLS for h in CLUSTER_CUBE_SIZES]
    budget, min_reps, max_reps = (0.2, 3, 10) if quick else (1.0, 5, 60)
    extract(workloads()[0][1], 0.1)  # load the kernels before timing
    rows, lines = _peer_rows(sizes, budget, min_reps, max_reps)
    clusters, cluster_lines = _cluster_rows(cases, budget, min_reps, max_reps)
    tree = _octree_lines(QUICK_DEPTHS if quick else DEPTHS, budget, max_reps)
    command = "droplet-rig bench surface" + (" --quick" if quick else "")
    doc = "\n".join([
        "## surface: metaball surface extraction (ms per surface, with normals)", "",
        f"`{command}` on {benchdoc.machine_line()}. Medians of interleaved repetitions in one process",
        "(garbage collector off while timing, as timeit); the machine was shared with other jobs, so",
        "absolute times vary; the ratios come from the same run.", *SETUP, "", *lines, "",
        "Seeded random clusters (`rig.bench_surface.cluster(n)`: n balls, radii 0.6 to 1, q 0.8 to 1.2, centres in a cube of side",
        "0.9 n^(1/3)), against VTK:", "", *cluster_lines, "", *_summary(rows, clusters), "",
        "Octree (the thesis's, split while a cube may hold surface, leaves at the maximum depth):", "", *tree,
    ])
    print(f"slowest VTK/ours ratio bricks {min(r[3] for r in rows):.2f}x")
    if not getattr(args, "no_write", False):
        path = benchdoc.update_section("surface", doc)
        print(f"wrote {path}")
    return 0
