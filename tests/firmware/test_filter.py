"""The C tilt filter (host build, through rig.filterlib) against a plain floating-point Python
reference of the same algorithm, plus its documented behaviour: start-up bias learning, still
tracking, acceleration rejection and recovery, reset, rates, Q14 output."""
from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from rig import accuracy
from rig.filterlib import FLAG_ACCEL_REJECTED, FLAG_GYRO_BIAS_LEARNING, FLAG_RECOVERING, FLAG_STILL, TiltFilter
from rig.imu_model import SensorErrors, raw_counts

COUNTS_PER_G = 8192.0
COUNTS_PER_DPS = 65.5


def reference_filter(accel: np.ndarray, gyro: np.ndarray, rate_hz: int) -> np.ndarray:
    """Float reference of firmware/core/tilt_filter.c (same constants and decisions, exact
    normalisation): gravity down (n,3)."""
    dt = 1.0 / rate_hz
    rad_per_count = math.radians(1.0) / COUNTS_PER_DPS
    kp, kp_fast, ki = 0.5, 5.0, 0.005
    learn_target, recovery_n, still_needed = 2 * rate_hz, 2 * rate_hz, rate_hz
    snap = 1
    while snap < rate_hz // 8:
        snap *= 2
    alpha = 1.0 / (8 * rate_hz)
    cos_gate = math.cos(math.radians(10.0))
    sin2_disagree, sin2_recovered = math.sin(math.radians(2.0)) ** 2, math.sin(math.radians(0.5)) ** 2
    g = np.array([0.0, 0.0, -1.0])
    bias = np.zeros(3)
    learn_sum, learn_acc, learn_n, learning = np.zeros(3), np.zeros(3), 0, True
    initialised, recovering, reject_n, fast_n, still_n, avg_n, disagree_n = False, True, 0, 0, 0, 0, 0
    prev = None
    out = np.empty((len(accel), 3))
    for i in range(len(accel)):
        a, w = accel[i].astype(float), gyro[i].astype(float)
        mag_sq = float(a @ a)
        mag_ok = 0.81 * 2**26 <= mag_sq <= 1.21 * 2**26
        if not initialised:
            if mag_sq != 0 and (mag_ok or reject_n >= rate_hz // 2):
                g = -a / math.sqrt(mag_sq)
                initialised, fast_n, reject_n, avg_n = True, rate_hz // 2, 0, 1
            else:
                reject_n += 1
                out[i] = g
                continue
        if learning:  # still stretches only: 3 deg/s and 0.03 g from the stretch's running mean
            if not mag_ok:
                learn_n = 0
            else:
                if learn_n > 0 and (np.any(np.abs(w * learn_n - learn_sum) > 197 * learn_n)
                                    or np.any(np.abs(a * learn_n - learn_acc) > 246 * learn_n)):
                    learn_n = 0
                if learn_n == 0:
                    learn_sum, learn_acc = np.zeros(3), np.zeros(3)
                learn_sum, learn_acc = learn_sum + w, learn_acc + a
                learn_n += 1
                if learn_n >= learn_target:
                    bias = learn_sum / learn_n
                    learning = False
                elif learn_n >= snap and learn_n & (learn_n - 1) == 0:  # at 2^k from 1/8 s on
                    bias = learn_sum / learn_n
                    if learn_n == snap:  # the estimate restarts from the stretch's mean direction
                        g = -learn_acc / np.linalg.norm(learn_acc)
                        fast_n, reject_n, avg_n = rate_hz // 2, 0, learn_n
        if prev is None:
            prev = w
        theta = ((w + prev) / 2 - bias) * rad_per_count * dt
        saturated = bool(np.any((w == 32767) | (w == -32768)))
        recovering = recovering or saturated
        d = w - bias
        still = mag_ok and bool(np.all(np.abs(d) <= 127))
        prev = w
        rejected = True
        if mag_ok:
            m = -a / math.sqrt(mag_sq)
            dot = float(m @ g)
            still_long = still_n >= still_needed
            long_rejection = reject_n >= recovery_n
            disagree = True
            if dot >= cos_gate or recovering or long_rejection:
                e = np.cross(m, g)
                disagree = dot < 0 or float(e @ e) > sin2_disagree
                fast = recovering or long_rejection
                k = kp_fast if (learning or fast_n > 0 or fast) else kp
                share = k * dt
                if avg_n > 0:  # the mean of the directions so far, weight 1/n
                    avg_n += 1
                    if 1.0 / avg_n > share:
                        share = 1.0 / avg_n
                    else:
                        avg_n = 0
                theta = theta + share * e
                if not learning:
                    bias = bias - ki * dt * e / rad_per_count
                recovering = saturated or (fast and (dot < 0 or float(e @ e) > sin2_recovered))
                reject_n, rejected = 0, False
            if still_long and disagree:  # still, off by 2 deg for 1/4 s: re-converge fast
                disagree_n += 1
                if disagree_n >= rate_hz // 4:
                    recovering = True
            else:
                disagree_n = 0
        else:
            disagree_n = 0
        if rejected:
            reject_n += 1
        fast_n = max(0, fast_n - 1)
        if learning:
            still_n = 0
        elif still:
            still_n += 1
            if still_n >= still_needed:
                bias = bias + d * alpha
        else:
            still_n = 0
        c = np.cross(g, theta)
        g = g + (1 - theta @ theta / 6) * c + np.cross(c, theta) / 2
        g /= np.linalg.norm(g)
        out[i] = g
    return out


@pytest.fixture(scope="module")
def accuracy_run():
    return accuracy.raw_run(accuracy.load_default(), "six")


@pytest.mark.slow
@pytest.mark.parametrize("calibration,rate_hz", [("six", 200), ("none", 200), ("six", 1000)])
def test_c_filter_matches_float_reference_on_the_accuracy_trajectory(calibration, rate_hz):
    script = accuracy.load_default()
    script.rate_hz = rate_hz
    if rate_hz != 200:
        script.duration = 28.0  # holds, slow tilts and flicks: keeps the Python loop short
    run = accuracy.raw_run(script, calibration)
    q30, _q14, _flags = TiltFilter(run.rate_hz).run(run.accel, run.gyro)
    ref = reference_filter(run.accel, run.gyro, run.rate_hz)
    diff = accuracy.tilt_error_deg(q30.astype(float) / 2**30, ref)
    assert np.sqrt(np.mean(diff**2)) < 0.005
    assert diff.max() < 0.05


def test_q14_output_is_the_rounded_q30_state(accuracy_run):
    q30, q14, _flags = TiltFilter(accuracy_run.rate_hz).run(accuracy_run.accel[:3000], accuracy_run.gyro[:3000])
    expected = np.clip((q30.astype(np.int64) + 32768) >> 16, -16384, 16384)
    assert np.array_equal(q14, expected)
    assert np.allclose(np.linalg.norm(q30.astype(float) / 2**30, axis=1), 1.0, atol=1e-4)


def still_samples(n: int, up=(0.0, 0.0, 1.0), bias_dps=(2.0, -3.0, 1.5), seed=1, noise=True):
    sensor = SensorErrors(accel_noise_g=0.003 if noise else 0.0, gyro_noise_rad_s=math.radians(0.05) if noise else 0.0,
                          gyro_bias_rad_s=tuple(math.radians(b) for b in bias_dps))
    return raw_counts(np.tile(up, (n, 1)), np.zeros((n, 3)), sensor, np.random.default_rng(seed))


def test_start_up_learning_lasts_two_seconds_and_finds_the_bias():
    accel, gyro = still_samples(800)
    f = TiltFilter(200)
    _q30, _q14, flags = f.run(accel, gyro)
    learning = (flags & FLAG_GYRO_BIAS_LEARNING) != 0
    assert learning[:399].all() and not learning[399:].any()
    assert np.allclose(f.gyro_bias_counts / COUNTS_PER_DPS, [2.0, -3.0, 1.5], atol=0.02)
    # still for 1 s after the learning: bias tracking announced
    still = (flags & FLAG_STILL) != 0
    assert not still[:598].any() and still[598:].all()  # 200 still samples after learning ends (399)


def test_learning_restarts_when_the_board_moves():
    accel, gyro = still_samples(1000)
    gyro = gyro.copy()
    gyro[100:120, 0] += int(50 * COUNTS_PER_DPS)  # a 50 deg/s jolt at 0.5 s
    accel[100:120] = accel[100:120]
    f = TiltFilter(200)
    _q30, _q14, flags = f.run(accel, gyro)
    learning = (flags & FLAG_GYRO_BIAS_LEARNING) != 0
    # the average restarts after the jolt, so learning ends 2 s after it, not at 2 s
    assert learning[500] and not learning[-1]
    assert np.allclose(f.gyro_bias_counts / COUNTS_PER_DPS, [2.0, -3.0, 1.5], atol=0.02)


def test_still_tracking_follows_a_bias_drift():
    accel, gyro = still_samples(200 * 40, bias_dps=(2.0, -3.0, 1.5))
    gyro = gyro.copy()
    gyro[200 * 5:, 1] += int(round(0.5 * COUNTS_PER_DPS))  # the bias moves by 0.5 deg/s at 5 s
    f = TiltFilter(200)
    q30, _q14, _flags = f.run(accel, gyro)
    assert abs(f.gyro_bias_counts[1] / COUNTS_PER_DPS - (-2.5)) < 0.03
    g = q30[-1:].astype(float) / 2**30
    assert accuracy.tilt_error_deg(g, np.array([[0.0, 0.0, -1.0]]))[0] < 0.2


def test_acceleration_far_from_one_g_is_rejected():
    accel, gyro = still_samples(600)
    f = TiltFilter(200)
    f.run(accel, gyro)
    before = f.gravity
    f.update([0, 0, int(1.3 * COUNTS_PER_G)], [int(g) for g in np.round(f.gyro_bias_counts)])
    assert f.flags & FLAG_ACCEL_REJECTED
    # a sideways jerk of 0.5 g at |a| = 1.1 g passes the magnitude window but not the direction gate
    f.update([int(0.45 * COUNTS_PER_G), 0, int(1.0 * COUNTS_PER_G)], [int(g) for g in np.round(f.gyro_bias_counts)])
    assert f.flags & FLAG_ACCEL_REJECTED
    assert accuracy.tilt_error_deg(f.gravity[None], before[None])[0] < 0.01


def test_a_still_board_recovers_a_wrong_estimate_within_a_quarter_second():
    """A wrong estimate (the accelerometer disagrees by 60 deg, gyro silent) on a board still for
    over 1 s: gated for 1/4 s (not the start of a shake), then the gate opens (RECOVERING) and the
    estimate converges to the accelerometer with the fast gain."""
    accel, gyro = still_samples(600)
    f = TiltFilter(200)
    f.run(accel, gyro)
    tilted = np.array([math.sin(math.radians(60)), 0.0, math.cos(math.radians(60))])
    acc2, gyr2 = still_samples(1400, up=tuple(tilted), seed=2)
    q30, _q14, flags = f.run(acc2, gyr2)
    rejected = (flags & FLAG_ACCEL_REJECTED) != 0
    assert rejected[:50].all() and not rejected[51:].any()
    assert (flags[51:60] & FLAG_RECOVERING).all()
    err = accuracy.tilt_error_deg(q30.astype(float) / 2**30, np.tile(-tilted, (len(q30), 1)))
    assert err[49] > 55
    assert err[50 + 200:].max() < 1.0  # within 1 s of the gate opening
    assert err[50 + 800:].max() < 0.3
    assert not (flags[-10:] & FLAG_RECOVERING).any()


def test_a_moving_board_recovers_after_two_seconds_of_rejection():
    """The same wrong estimate while the gyro says the board is not still (rates alternating by
    +-3 deg/s about the bias, no net turn): the gate opens only after 2 s of rejection."""
    accel, gyro = still_samples(600)
    f = TiltFilter(200)
    f.run(accel, gyro)
    tilted = np.array([math.sin(math.radians(60)), 0.0, math.cos(math.radians(60))])
    acc2, gyr2 = still_samples(1400, up=tuple(tilted), seed=2)
    gyr2 = gyr2.copy()
    gyr2[:, 1] += np.where(np.arange(len(gyr2)) % 2 == 0, 197, -197).astype(np.int16)
    q30, _q14, flags = f.run(acc2, gyr2)
    rejected = (flags & FLAG_ACCEL_REJECTED) != 0
    assert rejected[:399].all()
    assert (flags[400:420] & FLAG_RECOVERING).all()
    assert not (flags[:400] & FLAG_STILL).any()
    err = accuracy.tilt_error_deg(q30.astype(float) / 2**30, np.tile(-tilted, (len(q30), 1)))
    assert err[399] > 55
    assert err[400 + 200:].max() < 1.0


def test_reset_restarts_from_the_next_accelerometer_sample():
    accel, gyro = still_samples(600)
    f = TiltFilter(200)
    f.run(accel, gyro)
    bias = f.gyro_bias_counts
    f.reset()
    assert f.flags & FLAG_RECOVERING
    up = np.array([0.0, math.sin(math.radians(40)), math.cos(math.radians(40))])
    a, g = still_samples(1, up=tuple(up), seed=5, noise=False)
    f.update(a[0], g[0])
    assert accuracy.tilt_error_deg(f.gravity[None], -up[None])[0] < 0.05
    assert f.flags & FLAG_RECOVERING
    assert np.allclose(f.gyro_bias_counts, bias, atol=0.5)  # the bias survives the reset


def test_set_gyro_bias_ends_the_learning():
    f = TiltFilter(200)
    f.set_gyro_bias([131, -197, 98])
    f.update([0, 0, 8192], [131, -197, 98])
    assert not f.flags & FLAG_GYRO_BIAS_LEARNING
    assert np.allclose(f.gyro_bias_counts, [131, -197, 98], atol=0.01)


@pytest.mark.slow
@pytest.mark.parametrize("rate_hz", [100, 200, 500, 1000])
def test_tracks_the_accuracy_trajectory_at_every_rate(rate_hz):
    script = accuracy.load_default()
    script.rate_hz = rate_hz
    script.duration = 28.0  # holds, slow tilts and flicks
    run = accuracy.raw_run(script, "six")
    q30, _q14, _flags = TiltFilter(rate_hz).run(run.accel, run.gyro)
    err = accuracy.tilt_error_deg(q30.astype(float) / 2**30, run.gravity_true)
    assert accuracy.rms(err) < 0.15 and err[run.t > 1.0].max() < 0.6


def test_set_rate_keeps_estimate_and_rescales_integration():
    f = TiltFilter(100)
    f.set_gyro_bias([0, 0, 0])
    f.update([0, 0, 8192], [0, 0, 0])
    f.set_rate(400)
    # 90 deg/s about x for 1 s at 400 Hz, accelerometer rejected (zero): pure integration
    rate = int(round(90 * COUNTS_PER_DPS))
    for _ in range(400):
        f.update([0, 0, 0], [rate, 0, 0])
    # a rate change restarts the trapezoid: its first step takes the new sample for both ends
    angle = math.radians(rate / COUNTS_PER_DPS)
    expected = np.array([0.0, -math.sin(angle), -math.cos(angle)])  # dg/dt = g x w: roll +90 deg
    assert accuracy.tilt_error_deg(f.gravity[None], expected[None])[0] < 0.003


@settings(max_examples=40, deadline=None)
@given(st.lists(st.integers(-300, 300), min_size=3, max_size=3),
       st.lists(st.floats(-1, 1), min_size=3, max_size=3))
def test_pure_gyro_integration_is_a_rotation(rates_dps, start):
    """Constant rate, accelerometer rejected: the estimate turns as exp(-[w]x t) g0 does."""
    g0 = np.array(start) + np.array([0.0, 0.0, -1.5])
    g0 /= np.linalg.norm(g0)
    f = TiltFilter(200)
    f.update((-g0 * 8192).round().astype(int), [0, 0, 0])  # initialise from a clean sample
    f.set_gyro_bias([0, 0, 0])
    start_g = f.gravity
    counts = np.array([int(round(r * COUNTS_PER_DPS)) for r in rates_dps])
    for _ in range(200):
        f.update([0, 0, 0], counts)
    # trapezoid: the first step averages the previous (zero) rate and this one
    w = np.radians(counts / COUNTS_PER_DPS) * (199.5 / 200)
    angle = np.linalg.norm(w)
    if angle == 0:
        expected = start_g
    else:
        k = -w / angle  # the board turns by w: gravity turns the other way in the board frame
        expected = (start_g * math.cos(angle) + np.cross(k, start_g) * math.sin(angle)
                    + k * (k @ start_g) * (1 - math.cos(angle)))
    # third-order Rodrigues steps: what is left is the Q14 rounding of g in the products
    assert accuracy.tilt_error_deg(f.gravity[None], expected[None])[0] < 0.01
    assert abs(np.linalg.norm(f.gravity) - 1.0) < 1e-4


@settings(max_examples=60, deadline=None)
@given(st.integers(0, 2**32 - 1), st.sampled_from([100, 200, 1000]))
def test_any_counts_keep_a_unit_estimate(seed, rate_hz):
    """Full-range, saturated and garbage counts: no fixed-point overflow ever bends |g| off 1."""
    rng = np.random.default_rng(seed)
    n = 300
    accel = rng.integers(-32768, 32768, size=(n, 3))
    gyro = rng.integers(-32768, 32768, size=(n, 3))
    plausible = rng.random(n) < 0.5  # half the samples near 1 g, so the corrections run too
    accel[plausible] = (rng.standard_normal((plausible.sum(), 3)) * 0.02 + [0, 0, 1]) * 8192
    gyro[rng.random(n) < 0.3] = rng.integers(-400, 400, size=3)
    q30, q14, _flags = TiltFilter(rate_hz).run(accel.astype(np.int16), gyro.astype(np.int16))
    norm = np.linalg.norm(q30.astype(float) / 2**30, axis=1)
    assert np.all(np.abs(norm - 1.0) < 1e-3)
    assert np.all(np.abs(q14.astype(int)) <= 16384)


def test_saturated_gyro_reopens_the_gate_at_once():
    accel, gyro = still_samples(600)
    f = TiltFilter(200)
    f.run(accel, gyro)
    # a spin past the gyro's range: the estimate cannot follow, the accelerometer says 90 deg
    f.update([0, 0, 8192], [32767, 0, 0])
    side = np.array([0.0, -1.0, 0.0])
    a2, g2 = still_samples(200, up=(0.0, 1.0, 0.0), seed=4)
    q30, _q14, flags = f.run(a2, g2)
    assert flags[0] & FLAG_RECOVERING  # no 2 s wait after a saturated sample
    err = accuracy.tilt_error_deg(q30.astype(float) / 2**30, np.tile(side, (len(q30), 1)))
    assert err[-1] < 1.0


def test_no_estimate_without_a_plausible_accelerometer():
    f = TiltFilter(200)
    for _ in range(300):
        f.update([0, 0, 0], [0, 0, 0])
    assert f.flags & FLAG_ACCEL_REJECTED and f.flags & FLAG_RECOVERING
    assert f.gravity_q14 == (0, 0, -16384)  # the documented default until a sample arrives
    f.update([0, 0, 3 * 8192], [0, 0, 0])   # 3 g, but after 0.5 s of waiting: taken as a start
    assert accuracy.tilt_error_deg(f.gravity[None], np.array([[0.0, 0.0, -1.0]]))[0] < 0.01


def test_run_rejects_mismatched_arrays():
    with pytest.raises(ValueError, match=r"\(n, 3\)"):
        TiltFilter(200).run(np.zeros((5, 3)), np.zeros((4, 3)))


@pytest.mark.slow
@pytest.mark.parametrize("rate_hz", [100, 1000])
def test_bias_estimate_holds_over_the_whole_trajectory(rate_hz):
    """At the slowest and fastest rates the integral and still-tracking updates are far below one
    unit of the bias per step; carried fractions keep them from drifting or stalling."""
    script = accuracy.load_default()
    script.rate_hz = rate_hz
    run = accuracy.raw_run(script, "six")
    f = TiltFilter(rate_hz)
    f.run(run.accel, run.gyro)
    assert np.abs(f.gyro_bias_counts / COUNTS_PER_DPS - [2.0, -3.0, 1.5]).max() < 0.02


def test_reconverge_after_a_calibration_change_takes_half_a_second():
    """A new accelerometer calibration moves the measured direction by ~2 deg at once: with
    tf_reconverge the estimate follows within 0.5 s, without it the 2 s time constant shows."""
    accel, gyro = still_samples(800)
    shifted = accel.copy()
    shifted[:, 0] += 290  # offsets removed by a LEVEL: 2 deg of apparent tilt
    mean = shifted.astype(float).mean(axis=0)
    truth = -mean / np.linalg.norm(mean)
    errors = {}
    for boost in (False, True):
        f = TiltFilter(200)
        f.run(accel, gyro)
        if boost:
            f.reconverge()
            f.update(shifted[0], gyro[0])
            assert f.flags & FLAG_RECOVERING
        q30, _q14, _flags = f.run(shifted[1:101], gyro[1:101])  # 0.5 s
        errors[boost] = accuracy.tilt_error_deg(q30[-1:].astype(float) / 2**30, truth[None])[0]
    assert errors[True] < 0.2 < 1.0 < errors[False]
