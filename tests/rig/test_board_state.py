"""The board's state in plain words (the HUD's lines) from its flags, its STATUS and the link."""
from __future__ import annotations

from rig import protocol as P
from rig.board_state import LEARNING, NOT_CALIBRATED, REJECTED, SENSOR_LOST, ack_words, board_words


def status(flags: int) -> P.Status:
    return P.Status(t_us=0, i2c_errors=0, sensor_resets=0, tx_dropped=0, rx_bad=0, flags=flags)


def test_an_uncalibrated_board_learning_its_bias_says_what_to_do():
    words = board_words(int(P.SampleFlag.GYRO_BIAS_LEARNING), None, None)
    assert words == [NOT_CALIBRATED, LEARNING]
    assert "press L on a flat desk" in words[0] and "hold still" in words[1]


def test_a_calibrated_still_board_says_nothing_and_a_shaken_one_says_rejected():
    calibrated = int(P.SampleFlag.ACCEL_CALIBRATED | P.SampleFlag.STILL)
    assert board_words(calibrated, None, 0.01) == []
    assert board_words(calibrated | int(P.SampleFlag.ACCEL_REJECTED), None, None) == [REJECTED]


def test_sensor_lost_and_a_silent_link():
    calibrated = int(P.SampleFlag.ACCEL_CALIBRATED)
    lost = status(int(P.StatusFlag.SENSOR_LOST))
    assert SENSOR_LOST in board_words(calibrated, lost, None)
    words = board_words(calibrated, None, 1.25)
    assert words and words[0].startswith("board silent") and "1.2 s" in words[0]
    assert board_words(None, None, 0.2) == []


def test_ack_words_name_the_command_and_the_remedy():
    assert ack_words(P.Ack(int(P.CommandId.LEVEL), 1, int(P.AckResult.OK))) == "LEVEL: done"
    assert "hold it still" in ack_words(P.Ack(int(P.CommandId.LEVEL), 1, int(P.AckResult.NOT_STILL)))
    assert "busy" in ack_words(P.Ack(int(P.CommandId.CALIBRATE_GYRO), 2, int(P.AckResult.BUSY)))
    assert ack_words(P.Ack(0x7E, 0, 0)).startswith("command 0x7e")
