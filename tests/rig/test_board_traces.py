"""The shipped route traces are what the real firmware sends: the emulated board gives them byte
for byte, and replayed through replay:// (or live from the board) they reach their milestones
with one and the same final state."""
from __future__ import annotations

import hashlib
from urllib.parse import quote

import pytest

from rig import protocol as P
from rig.routes.board_traces import board_bytes, board_trace_path, device_chunks
from rig.routes.replay import replay_samples
from rig.trace import read_trace

ROUTES = ["a", "b", "c", "d"]


def samples_of(raw: bytes) -> list:
    return [f for f in P.Decoder().feed(raw) if isinstance(f, P.Sample)]


def replay_url_samples(path) -> list:
    """Every SAMPLE read through the replay:// pyserial port of a trace, at full speed."""
    import serial

    import rig  # noqa: F401  (registers replay://)

    port = serial.serial_for_url(f"replay://{quote(str(path))}?speed=0", timeout=0.5)
    decoder, out = P.Decoder(), []
    try:
        while True:
            data = port.read(65536)
            if not data:
                if port.finished:
                    break
                continue
            out += [f for f in decoder.feed(data) if isinstance(f, P.Sample)]
    finally:
        port.close()
    return out


@pytest.fixture(scope="module")
def shipped():
    return {name: read_trace(board_trace_path(name)) for name in ROUTES}


@pytest.mark.slow
@pytest.mark.parametrize("name", ROUTES)
def test_the_emulated_board_sends_the_shipped_trace_byte_for_byte(name, shipped):
    raw = board_bytes(name)
    assert hashlib.sha256(raw).hexdigest() == hashlib.sha256(shipped[name].raw_bytes).hexdigest(), (
        f"route {name}: the firmware's bytes changed; regenerate with python -m rig.routes.board_traces {name}")


@pytest.mark.slow
@pytest.mark.parametrize("name", ROUTES)
def test_a_shipped_trace_replays_to_its_milestones_with_one_final_state(name, shipped):
    hashes = set()
    for _ in range(3):
        samples = replay_url_samples(board_trace_path(name))
        assert len(samples) == len(samples_of(shipped[name].raw_bytes))
        world, problems = replay_samples(name, samples)
        assert not problems, problems
        hashes.add(world.state_hash())
    assert len(hashes) == 1


@pytest.mark.slow
def test_a_route_live_from_the_emulated_board_matches_its_trace(shipped):
    """Route c on the emulated board through a pty at full speed, read by the rig's Link."""
    from rig.routes.autopilot import TRACES_DIR
    from rig.sources import from_emulated

    source = from_emulated(TRACES_DIR / "c.yaml", speed=0.0)
    end_us = int(round(source.duration_s * 1e6))
    live = []
    try:
        while not live or live[-1].t_us < end_us:
            frame = source.link.get(10.0)
            assert frame is not None, "the emulated board went silent"
            if isinstance(frame, P.Sample):
                live.append(frame)
    finally:
        source.close()
    world_live, problems_live = replay_samples("c", live)
    world_trace, problems_trace = replay_samples("c", samples_of(shipped["c"].raw_bytes))
    assert not problems_live and not problems_trace
    assert [(e.t_us, e.kind, e.subject) for e in world_live.events] == \
        [(e.t_us, e.kind, e.subject) for e in world_trace.events]
    assert world_live.state_hash() == world_trace.state_hash()


def test_chunks_cut_at_frame_ends_by_device_time():
    raw = read_trace(board_trace_path("c")).raw_bytes
    chunks = device_chunks(raw)
    assert b"".join(c for c, _ in chunks) == raw
    assert all(c.endswith(b"\x00") for c, _ in chunks[:-1])
    times = [t for _, t in chunks]
    assert times == sorted(times)


def test_garbage_bursts_and_crc_errors_are_counted_and_the_milestones_still_reached(shipped):
    """Route c's bytes with a 40-byte burst of noise every 4 kB and every 50th frame corrupted."""
    import random

    rng = random.Random(7)
    raw = shipped["c"].raw_bytes
    frames = raw.split(b"\x00")
    bad = bytearray()
    for i, frame in enumerate(frames[:-1]):
        if i % 50 == 25 and len(frame) > 4:
            frame = frame[:3] + bytes([frame[3] ^ 0x5A]) + frame[4:]  # a flipped byte: a CRC error
        bad += frame + b"\x00"
        if len(bad) // 4096 != (len(bad) - len(frame) - 1) // 4096:
            bad += bytes(rng.randrange(1, 256) for _ in range(40))
    decoder = P.Decoder()
    samples = [f for f in decoder.feed(bytes(bad)) if isinstance(f, P.Sample)]
    stats = decoder.stats
    assert stats.crc_errors + stats.malformed >= len(frames) // 50 - 1
    assert stats.bytes_skipped > 0 or stats.crc_errors > len(frames) // 50
    world, problems = replay_samples("c", samples)
    assert not problems, problems
