"""PNG, MP4 and GIF output, --size parsing, and render_headless end to end."""
from __future__ import annotations

import imageio.v2 as imageio
import numpy as np
import pytest
from PIL import Image

from viewer.app import render_headless
from viewer.errors import ViewerFailure, ViewerInputError
from viewer.sample_level import sample_frame
from viewer.video import VideoWriter, parse_size, write


def _frames(n, size=(64, 48)):
    w, h = size
    for k in range(n):
        img = np.zeros((h, w, 3), np.uint8)
        img[:, : (k + 1) * w // n] = (200, 60, 30)
        yield img


def test_parse_size():
    assert parse_size("1280x720") == (1280, 720)
    assert parse_size(" 640X480 ") == (640, 480)
    for bad in ("640", "x480", "0x10", "640x480x3", "99999x10"):
        with pytest.raises(ViewerInputError, match="--size"):
            parse_size(bad)


def test_png_folder_gif_and_mp4(tmp_path):
    assert write(_frames(4), tmp_path / "pngs") == 4
    pngs = sorted((tmp_path / "pngs").glob("frame_*.png"))
    assert len(pngs) == 4
    last = np.asarray(Image.open(pngs[-1]).convert("RGB"))
    assert last.shape == (48, 64, 3) and tuple(last[10, 60]) == (200, 60, 30)

    assert write(_frames(5), tmp_path / "a.gif", fps=10) == 5
    gif = Image.open(tmp_path / "a.gif")
    assert gif.n_frames == 5 and gif.size == (64, 48)

    assert write(_frames(6, size=(65, 49)), tmp_path / "a.mp4", fps=12) == 6  # odd size: padded
    reader = imageio.get_reader(tmp_path / "a.mp4")
    frames = [f for f in reader]
    reader.close()
    assert len(frames) == 6 and frames[0].shape == (50, 66, 3)
    # H.264 is lossy: compare the colour of a filled region with a tolerance.
    assert np.abs(frames[-1][20, 30].astype(int) - (200, 60, 30)).max() < 25


def test_frames_of_different_size_are_refused(tmp_path):
    w = VideoWriter(tmp_path / "x.gif")
    w.append(np.zeros((10, 10, 3), np.uint8))
    with pytest.raises(ViewerFailure, match="frame 1"):
        w.append(np.zeros((12, 10, 3), np.uint8))


def test_render_headless_writes_video_and_snapshot(tmp_path, gl_context):
    assert gl_context.error == "GL_NO_ERROR"
    frames = [sample_frame(pitch=0.02 * k, subdivisions=2) for k in range(3)]
    gif = render_headless(iter(frames), tmp_path / "replay.gif", size=(160, 120), fps=10)
    assert Image.open(gif).n_frames == 3
    calls = iter(frames)
    png = render_headless(lambda: next(calls, None), tmp_path / "last.png", size=(160, 120))
    img = np.asarray(Image.open(png).convert("RGB"))
    assert img.shape == (120, 160, 3) and img.std() > 10
    with pytest.raises(ViewerFailure, match="no frame"):
        render_headless(iter([]), tmp_path / "none.png", size=(32, 32))


def test_run_picks_headless_without_a_display(tmp_path, monkeypatch, gl_context):
    from viewer.app import run

    assert gl_context.error == "GL_NO_ERROR"
    monkeypatch.setenv("DROPLET_HEADLESS", "1")
    with pytest.raises(ViewerFailure, match="no output file"):
        run(iter([sample_frame(subdivisions=1)]))
    frames = [sample_frame(subdivisions=1, pitch=0.2 * k) for k in range(2)]
    out = run(iter(frames), out=tmp_path / "x.gif", size=(96, 64), fps=5, draw_hud=False)
    assert Image.open(out).n_frames == 2
