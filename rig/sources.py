"""Where the tilt comes from: a board found on USB, a named port, a trace, or the emulated board.

`open_source()` returns an open, started `Link` and what it reads from. With no board plugged
in, the bundled thesis route (rig/routes/traces) plays through the emulated board running the
real firmware (or, if the firmware is not built, through `replay://` of the route's trace as the
firmware sent it, rig/routes/traces/<route>.mcap).
"""
from __future__ import annotations

import time
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from urllib.parse import quote

from rig import protocol as P
from rig.errors import BadInput
from rig.link import Link

HANDSHAKE_S = 3.5  # an Uno/Nano resets when the port opens and needs 1-3 s before its HELLO


@dataclass
class Source:
    """An open tilt source: the started link, a label for the HUD, how long it lasts (device s,
    None: until it ends), and what to close afterwards."""

    link: Link
    label: str
    duration_s: float | None = None
    closers: list = field(default_factory=list)
    first_frames: list = field(default_factory=list)  # frames read during the handshake
    board: bool = False  # a board on a port (its silences are real), not a replay or the emulator

    def close(self) -> None:
        """Stop the link, then whatever serves it (emulator process)."""
        self.link.stop()
        for close in reversed(self.closers):
            close()


def route_trace(name: str, merge: str = "thesis") -> Path:
    """Path of the bundled tilt trace of thesis route `name` (a, b, c or d) for the merge mode
    (`<name>.<merge>.yaml` where the route was driven for that mode on its own: route d with
    momentum merges takes 48 s where the thesis's take 77; else `<name>.yaml`)."""
    folder = resources.files("rig.routes") / "traces"
    own = Path(str(folder / f"{name}.{merge}.yaml"))
    if own.exists():
        return own
    path = Path(str(folder / f"{name}.yaml"))
    if not path.exists():
        raise BadInput(f"no bundled route {name!r} (have: a, b, c, d)")
    return path


def _start(link: Link, raw_sink=None) -> Link:
    link.raw_sink = raw_sink
    return link.start()


def from_port(port: str, baud: int, raw_sink=None) -> Source:
    """A board (or any pyserial URL) on `port`."""
    return Source(_start(Link(port, baud), raw_sink), f"board {port}", board=True)


def from_trace(path: Path, speed: float, raw_sink=None) -> Source:
    """A recorded trace (.mcap) or a tilt script (.yaml), served by replay:// at `speed`."""
    if not path.exists():
        raise BadInput(f"{path}: no such trace")
    duration = None
    if path.suffix.lower() in (".yaml", ".yml"):
        from rig.script import load_script

        duration = load_script(path).duration
    url = f"replay://{quote(str(path.resolve()))}?speed={speed}"
    link = Link(url, reconnect=False, queue_size=4096, backpressure=True)
    return Source(_start(link, raw_sink), f"trace {path.name}", duration)


def from_emulated(script_path: Path, speed: float, raw_sink=None) -> Source:
    """The emulated board running the real firmware on the tilt script at `speed` (0 = flat out)."""
    from rig.board import START_BYTE, BoardOptions, EmulatedBoard

    board = EmulatedBoard(script_path, BoardOptions(speed=speed))
    pty = board.start()
    try:
        link = _start(Link(pty, reconnect=False, queue_size=4096, backpressure=True), raw_sink)
    except Exception:
        board.close()
        raise
    link.write(START_BYTE)
    return Source(link, f"emulated board ({script_path.name})", board.script.duration, [board.close])


def emulator_built() -> bool:
    """True when the emulated board and the firmware it runs are built."""
    from rig.board import ELF, EMULATOR

    return Path(EMULATOR).exists() and Path(ELF).exists()


def find_board(baud: int, raw_sink=None, log=print) -> Source | None:
    """The first likely board on USB that answers with HELLO within HANDSHAKE_S, or None."""
    from rig.ports import list_ports

    for info in list_ports():
        if info.board is None:
            continue
        try:
            link = _start(Link(info.device, baud), raw_sink)
        except BadInput as exc:
            log(f"skipping {info.device}: {exc}")
            continue
        link.send(P.Command(P.CommandId.REQUEST_HELLO, 1, 0))
        deadline = time.monotonic() + HANDSHAKE_S
        held = []
        while time.monotonic() < deadline:
            frame = link.get(0.1)
            if frame is None:
                continue
            held.append(frame)
            if isinstance(frame, P.Hello):
                return Source(link, f"board {info.device} ({info.board})", first_frames=held, board=True)
        link.stop()
        log(f"skipping {info.device} ({info.board}): no HELLO within {HANDSHAKE_S:.1f} s")
    return None


def open_source(port: str | None, trace: Path | None, emulated: Path | None, route: str, baud: int,
                speed: float, raw_sink=None, log=print, merge: str = "thesis") -> Source:
    """The source the user asked for, else a board found on USB, else the bundled route."""
    if port:
        return from_port(port, baud, raw_sink)
    if trace:
        return from_trace(trace, speed, raw_sink)
    if emulated:
        return from_emulated(emulated, speed, raw_sink)
    board = find_board(baud, raw_sink, log)
    if board is not None:
        return board
    path = route_trace(route, merge)
    if emulator_built():
        log(f"no board found: playing thesis route {route} on the emulated board")
        return from_emulated(path, speed, raw_sink)
    recorded = path.with_suffix(".mcap")
    log(f"no board found and the emulated board is not built (make firmware): replaying route {route} "
        "as the firmware sent it")
    return from_trace(recorded if recorded.exists() else path, speed, raw_sink)


def check_speed(speed: float) -> float:
    """A valid speed factor (>= 0), else BadInput."""
    if not speed >= 0:
        raise BadInput(f"--speed must be 0 (as fast as possible) or positive, not {speed}")
    return speed

