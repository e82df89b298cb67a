"""The window path, under an Xvfb server this test starts (skipped only if Xvfb is not installed)."""
from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent.parent


def _run(display: str, snapshots: Path, extra_env: dict | None = None) -> subprocess.CompletedProcess:
    """Run window_session.py on `display`; DROPLET_HEADLESS only where extra_env sets it."""
    env = {k: v for k, v in os.environ.items() if k != "DROPLET_HEADLESS"}
    env.update(DISPLAY=display, **(extra_env or {}))
    return subprocess.run([sys.executable, str(HERE / "window_session.py"), str(snapshots)], cwd=ROOT, env=env,
                          capture_output=True, text=True, timeout=120)


@pytest.mark.slow
def test_window_shows_frames_takes_keys_and_resizes(xvfb_display, tmp_path):
    res = _run(xvfb_display, tmp_path)
    assert res.returncode == 0, res.stderr[-2000:]
    got = json.loads(res.stdout.strip().splitlines()[-1])
    assert got["shown"] == 16
    assert got["window_matches_render"] == [True, True]  # the window shows the renderer's image
    assert got["sizes"][0] == [320, 240] and got["sizes"][-1] == [400, 300]  # resized with the window
    assert got["help"][-1] is True and got["help"][0] is False  # H shows the key bindings
    assert got["pitch"] < 0  # RIGHT held: screen-right (board -x) lowered, as the camera looks along -y
    assert got["samples"] > 1 and got["t_us"] == sorted(got["t_us"])
    shots = list(tmp_path.glob("droplet-*.png"))  # P wrote a snapshot of the window's frame
    assert len(shots) == 1 and shots[0].stat().st_size > 1000


def test_droplet_headless_refuses_the_window_even_with_a_display(xvfb_display, tmp_path):
    res = _run(xvfb_display, tmp_path, {"DROPLET_HEADLESS": "1"})
    assert res.returncode != 0
    assert "DROPLET_HEADLESS=1" in res.stderr or "headless" in res.stderr
