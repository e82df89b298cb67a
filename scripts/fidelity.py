"""Worst of each water invariant (sim.invariants) per thesis route and movement method.

python scripts/fidelity.py [--fps 30] [--routes abcd] [--methods following,interpolation]
Steps each route's bundled trace sample by sample with the substep probe on, measures every
rendered frame (every 1/fps s of device time), prints one line per route and method.
"""
from __future__ import annotations

import argparse
import sys
import time

from rig.routes.catalog import ROUTES
from rig.routes.replay import trace_samples
from sim.world import World

try:
    from sim.invariants import Monitor
except ImportError:  # pragma: no cover
    Monitor = None


def run(route: str, method: str, fps: float, substeps: bool = True, merge: str | None = None):
    r = ROUTES[route]
    kw = {} if merge is None else {"merge": merge}
    world = World.from_scene(r.scene, method=method, **kw)
    mon = Monitor()
    if substeps:
        world.probe = mon.substep
    period = int(round(1e6 / fps))
    next_us = None
    from rig.sources import route_trace

    for s in trace_samples(route_trace(route, merge or "thesis")):
        if next_us is None:
            next_us = s.t_us
        while s.t_us > next_us:
            mon.frame(world)
            next_us += period
        world.step((s,))
    mon.frame(world)
    return world, mon


def main(argv=None) -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--fps", type=float, default=30.0)
    ap.add_argument("--routes", default="abcd")
    ap.add_argument("--methods", default="following,interpolation")
    ap.add_argument("--merge", default=None)
    a = ap.parse_args(argv)
    print("| route | method | volume | (volume before the fit) | mesh depth | body depth | water | frames |")
    print("|---|---|---|---|---|---|---|---|")
    for route in a.routes:
        for method in a.methods.split(","):
            t0 = time.perf_counter()
            _world, mon = run(route, method, a.fps, merge=a.merge)
            w = mon.worst
            def f(k, w=w):
                x = w[k]
                return f"{x.value:.3g}" + ("" if x.t_us is None or x.value == 0 else f" @{x.t_us / 1e6:.2f}s")
            raw = f('volume_raw') if 'volume_raw' in w and w['volume_raw'].t_us is not None else "-"
            print(f"| {route} | {method} | {f('volume')} | {raw} | {f('mesh_depth')} | {f('body_depth')} | {f('water')} | "
                  f"{mon.frames} ({time.perf_counter() - t0:.0f} s) |", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
