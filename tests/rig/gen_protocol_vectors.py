"""Writes docs/protocol-vectors.json from rig.protocol (run: python tests/rig/gen_protocol_vectors.py).

test_protocol_vectors.py checks the file against an independent byte-loop COBS and bitwise CRC,
and that this generator reproduces it exactly.
"""
from __future__ import annotations

import binascii
import json
import struct
import sys
from pathlib import Path

from rig import protocol as P

OUT = Path(__file__).resolve().parents[2] / "docs" / "protocol-vectors.json"


def fields_of(frame) -> dict:
    if isinstance(frame, P.Sample):
        return {"seq": frame.seq, "t_us": frame.t_us, "gravity": list(frame.gravity_q14),
                "accel": list(frame.accel), "gyro": list(frame.gyro), "flags": frame.flags}
    if isinstance(frame, P.Hello):
        return {"fw_major": frame.fw_major, "fw_minor": frame.fw_minor, "fw_patch": frame.fw_patch,
                "who_am_i": frame.who_am_i, "rate_hz": frame.rate_hz, "baud": frame.baud,
                "name_len": len(frame.name), "name": frame.name}
    return {k: getattr(frame, k) for k in frame.__dataclass_fields__}


def good_frames():
    S, H = P.Sample, P.Hello
    yield "sample flat at rest, seq 0, t 0 (many 0x00)", S(0, 0, (0, 0, -16384), (0, 0, 8192), (0, 0, 0), 0)
    yield "sample all-zero payload", S(0, 0, (0, 0, 0), (0, 0, 0), (0, 0, 0), 0)
    yield "sample seq 65535, t_us 2^32-1, extreme counts", S(65535, 0xFFFFFFFF, (16384, -16384, 16384),
                                                             (32767, -32768, 32767), (-32768, 32767, -32768), 0xFF)
    yield "sample gravity -16384 x, counts -1", S(1, 1, (-16384, 0, 0), (-1, -1, -1), (-1, -1, -1), 0x01)
    yield "sample tilted 35 deg pitch", S(1234, 5_000_000, (9397, 0, -13421), (-4699, 3, 6710), (131, -197, 98), 0x06)
    yield "hello empty name", H(0, 0, 0, 0x00, 100, 115200, "")
    yield "hello 24-char name", H(1, 2, 3, 0x68, 200, 115200, "abcdefghijklmnopqrstuvwx")
    yield "hello uno", H(1, 0, 0, 0x70, 1000, 1000000, "uno")
    yield "status zeros", P.Status(0, 0, 0, 0, 0, 0)
    yield "status saturated counters, sensor lost", P.Status(0xFFFFFFFF, 65535, 65535, 65535, 65535, 0x0F)
    for result in P.AckResult:
        yield f"ack {result.name}", P.Ack(P.CommandId.LEVEL, 7, result)
    yield "ack tag 255", P.Ack(P.CommandId.SET_RATE, 255, 0)
    for cmd in P.CommandId:
        arg = {P.CommandId.SET_RATE: 500, P.CommandId.ACCEL_CAL_POSE: 5}.get(cmd, 0)
        yield f"command {cmd.name}", P.Command(cmd, 0, arg)
    yield "command SET_RATE arg 65535 tag 0", P.Command(P.CommandId.SET_RATE, 0, 65535)


def crc_of(data: bytes) -> int:
    return binascii.crc_hqx(data, 0xFFFF)


def _hexs(b: bytes) -> str:
    return b.hex()


def bad_frames():
    sample = P.Sample(10, 1000, (0, 0, -16384), (0, 0, 8192), (0, 0, 0), 0)
    t, payload = P.payload_of(sample)
    body = P.frame_body(t, payload)
    good = P.encode(sample)
    flipped_crc = body[:-1] + bytes([body[-1] ^ 0x01])
    yield "sample with a CRC bit flipped", P.encode_body(flipped_crc), "crc_error", 0, {}
    flipped_payload = body[:8] + bytes([body[8] ^ 0x40]) + body[9:]
    yield "sample with a payload bit flipped", P.encode_body(flipped_payload), "crc_error", 0, {}
    yield "version 2 with a good CRC", P.encode_body(P.frame_body(t, payload, version=2)), "version_mismatch", 0, {}
    yield "version 0 with a good CRC", P.encode_body(P.frame_body(t, payload, version=0)), "version_mismatch", 0, {}
    yield "unknown type 0x7f", P.encode_body(P.frame_body(0x7F, payload)), "malformed", 0, {}
    yield "sample payload one byte short", P.encode_body(P.frame_body(t, payload[:-1])), "malformed", 0, {}
    yield "ack payload one byte long", P.encode_body(P.frame_body(P.TYPE_ACK, b"\x03\x07\x00\x00")), "malformed", 0, {}
    hello_head = struct.pack("<BBBBHIB", 1, 0, 0, 0x68, 200, 115200, 5)
    yield "hello name_len 5 but 3 name bytes", P.encode_body(P.frame_body(P.TYPE_HELLO, hello_head + b"uno")), "malformed", 0, {}
    long_head = struct.pack("<BBBBHIB", 1, 0, 0, 0x68, 200, 115200, 25)
    yield "hello name of 25 chars", P.encode_body(P.frame_body(P.TYPE_HELLO, long_head + b"y" * 25)), "malformed", 0, {}
    yield "hello name not ASCII", P.encode_body(P.frame_body(P.TYPE_HELLO, hello_head[:-1] + b"\x03\xc3\xa9x")), "malformed", 0, {}
    yield "COBS code byte beyond the end", bytes([0x09, 0x01, 0x02, 0x00]), "bytes_skipped", 0, {}
    yield "body shorter than 4 bytes", P.encode_body(b"\x01\x02\x03"), "bytes_skipped", 0, {}
    yield "frame cut short, then a delimiter", good[:15] + b"\x00", "crc_error", 0, {}
    yield "300 bytes without a delimiter", bytes([0x55]) * 300 + b"\x00", "bytes_skipped", 0, {}
    # the last 65 bytes are a whole COBS segment of a 64-byte body with a bad CRC: kept after the
    # overflow they are the tail of a 300-byte segment, not a segment (no crc_error, however split)
    bad_tail = bytes([1, P.TYPE_HELLO]) + bytes([0x55]) * 60 + b"\x34\x12"
    assert crc_of(bad_tail[:-2]) != 0x1234 and len(P.encode_body(bad_tail)) == 66
    yield ("300 bytes ending in a 65-byte segment with a bad CRC",
           bytes([0x55]) * 235 + P.encode_body(bad_tail), "bytes_skipped", 0, {})
    yield "idle 0x00 bytes only", b"\x00" * 5, "none", 0, {}
    yield "garbage then a good frame without a delimiter between", b"\x13\x37\xbe\xef" + good, "bytes_skipped", 1, {"recovery": True}
    yield "truncated frame directly followed by a good frame", good[:17] + good, "bytes_skipped", 1, {"recovery": True}


def streams():
    """Multi-frame streams: t_us unwrap and sequence gaps."""
    S = P.Sample
    g, a, w = (0, 0, -16384), (0, 0, 8192), (0, 0, 0)
    frames = [S(65534, 0xFFFFFF00, g, a, w, 0), S(65535, 0xFFFFFFF0, g, a, w, 0), S(0, 0x10, g, a, w, 0),
              S(3, 0x2000, g, a, w, 0)]
    yield ("t_us wraps, seq wraps, 2 samples dropped", b"".join(P.encode(f) for f in frames),
           [0xFFFFFF00, 0xFFFFFFF0, 0x100000010, 0x100002000], {"frames_ok": 4, "dropped": 2})
    frames = [S(100, 5000, g, a, w, 0), S(101, 10000, g, a, w, 0)]
    hello = P.Hello(1, 0, 0, 0x68, 200, 115200, "uno")
    frames2 = [S(0, 20, g, a, w, 0), S(1, 5020, g, a, w, 0)]
    yield ("hello restarts the sequence; small time step back is not a wrap",
           b"".join(P.encode(f) for f in frames + [hello] + frames2),
           [5000, 10000, 20, 5020], {"frames_ok": 5, "dropped": 0})
    # "a sequence gap of less than 32768": the forward difference d = seq - previous (mod 2^16);
    # 1 <= d < 32768 counts d - 1 dropped, d = 0 or d >= 32768 (a jump back) counts nothing
    yield ("seq 0 -> 32767: difference 32767 counts 32766 dropped",
           b"".join(P.encode(S(q, t, g, a, w, 0)) for q, t in ((0, 0), (32767, 5000))), [0, 5000],
           {"frames_ok": 2, "dropped": 32766})
    yield ("seq 0 -> 32768: difference 32768 is a jump back, nothing dropped",
           b"".join(P.encode(S(q, t, g, a, w, 0)) for q, t in ((0, 0), (32768, 5000))), [0, 5000],
           {"frames_ok": 2, "dropped": 0})
    yield ("seq 65535 -> 32766 (difference 32767 across the wrap) then a repeat",
           b"".join(P.encode(S(q, t, g, a, w, 0)) for q, t in ((65535, 0), (32766, 5000), (32766, 10000))),
           [0, 5000, 10000], {"frames_ok": 3, "dropped": 32766})


def build() -> dict:
    good = [{"name": n, "type": type(f).__name__.upper(), "fields": fields_of(f), "wire": _hexs(P.encode(f))}
            for n, f in good_frames()]
    bad = []
    for name, wire, verdict, n, extra in bad_frames():
        bad.append({"name": name, "wire": _hexs(wire), "verdict": verdict, "expect_frames": n, **extra})
    st = [{"name": n, "wire": _hexs(w), "t_us": t, "stats": s} for n, w, t, s in streams()]
    return {"protocol_version": P.PROTOCOL_VERSION, "crc": "CRC-16/CCITT-FALSE", "good": good, "bad": bad,
            "streams": st}


def render() -> str:
    return json.dumps(build(), indent=1) + "\n"


if __name__ == "__main__":
    OUT.write_text(render())
    print(f"wrote {OUT}", file=sys.stderr)
