"""ctypes binding of the firmware's frame encoder and host-command parser (firmware/core).

Runs the host build `firmware/build/host/libtiltcore.so` (loaded by rig.hostlib, rebuilt on first
use when missing or older than its sources), so
tests compare the bytes the ATmega328P writes with rig.protocol, on the shared vectors.
"""
from __future__ import annotations

import ctypes
from dataclasses import dataclass

from rig import hostlib

# cmd_parser_feed verdicts (firmware/core/command.h)
FEED_NONE, FEED_COMMAND, FEED_CRC_ERROR, FEED_MALFORMED, FEED_VERSION, FEED_OVERRUN = range(6)
FEED_NAMES = {FEED_NONE: "none", FEED_COMMAND: "command", FEED_CRC_ERROR: "crc_error",
              FEED_MALFORMED: "malformed", FEED_VERSION: "version_mismatch", FEED_OVERRUN: "overrun"}
MAX_WIRE = 66

_I16x3 = ctypes.c_int16 * 3


class HelloStruct(ctypes.Structure):
    _fields_ = [("fw_major", ctypes.c_uint8), ("fw_minor", ctypes.c_uint8), ("fw_patch", ctypes.c_uint8),
                ("who_am_i", ctypes.c_uint8), ("rate_hz", ctypes.c_uint16), ("baud", ctypes.c_uint32),
                ("name", ctypes.c_char_p)]


class SampleStruct(ctypes.Structure):
    _fields_ = [("seq", ctypes.c_uint16), ("t_us", ctypes.c_uint32), ("gravity_q14", _I16x3),
                ("accel", _I16x3), ("gyro", _I16x3), ("flags", ctypes.c_uint8)]


class StatusStruct(ctypes.Structure):
    _fields_ = [("t_us", ctypes.c_uint32), ("i2c_errors", ctypes.c_uint16),
                ("sensor_resets", ctypes.c_uint16), ("tx_dropped", ctypes.c_uint16),
                ("rx_bad", ctypes.c_uint16), ("flags", ctypes.c_uint8)]


class CommandStruct(ctypes.Structure):
    _fields_ = [("id", ctypes.c_uint8), ("tag", ctypes.c_uint8), ("arg", ctypes.c_uint16)]


_lib: ctypes.CDLL | None = None


def load() -> ctypes.CDLL:
    """The host core library (rig.hostlib: rebuilt first when missing or older than its sources)
    with the encoder/parser prototypes declared."""
    global _lib
    if _lib is not None:
        return _lib
    u8, u16, sz, vp, buf = ctypes.c_uint8, ctypes.c_uint16, ctypes.c_size_t, ctypes.c_void_p, ctypes.c_char_p
    _lib = hostlib.declare(hostlib.library(), {
        "crc16_ccitt": ([buf, sz], u16),
        "cobs_encode": ([buf, sz, vp], sz),
        "cobs_decode": ([buf, sz, vp], ctypes.c_long),
        "frame_encode": ([u8, buf, sz, vp], sz),
        "frame_encode_hello": ([ctypes.POINTER(HelloStruct), vp], sz),
        "frame_encode_sample": ([ctypes.POINTER(SampleStruct), vp], sz),
        "frame_encode_status": ([ctypes.POINTER(StatusStruct), vp], sz),
        "frame_encode_ack": ([u8, u8, u8, vp], sz),
        "frame_encode_command": ([u8, u8, u16, vp], sz),
        "cmd_parser_size": ([], u16),
        "cmd_parser_init": ([vp], None),
        "cmd_parser_feed": ([vp, u8, ctypes.POINTER(CommandStruct)], u8),
        "cmd_is_known": ([u8], u8),
    })
    return _lib


def _call_encoder(fn, *args) -> bytes:
    out = ctypes.create_string_buffer(MAX_WIRE)
    n = fn(*args, out)
    if n == 0:
        raise ValueError("payload too long for a frame")
    return out.raw[:n]


def crc16(data: bytes) -> int:
    """CRC-16/CCITT-FALSE of data, computed by the C core."""
    return load().crc16_ccitt(bytes(data), len(data))


def cobs_encode(data: bytes) -> bytes:
    """COBS encoding by the C core (no delimiter)."""
    out = ctypes.create_string_buffer(len(data) + len(data) // 254 + 1)
    n = load().cobs_encode(bytes(data), len(data), out)
    return out.raw[:n]


def cobs_decode(data: bytes) -> bytes | None:
    """COBS decoding by the C core (delimiter excluded); None if the input is not valid COBS."""
    out = ctypes.create_string_buffer(max(1, len(data)))
    n = load().cobs_decode(bytes(data), len(data), out)
    return None if n < 0 else out.raw[:n]


def encode_frame(frame_type: int, payload: bytes) -> bytes:
    """A whole wire frame (delimiter included) of any type, by the C core."""
    return _call_encoder(load().frame_encode, frame_type, bytes(payload), len(payload))


def encode_hello(fw_major, fw_minor, fw_patch, who_am_i, rate_hz, baud, name: str) -> bytes:
    h = HelloStruct(fw_major, fw_minor, fw_patch, who_am_i, rate_hz, baud, name.encode("ascii"))
    return _call_encoder(load().frame_encode_hello, ctypes.byref(h))


def encode_sample(seq, t_us, gravity, accel, gyro, flags) -> bytes:
    s = SampleStruct(seq, t_us, _I16x3(*gravity), _I16x3(*accel), _I16x3(*gyro), flags)
    return _call_encoder(load().frame_encode_sample, ctypes.byref(s))


def encode_status(t_us, i2c_errors, sensor_resets, tx_dropped, rx_bad, flags) -> bytes:
    s = StatusStruct(t_us, i2c_errors, sensor_resets, tx_dropped, rx_bad, flags)
    return _call_encoder(load().frame_encode_status, ctypes.byref(s))


def encode_ack(command, tag, result) -> bytes:
    return _call_encoder(load().frame_encode_ack, command, tag, result)


def encode_command(command, tag, arg) -> bytes:
    return _call_encoder(load().frame_encode_command, command, tag, arg)


def encode_fields(frame_type: str, fields: dict) -> bytes:
    """Encode a frame given its type name and the fields of docs/protocol-vectors.json."""
    f = fields
    if frame_type == "HELLO":
        return encode_hello(f["fw_major"], f["fw_minor"], f["fw_patch"], f["who_am_i"], f["rate_hz"],
                            f["baud"], f["name"])
    if frame_type == "SAMPLE":
        return encode_sample(f["seq"], f["t_us"], f["gravity"], f["accel"], f["gyro"], f["flags"])
    if frame_type == "STATUS":
        return encode_status(f["t_us"], f["i2c_errors"], f["sensor_resets"], f["tx_dropped"],
                             f["rx_bad"], f["flags"])
    if frame_type == "ACK":
        return encode_ack(f["command"], f["tag"], f["result"])
    if frame_type == "COMMAND":
        return encode_command(f["command"], f["tag"], f["arg"])
    raise ValueError(f"unknown frame type {frame_type!r}")


@dataclass(frozen=True)
class ParsedCommand:
    """A command the board's parser accepted."""

    command: int
    tag: int
    arg: int


class CommandParser:
    """The board's host-command parser (cmd_parser of firmware/core/command.h), byte by byte."""

    def __init__(self):
        lib = load()
        self._lib = lib
        self._state = ctypes.create_string_buffer(lib.cmd_parser_size())
        lib.cmd_parser_init(self._state)

    def feed(self, data: bytes) -> list[tuple[str, ParsedCommand | None]]:
        """Feed bytes; returns one (verdict, command or None) per delimiter that ended something
        other than an empty frame: verdicts command, crc_error, malformed, version_mismatch, overrun."""
        out = []
        cmd = CommandStruct()
        for b in bytes(data):
            v = self._lib.cmd_parser_feed(self._state, b, ctypes.byref(cmd))
            if v == FEED_NONE:
                continue
            out.append((FEED_NAMES[v], ParsedCommand(cmd.id, cmd.tag, cmd.arg) if v == FEED_COMMAND else None))
        return out


def is_known_command(command_id: int) -> bool:
    """Whether the board knows this command id."""
    return bool(load().cmd_is_known(command_id))
