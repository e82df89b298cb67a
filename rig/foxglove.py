"""The rig in Foxglove: the board's attitude and the 3D scene in a trace, and a live WebSocket server.

`FoxgloveTap` sits between the link and the trace writer (its `raw_sink`) and on the daemon's
frames (`Session.on_state`). A `droplet-rig run --record` gets two more channels, in Foxglove's own
protobuf schemas (`foxglove-schemas-protobuf`):

- `/rig/attitude` `foxglove.FrameTransform` from the fixed frame `level` (gravity along -z) to the
  frame `board`: the shortest rotation taking the board's gravity vector onto -z (the yaw about
  the vertical is not observable from gravity: it is left at zero);
- `/rig/scene`    `foxglove.SceneUpdate` in the frame `board` (the level lies on the board): entity
  `level` with one cube per solid of `sim.scene`, entity `droplets` with one triangle list per
  droplet mesh of `World.meshes()`, both replaced at each update.

Both at `rate_hz` (default 15) of device time, stamped with the receive time of the last sample the
world has taken, the clock of `/rig/samples`' log time, so the 3D and plot panels play together.

`LiveServer` serves the same channels (the trace's own and these) over Foxglove's WebSocket
protocol (`foxglove-sdk`'s server) on 127.0.0.1 only, each message as the trace has it.
"""
from __future__ import annotations

import json
import threading
import time
from bisect import bisect_right

import numpy as np
from foxglove_schemas_protobuf.FrameTransform_pb2 import FrameTransform
from foxglove_schemas_protobuf.SceneUpdate_pb2 import SceneUpdate
from foxglove_schemas_protobuf.TriangleListPrimitive_pb2 import TriangleListPrimitive

from rig import protocol as P
from rig import trace as T
from rig.daemon import RESTART_GAP_US

ATTITUDE_TOPIC = "/rig/attitude"
SCENE_TOPIC = "/rig/scene"
LEVEL_FRAME = "level"
BOARD_FRAME = "board"
DEFAULT_RATE_HZ = 15.0
DEFAULT_PORT = 8765
HOST = "127.0.0.1"  # the live server listens on loopback only
WATER_RGBA = (0.25, 0.55, 0.95, 0.8)
_TIME_MAP_KEEP = 1 << 16  # (device time, receive time) pairs kept for stamping frames

# topic -> (message encoding, schema name, schema encoding, schema data): every channel either sink gets
CHANNELS = {
    T.RAW_TOPIC: ("protobuf", "rig.SerialChunk", "protobuf", T.SERIAL_CHUNK_SCHEMA),
    T.SAMPLES_TOPIC: ("json", "rig.TiltSample", "jsonschema", json.dumps(T.SAMPLE_SCHEMA).encode()),
    T.BOARD_TOPIC: ("json", "rig.BoardFrame", "jsonschema", json.dumps(T.BOARD_SCHEMA).encode()),
    ATTITUDE_TOPIC: ("protobuf", "foxglove.FrameTransform", "protobuf",
                     T.file_descriptor_set(FrameTransform.DESCRIPTOR)),
    SCENE_TOPIC: ("protobuf", "foxglove.SceneUpdate", "protobuf", T.file_descriptor_set(SceneUpdate.DESCRIPTOR)),
}
TRACE_EXTRA_TOPICS = (ATTITUDE_TOPIC, SCENE_TOPIC)  # what a TraceWriter does not write itself


# --- geometry ---------------------------------------------------------------------------------
def quaternion_from_matrix(r: np.ndarray) -> tuple[float, float, float, float]:
    """(x, y, z, w) of a rotation matrix (Shepperd's method), w >= 0."""
    r = np.asarray(r, dtype=np.float64)
    tr = r[0, 0] + r[1, 1] + r[2, 2]
    if tr > 0:
        s = 2.0 * np.sqrt(tr + 1.0)
        q = ((r[2, 1] - r[1, 2]) / s, (r[0, 2] - r[2, 0]) / s, (r[1, 0] - r[0, 1]) / s, 0.25 * s)
    elif r[0, 0] > r[1, 1] and r[0, 0] > r[2, 2]:
        s = 2.0 * np.sqrt(1.0 + r[0, 0] - r[1, 1] - r[2, 2])
        q = (0.25 * s, (r[0, 1] + r[1, 0]) / s, (r[0, 2] + r[2, 0]) / s, (r[2, 1] - r[1, 2]) / s)
    elif r[1, 1] > r[2, 2]:
        s = 2.0 * np.sqrt(1.0 + r[1, 1] - r[0, 0] - r[2, 2])
        q = ((r[0, 1] + r[1, 0]) / s, 0.25 * s, (r[1, 2] + r[2, 1]) / s, (r[0, 2] - r[2, 0]) / s)
    else:
        s = 2.0 * np.sqrt(1.0 + r[2, 2] - r[0, 0] - r[1, 1])
        q = ((r[0, 2] + r[2, 0]) / s, (r[1, 2] + r[2, 1]) / s, 0.25 * s, (r[1, 0] - r[0, 1]) / s)
    q = np.array(q) / np.linalg.norm(q)
    return tuple(float(v) for v in (q if q[3] >= 0 else -q))


def attitude_quaternion(gravity_board) -> tuple[float, float, float, float]:
    """(x, y, z, w) of the board's attitude in the level frame: the shortest rotation taking the
    gravity direction measured in the board frame onto the level frame's down (0, 0, -1), so that
    p_level = R p_board. A board upside down (gravity +z) turns half a turn about x."""
    g = np.asarray(gravity_board, dtype=np.float64).reshape(3)
    g = g / np.linalg.norm(g)
    down = np.array([0.0, 0.0, -1.0])
    axis = np.cross(g, down)
    w = 1.0 + float(g @ down)
    if w < 1e-9:  # opposite vectors: any axis perpendicular to z
        return (1.0, 0.0, 0.0, 0.0)
    q = np.array([*axis, w])
    q /= np.linalg.norm(q)
    return tuple(float(v) for v in q)


def _stamp(msg, t_ns: int) -> None:
    msg.seconds, msg.nanos = divmod(int(t_ns), 1_000_000_000)


def frame_transform(gravity_board, t_ns: int) -> bytes:
    """A foxglove.FrameTransform level -> board from the gravity vector in the board frame."""
    msg = FrameTransform(parent_frame_id=LEVEL_FRAME, child_frame_id=BOARD_FRAME)
    _stamp(msg.timestamp, t_ns)
    msg.rotation.x, msg.rotation.y, msg.rotation.z, msg.rotation.w = attitude_quaternion(gravity_board)
    return msg.SerializeToString()


def _varint(n: int) -> bytes:
    out = bytearray()
    while True:
        b = n & 0x7F
        n >>= 7
        if n:
            out.append(b | 0x80)
        else:
            out.append(b)
            return bytes(out)


_POINT = np.dtype([("tag", "u1"), ("len", "u1"), ("tx", "u1"), ("x", "<f8"), ("ty", "u1"), ("y", "<f8"),
                   ("tz", "u1"), ("z", "<f8")])


def triangle_list(vertices: np.ndarray, triangles: np.ndarray, rgba) -> TriangleListPrimitive:
    """A foxglove.TriangleListPrimitive of an indexed mesh. The repeated Point3 points and the
    packed fixed32 indices are encoded with numpy (a few thousand vertices per frame), then parsed
    into the message: the result is the message the protobuf library would have built."""
    v = np.asarray(vertices, dtype=np.float64).reshape(-1, 3)
    pts = np.zeros(len(v), dtype=_POINT)
    pts["tag"], pts["len"] = 0x12, 27  # field 2 (points), length-delimited Point3 of 3 doubles
    pts["tx"], pts["ty"], pts["tz"] = 0x09, 0x11, 0x19
    pts["x"], pts["y"], pts["z"] = v[:, 0], v[:, 1], v[:, 2]
    idx = np.ascontiguousarray(triangles, dtype="<u4").reshape(-1).tobytes()
    body = pts.tobytes() + (b"\x2a" + _varint(len(idx)) + idx if idx else b"")
    prim = TriangleListPrimitive()
    prim.MergeFromString(body)
    prim.pose.orientation.w = 1.0
    prim.color.r, prim.color.g, prim.color.b, prim.color.a = rgba
    return prim


def scene_update(scene, meshes, t_ns: int) -> bytes:
    """A foxglove.SceneUpdate of the level's solids (cubes) and the droplets (triangle lists), in
    the board frame; each entity replaces the one of the same id."""
    msg = SceneUpdate()
    level = msg.entities.add(frame_id=BOARD_FRAME, id="level", frame_locked=True)
    _stamp(level.timestamp, t_ns)
    level.metadata.add(key="scene", value=str(scene.name))
    for solid in scene.solids:
        cube = level.cubes.add()
        cube.pose.position.x, cube.pose.position.y, cube.pose.position.z = (float(c) for c in solid.center)
        o = cube.pose.orientation
        o.x, o.y, o.z, o.w = quaternion_from_matrix(solid.rotation)
        cube.size.x, cube.size.y, cube.size.z = (2.0 * float(h) for h in solid.half_extents)
        cube.color.r, cube.color.g, cube.color.b = (float(c) for c in solid.color)
        cube.color.a = 1.0
    drops = msg.entities.add(frame_id=BOARD_FRAME, id="droplets", frame_locked=True)
    _stamp(drops.timestamp, t_ns)
    for name, mesh in meshes:
        drops.metadata.add(key=f"droplet {len(drops.triangles)}", value=str(name))
        drops.triangles.append(triangle_list(mesh.vertices, mesh.triangles, WATER_RGBA))
    return msg.SerializeToString()


# --- live server ------------------------------------------------------------------------------
class LiveServer:
    """foxglove-sdk's WebSocket server on 127.0.0.1:port (0: any free port), in its own context,
    with the channels of CHANNELS; `log(topic, data, log_ns)` sends a message as the trace has it."""

    def __init__(self, port: int = DEFAULT_PORT, name: str = "droplet-rig"):
        import foxglove

        from rig.errors import BadInput

        self._context = foxglove.Context()
        try:
            self._server = foxglove.start_server(name=name, host=HOST, port=port, context=self._context)
        except Exception as exc:  # noqa: BLE001 - the SDK raises its own error types for a busy port
            raise BadInput(f"--foxglove-port {port}: cannot serve on {HOST}:{port}: {exc}") from None
        self._channels = {
            topic: foxglove.Channel(topic, message_encoding=enc,
                                    schema=foxglove.Schema(name=name_, encoding=schema_enc, data=data),
                                    context=self._context)
            for topic, (enc, name_, schema_enc, data) in CHANNELS.items()}

    @property
    def port(self) -> int:
        return self._server.port

    @property
    def url(self) -> str:
        return f"ws://{HOST}:{self.port}"

    def log(self, topic: str, data: bytes, log_ns: int) -> None:
        self._channels[topic].log(data, log_time=int(log_ns))

    def log_chunk(self, data: bytes, recv_ns: int, frames: list) -> None:
        """A chunk as received and its decoded frames, as TraceWriter writes them."""
        self.log(T.RAW_TOPIC, T.encode_serial_chunk(data, recv_ns), recv_ns)
        for frame in frames:
            if isinstance(frame, P.Sample):
                self.log(T.SAMPLES_TOPIC, json.dumps(T.sample_json(frame)).encode(), recv_ns)
            elif not isinstance(frame, P.Command):
                self.log(T.BOARD_TOPIC, json.dumps(T.frame_json(frame)).encode(), recv_ns)

    def close(self) -> None:
        self._server.stop()


# --- the tap -----------------------------------------------------------------------------------
class FoxgloveTap:
    """Feeds a trace writer and/or a live server: `raw_sink(data, recv_ns)` on the link's reader
    thread, `on_state(session, state)` on each frame the daemon makes (see the module docstring)."""

    def __init__(self, writer=None, server: LiveServer | None = None, rate_hz: float = DEFAULT_RATE_HZ):
        self.writer = writer
        self.server = server
        self.period_us = int(round(1e6 / rate_hz))
        self._decoder = P.Decoder() if writer is None else None
        self._channels = {}
        if writer is not None:
            self._channels = {topic: writer.add_channel(topic, *CHANNELS[topic]) for topic in TRACE_EXTRA_TOPICS}
        self._lock = threading.Lock()
        self._times: list[int] = []      # device times (us, rebased as the daemon does) of samples,
        self._recv: list[int] = []       # and the receive times (ns) of their chunks
        self._last_t: int | None = None  # last device time seen (raw), for the restart rebase
        self._offset = 0
        self._next_us: int | None = None
        self.updates = 0

    def raw_sink(self, data: bytes, recv_ns: int) -> list:
        frames = self.writer.write_chunk(data, recv_ns) if self.writer is not None else self._decoder.feed(data)
        if self.server is not None:
            self.server.log_chunk(bytes(data), recv_ns, frames)
        with self._lock:
            for frame in frames:
                if isinstance(frame, P.Sample):
                    self._note(frame.t_us, recv_ns)
        return frames

    def _note(self, t_us: int, recv_ns: int) -> None:
        t = t_us + self._offset
        if self._last_t is not None and t <= self._last_t:  # a board restart: as Session._take
            self._offset += self._last_t + RESTART_GAP_US - t
            t = t_us + self._offset
        self._last_t = t
        self._times.append(t)
        self._recv.append(recv_ns)
        if len(self._times) > 2 * _TIME_MAP_KEEP:
            del self._times[:_TIME_MAP_KEEP], self._recv[:_TIME_MAP_KEEP]

    def receive_ns(self, t_us: int | None) -> int:
        """The receive time of the last sample at or before device time t_us (now if unknown)."""
        with self._lock:
            i = bisect_right(self._times, t_us) if t_us is not None else 0
            return self._recv[i - 1] if i else time.time_ns()

    def on_state(self, session, state) -> None:
        """A frame of the daemon: the attitude and the scene, if rate_hz's period has passed."""
        t_us = session.world.t_us
        if t_us is None or (self._next_us is not None and t_us < self._next_us):
            return
        if self._next_us is None or t_us - self._next_us >= self.period_us:
            self._next_us = t_us  # the first frame, or one after a gap: the grid starts again here
        self._next_us += self.period_us  # else on the grid: rate_hz on average whatever the frame rate
        t_ns = self.receive_ns(t_us)
        messages = ((ATTITUDE_TOPIC, frame_transform(state.gravity_board, t_ns)),
                    (SCENE_TOPIC, scene_update(state.scene, state.meshes, t_ns)))
        for topic, data in messages:
            if self.writer is not None:
                self.writer.write_message(self._channels[topic], t_ns, data, t_us * 1000)
            if self.server is not None:
                self.server.log(topic, data, t_ns)
        self.updates += 1

    def close(self) -> None:
        if self.server is not None:
            self.server.close()
