"""End to end: virtual IMU registers -> real firmware in the emulator -> pty -> link -> decoder
-> World -> surface -> rendered frames, and the `droplet-rig run` command around it."""
from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from rig import sources
from rig.daemon import Session
from rig.routes.autopilot import check_drive
from rig.routes.catalog import ROUTES
from sim.world import World

pytestmark = pytest.mark.skipif(not sources.emulator_built(), reason="emulated board not built (make firmware)")

CLI = [str(Path(sys.executable).with_name("droplet-rig"))]


def _run_route(name: str, fps: float = 4.0):
    """Drive route `name` through the emulated board; returns (world, frames, path, link stats)."""
    source = sources.from_emulated(sources.route_trace(name), speed=0.0)
    world = World.from_scene("thesis")
    session = Session(source.link, world, source.label, stop_at_us=int(source.duration_s * 1e6))
    frames, path = [], []
    try:
        for frame in session.frames_by_device_time(fps):
            frames.append(frame)
            path.append((world.t_us, *world.droplet_position[:2]))
    finally:
        source.close()
    return world, frames, np.array(path, dtype=float), source.link.decoder.stats


def test_route_a_through_the_emulated_board_reaches_its_milestones_deterministically():
    route = ROUTES["a"]
    world, frames, path, stats = _run_route("a")
    assert stats.crc_errors == 0 and stats.malformed == 0 and stats.dropped == 0
    problems = check_drive(route, world.events, path)
    assert problems == [], problems
    # frames every 1/4 s of device time over the whole route, then one after the last sample
    # (issue 16: every sample is stepped, whatever the frame rate), each with the droplet's mesh first
    quarters = route_duration("a") * 4
    assert len(frames) == int(quarters) + 1 + (quarters != int(quarters))
    for frame in frames:  # the moving droplet has its surface in every frame, before and after the merge
        name, mesh = frame.meshes[0]
        assert name == "droplet" and len(mesh.triangles) > 500 and mesh.volume() > 0, frame.hud["t_s"]
    # the same bytes from the same firmware give the same state, bit for bit
    world2, _, _, _ = _run_route("a", fps=2.0)  # other frame times, the same samples stepped
    assert world2.state_hash() == world.state_hash()


def route_duration(name: str) -> float:
    from rig.script import load_script

    return load_script(sources.route_trace(name)).duration


@pytest.mark.slow
def test_run_command_headless_writes_video_and_snapshot(tmp_path):
    env = dict(os.environ, DROPLET_HEADLESS="1")
    proc = subprocess.run(CLI + ["run", "--route", "a", "--duration", "9", "--fps", "4", "--size", "160x120",
                                 "--out", str(tmp_path)], capture_output=True, text=True, env=env, timeout=300)
    assert proc.returncode == 0, proc.stderr
    assert "merged drop_a" in proc.stdout  # the event log, at its device time
    assert "state:" in proc.stdout
    video, png = tmp_path / "run.mp4", tmp_path / "run.png"
    assert video.stat().st_size > 1000 and png.stat().st_size > 1000
    from PIL import Image

    assert Image.open(png).size == (160, 120)


@pytest.mark.slow
def test_run_command_replays_a_trace_and_records_it(tmp_path):
    """--trace plays a tilt script through replay://, --record keeps every byte in MCAP."""
    from rig.trace import read_trace

    rec = tmp_path / "rec.mcap"
    env = dict(os.environ, DROPLET_HEADLESS="1")
    proc = subprocess.run(CLI + ["run", "--trace", str(sources.route_trace("c")), "--duration", "4", "--fps", "2",
                                 "--size", "96x64", "--out", str(tmp_path), "--record", str(rec), "--quiet"],
                          capture_output=True, text=True, env=env, timeout=300)
    assert proc.returncode == 0, proc.stderr
    trace = read_trace(rec)
    assert trace.recovery.complete, trace.recovery.describe()
    assert len(trace.raw_bytes) > 4 * 200 * 31  # at least 4 s of 200 Hz SAMPLE frames


@pytest.mark.parametrize("argv, words", [
    (["--trace", "/nonexistent/t.mcap"], "no such trace"),
    (["--size", "12"], "WxH"),
    (["--speed", "-1", "--trace", "x.yaml"], "--speed"),
])
@pytest.mark.slow
def test_run_command_bad_input_is_one_line_and_exit_2(argv, words, tmp_path):
    env = dict(os.environ, DROPLET_HEADLESS="1")
    proc = subprocess.run(CLI + ["run", "--out", str(tmp_path)] + argv, capture_output=True, text=True, env=env,
                          timeout=120)
    assert proc.returncode == 2
    assert words in proc.stderr and "Traceback" not in proc.stderr


@pytest.mark.slow
def test_run_command_survives_a_faulty_trace_and_counts_the_faults(tmp_path):
    """rig/data/demo.yaml injects garbage bytes, a CRC error, a truncated frame and a gap."""
    from importlib import resources

    script = Path(str(resources.files("rig") / "data" / "demo.yaml"))
    env = dict(os.environ, DROPLET_HEADLESS="1")
    proc = subprocess.run(CLI + ["run", "--trace", str(script), "--fps", "2", "--size", "96x64",
                                 "--out", str(tmp_path), "--quiet"], capture_output=True, text=True, env=env, timeout=300)
    assert proc.returncode == 0, proc.stderr
    decoder = next(line for line in proc.stdout.splitlines() if line.startswith("decoder:"))
    assert "1 CRC errors" in decoder and " 0 dropped" not in decoder and " 0 bytes skipped" not in decoder


@pytest.mark.slow
def test_run_command_in_a_window_under_xvfb(xvfb_display, tmp_path):
    """With a display, `run` opens the window and plays the trace in real time until it ends."""
    env = {k: v for k, v in os.environ.items() if k != "DROPLET_HEADLESS"}
    env["DISPLAY"] = xvfb_display
    proc = subprocess.run(CLI + ["run", "--trace", str(sources.route_trace("c")), "--duration", "3",
                                 "--size", "320x240", "--out", str(tmp_path), "--quiet"],
                          capture_output=True, text=True, env=env, timeout=300)
    assert proc.returncode == 0, proc.stderr[-2000:]
    samples = next(line for line in proc.stdout.splitlines() if line.startswith("samples:"))
    shown = int(samples.split(";")[1].split()[0])
    assert shown >= 3  # frames shown in the window over 3 s of real-time replay (few on a loaded machine)
    assert int(samples.split()[1]) >= 3 * 200 - 5  # every sample of those 3 s stepped the world
