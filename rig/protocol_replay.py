"""pyserial URL handler `replay://PATH?speed=1.0&loop=0`: a trace served as a serial port.

PATH is an MCAP trace (its raw channel) or a tilt script (.yaml, synthesized on the fly).
Bytes arrive on a virtual clock (`speed` times real time; `speed=0`: as fast as they are read);
`loop=1` starts over at the end. Writes are accepted and logged (`.writes`, logger
`rig.replay`). Timeouts behave like a real port: read(n) waits up to `timeout` seconds and
returns what arrived; timeout=None waits for n bytes; timeout=0 returns at once.

Registered by `import rig` (serial.protocol_handler_packages); open it with
`serial.serial_for_url("replay://trace.mcap?speed=0")`.
"""
from __future__ import annotations

import logging
import threading
import time
import urllib.parse

from serial.serialutil import PortNotOpenError, SerialBase, SerialException, to_bytes

from rig.errors import BadInput
from rig.replay_source import ByteSchedule, load_schedule

LOG = logging.getLogger("rig.replay")
URL_FORM = "replay://PATH[?speed=1.0&loop=0]"


def parse_url(url: str) -> tuple[str, float, bool]:
    """(path, speed, loop) of a replay URL; SerialException with the expected form if bad."""
    if not url.startswith("replay://"):
        raise SerialException(f"expected {URL_FORM}, not {url!r}")
    rest = url[len("replay://"):]
    path, _, query = rest.partition("?")
    path = urllib.parse.unquote(path)
    if not path:
        raise SerialException(f"expected {URL_FORM}: the path is missing in {url!r}")
    speed, loop = 1.0, False
    for key, values in urllib.parse.parse_qs(query, keep_blank_values=True).items():
        value = values[-1]
        try:
            if key == "speed":
                speed = float(value)
                if not speed >= 0 or speed == float("inf"):
                    raise ValueError
            elif key == "loop":
                if value not in ("0", "1"):
                    raise ValueError
                loop = value == "1"
            else:
                raise SerialException(f"expected {URL_FORM}: unknown option {key!r} in {url!r}")
        except ValueError:
            raise SerialException(f"expected {URL_FORM}: bad value {key}={value!r} in {url!r}") from None
    return path, speed, loop


class Serial(SerialBase):
    """A serial port that plays back a trace's bytes (see the module doc)."""

    def __init__(self, *args, **kwargs):
        self.schedule: ByteSchedule | None = None
        self.writes: list[tuple[float, bytes]] = []  # (seconds since open, bytes) written by the host
        self._pos = 0
        self._t0 = 0.0
        self._cancel = threading.Event()
        self._lock = threading.Lock()
        super().__init__(*args, **kwargs)

    # --- SerialBase plumbing ---
    def open(self):
        if self.is_open:
            raise SerialException("Port is already open.")
        if self._port is None:
            raise SerialException("Port must be configured before it can be used.")
        path, speed, loop = parse_url(self._port)
        try:
            self.schedule = load_schedule(path, speed, loop)
        except BadInput as exc:
            raise SerialException(f"could not open port {self._port}: {exc}") from None
        if self.schedule.warning:
            LOG.warning("%s", self.schedule.warning)
        self._pos = 0
        self._t0 = time.monotonic()
        self.is_open = True

    def close(self):
        self.is_open = False
        self._cancel.set()
        super().close()

    def _reconfigure_port(self):
        pass

    def _elapsed(self) -> float:
        return time.monotonic() - self._t0

    @property
    def in_waiting(self) -> int:
        if not self.is_open:
            raise PortNotOpenError()
        return max(0, self.schedule.available(self._elapsed()) - self._pos)

    def read(self, size: int = 1) -> bytes:
        if not self.is_open:
            raise PortNotOpenError()
        if size <= 0:
            return b""
        deadline = None if self._timeout is None else time.monotonic() + self._timeout
        self._cancel.clear()
        out = bytearray()
        with self._lock:
            while True:
                elapsed = self._elapsed()
                avail = self.schedule.available(elapsed) - self._pos
                if avail > 0:
                    n = min(avail, size - len(out))
                    out += self.schedule.slice(self._pos, self._pos + n)
                    self._pos += n
                if len(out) >= size or not self.is_open:
                    break
                now = time.monotonic()
                if deadline is not None and now >= deadline:
                    break
                nxt = self.schedule.next_arrival(elapsed)
                wait = 0.5 if nxt is None else max(0.0, nxt - elapsed)
                if deadline is not None:
                    wait = min(wait, deadline - now)
                if self._cancel.wait(min(wait, 0.5)):
                    break
        return bytes(out)

    def cancel_read(self):
        self._cancel.set()

    def write(self, data) -> int:
        if not self.is_open:
            raise PortNotOpenError()
        data = to_bytes(data)
        self.writes.append((self._elapsed(), data))
        LOG.debug("host wrote %s", data.hex())
        return len(data)

    def reset_input_buffer(self):
        """Drop what has arrived and not been read yet (like a real port)."""
        if not self.is_open:
            raise PortNotOpenError()
        self._pos = max(self._pos, self.schedule.available(self._elapsed()))

    def reset_output_buffer(self):
        if not self.is_open:
            raise PortNotOpenError()

    @property
    def out_waiting(self) -> int:
        return 0

    def _update_break_state(self):
        pass

    def _update_rts_state(self):
        pass

    def _update_dtr_state(self):
        pass

    @property
    def cts(self):
        return True

    @property
    def dsr(self):
        return True

    @property
    def ri(self):
        return False

    @property
    def cd(self):
        return True

    @property
    def finished(self) -> bool:
        """True once every byte of a non-looping trace has been read."""
        return not self.schedule.loop and self._pos >= len(self.schedule.data)
