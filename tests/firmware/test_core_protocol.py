"""The C core (host build, through rig.corelib) against docs/protocol-vectors.json and rig.protocol:
the encoder reproduces every good vector byte for byte, rig.protocol decodes what C writes, and
the board's command parser accepts what Python encodes and rejects bad frames."""
from __future__ import annotations

import json
from pathlib import Path

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from rig import corelib, protocol

VECTORS = json.loads((Path(__file__).resolve().parents[2] / "docs" / "protocol-vectors.json").read_text())
GOOD = VECTORS["good"]
BAD = VECTORS["bad"]
PY_TYPE = {"HELLO": protocol.Hello, "SAMPLE": protocol.Sample, "STATUS": protocol.Status,
           "ACK": protocol.Ack, "COMMAND": protocol.Command}


def test_crc_check_value():
    assert corelib.crc16(b"123456789") == 0x29B1


@pytest.mark.parametrize("vec", GOOD, ids=[v["name"] for v in GOOD])
def test_c_encoder_reproduces_good_vector(vec):
    assert corelib.encode_fields(vec["type"], vec["fields"]).hex() == vec["wire"]


def _fields_of(frame) -> dict:
    d = {name: getattr(frame, name) for name in frame.__slots__}
    if "gravity_q14" in d:
        d["gravity"] = d.pop("gravity_q14")
    return {k: list(v) if isinstance(v, tuple) else v for k, v in d.items()}


@pytest.mark.parametrize("vec", GOOD, ids=[v["name"] for v in GOOD])
def test_python_decoder_reads_c_output(vec):
    dec = protocol.Decoder()
    frames = dec.feed(corelib.encode_fields(vec["type"], vec["fields"]))
    assert len(frames) == 1 and isinstance(frames[0], PY_TYPE[vec["type"]])
    expected = dict(vec["fields"])
    if "name_len" in expected:  # HELLO: the length byte is derived from the name
        assert expected.pop("name_len") == len(expected["name"])
    assert _fields_of(frames[0]) == expected
    assert dec.stats.crc_errors == dec.stats.malformed == dec.stats.bytes_skipped == 0


def test_c_stream_of_samples_decodes_without_drops():
    wire = b"".join(corelib.encode_sample(seq & 0xFFFF, (1000 * seq) & 0xFFFFFFFF, (1, -2, -16384),
                                          (3, 4, 8192), (-5, 6, 7), seq & 0xFF)
                    for seq in range(65530, 65550))
    dec = protocol.Decoder()
    frames = dec.feed(wire)
    assert [f.seq for f in frames] == [s & 0xFFFF for s in range(65530, 65550)]
    assert dec.stats.dropped == 0 and dec.stats.frames_ok == 20


@settings(max_examples=300, deadline=None)
@given(st.binary(max_size=300))
def test_cobs_matches_python_and_round_trips(data):
    enc = corelib.cobs_encode(data)
    assert b"\x00" not in enc
    assert corelib.cobs_decode(enc) == data
    assert protocol.encode_body(data) == enc + b"\x00"


@settings(max_examples=300, deadline=None)
@given(st.integers(0, 255), st.integers(0, 255), st.integers(0, 65535))
def test_parser_accepts_python_encoded_commands(command, tag, arg):
    wire = protocol.encode(protocol.Command(command, tag, arg))
    assert wire == corelib.encode_command(command, tag, arg)
    parser = corelib.CommandParser()
    # an idle line and a stray delimiter before the frame are harmless
    assert parser.feed(b"\x00\x00" + wire) == [("command", corelib.ParsedCommand(command, tag, arg))]


def test_parser_reads_back_to_back_commands():
    ids = [int(c) for c in protocol.CommandId]
    wire = b"".join(protocol.encode(protocol.Command(c, i, 100 * i)) for i, c in enumerate(ids))
    got = corelib.CommandParser().feed(wire)
    assert [c for _, c in got] == [corelib.ParsedCommand(c, i, 100 * i) for i, c in enumerate(ids)]
    assert all(corelib.is_known_command(c) for c in ids)
    assert not corelib.is_known_command(0) and not corelib.is_known_command(0x0A)


EXPECTED_PARSER_VERDICT = {"crc_error": {"crc_error"}, "malformed": {"malformed"},
                           "version_mismatch": {"version_mismatch"},
                           "bytes_skipped": {"crc_error", "overrun"}, "none": set()}


@pytest.mark.parametrize("vec", BAD, ids=[v["name"] for v in BAD])
def test_parser_rejects_bad_vectors(vec):
    got = corelib.CommandParser().feed(bytes.fromhex(vec["wire"]))
    verdicts = {v for v, _ in got}
    assert "command" not in verdicts
    assert verdicts <= EXPECTED_PARSER_VERDICT[vec["verdict"]]
    if vec["verdict"] != "none":
        assert verdicts, "a bad frame must be reported, so the board counts it in rx_bad"


@pytest.mark.parametrize("vec", [v for v in GOOD if v["type"] != "COMMAND"],
                         ids=[v["name"] for v in GOOD if v["type"] != "COMMAND"])
def test_parser_rejects_board_frames_as_malformed(vec):
    assert corelib.CommandParser().feed(bytes.fromhex(vec["wire"])) == [("malformed", None)]


def test_parser_recovers_after_overrun_and_corruption():
    good = protocol.encode(protocol.Command(protocol.CommandId.SET_RATE, 9, 400))
    bad_crc = bytearray(good)
    bad_crc[3] ^= 0x01
    stream = b"\x55" * 100 + b"\x00" + bytes(bad_crc) + good
    got = corelib.CommandParser().feed(stream)
    assert [v for v, _ in got] == ["overrun", "crc_error", "command"]
    assert got[-1][1] == corelib.ParsedCommand(0x02, 9, 400)
