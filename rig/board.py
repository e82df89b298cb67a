"""The emulated board: the real firmware .elf in libsimavr (firmware/build/tilt-emu), its virtual
MPU-6050 following a tilt script, its UART on a pseudo-terminal.

Python evaluates the script's truth (specific force in g, angular rate in rad/s) at 1 kHz and
writes it as a table; the emulator interpolates it on emulated time and applies the sensor's
errors (bias, noise, scale, 16-bit quantisation) itself, so the bytes depend on the script only.
"""
from __future__ import annotations

import collections
import fcntl
import math
import os
import struct
import subprocess
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from rig.errors import BadInput, Failure
from rig.script import TiltScript, load_script

ROOT = Path(__file__).resolve().parent.parent
FIRMWARE_DIR = ROOT / "firmware"
BUILD_DIR = FIRMWARE_DIR / "build"
ELF = BUILD_DIR / "tilt.elf"
EMULATOR = BUILD_DIR / "tilt-emu"

TABLE_MAGIC = b"TILTTAB1"
TABLE_RATE_HZ = 1000  # the virtual sensor refreshes its registers at 1 kHz, on these rows
TABLE_TAIL_S = 1.0    # rows past the script's end (the emulator holds the last row after them)
START_BYTE = b"\x00"  # the emulated board runs once the host has sent a byte; 0x00 is an idle line


def ensure_built() -> None:
    """Build the firmware and the emulator (`make -C firmware all`, incremental; serialised with
    rig.filterlib's builds by the same lock file, as parallel test workers share the tree);
    Failure if it does not build."""
    lock_path = BUILD_DIR / ".host-build.lock"
    lock_path.parent.mkdir(parents=True, exist_ok=True)
    with open(lock_path, "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        proc = subprocess.run(["make", "-s", "-C", str(FIRMWARE_DIR), "all"], capture_output=True, text=True)
    if proc.returncode != 0 or not ELF.exists() or not EMULATOR.exists():
        tail = (proc.stderr or proc.stdout).strip().splitlines()[-5:]
        raise Failure("building the firmware failed: " + " | ".join(tail))


def write_table(path: Path, script: TiltScript, rate_hz: int = TABLE_RATE_HZ) -> int:
    """Write the truth table of `script` for tilt-emu; returns the number of rows.

    Layout (little-endian): b"TILTTAB1", u32 rows, u32 0, f64 row spacing (s), then per row
    f64 specific force x, y, z (g) and angular rate x, y, z (rad/s), board frame.
    """
    n = int(math.ceil((script.duration + TABLE_TAIL_S) * rate_hz)) + 1
    t = np.arange(n, dtype=np.float64) / rate_hz
    truth = script.trajectory.truth(t)
    rows = np.ascontiguousarray(np.hstack([truth.specific_force, truth.angular_rate]), dtype="<f8")
    with open(path, "wb") as f:
        f.write(TABLE_MAGIC + struct.pack("<IId", n, 0, 1.0 / rate_hz))
        f.write(rows.tobytes())
    return n


def parse_interval(text: str) -> tuple[float, float]:
    """"A:B" (seconds) -> (A, B); BadInput unless 0 <= A < B."""
    try:
        a, b = (float(x) for x in text.split(":"))
    except ValueError:
        raise BadInput(f"--unplug-sensor {text!r}: expected START:END in seconds, e.g. 3.0:4.5") from None
    if not (0 <= a < b):
        raise BadInput(f"--unplug-sensor {text!r}: need 0 <= START < END")
    return a, b


def _triple(values, scale: float = 1.0) -> str:
    return ",".join(repr(float(v) * scale) for v in values)


@dataclass
class BoardOptions:
    """How to run the emulated board: speed factor (0 = as fast as possible), sensor unplug
    intervals (s, in addition to the script's `unplug` faults), WHO_AM_I override."""

    speed: float = 1.0
    unplug: list[tuple[float, float]] = field(default_factory=list)
    who_am_i: int | None = None
    stop_after_s: float | None = None
    verbose: bool = False  # tilt-emu prints emulated/wall time and CPU load at exit (to stderr)
    eeprom: str | os.PathLike | None = None  # file keeping the board's EEPROM between runs
    firmware: str | os.PathLike | None = None  # another build's tilt.elf (default: ELF)


def emulator_command(script: TiltScript, table: Path, options: BoardOptions) -> list[str]:
    """The tilt-emu command line for a script, its table and the options."""
    s = script.sensor
    deg = 180.0 / math.pi
    cmd = [str(EMULATOR), "--firmware", str(options.firmware or ELF), "--table", str(table),
           "--speed", repr(float(options.speed)), "--seed", str(int(script.seed)),
           "--who-am-i", hex(options.who_am_i if options.who_am_i is not None else s.who_am_i),
           "--accel-noise-mg", repr(s.accel_noise_g * 1e3),
           "--gyro-noise-dps", repr(s.gyro_noise_rad_s * deg),
           "--accel-bias-mg", _triple(s.accel_bias_g, 1e3),
           "--gyro-bias-dps", _triple(s.gyro_bias_rad_s, deg),
           "--accel-scale-error", _triple(s.accel_scale_error),
           "--gyro-scale-error", _triple(s.gyro_scale_error)]
    intervals = list(options.unplug) + [(f.at, f.at + f.duration) for f in script.faults if f.kind == "unplug"]
    for a, b in intervals:
        cmd += ["--unplug", f"{a!r}:{b!r}"]
    if options.stop_after_s is not None:
        cmd += ["--stop-after", repr(float(options.stop_after_s))]
    if options.verbose:
        cmd.append("--verbose")
    if options.eeprom is not None:
        cmd += ["--eeprom", str(options.eeprom)]
    return cmd


class EmulatedBoard:
    """A running tilt-emu process. `.port` is the pty path; the board starts running when the host
    sends its first byte (see START_BYTE) and stops when the host closes the port.
    Use as a context manager, or call start() and close()."""

    def __init__(self, script: TiltScript | str | os.PathLike, options: BoardOptions | None = None,
                 link: str | None = None, capture_stderr: bool = True):
        self.script = script if isinstance(script, TiltScript) else load_script(script)
        self.options = options or BoardOptions()
        self.link = link
        self.capture_stderr = capture_stderr
        self.port: str | None = None
        self.stderr_text = ""  # what tilt-emu wrote to stderr (when captured), read at close()
        self.process: subprocess.Popen | None = None
        self._tmp: tempfile.TemporaryDirectory | None = None

    def start(self) -> str:
        """Build if needed, write the table, launch the emulator; returns the pty path."""
        ensure_built()
        self._tmp = tempfile.TemporaryDirectory(prefix="tilt-emu-")
        table = Path(self._tmp.name) / "truth.bin"
        write_table(table, self.script)
        cmd = emulator_command(self.script, table, self.options)
        if self.link:
            cmd += ["--link", str(self.link)]
        self.process = subprocess.Popen(cmd, stdout=subprocess.PIPE, text=True,
                                        stderr=subprocess.PIPE if self.capture_stderr else None)
        line = self.process.stdout.readline().strip()
        if not line.startswith("/dev/"):
            self.process.wait(5)
            err = self.process.stderr.read().strip() if self.capture_stderr else ""
            self.close()
            raise Failure(f"tilt-emu did not start: {err or line or 'no pty path printed'}")
        self.port = line
        return line

    def wait(self, timeout: float | None = None) -> int:
        """Wait for the emulator to end (the host closed the port); returns its exit code."""
        return self.process.wait(timeout)

    def close(self) -> None:
        """Stop the emulator (if still running) and remove its table."""
        if self.process is not None:
            if self.process.poll() is None:
                self.process.terminate()
                try:
                    self.process.wait(5)
                except subprocess.TimeoutExpired:
                    self.process.kill()
                    self.process.wait()
            if self.capture_stderr and self.process.stderr:
                self.stderr_text = self.process.stderr.read()
            for stream in (self.process.stdout, self.process.stderr):
                if stream:
                    stream.close()
            self.process = None
        if self._tmp is not None:
            self._tmp.cleanup()
            self._tmp = None
        if self.link and self.port and os.path.islink(self.link) and os.readlink(self.link) == self.port:
            os.unlink(self.link)  # tilt-emu removes it itself, unless it was killed

    def __enter__(self) -> EmulatedBoard:
        self.start()
        return self

    def __exit__(self, *exc) -> None:
        self.close()


class FrameReader:
    """Decoded frames from a serial port, in order: read_until() stops at the exact frame that
    satisfies its condition and keeps the frames after it for the next call."""

    def __init__(self, ser, decoder=None):
        from rig.protocol import Decoder

        self.ser = ser
        self.decoder = decoder if decoder is not None else Decoder()
        self._backlog: collections.deque = collections.deque()

    def read_until(self, until, timeout_s: float = 30.0) -> list:
        """Frames up to and including the first one for which `until(frames)` is true.
        Failure after timeout_s of wall time (the emulated board may run slower than real time)."""
        frames: list = []
        deadline = time.monotonic() + timeout_s
        while True:
            while self._backlog:
                frames.append(self._backlog.popleft())
                if until(frames):
                    return frames
            if time.monotonic() > deadline:
                raise Failure(f"no expected frame within {timeout_s} s ({len(frames)} frames read)")
            chunk = self.ser.read(max(1, self.ser.in_waiting))
            if chunk:
                self._backlog.extend(self.decoder.feed(chunk))
