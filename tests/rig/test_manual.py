"""Keyboard / mouse tilt: the same rig.protocol.TiltSample stream a board sends."""
from __future__ import annotations

import math

import numpy as np
import pytest

from rig.manual import ManualTilt, make_sample
from rig.protocol import TiltSample
from viewer.camera import Camera


class FakeClock:
    """A settable clock (s) so the sample times are exact."""

    def __init__(self) -> None:
        self.now = 100.0

    def __call__(self) -> float:
        return self.now


def test_make_sample_encodes_gravity_accel_and_gyro_like_a_board():
    s = make_sample(7, 12345, math.radians(20), math.radians(-10), pitch_rate=math.radians(30))
    assert isinstance(s, TiltSample)
    assert (s.seq, s.t_us) == (7, 12345)
    assert s.pitch == pytest.approx(math.radians(20), abs=2e-4)
    assert s.roll == pytest.approx(math.radians(-10), abs=2e-4)
    np.testing.assert_allclose(np.array(s.accel) / 8192.0, -np.array(s.gravity), atol=2e-4)  # +1 g up at rest
    # gyro = (roll_rate, pitch_rate cos roll, -pitch_rate sin roll) in counts of 65.5 per deg/s
    np.testing.assert_allclose(np.array(s.gyro) / 65.5,
                               [0.0, 30 * math.cos(math.radians(-10)), -30 * math.sin(math.radians(-10))], atol=0.02)
    flat = make_sample(0, 0, 0.0, 0.0)
    assert flat.gravity_q14 == (0, 0, -16384)


def test_held_key_produces_samples_at_the_rate_with_rising_time():
    clock = FakeClock()
    tilt = ManualTilt(clock=clock, rate_hz=200.0, key_rate=math.radians(40))
    first = tilt.poll()
    assert len(first) == 1 and first[0].gravity_q14 == (0, 0, -16384)
    tilt.key_down("right")
    clock.now += 0.5
    samples = tilt.poll()
    assert len(samples) == 100
    t = np.array([s.t_us for s in samples])
    assert np.all(np.diff(t) == 5000) and t[0] == 5000
    seqs = [s.seq for s in samples]
    assert seqs == list(range(1, 101))
    # Default camera looks along -y: screen-right is the board's -x, so -x is lowered: pitch < 0.
    assert samples[-1].pitch == pytest.approx(-math.radians(20), abs=1e-3)
    assert samples[-1].gyro[1] == pytest.approx(-40 * 65.5, abs=2)
    tilt.key_up("right")
    clock.now += 0.1
    still = tilt.poll()
    assert len(still) == 20 and all(s.gyro == (0, 0, 0) for s in still)
    assert still[-1].gravity_q14 == samples[-1].gravity_q14


def test_tilt_is_limited_and_space_levels():
    clock = FakeClock()
    tilt = ManualTilt(clock=clock, max_tilt=math.radians(30))
    tilt.poll()
    tilt.key_down("up")
    clock.now += 5.0
    s = tilt.poll()[-1]
    assert abs(s.roll) == pytest.approx(math.radians(30), abs=1e-3)
    tilt.level()
    tilt.key_up("up")
    clock.now += 0.01
    assert tilt.poll()[-1].gravity_q14 == (0, 0, -16384)
    with pytest.raises(ValueError):
        tilt.key_down("sideways")


@pytest.mark.parametrize("azimuth_deg", [90.0, -90.0, 30.0])
def test_drag_lowers_the_side_the_mouse_moves_towards(azimuth_deg):
    cam = Camera(azimuth=math.radians(azimuth_deg))
    tilt = ManualTilt(clock=FakeClock())
    tilt.set_screen_axes(*cam.screen_axes())
    tilt.drag(40, 0)  # to the right on screen
    g = tilt.gravity()
    right, away = cam.screen_axes()
    assert np.dot(g[:2], right[:2]) > 0.1  # gravity leans towards screen-right: that side is low
    tilt.level()
    tilt.drag(0, -40)  # upwards on screen: away from the viewer
    assert np.dot(tilt.gravity()[:2], away[:2]) > 0.1
