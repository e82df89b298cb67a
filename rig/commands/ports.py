"""`droplet-rig ports`: list serial ports, marking likely boards by USB VID:PID."""
from __future__ import annotations

import argparse
import json

from rig.ports import list_ports

HELP = "list serial ports; likely boards (Arduino, CH340, FTDI, CP210x by USB VID:PID) marked with *"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--json", action="store_true", help="print a JSON list for programs")


def run(args: argparse.Namespace) -> int:
    ports = list_ports()
    if args.json:
        print(json.dumps([p.as_dict() for p in ports], indent=1))
        return 0
    if not ports:
        print("no serial ports found (a board on USB shows up as /dev/ttyUSB* or /dev/ttyACM*)")
        return 0
    for p in ports:
        mark = "*" if p.board else " "
        kind = f"  [{p.board}]" if p.board else ""
        print(f"{mark} {p.device:<20} {p.vid_pid:<10} {p.description}{kind}")
    return 0
