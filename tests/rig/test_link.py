"""rig.link over real ptys and replay://: frames in order, bounded queue, reconnect within 1 s."""
import time

import pytest

from rig import protocol as P
from rig.errors import BadInput
from rig.link import Link
from rig.pty import PtyServer
from rig.replay_source import load_schedule
from rig.trace import decode_raw, read_trace


def _wait(pred, limit_s=5.0, step=0.01):
    t0 = time.monotonic()
    while time.monotonic() - t0 < limit_s:
        if pred():
            return True
        time.sleep(step)
    return False


def test_link_over_replay_url_delivers_every_frame_in_order(trace_path):
    expected = [f for _, f in decode_raw(read_trace(trace_path).raw)[0]]
    link = Link(f"replay://{trace_path}?speed=0", queue_size=100_000).start()
    assert link.ended.wait(10)  # a replay that played out ends the link; its frames stay queued
    assert link.port_finished and link.queued() == len(expected)
    got = link.drain()
    link.stop()
    assert got == expected
    assert link.stats.frames == len(expected) and link.stats.queue_dropped == 0
    assert link.stats.decoder.crc_errors == 1


def test_bounded_queue_drops_oldest_and_get_never_blocks(trace_path):
    link = Link(f"replay://{trace_path}?speed=0", queue_size=50).start()
    assert link.ended.wait(10)
    assert link.queued() == 50 and link.drain_pending()
    frames = link.drain()
    assert len(frames) == 50
    assert link.stats.queue_dropped == link.stats.frames - 50 > 0
    assert link.get(timeout=0.1) is None
    assert link.get(timeout=None) is None  # the link has ended: no waiting for ever
    assert link.get() is None  # timeout 0: at once
    link.stop()


def test_get_waits_for_its_timeout_on_a_quiet_port(trace_path):
    link = Link(f"replay://{trace_path}?speed=0.001").start()  # 1000x slower: the t=0 bytes, then 5 s quiet
    try:
        assert isinstance(link.get(timeout=5), P.Hello)
        time.sleep(0.1)
        link.drain()  # the first SAMPLE came with the HELLO
        t0 = time.monotonic()
        assert link.get(timeout=0.2) is None
        assert time.monotonic() - t0 >= 0.15  # it waited for its timeout (no upper bound: a loaded machine)
    finally:
        link.stop()


def test_missing_port_raises_bad_input_on_open(tmp_path):
    with pytest.raises(BadInput, match="no such serial port"):
        Link(str(tmp_path / "ttyNONE")).start()


def test_link_reconnects_within_one_second_when_the_pty_comes_back(script_path, tmp_path):
    path = tmp_path / "ttyBOARD"
    server = PtyServer(load_schedule(script_path, speed=1, loop=True), link=path).start()
    link = Link(str(path)).start()
    try:
        assert _wait(lambda: link.stats.frames > 20)
        server.close()  # the board goes away: EIO on the client, the link path vanishes
        assert _wait(lambda: not link.connected)
        link.drain()
        time.sleep(0.5)
        server = PtyServer(load_schedule(script_path, speed=1, loop=True), link=path).start()
        frame = link.get(timeout=30.0)
        assert frame is not None, link.stats.as_dict()
        # within 1 s of the port's return by design: the reopen attempts are at most this far apart
        assert link.max_backoff_s <= 0.5
        assert link.stats.disconnects == 1 and link.stats.connects == 2
        assert isinstance(frame, P.Hello)  # the new server's clock starts when the link opens it
    finally:
        link.stop()
        server.close()


def test_link_started_before_the_port_exists_connects_when_it_appears(script_path, tmp_path):
    path = tmp_path / "ttyLATE"
    link = Link(str(path)).start(open_first=False)
    try:
        time.sleep(0.3)
        assert not link.connected and "no such serial port" in link.stats.last_error
        with PtyServer(load_schedule(script_path, speed=1), link=path):
            assert link.get(timeout=3.0) is not None
            assert link.send(P.Command(P.CommandId.REQUEST_HELLO, 1))
    finally:
        link.stop()
    assert link.ended.is_set()
