"""Synthesize a board's byte stream from a tilt script: HELLO, SAMPLEs, STATUS, injected faults.

SAMPLE gravity is the truth (Q14); accel/gyro are MPU-6050 counts from rig.imu_model with the
script's seeded noise. Each emission instant becomes one chunk (virtual receive time in ns).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from cobs import cobs

from rig import protocol as P
from rig.imu_model import raw_counts
from rig.script import TiltScript, load_script
from rig.trace import TraceWriter

SYNTH_BAUD = 115200
SYNTH_FIRMWARE = (0, 1, 0)
STILL_RATE_RAD_S = math.radians(1.0)
RECOVERING_S = 0.5


@dataclass
class SynthResult:
    """Chunks (t_ns, bytes) in time order, and what was put in."""

    chunks: list[tuple[int, bytes]]
    samples_sent: int
    samples_total: int


def _span(t: np.ndarray, start: float, end: float) -> np.ndarray:
    """Mask of times in [start, end), robust to float rounding of the bounds (1 ns)."""
    return (t >= start - 1e-9) & (t < end - 1e-9)


def _corrupt_crc(wire: bytes) -> bytes:
    """The same frame with one CRC bit flipped, correctly COBS-encoded again."""
    body = bytearray(cobs.decode(wire[:-1]))
    body[-1] ^= 0x01
    return P.encode_body(bytes(body))


def synthesize(script: TiltScript, name: str = "synth") -> SynthResult:
    """The byte stream of a board running `script` (see module doc); deterministic per seed."""
    rng = np.random.default_rng(script.seed)
    t = script.sample_times()
    truth = script.trajectory.truth(t)
    accel, gyro = raw_counts(truth.specific_force, truth.angular_rate, script.sensor, rng)
    grav = np.clip(np.rint(truth.gravity * P.Q14), -P.Q14, P.Q14).astype(int)
    lin = script.trajectory.linear_acceleration(t)
    rate = np.linalg.norm(truth.angular_rate, axis=1)

    flags = np.zeros(len(t), dtype=int)
    flags[(rate < STILL_RATE_RAD_S) & (np.abs(lin).sum(axis=1) == 0)] |= P.SampleFlag.STILL
    flags[(np.abs(accel.astype(int)) >= 32767).any(axis=1)] |= P.SampleFlag.ACCEL_SATURATED
    flags[(np.abs(gyro.astype(int)) >= 32767).any(axis=1)] |= P.SampleFlag.GYRO_SATURATED

    sent = np.ones(len(t), dtype=bool)      # frame goes on the wire
    advance = np.ones(len(t), dtype=bool)   # the sequence counter counts this sample
    lost_spans = []
    faults_at: dict[int, list[str]] = {}
    events: list[tuple[float, int, bytes]] = []  # (time s, order, bytes)
    for fault in script.faults:
        if fault.kind == "gap":
            sent[_span(t, fault.at, fault.at + fault.duration)] = False
        elif fault.kind == "unplug":
            span = _span(t, fault.at, fault.at + fault.duration)
            sent[span] = advance[span] = False
            lost_spans.append((fault.at, fault.at + fault.duration))
            flags[_span(t, fault.at + fault.duration, fault.at + fault.duration + RECOVERING_S)] |= \
                P.SampleFlag.RECOVERING
        elif fault.kind == "garbage":
            events.append((fault.at, 0, rng.integers(0, 256, fault.bytes, dtype=np.uint8).tobytes()))
        else:  # crc_error, truncate: the first sample at or after `at`
            idx = int(np.searchsorted(t, fault.at - 1e-9))
            if idx < len(t):
                faults_at.setdefault(idx, []).append(fault.kind)

    hello = P.Hello(*SYNTH_FIRMWARE, script.sensor.who_am_i, script.rate_hz, SYNTH_BAUD, name[:P.MAX_NAME])
    events.append((0.0, -1, P.encode(hello)))
    seq = 0
    for i in range(len(t)):
        if sent[i]:
            wire = P.encode(P.Sample(seq & 0xFFFF, int(round(t[i] * 1e6)), tuple(grav[i].tolist()),
                                     tuple(accel[i].tolist()), tuple(gyro[i].tolist()), int(flags[i])))
            for kind in faults_at.get(i, []):
                wire = _corrupt_crc(wire) if kind == "crc_error" else wire[: len(wire) // 2]
            events.append((float(t[i]), 1, wire))
        if advance[i]:
            seq += 1
    events += _status_events(script, lost_spans)
    events.sort(key=lambda e: (e[0], e[1]))

    chunks: list[tuple[int, bytes]] = []
    for when, _, data in events:
        t_ns = int(round(when * 1e9))
        if chunks and chunks[-1][0] == t_ns:
            chunks[-1] = (t_ns, chunks[-1][1] + data)
        else:
            chunks.append((t_ns, data))
    return SynthResult(chunks=chunks, samples_sent=int(sent.sum()), samples_total=len(t))


def _status_events(script: TiltScript, lost_spans: list[tuple[float, float]]) -> list:
    """STATUS once a second, at once (10 ms) when the sensor is lost and when it is back."""
    times = set(np.arange(1.0, script.duration + 1e-9, 1.0).round(9).tolist())
    for start, end in lost_spans:
        times.add(round(start + 0.01, 9))
        times.add(round(end, 9))
    out = []
    for when in sorted(times):
        lost = any(start <= when < end for start, end in lost_spans)
        resets = sum(1 for _, end in lost_spans if end <= when)
        flags = P.StatusFlag.STREAMING | (P.StatusFlag.SENSOR_LOST if lost else 0)
        status = P.Status(int(round(when * 1e6)), 0, resets, 0, 0, int(flags))
        out.append((when, 2, P.encode(status)))
    return out


def write_synth_trace(script_path, out_path) -> tuple[TraceWriter, SynthResult]:
    """Synthesize the script at `script_path` into the MCAP trace `out_path` (virtual clock;
    written to a temporary name and renamed, so a failed run leaves no half trace)."""
    from rig.validate import atomic_output

    script = load_script(script_path)
    result = synthesize(script)
    with atomic_output(out_path) as tmp:
        with TraceWriter(tmp, port=f"synth:{script_path}", baud=SYNTH_BAUD, source="synth",
                         extra={"script": str(script_path), "seed": script.seed, "clock": "virtual"}) as w:
            for t_ns, data in result.chunks:
                w.write_chunk(data, t_ns)
    w.path = Path(out_path)
    return w, result
