"""The firmware through a board: the emulated board (the real tilt.elf in libsimavr, virtual
MPU-6050 on its TWI, UART on a pty) or, with `pytest --port /dev/ttyUSB0`, a real Uno/Nano on the
desk. Tests marked emulator_only use scripted motion, unplugging or a clone's WHO_AM_I."""
from __future__ import annotations

import contextlib
import math
import subprocess
import time

import pytest

from rig.board import FrameReader
from rig.protocol import (
    Ack,
    AckResult,
    Command,
    CommandId,
    Decoder,
    Hello,
    Sample,
    SampleFlag,
    Status,
    StatusFlag,
    encode,
)

DATA = __import__("pathlib").Path(__file__).resolve().parent / "data"
STILL_BIASED = DATA.parent.parent.parent / "rig" / "data" / "firmware" / "still_biased.yaml"
ACCEPTED_WHO_AM_I = {0x68, 0x70, 0x98}


class Link:
    """Frames from the board port, decoded in order, with command helpers."""

    def __init__(self, ser):
        self.ser = ser
        self.reader = FrameReader(ser, Decoder())
        self.decoder = self.reader.decoder
        self.tag = 0

    def read_until(self, until, timeout_s: float = 60.0) -> list:
        return self.reader.read_until(until, timeout_s)

    def samples_until(self, t_s: float, timeout_s: float = 60.0) -> list:
        """Frames up to and including the first SAMPLE at or after device time t_s."""
        return self.read_until(lambda fs: bool(fs) and isinstance(fs[-1], Sample) and fs[-1].t >= t_s,
                               timeout_s)

    def send(self, command: int, arg: int = 0) -> int:
        self.tag = (self.tag + 1) & 0xFF
        self.ser.write(encode(Command(int(command), self.tag, arg)))
        return self.tag

    def command(self, command: int, arg: int = 0, timeout_s: float = 30.0) -> tuple[Ack, list]:
        """Send a command; returns its ACK and the frames read until then."""
        tag = self.send(command, arg)
        frames = self.read_until(lambda fs: bool(fs) and isinstance(fs[-1], Ack) and fs[-1].tag == tag,
                                 timeout_s)
        ack = frames[-1]
        assert ack.command == int(command)
        return ack, frames


@contextlib.contextmanager
def board_link(script, **options):
    """A Link to a fresh emulated board (speed 0 unless given) on `script`."""
    import serial

    from rig.board import START_BYTE, BoardOptions, EmulatedBoard

    with EmulatedBoard(script, BoardOptions(**{"speed": 0.0, **options})) as board:
        ser = serial.Serial(board.port, 115200, timeout=0.2)
        ser.write(START_BYTE)
        try:
            yield Link(ser)
        finally:
            ser.close()
            board.wait(10)  # a normal exit: the emulator saves its EEPROM file


def of(frames, kind) -> list:
    return [f for f in frames if isinstance(f, kind)]


def tilt_error_deg(sample: Sample, truth=(0.0, 0.0, -1.0)) -> float:
    g = sample.gravity
    dot = sum(a * b for a, b in zip(g, truth))
    return math.degrees(math.acos(max(-1.0, min(1.0, dot))))


def mean(xs) -> float:
    xs = list(xs)
    return sum(xs) / len(xs)


def test_hello_after_start(emulated_board):
    link = Link(emulated_board)
    frames = link.read_until(lambda fs: len(of(fs, Sample)) >= 5, 10)
    hello = frames[0]
    assert isinstance(hello, Hello)
    assert (hello.fw_major, hello.rate_hz, hello.baud) == (1, 200, 115200)
    assert hello.who_am_i in ACCEPTED_WHO_AM_I
    status = of(frames, Status)[0]
    assert status.flags & StatusFlag.STREAMING and not status.flags & StatusFlag.SENSOR_LOST
    assert link.decoder.stats.crc_errors == link.decoder.stats.bytes_skipped == 0


@pytest.mark.slow
def test_samples_at_rate_with_consecutive_sequence_for_60_s(emulated_board):
    link = Link(emulated_board)
    frames = link.samples_until(60.0, timeout_s=120)
    samples = of(frames, Sample)
    assert [s.seq for s in samples] == list(range(len(samples)))
    assert link.decoder.stats.dropped == 0
    dts = [b.t_us - a.t_us for a, b in zip(samples, samples[1:])]
    assert max(abs(dt - 5000) for dt in dts) <= 100, "200 Hz: 5 ms between samples"
    assert (samples[-1].t_us - samples[0].t_us) / (len(samples) - 1) == pytest.approx(5000, abs=0.5)
    statuses = [s for s in of(frames, Status) if s.t_us >= 500_000]
    assert len(statuses) == pytest.approx(60, abs=1), "STATUS once a second"
    assert all(s.i2c_errors == 0 and s.tx_dropped == 0 and not s.sensor_lost for s in statuses)
    assert not any(s.flags & SampleFlag.TX_OVERFLOW for s in samples)
    # the start-up gyro bias learning (2 s still) ends and the filter reports the board still
    assert samples[0].flags & SampleFlag.GYRO_BIAS_LEARNING
    assert not samples[-1].flags & SampleFlag.GYRO_BIAS_LEARNING and samples[-1].flags & SampleFlag.STILL


def test_set_rate(emulated_board):
    link = Link(emulated_board)
    link.samples_until(0.5)
    for bad in (0, 99, 1001):
        ack, _ = link.command(CommandId.SET_RATE, bad)
        assert ack.result == AckResult.BAD_ARGUMENT
    ack, _ = link.command(CommandId.SET_RATE, 100)
    assert ack.result == AckResult.OK
    t_ack = link.samples_until(0)[-1].t
    samples = of(link.samples_until(t_ack + 3.0), Sample)[1:]
    dts = [b.t_us - a.t_us for a, b in zip(samples, samples[1:])]
    assert len(dts) > 250 and all(abs(dt - 10000) <= 100 for dt in dts)
    assert link.decoder.stats.dropped == 0
    ack, frames = link.command(CommandId.REQUEST_HELLO)
    assert ack.result == AckResult.OK and of(frames, Hello)[-1].rate_hz == 100


def test_commands_are_acknowledged(emulated_board):
    link = Link(emulated_board)
    link.samples_until(0.3)
    ack, frames = link.command(CommandId.REQUEST_HELLO)
    assert ack.result == AckResult.OK and isinstance(of(frames, Hello)[-1], Hello)
    assert link.command(CommandId.ACCEL_CAL_POSE, 6)[0].result == AckResult.BAD_ARGUMENT
    assert link.command(CommandId.ACCEL_CAL_SAVE)[0].result == AckResult.BAD_ARGUMENT  # no poses yet
    assert link.command(0x42)[0].result == AckResult.UNKNOWN_COMMAND
    corrupted = bytearray(encode(Command(CommandId.STOP, 1, 0)))
    corrupted[4] ^= 0x10
    emulated_board.write(bytes(corrupted))

    ack, _ = link.command(CommandId.STOP)
    assert ack.result == AckResult.OK
    frames = link.read_until(lambda fs: len(of(fs, Status)) >= 2, 10)
    assert not of(frames, Sample), "no SAMPLE after STOP"
    status = of(frames, Status)[-1]
    assert not status.flags & StatusFlag.STREAMING
    assert status.rx_bad == 2, "the unknown command and the corrupted frame"
    assert link.command(CommandId.START)[0].result == AckResult.OK
    assert len(of(link.read_until(lambda fs: len(of(fs, Sample)) >= 10, 10), Sample)) == 10

    ack, frames = link.command(CommandId.CALIBRATE_GYRO)
    assert ack.result == AckResult.OK
    assert len(of(frames, Sample)) >= 2 * 200 - 5, "acknowledged after averaging 2 s"


@pytest.mark.slow
def test_level_command_applied(emulated_board, request):
    on_emulator = not request.config.getoption("--port")
    link = Link(emulated_board)
    before = [s for s in of(link.samples_until(4.0), Sample) if s.t >= 3.0]
    assert not before[-1].flags & SampleFlag.ACCEL_CALIBRATED
    ack, frames = link.command(CommandId.LEVEL)
    assert ack.result == AckResult.OK
    assert len(of(frames, Sample)) >= 200 - 5, "acknowledged after averaging 1 s"
    t_ack = link.samples_until(0)[-1].t
    after = of(link.samples_until(t_ack + 4.0), Sample)
    assert all(s.flags & SampleFlag.ACCEL_CALIBRATED for s in after)
    # the board tells the filter (tf_reconverge): a fast pull toward the corrected accelerometer
    assert after[0].flags & SampleFlag.RECOVERING
    err_after = mean(tilt_error_deg(s) for s in after if s.t >= t_ack + 3.0)
    assert err_after < 0.1
    if on_emulator:  # the script's accelerometer bias (30, -20, 25) mg tilts gravity by 2 degrees
        assert mean(tilt_error_deg(s) for s in before) > 1.5
    status = of(link.read_until(lambda fs: len(of(fs, Status)) >= 1, 5), Status)[-1]
    assert status.flags & StatusFlag.ACCEL_CAL_VALID
    assert link.command(CommandId.ACCEL_CAL_CLEAR)[0].result == AckResult.OK
    assert not of(link.read_until(lambda fs: len(of(fs, Sample)) >= 3, 5), Sample)[-1].flags \
        & SampleFlag.ACCEL_CALIBRATED


@pytest.mark.slow
@pytest.mark.emulator_only
@pytest.mark.board(script=DATA / "moving.yaml")
def test_level_refused_while_moving(emulated_board):
    link = Link(emulated_board)
    link.samples_until(4.0)
    assert link.command(CommandId.LEVEL)[0].result == AckResult.NOT_STILL
    assert not of(link.samples_until(link.samples_until(0)[-1].t + 0.5), Sample)[-1].flags \
        & SampleFlag.ACCEL_CALIBRATED


@pytest.mark.emulator_only
@pytest.mark.board(unplug=[(3.0, 4.5)])
def test_sensor_unplugged_and_replugged(emulated_board):
    link = Link(emulated_board)
    frames = link.samples_until(6.0)
    lost = [s for s in of(frames, Status) if s.sensor_lost]
    assert lost, "STATUS with SENSOR_LOST"
    assert 3.0e6 <= lost[0].t_us <= 3.05e6, "within 50 ms of the unplug"
    assert lost[0].i2c_errors >= 1
    samples = of(frames, Sample)
    assert not [s for s in samples if 3.0 < s.t < 4.5]
    back = [s for s in samples if s.t >= 4.5]
    assert back and back[0].t < 4.75, "samples again after the sensor answers"
    assert [s.seq for s in samples] == list(range(len(samples))), "no sample invented or skipped"
    found = [s for s in of(frames, Status) if s.t_us > lost[0].t_us and not s.sensor_lost]
    assert found and found[0].sensor_resets == 1 and found[0].t_us <= back[0].t_us
    assert back[0].flags & SampleFlag.RECOVERING
    assert tilt_error_deg(back[-1]) < 3.0, "the re-initialised sensor reads sense again"


@pytest.mark.emulator_only
def test_unplug_fault_of_the_script():
    from rig.script import Fault, load_script

    script = load_script(STILL_BIASED)
    script.faults = [Fault(at=2.0, kind="unplug", duration=0.5)]
    with board_link(script) as link:
        frames = link.samples_until(3.0)
    lost = [s for s in of(frames, Status) if s.sensor_lost]
    assert lost and 2.0e6 <= lost[0].t_us <= 2.05e6
    assert not [s for s in of(frames, Sample) if 2.0 < s.t < 2.5] and of(frames, Sample)[-1].t >= 3.0


@pytest.mark.emulator_only
@pytest.mark.board(who_am_i=0x70)
def test_clone_who_am_i_in_hello(emulated_board):
    link = Link(emulated_board)
    frames = link.read_until(lambda fs: len(of(fs, Sample)) >= 20, 10)
    assert frames[0].who_am_i == 0x70


@pytest.mark.emulator_only
@pytest.mark.board(who_am_i=0x42)
def test_unknown_sensor_is_not_accepted(emulated_board):
    link = Link(emulated_board)
    frames = link.read_until(lambda fs: len(of(fs, Status)) >= 3, 10)
    assert frames[0].who_am_i == 0
    assert all(s.sensor_lost for s in of(frames, Status)) and not of(frames, Sample)


def _raw_bytes(script, n_bytes: int, slow: bool) -> bytes:
    import serial

    from rig.board import START_BYTE, BoardOptions, EmulatedBoard

    with EmulatedBoard(script, BoardOptions(speed=0)) as board:
        ser = serial.Serial(board.port, 115200, timeout=0.2)
        ser.write(START_BYTE)
        out = bytearray()
        deadline = time.monotonic() + 60
        while len(out) < n_bytes and time.monotonic() < deadline:
            out += ser.read(min(512 if slow else 65536, n_bytes - len(out)))
            if slow:
                time.sleep(0.01)  # a slow reader: the emulator must wait, not drop
        ser.close()
        board.wait(10)
    return bytes(out)


@pytest.mark.slow
@pytest.mark.emulator_only
def test_two_runs_byte_identical_even_with_a_slow_reader():
    from rig.script import load_script

    script = load_script(DATA / "moving.yaml")
    n = 80_000  # about 12 s of emulated time
    fast = _raw_bytes(script, n, slow=False)
    slow = _raw_bytes(script, n, slow=True)
    assert len(fast) == n and fast == slow
    dec = Decoder()
    frames = dec.feed(fast)
    assert dec.stats.crc_errors == dec.stats.dropped == 0 and len(of(frames, Sample)) > 2000
    script.seed += 1
    assert _raw_bytes(script, n, slow=False) != fast, "the noise follows the seed"


@pytest.mark.slow
@pytest.mark.emulator_only
def test_level_calibration_survives_a_power_cycle_in_eeprom(tmp_path):
    eeprom = tmp_path / "eeprom.bin"
    with board_link(STILL_BIASED, eeprom=eeprom) as link:
        assert not of(link.samples_until(2.5), Status)[0].flags & StatusFlag.ACCEL_CAL_VALID
        assert link.command(CommandId.LEVEL)[0].result == AckResult.OK
    with board_link(STILL_BIASED, eeprom=eeprom) as link:
        frames = link.samples_until(4.0)
        assert of(frames, Status)[0].flags & StatusFlag.ACCEL_CAL_VALID
        samples = of(frames, Sample)
        assert all(s.flags & SampleFlag.ACCEL_CALIBRATED for s in samples)
        # calibrated from the first sample: the start-up fast gain settles on the true level
        assert mean(tilt_error_deg(s) for s in samples if s.t >= 3.0) < 0.1
        assert link.command(CommandId.ACCEL_CAL_CLEAR)[0].result == AckResult.OK
    with board_link(STILL_BIASED, eeprom=eeprom) as link:
        frames = link.samples_until(1.0)
        assert not of(frames, Status)[0].flags & StatusFlag.ACCEL_CAL_VALID
        assert not of(frames, Sample)[-1].flags & SampleFlag.ACCEL_CALIBRATED


@pytest.mark.slow
@pytest.mark.emulator_only
def test_six_position_calibration_removes_bias_and_scale_error():
    import numpy as np

    from rig.script import load_script

    script = load_script(DATA / "six_pose.yaml")
    truth = script.trajectory
    hold_starts = [4.5, 11.0, 17.5, 24.0, 30.5, 37.0]  # each pose is held 5 s from here
    with board_link(script) as link:
        assert link.command(CommandId.ACCEL_CAL_SAVE)[0].result == AckResult.BAD_ARGUMENT
        for pose, start in enumerate(hold_starts):
            link.samples_until(start + 1.0)
            ack, frames = link.command(CommandId.ACCEL_CAL_POSE, pose)
            assert ack.result == AckResult.OK, f"pose {pose}"
            window = [s for s in of(frames, Sample) if s.t > frames[-2].t - 1.0]
            assert window[0].t >= start and window[-1].t < start + 5.0, "averaged within the hold"
        before = [s for s in of(link.samples_until(51.0), Sample) if s.t >= 47.0]
        assert link.command(CommandId.ACCEL_CAL_SAVE)[0].result == AckResult.OK
        t_save = link.samples_until(0)[-1].t
        after = [s for s in of(link.samples_until(t_save + 9.0), Sample) if s.t >= t_save + 7.0]

    def error(samples):
        g_true = truth.truth(np.array([s.t for s in samples])).gravity
        return mean(tilt_error_deg(s, tuple(g)) for s, g in zip(samples, g_true))

    assert all(s.flags & SampleFlag.ACCEL_CALIBRATED for s in after)
    assert error(before) > 1.0, "uncalibrated: bias and scale error tilt gravity"
    assert error(after) < 0.2


@pytest.mark.slow
@pytest.mark.emulator_only
def test_250000_baud_build_carries_500_hz(tmp_path):
    """UART_BAUD=250000 (U2X, UBRR 7): 500 samples/s (15.5 KB/s) fit, which 115200 baud could not
    carry; the emulated UART runs at the rate the firmware programmed."""
    build = tmp_path / "build-250000"
    proc = subprocess.run(["make", "-s", "-C", str(DATA.parent.parent.parent / "firmware"), f"BUILD={build}",
                           "UART_BAUD=250000", "firmware"], capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    with board_link(STILL_BIASED, firmware=build / "tilt.elf") as link:
        hello = link.read_until(lambda fs: len(fs) >= 1, 10)[0]
        assert hello.baud == 250000
        link.samples_until(0.5)
        assert link.command(CommandId.SET_RATE, 500)[0].result == AckResult.OK
        t0 = link.samples_until(0)[-1].t
        samples = of(link.samples_until(t0 + 3.0), Sample)
    assert len(samples) >= 1490 and link.decoder.stats.dropped == 0
    assert not any(s.flags & SampleFlag.TX_OVERFLOW for s in samples)
