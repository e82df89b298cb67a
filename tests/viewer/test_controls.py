"""The window's controls and the HUD text: keys, drags and zoom reach the tilt listener and the camera."""
from __future__ import annotations

import numpy as np
import pytest

from rig.manual import ManualTilt


class FakeClock:
    """A settable clock (s) so the sample times are exact."""

    def __init__(self) -> None:
        self.now = 100.0

    def __call__(self) -> float:
        return self.now


def test_hud_lines_show_link_surface_and_tilt():
    from viewer.hud import Hud

    hud = Hud()
    lines = hud.lines({"fps": 59.94, "frame_ms": 16.68, "sim_ms": 4.2,
                       "link": {"frames_per_s": 199.6, "dropped": 3, "crc_errors": 1, "latency_ms": 2.25},
                       "surface": {"method": "marching", "cube_size": 0.075}, "source": "board /dev/ttyUSB0"},
                      np.array([0.0, 0.0, -1.0]), triangles=1566)
    text = "\n".join(lines)
    for part in ("fps 59.9", "frame 16.7 ms", "smooth <= 18", "sim + surface 4.2 ms", "link 200 f/s", "lost 3",
                 "crc 1", "2.2 ms", "marching  cube 0.075  1,566 triangles", "tilt from board /dev/ttyUSB0"):
        assert part in text, part
    assert "link: no board" in "\n".join(hud.lines({}, np.array([0.0, 0.0, -1.0]), 0))
    hud.record_frame(12.0)
    hud.record_frame(float("nan"))
    assert list(hud.frame_ms) == [12.0]


def test_window_controls_keys_zoom_and_orbit(renderer):
    from viewer.app import WindowControls
    from viewer.sample_level import sample_frame

    tilt = ManualTilt(clock=FakeClock())
    controls = WindowControls(renderer, tilt)
    renderer.render(sample_frame(), draw_hud=False)
    controls.key("h", True)
    assert renderer.hud.show_help
    controls.key("h", False)  # releases do nothing
    assert renderer.hud.show_help
    controls.key("u", True)
    assert not renderer.hud.visible
    controls.key("p", True)
    assert controls.snapshot_requested
    start = renderer.last_distance
    controls.zoom(2.0)
    assert renderer.camera.distance == pytest.approx(start * 0.81)
    controls.key("minus", True)
    assert renderer.camera.distance == pytest.approx(start * 0.9)
    azimuth = renderer.camera.azimuth
    controls.drag(50, 0, left=False, right=True)  # orbit: the tilt directions turn with the camera
    assert renderer.camera.azimuth == pytest.approx(azimuth - 0.5)
    np.testing.assert_allclose(tilt.screen_right, renderer.camera.screen_axes()[0])
    controls.key("d", True)
    assert tilt._held == {"right": True}
    controls.key("d", False)
    controls.drag(10, 0, left=True, right=False)
    assert tilt.pitch != 0.0 or tilt.roll != 0.0
    controls.key("space", True)
    assert (tilt.pitch, tilt.roll) == (0.0, 0.0)
    controls.key("escape", True)
    assert controls.quit


def test_l_and_g_ask_the_board_to_level_and_to_calibrate_its_gyro(renderer):
    from viewer.app import WindowControls

    asked = []
    controls = WindowControls(renderer, None, on_command=asked.append)
    controls.key("l", True)
    controls.key("l", False)
    controls.key("g", True)
    assert asked == ["LEVEL", "CALIBRATE_GYRO"]


def test_the_hud_lists_the_board_state_in_words():
    from viewer.hud import Hud

    hud = Hud()
    text = "\n".join(hud.lines({"board": ["not calibrated - press L on a flat desk"]},
                               np.array([0.0, 0.0, -1.0]), 0))
    assert "not calibrated - press L on a flat desk" in text
