"""`droplet-rig record --port P -o F.mcap`: record a board (or any port URL) into a trace."""
from __future__ import annotations

import argparse
import signal
import sys
import threading
import time
from pathlib import Path

from rig import validate
from rig.errors import Failure
from rig.link import Link
from rig.trace import TraceWriter

HELP = "record a serial port (device or URL such as replay://) into an MCAP trace, crash-safe"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--port", required=True, help="serial device (/dev/ttyUSB0) or pyserial URL (replay://F.mcap)")
    parser.add_argument("-o", "--output", type=Path, required=True, help="trace to write (.mcap)")
    parser.add_argument("--duration", type=float, metavar="S", help="stop after S seconds (default: Ctrl-C, or the end of a replay)")
    parser.add_argument("--baud", type=int, default=115200, help="baud rate (default 115200)")
    parser.add_argument("--quiet", action="store_true", help="no progress lines on stderr")
    parser.add_argument("--meta", action="append", choices=("host",), default=[],
                        help="also write this into the trace's metadata (host: the host name; default none)")


def run(args: argparse.Namespace) -> int:
    validate.number("--duration", args.duration, above=0, maximum=1e7)
    validate.number("--baud", args.baud, minimum=50, maximum=4_000_000)
    validate.output_file(args.output, "trace")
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
    previous = signal.signal(signal.SIGTERM, lambda *_: stop.set())
    started = time.monotonic()
    last_report = started
    try:
        link.start(open_first=False)
        while not stop.is_set():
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
          f"{link.stats.disconnects} disconnects")
    return 0
