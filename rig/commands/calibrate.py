"""`droplet-rig calibrate [--port P] [--level | --six | --gyro | --clear]`: calibrate a board,
guided in the terminal.

The board's own commands do the work (docs/protocol.md: LEVEL, ACCEL_CAL_POSE 0-5 and
ACCEL_CAL_SAVE, CALIBRATE_GYRO, ACCEL_CAL_CLEAR); this command tells the person what to do, waits
until the board is in the pose and still (from the SAMPLEs' raw counts: each accelerometer axis
within 0.04 g and each gyro axis within 3 deg/s over the last 1/2 s, stricter than the board's
NOT_STILL test, 0.1 g and 5 deg/s, so that the average is not refused), sends the command, shows
a progress bar over the board's averaging window with the live tilt, answers NOT_STILL and BUSY
with what to do (and tries again), checks the result (LEVEL: the board reads level within
0.3 deg) and prints the stored calibration.

The board does not report its calibration; the values printed are the firmware's own solver
(rig.filterlib, the same C code) on the same raw samples the board averaged: the `window`
SAMPLEs that end right before the ACK (one SAMPLE per tick, the default output divider).
"""
from __future__ import annotations

import argparse
import math
import sys
import time
from collections import deque
from dataclasses import dataclass

import numpy as np

from rig import protocol as P
from rig.errors import BadInput, Failure

HELP = "calibrate a board (level on the desk, six positions, gyroscope, or clear), guided in the terminal"

STILL_WINDOW_S = 0.5
STILL_ACCEL_SPREAD = 0.04 * 8192   # counts, max - min per axis over the window
STILL_GYRO_SPREAD = 3.0 * 65.5     # counts
POSE_TOLERANCE_DEG = 20.0          # how far from the pose the board may be held
LEVEL_LIMIT_DEG = 0.3
TRIES = 3
FIRST_SAMPLE_S = 6.0               # a real Uno resets when the port opens: bootloader 1-2 s
ACK_TIMEOUT_S = 10.0
BAR = 30

# (ACCEL_CAL_POSE argument, name, board axis pointing up, what to do, a picture of it)
POSES = [
    (0, "+x up", (1, 0, 0), "stand the board on its -x edge: the X arrow printed on the GY-521 points at the ceiling",
     ["      ^ X", "   +--|--+", "   |  |  |  chips face you", "   +=====+  resting on the -x edge"]),
    (1, "-x up", (-1, 0, 0), "stand it on its +x edge: the X arrow points at the desk",
     ["   +=====+  resting on the +x edge", "   |  |  |  chips face you", "   +--|--+", "      v X"]),
    (2, "+y up", (0, 1, 0), "stand it on its -y edge: the Y arrow printed on the GY-521 points at the ceiling",
     ["      ^ Y", "   +--|--+", "   |  |  |  chips face you", "   +=====+  resting on the -y edge"]),
    (3, "-y up", (0, -1, 0), "stand it on its +y edge: the Y arrow points at the desk",
     ["   +=====+  resting on the +y edge", "   |  |  |  chips face you", "   +--|--+", "      v Y"]),
    (4, "+z up", (0, 0, 1), "lay it flat, component side up (chips facing the ceiling)",
     ["   .[chip].  component side UP", "  =========  on the desk"]),
    (5, "-z up", (0, 0, -1), "lay it flat upside down, component side down (chips facing the desk)",
     ["  =========  component side DOWN (the bare side faces you)", "   '[chip]'  on the desk"]),
]


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--port", help="serial device or pty of the board (default: the one USB board found)")
    parser.add_argument("--baud", type=int, default=115200, help="baud rate (default 115200)")
    mode = parser.add_mutually_exclusive_group()
    mode.add_argument("--level", dest="mode", action="store_const", const="level",
                      help="board flat on the desk: offsets so that it reads level (default)")
    mode.add_argument("--six", dest="mode", action="store_const", const="six",
                      help="six positions (each face up in turn): offset and scale per axis")
    mode.add_argument("--gyro", dest="mode", action="store_const", const="gyro",
                      help="board still: average the gyroscope for 2 s as its bias")
    mode.add_argument("--clear", dest="mode", action="store_const", const="clear",
                      help="forget the accelerometer calibration (RAM and EEPROM)")
    parser.add_argument("--pose-timeout", type=float, default=120.0, metavar="S",
                        help="give up when the board is not in the asked pose and still within S seconds (default 120)")


class Terminal:
    """Instructions on stdout; the live line (progress, tilt) rewritten in place on a terminal,
    or printed at each quarter on a pipe (a log stays short)."""

    def __init__(self, out=None):
        self.out = out or sys.stdout
        self.tty = self.out.isatty()
        self._live = False
        self._last_quarter = -1

    def say(self, text: str = "") -> None:
        if self._live:
            self.out.write("\n")
            self._live = False
        self.out.write(text + "\n")
        self.out.flush()

    def live(self, text: str, quarter: int | None = None) -> None:
        if self.tty:
            self.out.write("\r" + text.ljust(78)[:100])
            self._live = True
            self.out.flush()
        elif quarter is not None and quarter != self._last_quarter:
            self._last_quarter = quarter
            self.out.write(text + "\n")
            self.out.flush()

    def reset_quarters(self) -> None:
        self._last_quarter = -1


def tilt_text(s: P.Sample) -> str:
    return f"pitch {math.degrees(s.pitch):+6.1f} deg  roll {math.degrees(s.roll):+6.1f} deg"


def bar(done: int, total: int) -> str:
    frac = min(1.0, done / max(total, 1))
    n = int(round(frac * BAR))
    return f"[{'#' * n}{'.' * (BAR - n)}] {frac * 100:3.0f}%"


@dataclass
class Ack:
    result: int
    window: np.ndarray  # raw counts (n, 6): accel x, y, z, gyro x, y, z of the SAMPLEs before the ACK


class BoardSession:
    """One open board: frames in order, recent SAMPLEs, commands with ACKs."""

    def __init__(self, port: str, baud: int, term: Terminal):
        from rig.ports import is_pseudo_terminal, open_port

        self.term = term
        self.ser = open_port(port, baud, timeout=0.05)
        self.decoder = P.Decoder()
        self.recent: deque = deque(maxlen=4096)  # (sample) newest last
        self.hello: P.Hello | None = None
        self.status: P.Status | None = None
        self.tag = 0
        self.rate_hz = 200
        self.n_samples = 0     # SAMPLEs received so far
        self.ack_at: dict = {}  # id(ack) -> n_samples when it arrived (the SAMPLEs before it)
        if is_pseudo_terminal(port):
            from rig.board import START_BYTE

            self.ser.write(START_BYTE)  # the emulated board starts at the host's first byte

    def close(self) -> None:
        self.ser.close()

    def poll(self) -> list:
        """Frames that arrived since the last call (waits up to the read timeout)."""
        data = self.ser.read(max(1, self.ser.in_waiting))
        frames = self.decoder.feed(data) if data else []
        for f in frames:
            if isinstance(f, P.Sample):
                self.recent.append(f)
                self.n_samples += 1
            elif isinstance(f, P.Ack):
                self.ack_at[id(f)] = self.n_samples
            elif isinstance(f, P.Hello):
                self.hello = f
                self.rate_hz = max(1, f.rate_hz)
            elif isinstance(f, P.Status):
                self.status = f
        return frames

    def first_sample(self) -> P.Sample:
        deadline = time.monotonic() + FIRST_SAMPLE_S
        while not self.recent:
            if time.monotonic() > deadline:
                raise Failure(f"no SAMPLE from the board within {FIRST_SAMPLE_S:.0f} s: is it a Droplet Rig board "
                              "(make -C firmware flash), at this baud rate?")
            self.poll()
        return self.recent[-1]

    def send(self, command: int, arg: int = 0) -> int:
        self.tag = (self.tag + 1) & 0xFF
        self.ser.write(P.encode(P.Command(int(command), self.tag, arg)))
        return self.tag

    def samples_since(self, t_us: int) -> list:
        return [s for s in self.recent if s.t_us > t_us]

    def still_window(self) -> list | None:
        """The last STILL_WINDOW_S of SAMPLEs if the board was still through it, else None."""
        n = max(2, int(STILL_WINDOW_S * self.rate_hz))
        if len(self.recent) < n:
            return None
        window = list(self.recent)[-n:]
        raw = np.array([s.accel + s.gyro for s in window], dtype=float)
        spread = raw.max(axis=0) - raw.min(axis=0)
        if (spread[:3] > STILL_ACCEL_SPREAD).any() or (spread[3:] > STILL_GYRO_SPREAD).any():
            return None
        return window

    def command(self, command: int, arg: int = 0, seconds: float = 0.0, label: str = "") -> Ack:
        """Send a command and wait for its ACK, with a progress bar over an averaging window of
        `seconds`; returns the result and the raw counts of the window's SAMPLEs."""
        tag = self.send(command, arg)
        sent_after = self.recent[-1].t_us if self.recent else -1
        total = int(round(seconds * self.rate_hz))
        deadline = time.monotonic() + ACK_TIMEOUT_S + seconds * 4
        self.term.reset_quarters()
        while time.monotonic() < deadline:
            before = len(self.recent)
            for f in self.poll():
                if isinstance(f, P.Ack) and f.tag == tag and f.command == int(command):
                    later = self.n_samples - self.ack_at.pop(id(f), self.n_samples)  # SAMPLEs after the ACK
                    recent = list(self.recent)[:len(self.recent) - later]
                    window = recent[-total:] if total and len(recent) >= total else []
                    if total:
                        self.term.live(f"{label} {bar(total, total)}  {tilt_text(self.recent[-1])}", 4)
                    raw = np.array([s.accel + s.gyro for s in window], dtype=np.int64).reshape(-1, 6)
                    return Ack(f.result, raw)
            if total and len(self.recent) != before:
                done = len(self.samples_since(sent_after))
                self.term.live(f"{label} {bar(done, total)}  {tilt_text(self.recent[-1])}", min(3, 4 * done // total))
        raise Failure(f"the board did not answer {P.CommandId(command).name} within {ACK_TIMEOUT_S + seconds * 4:.0f} s")

    def wait_still(self, pose_up=None, what: str = "", timeout_s: float = 120.0) -> list:
        """Wait until the board is still (and, with pose_up, its accelerometer points along
        pose_up within POSE_TOLERANCE_DEG); returns the still window."""
        deadline = time.monotonic() + timeout_s
        self.term.reset_quarters()
        while True:
            self.poll()
            if not self.recent:
                continue
            s = self.recent[-1]
            in_pose = True
            off = 0.0
            if pose_up is not None:
                a = np.array(s.accel, dtype=float)
                if np.linalg.norm(a) > 0:
                    off = math.degrees(math.acos(max(-1.0, min(1.0, float(a @ np.array(pose_up)) / np.linalg.norm(a)))))
                in_pose = off <= POSE_TOLERANCE_DEG
            window = self.still_window() if in_pose else None
            if window is not None:
                return window
            state = ("hold it still" if in_pose else f"{off:5.1f} deg from the pose")
            self.term.live(f"  waiting: {state}  {tilt_text(s)}", 0)
            if time.monotonic() > deadline:
                raise Failure(f"the board was not {what or 'still'} within {timeout_s:.0f} s; run the command again")


def _answer(ack: Ack, name: str, term: Terminal, attempt: int) -> bool:
    """True when done; False to try again (NOT_STILL, BUSY); Failure otherwise."""
    r = ack.result
    if r == P.AckResult.OK:
        return True
    if attempt >= TRIES:
        raise Failure(f"{name}: the board answered {P.AckResult(r).name} {TRIES} times; giving up")
    if r == P.AckResult.NOT_STILL:
        term.say(f"  The board moved during the average ({name} answered NOT_STILL): put it down, take your hands "
                 "off, and keep the desk still. Trying again.")
        return False
    if r == P.AckResult.BUSY:
        term.say(f"  The board is busy with another calibration ({name} answered BUSY): waiting 3 s for it to "
                 "finish, then trying again.")
        time.sleep(3.0)
        return False
    if r == P.AckResult.SENSOR_LOST:
        raise Failure(f"{name}: the board's MPU-6050 does not answer (SENSOR_LOST): check the GY-521 wiring "
                      "(SDA A4, SCL A5, VCC, GND) and plug the board in again")
    raise Failure(f"{name}: the board answered {P.AckResult(r).name}")


def _print_accel_cal(term: Terminal, cal) -> None:
    off = cal.offset
    scale = [q / 16384 for q in cal.scale_q14]
    term.say("  stored in the board's EEPROM (applied at every boot):")
    term.say("    offset  " + "  ".join(f"{ax} {o:+5d} counts ({o / 8.192:+6.1f} mg)" for ax, o in zip("xyz", off)))
    term.say("    scale   " + "  ".join(f"{ax} {s:.4f}" for ax, s in zip("xyz", scale)))


def _level(board: BoardSession, term: Terminal, timeout_s: float) -> None:
    from rig import filterlib

    calibrated_before = bool(board.recent[-1].flags & P.SampleFlag.ACCEL_CALIBRATED)
    term.say("LEVEL: put the board flat on the desk, component side up, and take your hands off.")
    for attempt in range(1, TRIES + 1):
        board.wait_still((0, 0, 1), "flat and still", timeout_s)
        ack = board.command(P.CommandId.LEVEL, 0, 1.0, "  averaging 1 s")
        if _answer(ack, "LEVEL", term, attempt):
            break
    # the board pulls its estimate toward the corrected accelerometer in 1/2 s: look after 1 s
    t_ack = board.recent[-1].t_us
    while not board.recent or board.recent[-1].t_us < t_ack + 1_500_000:
        board.poll()
    after = board.samples_since(t_ack + 1_000_000)
    if not all(s.flags & P.SampleFlag.ACCEL_CALIBRATED for s in after):
        raise Failure("LEVEL: the board acknowledged but its SAMPLEs do not say ACCEL_CALIBRATED")
    g = np.mean([s.gravity for s in after], axis=0)
    off = math.degrees(math.acos(max(-1.0, min(1.0, -g[2] / np.linalg.norm(g)))))
    term.say(f"  check: the board now reads {off:.2f} deg off level (limit {LEVEL_LIMIT_DEG} deg)")
    if off > LEVEL_LIMIT_DEG:
        raise Failure(f"LEVEL: the board reads {off:.2f} deg off level afterwards (limit {LEVEL_LIMIT_DEG}): "
                      "was it flat and still? Run calibrate --level again")
    if calibrated_before:
        term.say("  offsets adjusted on top of the calibration already stored (the board does not report it)")
    elif len(ack.window):
        cal = filterlib.AccelCal()
        if cal.level(ack.window[:, :3]) == filterlib.CAL_OK:
            _print_accel_cal(term, cal)
    term.say("LEVEL done.")


def _six(board: BoardSession, term: Terminal, timeout_s: float) -> None:
    from rig import filterlib

    term.say("SIX-POSITION calibration: hold the board still in six poses in turn, one face up each time.")
    term.say("Each pose is detected by itself; keep it still until the bar is full.")
    windows = []
    for arg, name, up, words, picture in POSES:
        term.say("")
        term.say(f"Pose {arg + 1} of 6: {name} - {words}")
        for line in picture:
            term.say("    " + line)
        for attempt in range(1, TRIES + 1):
            board.wait_still(up, f"{name} and still", timeout_s)
            ack = board.command(P.CommandId.ACCEL_CAL_POSE, arg, 1.0, f"  {name}: averaging 1 s")
            if _answer(ack, f"ACCEL_CAL_POSE {arg} ({name})", term, attempt):
                break
        windows.append(ack.window[:, :3])
        term.say(f"  {name} done.")
    ack = board.command(P.CommandId.ACCEL_CAL_SAVE)
    if ack.result == P.AckResult.BAD_ARGUMENT:
        raise Failure("ACCEL_CAL_SAVE: the six poses gave no calibration (a pose held wrong, or the sensor "
                      "far out of range): run calibrate --six again")
    _answer(ack, "ACCEL_CAL_SAVE", term, TRIES)
    t_ack = board.recent[-1].t_us
    while not board.recent or board.recent[-1].t_us < t_ack + 500_000:
        board.poll()
    after = board.samples_since(t_ack)
    if not all(s.flags & P.SampleFlag.ACCEL_CALIBRATED for s in after):
        raise Failure("ACCEL_CAL_SAVE: the board acknowledged but its SAMPLEs do not say ACCEL_CALIBRATED")
    cal = filterlib.AccelCal()
    if all(len(w) for w in windows) and cal.six(windows) == filterlib.CAL_OK:
        raw = np.array([s.accel for s in after], dtype=np.int16)
        g = np.linalg.norm(cal.apply(raw).astype(float), axis=1).mean() / 8192
        term.say(f"  check: calibrated |a| = {g:.4f} g in the last pose (1 g expected)")
        if abs(g - 1.0) > 0.02:
            raise Failure(f"ACCEL_CAL_SAVE: calibrated |a| = {g:.4f} g, more than 2 % off 1 g: run calibrate --six again")
        _print_accel_cal(term, cal)
    term.say("SIX-POSITION calibration done.")


def _gyro(board: BoardSession, term: Terminal, timeout_s: float) -> None:
    term.say("GYRO: leave the board still (anywhere, in any pose) for 2 s.")
    for attempt in range(1, TRIES + 1):
        board.wait_still(None, "still", timeout_s)
        ack = board.command(P.CommandId.CALIBRATE_GYRO, 0, 2.0, "  averaging 2 s")
        if _answer(ack, "CALIBRATE_GYRO", term, attempt):
            break
    if len(ack.window):
        bias = ack.window[:, 3:].mean(axis=0) / 65.5
        term.say("  gyro bias now in use (until the next boot): "
                 + "  ".join(f"{ax} {b:+.2f} deg/s" for ax, b in zip("xyz", bias)))
    term.say("GYRO done.")


def _clear(board: BoardSession, term: Terminal) -> None:
    ack = board.command(P.CommandId.ACCEL_CAL_CLEAR)
    for attempt in range(1, TRIES + 1):
        if _answer(ack, "ACCEL_CAL_CLEAR", term, attempt):
            break
        ack = board.command(P.CommandId.ACCEL_CAL_CLEAR)
    t_ack = board.recent[-1].t_us
    while not board.recent or board.recent[-1].t_us < t_ack + 100_000:
        board.poll()
    if any(s.flags & P.SampleFlag.ACCEL_CALIBRATED for s in board.samples_since(t_ack)):
        raise Failure("ACCEL_CAL_CLEAR: the board acknowledged but still says ACCEL_CALIBRATED")
    term.say("The accelerometer calibration is cleared (RAM and EEPROM): the board reads uncalibrated.")


def _find_port() -> str:
    from rig.ports import list_ports

    boards = [p for p in list_ports() if p.board is not None]
    if not boards:
        raise BadInput("--port: no board found on USB; plug it in or give --port (the emulated board: droplet-rig board)")
    if len(boards) > 1:
        raise BadInput("--port: several boards found (" + ", ".join(b.device for b in boards) + "); choose one")
    return boards[0].device


def run(args: argparse.Namespace) -> int:
    if args.pose_timeout <= 0:
        raise BadInput(f"--pose-timeout must be positive, not {args.pose_timeout}")
    mode = args.mode or "level"
    port = args.port or _find_port()
    term = Terminal()
    board = BoardSession(port, args.baud, term)
    try:
        first = board.first_sample()
        name = board.hello.name if board.hello else "board"
        term.say(f"{name} on {port}: {tilt_text(first)}, "
                 + ("calibrated" if first.flags & P.SampleFlag.ACCEL_CALIBRATED else "not calibrated"))
        if mode == "level":
            _level(board, term, args.pose_timeout)
        elif mode == "six":
            _six(board, term, args.pose_timeout)
        elif mode == "gyro":
            _gyro(board, term, args.pose_timeout)
        else:
            _clear(board, term)
    except KeyboardInterrupt:
        term.say("calibrate: stopped; nothing more was sent to the board")
        return 130
    finally:
        board.close()
    return 0
