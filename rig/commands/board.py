"""`droplet-rig board`: run the emulated board (the real firmware in libsimavr) on a pty."""
from __future__ import annotations

import argparse
import signal
import sys

from rig import validate

HELP = "run the emulated board on a tilt script; prints its pty path, runs until the host closes it"


def _who_am_i(text: str) -> int:
    try:
        value = int(text, 0)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a number: {text!r} (e.g. 0x70)") from None
    if not 0 <= value <= 0xFF:
        raise argparse.ArgumentTypeError(f"{text!r} is not a byte (0x00-0xff)")
    return value


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--trajectory", required=True, metavar="T.yaml", help="tilt script (YAML) the sensor follows")
    parser.add_argument("--speed", type=float, default=1.0,
                        help="emulated seconds per real second (default 1; 0 = as fast as possible)")
    parser.add_argument("--unplug-sensor", action="append", default=[], metavar="A:B",
                        help="take the sensor off the bus from A to B seconds (repeatable)")
    parser.add_argument("--who-am-i", type=_who_am_i, default=None, metavar="0xNN",
                        help="WHO_AM_I the virtual sensor reports (0x68; clones 0x70, 0x98)")
    parser.add_argument("--eeprom", default=None, metavar="FILE",
                        help="keep the board's EEPROM (accelerometer calibration) in FILE between runs")
    parser.add_argument("--link", default=None, metavar="PATH", help="also make PATH a symlink to the pty")


class _Stopped(Exception):
    """SIGTERM or SIGINT arrived: unwind so that the emulator and its files go."""

    def __init__(self, signum: int):
        super().__init__(signum)
        self.signum = signum


def _raise_stopped(signum, _frame):
    raise _Stopped(signum)


def run(args: argparse.Namespace) -> int:
    from rig.board import BoardOptions, EmulatedBoard, parse_interval

    validate.number("--speed", args.speed, minimum=0, maximum=1e6)
    validate.input_file(args.trajectory, "tilt script")
    if args.link:
        validate.link_path(args.link)
    if args.eeprom:
        validate.output_file(args.eeprom, "EEPROM")
    options = BoardOptions(speed=args.speed, unplug=[parse_interval(u) for u in args.unplug_sensor],
                           who_am_i=args.who_am_i, eeprom=args.eeprom)
    board = EmulatedBoard(args.trajectory, options, link=args.link, capture_stderr=False)
    # SIGTERM (kill, a service manager) and SIGINT (Ctrl-C) stop the emulator, remove its
    # temporary folder and the --link: without this, SIGTERM ended Python alone and tilt-emu ran on
    previous = {sig: signal.signal(sig, _raise_stopped) for sig in (signal.SIGTERM, signal.SIGINT)}
    try:
        print(board.start(), flush=True)
        print("droplet-rig board: the board starts when the host sends its first byte "
              "(0x00 is harmless) and stops when the host closes the port", file=sys.stderr)
        return board.wait()
    except _Stopped as stopped:
        return 128 + stopped.signum
    finally:
        for sig in previous:  # a second signal must not cut the clean-up short
            signal.signal(sig, signal.SIG_IGN)
        try:
            board.close()
        finally:
            for sig, handler in previous.items():
                signal.signal(sig, handler)
