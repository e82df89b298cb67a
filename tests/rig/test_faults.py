"""Faults in the middle of a route (issue 19, item 4), through real ptys, the real Link, the
daemon's Session on the thesis level and the trace recorder: the board stalls (no bytes for a
while) and the board is unplugged and plugged back."""
from __future__ import annotations

import json
import math
import textwrap
import time

import numpy as np
import pytest

from rig import protocol as P
from rig import stall
from rig.board_state import SILENT
from rig.daemon import Session
from rig.link import Link
from rig.pty import PtyServer
from rig.replay_source import load_schedule
from rig.trace import LINK_TOPIC, TraceWriter, decode_raw, read_trace
from sim.world import World
from tests.helpers.traces import check_all_channels

# The board tilted 12 deg from 0.3 s on, so the droplet rolls; 1.2 s without a byte from 1.5 s.
STALL_SCRIPT = textwrap.dedent("""\
    name: stall
    rate_hz: 200
    seed: 3
    duration: 3.6
    keyframes:
      - {t: 0}
      - {t: 0.3, pitch: 12}
      - {t: 3.6, pitch: 12}
    faults:
      - {at: 1.5, kind: gap, duration: 1.2}
""")
GAP_FROM_US, GAP_TO_US = 1_500_000, 2_700_000
TILT_DEG = 12.0


def _tilt_deg(gravity_board) -> float:
    """Angle (deg) between a gravity direction (board frame) and a level board's."""
    g = np.asarray(gravity_board, dtype=float)
    return math.degrees(math.acos(min(1.0, float(-g[2] / np.linalg.norm(g)))))


def _world() -> World:
    return World.from_scene("thesis", merge="momentum")


@pytest.fixture
def stall_script(tmp_path):
    path = tmp_path / "stall.yaml"
    path.write_text(STALL_SCRIPT)
    return path


def _frames_by_device_time(script, fps: float):
    """(session, [(frame's device time us, tilt deg, position, world's time us, speed m/s)] per
    frame) of the script replayed by device time (frame i is at first sample + i / fps)."""
    link = Link(f"replay://{script}?speed=0", reconnect=False, queue_size=4096, backpressure=True).start()
    session = Session(link, _world(), "stall")
    frames = []
    try:
        for i, _ in enumerate(session.frames_by_device_time(fps)):
            w = session.world
            frames.append((session.first_t_us + round(i * 1e6 / fps), _tilt_deg(w.gravity_board),
                           w.droplet_position.copy(), w.sim_t_us, float(np.linalg.norm(w.droplet_velocity))))
    finally:
        link.stop()
    return session, frames


@pytest.mark.slow
def test_a_silence_eases_the_tilt_to_level_and_the_droplet_goes_on_without_a_jump(stall_script):
    session, frames = _frames_by_device_time(stall_script, 60.0)
    frames = frames[:-1]  # the last shows the state after the last sample, not at a frame time
    t = np.array([f[0] - session.first_t_us for f in frames])
    tilt = np.array([f[1] for f in frames])
    pos = np.array([f[2] for f in frames])
    held = (t > GAP_FROM_US + stall.STALL_US + stall.EASE_US) & (t < GAP_TO_US)
    assert held.sum() >= 10 and tilt[held].max() < 0.01, "level once the ease is over"
    easing = (t > GAP_FROM_US) & (t < GAP_FROM_US + stall.STALL_US + stall.EASE_US)
    assert np.all(np.diff(tilt[easing]) <= 1e-9), "easing only ever towards level"
    assert tilt[(t > 0.6e6) & (t < GAP_FROM_US)].min() == pytest.approx(TILT_DEG, abs=0.5)
    assert tilt[t > GAP_TO_US + 0.2e6].min() == pytest.approx(TILT_DEG, abs=0.5), "the board's tilt is back"
    # the world keeps up with the frames through the silence (a bare zero-order hold froze it,
    # then moved it the whole 1.2 s in one frame), and no frame moves the droplet more than its
    # speed allows over the world's time between them
    world_t = np.array([f[3] for f in frames]) - session.first_t_us
    assert np.all(world_t >= t - 2 * stall.FILL_US), (t - world_t).max()
    speed = np.array([f[4] for f in frames])
    steps = np.linalg.norm(np.diff(pos, axis=0), axis=1)
    allowed = 1.1 * np.maximum(speed[1:], speed[:-1]) * np.diff(world_t) * 1e-6 + 2e-3
    assert np.all(steps <= allowed), (steps - allowed).max()
    moving_in_gap = steps[(t[1:] > GAP_FROM_US) & (t[1:] < GAP_TO_US)]
    assert moving_in_gap.max() > 1e-4, "the world went on during the silence"
    last_before = GAP_FROM_US - 5000  # the samples are on a 5 ms grid; the gap starts after one
    assert session.held_tilts == len(range(last_before + stall.FILL_US, GAP_TO_US, stall.FILL_US))
    assert any("silent" in text for _, text in session.log.entries)


@pytest.mark.slow
def test_a_silence_gives_the_same_state_at_any_frame_rate(stall_script):
    hashes = {fps: _frames_by_device_time(stall_script, fps)[0].world.state_hash() for fps in (60.0, 7.0)}
    assert hashes[60.0] == hashes[7.0]


def _pump_live(session: Session, seconds: float, out: list) -> None:
    """A window's loop for `seconds` of host time: pump at 60 Hz, note what a frame would show."""
    pull = session.live_frames()
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        state = pull()
        w = session.world
        if state is not None and w.sim_t_us is not None:
            out.append((time.monotonic(), w.sim_t_us, _tilt_deg(w.gravity_board), w.droplet_position.copy(),
                        list(state.hud["board"])))
        time.sleep(1 / 60)


@pytest.mark.slow
def test_a_live_board_going_silent_says_so_and_eases_to_level_as_it_happens(stall_script, tmp_path):
    path = tmp_path / "ttySTALL"
    world = _world()  # first: the board's clock starts when the link opens its port
    server = PtyServer(load_schedule(stall_script, speed=1), link=path).start()
    link = Link(str(path)).start()
    session = Session(link, world, "board", fill_live=True)
    shown: list = []
    try:
        _pump_live(session, 3.4, shown)  # the script runs 3.6 s: it ends with the board still sending
    finally:
        link.stop()
        server.close()
    silent = [s for s in shown if any(w.startswith(SILENT) for w in s[4])]
    assert silent, "the HUD said the board went silent"
    # while the board was silent (by the HUD) the world went on and the tilt reached level
    assert min(s[2] for s in silent) < 0.01
    assert max(s[1] for s in silent) - min(s[1] for s in silent) > 0.4e6
    assert session.held_tilts > 0 and session.samples > 300  # about 2.2 s of samples at 200 Hz
    # samples back: the board's tilt again, device time forward only, no jump in position
    assert shown[-1][2] == pytest.approx(TILT_DEG, abs=0.5)
    t = np.array([s[1] for s in shown])
    assert np.all(np.diff(t) >= 0)
    pos = np.array([s[3] for s in shown])
    steps = np.linalg.norm(np.diff(pos, axis=0), axis=1)
    assert np.all(steps <= 1.5 * np.diff(t) * 1e-6 + 1e-3), steps.max()


@pytest.mark.slow
def test_unplugged_and_plugged_back_mid_route_the_world_goes_on_and_the_trace_marks_the_gap(script_path, tmp_path):
    path = tmp_path / "ttyBOARD"
    world = _world()
    first = load_schedule(script_path, speed=1, loop=True)
    server = PtyServer(first, link=path).start()
    writer = TraceWriter(tmp_path / "replug.mcap", port=str(path), baud=115200)
    link = Link(str(path), raw_sink=writer.write_chunk)
    link.event_sink = writer.write_link_event
    link.start()
    stepped: list[tuple] = []  # (seq, gravity) of each SAMPLE stepped
    step = world.step

    def noted_step(samples):
        stepped.extend((s.seq, s.gravity_q14) for s in samples if isinstance(s, P.Sample))
        step(samples)

    world.step = noted_step
    session = Session(link, world, "board", fill_live=True)
    shown: list = []
    try:
        _pump_live(session, 1.0, shown)
        server.close()  # unplugged: EIO on the link's side, the port's path is gone
        _pump_live(session, 0.6, shown)
        assert not link.connected
        before = session.samples
        assert any(w.startswith(SILENT) for w in shown[-1][4])
        returned = time.monotonic()
        server = PtyServer(load_schedule(script_path, speed=1, loop=True), link=path).start()
        _pump_live(session, 1.2, shown)
    finally:
        link.stop()
        server.close()
        writer.close()
    back_after = next(s[0] for s in shown if s[0] > returned and not any(w.startswith(SILENT) for w in s[4]))
    print(f"samples again {back_after - returned:.3f} s after the port came back")
    # within 1 s of the port's return by design: reopen attempts at most max_backoff_s apart, and
    # the first one that finds the port is the one that connects
    assert link.max_backoff_s <= 0.5 and link.stats.connects == 2 and link.stats.disconnects == 1
    assert session.samples > before + 100, "the world goes on with the board's samples"
    assert not any(e.kind == "respawned" for e in world.events)
    t = np.array([s[1] for s in shown])
    assert np.all(np.diff(t) >= 0), "device time only forward (the restarted board is rebased)"

    trace = read_trace(tmp_path / "replug.mcap")
    marks = check_all_channels(tmp_path / "replug.mcap")[LINK_TOPIC]  # its schema, as Foxglove reads it
    events = [e for _, _, e in trace.link_events]
    assert [decoded for _, decoded in marks] == events
    assert [e["event"] for e in events] == ["lost", "back"]
    lost, back = events
    assert back["gap_s"] >= 0.5
    # every byte received is in the trace: fed ones on /rig/raw, a reopened port's bytes before
    # its HELLO in the "back" mark
    assert len(trace.raw_bytes) + back["unverified_bytes"] == link.stats.bytes_read
    assert len(bytes.fromhex(back["unverified"])) == back["unverified_bytes"]
    n = lost["bytes_read"]
    assert trace.raw_bytes[:n] == first.slice(0, n), "the first board's bytes, exactly as it sent them"
    # a replay of the recording feeds its decoder what the live link fed the session: the same
    # samples in the same order (the last few may have come after the session's last pump)
    frames, _ = decode_raw(trace.fed_raw())
    replayed = [(f.seq, f.gravity_q14) for _, f in frames if isinstance(f, P.Sample)]
    assert replayed[:len(stepped)] == stepped and len(replayed) - len(stepped) < 50


@pytest.mark.parametrize("mark", [{"event": "lost", "partial_frame_bytes": 7}, {"event": "lost", "partial_frame_bytes": "x"},
                                  {"event": "lost", "partial_frame_bytes": 10**9}, 5, [1], {"event": "back"}])
def test_a_replay_drops_the_unfinished_frame_a_lost_mark_names_and_shrugs_off_odd_marks(tmp_path, mark):
    path = tmp_path / "marks.mcap"
    with TraceWriter(path, port="test") as w:
        w.write_chunk(b"\xaa" * 50, 1_000)
        w._writer.add_message(w._link, 2_000, json.dumps(mark).encode(), 2_000, 1)  # as a hand-made trace
        w.write_chunk(b"\xbb" * 10, 3_000)
    trace = read_trace(path)
    cut = mark.get("partial_frame_bytes") if isinstance(mark, dict) else None
    kept = 50 - min(50, cut) if isinstance(cut, int) else 50
    assert trace.raw_bytes == b"\xaa" * 50 + b"\xbb" * 10  # every byte received stays in the trace
    assert b"".join(d for _, d in trace.fed_raw()) == b"\xaa" * kept + b"\xbb" * 10
    load_schedule(path, speed=0)  # and it replays
