"""The strongest accuracy check: rig/data/accuracy.yaml through the emulated board (the real
firmware .elf in simavr, its virtual MPU-6050 applying the script's sensor errors), the firmware's
own SAMPLE gravity compared with the truth at each sample's t_us. The host library replays the
SAMPLE's raw counts bit for bit, and Fusion runs on the same raw counts."""
from __future__ import annotations

import numpy as np
import pytest

from rig import accuracy, filterlib, protocol
from rig.accuracy import RawRun

pytestmark = pytest.mark.emulator_only
SHAKING = (31.0, 41.0)


def arrays(run: accuracy.BoardRun):
    assert run.decoder_stats["crc_errors"] == 0 and run.decoder_stats["dropped"] == 0
    return run.t, run.gravity_q14, run.accel, run.gyro, run.flags


@pytest.fixture(scope="module")
def uncalibrated_board():
    return arrays(accuracy.run_on_emulated_board(accuracy.load_default()))


@pytest.fixture(scope="module")
def levelled_board():
    run = accuracy.run_on_emulated_board(accuracy.load_default(), [protocol.Command(protocol.CommandId.LEVEL, 9, 0)])
    return arrays(run), run.acks


def truth_gravity(t):
    return accuracy.load_default().trajectory.truth(t).gravity


@pytest.mark.slow
def test_host_library_reproduces_the_firmware_bit_for_bit(uncalibrated_board):
    t, g, accel, gyro, flags = uncalibrated_board
    assert t[0] < 0.2 and t[-1] > 55.99 and len(t) == round((t[-1] - t[0]) * 200) + 1  # every sample
    _q30, q14, host_flags = filterlib.TiltFilter(200).run(accel, gyro)
    assert np.array_equal(q14, g)
    filter_bits = filterlib.FLAG_ACCEL_REJECTED | filterlib.FLAG_GYRO_BIAS_LEARNING | filterlib.FLAG_STILL | filterlib.FLAG_RECOVERING
    assert np.array_equal(host_flags, flags & filter_bits)


def test_uncalibrated_firmware_within_fusion_on_the_same_samples(uncalibrated_board):
    t, g, accel, gyro, _flags = uncalibrated_board
    truth = truth_gravity(t)
    ours = accuracy.tilt_error_deg(g.astype(float) / 16384, truth)
    fusion = accuracy.tilt_error_deg(accuracy.run_fusion(RawRun(t, truth, accel, gyro, 200, "none")), truth)
    assert accuracy.rms(ours) <= 1.1 * accuracy.rms(fusion)
    assert accuracy.rms(ours) < 3.0


@pytest.mark.slow
def test_levelled_firmware_meets_the_calibrated_goals(levelled_board):
    (t, g, accel, gyro, flags), acks = levelled_board
    assert [(a.command, a.tag, a.result) for a in acks] == [(protocol.CommandId.LEVEL, 9, protocol.AckResult.OK)]
    calibrated = (flags & protocol.SampleFlag.ACCEL_CALIBRATED) != 0
    assert calibrated.any() and calibrated[np.argmax(calibrated):].all()
    t_cal = t[np.argmax(calibrated)]
    assert t_cal < 1.5  # LEVEL averages 1 s of the still start
    truth = truth_gravity(t)
    err = accuracy.tilt_error_deg(g.astype(float) / 16384, truth)
    after = t >= t_cal + 0.5
    assert err[after & (t < 3.0)].max() < 1.0          # under 1 deg within 0.5 s of calibrating
    assert accuracy.rms(err[after]) <= 0.2               # overall RMS goal
    shaking = (t >= SHAKING[0]) & (t < SHAKING[1])
    assert err[shaking].max() <= 1.5                     # maximum while shaken
    # Fusion on the same raw counts, levelled by the same math from the same still second
    cal = filterlib.AccelCal()
    assert cal.level(accel[t < t_cal]) == filterlib.CAL_OK
    fusion_est = accuracy.run_fusion(RawRun(t, truth, cal.apply(accel), gyro, 200, "level"))
    fusion = accuracy.tilt_error_deg(fusion_est, truth)
    assert accuracy.rms(err[after]) <= 1.3 * accuracy.rms(fusion[after])


def test_levelled_run_reproduced_bit_for_bit(levelled_board):
    """The board's LEVEL averages the raw accelerometer of the 200 samples (1 s) that end with the
    last uncalibrated SAMPLE and applies the offsets from the next one: the host library, given
    the same samples, solves the same calibration and reproduces every gravity output."""
    (t, g, accel, gyro, flags), _acks = levelled_board
    first = int(np.argmax((flags & protocol.SampleFlag.ACCEL_CALIBRATED) != 0))
    cal = filterlib.AccelCal()
    assert cal.level(accel[first - 200:first]) == filterlib.CAL_OK
    used = accel.copy()
    used[first:] = cal.apply(accel[first:])
    _q30, q14, _flags = filterlib.TiltFilter(200).run(used, gyro)
    assert np.array_equal(q14, g)
