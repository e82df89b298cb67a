"""docs/protocol-vectors.json against an independent byte-loop COBS and bitwise CRC, and the Decoder."""
import importlib.util
import json
import struct
from pathlib import Path

import pytest

from rig import protocol as P

ROOT = Path(__file__).resolve().parents[2]
VECTORS = json.loads((ROOT / "docs" / "protocol-vectors.json").read_text())
COUNTERS = ("crc_error", "malformed", "version_mismatch")


def ref_crc(data: bytes) -> int:
    """CRC-16/CCITT-FALSE, bit by bit."""
    crc = 0xFFFF
    for byte in data:
        crc ^= byte << 8
        for _ in range(8):
            crc = ((crc << 1) ^ 0x1021) & 0xFFFF if crc & 0x8000 else (crc << 1) & 0xFFFF
    return crc


def ref_cobs(data: bytes) -> bytes:
    """COBS encoding, byte by byte (Cheshire and Baker)."""
    out, block = bytearray(), bytearray()
    for byte in data:
        if byte == 0:
            out += bytes([len(block) + 1]) + block
            block = bytearray()
        else:
            block.append(byte)
            if len(block) == 254:
                out += b"\xff" + block
                block = bytearray()
    out += bytes([len(block) + 1]) + block
    return bytes(out)


def ref_payload(kind: str, f: dict) -> tuple[int, bytes]:
    """Payload packed straight from the tables of docs/protocol.md."""
    if kind == "SAMPLE":
        return 2, struct.pack("<HI3h3h3hB", f["seq"], f["t_us"], *f["gravity"], *f["accel"], *f["gyro"], f["flags"])
    if kind == "HELLO":
        name = f["name"].encode("ascii")
        return 1, struct.pack("<BBBBHIB", f["fw_major"], f["fw_minor"], f["fw_patch"], f["who_am_i"],
                              f["rate_hz"], f["baud"], f["name_len"]) + name
    if kind == "STATUS":
        return 3, struct.pack("<IHHHHB", f["t_us"], f["i2c_errors"], f["sensor_resets"], f["tx_dropped"],
                              f["rx_bad"], f["flags"])
    if kind == "ACK":
        return 4, struct.pack("<BBB", f["command"], f["tag"], f["result"])
    if kind == "COMMAND":
        return 0x10, struct.pack("<BBH", f["command"], f["tag"], f["arg"])
    raise AssertionError(kind)


def test_crc_check_value():
    assert ref_crc(b"123456789") == 0x29B1 == P.crc16(b"123456789")


def test_vector_file_is_what_the_generator_writes():
    spec = importlib.util.spec_from_file_location("gen", Path(__file__).with_name("gen_protocol_vectors.py"))
    gen = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(gen)
    assert gen.render() == (ROOT / "docs" / "protocol-vectors.json").read_text()


def test_vectors_cover_the_edges():
    kinds = {g["type"] for g in VECTORS["good"]}
    assert kinds == {"HELLO", "SAMPLE", "STATUS", "ACK", "COMMAND"}
    samples = [g["fields"] for g in VECTORS["good"] if g["type"] == "SAMPLE"]
    assert {0, 65535} <= {s["seq"] for s in samples}
    assert {0, 2**32 - 1} <= {s["t_us"] for s in samples}
    values = {v for s in samples for k in ("gravity", "accel", "gyro") for v in s[k]}
    assert {16384, -16384, 32767, -32768} <= values
    names = [g["fields"]["name"] for g in VECTORS["good"] if g["type"] == "HELLO"]
    assert "" in names and max(map(len, names)) == 24
    assert max(ref_payload(g["type"], g["fields"])[1].count(0) for g in VECTORS["good"]) >= 20
    assert {b["verdict"] for b in VECTORS["bad"]} >= {"crc_error", "malformed", "version_mismatch", "bytes_skipped"}


@pytest.mark.parametrize("vec", VECTORS["good"], ids=lambda v: v["name"])
def test_good_vector_wire_matches_reference_encoding(vec):
    frame_type, payload = ref_payload(vec["type"], vec["fields"])
    head = bytes([1, frame_type]) + payload
    wire = ref_cobs(head + struct.pack("<H", ref_crc(head))) + b"\x00"
    assert wire.hex() == vec["wire"]
    assert b"\x00" not in wire[:-1]


@pytest.mark.parametrize("vec", VECTORS["good"], ids=lambda v: v["name"])
def test_good_vector_decodes_to_its_fields_and_reencodes(vec):
    dec = P.Decoder()
    wire = bytes.fromhex(vec["wire"])
    frames = dec.feed(wire)
    assert len(frames) == 1 and dec.stats.frames_ok == 1
    (frame,) = frames
    assert type(frame).__name__.upper() == vec["type"]
    fields = dict(vec["fields"])
    if vec["type"] == "SAMPLE":
        assert (frame.seq, frame.t_us, list(frame.gravity_q14), list(frame.accel), list(frame.gyro), frame.flags) == (
            fields["seq"], fields["t_us"], fields["gravity"], fields["accel"], fields["gyro"], fields["flags"])
    else:
        fields.pop("name_len", None)
        assert {k: getattr(frame, k) for k in fields} == fields
    assert P.encode(frame) == wire
    # byte by byte gives the same
    dec2 = P.Decoder()
    assert [f for b in wire for f in dec2.feed(bytes([b]))] == frames


@pytest.mark.parametrize("vec", VECTORS["bad"], ids=lambda v: v["name"])
def test_bad_vector_verdict(vec):
    wire = bytes.fromhex(vec["wire"])
    dec = P.Decoder()
    frames = dec.feed(wire)
    s = dec.stats
    assert len(frames) == vec["expect_frames"] == s.frames_ok
    counts = {"crc_error": s.crc_errors, "malformed": s.malformed, "version_mismatch": s.version_mismatch}
    for name in COUNTERS:
        assert counts[name] == (1 if vec["verdict"] == name else 0), name
    good_bytes = sum(len(P.encode(f)) - 1 for f in frames)
    assert s.bytes_skipped == len(wire) - wire.count(0) - good_bytes


@pytest.mark.parametrize("vec", VECTORS["streams"], ids=lambda v: v["name"])
def test_stream_vectors_unwrap_time_and_count_gaps(vec):
    dec = P.Decoder()
    frames = dec.feed(bytes.fromhex(vec["wire"]))
    assert [f.t_us for f in frames if isinstance(f, P.Sample)] == vec["t_us"]
    for key, value in vec["stats"].items():
        assert getattr(dec.stats, key) == value, key


def _decode_in_pieces(wire: bytes, cuts) -> tuple[list, dict]:
    dec = P.Decoder()
    frames, start = [], 0
    for cut in list(cuts) + [len(wire)]:
        frames += dec.feed(wire[start:cut])
        start = cut
    return frames, dec.stats.as_dict()


ALL_INPUTS = [(v["name"], bytes.fromhex(v["wire"])) for v in VECTORS["bad"] + VECTORS["streams"]]


@pytest.mark.parametrize("name,wire", ALL_INPUTS, ids=[n for n, _ in ALL_INPUTS])
def test_statistics_do_not_depend_on_how_reads_split_the_stream(name, wire):
    """Every cut into two reads, and one byte per read, give the frames and every counter of a
    single read (docs/protocol.md, host-side statistics)."""
    whole = _decode_in_pieces(wire, [])
    for cut in range(1, len(wire)):
        assert _decode_in_pieces(wire, [cut]) == whole, f"cut at byte {cut}"
    assert _decode_in_pieces(wire, range(1, len(wire))) == whole


def test_overflow_tail_is_not_a_segment_of_its_own():
    """The 65 bytes kept after an overflow, cut by the read right before the delimiter, are judged
    with the 300-byte segment they end: bytes_skipped, no crc_error."""
    vec = next(v for v in VECTORS["bad"] if v["name"].startswith("300 bytes ending in a 65-byte"))
    wire = bytes.fromhex(vec["wire"])
    frames, stats = _decode_in_pieces(wire, [len(wire) - 1])
    assert frames == [] and stats["crc_errors"] == 0 and stats["bytes_skipped"] == 300


def test_random_splits_of_a_mixed_stream_give_the_same_statistics():
    import random

    from hypothesis import given, settings
    from hypothesis import strategies as st

    good = [bytes.fromhex(v["wire"]) for v in VECTORS["good"]]
    pieces = good + [w for _, w in ALL_INPUTS] + [bytes([0x55]) * 700, bytes(range(1, 256)) * 2]

    @settings(max_examples=150, deadline=None)
    @given(st.lists(st.integers(0, len(pieces) - 1), min_size=1, max_size=25), st.integers(0, 2**32 - 1))
    def check(order, seed):
        wire = b"".join(pieces[i] for i in order)
        rng = random.Random(seed)
        cuts = sorted(rng.sample(range(1, len(wire)), min(len(wire) - 1, rng.randint(0, 40)))) if len(wire) > 1 else []
        assert _decode_in_pieces(wire, cuts) == _decode_in_pieces(wire, [])

    check()
