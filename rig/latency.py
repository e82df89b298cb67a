"""Where a sample's time goes on its way from the serial line to the screen, stage by stage.

The link stamps each frame when its bytes were read and when the decoder gave it (host
monotonic clock, ns); the session stamps when the world was stepped with it, when the first mesh
that includes it was ready and when the first frame that shows it was drawn. `Latency` keeps
those per sample, the cost of each stage per call, and summarises them as {p50, p99, max} in ms
for `droplet-rig run --report` and `droplet-rig replay --report`.

These are wall-clock measurements of the host (the simulation itself never reads a clock).
"""
from __future__ import annotations

import json
import math
import time
from dataclasses import dataclass, field
from pathlib import Path

STAGES = ("parse", "sim", "surface", "render", "sample_to_mesh", "sample_to_frame")


def now_ns() -> int:
    """The host's monotonic clock (ns), the one every stamp uses."""
    return time.perf_counter_ns()


def summary(values_ms: list[float]) -> dict:
    """{p50, p99, max, n} of durations in ms (nearest-rank percentiles); nulls when empty."""
    if not values_ms:
        return {"p50": None, "p99": None, "max": None, "n": 0}
    ordered = sorted(values_ms)

    def rank(p: float) -> float:
        return ordered[max(0, min(len(ordered) - 1, math.ceil(p * len(ordered)) - 1))]

    return {"p50": round(rank(0.50), 4), "p99": round(rank(0.99), 4), "max": round(ordered[-1], 4),
            "n": len(ordered)}


@dataclass
class Latency:
    """Per-sample stamps waiting for their mesh and frame, and the finished durations (ms)."""

    durations: dict = field(default_factory=lambda: {name: [] for name in STAGES})
    _waiting_mesh: list = field(default_factory=list)   # read_ns of samples stepped, no mesh yet
    _waiting_frame: list = field(default_factory=list)  # read_ns of samples meshed, not drawn yet

    def frames_read(self, stamps) -> None:
        """(read_ns, decoded_ns) of decoded frames: the parse stage."""
        self.durations["parse"] += [(dec - read) * 1e-6 for read, dec in stamps]

    def stepped(self, read_stamps: list[int], t0_ns: int, t1_ns: int) -> None:
        """The world stepped with samples read at read_stamps, from t0_ns to t1_ns."""
        if read_stamps:
            self.durations["sim"].append((t1_ns - t0_ns) * 1e-6)
            self._waiting_mesh += read_stamps

    def mesh_ready(self, t0_ns: int, t1_ns: int) -> None:
        """The meshes of the current state were extracted from t0_ns to t1_ns."""
        self.durations["surface"].append((t1_ns - t0_ns) * 1e-6)
        self.durations["sample_to_mesh"] += [(t1_ns - r) * 1e-6 for r in self._waiting_mesh]
        self._waiting_frame += self._waiting_mesh
        self._waiting_mesh = []

    def drawn(self, t0_ns: int, t1_ns: int) -> None:
        """A frame showing the latest mesh was drawn (and presented) from t0_ns to t1_ns."""
        self.durations["render"].append((t1_ns - t0_ns) * 1e-6)
        self.durations["sample_to_frame"] += [(t1_ns - r) * 1e-6 for r in self._waiting_frame]
        self._waiting_frame = []

    def timing_ms(self) -> dict:
        """stage -> {p50, p99, max, n} in ms."""
        return {name: summary(values) for name, values in self.durations.items()}

    def recent_sample_to_frame_ms(self, last: int = 120) -> float:
        """Median sample_to_frame of the last `last` samples (nan before the first frame), for the HUD."""
        values = self.durations["sample_to_frame"][-last:]
        return float(sorted(values)[len(values) // 2]) if values else float("nan")


def write_report(path: Path, report: dict) -> None:
    """Write the run report as JSON (a temporary name, then renamed)."""
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(json.dumps(report, indent=2) + "\n")
    tmp.replace(path)
