"""rig.protocol: round trips (hypothesis), chunking, never raising, fuzzing over > 10^6 bytes."""
import math
import random

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from rig import protocol as P

u8, u16, u32 = (st.integers(0, 2**n - 1) for n in (8, 16, 32))
i16x3 = st.tuples(*[st.integers(-32768, 32767)] * 3)
samples = st.builds(P.Sample, u16, u32, i16x3, i16x3, i16x3, u8)
frames = st.one_of(
    samples,
    st.builds(P.Hello, u8, u8, u8, u8, u16, u32, st.text(st.characters(min_codepoint=0, max_codepoint=127), max_size=24)),
    st.builds(P.Status, u32, u16, u16, u16, u16, u8),
    st.builds(P.Ack, u8, u8, u8),
    st.builds(P.Command, u8, u8, u16),
)


@settings(deadline=None)  # a loaded 2-core machine: no per-example time limit
@given(frames)
def test_round_trip_any_frame(frame):
    wire = P.encode(frame)
    assert wire.endswith(b"\x00") and b"\x00" not in wire[:-1]
    assert len(wire) <= P.MAX_BODY + 2
    dec = P.Decoder()
    assert dec.feed(wire) == [frame]
    assert dec.stats.as_dict() == {"frames_ok": 1, "crc_errors": 0, "bytes_skipped": 0, "malformed": 0,
                                   "version_mismatch": 0, "dropped": 0}


@settings(deadline=None)
@given(st.lists(frames, max_size=20), st.lists(st.integers(1, 80), max_size=30))
def test_chunking_does_not_change_the_result(frame_list, cuts):
    for f in frame_list:  # keep device time monotonic so unwrapping leaves t_us alone
        if hasattr(f, "t_us"):
            f.t_us = 0
    stream = b"".join(P.encode(f) for f in frame_list)
    dec, out, pos = P.Decoder(), [], 0
    for cut in cuts:
        out += dec.feed(stream[pos:pos + cut])
        pos += cut
    out += dec.feed(stream[pos:])
    assert out == frame_list


@settings(max_examples=300, deadline=None)
@given(st.binary(max_size=600), st.lists(st.integers(1, 64), max_size=20))
def test_any_bytes_never_raise_and_never_invent_frames(data, cuts):
    dec, out, pos = P.Decoder(), [], 0
    for cut in cuts + [len(data)]:
        out += dec.feed(data[pos:pos + cut])
        pos += cut
    for frame in out:
        assert P.encode(frame) in data  # every frame returned was on the wire, delimiter and all
    s = dec.stats
    assert s.frames_ok == len(out)
    assert s.bytes_skipped + sum(len(P.encode(f)) - 1 for f in out) + data.count(0) + len(dec._pending) == len(data)


def test_feed_accepts_bytearray_and_memoryview():
    wire = P.encode(P.Ack(1, 2, 0))
    assert P.Decoder().feed(bytearray(wire)) == [P.Ack(1, 2, 0)]
    assert P.Decoder().feed(memoryview(wire)) == [P.Ack(1, 2, 0)]
    assert P.Decoder().feed(b"") == []


def test_sample_derived_values():
    s = P.Sample(0, 1_500_000, (9397, 0, -13421), (0, 0, 0), (0, 0, 0), 0)
    assert s.t == pytest.approx(1.5)
    assert math.degrees(s.pitch) == pytest.approx(35.0, abs=0.01)
    assert s.roll == pytest.approx(0.0, abs=1e-12)
    assert math.hypot(*s.gravity) == pytest.approx(1.0)
    r = P.Sample(0, 0, (0, -round(16384 * math.sin(0.3)), -round(16384 * math.cos(0.3))), (0, 0, 0), (0, 0, 0), 0)
    assert r.roll == pytest.approx(0.3, abs=1e-4)  # roll > 0 raises +y: gravity gets -y
    assert P.TiltSample is P.Sample


def test_encode_rejects_out_of_range():
    with pytest.raises(ValueError):
        P.encode(P.Sample(70000, 0, (0, 0, 0), (0, 0, 0), (0, 0, 0), 0))
    with pytest.raises(ValueError):
        P.encode(P.Hello(1, 0, 0, 0x68, 200, 115200, "x" * 25))
    with pytest.raises(TypeError):
        P.encode("hello")


def test_dropped_counts_sequence_gaps_modulo_65536():
    g = (0, 0, -16384)
    seqs = [65530, 65531, 65535, 2, 3, 3, 1]  # +3 missing, +2 missing, repeat and jump back count nothing
    wire = b"".join(P.encode(P.Sample(s, i * 100, g, g, g, 0)) for i, s in enumerate(seqs))
    dec = P.Decoder()
    assert len(dec.feed(wire)) == 7
    assert dec.stats.dropped == 5


def test_pending_is_bounded_without_delimiters():
    dec = P.Decoder()
    for _ in range(100):
        dec.feed(b"\x55" * 1000)
    assert len(dec._pending) <= P.MAX_PENDING
    good = P.encode(P.Ack(3, 9, 0))
    assert dec.feed(good) == [P.Ack(3, 9, 0)]  # recovered although no delimiter came before it
    assert dec.stats.bytes_skipped == 100_000


def _random_frame(rnd: random.Random, t_us: int):
    kind = rnd.random()
    i16 = lambda: rnd.randint(-32768, 32767)  # noqa: E731
    if kind < 0.7:
        return P.Sample(rnd.randint(0, 65535), t_us, (i16(), i16(), i16()), (i16(), i16(), i16()),
                        (i16(), i16(), i16()), rnd.randint(0, 255))
    if kind < 0.8:
        name = "".join(rnd.choice("abcdefghijklmnopqrstuvwxyz-") for _ in range(rnd.randint(0, 24)))
        return P.Hello(rnd.randint(0, 255), 0, 1, 0x68, rnd.randint(0, 65535), 115200, name)
    if kind < 0.9:
        return P.Status(t_us, *(rnd.randint(0, 65535) for _ in range(4)), rnd.randint(0, 255))
    if kind < 0.95:
        return P.Ack(rnd.randint(0, 255), rnd.randint(0, 255), rnd.randint(0, 5))
    return P.Command(rnd.randint(0, 255), rnd.randint(0, 255), rnd.randint(0, 65535))


def _zero_heavy(rnd: random.Random, t_us: int):
    return P.Sample(rnd.choice([0, 1, 256]), t_us, (0, 0, -16384), (0, 0, rnd.choice([0, 8192])), (0, 0, 0), 0)


def _fuzz_stream(seed: int, size: int):
    """A stream of intact frames mixed with garbage, bit-flipped and truncated frames."""
    rnd = random.Random(seed)
    pieces, expected, t_us, total = [], [], 0, 0
    while total < size:
        t_us += rnd.randint(0, 20000)
        frame = (_zero_heavy if rnd.random() < 0.2 else _random_frame)(rnd, t_us)
        wire = P.encode(frame)
        r = rnd.random()
        if r < 0.6:
            piece = wire
            expected.append(frame)
        elif r < 0.75:
            piece = bytes(rnd.getrandbits(8) for _ in range(rnd.randint(1, 120)))
        elif r < 0.85:
            flipped = bytearray(wire)
            flipped[rnd.randrange(len(flipped))] ^= 1 << rnd.randrange(8)
            piece = bytes(flipped)
        elif r < 0.95:
            piece = wire[: rnd.randint(1, len(wire) - 2)]  # len - 1 would be a whole frame short of its delimiter
        else:
            piece = b"\x00" * rnd.randint(1, 5)
        pieces.append(piece)
        total += len(piece)
    return b"".join(pieces), expected


@pytest.mark.slow
@pytest.mark.parametrize("seed", [1, 2, 3, 4])
def test_fuzz_returns_exactly_the_intact_frames(seed):
    stream, expected = _fuzz_stream(seed, 400_000)  # 4 x 400 kB = 1.6 MB in all
    rnd = random.Random(seed + 100)
    dec, out, pos = P.Decoder(), [], 0
    while pos < len(stream):
        n = rnd.choice([1, 7, 31, 64, 500, 4096])
        out += dec.feed(stream[pos:pos + n])
        pos += n
    assert out == expected
    assert dec.stats.frames_ok == len(expected)
    assert dec.stats.crc_errors > 0 and dec.stats.bytes_skipped > 0
