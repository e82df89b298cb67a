"""`droplet-rig` command line: one subcommand per module in `rig.commands`.

Each command module defines `HELP` (one line), `add_arguments(parser)` and
`run(args) -> int` (the exit code). Exit codes: 0 success, 1 failure of the run, 2 bad usage or
input; every error is one line on stderr (`droplet-rig COMMAND: error: ...`), argparse's own
usage errors included, and never a traceback (DROPLET_DEBUG=1 shows one for an unexpected error).
Every command takes `--max-memory SIZE` (rig.validate's limit on estimated memory).
"""
from __future__ import annotations

import argparse
import importlib
import os
import signal
import sys
import threading

from rig import __version__, validate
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


class OneLineParser(argparse.ArgumentParser):
    """An ArgumentParser whose usage errors are one line on stderr (exit code 2)."""

    def error(self, message: str):
        self.exit(2, f"{self.prog}: error: {' '.join(message.split())} (see {self.prog} --help)\n")


def build_parser() -> tuple[argparse.ArgumentParser, dict]:
    """Build the top-level parser; returns it with the loaded command modules."""
    parser = OneLineParser(
        prog="droplet-rig",
        description="Tilt an IMU board (or replay a trace) and steer a metaball water droplet.",
    )
    parser.add_argument("--version", action="version", version=f"droplet-rig {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=OneLineParser)
    modules = _load_commands()
    parser.command_parsers = {}
    for name, module in modules.items():
        p = sub.add_parser(name, help=module.HELP, description=module.HELP)
        module.add_arguments(p)
        parser.command_parsers[name] = p
        p.add_argument("--max-memory", type=validate.size_arg, default=None, metavar="SIZE",
                       help=f"refuse work estimated to need more memory than SIZE (default "
                            f"{validate.format_bytes(validate.DEFAULT_MEMORY_LIMIT)}, or ${validate.MEMORY_ENV})")
    return parser, modules


def _fail(command: str, exc, code: int) -> int:
    print(f"droplet-rig {command}: error: {' '.join(str(exc).split())}", file=sys.stderr)
    return code


def main(argv: list[str] | None = None) -> int:
    """Entry point of the console script; returns the process exit code."""
    parser, modules = build_parser()
    argv = sys.argv[1:] if argv is None else list(argv)
    command = next((a for a in argv if a in modules), None)
    defaults_from = getattr(modules.get(command), "config_defaults", None)
    if defaults_from is not None:
        # settings from a file (rig.yaml) become the subcommand's defaults: the command line wins
        try:
            parser.command_parsers[command].set_defaults(**defaults_from(argv[argv.index(command) + 1:]))
        except (BadInput, SimInputError) as exc:
            return _fail(command, exc, 2)
    try:
        args = parser.parse_args(argv)
    except SystemExit as exc:  # --help, --version, or a usage error already printed in one line
        return exc.code if isinstance(exc.code, int) else 2
    if not args.command:
        parser.print_usage(sys.stderr)
        return 2
    validate.set_memory_limit(args.max_memory)
    previous = _stop_on_sigterm()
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
    except MemoryError:
        return _fail(args.command, f"out of memory (the limit on estimated memory is "
                                   f"{validate.format_bytes(validate.memory_limit())}: lower it with --max-memory)", 1)
    except Exception as exc:  # noqa: BLE001 - a bug of ours: still one line, never a traceback
        if os.environ.get("DROPLET_DEBUG") == "1":
            raise
        return _fail(args.command, f"internal error: {type(exc).__name__}: {' '.join(str(exc).split())} "
                                   f"(run with DROPLET_DEBUG=1 for the traceback, and please report it)", 1)
    finally:
        validate.set_memory_limit(None)
        if previous is not None:
            signal.signal(signal.SIGTERM, previous)


def _interrupt(signum, frame):
    raise KeyboardInterrupt


def _stop_on_sigterm():
    """SIGTERM stops a command as Ctrl-C does (its `finally` blocks stop the processes and ptys it
    started and remove its temporary files); returns the handler to restore (None off the main
    thread, where no handler can be set). A command may set its own (record does)."""
    if threading.current_thread() is not threading.main_thread():
        return None
    return signal.signal(signal.SIGTERM, _interrupt)


if __name__ == "__main__":
    sys.exit(main())
