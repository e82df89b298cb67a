"""Repeated runs, the plan of a run, and the progress bar.

A measurement is run `plan.runs` times (10 by default, as the thesis); `stat(values)` keeps the
runs with their mean and sample standard deviation (n - 1, the thesis's stddev: Table 4.1's
1.5401 is that of its ten runs). Times are read with time.perf_counter here and in the chapter
modules only (the bench is the one place a clock is read).
"""
from __future__ import annotations

import statistics
import sys
import time
from dataclasses import dataclass, field


@dataclass
class Plan:
    """What one `bench thesis` run measures; `quick` shrinks every sweep."""

    quick: bool = False
    runs: int = 10
    only: tuple[str, ...] = ("ch4", "ch5", "ch6", "ch7", "ch8")
    frame_every: int = 16            # route samples (200 Hz) per frame in ch. 8: a frame is 80 ms
    surface_every: int = 16          # route (a) samples between the frames whose surface ch. 4, 7 time
    cube_ch4: float = 0.1            # m, the moving droplet's cube size in chapter 4 (radius 0.5 m)
    cube_sizes: tuple[float, ...] = (0.2, 0.15, 0.1, 0.075, 0.05, 0.03, 0.02)
    depths: tuple[int, ...] = (2, 3, 4, 5, 6, 7, 8)
    static_counts: tuple[int, ...] = tuple(range(1, 21)) + (50, 100, 200, 500, 1000)
    merge_counts: tuple[int, ...] = (20, 100)
    merge_runs: int | None = None    # replays of the 20-droplet route (d) (None: runs); quick: 1
    memory_budget_bytes: int = 4 << 20
    big_runs: int = 3                # runs for 200 static droplets and more (1000 octree caps take ~45 s)
    extra: dict = field(default_factory=dict)

    @classmethod
    def make(cls, quick: bool, runs: int | None, only=None) -> Plan:
        p = cls(quick=quick)
        if quick:
            p.runs = 3
            p.frame_every = 8
            p.big_runs = 2
            p.surface_every = 64
            p.cube_sizes = (0.2, 0.1, 0.05)
            p.depths = (2, 3, 4, 5, 6)
            p.static_counts = (1, 2, 5, 10, 20, 100)
            p.merge_counts = (20,)
            p.merge_runs = 1
        if runs is not None:
            p.runs = max(2, int(runs))
        if only:
            p.only = tuple(only)
        return p


def stat(values) -> dict:
    """{"mean", "std", "runs"} of a list of numbers (std 0 for a single run)."""
    v = [float(x) for x in values]
    return {"mean": statistics.fmean(v), "std": statistics.stdev(v) if len(v) > 1 else 0.0, "runs": v}


def repeat(fn, runs: int, inner: int = 1) -> dict:
    """stat of the seconds one fn() call takes, over `runs` runs of `inner` calls each, after
    one warm-up call (compiles)."""
    fn()
    out = []
    for _ in range(runs):
        t0 = time.perf_counter()
        for _ in range(inner):
            fn()
        out.append((time.perf_counter() - t0) / inner)
    return stat(out)


def ms(s: dict) -> dict:
    """A stat in seconds as milliseconds."""
    return {"mean": s["mean"] * 1e3, "std": s["std"] * 1e3, "runs": [x * 1e3 for x in s["runs"]]}


class Progress:
    """A one-line progress bar on stderr: [#####.....] done/total  label  elapsed."""

    def __init__(self, total: int, stream=None, width: int = 30):
        self.total, self.done, self.width = max(1, total), 0, width
        self.stream = stream or sys.stderr
        self.t0 = time.perf_counter()

    def step(self, label: str, n: int = 1) -> None:
        self.done = min(self.total, self.done + n)
        fill = int(self.width * self.done / self.total)
        el = time.perf_counter() - self.t0
        self.stream.write(f"\r[{'#' * fill}{'.' * (self.width - fill)}] {self.done}/{self.total} "
                          f"{el:6.1f} s  {label[:48]:<48}")
        self.stream.flush()

    def close(self) -> None:
        self.stream.write("\n")
        self.stream.flush()
