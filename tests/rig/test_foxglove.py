"""Issue 19, Foxglove: every channel of a trace in a well-known encoding with a schema (read back with
the plain mcap reader and the schemas' own decoders), the attitude and the 3D scene of a run, old
traces still read, and the live WebSocket server (foxglove.websocket.v1) on loopback.

The Foxglove app itself cannot be reached from these machines: these tests are the proof that it
would open the files and the connection (it reads the same encodings and schemas)."""
import dataclasses
import json
import struct
import subprocess
import time
from types import SimpleNamespace

import jsonschema
import numpy as np
import pytest
from mcap.writer import CompressionType, Writer

from rig import protocol as P
from rig import trace as T
from rig.foxglove import (
    ATTITUDE_TOPIC,
    BOARD_FRAME,
    LEVEL_FRAME,
    SCENE_TOPIC,
    FoxgloveTap,
    LiveServer,
    attitude_quaternion,
)
from rig.script import load_script
from rig.synth import synthesize
from tests.helpers.traces import WELL_KNOWN, check_all_channels


def rotate(q, v):
    """Rotate v by the unit quaternion q = (x, y, z, w)."""
    x, y, z, w = q
    u = np.array([x, y, z])
    v = np.asarray(v, dtype=float)
    return v + 2 * np.cross(u, np.cross(u, v) + w * v)




def test_every_channel_of_a_trace_has_a_well_known_encoding_and_a_schema(trace_path):
    got = check_all_channels(trace_path)
    assert set(got) == {T.RAW_TOPIC, T.SAMPLES_TOPIC, T.BOARD_TOPIC, T.TX_TOPIC, T.COMMANDS_TOPIC, T.LINK_TOPIC}
    raw = got[T.RAW_TOPIC]
    assert b"".join(d.data for _, d in raw) == T.read_trace(trace_path).raw_bytes  # byte-exact
    for message, chunk in raw:  # the receive time is in the message too
        assert chunk.timestamp.seconds * 10**9 + chunk.timestamp.nanos == message.log_time
    assert {d["type"] for _, d in got[T.BOARD_TOPIC]} >= {"HELLO", "STATUS"}
    assert len(got[T.SAMPLES_TOPIC]) > 100


def test_sent_bytes_and_commands_have_schemas_too(tmp_path):
    out = tmp_path / "tx.mcap"
    cmd = P.encode(P.Command(P.CommandId.REQUEST_HELLO, 7, 0))
    with T.TraceWriter(out, port="test") as w:
        w.write_sent(b"\x00" + cmd, 5_000)
    got = check_all_channels(out)
    assert b"".join(d.data for _, d in got[T.TX_TOPIC]) == b"\x00" + cmd
    assert [d["type"] for _, d in got[T.COMMANDS_TOPIC]] == ["COMMAND"]
    assert T.read_trace(out).sent == [(5_000, b"\x00" + cmd)]


def write_old_trace(path, chunks, sent):
    """A trace as TraceWriter wrote it before issue 19: bare bytes, application/octet-stream."""
    with open(path, "wb") as f:
        w = Writer(f, chunk_size=2048, compression=CompressionType.ZSTD)  # as the old TraceWriter
        w.start(profile="", library="droplet-rig/old")
        raw = w.register_channel(T.RAW_TOPIC, T.RAW_ENCODING_OLD, 0)
        tx = w.register_channel(T.TX_TOPIC, T.RAW_ENCODING_OLD, 0)
        board = w.register_channel(T.BOARD_TOPIC, "json", 0)
        for i, (t, data) in enumerate(chunks):
            w.add_message(raw, t, data, t, i)
        for i, (t, data) in enumerate(sent):
            w.add_message(tx, t, data, t, i)
        w.add_message(board, 1, b'{"type": "HELLO"}', 1, 0)
        w.finish()


def test_old_traces_read_as_before(tmp_path, script_path):
    chunks = synthesize(load_script(script_path)).chunks
    old = tmp_path / "old.mcap"
    write_old_trace(old, chunks, [(3, b"\x00")])
    trace = T.read_trace(old)
    assert trace.recovery.complete
    assert trace.raw == chunks and trace.sent == [(3, b"\x00")]
    cut = tmp_path / "old-cut.mcap"
    cut.write_bytes(old.read_bytes()[: old.stat().st_size * 2 // 3])
    part = T.read_trace(cut)
    assert not part.recovery.complete and part.raw == chunks[:len(part.raw)] and part.raw


@pytest.mark.parametrize("g", [(0, 0, -1), (0.5, 0, -0.8660254), (0, -0.6, -0.8), (0.3, 0.4, 0.866), (0, 0, 1),
                               (1, 0, 0)])
def test_attitude_rotates_the_board_gravity_onto_the_level_down(g):
    q = attitude_quaternion(g)
    assert abs(np.linalg.norm(q) - 1) < 1e-12
    g = np.array(g) / np.linalg.norm(g)
    assert np.allclose(rotate(q, g), [0, 0, -1], atol=1e-9)


def test_attitude_of_a_flat_board_is_the_identity_and_a_pitch_turns_about_y():
    assert attitude_quaternion((0, 0, -1)) == (0.0, 0.0, 0.0, 1.0)
    x, y, z, w = attitude_quaternion((np.sin(0.3), 0, -np.cos(0.3)))
    assert x == 0 and z == 0 and np.isclose(2 * np.arctan2(y, w), 0.3)


def small_state(gravity):
    """A FrameState without the World (no numba): the bundled level and one icosahedron droplet."""
    from sim.mesh import Mesh
    from sim.scene_file import load_scene
    from viewer.frame import FrameState

    t = (1 + 5 ** 0.5) / 2
    v = np.array([[-1, t, 0], [1, t, 0], [-1, -t, 0], [1, -t, 0], [0, -1, t], [0, 1, t], [0, -1, -t], [0, 1, -t],
                  [t, 0, -1], [t, 0, 1], [-t, 0, -1], [-t, 0, 1]], dtype=np.float32) * 0.01
    f = np.array([[0, 11, 5], [0, 5, 1], [0, 1, 7], [0, 7, 10], [0, 10, 11], [1, 5, 9], [5, 11, 4], [11, 10, 2],
                  [10, 7, 6], [7, 1, 8], [3, 9, 4], [3, 4, 2], [3, 2, 6], [3, 6, 8], [3, 8, 9], [4, 9, 5],
                  [2, 4, 11], [6, 2, 10], [8, 6, 7], [9, 8, 1]], dtype=np.uint32)
    mesh = Mesh(v, v / np.linalg.norm(v, axis=1, keepdims=True), f)
    scene = load_scene("thesis")
    return FrameState(scene, [("droplet", mesh)], v.mean(0), np.asarray(gravity, float), {}), mesh


def feed(tap, chunks, states_every_us=10_000):
    """Chunks through the tap, then a frame every states_every_us of device time as the daemon would."""
    frames = []
    for recv_ns, data in chunks:
        frames += [f for f in tap.raw_sink(data, recv_ns) if isinstance(f, P.Sample)]
    t_first, t_last = frames[0].t_us, frames[-1].t_us
    calls = 0
    flat, _ = small_state((0, 0, -1))
    for t_us in range(t_first, t_last, states_every_us):
        g = next(s for s in reversed(frames) if s.t_us <= t_us).gravity
        state = dataclasses.replace(flat, gravity_board=np.asarray(g, float))
        tap.on_state(SimpleNamespace(world=SimpleNamespace(t_us=t_us)), state)
        calls += 1
    return frames, calls


def test_a_recorded_run_has_the_attitude_and_the_scene_for_the_3d_panel(tmp_path, script_path):
    chunks = synthesize(load_script(script_path)).chunks
    out = tmp_path / "run.mcap"
    with T.TraceWriter(out, port="test") as writer:
        tap = FoxgloveTap(writer, rate_hz=15)
        samples, calls = feed(tap, chunks)
    got = check_all_channels(out)
    assert T.read_trace(out).raw == chunks  # the raw bytes still byte-exact, receive times kept
    tf, scenes = got[ATTITUDE_TOPIC], got[SCENE_TOPIC]
    span_s = (samples[-1].t_us - samples[0].t_us) * 1e-6
    assert len(tf) == len(scenes) == tap.updates and calls > len(tf) >= int(span_s * 15)  # 15 Hz of device time
    recv_of = {}  # receive time of each sample's chunk
    dec = P.Decoder()
    for recv_ns, data in chunks:
        for f in dec.feed(data):
            if isinstance(f, P.Sample):
                recv_of[f.t_us] = recv_ns
    for message, t in tf:
        assert (t.parent_frame_id, t.child_frame_id) == (LEVEL_FRAME, BOARD_FRAME)
        t_us = message.publish_time // 1000
        last = max(s for s in recv_of if s <= t_us)  # stamped with the receive time of the last sample
        assert message.log_time == recv_of[last] == t.timestamp.seconds * 10**9 + t.timestamp.nanos
        g = next(s for s in reversed(samples) if s.t_us <= t_us).gravity
        q = (t.rotation.x, t.rotation.y, t.rotation.z, t.rotation.w)
        assert np.allclose(rotate(q, g), [0, 0, -1], atol=1e-9)
    state, mesh = small_state((0, 0, -1))
    _, update = scenes[0]
    level, drops = update.entities
    assert level.id == "level" and level.frame_id == BOARD_FRAME and len(level.cubes) == len(state.scene.solids)
    solid = state.scene.solids[0]
    assert np.allclose([level.cubes[0].size.x, level.cubes[0].size.y, level.cubes[0].size.z], 2 * solid.half_extents)
    assert np.allclose([level.cubes[0].pose.position.x, level.cubes[0].pose.position.y,
                        level.cubes[0].pose.position.z], solid.center)
    o = level.cubes[0].pose.orientation
    for axis in range(3):  # the cube's orientation is the solid's rotation
        assert np.allclose(rotate((o.x, o.y, o.z, o.w), np.eye(3)[axis]), solid.rotation[:, axis], atol=1e-9)
    tri = drops.triangles[0]
    assert drops.id == "droplets" and drops.frame_id == BOARD_FRAME
    pts = np.array([[p.x, p.y, p.z] for p in tri.points])
    assert np.array_equal(pts, mesh.vertices.astype(np.float64))
    assert list(tri.indices) == mesh.triangles.reshape(-1).tolist() and tri.color.a > 0


def test_recording_with_the_tap_keeps_crash_safety(tmp_path, script_path):
    """Cut anywhere, the trace gives a prefix of the chunks (the new channels change nothing there)."""
    chunks = synthesize(load_script(script_path)).chunks
    out = tmp_path / "run.mcap"
    with T.TraceWriter(out, port="test", chunk_size=4096) as writer:
        feed(FoxgloveTap(writer), chunks)
    data = out.read_bytes()
    for cut in np.linspace(100, len(data) - 1, 12).astype(int):
        part = tmp_path / f"cut{cut}.mcap"
        part.write_bytes(data[:cut])
        trace = T.read_trace(part)
        assert not trace.recovery.complete and trace.raw == chunks[:len(trace.raw)]


# --- live -----------------------------------------------------------------------------------------
# foxglove-sdk 0.30's server names its protocol foxglove.sdk.v1 (the successor of
# foxglove.websocket.v1, the same JSON ops and binary MessageData frames); a client offers both.
SUBPROTOCOLS = ["foxglove.sdk.v1", "foxglove.websocket.v1"]
def listening_addresses(port: int) -> set[str]:
    """The local addresses listening on a TCP port (from /proc/net/tcp and tcp6)."""
    out = set()
    for name in ("/proc/net/tcp", "/proc/net/tcp6"):
        try:
            lines = open(name).read().splitlines()[1:]
        except OSError:
            continue
        for line in lines:
            local, state = line.split()[1], line.split()[3]
            addr, p = local.split(":")
            if state == "0A" and int(p, 16) == port:
                out.add(addr)
    return out


@pytest.mark.slow
def test_live_server_serves_every_channel_on_loopback_to_a_foxglove_websocket_client(script_path):
    from websockets.sync.client import connect

    chunks = synthesize(load_script(script_path)).chunks
    server = LiveServer(port=0)
    tap = FoxgloveTap(None, server, rate_hz=15)
    try:
        assert server.url.startswith("ws://127.0.0.1:")
        assert listening_addresses(server.port) == {"0100007F"}  # 127.0.0.1 only
        with connect(server.url, subprotocols=SUBPROTOCOLS, open_timeout=10) as ws:
            assert ws.subprotocol in SUBPROTOCOLS
            channels = {}
            deadline = time.monotonic() + 10
            while len(channels) < 5 and time.monotonic() < deadline:
                msg = json.loads(ws.recv(timeout=5))
                if msg["op"] == "advertise":
                    channels.update({c["topic"]: c for c in msg["channels"]})
            assert set(channels) == {T.RAW_TOPIC, T.SAMPLES_TOPIC, T.BOARD_TOPIC, ATTITUDE_TOPIC, SCENE_TOPIC}
            for c in channels.values():
                assert c["encoding"] in WELL_KNOWN and c["schemaName"] and c["schema"]
            subs = {i + 1: topic for i, topic in enumerate(sorted(channels))}
            ws.send(json.dumps({"op": "subscribe", "subscriptions": [
                {"id": i, "channelId": channels[topic]["id"]} for i, topic in subs.items()]}))
            time.sleep(0.5)  # the subscription reaches the server before anything is logged
            feed(tap, chunks[:200])
            got: dict = {}
            deadline = time.monotonic() + 15
            while time.monotonic() < deadline and not (set(got) >= set(channels) and len(got[T.RAW_TOPIC]) == 200):
                data = ws.recv(timeout=5)
                if isinstance(data, str):
                    continue
                op, sub, log_ns = struct.unpack_from("<BIQ", data)
                assert op == 1  # MessageData
                got.setdefault(subs[sub], []).append((log_ns, data[13:]))
    finally:
        tap.close()
    assert b"".join(T.decode_serial_chunk(d) for _, d in got[T.RAW_TOPIC]) == b"".join(c for _, c in chunks[:200])
    assert [t for t, _ in got[T.RAW_TOPIC]] == [t for t, _ in chunks[:200]]
    validator = jsonschema.Draft202012Validator(json.loads(channels[T.SAMPLES_TOPIC]["schema"]))
    for _, d in got[T.SAMPLES_TOPIC]:
        validator.validate(json.loads(d))
    from foxglove_schemas_protobuf.FrameTransform_pb2 import FrameTransform
    from foxglove_schemas_protobuf.SceneUpdate_pb2 import SceneUpdate

    tf = FrameTransform.FromString(got[ATTITUDE_TOPIC][0][1])
    assert tf.child_frame_id == BOARD_FRAME
    update = SceneUpdate.FromString(got[SCENE_TOPIC][0][1])
    assert [e.id for e in update.entities] == ["level", "droplets"]
    assert len(update.entities[1].triangles[0].points) == 12


def test_run_help_names_the_foxglove_options():
    from tests.rig.conftest import CLI

    res = subprocess.run([str(CLI), "run", "--help"], capture_output=True, text=True, timeout=60)
    assert res.returncode == 0 and "--foxglove" in res.stdout and "--foxglove-port" in res.stdout
    assert "127.0.0.1" in res.stdout


@pytest.mark.slow
@pytest.mark.timeout(3600)  # the World's numba kernels compile on first use: many minutes on a loaded machine
def test_run_record_gives_a_trace_that_opens_in_foxglove_with_the_3d_scene(tmp_path, trace_path):
    """The whole run (World, surface, headless render): the recorded trace has every channel, the
    attitude and the scene at 15 Hz of device time, the droplet's mesh in it, the raw bytes exact."""
    import os

    from tests.rig.conftest import run_cli

    out = tmp_path / "rec.mcap"
    res = run_cli("run", "--trace", trace_path, "--headless", "--out", tmp_path / "o", "--record", out,
                  "--duration", "2", "--quiet", timeout=1800, env=dict(os.environ, DROPLET_HEADLESS="1"))
    assert res.returncode == 0, res.stderr
    got = check_all_channels(out)
    assert T.read_trace(out).raw_bytes == T.read_trace(trace_path).raw_bytes[:len(T.read_trace(out).raw_bytes)]
    assert 2 * 15 - 1 <= len(got[ATTITUDE_TOPIC]) == len(got[SCENE_TOPIC]) <= 2 * 15 + 2
    _, update = got[SCENE_TOPIC][-1]
    drops = next(e for e in update.entities if e.id == "droplets")
    assert drops.triangles and len(drops.triangles[0].indices) > 100
