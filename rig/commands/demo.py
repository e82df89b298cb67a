"""`droplet-rig demo`: the serial path alone, checked against the truth (no simulation, no window).

Synthesizes the bundled tilt script (rig/data/demo.yaml), plays it through the replay://
serial port into the link's reader thread, decodes it and prints what came through: frames,
rates, tilt range, decoder and link statistics, and the decoded gravity against the script's
truth.
"""
from __future__ import annotations

import argparse
import math
import time
from importlib import resources
from pathlib import Path
from urllib.parse import quote

import numpy as np

from rig import protocol as P
from rig import validate
from rig.link import Link
from rig.script import load_script

HELP = "synthesize the bundled tilt script, replay it through replay://, decode it, print a summary"


def demo_script() -> Path:
    """Path of the bundled demo tilt script."""
    return Path(str(resources.files("rig") / "data" / "demo.yaml"))


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--script", type=Path, default=None, help="tilt script to use instead of the bundled one")
    parser.add_argument("--speed", type=float, default=0.0,
                        help="replay speed (1 = real time; default 0 = as fast as the link reads)")


def run(args: argparse.Namespace) -> int:
    path = args.script or demo_script()
    validate.number("--speed", args.speed, minimum=0, maximum=1e6)
    validate.input_file(path, "tilt script")
    script = load_script(path)
    url = f"replay://{quote(str(path.resolve()))}?speed={args.speed}"
    started = time.perf_counter()
    link = Link(url, queue_size=1 << 20).start()
    frames = []
    try:
        while not link.ended.is_set():  # the link ends when the replay has played out
            frames += link.drain()
            link.ended.wait(0.01)
    finally:
        link.stop()
    frames += link.drain()
    wall = time.perf_counter() - started
    print(render(script, path, url, frames, link, wall))
    return 0


def render(script, path, url, frames, link, wall_s: float) -> str:
    """The summary text of a demo run."""
    samples = [f for f in frames if isinstance(f, P.Sample)]
    hello = next((f for f in frames if isinstance(f, P.Hello)), None)
    statuses = [f for f in frames if isinstance(f, P.Status)]
    s = link.stats
    d = s.decoder
    lines = [f"script     {path} ({script.name}: {script.duration:.1f} s at {script.rate_hz} Hz, seed {script.seed}, "
             f"{len(script.faults)} faults)",
             f"port       {url}",
             f"link       {s.bytes_read} bytes in {s.chunks} reads, {s.frames} frames, queue dropped {s.queue_dropped}, "
             f"{wall_s:.2f} s wall"]
    if hello:
        lines.append(f"board      {hello.name} firmware {hello.firmware}, WHO_AM_I 0x{hello.who_am_i:02x}, "
                     f"{hello.rate_hz} Hz, {hello.baud} baud")
    lines.append(f"frames     SAMPLE {len(samples)}, STATUS {len(statuses)} "
                 f"({sum(st.sensor_lost for st in statuses)} with SENSOR_LOST), HELLO {int(hello is not None)}")
    lines.append("decoder    " + ", ".join(f"{k} {v}" for k, v in d.as_dict().items()))
    if samples:
        t = np.array([x.t_us for x in samples], dtype=float) * 1e-6
        g = np.array([x.gravity for x in samples])
        pitch = np.degrees([x.pitch for x in samples])
        roll = np.degrees([x.roll for x in samples])
        step = np.median(np.diff(t)) if len(t) > 1 else 0.0
        lines.append(f"samples    {len(samples)} over {t[-1] - t[0]:.3f} s device time, "
                     f"{1.0 / step if step else 0:.1f} Hz (median step {step * 1e6:.0f} us)")
        lines.append(f"tilt       pitch {pitch.min():+.1f} .. {pitch.max():+.1f} deg, "
                     f"roll {roll.min():+.1f} .. {roll.max():+.1f} deg")
        truth = script.trajectory.truth(t).gravity
        err = np.degrees(np.arccos(np.clip(np.sum(g * truth, axis=1), -1.0, 1.0)))
        lines.append(f"vs truth   gravity direction error max {err.max():.4f} deg, RMS {math.sqrt(np.mean(err ** 2)):.4f} deg "
                     f"(Q14 rounding only: the synthesized gravity is the truth)")
        acc = np.array([x.accel for x in samples], dtype=float) / 8192.0
        lines.append(f"accel      |a| {np.linalg.norm(acc, axis=1).min():.3f} .. {np.linalg.norm(acc, axis=1).max():.3f} g "
                     f"(noise, bias and shaking from the script's sensor model)")
    return "\n".join(lines)
