"""The serial link: a reader thread over any pyserial port (path or URL) feeding a bounded queue.

The thread reads what arrives, decodes it (rig.protocol.Decoder) and queues the frames; when
the queue is full the oldest frames go (counted in `stats.queue_dropped`), so a slow consumer
never blocks the reader and the consumer never blocks: `get(timeout)` and `drain()`.
When the port disappears (SerialException, EIO on a closed pty, a vanished device) the thread
closes it and reopens it with a short backoff (at most `max_backoff_s`), so it is reading again
within a second of the port's return. A reopened port feeds nothing until it has proved to be the
same board: the link asks for a HELLO (REQUEST_HELLO; a real board also sends one when it resets on
open) and drops the frames before it; a HELLO of another board (pty numbers are reused: a path may
now be somebody else's pty) closes the port again and counts in `stats.wrong_board`.
Each loss and return goes to `event_sink` (the recorder marks the gap in the trace, with the bytes
a reopened port sent before it proved to be the board).
"""
from __future__ import annotations

import collections
import threading
import time
from dataclasses import dataclass, field

import serial

from rig import protocol as P
from rig.errors import BadInput
from rig.latency import now_ns
from rig.ports import open_port

UNVERIFIED_KEPT = 1 << 20  # bytes of a reopened port before its HELLO kept for the trace (all are counted)


@dataclass
class LinkStats:
    """Counters of a Link (decoder counters in `decoder`)."""

    bytes_read: int = 0
    chunks: int = 0
    frames: int = 0
    queue_dropped: int = 0
    connects: int = 0
    disconnects: int = 0
    connected: bool = False
    last_error: str = ""
    unverified_dropped: int = 0   # frames of a reopened port dropped before its HELLO proved the board
    wrong_board: int = 0          # reopened ports whose HELLO was another board's
    decoder: P.DecoderStats = field(default_factory=P.DecoderStats)

    def as_dict(self) -> dict:
        d = {k: getattr(self, k) for k in self.__dataclass_fields__ if k != "decoder"}
        d["decoder"] = self.decoder.as_dict()
        return d


class Link:
    """Reader thread over `port` (device path or pyserial URL); see the module doc.

    raw_sink(data, recv_ns), if given, is called on the reader thread with every chunk as read
    (the recorder writes it to the trace); event_sink(event, t_ns), if set, with a dict for each
    loss of the port ("lost": the error, the bytes read so far) and each return ("back": how long
    it was gone, the bytes dropped before the board's HELLO proved it, and those bytes).
    backpressure: when the queue is full the reader waits for the consumer instead of dropping
    the oldest frames (for sources that can wait: a replay or the emulated board, whose pty
    bridge then pauses the emulation). finished_port_ends: when the port is a replay that has
    played out (`finished`), the thread ends and sets `ended` (queued frames stay to drain).
    """

    def __init__(self, port: str, baud: int = 115200, queue_size: int = 8192, read_timeout_s: float = 0.05,
                 reconnect: bool = True, min_backoff_s: float = 0.02, max_backoff_s: float = 0.25,
                 raw_sink=None, finished_port_ends: bool = True, backpressure: bool = False):
        self.port_name = port
        self.baud = baud
        self.reconnect = reconnect
        self.read_timeout_s = read_timeout_s
        self.min_backoff_s = min_backoff_s
        self.max_backoff_s = max_backoff_s
        self.raw_sink = raw_sink
        self.event_sink = None
        self._lost_ns: int | None = None  # when the port was lost (host wall clock), until it is back
        self._unverified_data = bytearray()  # bytes of a reopened port before its HELLO (the first MiB)
        self._unverified_count = 0
        self.finished_port_ends = finished_port_ends
        self.backpressure = backpressure
        self.port_done = False  # set when a replay port played out (and the link ended for it)
        self.identity: tuple | None = None  # (name, firmware, WHO_AM_I, baud) of the first HELLO
        self._unverified = False            # a reopened port not yet proved to be the same board
        self.decoder = P.Decoder()
        self.stats = LinkStats(decoder=self.decoder.stats)
        self._queue: collections.deque = collections.deque()
        # (bytes read, frame decoded) host monotonic ns of each queued frame, aligned with _queue
        self._stamps: collections.deque = collections.deque()
        self._queue_size = queue_size
        self._cond = threading.Condition()
        self._stop = threading.Event()
        self._port = None
        self._port_lock = threading.Lock()
        self._thread: threading.Thread | None = None
        self.ended = threading.Event()  # set when the thread stops (stop(), or a lost port without reconnect)

    # --- life cycle ---
    def open(self) -> Link:
        """Open the port now (before start), raising BadInput if that fails."""
        if self._port is None:
            self._set_port(open_port(self.port_name, self.baud, self.read_timeout_s))
            self.stats.connects += 1
            self.stats.connected = True
        return self

    def start(self, open_first: bool = True) -> Link:
        """Start the reader thread. open_first: open the port now, raising BadInput if that fails
        (otherwise the thread keeps trying)."""
        if open_first:
            self.open()
        self._thread = threading.Thread(target=self._run, name=f"link {self.port_name}", daemon=True)
        self._thread.start()
        return self

    def stop(self, timeout: float = 2.0) -> None:
        """Stop the thread and close the port."""
        self._stop.set()
        with self._port_lock:
            port = self._port
        if port is not None:
            try:
                port.cancel_read()
            except Exception:  # noqa: BLE001 - some ports cannot cancel; the read timeout ends it
                pass
        if self._thread is not None:
            self._thread.join(timeout)
        self._close_port()

    def __enter__(self) -> Link:
        return self.start()

    def __exit__(self, *exc) -> None:
        self.stop()

    # --- consumer side ---
    def get(self, timeout: float | None = 0.0):
        """The next frame, waiting at most `timeout` s (None: until one comes or the link ends)."""
        got = self.get_stamped(timeout)
        return None if got is None else got[0]

    def get_stamped(self, timeout: float | None = 0.0):
        """(frame, read_ns, decoded_ns) of the next frame, as `get` (rig.latency's clock)."""
        deadline = None if timeout is None else time.monotonic() + timeout
        with self._cond:
            while not self._queue:
                if self.ended.is_set():
                    return None
                remaining = None if deadline is None else deadline - time.monotonic()
                if remaining is not None and remaining <= 0:
                    return None
                self._cond.wait(0.1 if remaining is None else min(remaining, 0.1))
            frame = self._queue.popleft()
            read_ns, decoded_ns = self._stamps.popleft()
            self._cond.notify_all()
            return frame, read_ns, decoded_ns

    def drain(self, max_frames: int | None = None) -> list:
        """All queued frames (at most max_frames) without waiting."""
        return [frame for frame, _, _ in self.drain_stamped(max_frames)]

    def drain_stamped(self, max_frames: int | None = None) -> list:
        """(frame, read_ns, decoded_ns) of all queued frames (at most max_frames), without waiting."""
        with self._cond:
            n = len(self._queue) if max_frames is None else min(max_frames, len(self._queue))
            out = [(self._queue.popleft(), *self._stamps.popleft()) for _ in range(n)]
            self._cond.notify_all()
        return out

    def write(self, data: bytes) -> bool:
        """Send bytes to the board; False if the port is not open right now."""
        with self._port_lock:
            port = self._port
        if port is None:
            return False
        try:
            port.write(data)
            return True
        except (serial.SerialException, OSError) as exc:
            self.stats.last_error = f"write: {exc}"
            return False

    def send(self, command: P.Command) -> bool:
        """Send a COMMAND frame."""
        return self.write(P.encode(command))

    @property
    def connected(self) -> bool:
        return self.stats.connected

    def drain_pending(self) -> bool:
        """True while frames are queued."""
        with self._cond:
            return bool(self._queue)

    def queued(self) -> int:
        """How many frames are queued."""
        with self._cond:
            return len(self._queue)

    @property
    def port_finished(self) -> bool:
        """True when the port is a replay that has played out (a real port never finishes)."""
        if self.port_done:
            return True
        with self._port_lock:
            port = self._port
        return bool(getattr(port, "finished", False))

    # --- reader thread ---
    def _set_port(self, port) -> None:
        with self._port_lock:
            self._port = port

    def _close_port(self) -> None:
        with self._port_lock:
            port, self._port = self._port, None
        if port is not None:
            try:
                port.close()
            except Exception:  # noqa: BLE001 - closing a vanished device may fail; it is gone anyway
                pass
        self.stats.connected = False

    def _run(self) -> None:
        backoff = self.min_backoff_s
        try:
            while not self._stop.is_set():
                if self._port is None:
                    try:
                        self._set_port(open_port(self.port_name, self.baud, self.read_timeout_s))
                    except BadInput as exc:
                        self.stats.last_error = str(exc)
                        if not self.reconnect:
                            return
                        self._stop.wait(backoff)
                        backoff = min(backoff * 2, self.max_backoff_s)
                        continue
                    self.stats.connects += 1
                    self.stats.connected = True
                    backoff = self.min_backoff_s
                    if self.stats.connects > 1:
                        self._unverified = True
                        self.write(P.encode(P.Command(P.CommandId.REQUEST_HELLO, 0, 0)))
                try:
                    self._read_once()
                    if self.finished_port_ends and self.port_finished:
                        self.port_done = True
                        return  # a replay that played out: no byte will ever come again
                except (serial.SerialException, OSError, TypeError, AttributeError) as exc:
                    # TypeError/AttributeError: pyserial on a port closed under it (fd None)
                    if self._stop.is_set():
                        return
                    self.stats.last_error = f"{type(exc).__name__}: {exc}"
                    self.stats.disconnects += 1
                    self._close_port()
                    partial = self.decoder.partial_bytes
                    self.decoder.discard_partial()
                    if self._lost_ns is None:
                        self._lost_ns = time.time_ns()
                        self._event({"event": "lost", "error": self.stats.last_error,
                                     "bytes_read": self.stats.bytes_read, "partial_frame_bytes": partial},
                                    self._lost_ns)
                    if not self.reconnect:
                        return
        finally:
            self._close_port()
            self.ended.set()
            with self._cond:
                self._cond.notify_all()

    def _event(self, event: dict, t_ns: int) -> None:
        if self.event_sink is None:
            return
        try:
            self.event_sink(event, t_ns)
        except (OSError, ValueError) as exc:  # a recorder that cannot write must not stop the link
            self.stats.last_error = f"event_sink: {exc}"

    def _back(self, recv_ns: int) -> None:
        """The port is back and proved to be the board: tell event_sink, with what was dropped."""
        dropped = bytes(self._unverified_data)
        count, self._unverified_count = self._unverified_count, 0
        self._unverified_data.clear()
        gap_s = None if self._lost_ns is None else (recv_ns - self._lost_ns) * 1e-9
        self._lost_ns = None
        self._event({"event": "back", "gap_s": gap_s, "connects": self.stats.connects,
                     "unverified_bytes": count, "unverified": dropped.hex()}, recv_ns)

    def _keep_unverified(self, data: bytes) -> None:
        """Keep bytes read before a reopened port proved to be the board, for the "back" event."""
        self._unverified_count += len(data)
        room = UNVERIFIED_KEPT - len(self._unverified_data)
        if room > 0:
            self._unverified_data += data[:room]

    def _verify(self, frames: list) -> list:
        """The frames of a reopened port from its first HELLO on, if that HELLO is the board's we
        had (or, with none seen before, any board's); none before it."""
        for i, frame in enumerate(frames):
            if not isinstance(frame, P.Hello):
                continue
            if self.identity is not None and _identity(frame) != self.identity:
                self.stats.wrong_board += 1
                self.stats.unverified_dropped += len(frames)
                self.stats.last_error = (f"{self.port_name} reopened on another board ({frame.name!r} firmware "
                                         f"{frame.firmware}); not fed, trying again")
                raise serial.SerialException(self.stats.last_error)
            self.stats.unverified_dropped += i
            self._unverified = False
            return frames[i:]
        self.stats.unverified_dropped += len(frames)
        return []

    def _read_once(self) -> None:
        port = self._port
        waiting = port.in_waiting
        data = port.read(min(max(waiting, 1), 65536))
        if not data:
            return
        if not waiting:  # a 1-byte read woke us: take the rest of what came with it
            more = port.in_waiting
            if more:
                data += port.read(min(more, 65536))
        recv_ns = time.time_ns()
        read_ns = now_ns()
        self.stats.bytes_read += len(data)
        self.stats.chunks += 1
        frames = self.decoder.feed(data)
        if self._unverified:
            try:
                frames = self._verify(frames)
            except serial.SerialException:
                self._keep_unverified(data)
                raise
            if self._unverified:
                self._keep_unverified(data)
                return
            self._back(recv_ns)
        if self.raw_sink is not None:
            self.raw_sink(data, recv_ns)
        if self.identity is None:
            hello = next((f for f in frames if isinstance(f, P.Hello)), None)
            if hello is not None:
                self.identity = _identity(hello)
        if not frames:
            return
        decoded_ns = now_ns()
        self.stats.frames += len(frames)
        with self._cond:
            q = self._queue
            while self.backpressure and len(q) >= self._queue_size and not self._stop.is_set():
                self._cond.wait(0.1)
            q.extend(frames)
            self._stamps.extend([(read_ns, decoded_ns)] * len(frames))
            over = 0 if self.backpressure else len(q) - self._queue_size
            if over > 0:
                for _ in range(over):
                    q.popleft()
                    self._stamps.popleft()
                self.stats.queue_dropped += over
            self._cond.notify_all()


def _identity(hello: P.Hello) -> tuple:
    return (hello.name, hello.firmware, hello.who_am_i, hello.baud)
