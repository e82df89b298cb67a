"""`droplet-rig record --port P -o F.mcap`: record a board (or any port URL) into a trace."""
from __future__ import annotations

import argparse
import signal
import sys
import threading
import time
from pathlib import Path

from rig import validate
from rig.board import START_BYTE
from rig.errors import BadInput, Failure
from rig.link import Link
from rig.ports import is_pseudo_terminal
from rig.protocol import Command, CommandId, encode
from rig.trace import TraceWriter

HELP = "record a serial port (device or URL such as replay://) into an MCAP trace, crash-safe"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--port", required=True, help="serial device (/dev/ttyUSB0) or pyserial URL (replay://F.mcap)")
    parser.add_argument("-o", "--output", type=Path, required=True, help="trace to write (.mcap)")
    parser.add_argument("--duration", type=float, metavar="S", help="stop after S seconds (default: Ctrl-C, or the end of a replay)")
    parser.add_argument("--baud", type=int, default=115200, help="baud rate (default 115200)")
    parser.add_argument("--quiet", action="store_true", help="no progress lines on stderr")
    parser.add_argument("--command", action="append", default=[], metavar="NAME[:ARG]", dest="commands",
                        help="send a command once the port is open (repeatable; e.g. LEVEL, SET_RATE:500); "
                             "what is sent goes into the trace (/rig/tx, /rig/commands)")
    parser.add_argument("--wake", choices=("auto", "yes", "no"), default="auto",
                        help="send the wake-up byte 0x00 when the port opens: auto (default) sends it to a "
                             "pseudo-terminal such as the emulated board's, which starts at the host's first "
                             "byte, not to a USB serial device (a real board runs by itself)")
    parser.add_argument("--meta", action="append", choices=("host",), default=[],
                        help="also write this into the trace's metadata (host: the host name; default none)")


def parse_command(text: str, tag: int) -> Command:
    """"NAME" or "NAME:ARG" (CommandId names, any case) -> Command; BadInput naming the argument."""
    name, _, arg_text = text.partition(":")
    try:
        command = CommandId[name.strip().upper()]
    except KeyError:
        names = ", ".join(c.name for c in CommandId)
        raise BadInput(f"--command {text!r}: unknown command (one of {names})") from None
    try:
        arg = int(arg_text, 0) if arg_text else 0
    except ValueError:
        raise BadInput(f"--command {text!r}: the argument after ':' must be a number") from None
    if not 0 <= arg <= 0xFFFF:
        raise BadInput(f"--command {text!r}: the argument must be 0-65535")
    return Command(int(command), tag & 0xFF, arg)


def run(args: argparse.Namespace) -> int:
    validate.number("--duration", args.duration, above=0, maximum=1e7)
    validate.number("--baud", args.baud, minimum=50, maximum=4_000_000)
    validate.output_file(args.output, "trace")
    commands = [parse_command(text, tag) for tag, text in enumerate(args.commands, start=1)]
    wake = args.wake == "yes" or (args.wake == "auto" and is_pseudo_terminal(args.port))
    link = Link(args.port, args.baud)
    link.open()  # a missing/busy port is reported before any file is created
    writer = TraceWriter(args.output, port=args.port, baud=args.baud, source="record", meta=args.meta)
    failure: list[str] = []
    stop = threading.Event()

    def sink(data: bytes, recv_ns: int) -> None:
        if failure:
            return
        try:
            writer.write_chunk(data, recv_ns)
        except OSError as exc:
            failure.append(f"{args.output}: cannot write: {exc.strerror or exc}")
            stop.set()

    link.raw_sink = sink
    link.event_sink = writer.write_link_event  # unplugged and back: the gap is marked in the trace
    previous = signal.signal(signal.SIGTERM, lambda *_: stop.set())
    started = time.monotonic()
    last_report = started
    woken_at = 0  # link.stats.connects when the wake-up byte last went out

    def send(data: bytes) -> None:
        if link.write(data):
            writer.write_sent(data)

    try:
        link.start(open_first=False)
        while not stop.is_set():
            if link.stats.connected and link.stats.connects != woken_at:
                # a (re)opened port: wake the emulated board (it waits for the host's first byte),
                # then the commands, once
                woken_at = link.stats.connects
                send((START_BYTE if wake else b"") + b"".join(encode(c) for c in commands))
                commands = []
            if args.duration is not None and time.monotonic() - started >= args.duration:
                break
            if link.port_finished or link.ended.is_set():
                break  # a replay:// port played out
            link.drain()
            writer.flush_if_due()  # also while the port is quiet: what came is on disk within 0.25 s
            now = time.monotonic()
            if not args.quiet and now - last_report >= 1.0:
                last_report = now
                s = link.stats
                print(f"record: {now - started:6.1f} s  {s.bytes_read} bytes  {writer.decoder.stats.frames_ok} frames"
                      f"  {'connected' if s.connected else 'waiting for the port'}", file=sys.stderr)
            stop.wait(0.05)
    except KeyboardInterrupt:
        pass
    finally:
        link.stop()
        signal.signal(signal.SIGTERM, previous)
        writer.close()
    if failure:
        raise Failure(failure[0])
    d = writer.decoder.stats
    print(f"recorded {args.output}: {writer.chunks} chunks, {writer.raw_bytes} bytes, {d.frames_ok} frames "
          f"(crc_errors {d.crc_errors}, dropped {d.dropped}, bytes_skipped {d.bytes_skipped}), "
          f"{link.stats.disconnects} disconnects; sent {writer.sent_bytes} bytes ({writer.commands_sent} commands)")
    return 0
