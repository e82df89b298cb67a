"""Tilt traces in MCAP: record raw serial chunks and decoded frames; read them back tolerantly.

Channels (every one in a well-known MCAP encoding with a schema, so Foxglove opens each):
- `/rig/raw`      every chunk exactly as received, as a protobuf `rig.SerialChunk` (the bytes and
                  their receive time), log_time = receive time in ns. Traces written before
                  `rig.SerialChunk` carry the bare bytes (`application/octet-stream`, no schema):
                  `read_trace` reads both.
- `/rig/samples`  decoded SAMPLEs as JSON (with a JSON schema, so Foxglove plots them);
                  log_time = receive time of the chunk that completed the frame,
                  publish_time = unwrapped device time in ns.
- `/rig/board`    decoded HELLO / STATUS / ACK frames as JSON with a "type" field (jsonschema
                  `rig.BoardFrame`).
- `/rig/tx`       every chunk the host sent to the board, exactly as sent (a `rig.SerialChunk`, as
                  `/rig/raw`), log_time = send time in ns: the wake-up byte, commands.
- `/rig/commands` the COMMAND frames among them, decoded, as JSON with a "type" field (jsonschema
                  `rig.Command`).
- `/rig/link`     the port lost and back (unplugged and plugged in again), as JSON (jsonschema
                  `rig.LinkEvent`): the gap, the bytes of the unfinished frame the link dropped
                  when the port went, and the bytes a reopened port sent before its HELLO proved it
                  to be the board (hex; fed to nothing, kept so the trace holds every byte
                  received). A replay drops the same unfinished frames (`TraceData.fed_raw`), so
                  it feeds its decoder what the live link fed it.
- more channels through `add_channel` / `write_message` (`rig.foxglove` adds the board's attitude
  and the 3D scene of a `run --record`).
Metadata records: `rig` (port, baud, tool version, date, source; the host name only when asked
for, `meta=("host",)` / `--meta host`), `hello` (the board's first HELLO) and, on a clean close,
`decoder` (the decoder's counters).

Crash safety: small zstd chunks, flushed to the OS at least every `flush_interval_s`; the reader
stops at the first broken record, so a file cut by kill -9 yields everything up to its last
complete chunk, and `TraceData.recovery` says how much that was.
"""
from __future__ import annotations

import csv
import datetime as _dt
import json
import math
import os
import platform
import socket
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path

from google.protobuf import descriptor_pb2, descriptor_pool, message_factory, timestamp_pb2
from mcap.exceptions import EndOfFile
from mcap.records import Channel, Chunk, Footer, Message, Metadata
from mcap.stream_reader import StreamReader, breakup_chunk
from mcap.writer import CompressionType, Writer

from rig import __version__, validate
from rig import protocol as P
from rig.errors import BadInput

RAW_TOPIC = "/rig/raw"
SAMPLES_TOPIC = "/rig/samples"
BOARD_TOPIC = "/rig/board"
TX_TOPIC = "/rig/tx"
COMMANDS_TOPIC = "/rig/commands"
LINK_TOPIC = "/rig/link"
MCAP_MAGIC = b"\x89MCAP0\r\n"
# Peak memory per byte of trace file when it is read and summarized (`inspect`): tracemalloc gave
# 8.8 on a 2.2 MB synthesized trace (120 s at 200 Hz); 12 leaves room.
TRACE_MEMORY_PER_BYTE = 12

SAMPLE_SCHEMA = {
    "title": "rig.TiltSample",
    "type": "object",
    "properties": {
        "seq": {"type": "integer"},
        "t_us": {"type": "integer", "description": "device time, microseconds, unwrapped"},
        "gravity": {"type": "object", "description": "unit vector down, board frame",
                    "properties": {k: {"type": "number"} for k in "xyz"}},
        "gravity_q14": {"type": "array", "items": {"type": "integer"}},
        "pitch_deg": {"type": "number"},
        "roll_deg": {"type": "number"},
        "accel": {"type": "array", "items": {"type": "integer"}, "description": "raw counts, 8192/g"},
        "gyro": {"type": "array", "items": {"type": "integer"}, "description": "raw counts, 65.5/(deg/s)"},
        "flags": {"type": "integer"},
    },
}


def _frame_schema(title: str, classes) -> dict:
    """A JSON schema of frame_json() dicts of these protocol frame classes (one "type" each)."""
    kinds = {"int": "integer", "str": "string", "bool": "boolean", "float": "number"}
    props: dict = {"type": {"type": "string", "enum": [c.__name__.upper() for c in classes]}}
    for cls in classes:
        for f in cls.__dataclass_fields__.values():
            props[f.name] = {"type": kinds.get(str(f.type), "number")}
    return {"title": title, "type": "object", "properties": props, "required": ["type"],
            "additionalProperties": False}


BOARD_SCHEMA = _frame_schema("rig.BoardFrame", (P.Hello, P.Status, P.Ack))
COMMAND_SCHEMA = _frame_schema("rig.Command", (P.Command,))
LINK_EVENT_SCHEMA = {
    "title": "rig.LinkEvent",
    "type": "object",
    "properties": {
        "event": {"type": "string", "enum": ["lost", "back"]},
        "error": {"type": "string", "description": "lost: why the port went"},
        "bytes_read": {"type": "integer", "description": "lost: bytes read from the port until then"},
        "partial_frame_bytes": {"type": "integer",
                                "description": "lost: bytes of an unfinished frame dropped (the last raw bytes before)"},
        "gap_s": {"type": ["number", "null"], "description": "back: host seconds since the port was lost"},
        "connects": {"type": "integer"},
        "unverified_bytes": {"type": "integer", "description": "back: bytes read before the board's HELLO, not fed"},
        "unverified": {"type": "string", "description": "back: those bytes (the first MiB), hex"},
    },
}
RAW_ENCODING_OLD = "application/octet-stream"  # /rig/raw and /rig/tx before rig.SerialChunk


def file_descriptor_set(descriptor) -> bytes:
    """The serialized FileDescriptorSet of a protobuf message descriptor and all it imports (the
    schema data of an MCAP `protobuf` channel)."""
    out = descriptor_pb2.FileDescriptorSet()
    seen: set[str] = set()

    def add(fd) -> None:
        for dep in fd.dependencies:
            if dep.name not in seen:
                seen.add(dep.name)
                add(dep)
        fd.CopyToProto(out.file.add())

    add(descriptor.file)
    return out.SerializeToString()


def _serial_chunk_class():
    """rig.SerialChunk { google.protobuf.Timestamp timestamp = 1; bytes data = 2; }, built here
    (no protoc): bytes on the serial line and when they were received (or sent)."""
    fdp = descriptor_pb2.FileDescriptorProto(name="rig/SerialChunk.proto", package="rig", syntax="proto3",
                                             dependency=["google/protobuf/timestamp.proto"])
    msg = fdp.message_type.add(name="SerialChunk")
    F = descriptor_pb2.FieldDescriptorProto
    msg.field.add(name="timestamp", number=1, type=F.TYPE_MESSAGE, label=F.LABEL_OPTIONAL,
                  type_name=".google.protobuf.Timestamp")
    msg.field.add(name="data", number=2, type=F.TYPE_BYTES, label=F.LABEL_OPTIONAL)
    pool = descriptor_pool.DescriptorPool()
    pool.AddSerializedFile(timestamp_pb2.DESCRIPTOR.serialized_pb)
    pool.AddSerializedFile(fdp.SerializeToString())
    return message_factory.GetMessageClass(pool.FindMessageTypeByName("rig.SerialChunk"))


SerialChunk = _serial_chunk_class()
SERIAL_CHUNK_SCHEMA = file_descriptor_set(SerialChunk.DESCRIPTOR)


def encode_serial_chunk(data: bytes, t_ns: int) -> bytes:
    """A `rig.SerialChunk` message: the bytes and their time (ns since the epoch)."""
    msg = SerialChunk(data=data)
    msg.timestamp.seconds, msg.timestamp.nanos = divmod(int(t_ns), 1_000_000_000)
    return msg.SerializeToString()


def decode_serial_chunk(payload: bytes) -> bytes:
    """The bytes of a `rig.SerialChunk` message."""
    return SerialChunk.FromString(payload).data


def sample_json(s: P.Sample) -> dict:
    """JSON-ready dict of a sample (the `/rig/samples` message)."""
    gx, gy, gz = s.gravity
    return {"seq": s.seq, "t_us": s.t_us, "gravity": {"x": gx, "y": gy, "z": gz},
            "gravity_q14": list(s.gravity_q14), "pitch_deg": math.degrees(s.pitch),
            "roll_deg": math.degrees(s.roll), "accel": list(s.accel), "gyro": list(s.gyro), "flags": s.flags}


def frame_json(frame) -> dict:
    """JSON-ready dict of a HELLO / STATUS / ACK / COMMAND frame, with its "type"."""
    d = {"type": type(frame).__name__.upper()}
    d.update({k: getattr(frame, k) for k in frame.__dataclass_fields__})
    return d


def _now_ns() -> int:
    return time.time_ns()


class TraceWriter:
    """Writes a trace: `write_chunk(data, recv_ns)` records raw bytes and their decoded frames.

    Use as a context manager, or call `close()`; a process killed without closing leaves a file
    that `read_trace` still reads up to the last flushed chunk.
    """

    def __init__(self, path, *, port: str = "", baud: int = 0, source: str = "serial",
                 extra: dict | None = None, chunk_size: int = 8192, flush_interval_s: float = 0.2,
                 meta=()):
        self.path = Path(path)
        try:
            self._file = open(self.path, "wb")
        except OSError as exc:
            raise BadInput(f"{self.path}: cannot write: {exc.strerror}") from None
        self._writer = Writer(self._file, chunk_size=chunk_size, compression=CompressionType.ZSTD)
        self._writer.start(profile="", library=f"droplet-rig/{__version__}")
        chunk_schema = self._writer.register_schema("rig.SerialChunk", "protobuf", SERIAL_CHUNK_SCHEMA)
        self._raw = self._writer.register_channel(RAW_TOPIC, "protobuf", chunk_schema)
        schema = self._writer.register_schema("rig.TiltSample", "jsonschema", json.dumps(SAMPLE_SCHEMA).encode())
        self._samples = self._writer.register_channel(SAMPLES_TOPIC, "json", schema)
        board = self._writer.register_schema("rig.BoardFrame", "jsonschema", json.dumps(BOARD_SCHEMA).encode())
        self._board = self._writer.register_channel(BOARD_TOPIC, "json", board)
        self._tx = self._writer.register_channel(TX_TOPIC, "protobuf", chunk_schema)
        command = self._writer.register_schema("rig.Command", "jsonschema", json.dumps(COMMAND_SCHEMA).encode())
        self._commands = self._writer.register_channel(COMMANDS_TOPIC, "json", command)
        link = self._writer.register_schema("rig.LinkEvent", "jsonschema", json.dumps(LINK_EVENT_SCHEMA).encode())
        self._link = self._writer.register_channel(LINK_TOPIC, "json", link)
        self.link_events = 0
        self._extra_seq: dict[int, int] = {}
        self._tx_decoder = P.Decoder()
        self.sent_bytes = 0
        self.commands_sent = 0
        info = {"port": str(port), "baud": str(baud),
                "tool_version": f"droplet-rig {__version__}", "python": platform.python_version(),
                "date": _dt.datetime.now(_dt.UTC).isoformat(timespec="seconds"), "source": source}
        if "host" in meta:  # asked for (--meta host): a shared trace carries no host name otherwise
            info["host"] = socket.gethostname()
        info.update({k: str(v) for k, v in (extra or {}).items()})
        self._writer.add_metadata("rig", info)
        self.decoder = P.Decoder()
        self.hello: P.Hello | None = None
        self.chunks = 0
        self.raw_bytes = 0
        self._seq = 0
        self._flush_interval = flush_interval_s
        self._last_flush = time.monotonic()
        self._file.flush()
        self._closed = False
        self._lock = threading.Lock()

    def write_chunk(self, data: bytes, recv_ns: int | None = None) -> list:
        """Record one chunk as received (receive time in ns, default now); returns its frames."""
        if not data:
            return []
        recv_ns = _now_ns() if recv_ns is None else int(recv_ns)
        data = bytes(data)
        with self._lock:
            frames = self._write_locked(data, recv_ns)
            if time.monotonic() - self._last_flush >= self._flush_interval:
                self._flush_locked()
        return frames

    def _write_locked(self, data: bytes, recv_ns: int) -> list:
        w = self._writer
        w.add_message(self._raw, recv_ns, encode_serial_chunk(data, recv_ns), recv_ns, self.chunks)
        self.chunks += 1
        self.raw_bytes += len(data)
        frames = self.decoder.feed(data)
        for frame in frames:
            self._seq += 1
            if isinstance(frame, P.Sample):
                w.add_message(self._samples, recv_ns, json.dumps(sample_json(frame)).encode(),
                              frame.t_us * 1000, self._seq)
            else:
                if isinstance(frame, P.Hello) and self.hello is None:
                    self.hello = frame
                    w.add_metadata("hello", {k: str(v) for k, v in frame_json(frame).items()})
                w.add_message(self._board, recv_ns, json.dumps(frame_json(frame)).encode(), recv_ns, self._seq)
        return frames

    def write_sent(self, data: bytes, send_ns: int | None = None) -> list:
        """Record bytes the host sent to the board (send time in ns, default now); returns the
        COMMAND frames among them."""
        if not data:
            return []
        send_ns = _now_ns() if send_ns is None else int(send_ns)
        data = bytes(data)
        with self._lock:
            self._writer.add_message(self._tx, send_ns, encode_serial_chunk(data, send_ns), send_ns, self.sent_bytes)
            self.sent_bytes += len(data)
            commands = [f for f in self._tx_decoder.feed(data) if isinstance(f, P.Command)]
            for frame in commands:
                self.commands_sent += 1
                self._writer.add_message(self._commands, send_ns, json.dumps(frame_json(frame)).encode(),
                                         send_ns, self.commands_sent)
            self._flush_locked()  # what was sent is on disk at once: it is rare and explains what follows
        return commands

    def write_link_event(self, event: dict, t_ns: int | None = None) -> None:
        """Record the port lost or back (rig.link's event_sink; host wall-clock ns, default now)."""
        t_ns = _now_ns() if t_ns is None else int(t_ns)
        with self._lock:
            if self._closed:
                return
            if event.get("event") == "lost":
                self.decoder.discard_partial()  # as the link's decoder did
            self.link_events += 1
            self._writer.add_message(self._link, t_ns, json.dumps(event).encode(), t_ns, self.link_events)
            self._flush_locked()

    def add_channel(self, topic: str, message_encoding: str, schema_name: str, schema_encoding: str,
                    schema_data: bytes) -> int:
        """Register one more channel (with its schema); returns its id for `write_message`."""
        with self._lock:
            schema = self._writer.register_schema(schema_name, schema_encoding, schema_data)
            channel = self._writer.register_channel(topic, message_encoding, schema)
            self._extra_seq[channel] = 0
            return channel

    def write_message(self, channel: int, log_ns: int, data: bytes, publish_ns: int | None = None) -> None:
        """Record one message on a channel of `add_channel` (flushed like the raw chunks)."""
        with self._lock:
            if self._closed:
                return
            self._extra_seq[channel] += 1
            self._writer.add_message(channel, int(log_ns), data, int(log_ns if publish_ns is None else publish_ns),
                                     self._extra_seq[channel])
            if time.monotonic() - self._last_flush >= self._flush_interval:
                self._flush_locked()

    def flush(self) -> None:
        """Close the chunk in progress and hand everything to the OS (survives kill -9)."""
        with self._lock:
            self._flush_locked()

    def flush_if_due(self) -> None:
        """Flush if the last flush is older than the flush interval (call it while idle too)."""
        with self._lock:
            if not self._closed and time.monotonic() - self._last_flush >= self._flush_interval:
                self._flush_locked()

    def _flush_locked(self) -> None:
        self._writer.flush()
        self._last_flush = time.monotonic()

    def close(self) -> None:
        """Write the decoder counters, the index and the footer; close the file."""
        with self._lock:
            if self._closed:
                return
            self._closed = True
            self._writer.add_metadata("decoder", {k: str(v) for k, v in self.decoder.stats.as_dict().items()})
            self._writer.finish()
            self._file.close()

    def __enter__(self) -> TraceWriter:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


@dataclass
class Recovery:
    """How much of a trace file was readable."""

    file_bytes: int
    good_bytes: int          # bytes up to the end of the last record read
    complete: bool           # footer reached
    problem: str = ""        # why reading stopped early ("" when complete)

    def describe(self) -> str:
        if self.complete:
            return f"complete ({self.file_bytes} bytes)"
        pct = 100.0 * self.good_bytes / self.file_bytes if self.file_bytes else 0.0
        return (f"incomplete: recovered the first {self.good_bytes} of {self.file_bytes} bytes "
                f"({pct:.1f}%); stopped at byte {self.good_bytes}: {self.problem}")


@dataclass
class TraceData:
    """What `read_trace` recovered: raw chunks (recv_ns, bytes), metadata, message counts."""

    path: Path
    raw: list[tuple[int, bytes]] = field(default_factory=list)
    metadata: dict[str, dict] = field(default_factory=dict)
    topic_counts: dict[str, int] = field(default_factory=dict)
    samples_json: list[dict] = field(default_factory=list)
    sent: list[tuple[int, bytes]] = field(default_factory=list)  # (send_ns, bytes) the host sent
    commands_json: list[dict] = field(default_factory=list)      # the COMMAND frames among them
    # (log_ns, raw chunks before it, event dict) of each /rig/link message
    link_events: list[tuple[int, int, dict]] = field(default_factory=list)
    recovery: Recovery | None = None

    @property
    def raw_bytes(self) -> bytes:
        """All raw bytes in order."""
        return b"".join(data for _, data in self.raw)

    def fed_raw(self) -> list[tuple[int, bytes]]:
        """The raw chunks as the live link fed its decoder: without the unfinished frame it dropped
        each time the port was lost (the last `partial_frame_bytes` bytes before each "lost")."""
        chunks = [[t, d] for t, d in self.raw]
        for _, before, event in self.link_events:
            cut = event.get("partial_frame_bytes") if event.get("event") == "lost" else 0
            cut = cut if isinstance(cut, int) and cut > 0 else 0  # a hand-made trace may hold anything
            i = before - 1
            while cut > 0 and i >= 0:
                n = min(cut, len(chunks[i][1]))
                chunks[i][1] = chunks[i][1][:len(chunks[i][1]) - n]
                cut -= n
                i -= 1
        return [(t, d) for t, d in chunks if d]


class _PositionedFile:
    """A read-only file wrapper that knows how far has been consumed."""

    def __init__(self, f):
        self._f = f
        self.pos = 0

    def read(self, n: int = -1) -> bytes:
        data = self._f.read(n)
        self.pos += len(data)
        return data


def read_trace(path, *, load_samples: bool = False) -> TraceData:
    """Read a trace tolerantly: everything up to the first broken record.

    BadInput if the file is missing or not an MCAP at all; a file cut short or corrupt later on is
    returned with `recovery.complete == False`.
    """
    p = Path(path)
    try:
        f = open(p, "rb")
    except FileNotFoundError:
        raise BadInput(f"{p}: no such file") from None
    except IsADirectoryError:
        raise BadInput(f"{p}: is a directory, not a trace") from None
    except OSError as exc:
        raise BadInput(f"{p}: cannot read: {exc.strerror}") from None
    with f:
        size = os.fstat(f.fileno()).st_size
        validate.check_memory(size * TRACE_MEMORY_PER_BYTE, f"{p}: reading a trace of {validate.format_bytes(size)}")
        head = f.read(len(MCAP_MAGIC))
        if head != MCAP_MAGIC:
            raise BadInput(f"{p}: not an MCAP file (bad magic at byte 0)")
        f.seek(0)
        src = _PositionedFile(f)
        data = TraceData(path=p)
        channels: dict[int, tuple[str, str]] = {}  # id -> (topic, message encoding)
        good, complete, problem = 0, False, ""
        reader = StreamReader(src, emit_chunks=True, validate_crcs=True, record_size_limit=64 << 20)
        try:
            for record in reader.records:
                if isinstance(record, Chunk):
                    inner = breakup_chunk(record, validate_crc=True)
                else:
                    inner = [record]
                for rec in inner:
                    _take(rec, data, channels, load_samples)
                good = src.pos
                if isinstance(record, Footer):
                    complete = True
        except Exception as exc:  # noqa: BLE001 - any damage beyond this point: keep what was read
            complete, problem = False, _problem_text(exc, src.pos, size)
        if complete and src.pos < size:
            complete, problem = False, f"{size - src.pos} unexpected bytes after the footer"
        data.recovery = Recovery(file_bytes=size, good_bytes=good, complete=complete, problem=problem)
        return data


def _problem_text(exc: Exception, pos: int, size: int) -> str:
    if isinstance(exc, EndOfFile) or pos >= size:
        return "the file ends inside a record (recording cut short, e.g. killed)"
    return f"corrupt record ({type(exc).__name__}: {exc})"


def _take(rec, data: TraceData, channels: dict, load_samples: bool) -> None:
    if isinstance(rec, Channel):
        channels[rec.id] = (rec.topic, rec.message_encoding)
    elif isinstance(rec, Message):
        topic, encoding = channels.get(rec.channel_id, (f"channel {rec.channel_id}", ""))
        data.topic_counts[topic] = data.topic_counts.get(topic, 0) + 1
        if topic == RAW_TOPIC:
            data.raw.append((rec.log_time, _serial_bytes(rec.data, encoding)))
        elif topic == SAMPLES_TOPIC and load_samples:
            data.samples_json.append(json.loads(rec.data))
        elif topic == TX_TOPIC:
            data.sent.append((rec.log_time, _serial_bytes(rec.data, encoding)))
        elif topic == COMMANDS_TOPIC:
            data.commands_json.append(json.loads(rec.data))
        elif topic == LINK_TOPIC:
            event = json.loads(rec.data)
            if isinstance(event, dict):
                data.link_events.append((rec.log_time, len(data.raw), event))
    elif isinstance(rec, Metadata):
        data.metadata[rec.name] = dict(rec.metadata)


def _serial_bytes(payload: bytes, encoding: str) -> bytes:
    """The serial bytes of a /rig/raw or /rig/tx message: a rig.SerialChunk (protobuf), or the
    bare bytes of a trace written before it."""
    return decode_serial_chunk(payload) if encoding == "protobuf" else bytes(payload)


def decode_raw(raw: list[tuple[int, bytes]]) -> tuple[list, P.DecoderStats]:
    """Decode raw chunks in order: (list of (recv_ns, frame)), decoder stats)."""
    dec = P.Decoder()
    out = []
    for recv_ns, chunk in raw:
        for frame in dec.feed(chunk):
            out.append((recv_ns, frame))
    return out, dec.stats


def summarize(trace: TraceData) -> dict:
    """A JSON-ready summary of a trace: file, recovery, metadata, frames, rates, tilt range, stats."""
    frames, stats = decode_raw(trace.fed_raw())
    samples = [f for _, f in frames if isinstance(f, P.Sample)]
    kinds: dict[str, int] = {}
    for _, f in frames:
        kinds[type(f).__name__.upper()] = kinds.get(type(f).__name__.upper(), 0) + 1
    hello = next((f for _, f in frames if isinstance(f, P.Hello)), None)
    statuses = [f for _, f in frames if isinstance(f, P.Status)]
    out = {
        "file": str(trace.path),
        "complete": trace.recovery.complete,
        "recovery": trace.recovery.describe(),
        "recovered_bytes": trace.recovery.good_bytes,
        "file_bytes": trace.recovery.file_bytes,
        "metadata": trace.metadata.get("rig", {}),
        "hello": frame_json(hello) if hello else None,
        "raw_chunks": len(trace.raw),
        "raw_bytes": sum(len(d) for _, d in trace.raw),
        "topics": trace.topic_counts,
        "port_lost": sum(1 for _, _, e in trace.link_events if e.get("event") == "lost"),
        "frames": kinds,
        "decoder": stats.as_dict(),
        "sensor_lost_reports": sum(1 for s in statuses if s.sensor_lost),
        "host_bytes_sent": sum(len(d) for _, d in trace.sent),
        "commands_sent": [c.get("command") for c in trace.commands_json],
    }
    if trace.raw:
        out["receive_span_s"] = (trace.raw[-1][0] - trace.raw[0][0]) * 1e-9
    if samples:
        t = [s.t_us for s in samples]
        span = (t[-1] - t[0]) * 1e-6
        pitch = [math.degrees(s.pitch) for s in samples]
        roll = [math.degrees(s.roll) for s in samples]
        steps = sorted(b - a for a, b in zip(t, t[1:]))
        out.update({
            "samples": len(samples),
            "device_span_s": span,
            "sample_rate_hz": 1e6 / steps[len(steps) // 2] if steps and steps[len(steps) // 2] > 0 else None,
            "mean_rate_hz": (len(samples) - 1) / span if span > 0 else None,
            "median_step_us": steps[len(steps) // 2] if steps else None,
            "pitch_deg": [min(pitch), max(pitch)],
            "roll_deg": [min(roll), max(roll)],
        })
    return out


def format_summary(s: dict) -> str:
    """Human-readable lines of a summary."""
    lines = [f"trace      {s['file']}", f"file       {s['recovery']}"]
    meta = s["metadata"]
    if meta:
        host = f" on {meta['host']}" if meta.get("host") else ""
        lines.append(f"recorded   {meta.get('date', '?')}{host} from {meta.get('port', '?')} "
                     f"at {meta.get('baud', '?')} baud ({meta.get('tool_version', '?')}, source {meta.get('source', '?')})")
    h = s["hello"]
    if h:
        lines.append(f"board      {h['name'] or '(unnamed)'} firmware {h['fw_major']}.{h['fw_minor']}.{h['fw_patch']}, "
                     f"WHO_AM_I 0x{h['who_am_i']:02x}, {h['rate_hz']} Hz, {h['baud']} baud")
    lines.append(f"raw        {s['raw_chunks']} chunks, {s['raw_bytes']} bytes")
    lines.append("frames     " + (", ".join(f"{k} {v}" for k, v in sorted(s["frames"].items())) or "none"))
    if s.get("samples"):
        lines.append(f"samples    {s['samples']} over {s['device_span_s']:.3f} s device time, "
                     f"{s['sample_rate_hz'] or 0:.1f} Hz (median step {s['median_step_us']} us, "
                     f"mean {s['mean_rate_hz'] or 0:.1f} Hz)")
        lines.append(f"tilt       pitch {s['pitch_deg'][0]:+.1f} .. {s['pitch_deg'][1]:+.1f} deg, "
                     f"roll {s['roll_deg'][0]:+.1f} .. {s['roll_deg'][1]:+.1f} deg")
    d = s["decoder"]
    lines.append("decoder    " + ", ".join(f"{k} {v}" for k, v in d.items()))
    if s.get("host_bytes_sent"):
        names = [P.CommandId(c).name if c in P.CommandId._value2member_map_ else f"0x{c:02x}"
                 for c in s["commands_sent"]]
        lines.append(f"sent       {s['host_bytes_sent']} bytes to the board"
                     + (f", commands {', '.join(names)}" if names else ""))
    if s.get("port_lost"):
        lines.append(f"link       the port was lost {s['port_lost']} times (marked on {LINK_TOPIC})")
    if s["sensor_lost_reports"]:
        lines.append(f"board      {s['sensor_lost_reports']} STATUS reports with SENSOR_LOST")
    return "\n".join(lines)


CSV_COLUMNS = ["t_s", "t_us", "seq", "gravity_x", "gravity_y", "gravity_z", "pitch_deg", "roll_deg",
               "accel_x_counts", "accel_y_counts", "accel_z_counts", "gyro_x_counts", "gyro_y_counts",
               "gyro_z_counts", "accel_x_g", "accel_y_g", "accel_z_g", "gyro_x_dps", "gyro_y_dps",
               "gyro_z_dps", "flags", "recv_s"]


def write_csv(trace: TraceData, out_path) -> int:
    """Write the trace's samples as CSV with units in the column names; returns the row count."""
    frames, _ = decode_raw(trace.raw)
    t0 = trace.raw[0][0] if trace.raw else 0
    rows = 0
    try:
        fh = open(out_path, "w", newline="")
    except OSError as exc:
        raise BadInput(f"{out_path}: cannot write: {exc.strerror}") from None
    with fh:
        w = csv.writer(fh)
        w.writerow(CSV_COLUMNS)
        for recv_ns, s in frames:
            if not isinstance(s, P.Sample):
                continue
            g = s.gravity
            w.writerow([f"{s.t:.6f}", s.t_us, s.seq, f"{g[0]:.6f}", f"{g[1]:.6f}", f"{g[2]:.6f}",
                        f"{math.degrees(s.pitch):.4f}", f"{math.degrees(s.roll):.4f}", *s.accel, *s.gyro,
                        *(f"{a / 8192.0:.5f}" for a in s.accel), *(f"{w_ / 65.5:.4f}" for w_ in s.gyro),
                        s.flags, f"{(recv_ns - t0) * 1e-9:.6f}"])
            rows += 1
    return rows
