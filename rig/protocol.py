"""Wire protocol v1 (docs/protocol.md): frames, `encode`, and the incremental `Decoder`.

wire = COBS(body) 0x00, body = version:u8 type:u8 payload crc:u16le, CRC-16/CCITT-FALSE over
version, type and payload. The Decoder takes chunks cut anywhere, never raises, never returns a
frame whose check failed, resynchronises at the next 0x00 and unwraps the u32 device time.
"""
from __future__ import annotations

import math
import struct
from binascii import crc_hqx
from dataclasses import dataclass, field
from enum import IntEnum

from cobs.cobs import DecodeError as _CobsError
from cobs.cobs import decode as _cobs_decode
from cobs.cobs import encode as _cobs_encode

PROTOCOL_VERSION = 1

TYPE_HELLO = 0x01
TYPE_SAMPLE = 0x02
TYPE_STATUS = 0x03
TYPE_ACK = 0x04
TYPE_COMMAND = 0x10

MAX_BODY = 64                 # bytes; the largest wire frame is MAX_BODY + 2
MAX_ENCODED = MAX_BODY + 1    # COBS adds one byte per 254
MAX_PENDING = 255             # bytes kept without a delimiter before dropping
MAX_NAME = 24
Q14 = 16384


class CommandId(IntEnum):
    """Host-to-board command ids."""

    REQUEST_HELLO = 0x01
    SET_RATE = 0x02
    LEVEL = 0x03
    CALIBRATE_GYRO = 0x04
    START = 0x05
    STOP = 0x06
    ACCEL_CAL_POSE = 0x07
    ACCEL_CAL_SAVE = 0x08
    ACCEL_CAL_CLEAR = 0x09


class AckResult(IntEnum):
    """Result codes of an ACK."""

    OK = 0
    BAD_ARGUMENT = 1
    BUSY = 2
    UNKNOWN_COMMAND = 3
    SENSOR_LOST = 4
    NOT_STILL = 5


class SampleFlag(IntEnum):
    """Bits of Sample.flags."""

    ACCEL_REJECTED = 1 << 0
    GYRO_BIAS_LEARNING = 1 << 1
    STILL = 1 << 2
    ACCEL_CALIBRATED = 1 << 3
    GYRO_SATURATED = 1 << 4
    ACCEL_SATURATED = 1 << 5
    TX_OVERFLOW = 1 << 6
    RECOVERING = 1 << 7


class StatusFlag(IntEnum):
    """Bits of Status.flags."""

    SENSOR_LOST = 1 << 0
    STREAMING = 1 << 1
    WATCHDOG_RESET = 1 << 2
    ACCEL_CAL_VALID = 1 << 3


@dataclass(slots=True)
class Hello:
    """HELLO: firmware version, sensor WHO_AM_I, sample rate (Hz), baud, board name."""

    fw_major: int
    fw_minor: int
    fw_patch: int
    who_am_i: int
    rate_hz: int
    baud: int
    name: str

    @property
    def firmware(self) -> str:
        return f"{self.fw_major}.{self.fw_minor}.{self.fw_patch}"


@dataclass(slots=True)
class Sample:
    """SAMPLE: one filtered IMU sample. t_us is unwrapped by the Decoder (microseconds);
    gravity_q14 is the down direction in the board frame (Q14), accel/gyro raw counts."""

    seq: int
    t_us: int
    gravity_q14: tuple
    accel: tuple
    gyro: tuple
    flags: int

    @property
    def t(self) -> float:
        """Device time in seconds."""
        return self.t_us * 1e-6

    @property
    def gravity(self) -> tuple[float, float, float]:
        """Gravity direction (down), board frame, unit length; (0, 0, -1) if the vector is zero."""
        x, y, z = self.gravity_q14
        n = math.sqrt(x * x + y * y + z * z)
        if n == 0:
            return (0.0, 0.0, -1.0)
        return (x / n, y / n, z / n)

    @property
    def pitch(self) -> float:
        """Pitch in radians: atan2(g_x, sqrt(g_y^2 + g_z^2))."""
        x, y, z = self.gravity_q14
        return math.atan2(x, math.hypot(y, z))

    @property
    def roll(self) -> float:
        """Roll in radians: atan2(-g_y, -g_z)."""
        _, y, z = self.gravity_q14
        return math.atan2(-y, -z)


TiltSample = Sample


@dataclass(slots=True)
class Status:
    """STATUS: board health counters and flags (StatusFlag); t_us unwrapped by the Decoder."""

    t_us: int
    i2c_errors: int
    sensor_resets: int
    tx_dropped: int
    rx_bad: int
    flags: int

    @property
    def sensor_lost(self) -> bool:
        return bool(self.flags & StatusFlag.SENSOR_LOST)


@dataclass(slots=True)
class Command:
    """COMMAND (host to board): command id (CommandId), tag echoed in the ACK, u16 argument."""

    command: int
    tag: int = 0
    arg: int = 0


@dataclass(slots=True)
class Ack:
    """ACK: the command id answered, the tag echoed, the result (AckResult)."""

    command: int
    tag: int
    result: int


Frame = Hello | Sample | Status | Command | Ack

_SAMPLE = struct.Struct("<HI3h3h3hB")
_SAMPLE_BODY = struct.Struct("<BBHI3h3h3hBH")   # whole SAMPLE body incl. header and CRC
_STATUS = struct.Struct("<IHHHHB")
_COMMAND = struct.Struct("<BBH")
_ACK = struct.Struct("<BBB")
_HELLO_HEAD = struct.Struct("<BBBBHIB")
_CRC = struct.Struct("<H")

SAMPLE_BODY_LEN = _SAMPLE_BODY.size            # 29
SAMPLE_WIRE_LEN = SAMPLE_BODY_LEN + 2          # 31
_FIXED_PAYLOAD = {TYPE_SAMPLE: _SAMPLE.size, TYPE_STATUS: _STATUS.size, TYPE_ACK: _ACK.size,
                  TYPE_COMMAND: _COMMAND.size}
# COBS lengths a frame can have (body + 1): tried as suffixes of a bad segment.
_FRAME_ENCODED_LENGTHS = sorted({n + 5 for n in _FIXED_PAYLOAD.values()}
                                | {_HELLO_HEAD.size + k + 5 for k in range(MAX_NAME + 1)})


def crc16(data: bytes) -> int:
    """CRC-16/CCITT-FALSE (poly 0x1021, init 0xFFFF) of `data`."""
    return crc_hqx(data, 0xFFFF)


def payload_of(frame: Frame) -> tuple[int, bytes]:
    """(type, payload bytes) of a frame; ValueError if a field is out of range."""
    try:
        if isinstance(frame, Sample):
            return TYPE_SAMPLE, _SAMPLE.pack(frame.seq, frame.t_us & 0xFFFFFFFF, *frame.gravity_q14,
                                             *frame.accel, *frame.gyro, frame.flags)
        if isinstance(frame, Status):
            return TYPE_STATUS, _STATUS.pack(frame.t_us & 0xFFFFFFFF, frame.i2c_errors, frame.sensor_resets,
                                             frame.tx_dropped, frame.rx_bad, frame.flags)
        if isinstance(frame, Ack):
            return TYPE_ACK, _ACK.pack(frame.command, frame.tag, frame.result)
        if isinstance(frame, Command):
            return TYPE_COMMAND, _COMMAND.pack(frame.command, frame.tag, frame.arg)
        if isinstance(frame, Hello):
            name = frame.name.encode("ascii")
            if len(name) > MAX_NAME:
                raise ValueError(f"board name longer than {MAX_NAME} characters: {frame.name!r}")
            return TYPE_HELLO, _HELLO_HEAD.pack(frame.fw_major, frame.fw_minor, frame.fw_patch, frame.who_am_i,
                                                frame.rate_hz, frame.baud, len(name)) + name
    except struct.error as exc:
        raise ValueError(f"{type(frame).__name__} field out of range: {exc}") from None
    raise TypeError(f"not a protocol frame: {frame!r}")


def encode_body(body: bytes) -> bytes:
    """Wire bytes of a raw body (version, type, payload, crc): COBS plus the 0x00 delimiter."""
    return _cobs_encode(body) + b"\x00"


def frame_body(frame_type: int, payload: bytes, version: int = PROTOCOL_VERSION) -> bytes:
    """Body bytes: version, type, payload and the CRC-16 over them."""
    head = bytes((version, frame_type)) + payload
    return head + _CRC.pack(crc16(head))


def encode(frame: Frame) -> bytes:
    """Wire bytes of one frame, delimiter included."""
    frame_type, payload = payload_of(frame)
    return encode_body(frame_body(frame_type, payload))


def _parse_payload(frame_type: int, p: bytes):
    """Frame from a payload whose CRC was good, or None if the type or length is wrong."""
    expected = _FIXED_PAYLOAD.get(frame_type)
    if expected is not None and len(p) != expected:
        return None
    if frame_type == TYPE_SAMPLE:
        v = _SAMPLE.unpack(p)
        return Sample(v[0], v[1], v[2:5], v[5:8], v[8:11], v[11])
    if frame_type == TYPE_STATUS:
        return Status(*_STATUS.unpack(p))
    if frame_type == TYPE_ACK:
        return Ack(*_ACK.unpack(p))
    if frame_type == TYPE_COMMAND:
        return Command(*_COMMAND.unpack(p))
    if frame_type == TYPE_HELLO:
        if len(p) < _HELLO_HEAD.size:
            return None
        *head, name_len = _HELLO_HEAD.unpack_from(p)
        name = p[_HELLO_HEAD.size:]
        if name_len > MAX_NAME or len(name) != name_len or not name.isascii():
            return None
        return Hello(*head, name.decode("ascii"))
    return None


@dataclass
class DecoderStats:
    """Counters of a Decoder (see docs/protocol.md, host-side statistics)."""

    frames_ok: int = 0
    crc_errors: int = 0
    bytes_skipped: int = 0
    malformed: int = 0
    version_mismatch: int = 0
    dropped: int = 0

    def as_dict(self) -> dict:
        return {k: getattr(self, k) for k in self.__dataclass_fields__}


# verdicts of _check
_OK, _BAD_CRC, _BAD_VERSION, _MALFORMED, _NOISE = range(5)


def _check(seg: bytes):
    """(verdict, frame) for one COBS segment without its delimiter."""
    try:
        body = _cobs_decode(seg)
    except _CobsError:
        return _NOISE, None
    if len(body) < 4 or len(body) > MAX_BODY:
        return _NOISE, None
    if crc_hqx(body[:-2], 0xFFFF) != body[-2] | (body[-1] << 8):
        return _BAD_CRC, None
    if body[0] != PROTOCOL_VERSION:
        return _BAD_VERSION, None
    frame = _parse_payload(body[1], body[2:-2])
    return (_OK, frame) if frame is not None else (_MALFORMED, None)


@dataclass
class Decoder:
    """Incremental decoder: `feed(chunk) -> list[frame]`; counters in `.stats`.

    A segment (bytes between delimiters) that is not a good frame as a whole is searched for a
    good frame at its end (garbage or a truncated frame directly followed by a frame), so one
    lost delimiter costs one frame, not two. Sequence gaps count into `dropped` (a jump back
    counts nothing; a HELLO restarts the sequence). Device time: +2^32 each time t_us goes back
    by more than 2^31.
    """

    stats: DecoderStats = field(default_factory=DecoderStats)
    _pending: bytes = b""
    _last_seq: int | None = None
    _t_offset: int = 0
    _last_t: int | None = None
    _overlong: bool = False  # _pending is the kept tail of a segment cut at MAX_PENDING

    def reset(self) -> None:
        """Forget partial input and sequence/time tracking (the counters stay)."""
        self._pending = b""
        self._overlong = False
        self._last_seq = None
        self._t_offset = 0
        self._last_t = None

    @property
    def partial_bytes(self) -> int:
        """Bytes of a frame begun and not finished yet."""
        return len(self._pending)

    def discard_partial(self) -> None:
        """Drop a partly received frame (after a reconnect), counting it as skipped."""
        self.stats.bytes_skipped += len(self._pending)
        self._pending = b""
        self._overlong = False

    def _unwrap(self, t: int) -> int:
        last = self._last_t
        if last is not None and last - t > 0x80000000:
            self._t_offset += 0x100000000
        self._last_t = t
        return t + self._t_offset

    def feed(self, data: bytes) -> list:
        """Decode a chunk of bytes; returns the good frames completed by it, in order."""
        if not data:
            return []
        try:
            return self._feed(data if type(data) is bytes else bytes(data))
        except Exception:  # noqa: BLE001 - the decoder must survive any input; count, drop, go on
            self.stats.bytes_skipped += len(self._pending)
            self._pending = b""
            self._overlong = False
            return []

    def _feed(self, data: bytes) -> list:
        buf = self._pending + data if self._pending else data
        parts = buf.split(b"\x00")
        pending = parts.pop()
        overlong_first = self._overlong and bool(parts)  # the cut segment ends in this chunk
        if parts:
            self._overlong = False
        if len(pending) > MAX_PENDING or (self._overlong and len(pending) > MAX_ENCODED):
            # a segment longer than MAX_PENDING so far: only its last MAX_ENCODED bytes are kept
            # (at the end of every read, so the counters do not depend on how reads split it)
            keep = pending[-MAX_ENCODED:]
            self.stats.bytes_skipped += len(pending) - len(keep)
            pending = keep
            self._overlong = True  # what is kept is the tail of a longer segment, not a segment
        self._pending = pending
        out = []
        if overlong_first:
            self._slow_segment(parts.pop(0), out, overlong=True)
        append = out.append
        unpack = _SAMPLE_BODY.unpack
        decode = _cobs_decode
        crc = crc_hqx
        sample = Sample
        n_ok = dropped = 0
        # sequence/time tracking in locals on the hot path; written back around the slow path
        last_seq, last_t, offset = self._last_seq, self._last_t, self._t_offset
        for seg in parts:
            if len(seg) == 30:  # fast path: a SAMPLE
                try:
                    body = decode(seg)
                except _CobsError:
                    body = b""
                if len(body) == 29 and body[0] == 1 and body[1] == 2:
                    v = unpack(body)
                    if crc(body[:27], 0xFFFF) == v[14]:
                        seq = v[2]
                        if last_seq is not None:
                            ahead = (seq - last_seq) & 0xFFFF  # forward difference, see _accept
                            if ahead < 0x8000 and ahead:
                                dropped += ahead - 1
                        last_seq = seq
                        t = v[3]
                        if last_t is not None and last_t - t > 0x80000000:
                            offset += 0x100000000
                        last_t = t
                        append(sample(seq, t + offset, v[4:7], v[7:10], v[10:13], v[13]))
                        n_ok += 1
                        continue
            elif not seg:
                continue
            self._last_seq, self._last_t, self._t_offset = last_seq, last_t, offset
            self._slow_segment(seg, out)
            last_seq, last_t, offset = self._last_seq, self._last_t, self._t_offset
        self._last_seq, self._last_t, self._t_offset = last_seq, last_t, offset
        self.stats.frames_ok += n_ok
        self.stats.dropped += dropped
        return out

    def _accept(self, frame, out: list) -> None:
        if isinstance(frame, Sample):
            seq = frame.seq
            if self._last_seq is not None:
                # forward difference d = seq - last (mod 2^16): 1 <= d < 32768 is a step forward
                # with d - 1 missing; 0 (a repeat) and 32768 or more (a jump back) count nothing
                ahead = (seq - self._last_seq) & 0xFFFF
                if 0 < ahead < 0x8000:
                    self.stats.dropped += ahead - 1
            self._last_seq = seq
            frame.t_us = self._unwrap(frame.t_us)
        elif isinstance(frame, Status):
            frame.t_us = self._unwrap(frame.t_us)
        elif isinstance(frame, Hello):
            self._last_seq = None
        self.stats.frames_ok += 1
        out.append(frame)

    def _slow_segment(self, seg: bytes, out: list, overlong: bool = False) -> None:
        """One segment off the fast path. overlong: the segment was longer than MAX_PENDING and
        `seg` is its kept tail: judged as the long segment it was (no frame as a whole, so only
        bytes_skipped and the search for a good frame at its end), the same as in one read."""
        stats = self.stats
        verdict, frame = _check(seg) if len(seg) <= MAX_ENCODED and not overlong else (_NOISE, None)
        if verdict == _OK:
            self._accept(frame, out)
            return
        if verdict == _BAD_VERSION:
            stats.version_mismatch += 1
        elif verdict == _MALFORMED:
            stats.malformed += 1
        else:
            # not a frame as a whole: a good frame may end it (lost delimiter before it)
            n = len(seg)
            for length in _FRAME_ENCODED_LENGTHS:
                if length >= n:
                    break
                v2, f2 = _check(seg[n - length:])
                if v2 == _OK:
                    stats.bytes_skipped += n - length
                    self._accept(f2, out)
                    return
            if verdict == _BAD_CRC:
                stats.crc_errors += 1
        stats.bytes_skipped += len(seg)
