"""The daemon's Session: every sample stepped in order, a restarted board's clock rebased."""
from __future__ import annotations

from urllib.parse import quote

import pytest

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


SCRIPT = """\
name: fps-check
rate_hz: 200
seed: 0
duration: 2.37
interpolation: linear
keyframes:
- {t: 0, pitch: 0, roll: 0}
- {t: 0.3, pitch: 8, roll: -4}
- {t: 2.37, pitch: 8, roll: -4}
"""


def _run_session(path, fps=None):
    """(state_hash, samples stepped, events) of a session over the trace: by device time at
    `fps`, or live (fps None: pump until ended, as a window does)."""
    from rig import sources

    source = sources.from_trace(path, 0.0, None)
    world = World.from_scene("thesis")
    session = Session(source.link, world, "test", stop_at_us=int(source.duration_s * 1e6))
    session.take_frames(source.first_frames)
    try:
        if fps is None:
            while not session.ended:
                session.pump(0.5)
        else:
            for _frame in session.frames_by_device_time(fps):
                pass
    finally:
        source.close()
    return world.state_hash(), session.samples, [(e.t_us, e.kind, e.subject) for e in world.events]


@pytest.mark.slow
def test_final_state_does_not_depend_on_the_frame_rate(tmp_path):
    """Issue 16: frames_by_device_time stopped at the last frame's time, so the samples after it
    (and their events) were lost and the final state depended on --fps."""
    path = tmp_path / "fps.yaml"
    path.write_text(SCRIPT)
    runs = {fps: _run_session(path, fps) for fps in (30.0, 20.0, 7.0, 3.0, 1.0)}
    runs["live"] = _run_session(path)
    first = runs[30.0]
    assert first[1] == int(2.37 * 200) + 1  # every sample
    for key, got in runs.items():
        assert got == first, key
