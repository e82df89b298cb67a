"""`droplet-rig board`: run the emulated board (the real firmware in libsimavr) on a pty."""
from __future__ import annotations

import argparse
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
    try:
        print(board.start(), flush=True)
        print("droplet-rig board: the board starts when the host sends its first byte "
              "(0x00 is harmless) and stops when the host closes the port", file=sys.stderr)
        return board.wait()
    finally:
        board.close()
