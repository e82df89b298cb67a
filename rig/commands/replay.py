"""`droplet-rig replay TRACE`: play a trace as a serial port (a pty) or print its frames live."""
from __future__ import annotations

import argparse
import json
import logging
import math
import sys
import time
from pathlib import Path
from urllib.parse import quote

import serial

from rig import protocol as P
from rig import validate
from rig.errors import BadInput
from rig.pty import PtyServer
from rig.replay_source import load_schedule
from rig.trace import frame_json, sample_json

HELP = "replay a trace (.mcap or .yaml) on a pseudo-terminal (--pty) or print its frames as they come"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("trace", type=Path, help="trace (.mcap) or tilt script (.yaml)")
    parser.add_argument("--pty", action="store_true", help="serve the bytes on a pseudo-terminal and print its path")
    parser.add_argument("--speed", type=float, default=1.0, help="playback speed (1 = real time, 0 = as fast as read)")
    parser.add_argument("--loop", action="store_true", help="start over at the end, until Ctrl-C")
    parser.add_argument("--link", type=Path, metavar="PATH", help="with --pty: also make PATH a symlink to the pty")
    parser.add_argument("--linger", type=float, default=1.0, metavar="S",
                        help="with --pty: keep the pty open S seconds after the last byte (default 1)")
    parser.add_argument("--json", action="store_true", help="without --pty: print frames as JSON lines")
    parser.add_argument("--report", type=Path, default=None, metavar="R.json",
                        help="step the simulation with the trace at --speed, render it headless at --fps "
                             "(unless --no-render) and write the run report (frames, sim, milestones, timing_ms)")
    parser.add_argument("--no-render", action="store_true", help="with --report: extract the meshes, draw nothing")
    parser.add_argument("--fps", type=float, default=60.0, help="with --report: frames per second of device time")
    parser.add_argument("--scene", default=None,
                        help="with --report: the level (default: the route's, for a bundled route trace; else thesis)")


def _check(args) -> None:
    validate.number("--speed", args.speed, minimum=0, maximum=1e6)
    validate.number("--linger", args.linger, minimum=0, maximum=3600)
    if args.pty and args.speed == 0:
        raise BadInput("--speed 0 needs a reader that sets the pace; use a positive speed with --pty")
    if args.link and not args.pty:
        raise BadInput("--link only applies with --pty")
    validate.input_file(args.trace, "trace")
    if args.link:
        validate.link_path(args.link)
    validate.number("--fps", args.fps, above=0, maximum=1000)
    if args.report is not None:
        if args.pty:
            raise BadInput("--report runs the simulation on the trace itself; leave out --pty")
        validate.output_file(args.report, "report")
    elif args.no_render:
        raise BadInput("--no-render only applies with --report")


def run(args: argparse.Namespace) -> int:
    _check(args)
    schedule = load_schedule(args.trace, args.speed, args.loop)
    if schedule.warning:
        print(f"droplet-rig replay: warning: {schedule.warning}", file=sys.stderr)
    if args.report is not None:
        return _report(args)
    return _serve_pty(args, schedule) if args.pty else _print_frames(args)


def _scene_of(trace: Path) -> str:
    """The level a trace was made for: its route's (rig.routes.board_traces writes the route's
    name into the trace's metadata), else the thesis level."""
    from rig.routes.catalog import ROUTES

    if trace.suffix.lower() == ".mcap":
        from rig.trace import read_trace

        route = read_trace(trace).metadata.get("rig", {}).get("route")
        if route in ROUTES:
            return ROUTES[route].scene
    return "thesis"


def _report(args) -> int:
    """Replay through the daemon's own path (replay:// -> Link -> Session -> World -> viewer)."""
    import tempfile

    from rig.daemon import Session
    from rig.latency import write_report
    from rig.report import run_report
    from rig.sources import from_trace
    from sim.invariants import total_water
    from sim.world import World

    world = World.from_scene(args.scene or _scene_of(args.trace), merge="momentum")  # as `droplet-rig run` steps it
    water0 = total_water(world)
    source = from_trace(args.trace, args.speed)
    session = Session(source.link, world, source.label,
                      stop_at_us=None if source.duration_s is None else int(source.duration_s * 1e6))
    try:
        frames = session.frames_by_device_time(args.fps)
        if args.no_render:
            for _ in frames:
                pass
        else:
            from viewer.app import render_headless

            with tempfile.TemporaryDirectory(prefix="droplet-replay-") as tmp:
                render_headless(frames, Path(tmp) / "last.png", fps=args.fps, on_drawn=session.on_drawn)
    finally:
        source.close()
    report = run_report(session, water0)
    write_report(args.report, report)
    t = report["timing_ms"]
    print(f"replay: {session.samples} samples stepped; sample_to_mesh p99 {t['sample_to_mesh']['p99']} ms, "
          f"sample_to_frame p99 {t['sample_to_frame']['p99']} ms; state {report['sim']['final_state_sha256'][:16]}; "
          f"wrote {args.report}")
    return 0


def _serve_pty(args, schedule) -> int:
    server = PtyServer(schedule, link=args.link)
    try:  # from here on, a signal (Ctrl-C, SIGTERM) closes the pty and removes the link
        print(server.path, flush=True)
        if args.link:
            print(f"linked {args.link} -> {server.path}", file=sys.stderr, flush=True)
        server.start()
        while not server.wait(0.2):
            pass
        time.sleep(max(0.0, args.linger))
    except KeyboardInterrupt:
        pass
    finally:
        server.close()
    print(f"replay: sent {server.bytes_sent} bytes ({server.bytes_dropped} dropped while no one read), "
          f"received {sum(len(d) for _, d in server.writes)} bytes from the host", file=sys.stderr)
    return 0


def _print_frames(args) -> int:
    url = f"replay://{quote(str(args.trace.resolve()))}?speed={args.speed}&loop={int(args.loop)}"
    replay_log = logging.getLogger("rig.replay")
    level = replay_log.level
    replay_log.setLevel(logging.ERROR)  # run() printed the trace's warning already: not twice
    try:
        port = serial.serial_for_url(url, timeout=0.2)
    except serial.SerialException as exc:
        raise BadInput(str(exc)) from None
    finally:
        replay_log.setLevel(level)
    dec = P.Decoder()
    try:
        while True:
            data = port.read(4096)
            for frame in dec.feed(data):
                _print_frame(frame, args.json)
            if not data and port.finished:
                break
    except KeyboardInterrupt:
        pass
    except BrokenPipeError:  # e.g. piped into head
        return 0
    finally:
        port.close()
    print("replay: " + ", ".join(f"{k} {v}" for k, v in dec.stats.as_dict().items()), file=sys.stderr)
    return 0


def _print_frame(frame, as_json: bool) -> None:
    if isinstance(frame, P.Sample):
        if as_json:
            print(json.dumps(sample_json(frame)))
        else:
            print(f"SAMPLE t={frame.t:.6f} s seq={frame.seq:5d} pitch={math.degrees(frame.pitch):+7.2f} deg "
                  f"roll={math.degrees(frame.roll):+7.2f} deg flags=0x{frame.flags:02x}")
    else:
        d = frame_json(frame)
        print(json.dumps(d) if as_json else " ".join(f"{k}={v}" for k, v in d.items()).replace("type=", "", 1))
