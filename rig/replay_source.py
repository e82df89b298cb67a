"""Byte schedules for replay: a trace's raw chunks with their times, on a virtual clock.

A source is an MCAP trace (its raw channel, read tolerantly) or a tilt script (.yaml/.yml,
synthesized on the fly). `ByteSchedule.available(elapsed_s)` says how many bytes have arrived
after `elapsed_s` seconds of wall time at the given speed, looping if asked.
"""
from __future__ import annotations

import bisect
from dataclasses import dataclass
from pathlib import Path

from rig.errors import BadInput

LOOP_PAUSE_S = 0.01  # quiet line between the end of a trace and its next round (trace time)


@dataclass
class ByteSchedule:
    """Raw bytes `data` with chunk end offsets `ends` arriving at trace times `times` (s, from 0)."""

    data: bytes
    ends: list[int]
    times: list[float]
    speed: float = 1.0      # 0: everything at once
    loop: bool = False
    warning: str = ""       # e.g. a trace that was cut short

    @classmethod
    def from_chunks(cls, chunks: list[tuple[int, bytes]], speed: float = 1.0, loop: bool = False,
                    warning: str = "") -> ByteSchedule:
        """From (time_ns, bytes) chunks in order."""
        chunks = [(t, d) for t, d in chunks if d]
        if not chunks:
            return cls(b"", [], [], speed, loop, warning)
        t0 = chunks[0][0]
        ends, pos = [], 0
        for _, d in chunks:
            pos += len(d)
            ends.append(pos)
        return cls(b"".join(d for _, d in chunks), ends, [(t - t0) * 1e-9 for t, _ in chunks],
                   speed, loop, warning)

    @property
    def period_s(self) -> float:
        """Trace time of one round (used when looping)."""
        return (self.times[-1] if self.times else 0.0) + LOOP_PAUSE_S

    def available(self, elapsed_s: float) -> int:
        """Bytes arrived (counting repeats when looping) after `elapsed_s` wall seconds."""
        total = len(self.data)
        if total == 0:
            return 0
        if self.speed <= 0:
            return total if not self.loop else 1 << 62
        trace_t = elapsed_s * self.speed
        rounds = 0
        if self.loop:
            rounds, trace_t = divmod(trace_t, self.period_s)
            rounds = int(rounds)
        elif trace_t >= self.times[-1]:
            return total
        idx = bisect.bisect_right(self.times, trace_t)
        return rounds * total + (self.ends[idx - 1] if idx else 0)

    def next_arrival(self, elapsed_s: float) -> float | None:
        """Wall seconds (from the start) when more bytes arrive after `elapsed_s`; None if never."""
        if not self.data or self.speed <= 0:
            return None
        trace_t = elapsed_s * self.speed
        base = 0.0
        if self.loop:
            rounds, trace_t = divmod(trace_t, self.period_s)
            base = rounds * self.period_s
        idx = bisect.bisect_right(self.times, trace_t)
        if idx < len(self.times):
            return (base + self.times[idx]) / self.speed
        if self.loop:
            return (base + self.period_s) / self.speed
        return None

    def slice(self, start: int, stop: int) -> bytes:
        """Bytes [start, stop) of the (possibly repeated) stream."""
        total = len(self.data)
        if not self.loop or stop <= total:
            return self.data[start:stop]
        out = bytearray()
        while start < stop:
            offset = start % total
            n = min(stop - start, total - offset)
            out += self.data[offset:offset + n]
            start += n
        return bytes(out)


def load_schedule(path, speed: float = 1.0, loop: bool = False) -> ByteSchedule:
    """The byte schedule of a trace (.mcap) or tilt script (.yaml/.yml); BadInput if unusable."""
    p = Path(path)
    if p.suffix.lower() in (".yaml", ".yml"):
        from rig.script import load_script
        from rig.synth import synthesize

        return ByteSchedule.from_chunks(synthesize(load_script(p)).chunks, speed, loop)
    from rig.trace import read_trace

    trace = read_trace(p)
    warning = "" if trace.recovery.complete else f"{p}: {trace.recovery.describe()}"
    if not trace.raw:
        raise BadInput(f"{p}: the trace holds no raw bytes ({trace.recovery.describe()})")
    return ByteSchedule.from_chunks(trace.fed_raw(), speed, loop, warning)
