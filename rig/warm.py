"""Fill numba's on-disk cache, so that the first frame of a fresh process compiles nothing.

`python -m rig.warm [--for run|all] [--jobs N]`: `make demo` warms `run` (what `droplet-rig run`
compiles: the brick flood on one and two threads, the physics, the droplet, the world's frame);
`make test` warms `all` (also every density and the octree). The targets run in phases; within a
phase in up to N worker processes (default: one per core, at most two), the longest first.
Phase 1 splits the kernels into sets that call nothing of each other, so no kernel is compiled
twice; a later phase calls them and finds them in the cache. Prints the time of each target.
"""
from __future__ import annotations

import argparse
import os
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from multiprocessing import get_context


def _fields() -> None:
    from sim.fields import warm

    warm()


def _surface_threads() -> None:
    import numpy as np

    from sim.fields import Balls
    from sim.surface import PointTransform, extract

    balls = Balls(np.array([[0.0, 0.0, 0.0], [0.7, 0.0, 0.0]]), np.ones(2), np.ones(2))
    extract(balls, 0.25, threads=1)
    extract(balls, 0.25, threads=1, transform=PointTransform.affine(np.eye(3) * 1.1, (0.1, 0.0, 0.0)))
    extract(balls, 0.25, threads=2)


def _surface_octree() -> None:
    import numpy as np

    from sim.fields import Balls
    from sim.surface import extract

    extract(Balls(np.array([[0.0, 0.0, 0.0], [0.7, 0.0, 0.0]]), np.ones(2), np.ones(2)), 0.25, method="octree")


def _physics() -> None:
    from sim.physics import warm

    warm()


def _shape_tables() -> None:
    """Yu's map, its volume table and the following technique's volume table (no surface)."""
    import numpy as np

    from sim.droplet.tables import following_table
    from sim.shape import map_points, volume_table, yu_params

    volume_table()
    map_points(yu_params(np.zeros(3), np.eye(3), 1.0, 0.3), np.zeros((2, 3)))
    following_table("wyvill", 0.5)


def _droplets() -> None:
    """The moving droplet's step kernels of both methods and sink-ins, and the droplets' meshes
    (the thesis's sink-in searches an extracted sphere: after the surface engine is cached)."""
    from sim.droplet import warm

    warm()


def _world() -> None:
    """A few substeps and a frame of the thesis level, as `droplet-rig run` does them."""
    import numpy as np

    from sim.world import World

    world = World.from_scene("thesis")
    for k in range(3):
        world.step_one(1000 * (k + 1), np.array([0.05, 0.0, -1.0]) / np.hypot(0.05, 1.0))
    world.meshes()


# Phases run one after the other; the targets of a phase in parallel. Phase 1 holds kernels that
# call nothing of each other (the brick flood, the longest chain, first; the octree's cell flood
# and the rest beside it), so no kernel is compiled twice; phase 2 calls them and finds them in
# the cache.
# name -> (function, phase, in the `run` set)
TARGETS = {
    "sim.surface (one and two threads)": (_surface_threads, 1, True),
    "sim.physics": (_physics, 1, True),
    "sim.shape tables": (_shape_tables, 1, True),
    "sim.fields (every density)": (_fields, 1, False),
    "sim.surface (octree)": (_surface_octree, 1, False),
    "sim.droplet": (_droplets, 2, True),
    "sim.world (a frame of the thesis level)": (_world, 2, True),
}


def _run_target(name: str) -> tuple[str, float]:
    t0 = time.perf_counter()
    TARGETS[name][0]()
    return name, time.perf_counter() - t0


def warm(which: str = "all", jobs: int | None = None) -> dict[str, float]:
    """Run the warm targets of `which` ("run" or "all") in `jobs` processes; seconds per target."""
    jobs = max(1, jobs or min(2, os.cpu_count() or 1))
    done: dict[str, float] = {}
    for phase in sorted({ph for _, ph, _ in TARGETS.values()}):
        names = [n for n, (_, ph, in_run) in TARGETS.items() if ph == phase and (which == "all" or in_run)]
        if jobs == 1 or len(names) == 1:
            done.update(_run_target(n) for n in names)
            continue
        # spawn: a fresh interpreter per worker (no fork of a process with numba threads running)
        with ProcessPoolExecutor(min(jobs, len(names)), mp_context=get_context("spawn")) as pool:
            done.update(pool.map(_run_target, names))
    return done


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m rig.warm", description=__doc__.splitlines()[0])
    parser.add_argument("--for", dest="which", choices=("run", "all"), default="all",
                        help="warm what `droplet-rig run` uses, or everything the tests use (default)")
    parser.add_argument("--jobs", type=int, default=None, help="worker processes (default: cores, at most 2)")
    args = parser.parse_args(argv)
    t0 = time.perf_counter()
    for name, seconds in warm(args.which, args.jobs).items():
        print(f"warm: {name} ready in {seconds:.1f} s", file=sys.stderr)
    print(f"warm: {args.which} ready in {time.perf_counter() - t0:.1f} s (wall)", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
