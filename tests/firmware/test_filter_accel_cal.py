"""The C accelerometer calibration (host build, rig.filterlib) against the same math in Python:
flat-on-desk offsets, six-position offset and scale, apply with rounding and saturation, and the
error codes that leave a calibration untouched."""
from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from rig import accuracy
from rig.filterlib import CAL_BAD_COUNT, CAL_BAD_RANGE, CAL_NOT_LEVEL, CAL_OK, AccelCal
from rig.imu_model import SensorErrors

ONE_G = 8192


def round_half_away(num: int, den: int) -> int:
    q = (abs(num) + den // 2) // den
    return q if num >= 0 else -q


def apply_reference(raw, offset, scale_q14):
    v = (np.asarray(raw, dtype=np.int64) - np.asarray(offset)) * np.asarray(scale_q14)
    v = np.where(v >= 0, (v + 8192) >> 14, -((-v + 8192) >> 14))
    return np.clip(v, -32768, 32767)


@settings(max_examples=200, deadline=None)
@given(st.lists(st.integers(-32768, 32767), min_size=3, max_size=3),
       st.lists(st.integers(-1638, 1638), min_size=3, max_size=3),
       st.lists(st.integers(13107, 20480), min_size=3, max_size=3))
def test_apply_matches_reference(raw, offset, scale):
    cal = AccelCal()
    for i in range(3):
        cal.struct.offset[i], cal.struct.scale_q14[i] = offset[i], scale[i]
    assert cal.apply(np.array(raw))[0].tolist() == apply_reference(raw, offset, scale).tolist()


def test_identity_leaves_counts_alone():
    cal = AccelCal()
    raw = np.array([[0, 0, 8192], [-32768, 32767, 1], [123, -456, 789]])
    assert np.array_equal(cal.apply(raw), raw)
    assert not cal.valid and cal.offset == (0, 0, 0) and cal.scale_q14 == (16384, 16384, 16384)


def test_level_sets_offsets_so_the_flat_board_reads_one_g():
    rng = np.random.default_rng(4)
    raw = np.round(rng.normal([246, -164, 8192 + 205], 25, size=(200, 3))).astype(np.int16)
    cal = AccelCal()
    assert cal.level(raw) == CAL_OK and cal.valid
    sums = raw.astype(np.int64).sum(axis=0)
    mean = [round_half_away(int(s), 200) for s in sums]
    assert cal.offset == (mean[0], mean[1], mean[2] - ONE_G)
    assert np.abs(cal.apply(raw).mean(axis=0) - [0, 0, ONE_G]).max() < 1.0


def test_level_keeps_the_scale_of_a_six_position_calibration():
    cal = AccelCal()
    cal.struct.scale_q14[2] = 16000  # the z axis reads 2.4 % high
    raw = np.tile([10, -20, 8400], (100, 1))
    assert cal.level(raw) == CAL_OK
    assert cal.scale_q14[2] == 16000
    assert abs(int(cal.apply(raw)[0, 2]) - ONE_G) <= 1


def six_pose_means(offset, gain):
    """Mean raw readings of the six poses (+x,-x,+y,-y,+z,-z up) for a sensor that reads
    raw = gain * true + offset, level poses (ideal)."""
    poses = []
    for up in accuracy.POSES_UP:
        poses.append(np.round(np.asarray(gain) * up * ONE_G + np.asarray(offset)).astype(np.int64))
    return poses


def test_six_position_solves_offset_and_scale():
    offset, gain = np.array([246, -164, 205]), np.array([1.01, 0.992, 1.012])
    poses = [np.tile(p, (200, 1)) for p in six_pose_means(offset, gain)]
    cal = AccelCal()
    assert cal.six(poses) == CAL_OK and cal.valid
    for i in range(3):
        plus, minus = poses[2 * i][0, i], poses[2 * i + 1][0, i]
        assert cal.offset[i] == round_half_away(int(plus + minus), 2)
        assert cal.scale_q14[i] == round_half_away(2 * ONE_G * 16384, int(plus - minus))
    # every pose now reads +-1 g on its axis within a count
    for p, up in zip(poses, accuracy.POSES_UP):
        assert np.abs(cal.apply(p[:1])[0] - up * ONE_G).max() <= 1


def test_six_position_on_modelled_sensor_removes_bias_and_scale():
    sensor = SensorErrors(accel_noise_g=0.003, accel_bias_g=(0.03, -0.02, 0.025), accel_scale_error=(0.01, -0.008, 0.012))
    cal = accuracy.calibrate("six", sensor, seed=11, rate_hz=200)
    true_offset = np.array(sensor.accel_bias_g) * ONE_G
    true_scale = 16384 / (1 + np.array(sensor.accel_scale_error))
    assert np.abs(np.array(cal.offset) - true_offset).max() < 4      # < 0.5 mg
    assert np.abs(np.array(cal.scale_q14) - true_scale).max() < 12   # < 0.08 %


@pytest.mark.parametrize("bad_pose,expect", [(0, CAL_NOT_LEVEL), (5, CAL_NOT_LEVEL)])
def test_six_position_rejects_a_wrong_pose(bad_pose, expect):
    poses = [np.tile(p, (50, 1)) for p in six_pose_means([0, 0, 0], [1, 1, 1])]
    poses[bad_pose] = poses[(bad_pose + 2) % 6]  # the user held the wrong side up
    cal = AccelCal()
    assert cal.six(poses) == expect
    assert not cal.valid and cal.offset == (0, 0, 0)


def test_six_position_rejects_implausible_scale_and_empty_pose():
    poses = [np.tile(p, (50, 1)) for p in six_pose_means([0, 0, 0], [1.4, 1, 1])]
    cal = AccelCal()
    assert cal.six(poses) == CAL_BAD_RANGE
    poses = [np.tile(p, (50, 1)) for p in six_pose_means([0, 0, 0], [1, 1, 1])]
    poses[3] = np.zeros((0, 3), dtype=np.int64)
    assert cal.six(poses) == CAL_BAD_COUNT
    assert not cal.valid


def test_level_rejects_a_board_on_its_side_or_far_off():
    cal = AccelCal()
    assert cal.level(np.tile([8192, 0, 0], (10, 1))) == CAL_NOT_LEVEL
    assert cal.level(np.tile([2000, 0, 8192], (10, 1))) == CAL_BAD_RANGE   # 0.24 g off: not a bias
    assert cal.level(np.zeros((0, 3))) == CAL_BAD_COUNT
    assert not cal.valid


def test_calibrated_tilt_error_drops_from_the_bias_limit():
    """The point of calibrating: accel-only tilt on a still tilted board goes from over 1 deg to under 0.1."""
    sensor = SensorErrors(accel_noise_g=0.003, accel_bias_g=(0.03, -0.02, 0.025), accel_scale_error=(0.01, -0.008, 0.012))
    up = np.array([math.sin(math.radians(30)), 0.0, math.cos(math.radians(30))])
    raw = accuracy.pose_samples(up, sensor, np.random.default_rng(9), 200, tilt_deg=0.0)
    cal = accuracy.calibrate("six", sensor, seed=12, rate_hz=200)
    before = accuracy.tilt_error_deg(-raw.mean(axis=0)[None], -up[None])[0]
    after = accuracy.tilt_error_deg(-cal.apply(raw).astype(float).mean(axis=0)[None], -up[None])[0]
    assert before > 1.0 and after < 0.1
