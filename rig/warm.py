"""Warm the numba on-disk caches, so that the first call in a fresh process does not compile.

`make setup` runs `python -m rig.warm`. Each module listed defines `warm() -> None` that calls
its kernels once on small inputs (with `cache=True` they land in __pycache__).
"""
from __future__ import annotations

import importlib
import sys
import time

WARM_MODULES = ["sim.fields", "sim.surface", "sim.shape", "sim.world"]


def main() -> int:
    for name in WARM_MODULES:
        try:
            module = importlib.import_module(name)
        except ModuleNotFoundError as exc:
            if exc.name is not None and name.startswith(exc.name):
                continue
            raise
        warm = getattr(module, "warm", None)
        if warm is None:
            continue
        t0 = time.perf_counter()
        warm()
        print(f"warm: {name} ready in {time.perf_counter() - t0:.1f} s", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
