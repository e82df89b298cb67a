"""`droplet-rig calibrate` against the emulated board (the real firmware in tilt-emu, its virtual
MPU-6050 following a script): LEVEL, the six positions, the gyroscope and clearing, NOT_STILL
answered, and the calibration surviving a reset of the board (its EEPROM file)."""
from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import pytest
import serial

from rig.board import START_BYTE, BoardOptions, EmulatedBoard, FrameReader
from rig.protocol import Sample, SampleFlag, Status, StatusFlag

ROOT = Path(__file__).resolve().parents[2]
DATA = Path(__file__).resolve().parent / "data"
STILL_BIASED = ROOT / "rig" / "data" / "firmware" / "still_biased.yaml"


def calibrate(script, mode, eeprom, speed=2.0):
    """Run the CLI against a fresh emulated board; (exit code, stdout, stderr)."""
    board = EmulatedBoard(script, BoardOptions(speed=speed, eeprom=eeprom))
    with board:
        proc = subprocess.run([sys.executable, "-m", "rig.cli", "calibrate", "--port", board.port, mode],
                              capture_output=True, text=True, timeout=300, cwd=ROOT)
        assert board.wait(10) == 0  # the CLI closed the port: the board saved its EEPROM and ended
    assert "Traceback" not in proc.stderr
    return proc.returncode, proc.stdout, proc.stderr


def after_reset(script, eeprom, until_s=2.0):
    """A fresh board (a reset) with the same EEPROM file: its frames up to until_s."""
    with EmulatedBoard(script, BoardOptions(speed=0.0, eeprom=eeprom)) as board:
        ser = serial.Serial(board.port, 115200, timeout=0.2)
        ser.write(START_BYTE)
        frames = FrameReader(ser).read_until(lambda fs: isinstance(fs[-1], Sample) and fs[-1].t >= until_s, 60)
        ser.close()
        board.wait(10)
    return [f for f in frames if isinstance(f, Sample)], [f for f in frames if isinstance(f, Status)]


def tilt_deg(s: Sample) -> float:
    import math

    return math.degrees(math.acos(max(-1.0, min(1.0, -s.gravity[2]))))


@pytest.mark.slow
@pytest.mark.emulator_only
def test_level_then_clear_and_the_calibration_survives_a_reset(tmp_path):
    eeprom = tmp_path / "eeprom.bin"
    script = STILL_BIASED
    code, out, err = calibrate(script, "--level", eeprom)
    assert code == 0, err
    assert "not calibrated" in out and "[##############################] 100%" in out
    off = float(re.search(r"now reads ([0-9.]+) deg off level", out).group(1))
    assert off <= 0.3
    offsets = [int(v) for v in re.findall(r"([+-]\d+) counts", out)]
    assert [round(v / 8.192) for v in offsets] == [30, -20, 25]  # the script's accelerometer bias, mg
    samples, statuses = after_reset(script, eeprom)
    assert statuses[0].flags & StatusFlag.ACCEL_CAL_VALID
    assert all(s.flags & SampleFlag.ACCEL_CALIBRATED for s in samples)
    assert max(tilt_deg(s) for s in samples if s.t >= 1.0) < 0.2  # uncalibrated it reads 2 deg off
    code, out, err = calibrate(script, "--clear", eeprom, speed=0.0)
    assert code == 0, err and "cleared" in out
    samples, statuses = after_reset(script, eeprom, 1.0)
    assert not statuses[0].flags & StatusFlag.ACCEL_CAL_VALID
    assert not any(s.flags & SampleFlag.ACCEL_CALIBRATED for s in samples)


@pytest.mark.slow
@pytest.mark.emulator_only
def test_six_positions_guided_and_kept_over_a_reset(tmp_path):
    eeprom = tmp_path / "eeprom.bin"
    script = DATA / "six_pose.yaml"
    code, out, err = calibrate(script, "--six", eeprom, speed=3.0)
    assert code == 0, err
    for k, name in enumerate(["+x up", "-x up", "+y up", "-y up", "+z up", "-z up"], start=1):
        assert f"Pose {k} of 6: {name}" in out and f"  {name} done." in out
    assert "component side DOWN" in out and "X arrow" in out
    g = float(re.search(r"calibrated \|a\| = ([0-9.]+) g", out).group(1))
    assert abs(g - 1.0) < 0.005
    scales = [float(v) for v in re.findall(r"[xyz] (\d\.\d{4})", out)]
    # the script's scale errors +2, -1.5, +1 %: the calibration divides them out
    assert scales == pytest.approx([1 / 1.02, 1 / 0.985, 1 / 1.01], abs=0.002)
    samples, statuses = after_reset(script, eeprom, 3.0)
    assert statuses[0].flags & StatusFlag.ACCEL_CAL_VALID
    assert all(s.flags & SampleFlag.ACCEL_CALIBRATED for s in samples)
    assert max(tilt_deg(s) for s in samples if s.t >= 1.0) < 0.2


@pytest.mark.slow
@pytest.mark.emulator_only
def test_gyro_prints_the_bias_it_measured(tmp_path):
    code, out, err = calibrate(STILL_BIASED, "--gyro", tmp_path / "eeprom.bin")
    assert code == 0, err
    bias = [float(v) for v in re.findall(r"[xyz] ([+-]\d+\.\d\d) deg/s", out)]
    assert bias == pytest.approx([2.0, -3.0, 1.5], abs=0.05)


@pytest.mark.slow
@pytest.mark.emulator_only
def test_a_bump_during_the_average_is_answered_and_tried_again(tmp_path):
    code, out, err = calibrate(DATA / "bumped_at_start.yaml", "--level", tmp_path / "eeprom.bin", speed=1.0)
    assert code == 0, err
    assert "NOT_STILL" in out and "Trying again." in out and "LEVEL done." in out


@pytest.mark.parametrize("args,words", [
    (["--port", "/dev/ttyNOPE9"], "/dev/ttyNOPE9: no such serial port"),
    (["--port", "/dev/null", "--pose-timeout", "0"], "--pose-timeout must be positive"),
    (["--level", "--six"], "not allowed with argument"),
])
@pytest.mark.slow
def test_bad_input_is_one_line_and_exit_2(args, words):
    proc = subprocess.run([sys.executable, "-m", "rig.cli", "calibrate", *args], capture_output=True, text=True,
                          timeout=60, cwd=ROOT)
    assert proc.returncode == 2 and words in proc.stderr and "Traceback" not in proc.stderr
