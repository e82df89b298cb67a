"""The thesis routes as the real firmware sends them: recorded through the emulated board.

`python -m rig.routes.board_traces [a b c d]` runs each route's tilt script
(rig/routes/traces/<route>.yaml) on the emulated board (the firmware binary in simavr, its
virtual MPU-6050 following the script's trajectory, no command sent but the wake-up byte) and
writes every byte the board sends into rig/routes/traces/<route>.mcap, the trace `droplet-rig run`
replays when the emulated board is not built.

The bytes do not depend on the wall clock (the emulator's sensor registers follow emulated time,
its noise a seeded hash), so a rerun gives the same raw channel byte for byte. The chunks written
are cut from those bytes, not from how the pty reads came: one chunk per CHUNK_US of device
time, at frame ends, each stamped with its last sample's device time, so the file replays at the
board's own pace and is the same file every run but for its creation date.
"""
from __future__ import annotations

import sys
import time
from pathlib import Path

from rig import protocol as P
from rig.board import START_BYTE, BoardOptions, EmulatedBoard
from rig.errors import Failure
from rig.routes.autopilot import TRACES_DIR
from rig.routes.catalog import ROUTES
from rig.trace import TraceWriter

CHUNK_US = 10_000  # device time per recorded chunk (2 SAMPLEs at 200 Hz)
READ_TIMEOUT_S = 60.0  # no byte from the board for this long (wall): it hangs


def board_trace_path(route: str) -> Path:
    """Where the firmware's trace of a route lives (next to its tilt script)."""
    return TRACES_DIR / f"{route}.mcap"


def board_bytes(route: str, speed: float = 0.0) -> bytes:
    """Every byte the emulated board sends for a route's tilt script, from power-up to the end of
    its first SAMPLE at or past the script's end (the port is closed there: the emulator stops)."""
    import serial

    board = EmulatedBoard(TRACES_DIR / f"{route}.yaml", BoardOptions(speed=speed))
    end_us = int(round(board.script.duration * 1e6))
    decoder = P.Decoder()
    out = bytearray()
    with board, serial.Serial(board.port, 115200, timeout=0.2) as port:
        port.write(START_BYTE)
        last = time.monotonic()
        while True:
            data = port.read(65536)
            if not data:
                if board.process.poll() is not None:
                    raise Failure(f"route {route}: the emulated board stopped before the end of its script")
                if time.monotonic() - last > READ_TIMEOUT_S:
                    raise Failure(f"route {route}: the emulated board sent nothing for {READ_TIMEOUT_S:.0f} s")
                continue
            last = time.monotonic()
            pos = 0
            while pos < len(data):
                end = data.find(b"\x00", pos)
                end = len(data) if end < 0 else end + 1
                piece = data[pos:end]
                out += piece
                pos = end
                for frame in decoder.feed(piece):
                    if isinstance(frame, P.Sample) and frame.t_us >= end_us:
                        return bytes(out)


def device_chunks(raw: bytes, chunk_us: int = CHUNK_US) -> list[tuple[bytes, int]]:
    """Split the board's bytes at frame ends into chunks of about chunk_us of device time each;
    (bytes, device time in ns of the chunk's last SAMPLE) per chunk, in order."""
    decoder = P.Decoder()
    chunks: list[tuple[bytes, int]] = []
    start = 0
    t_us = 0
    chunk_start_us = None
    pos = 0
    while pos < len(raw):
        end = raw.find(b"\x00", pos)
        end = len(raw) if end < 0 else end + 1
        for frame in decoder.feed(raw[pos:end]):
            if isinstance(frame, P.Sample):
                t_us = frame.t_us
                if chunk_start_us is None:
                    chunk_start_us = t_us
        pos = end
        if chunk_start_us is not None and t_us - chunk_start_us >= chunk_us - 1:
            chunks.append((raw[start:pos], t_us * 1000))
            start, chunk_start_us = pos, None
    if start < len(raw):
        chunks.append((raw[start:], t_us * 1000))
    return chunks


def write_board_trace(route: str, raw: bytes, path: Path | None = None) -> Path:
    """Write the board's bytes for a route as an MCAP trace (see the module docstring)."""
    path = path or board_trace_path(route)
    with TraceWriter(path, port="emulated board", baud=115200, source="emulated board (rig.routes.board_traces)",
                     extra={"route": route, "script": f"rig/routes/traces/{route}.yaml"},
                     chunk_size=1 << 20) as writer:  # big MCAP chunks: package data compresses better
        for data, t_ns in device_chunks(raw):
            writer.write_chunk(data, t_ns)
    return path


def main(argv: list[str]) -> int:
    names = argv or sorted(ROUTES)
    for name in names:
        if name not in ROUTES:
            print(f"unknown route {name!r} (known: {', '.join(sorted(ROUTES))})", file=sys.stderr)
            return 2
        t0 = time.monotonic()
        raw = board_bytes(name)
        path = write_board_trace(name, raw)
        print(f"route {name}: {len(raw)} bytes from the emulated board in {time.monotonic() - t0:.1f} s -> {path}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
