"""`droplet-rig bench latency`: a sample's way from the serial line to the screen, stage by stage,
and the highest SAMPLE rate the daemon keeps up with.

Latency: route a's trace as the firmware sent it (rig/routes/traces/a.mcap) through replay:// at
real time -> Link -> Session -> World -> headless rendering at 60 fps of device time, at the
default cube size and at a finer one; the per-stage times of rig.latency (p50/p99/max).

Throughput: the same trace replayed at 5x, 10x, 20x and 40x (1, 2, 4 and 8 kHz of SAMPLEs), the
session pumping whatever arrived before each frame of a 60 fps wall-clock loop that extracts the
meshes and renders them headless (a window's loop). It keeps up when every sample is stepped,
the run takes no longer than the trace at that speed (+10%), and the newest sample is at most
100 ms old when its frame is drawn (sample_to_frame p99).
"""
from __future__ import annotations

import argparse
import time

from rig import benchdoc
from rig.routes.board_traces import board_trace_path

FPS = 60.0
KEEP_UP_LAG_MS = 100.0


def _session(speed: float, cube_size: float | None):
    from rig.daemon import Session
    from rig.sources import from_trace
    from sim.world import World

    source = from_trace(board_trace_path("a"), speed)
    world = World.from_scene("thesis", merge="momentum")
    return source, Session(source.link, world, source.label, cube_size=cube_size)


def latency_run(cube_size: float | None, quick: bool) -> dict:
    """Route a at real time, rendered headless by device time; rig.latency's timing_ms."""
    import tempfile
    from pathlib import Path

    from viewer.app import render_headless

    source, session = _session(1.0, cube_size)
    if quick:
        session.stop_at_us = 4_000_000
    try:
        with tempfile.TemporaryDirectory(prefix="droplet-bench-") as tmp:
            render_headless(session.frames_by_device_time(FPS), Path(tmp) / "last.png", size=(640, 480),
                            on_drawn=session.on_drawn)
    finally:
        source.close()
    return {"timing_ms": session.latency.timing_ms(), "steps": session.samples,
            "relative_cube_size": session.relative_cube_size()}


def throughput_run(speed: float, quick: bool) -> dict:
    """Route a at `speed` through a live 60 fps loop (pump, mesh, render); whether it kept up."""
    from viewer.context import create_headless
    from viewer.renderer import Renderer

    source, session = _session(speed, None)
    session.live = True
    duration_s = 17.5 if not quick else 4.0
    session.stop_at_us = int(duration_s * 1e6)
    ctx = create_headless()
    renderer = Renderer(ctx, (640, 480))
    t_start = time.perf_counter()
    try:
        while not session.ended:
            frame_start = time.perf_counter()
            session.pump(0.0)
            t0 = time.perf_counter_ns()
            renderer.render(session.frame_state())
            renderer.read_rgb()
            session.on_drawn(t0, time.perf_counter_ns())
            spare = 1.0 / FPS - (time.perf_counter() - frame_start)
            if spare > 0:
                time.sleep(spare)
    finally:
        renderer.release()
        ctx.release()
        source.close()
    wall = time.perf_counter() - t_start
    lag = session.latency.timing_ms()["sample_to_frame"]
    expected = duration_s / speed
    kept_up = wall <= 1.1 * expected + 0.5 and (lag["p99"] or 0.0) <= KEEP_UP_LAG_MS
    return {"speed": speed, "rate_hz": 200 * speed, "steps": session.samples, "wall_s": wall,
            "expected_s": expected, "lag_ms": lag, "kept_up": kept_up}


def _row(name: str, t: dict) -> str:
    cells = [f"{t[k]['p50']:.3f} / {t[k]['p99']:.3f} / {t[k]['max']:.3f}" if t[k]["n"] else "-"
             for k in ("parse", "sim", "surface", "render", "sample_to_mesh", "sample_to_frame")]
    return f"| {name} | " + " | ".join(cells) + " |"


def run(args: argparse.Namespace) -> int:
    quick = bool(getattr(args, "quick", False))
    rows = []
    for label, cube in (("default cube size", None), ("cube size 0.1 (finer)", 0.1)):
        result = latency_run(cube, quick)
        rows.append(_row(f"{label} ({result['relative_cube_size']:.3f} of the radius), {result['steps']} samples",
                         result["timing_ms"]))
    speeds = (5.0, 10.0) if quick else (5.0, 10.0, 20.0, 40.0)
    through = [throughput_run(s, quick) for s in speeds]
    best = max((r["rate_hz"] for r in through if r["kept_up"]), default=None)
    lines = [
        "## Latency and throughput",
        "",
        f"`droplet-rig bench latency{' --quick' if quick else ''}` — {benchdoc.machine_line()}. "
        "Host wall-clock times (rig.latency: the link stamps the bytes read and decoded, the session "
        "the step, the mesh and the frame drawn). Route a as the firmware sent it, replayed at real "
        "time through replay://, rendered headless (EGL, 640x480) at 60 fps of device time.",
        "",
        "| run | parse | sim | surface | render | sample_to_mesh | sample_to_frame |",
        "|---|---|---|---|---|---|---|",
        *rows,
        "",
        "Each cell: p50 / p99 / max in ms. Goal: sample_to_mesh p99 <= 2 ms at the default cube size.",
        "",
        "Throughput: the trace at a multiple of its 200 Hz, a live 60 fps loop (pump what arrived, "
        f"mesh, render); kept up = every sample stepped, no slower than the trace (+10%), newest sample "
        f"at most {KEEP_UP_LAG_MS:.0f} ms old when drawn.",
        "",
        "| SAMPLE rate | steps | wall s (trace s) | sample_to_frame p50 / p99 ms | kept up |",
        "|---|---|---|---|---|",
        *[f"| {r['rate_hz']:.0f} Hz | {r['steps']} | {r['wall_s']:.2f} ({r['expected_s']:.2f}) | "
          f"{r['lag_ms']['p50']} / {r['lag_ms']['p99']} | {'yes' if r['kept_up'] else 'no'} |" for r in through],
        "",
        f"Highest rate kept up with: **{best:.0f} Hz**." if best else "Highest rate kept up with: none of those tried.",
    ]
    text = "\n".join(lines)
    print(text)
    if not getattr(args, "no_write", False):
        benchdoc.update_section("latency", text)
    return 0
