"""The 1000 Hz tick: the sensor read runs on the TWI interrupt beside the filter, so the CPU serves
every tick; SAMPLE frames go out every `divider` ticks, the smallest divider whose frame stream the
line carries (docs/protocol.md, Bandwidth). Sequence numbers count sent samples: no gaps."""
from __future__ import annotations

import contextlib
import re
import subprocess

import numpy as np
import pytest
import serial

from rig import filterlib
from rig.board import START_BYTE, BoardOptions, EmulatedBoard
from rig.protocol import AckResult, CommandId, Hello, Sample, SampleFlag, Status

from .test_board import DATA, Link, of

FIRMWARE_DIR = DATA.parent.parent.parent / "firmware"


def consecutive_at(samples: list, period_us: int) -> None:
    """Every sequence number, each sample exactly one output period after the previous."""
    assert [(b.seq - a.seq) & 0xFFFF for a, b in zip(samples, samples[1:])] == [1] * (len(samples) - 1)
    assert {b.t_us - a.t_us for a, b in zip(samples, samples[1:])} == {period_us}
    assert not any(s.flags & SampleFlag.TX_OVERFLOW for s in samples)


def next_status(link: Link) -> Status:
    return of(link.read_until(lambda fs: bool(fs) and isinstance(fs[-1], Status), 5), Status)[-1]


@pytest.mark.slow
def test_1000_hz_tick_at_115200_baud_sends_every_third_sample(emulated_board):
    """115200 baud carries 371 frames/s: at a 1000 Hz tick every 3rd sample goes out (333 Hz),
    with consecutive sequence numbers 3 ms apart; no tick missed, no frame dropped."""
    link = Link(emulated_board)
    link.samples_until(0.5)
    assert link.command(CommandId.SET_RATE, 1000)[0].result == AckResult.OK
    ack, frames = link.command(CommandId.REQUEST_HELLO)
    assert of(frames, Hello)[-1].rate_hz == 333  # SAMPLE frames per second (1000 / 3, rounded down)
    t0 = link.samples_until(0)[-1].t
    samples = of(link.samples_until(t0 + 3.0), Sample)
    assert len(samples) >= 999
    consecutive_at(samples, 3000)
    assert link.decoder.stats.dropped == link.decoder.stats.crc_errors == link.decoder.stats.bytes_skipped == 0
    status = next_status(link)
    assert status.tx_dropped == 0 and status.i2c_errors == 0, "no tick missed, no frame dropped"
    assert link.command(CommandId.SET_RATE, 200)[0].result == AckResult.OK
    t1 = link.samples_until(0)[-1].t
    consecutive_at(of(link.samples_until(t1 + 0.5), Sample)[1:], 5000)  # back to every tick


@contextlib.contextmanager
def fast_board(tmp_path, baud: int, *make_vars: str, script: str = "moving.yaml"):
    """A Link to an emulated board running a UART_BAUD=baud build (CPU load printed at exit)."""
    build = tmp_path / f"build-{baud}"
    proc = subprocess.run(["make", "-s", "-C", str(FIRMWARE_DIR), f"BUILD={build}", f"UART_BAUD={baud}",
                           *make_vars, "firmware"], capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    board = EmulatedBoard(DATA / script, BoardOptions(speed=0.0, verbose=True,
                                                             firmware=build / "tilt.elf"))
    with board:
        ser = serial.Serial(board.port, 115200, timeout=0.2)
        ser.write(START_BYTE)
        link = Link(ser)
        link.board = board
        try:
            yield link
        finally:
            ser.close()
            board.wait(10)


@pytest.mark.slow
@pytest.mark.emulator_only
def test_500000_baud_sends_every_sample_at_800_hz_and_every_2nd_at_1000_hz(tmp_path):
    """At 500000 baud the line carries every sample; the CPU sends at most 800 a second beside the
    tick's read and filter step. 800 Hz: every tick's sample, 1.25 ms apart, and the host library,
    given the same raw counts, reproduces the gravity bit for bit at 200 Hz and within 0.05 deg
    across the switch to 800 Hz, while the board moves. 1000 Hz: every 2nd sample (500 Hz), consecutive. No tick missed throughout."""
    with fast_board(tmp_path, 500000) as link:
        at_200 = of(link.samples_until(2.5), Sample)
        ack, frames = link.command(CommandId.SET_RATE, 800)
        assert ack.result == AckResult.OK
        at_200 += of(frames, Sample)
        at_800 = of(link.samples_until(at_200[-1].t + 4.0), Sample)
        ack, frames = link.command(CommandId.SET_RATE, 1000)
        at_800 += of(frames, Sample)
        ack, frames = link.command(CommandId.REQUEST_HELLO)
        assert of(frames, Hello)[-1].rate_hz == 500
        t0 = link.samples_until(0)[-1].t
        at_1000 = of(link.samples_until(t0 + 4.0), Sample)
        status = next_status(link)
    # SET_RATE lands at a wall-clock-dependent point of a 5 ms period: the switch shows as one
    # interval that is neither 5000 nor 1250 us (or as a first 1250). Split there, check both sides.
    # The next SET_RATE (1000) may likewise already show in the last frames before its ACK: the
    # 800 Hz run ends at the last sample 1250 us after its predecessor.
    both = at_200 + at_800
    first_fast = next(i for i in range(1, len(both)) if both[i].t_us - both[i - 1].t_us != 5000)
    last_fast = first_fast
    while last_fast + 1 < len(both) and both[last_fast + 1].t_us - both[last_fast].t_us == 1250:
        last_fast += 1
    at_200, at_800 = both[:first_fast], both[first_fast:last_fast + 1]
    consecutive_at(at_200, 5000)
    consecutive_at(at_800, 1250)
    consecutive_at(at_1000[2:], 2000)
    assert (at_800[0].seq - at_200[-1].seq) & 0xFFFF == 1 and len(at_800) >= 3150 and len(at_1000) >= 1950
    assert status.tx_dropped == 0 and status.i2c_errors == 0, "no tick missed, no frame dropped"
    assert link.decoder.stats.dropped == link.decoder.stats.crc_errors == 0

    raw = lambda ss, field: np.array([getattr(s, field) for s in ss], dtype=np.int16)

    def host_gravity(switch: int) -> np.ndarray:
        """The host library's Q14 gravity for the same raw counts, switched to 800 Hz before
        sample `switch`."""
        host = filterlib.TiltFilter(200)
        slow, fast = both[:switch], both[switch:last_fast + 1]
        _q30, q14_slow, _ = host.run(raw(slow, "accel"), raw(slow, "gyro"))
        host.set_rate(800)
        _q30, q14_fast, _ = host.run(raw(fast, "accel"), raw(fast, "gyro"))
        return np.concatenate([q14_slow, q14_fast])

    board = raw(both[:last_fast + 1], "gravity_q14")
    # Before the switch: bit for bit. The switch itself lands at a wall-clock-dependent point of a
    # tick (a reading taken at the old rate may be filtered at the new one), so across and after it
    # the board must stay within 0.05 deg of the host library switched on that tick.
    host = host_gravity(first_fast)
    assert np.array_equal(host[:first_fast], board[:first_fast])
    cos = np.einsum("ij,ij->i", host.astype(float), board.astype(float)) / (
        np.linalg.norm(host, axis=1) * np.linalg.norm(board, axis=1))
    assert np.degrees(np.arccos(np.clip(cos, -1, 1))).max() < 0.05

    awake = float(re.search(r"CPU awake ([0-9.]+) %", link.board.stderr_text).group(1))
    assert awake < 90.0, link.board.stderr_text


@pytest.mark.slow
@pytest.mark.emulator_only
def test_ticks_the_cpu_cannot_serve_consume_sequence_numbers(tmp_path):
    """A build allowed to send 1000 SAMPLE frames a second (SAMPLE_MAX_HZ_CPU=1000) overloads the
    CPU at a 1000 Hz tick on a still board (gyro bias tracking on: a tick and its SAMPLE take a
    little over the 16,000 cycles of a period): the ticks it misses are counted in tx_dropped and
    their sequence numbers skipped, so every gap matches its time gap. The default build's limit
    (800 a second) exists for this reason."""
    still = FIRMWARE_DIR.parent / "rig" / "data" / "firmware" / "still_biased.yaml"
    with fast_board(tmp_path, 500000, "SAMPLE_MAX_HZ_CPU=1000", script=str(still)) as link:
        link.samples_until(0.5)
        assert link.command(CommandId.SET_RATE, 1000)[0].result == AckResult.OK
        t0 = link.samples_until(0)[-1].t
        samples = of(link.samples_until(t0 + 8.0), Sample)
        status = next_status(link)
    gaps = [(b.seq - a.seq) & 0xFFFF for a, b in zip(samples, samples[1:])]
    assert [b.t_us - a.t_us for a, b in zip(samples, samples[1:])] == [1000 * g for g in gaps]
    missed = sum(g - 1 for g in gaps)
    assert missed > 30 and link.decoder.stats.dropped >= missed
    assert status.tx_dropped >= missed and status.i2c_errors == 0
