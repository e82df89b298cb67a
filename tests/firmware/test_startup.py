"""Tilt right from power-up (issue 17): a board tilted around by hand during its first 3 s after
reset, then held still, is within 1 deg of the truth no later than 0.5 s after it is held still and
stays there (RMS <= 1 deg from then on). The start-up motions of rig/data/startup/ (different
speeds, tilts, yaw, put down flat, upside down; accelerometer offsets of a few mg) run through the
emulated board (the real firmware in simavr, its SAMPLE gravity against the truth) and through the
host library; plus the start-up learning's rules: the gyro bias only from still stretches, the
estimate from the accelerometer, gravity vectors within rounding of unit length."""
from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from rig import accuracy, startup
from rig.filterlib import FLAG_GYRO_BIAS_LEARNING, FLAG_RECOVERING, TiltFilter
from rig.imu_model import SensorErrors, raw_counts
from rig.protocol import SampleFlag

SCRIPTS = {s.name: s for s in startup.scripts()}
COUNTS_PER_DPS = 65.5


def test_the_start_up_motions_cover_the_cases():
    assert set(SCRIPTS) >= {"hand_1hz", "hand_2hz", "hand_slow", "yaw_spin", "put_down_flat", "upside_down"}
    for s in SCRIPTS.values():
        t = s.sample_times()
        truth = s.trajectory.truth(t)
        moving = np.degrees(np.abs(truth.angular_rate).max(axis=1)) > 1.0
        t_still = startup.held_still_from(s)
        assert t_still == 3.0 and moving[t < t_still].mean() > 0.8 and not moving[t >= t_still].any()
        assert max(abs(b) for b in s.sensor.accel_bias_g) <= 0.005  # "an accelerometer offset of a few mg"
        assert max(abs(b) for b in s.sensor.gyro_bias_rad_s) >= math.radians(1.5)
    flat = SCRIPTS["put_down_flat"].trajectory.truth(np.array([5.0])).gravity[0]
    upside = SCRIPTS["upside_down"].trajectory.truth(np.array([5.0])).gravity[0]
    assert flat[2] < -0.999 and upside[2] > 0.98


@pytest.mark.slow
@pytest.mark.emulator_only
@pytest.mark.parametrize("name", sorted(SCRIPTS))
def test_start_up_motion_on_the_emulated_board(name):
    script = SCRIPTS[name]
    run = accuracy.run_on_emulated_board(script)
    assert run.decoder_stats["crc_errors"] == 0 and run.decoder_stats["dropped"] == 0
    result = startup.evaluate_counts(script, run.t, run.gravity_q14.astype(float) / 16384, run.accel, run.gyro)
    assert result.ours.time_to_limit_s <= 0.5, f"{name}: {result.ours.time_to_limit_s:.3f} s to 1 deg"
    assert result.ours.rms_after_deg <= 1.0 and result.ours.max_after_deg < 1.0
    t_still = result.t_still
    # the start-up learning ends 2 s into the still stretch, not during the motion
    learning = (run.flags & SampleFlag.GYRO_BIAS_LEARNING) != 0
    assert learning[run.t < t_still].all() and not learning[run.t >= t_still + 2.1].any()
    # while held still the accelerometer is used, not gated away as the old filter's was
    rejected = (run.flags & SampleFlag.ACCEL_REJECTED) != 0
    assert not rejected[run.t >= t_still + 0.2].any()
    # every SAMPLE's gravity within rounding of unit length (was up to 1.32 LSB short while learning)
    assert _q14_norm_error_lsb(run.gravity_q14).max() <= 0.87
    # the host library, given the SAMPLEs' raw counts, reproduces the firmware bit for bit
    _q30, q14, _flags = TiltFilter(script.rate_hz).run(run.accel, run.gyro)
    assert np.array_equal(q14, run.gravity_q14)


@pytest.mark.parametrize("name", sorted(SCRIPTS))
def test_start_up_motion_through_the_host_library(name):
    result = startup.evaluate_host(SCRIPTS[name])
    assert result.ours.time_to_limit_s <= 0.5 and result.ours.rms_after_deg <= 1.0


def _moving_then_still(n_moving: int, n_still: int, bias_dps=(2.0, -3.0, 1.5), seed=3):
    """A board wobbling by hand (1.3 Hz, 20 deg) for n_moving samples, then still, at 200 Hz."""
    t = np.arange(n_moving + n_still) / 200.0
    wobble = np.where(t < n_moving / 200.0, np.radians(20) * np.sin(2 * np.pi * 1.3 * t), 0.0)
    rate = np.where(t < n_moving / 200.0, np.radians(20) * 2 * np.pi * 1.3 * np.cos(2 * np.pi * 1.3 * t), 0.0)
    down = np.stack([np.sin(wobble), np.zeros_like(t), -np.cos(wobble)], axis=1)  # pitch wobble
    sensor = SensorErrors(accel_noise_g=0.003, gyro_noise_rad_s=math.radians(0.05),
                          gyro_bias_rad_s=tuple(math.radians(b) for b in bias_dps))
    angular = np.stack([np.zeros_like(t), rate, np.zeros_like(t)], axis=1)
    accel, gyro = raw_counts(-down, angular, sensor, np.random.default_rng(seed))
    return accel, gyro, down


def test_gyro_bias_is_learned_from_the_still_stretch_only():
    accel, gyro, _down = _moving_then_still(600, 800)
    f = TiltFilter(200)
    seen = []
    for i in range(len(accel)):
        f.update(accel[i], gyro[i])
        seen.append(f.gyro_bias_counts / COUNTS_PER_DPS)
    seen = np.array(seen)
    # no still stretch of 1/8 s while moving: the bias stays at its start (zero)
    assert np.abs(seen[:600]).max() == 0.0
    # from 1/8 s (32 samples) into the still stretch the bias is its mean, then refined
    assert np.abs(seen[640] - [2.0, -3.0, 1.5]).max() < 0.05
    assert np.abs(seen[-1] - [2.0, -3.0, 1.5]).max() < 0.02
    learning = np.array([bool(x) for x in TiltFilter(200).run(accel, gyro)[2] & FLAG_GYRO_BIAS_LEARNING])
    assert learning[:999].all() and not learning[1000:].any()  # ends after 2 s (400 samples) of stillness


def test_a_still_stretch_restarts_the_estimate_from_its_mean_direction():
    """An estimate gone 30 deg off while moving (a gyro bias of 15 deg/s for 3 s, unknown) is
    replaced by the still stretch's mean accelerometer direction 1/8 s after the board stops."""
    accel, gyro, down = _moving_then_still(600, 400, bias_dps=(0.0, 15.0, 0.0))
    q30, _q14, flags = TiltFilter(200).run(accel, gyro)
    err = accuracy.tilt_error_deg(q30.astype(float) / 2**30, down)
    assert err[632:].max() < 0.3
    assert flags[632] & FLAG_RECOVERING and flags[632] & FLAG_GYRO_BIAS_LEARNING


def _q14_norm_error_lsb(q14: np.ndarray) -> np.ndarray:
    return np.abs(np.linalg.norm(q14.astype(float), axis=1) - 16384.0)


def test_gravity_within_rounding_of_unit_length_through_the_start_up():
    """A correctly rounded Q14 unit vector is at most sqrt(3)/2 = 0.866 LSB from 16384 in length;
    every output is, during the start-up learning, the snap and the fast gain too."""
    for s in SCRIPTS.values():
        run = accuracy.raw_run(s, "none")
        _q30, q14, flags = TiltFilter(200).run(run.accel, run.gyro)
        assert (flags & FLAG_GYRO_BIAS_LEARNING).any()
        assert _q14_norm_error_lsb(q14).max() <= 0.87, s.name
    run = accuracy.raw_run(accuracy.load_default(), "none")
    _q30, q14, _flags = TiltFilter(200).run(run.accel, run.gyro)
    assert _q14_norm_error_lsb(q14).max() <= 0.87


@settings(max_examples=40, deadline=None)
@given(st.integers(0, 2**32 - 1), st.sampled_from([100, 200, 1000]))
def test_any_counts_give_gravity_within_rounding_of_unit_length(seed, rate_hz):
    rng = np.random.default_rng(seed)
    n = 400
    accel = rng.integers(-32768, 32768, size=(n, 3))
    gyro = rng.integers(-32768, 32768, size=(n, 3))
    plausible = rng.random(n) < 0.6
    accel[plausible] = (rng.standard_normal((plausible.sum(), 3)) * 0.02 + rng.standard_normal(3)) * 8192 / 1.7
    gyro[rng.random(n) < 0.5] = rng.integers(-300, 300, size=3)
    _q30, q14, _flags = TiltFilter(rate_hz).run(np.clip(accel, -32768, 32767).astype(np.int16), gyro.astype(np.int16))
    assert _q14_norm_error_lsb(q14[1:]).max() <= 0.87
