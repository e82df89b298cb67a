"""Accuracy goals of issue 3 item 4 on the fixed trajectory rig/data/accuracy.yaml: our C filter
(host library) on Python-modelled raw MPU-6050 samples, against x-io Fusion 1.3, accelerometer-only
tilt and the hobby Euler-angle complementary filter on the same samples."""
from __future__ import annotations

import pytest

from rig import accuracy

SHAKING = "shaking 1.5 g, 5-10 Hz"
YAW = "yaw turn at 30 deg tilt"


@pytest.fixture(scope="module")
def calibrated():
    return accuracy.evaluate(accuracy.load_default(), "six")


@pytest.fixture(scope="module")
def uncalibrated():
    return accuracy.evaluate(accuracy.load_default(), "none", filters=("ours", "fusion"))


def test_segments_cover_the_trajectory():
    script = accuracy.load_default()
    seg = accuracy.SEGMENTS
    assert seg[0][1] == 0.0 and seg[-1][2] > script.duration
    assert all(a[2] == b[1] for a, b in zip(seg, seg[1:]))
    assert script.sensor.accel_bias_g != (0.0, 0.0, 0.0) and min(script.sensor.gyro_bias_rad_s) < -0.05


def test_calibrated_overall_rms_within_goal_and_fusion(calibrated):
    ours, fusion = calibrated.overall_rms("ours"), calibrated.overall_rms("fusion")
    assert ours <= 0.2
    assert ours <= 1.3 * fusion


def test_calibrated_shaking_max_within_goal(calibrated):
    assert calibrated.segment_max("ours", SHAKING) <= 1.5


def test_under_one_degree_within_half_a_second_of_the_still_start(calibrated):
    assert calibrated.settle_time("ours", 1.0) <= 0.5
    err, t = calibrated.errors_deg["ours"], calibrated.run.t
    assert err[(t >= 0.5) & (t < 3.0)].max() < 1.0


def test_uncalibrated_rms_within_fusion(uncalibrated):
    ours, fusion = uncalibrated.overall_rms("ours"), uncalibrated.overall_rms("fusion")
    assert ours <= 1.1 * fusion
    assert 1.0 < ours < 3.0  # the accelerometer bias's own limit, not a filter failure


def test_every_segment_far_better_than_accel_only_in_shaking(calibrated):
    assert calibrated.segment_max("accel_only", SHAKING) > 20 * calibrated.segment_max("ours", SHAKING)


def test_euler_complementary_filter_fails_yaw_turn_and_shaking(calibrated):
    """The hobby Euler-angle filter: gyro x/y as roll/pitch rates breaks in a tilted yaw turn, no
    acceleration rejection breaks it when shaken. The gravity-vector state does neither."""
    for seg in (YAW, SHAKING):
        assert calibrated.segment_max("euler_cf", seg) > 3.0
        assert calibrated.segment_max("euler_cf", seg) > 10 * calibrated.segment_max("ours", seg)


def test_flags_show_rejection_in_shaking_only(calibrated):
    flags, t = calibrated.flags, calibrated.run.t
    shaking = (t >= 31.0) & (t < 41.0)
    rejected = (flags & 0x01) != 0
    assert rejected[shaking].mean() > 0.3
    assert rejected[~shaking].mean() < 0.01
