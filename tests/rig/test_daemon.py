"""The daemon's Session: every sample stepped in order, a restarted board's clock rebased."""
from __future__ import annotations

from urllib.parse import quote

from rig import protocol as P
from rig.daemon import Session
from rig.link import Link
from rig.trace import TraceWriter
from sim.world import World


def _samples(start_seq: int, t0_us: int, n: int, pitch_q14: int = 2000) -> bytes:
    out = b""
    for i in range(n):
        g = (pitch_q14, 0, -16262)  # tilted a little towards +x
        out += P.encode(P.Sample((start_seq + i) & 0xFFFF, t0_us + i * 5000, g, (0, 0, 8192), (0, 0, 0), 0))
    return out


def test_a_board_restart_is_rebased_and_no_sample_is_lost(tmp_path):
    hello = P.encode(P.Hello(1, 0, 0, 0x68, 200, 115200, "uno"))
    stream = hello + _samples(0, 3_000_000, 400) + hello + _samples(0, 1_000, 400)  # clock back to ~0
    trace = tmp_path / "restart.mcap"
    with TraceWriter(trace, source="test") as writer:
        for k in range(0, len(stream), 512):
            writer.write_chunk(stream[k:k + 512], recv_ns=k * 1000)
    link = Link(f"replay://{quote(str(trace))}?speed=0", reconnect=False, backpressure=True).start()
    world = World.from_scene("thesis")
    session = Session(link, world, "test")
    try:
        while not session.ended:
            session.pump(0.5)
    finally:
        link.stop()
    assert session.samples == 800 and world.ignored_samples == 0
    assert world.t_us == 3_000_000 + 399 * 5000 + 5000 + 399 * 5000  # rebased 5 ms after the last
    assert any("board restart" in text for _, text in session.log.entries)
    assert session.hello is not None and session.hello.name == "uno"
