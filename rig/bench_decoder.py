"""`droplet-rig bench decoder`: decoder throughput (frames/s, one core) beside the serial link's rate.

The stream is a long synthesized SAMPLE stream (the bundled demo script repeated, so the values
are realistic: noise, tilts, zeros), fed in chunks of 31 bytes (one frame per read, the live
case), 512 and 4096 bytes. Peer: a straightforward per-byte Python decoder (the "obvious"
implementation) on the same bytes. Median of several runs, pinned to one CPU.
"""
from __future__ import annotations

import os
import statistics
import time
from binascii import crc_hqx

from rig import benchdoc
from rig import protocol as P

BAUD = 115200
LINK_BYTES_PER_S = BAUD / 10.0  # 8N1: 10 bits per byte


def link_frames_per_s(baud: int = BAUD) -> float:
    """SAMPLE frames per second a UART at `baud` 8N1 can carry."""
    return baud / 10.0 / P.SAMPLE_WIRE_LEN


def build_stream(n_frames: int) -> bytes:
    """About n_frames wire frames (mostly SAMPLEs) from the bundled demo script, repeated."""
    from rig.commands.demo import demo_script
    from rig.script import load_script
    from rig.synth import synthesize

    one = b"".join(d for _, d in synthesize(load_script(demo_script())).chunks)
    per_round = P.Decoder().feed(one)
    rounds = max(1, -(-n_frames // len(per_round)))
    return one * rounds


def naive_decode(stream: bytes) -> int:
    """Per-byte reference decoder (COBS and CRC checked, frames parsed); returns frames found."""
    frames, buf = 0, bytearray()
    for byte in stream:
        if byte != 0:
            buf.append(byte)
            continue
        out, i, n = bytearray(), 0, len(buf)
        ok = n > 0
        while ok and i < n:
            code = buf[i]
            if i + code > n + (0 if code == 0xFF else 1) or code == 0:
                ok = False
                break
            out += buf[i + 1:i + code]
            i += code
            if code < 0xFF and i < n:
                out.append(0)
        buf = bytearray()
        if ok and len(out) >= 4 and crc_hqx(bytes(out[:-2]), 0xFFFF) == out[-2] | (out[-1] << 8) and out[0] == 1:
            if P._parse_payload(out[1], bytes(out[2:-2])) is not None:
                frames += 1
    return frames


def _time_decoder(stream: bytes, chunk: int) -> tuple[float, float, int]:
    """(CPU seconds, wall seconds, frames) of one decode of `stream` in `chunk`-byte reads."""
    pieces = [stream[i:i + chunk] for i in range(0, len(stream), chunk)]  # reads are not timed
    dec = P.Decoder()
    feed = dec.feed
    c0, t0 = time.process_time(), time.perf_counter()
    n = 0
    for piece in pieces:
        n += len(feed(piece))
    return time.process_time() - c0, time.perf_counter() - t0, n


def _pin_one_core() -> str:
    try:
        cpu = sorted(os.sched_getaffinity(0))[-1]
        os.sched_setaffinity(0, {cpu})
        return f"pinned to CPU {cpu}"
    except (AttributeError, OSError):
        return "not pinned"


def run(args) -> int:
    quick = getattr(args, "quick", False)
    repeats = 3 if quick else 7
    n_frames = 50_000 if quick else 300_000
    pinned = _pin_one_core()
    stream = build_stream(n_frames)
    rows = []
    for chunk in (P.SAMPLE_WIRE_LEN, 512, 4096):
        cpu, wall, frames = [], [], 0
        for _ in range(repeats):
            c, w, frames = _time_decoder(stream, chunk)
            cpu.append(c)
            wall.append(w)
        med = statistics.median(cpu)
        rows.append((f"rig.protocol.Decoder, {chunk}-byte reads", frames, med, statistics.median(wall), frames / med))
    naive_stream = stream[: len(stream) // (20 if quick else 10)]
    cpu, wall = [], []
    for _ in range(max(1, repeats // 2)):
        c0, t0 = time.process_time(), time.perf_counter()
        frames = naive_decode(naive_stream)
        cpu.append(time.process_time() - c0)
        wall.append(time.perf_counter() - t0)
    med = statistics.median(cpu)
    rows.append(("per-byte Python decoder (peer)", frames, med, statistics.median(wall), frames / med))
    link = link_frames_per_s()
    best = max(r[4] for r in rows[:3])
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    lines = [
        "## Decoder throughput",
        "",
        f"Command: `droplet-rig bench decoder{' --quick' if quick else ''}`. Machine: {benchdoc.machine_line()}; "
        f"one process {pinned}; median of {repeats} runs over {len(stream):,} bytes "
        f"({rows[0][1]:,} frames, mostly {P.SAMPLE_WIRE_LEN}-byte SAMPLE wire frames from the demo script). "
        f"frames/s = frames / CPU time of the process (wall time beside it; load average {load:.1f} "
        f"while measuring, so wall time includes waiting for the CPU).",
        "",
        "| decoder | frames | median CPU time (s) | median wall time (s) | frames/s | x link rate |",
        "|---|---:|---:|---:|---:|---:|",
    ]
    for name, frames, med, wall_med, rate in rows:
        lines.append(f"| {name} | {frames:,} | {med:.3f} | {wall_med:.3f} | {rate:,.0f} | {rate / link:,.0f} |")
    lines += [
        f"| serial link, {BAUD} baud 8N1 (the need) | | | | {link:,.1f} | 1 |",
        "",
        f"Goal: >= 500,000 frames/s on one core: {'reached' if best >= 500_000 else 'NOT reached'} "
        f"(best {best:,.0f} frames/s). The link carries {link:.1f} SAMPLE frames/s at {BAUD} baud "
        f"({P.SAMPLE_WIRE_LEN} bytes each).",
    ]
    text = "\n".join(lines)
    print(text)
    if not getattr(args, "no_write", False):
        path = benchdoc.update_section("decoder", text)
        print(f"\nwrote the decoder section of {path}")
    return 0
