"""`droplet-rig bench latency`: a sample's way from the serial line to the screen, stage by stage,
and the highest SAMPLE rate the daemon keeps up with.

Latency, headless: route a's trace as the firmware sent it (rig/routes/traces/a.mcap) through
replay:// at real time (200 Hz) -> Link -> Session -> World -> meshes, the loop waiting for each
frame as it comes and extracting the meshes at once (the best a daemon can do: sample_to_mesh is
then read + decode + step + extract), at the default cube size and a coarser one, after a warm-up
pass that loads every kernel (a first run also pays numba's cache loading); then the same
with the window's loop (pump what arrived, mesh, render 640x480 and read it back, at most 60 fps),
for sample_to_frame. The per-stage times are rig.latency's (p50/p99/max).

Throughput: route a's tilt script synthesized at 1, 2, 4 and 8 kHz (rig.synth, the board's bytes
at that rate) and replayed at real time through the window's loop. It keeps up when every sample
is stepped, the run takes no longer than the trace (+10% + 0.5 s), and the frames still come at
75% or more of the rate the loop reaches on the board's own 200 Hz: the extra samples neither
queue up nor starve the renderer. (60 fps itself is out of reach on this machine whatever the
rate: Mesa's llvmpipe takes about 40 ms to render a 640x480 frame of the level.)
"""
from __future__ import annotations

import argparse
import dataclasses
import tempfile
import time
from pathlib import Path

from rig import benchdoc
from rig.routes.board_traces import board_trace_path

FPS = 60.0
SIZE = (640, 480)
COARSE_CUBE = 0.125  # relative to the droplet's influence radius (the default is about 0.063)
RATES_HZ = (1000, 2000, 4000, 8000)
KEEP_FPS_SHARE = 0.75  # of the frame rate at 200 Hz, for a rate to count as kept up with


def _session(path: Path, cube_size: float | None, seconds: float | None, speed: float = 1.0):
    """(source, Session) of the trace at `path` replayed at `speed` on the thesis level."""
    from rig.daemon import Session
    from rig.sources import from_trace
    from sim.world import World

    source = from_trace(path, speed)
    world = World.from_scene("thesis", merge="momentum")
    stop = None if seconds is None else int(seconds * 1e6)
    return source, Session(source.link, world, source.label, cube_size=cube_size, stop_at_us=stop)


def warm(cube_sizes) -> None:
    """Route a once as fast as it goes, a mesh every 20 samples at each cube size: every kernel the
    measured runs use is loaded (or compiled) before they start, so they time the daemon, not numba."""
    for cube in cube_sizes:
        source, session = _session(board_trace_path("a"), cube, None, speed=0.0)
        try:
            for _ in session.frames_by_device_time(10.0):  # a frame every 20 samples
                pass
        finally:
            source.close()


def mesh_run(cube_size: float | None, seconds: float | None) -> dict:
    """Route a at real time, headless, meshes extracted as soon as each frame is stepped."""
    source, session = _session(board_trace_path("a"), cube_size, seconds)
    try:
        while not session.ended:
            if session.pump(0.1):
                session.frame_state()
    finally:
        source.close()
    return {"timing_ms": session.latency.timing_ms(), "steps": session.samples,
            "relative_cube_size": session.relative_cube_size()}


def window_loop(session, renderer) -> dict:
    """The window's loop until the session ends: pump, mesh, render and read back, at most FPS."""
    frames, t_start = 0, time.perf_counter()
    while not session.ended:
        frame_start = time.perf_counter()
        session.pump(0.0)
        state = session.frame_state()
        t0 = time.perf_counter_ns()
        renderer.render(state)
        renderer.read_rgb()
        session.on_drawn(t0, time.perf_counter_ns())
        frames += 1
        spare = 1.0 / FPS - (time.perf_counter() - frame_start)
        if spare > 0:
            time.sleep(spare)
    wall = time.perf_counter() - t_start
    return {"wall_s": wall, "frames": frames, "fps": frames / wall if wall > 0 else 0.0}


def live_run(path: Path, cube_size: float | None, seconds: float | None) -> dict:
    """A trace at real time through the window's loop, rendered headless (EGL)."""
    from viewer.context import create_headless
    from viewer.renderer import Renderer

    source, session = _session(path, cube_size, seconds)
    session.live = True
    ctx = create_headless()
    renderer = Renderer(ctx, SIZE)
    try:
        loop = window_loop(session, renderer)
    finally:
        renderer.release()
        ctx.release()
        source.close()
    return {**loop, "timing_ms": session.latency.timing_ms(), "steps": session.samples,
            "relative_cube_size": session.relative_cube_size()}


def synth_trace(rate_hz: int, seconds: float, folder: Path) -> tuple[Path, int]:
    """Route a's tilt script at rate_hz for `seconds`, as a board would send it; (trace, samples)."""
    from rig.script import load_script
    from rig.sources import route_trace
    from rig.synth import synthesize
    from rig.trace import TraceWriter

    script = dataclasses.replace(load_script(route_trace("a", "momentum")), rate_hz=rate_hz, duration=seconds)
    result = synthesize(script)
    path = folder / f"a-{rate_hz}hz.mcap"
    with TraceWriter(path, port="synth", source="bench latency") as writer:
        for t_ns, data in result.chunks:
            writer.write_chunk(data, t_ns)
    return path, len(script.sample_times())


def throughput_run(rate_hz: int, seconds: float, folder: Path, base_fps: float) -> dict:
    """Route a at rate_hz, real time, through the window's loop; whether the daemon kept up
    (base_fps: the loop's frame rate on the board's 200 Hz)."""
    path, sent = synth_trace(rate_hz, seconds, folder)
    r = live_run(path, None, None)
    kept_up = (r["steps"] == sent and r["wall_s"] <= 1.1 * seconds + 0.5
               and r["fps"] >= KEEP_FPS_SHARE * base_fps)
    return {**r, "rate_hz": rate_hz, "sent": sent, "expected_s": seconds,
            "lag_ms": r["timing_ms"]["sample_to_frame"], "kept_up": kept_up}


def _cells(t: dict, keys) -> str:
    return " | ".join(f"{t[k]['p50']:.3f} / {t[k]['p99']:.3f} / {t[k]['max']:.3f}" if t[k]["n"] else "-" for k in keys)


def run(args: argparse.Namespace) -> int:
    quick = bool(getattr(args, "quick", False))
    seconds = 4.0 if quick else None
    mesh_rows, live_rows, base_fps = [], [], None
    warm((None, COARSE_CUBE))
    for cube in (None, COARSE_CUBE):
        r = mesh_run(cube, seconds)
        name = f"{'default' if cube is None else 'coarser'} cube size ({r['relative_cube_size']:.3f} of the radius)"
        mesh_rows.append(f"| {name} | {r['steps']} | "
                         + _cells(r["timing_ms"], ("parse", "sim", "surface", "sample_to_mesh")) + " |")
        r = live_run(board_trace_path("a"), cube, seconds)
        base_fps = r["fps"] if base_fps is None else base_fps
        live_rows.append(f"| {name} | {r['steps']} | {r['fps']:.1f} | "
                         + _cells(r["timing_ms"], ("surface", "render", "sample_to_mesh", "sample_to_frame")) + " |")
    with tempfile.TemporaryDirectory(prefix="droplet-bench-") as tmp:
        through = [throughput_run(rate, 3.0 if quick else 6.0, Path(tmp), base_fps)
                   for rate in RATES_HZ[:2 if quick else None]]
    best = max((r["rate_hz"] for r in through if r["kept_up"]), default=None)
    lines = [
        "## Latency and throughput",
        "",
        f"`droplet-rig bench latency{' --quick' if quick else ''}` — {benchdoc.machine_line()}. "
        "Host wall-clock times (rig.latency: the link stamps the bytes read and decoded, the session "
        "the step, the mesh and the frame drawn). Route a as the firmware sent it (200 Hz), replayed "
        "at real time through replay://. Each cell: p50 / p99 / max in ms.",
        "",
        "Headless, meshes extracted as soon as each frame is stepped (no rendering). Goal: "
        "sample_to_mesh p99 <= 2 ms at the default cube size.",
        "",
        "| cube size | samples | parse | sim | surface | sample_to_mesh |",
        "|---|---|---|---|---|---|",
        *mesh_rows,
        "",
        f"The window's loop, headless (pump what arrived, mesh, render {SIZE[0]}x{SIZE[1]} on EGL and read "
        f"it back, at most {FPS:.0f} fps):",
        "",
        "| cube size | samples | fps reached | surface | render | sample_to_mesh | sample_to_frame |",
        "|---|---|---|---|---|---|---|",
        *live_rows,
        "",
        "Throughput: route a's tilt script synthesized at each rate (the board's bytes at that rate), "
        "replayed at real time through the window's loop at the default cube size. Kept up = every "
        "sample stepped, no slower than the trace (+10% + 0.5 s), and frames at "
        f"{KEEP_FPS_SHARE:.0%} or more of the {base_fps:.1f} fps the loop reaches on the board's 200 Hz "
        "(the extra samples neither queue up nor starve the renderer). Goal: 2 kHz.",
        "",
        "| SAMPLE rate | samples sent / stepped | wall s (trace s) | fps reached | sample_to_frame p50 / p99 ms | kept up |",
        "|---|---|---|---|---|---|",
        *[f"| {r['rate_hz']} Hz | {r['sent']} / {r['steps']} | {r['wall_s']:.2f} ({r['expected_s']:.2f}) | "
          f"{r['fps']:.1f} | {r['lag_ms']['p50']:.1f} / {r['lag_ms']['p99']:.1f} | {'yes' if r['kept_up'] else 'no'} |"
          for r in through],
        "",
        f"Highest rate kept up with: **{best} Hz**." if best else "Highest rate kept up with: none of those tried.",
    ]
    text = "\n".join(lines)
    print(text)
    if not getattr(args, "no_write", False):
        benchdoc.update_section("latency", text)
    return 0
