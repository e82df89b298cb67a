"""Serial ports: listing with likely boards marked (USB VID:PID), and opening with clear errors.

`open_port` accepts a device path or any pyserial URL (`replay://`, `loop://`, ...) and turns
every failure into rig.errors.BadInput with one line naming the port and the cause: missing,
busy, permission (with the dialout group hint), or a bad URL.
"""
from __future__ import annotations

import errno
import os
from dataclasses import asdict, dataclass

import serial
import serial.tools.list_ports

import rig  # noqa: F401 - registers the replay:// handler
from rig.errors import BadInput

# USB vendor:product ids of the serial bridges on Arduino-class boards.
BOARD_IDS = {
    (0x2341, None): "Arduino",
    (0x2A03, None): "Arduino (arduino.org)",
    (0x1A86, 0x7523): "CH340",
    (0x1A86, 0x5523): "CH341",
    (0x1A86, 0x55D4): "CH9102",
    (0x0403, 0x6001): "FTDI FT232R",
    (0x0403, 0x6015): "FTDI FT231X",
    (0x0403, 0x6014): "FTDI FT232H",
    (0x0403, 0x6010): "FTDI FT2232",
    (0x10C4, 0xEA60): "CP210x",
    (0x10C4, 0xEA70): "CP2105",
}

DIALOUT_HINT = ("add your user to the group that owns it (usually 'dialout': "
                "sudo usermod -aG dialout $USER, then log out and in again)")


@dataclass
class PortInfo:
    """One serial port as `droplet-rig ports` shows it."""

    device: str
    description: str
    vid: int | None
    pid: int | None
    serial_number: str | None
    manufacturer: str | None
    board: str | None         # the bridge it likely is (None: not a known board)

    @property
    def vid_pid(self) -> str:
        return f"{self.vid:04x}:{self.pid:04x}" if self.vid is not None and self.pid is not None else ""

    def as_dict(self) -> dict:
        d = asdict(self)
        d["vid_pid"] = self.vid_pid
        d["likely_board"] = self.board is not None
        return d


def board_kind(vid: int | None, pid: int | None) -> str | None:
    """The known board bridge for a USB VID:PID, or None."""
    if vid is None:
        return None
    return BOARD_IDS.get((vid, pid)) or BOARD_IDS.get((vid, None))


def list_ports() -> list[PortInfo]:
    """The system's serial ports, likely boards first."""
    out = []
    for p in serial.tools.list_ports.comports():
        out.append(PortInfo(p.device, p.description or "", p.vid, p.pid, p.serial_number, p.manufacturer,
                            board_kind(p.vid, p.pid)))
    out.sort(key=lambda i: (i.board is None, i.device))
    return out


def _is_url(port: str) -> bool:
    return "://" in port


def open_port(port: str, baud: int = 115200, timeout: float | None = 0.05, exclusive: bool = True):
    """Open a device path or pyserial URL; BadInput (one line) on any failure."""
    if _is_url(port):
        try:
            return serial.serial_for_url(port, baudrate=baud, timeout=timeout)
        except ValueError as exc:  # unknown protocol, bad baud rate
            raise BadInput(f"{port}: {exc}") from None
        except serial.SerialException as exc:
            raise BadInput(f"{port}: {exc}") from None
    if not os.path.exists(port):
        hint = " (it is a dangling link)" if os.path.islink(port) else ""
        raise BadInput(f"{port}: no such serial port{hint}; list the ports with: droplet-rig ports")
    if not os.access(port, os.R_OK | os.W_OK):
        raise BadInput(f"{port}: permission denied; {DIALOUT_HINT}")
    try:
        return serial.Serial(port, baudrate=baud, timeout=timeout, exclusive=exclusive)
    except ValueError as exc:
        raise BadInput(f"{port}: {exc}") from None
    except serial.SerialException as exc:
        raise BadInput(describe_open_error(port, exc)) from None


def describe_open_error(port: str, exc: Exception) -> str:
    """One line for a failed open: missing, busy, permission or the OS's words."""
    code = getattr(exc, "errno", None)
    text = str(exc)
    if code == errno.ENOENT:
        return f"{port}: no such serial port; list the ports with: droplet-rig ports"
    if code in (errno.EACCES, errno.EPERM):
        return f"{port}: permission denied; {DIALOUT_HINT}"
    if code in (errno.EBUSY, errno.EAGAIN, errno.EWOULDBLOCK) or "exclusively lock" in text:
        return f"{port}: busy: another program has it open (close it, e.g. a serial monitor, and retry)"
    if code == errno.ENOTTY:
        return f"{port}: not a serial port"
    return f"{port}: cannot open: {text}"


def is_pseudo_terminal(port: str) -> bool:
    """True when `port` is (a link to) a pseudo-terminal, e.g. the emulated board's /dev/pts/N;
    False for URLs and real serial devices (USB /dev/ttyUSB0, /dev/ttyACM0)."""
    if _is_url(port):
        return False
    real = os.path.realpath(port)
    return real.startswith("/dev/pts/") or os.path.basename(real).startswith("pty")

