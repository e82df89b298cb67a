"""Serve a byte schedule on a pseudo-terminal, so any serial program opens it like a board.

By default the trace's clock starts when the first client opens the port (so it sees the trace
from its first byte); a client may close and reopen the port, and the bytes go on meanwhile
(dropped, counted, once the line's buffer is full, as a board's would be). Bytes the client
writes are logged. `link` makes a symlink to the pty's path: only where nothing is, or over an
earlier link of ours to a pty (rig.validate.link_path); it is removed at close().
"""
from __future__ import annotations

import errno
import logging
import os
import select
import termios
import threading
import time
import tty

from rig import validate
from rig.errors import BadInput
from rig.replay_source import ByteSchedule

LOG = logging.getLogger("rig.pty")
CLIENT_SETTLE_S = 0.05


class PtyServer:
    """Plays `schedule` into a new pty on a background thread; `.path` is the port to open."""

    def __init__(self, schedule: ByteSchedule, link: str | os.PathLike | None = None,
                 wait_for_client: bool = True):
        self.schedule = schedule
        self.wait_for_client = wait_for_client
        self.link = validate.link_path(link) if link else None  # never replaces a file of the user's
        self._master, slave = os.openpty()
        tty.setraw(slave, termios.TCSANOW)
        self.path = os.ttyname(slave)
        os.close(slave)  # with no client the master sees POLLHUP: that is how a client is noticed
        os.set_blocking(self._master, False)
        self._poll = select.poll()
        self._poll.register(self._master, select.POLLIN | select.POLLHUP)
        if self.link:
            tmp = self.link.with_name(f".{self.link.name}.tmp{os.getpid()}")
            try:
                if tmp.is_symlink():
                    tmp.unlink()
                os.symlink(self.path, tmp)
                os.replace(tmp, self.link)   # atomic: a reader sees the old or the new pty, never none
            except OSError as exc:
                os.close(self._master)
                if tmp.is_symlink():
                    tmp.unlink()
                raise BadInput(f"--link {self.link}: cannot make the link: {exc.strerror or exc}") from None
        self.bytes_sent = 0
        self.bytes_dropped = 0
        self.writes: list[tuple[float, bytes]] = []
        self._stop = threading.Event()
        self._done = threading.Event()
        self._thread = threading.Thread(target=self._serve, name="pty-server", daemon=True)

    def start(self) -> PtyServer:
        self._thread.start()
        return self

    @property
    def finished(self) -> bool:
        """True when every byte of a non-looping schedule has been offered."""
        return self._done.is_set()

    def wait(self, timeout: float | None = None) -> bool:
        """Wait until the schedule has been played out (never, when looping)."""
        return self._done.wait(timeout)

    @property
    def client_attached(self) -> bool:
        """True while some program has the port open."""
        poller = select.poll()  # its own: poll objects must not be shared between threads
        try:
            poller.register(self._master, select.POLLIN | select.POLLHUP)
            events = poller.poll(0)
        except (OSError, ValueError):
            return False
        return not any(ev & select.POLLHUP for _, ev in events)

    def _serve(self) -> None:
        if self.wait_for_client:
            while not self._stop.is_set() and not self.client_attached:
                self._stop.wait(0.01)
            # let the client finish opening: pyserial flushes the input right after open()
            self._stop.wait(CLIENT_SETTLE_S)
        t0 = time.monotonic()
        pos = 0
        sched = self.schedule
        while not self._stop.is_set():
            elapsed = time.monotonic() - t0
            avail = sched.available(elapsed)
            if avail > pos:
                pos = self._send(sched.slice(pos, min(avail, pos + 65536)), pos)
                continue
            if not sched.loop and pos >= len(sched.data):
                self._done.set()
            nxt = sched.next_arrival(elapsed)
            wait = 0.2 if nxt is None else min(0.2, max(0.0, nxt - elapsed))
            self._read_host(wait)

    def _send(self, data: bytes, pos: int) -> int:
        try:
            n = os.write(self._master, data)
        except BlockingIOError:
            n = 0
        except OSError as exc:
            if exc.errno in (errno.EIO, errno.EBADF):
                return pos + len(data)
            raise
        if n < len(data):  # nobody reads the port: the line buffer is full, the rest is lost
            self.bytes_dropped += len(data) - n
        self.bytes_sent += n
        self._read_host(0)
        return pos + len(data)

    def _read_host(self, wait: float) -> None:
        try:
            events = self._poll.poll(wait * 1000.0)
        except (OSError, ValueError):
            return
        if any(ev & select.POLLHUP for _, ev in events):  # no client: nothing to read
            self._stop.wait(wait)
            return
        if events:
            try:
                data = os.read(self._master, 4096)
            except OSError:
                return
            if data:
                self.writes.append((time.monotonic(), data))
                LOG.info("host wrote %s", data.hex())

    def close(self) -> None:
        """Stop serving and close the pty (clients then see EIO / a vanished port)."""
        self._stop.set()
        if self._thread.is_alive():
            self._thread.join(timeout=2)
        try:
            os.close(self._master)
        except OSError:
            pass
        if self.link and self.link.is_symlink() and os.readlink(self.link) == self.path:
            self.link.unlink()

    def __enter__(self) -> PtyServer:
        return self.start()

    def __exit__(self, *exc) -> None:
        self.close()
