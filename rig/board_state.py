"""The board's state in plain words, for the HUD: what its flags say and what to do about them."""
from __future__ import annotations

from rig import protocol as P
from rig.stall import STALL_US

SILENT_S = STALL_US * 1e-6  # no frame from a live board for this long (host time): the link is silent

NOT_CALIBRATED = "not calibrated - press L on a flat desk"
LEARNING = "learning gyro bias - hold still"
REJECTED = "accelerometer rejected (shaken or tilted fast)"
SENSOR_LOST = "sensor lost - check the GY-521's wires"
SILENT = "board silent - no data"
# what an ACK of a calibration command means, to the person at the board
ACK_WORDS = {
    P.AckResult.OK: "done",
    P.AckResult.NOT_STILL: "the board moved: hold it still and try again",
    P.AckResult.BUSY: "the board is busy with another calibration: wait and try again",
}


def board_words(sample_flags: int | None, status: P.Status | None, silent_s: float | None) -> list[str]:
    """Plain-word lines for the board's state: sample flags (SampleFlag bits), its last STATUS,
    and how long a live link has been silent (s; None when not live)."""
    words = []
    if silent_s is not None and silent_s >= SILENT_S:
        words.append(f"{SILENT} for {silent_s:.1f} s")
    if status is not None and status.sensor_lost:
        words.append(SENSOR_LOST)
    if sample_flags is not None:
        if not sample_flags & P.SampleFlag.ACCEL_CALIBRATED:
            words.append(NOT_CALIBRATED)
        if sample_flags & P.SampleFlag.GYRO_BIAS_LEARNING:
            words.append(LEARNING)
        if sample_flags & P.SampleFlag.ACCEL_REJECTED:
            words.append(REJECTED)
    return words


def ack_words(ack: P.Ack) -> str:
    """One line for an ACK: the command's name and what its result means."""
    try:
        name = P.CommandId(ack.command).name
    except ValueError:
        name = f"command 0x{ack.command:02x}"
    try:
        result = P.AckResult(ack.result)
    except ValueError:
        return f"{name}: result {ack.result}"
    return f"{name}: {ACK_WORDS.get(result, result.name.lower().replace('_', ' '))}"
