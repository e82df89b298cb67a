"""`droplet-rig` command line: one subcommand per module in `rig.commands`.

Each command module defines `HELP` (one line), `add_arguments(parser)` and
`run(args) -> int` (the exit code). Exit codes: 0 success, 1 failure, 2 bad usage or input.
"""
from __future__ import annotations

import argparse
import importlib
import os
import sys

from rig import __version__
from rig.errors import BadInput, Failure
from sim.errors import SimInputError
from viewer.errors import ViewerFailure, ViewerInputError

# Subcommand name -> module.
COMMANDS = {
    "run": "rig.commands.run",
    "demo": "rig.commands.demo",
    "ports": "rig.commands.ports",
    "record": "rig.commands.record",
    "calibrate": "rig.commands.calibrate",
    "inspect": "rig.commands.inspect",
    "replay": "rig.commands.replay",
    "synth": "rig.commands.synth",
    "board": "rig.commands.board",
    "mesh": "rig.commands.mesh",
    "bench": "rig.commands.bench",
}


def _load_commands() -> dict:
    modules = {}
    for name, module_name in COMMANDS.items():
        modules[name] = importlib.import_module(module_name)
    return modules


def build_parser() -> tuple[argparse.ArgumentParser, dict]:
    """Build the top-level parser; returns it with the loaded command modules."""
    parser = argparse.ArgumentParser(
        prog="droplet-rig",
        description="Tilt an IMU board (or replay a trace) and steer a metaball water droplet.",
    )
    parser.add_argument("--version", action="version", version=f"droplet-rig {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    modules = _load_commands()
    for name, module in modules.items():
        p = sub.add_parser(name, help=module.HELP, description=module.HELP)
        module.add_arguments(p)
    return parser, modules


def _fail(command: str, exc: Exception, code: int) -> int:
    print(f"droplet-rig {command}: error: {exc}", file=sys.stderr)
    return code


def main(argv: list[str] | None = None) -> int:
    """Entry point of the console script; returns the process exit code."""
    parser, modules = build_parser()
    args = parser.parse_args(argv)
    if not args.command:
        parser.print_help(sys.stderr)
        return 2
    try:
        return int(modules[args.command].run(args) or 0)
    except (BadInput, SimInputError, ViewerInputError) as exc:
        return _fail(args.command, exc, 2)
    except (Failure, ViewerFailure) as exc:
        return _fail(args.command, exc, 1)
    except KeyboardInterrupt:
        return 130
    except BrokenPipeError:
        # the reader went away (`droplet-rig inspect T | head`): not an error of ours
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 0


if __name__ == "__main__":
    sys.exit(main())
