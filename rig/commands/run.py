"""`droplet-rig run`: the daemon. Tilt source -> World -> window, or headless video and snapshot.

Source: --port, --trace, --emulated, else a board found on USB (HELLO handshake), else the
bundled thesis route on the emulated board. Display: a window when there is a display (and
DROPLET_HEADLESS is not 1), else headless files in --out: run.mp4 (or --video) and run.png.
"""
from __future__ import annotations

import argparse
import math
import sys
import time
from pathlib import Path

from rig import validate
from rig.errors import BadInput, Failure

HELP = "run the rig: board (or trace, emulated board, bundled route) -> droplet -> window or video"


def parse_size(text: str) -> tuple[int, int]:
    """'WxH' -> (w, h) pixels, as an argparse type (viewer.video.parse_size checks it)."""
    from viewer.errors import ViewerInputError
    from viewer.video import parse_size as viewer_parse_size

    try:
        return viewer_parse_size(text)
    except ViewerInputError as exc:
        raise argparse.ArgumentTypeError(f"size must be WxH: {exc}") from None


def add_arguments(parser: argparse.ArgumentParser) -> None:
    src = parser.add_argument_group("tilt source (default: a board on USB, else the bundled route)")
    src.add_argument("--port", help="serial port of the board (or a pyserial URL)")
    src.add_argument("--trace", type=Path, help="replay a recorded trace (.mcap) or a tilt script (.yaml)")
    src.add_argument("--emulated", type=Path, metavar="SCRIPT.yaml", help="run the emulated board on a tilt script")
    src.add_argument("--route", default="a", choices="abcd", help="bundled thesis route when there is no board (default a)")
    src.add_argument("--manual", action="store_true", help="no board: tilt with the arrow keys and the mouse (window only)")
    src.add_argument("--baud", type=int, default=115200, help="baud rate of a real board (default 115200)")
    src.add_argument("--speed", type=float, default=None,
                     help="replay/emulation speed (1 = real time, 0 = as fast as possible; default 1 in a window, 0 headless)")
    sim = parser.add_argument_group("simulation")
    sim.add_argument("--scene", default="thesis", help="level: bundled name or a scene YAML file (default thesis)")
    sim.add_argument("--movement", default="following", choices=("following", "interpolation"),
                     help="droplet movement method (thesis ch. 2.2)")
    sim.add_argument("--merge", default="momentum", choices=("momentum", "thesis"),
                     help="merging: momentum (the droplet rolls on through it, an inelastic collision; default) or "
                          "thesis (appendix A.4: it stops while the two move together)")
    sim.add_argument("--surface", default="marching", choices=("marching", "octree"),
                     help="surface extraction of the moving droplet (thesis ch. 2.1; default marching)")
    sim.add_argument("--density", default="wyvill",
                     choices=("blinn", "murakami", "nishimura", "nishimura_printed", "wyvill"),
                     help="the droplets' metaball density (thesis eq. 1.2-1.5; default wyvill)")
    sim.add_argument("--cube-size", type=float, default=None,
                     help="surface cube size relative to the droplet's influence radius (default: kept constant in triangles)")
    sim.add_argument("--duration", type=float, default=None, help="stop after this many seconds of device time")
    out = parser.add_argument_group("output")
    out.add_argument("--headless", action="store_true", help="render to files even if a display exists")
    out.add_argument("--out", type=Path, default=Path("out"), help="folder for headless output (default out/)")
    out.add_argument("--video", default="run.mp4",
                     help="video file name in --out (.mp4 or .gif; default run.mp4); the snapshot takes its name with .png")
    out.add_argument("--size", type=parse_size, default=(640, 480), help="frame size WxH (default 640x480)")
    out.add_argument("--fps", type=float, default=30.0, help="frames per second of device time (default 30)")
    out.add_argument("--snapshot-at", type=float, default=None, metavar="SECONDS",
                     help="headless: the PNG is the frame at this device time (default: halfway through the run)")
    out.add_argument("--record", type=Path, default=None, help="also record the raw bytes to this MCAP trace")
    out.add_argument("--meta", action="append", choices=("host",), default=[],
                     help="with --record: also write this into the trace's metadata (host: the host name)")
    out.add_argument("--quiet", action="store_true", help="no event log on stdout")
    out.add_argument("--report", type=Path, default=None, metavar="R.json",
                     help="write what the run did and how long each stage took (frames, sim, milestones, "
                          "timing_ms p50/p99/max) as JSON")
    board = parser.add_argument_group("board (sent when the source is open)")
    board.add_argument("--rate-hz", type=int, default=None, metavar="HZ",
                       help="SET_RATE: the board's sample rate, 100 to 1000 Hz")
    board.add_argument("--command", action="append", default=[], metavar="NAME[:ARG]", dest="commands",
                       help="a command to send at start, repeatable (e.g. LEVEL, CALIBRATE_GYRO)")
    conf = parser.add_argument_group("configuration")
    conf.add_argument("--config", type=Path, default=None, metavar="rig.yaml",
                      help="settings file (default: ./rig.yaml if there is one); the command line overrides it")
    conf.add_argument("--print-config", action="store_true", help="print the merged settings as YAML and exit")
    out.add_argument("--check", action="store_true",
                     help="measure the water invariants (visible volume, mesh and body depth in solids, total "
                          "water) at every frame and substep and print the worst of each")
    fox = parser.add_argument_group("Foxglove (the attitude and the 3D scene also go into --record's trace)")
    fox.add_argument("--foxglove", action="store_true",
                     help="serve the run live to Foxglove over its WebSocket protocol, on 127.0.0.1 only")
    fox.add_argument("--foxglove-port", type=int, default=8765, help="port of --foxglove (default 8765; 0: any free)")


def config_defaults(argv: list[str]) -> dict:
    """The settings of rig.yaml (--config FILE, else ./rig.yaml) as defaults of this command."""
    from rig.config import find_config, load_config

    pre = argparse.ArgumentParser(add_help=False)
    pre.add_argument("--config", type=Path, default=None)
    known, _ = pre.parse_known_args(argv)
    path = find_config(known.config)
    return {} if path is None else load_config(path)


MAX_CUBE_SIZE = 1.0       # relative to the droplet's influence radius
SURFACE_BYTES_PER_CELL = 100


def _check(args, windowed: bool) -> None:
    """Every argument checked before anything starts (no process, pty or file is made first)."""
    validate.number("--speed", args.speed, minimum=0, maximum=1e6)
    validate.number("--fps", args.fps, above=0, maximum=1000)
    validate.number("--duration", args.duration, above=0, maximum=1e7)
    validate.number("--snapshot-at", args.snapshot_at, minimum=0, maximum=1e7)
    validate.number("--baud", args.baud, minimum=50, maximum=4_000_000)
    validate.number("--foxglove-port", args.foxglove_port, minimum=0, maximum=65535)
    validate.number("--cube-size", args.cube_size, above=0, maximum=MAX_CUBE_SIZE)
    if args.cube_size is not None:  # the droplet's surface: at most 4 pi / h^2 cells (h relative to R)
        validate.check_memory(4 * math.pi / args.cube_size ** 2 * SURFACE_BYTES_PER_CELL,
                              f"--cube-size {args.cube_size:g}")
    for option, path, what in (("--trace", args.trace, "trace"), ("--emulated", args.emulated, "tilt script")):
        if path is not None:
            if not path.exists():
                raise BadInput(f"{path}: no such {what} ({option})")
            validate.input_file(path, what)
            if option == "--emulated" or path.suffix.lower() in (".yaml", ".yml"):
                from rig.script import load_script

                load_script(path)  # a bad script is refused before the level is built
    if args.record is not None:
        validate.output_file(args.record, "trace")
    if args.report is not None:
        validate.output_file(args.report, "report")
    if not windowed or args.out != Path("out"):
        validate.output_folder(args.out, "headless output")
    video = Path(args.video)
    if video.name != args.video or video.suffix.lower() not in (".mp4", ".gif"):
        raise BadInput(f"--video {args.video}: give a file name ending in .mp4 or .gif (it goes in --out)")


def _make_world(args):
    from sim.world import World

    try:
        return World.from_scene(args.scene, method=args.movement, merge=args.merge, density=args.density,
                                surface=args.surface)
    except FileNotFoundError as exc:
        raise BadInput(f"{args.scene}: no such scene file or bundled level") from exc


def run(args: argparse.Namespace) -> int:
    from rig import sources
    from rig.daemon import Session, SessionLog
    from viewer.context import display_available

    if args.print_config:
        from rig.config import as_yaml

        print(as_yaml(vars(args)), end="")
        return 0
    windowed = display_available() and not args.headless
    _check(args, windowed)
    validate.number("--rate-hz", args.rate_hz, minimum=100, maximum=1000)
    from rig.commands.record import parse_command

    commands = [parse_command(text, tag) for tag, text in enumerate(args.commands, start=1)]
    if args.rate_hz is not None:
        from rig.protocol import Command, CommandId

        commands.insert(0, Command(int(CommandId.SET_RATE), 0, int(args.rate_hz)))
    speed = sources.check_speed(args.speed if args.speed is not None else (1.0 if windowed else 0.0))
    if args.manual and not windowed:
        raise BadInput("--manual needs a window (a display, and no --headless / DROPLET_HEADLESS=1)")
    log = SessionLog(echo=None if args.quiet else print)
    world = _make_world(args)
    if args.manual:
        return _run_manual(args, world, log)

    writer = None
    if args.record is not None:
        from rig.trace import TraceWriter

        writer = TraceWriter(args.record, port=args.port or "", baud=args.baud, source="droplet-rig run",
                             meta=args.meta)
    tap = None
    try:
        tap = _foxglove_tap(args, writer, log)
        source = sources.open_source(args.port, args.trace, args.emulated, args.route, args.baud, speed,
                                     raw_sink=tap.raw_sink if tap else writer.write_chunk if writer else None,
                                     log=log.echo or (lambda _m: None), merge=args.merge)
    except BaseException:
        if tap is not None:
            tap.close()
        if writer is not None:
            writer.close()
        raise
    if writer is not None:
        source.link.event_sink = writer.write_link_event  # unplugged and back: the gap is marked
    duration = args.duration if args.duration is not None else source.duration_s
    # a board's silence eases the tilt to level as it happens in a window; from the bytes alone
    # (when the next sample shows the gap) for a replay, the emulated board, or headless
    session = Session(source.link, world, source.label, cube_size=args.cube_size,
                      stop_at_us=None if duration is None else int(duration * 1e6), log=log,
                      fill_live=windowed and source.board)
    session.take_frames(source.first_frames)
    session.on_state = tap.on_state if tap else None
    log.add(None, f"source: {source.label}")
    from sim.invariants import total_water

    water0 = total_water(world)
    for command in commands:
        source.link.send(command)
        log.add(None, f"sent {command.command} arg {command.arg}")
    monitor = None
    if args.check:
        from sim.invariants import Monitor

        monitor = Monitor()
        world.probe = monitor.substep
        session.on_frame = monitor.frame
    try:
        if windowed:
            from viewer.app import run_window

            shown = run_window(session.live_frames(), size=args.size, snapshot_dir=args.out,
                               on_drawn=_first_frame_noted(session), on_command=session.send_command)
            written = []
        else:
            shown, written = _render_files(args, session)
    finally:
        source.close()
        if tap is not None:
            tap.close()
        if writer is not None:
            writer.close()
    if session.samples == 0:
        raise Failure(f"{source.label}: no samples arrived (decoder: {source.link.decoder.stats.as_dict()})")
    if args.report is not None:
        from rig.latency import write_report
        from rig.report import run_report

        write_report(args.report, run_report(session, water0))
        written.append(args.report)
    _summary(session, shown, written + ([args.record] if args.record else []))
    if monitor is not None:
        print(f"check:    {monitor.frames} frames, {monitor.substeps} substeps")
        print("\n".join(f"  {line}" for line in monitor.lines()))
        sys.stdout.flush()
        if monitor.failures():
            return 1
    return 0


def _foxglove_tap(args, writer, log):
    """The Foxglove tap of a run: with --record (attitude and scene into the trace) and/or
    --foxglove (the live server); None with neither."""
    if writer is None and not args.foxglove:
        return None
    from rig.foxglove import FoxgloveTap, LiveServer

    server = LiveServer(args.foxglove_port) if args.foxglove else None
    if server is not None:
        log.add(None, f"foxglove: serving live on {server.url} (Foxglove: open connection, Foxglove WebSocket)")
    return FoxgloveTap(writer, server)


def _first_frame_noted(session):
    """session.on_drawn, logging once how long after the process started the first frame came."""
    seen = []

    def on_drawn(t0_ns: int, t1_ns: int) -> None:
        session.on_drawn(t0_ns, t1_ns)
        if not seen:
            seen.append(t1_ns)
            session.log.add(None, f"first frame drawn {time.process_time():.1f} s of CPU, "
                          f"{time.monotonic() - _STARTED:.1f} s after start")

    return on_drawn


_STARTED = time.monotonic()


def _render_files(args, session) -> tuple[int, list[Path]]:
    """Headless: the video of the whole run, and a PNG of the frame at --snapshot-at, else halfway
    through the run (the last frame when the run's length is not known in advance)."""
    from viewer.app import render_headless

    args.out.mkdir(exist_ok=True)
    video = args.out / args.video
    middle = None if session.stop_at_us is None else int(session.stop_at_us * 1e-6 * args.fps / 2)
    if args.snapshot_at is not None:
        middle = int(round(args.snapshot_at * args.fps))
    kept: dict = {}

    def frames():
        try:
            for i, frame in enumerate(session.frames_by_device_time(args.fps)):
                if middle is None or i <= middle:
                    kept["snapshot"] = frame
                kept["count"] = i + 1
                yield frame
        except KeyboardInterrupt:
            return  # Ctrl-C ends a headless run of a live board: the video so far is kept

    with validate.atomic_output(video) as tmp:  # a failed run keeps the last good video
        render_headless(frames(), tmp, size=args.size, fps=args.fps, on_drawn=_first_frame_noted(session))
    snapshot = video.with_suffix(".png")
    with validate.atomic_output(snapshot) as tmp:
        render_headless(iter([kept["snapshot"]]), tmp, size=args.size)
    return kept["count"], [video, snapshot]


def _run_manual(args, world, log) -> int:
    """Window with keyboard/mouse tilt through the same TiltSample path a board feeds."""
    from rig.manual import ManualTilt
    from viewer.app import run_window
    from viewer.frame import FrameState

    tilt = ManualTilt()

    def pull():
        world.step(tilt.poll())
        return FrameState(world.scene, world.meshes(), world.droplet_position.copy(), world.gravity_board.copy(),
                          {"source": "keyboard / mouse"})

    shown = run_window(pull, size=args.size, tilt=tilt, snapshot_dir=args.out)
    for e in world.events:
        log.add(e.t_us, f"{e.kind} {e.subject}")
    print(f"{shown} frames shown; state {world.state_hash()[:16]}")
    return 0


def _summary(session, frames: int, files: list[Path]) -> None:
    stats = session.link.decoder.stats
    world = session.world
    t_s = (world.t_us - session.first_t_us) * 1e-6 if world.t_us is not None else 0.0
    lines = [
        f"source:   {session.source}",
        f"samples:  {session.samples} over {t_s:.2f} s of device time; {frames} frames rendered",
        f"decoder:  {stats.frames_ok} frames ok, {stats.crc_errors} CRC errors, {stats.malformed} malformed, "
        f"{stats.dropped} dropped, {stats.bytes_skipped} bytes skipped",
        f"events:   {len(world.events)} ({', '.join(sorted({e.kind for e in world.events})) or 'none'})",
        f"droplet:  at {tuple(round(float(v), 3) for v in world.droplet_position)} m, "
        f"volume {world.droplet.volume:.4g} m^3, {len(world.statics)} static droplets left",
        f"state:    {world.state_hash()}",
    ]
    lines += [f"wrote:    {p}" for p in files]
    print("\n".join(lines))
    sys.stdout.flush()
