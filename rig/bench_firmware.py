"""`droplet-rig bench firmware`: flash/RAM use of tilt.elf and the emulated board's speed against
real time while Python reads (and decodes) the pty, peers side by side, medians of repeats."""
from __future__ import annotations

import argparse
import os
import re
import statistics
import subprocess
import time
from importlib import resources

from rig import benchdoc
from rig.board import ELF, START_BYTE, BoardOptions, EmulatedBoard, FrameReader, ensure_built
from rig.errors import Failure
from rig.protocol import Ack, Command, CommandId, Decoder, Sample, encode

SCRIPT = resources.files("rig") / "data" / "firmware" / "still_biased.yaml"
FLASH_MAX, RAM_MAX = 30720, 1536


def sizes() -> tuple[int, int]:
    """(flash, static RAM) bytes of tilt.elf: .text + .data, .data + .bss."""
    out = subprocess.run(["avr-size", "-A", str(ELF)], capture_output=True, text=True, check=True).stdout
    sec = {p[0]: int(p[1]) for p in (line.split() for line in out.splitlines()) if len(p) >= 2 and p[1].isdigit()}
    return sec.get(".text", 0) + sec.get(".data", 0), sec.get(".data", 0) + sec.get(".bss", 0)


def run_once(emulated_s: float, speed: float, rate_hz: int, decode: bool) -> tuple[float, float]:
    """(wall seconds for the board to deliver `emulated_s` of samples to this process, percentage
    of emulated CPU cycles the ATmega328P was awake)."""
    import serial

    board = EmulatedBoard(SCRIPT, BoardOptions(speed=speed, verbose=True))
    with board:
        ser = serial.Serial(board.port, 115200, timeout=0.2)
        t0 = time.perf_counter()
        ser.write(START_BYTE)
        if rate_hz != 200:
            ser.write(encode(Command(CommandId.SET_RATE, 1, rate_hz)))
            FrameReader(ser).read_until(lambda fs: isinstance(fs[-1], Ack), 30)
            t0 = time.perf_counter()  # time from the rate change on; the board's clock goes on
        if decode:
            reader = FrameReader(ser, Decoder())
            first = reader.read_until(lambda fs: isinstance(fs[-1], Sample), 30)[-1].t
            reader.read_until(lambda fs: isinstance(fs[-1], Sample) and fs[-1].t >= first + emulated_s,
                              emulated_s / max(speed, 0.5) + 120)
        else:
            # 31 bytes per sample at 200 Hz plus one 17-byte STATUS a second
            want, got = int(emulated_s * (200 * 31 + 17)), 0
            while got < want:
                got += len(ser.read(65536))
        wall = time.perf_counter() - t0
        ser.close()
        board.wait(10)
    match = re.search(r"CPU awake ([0-9.]+) %", board.stderr_text)
    return wall, float(match.group(1)) if match else float("nan")


def run(args: argparse.Namespace) -> int:
    ensure_built()
    flash, ram = sizes()
    repeats = 1 if args.quick else 3
    span = 10.0 if args.quick else 30.0
    peers = [("speed 0, 200 Hz, Python reads + decodes (rig.protocol)", span, 0.0, 200, True),
             ("speed 0, 200 Hz, Python reads raw bytes", span, 0.0, 200, False),
             ("speed 0, 1000 Hz tick (SET_RATE; every 3rd sample sent, 333 Hz), reads + decodes", span, 0.0, 1000,
              True),
             ("speed 1 (real-time pacing), 200 Hz, reads + decodes", 5.0, 1.0, 200, True)]
    rows, awake_200, awake_1000, loads = [], None, None, []
    for name, emulated_s, speed, rate, decode in peers:
        loads.append(os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan"))
        runs = [run_once(emulated_s, speed, rate, decode) for _ in range(repeats)]
        med = statistics.median(w for w, _ in runs)
        awake = statistics.median(a for _, a in runs)
        rows.append(f"| {name} | {emulated_s:g} | {med:.2f} | {emulated_s / med:.1f}x | {awake:.0f} % |")
        if rate == 200 and speed == 0 and awake_200 is None:
            awake_200 = awake
        if rate == 1000:
            awake_1000 = awake
        print(rows[-1], flush=True)
    if flash > FLASH_MAX or ram > RAM_MAX:
        raise Failure(f"firmware too big: flash {flash} B (max {FLASH_MAX}), RAM {ram} B (max {RAM_MAX})")
    md = "\n".join([
        "## Firmware",
        "",
        "`droplet-rig bench firmware` (" + ("quick, " if args.quick else "") + f"median of {repeats}); "
        + benchdoc.machine_line() + f". Taken while other jobs shared the machine (load average {min(loads):.1f} "
        f"to {max(loads):.1f} on its {os.cpu_count()} cores while measuring: the wall times, not the cycle counts, "
        "grow with it).",
        "",
        f"Size of `firmware/build/tilt.elf` (avr-gcc -Os, ATmega328P): **flash {flash} B** of {FLASH_MAX} B "
        f"(beside the bootloader), **static RAM {ram} B** of {RAM_MAX} B (.data + .bss; the stack uses the rest "
        "of the 2 KB).",
        "",
        "Emulated board (`tilt-emu`, libsimavr 1.6, the same .elf) against real time, Python reading the pty "
        "(script `rig/data/firmware/still_biased.yaml`, wall time from the first host byte; goal >= 5x at speed 0):",
        "",
        "| configuration | emulated s | wall s | emulated / real | AVR CPU awake |",
        "|---|---|---|---|---|",
        *rows,
        "",
        "The emulator's speed follows the AVR's load: sleeping cycles are skipped, awake ones cost about "
        "30 ns each. \"AVR CPU awake\" is the share of emulated cycles not asleep (the whole run, start-up "
        "included, and for the 1000 Hz row its first 0.5 s at 200 Hz). The sensor read runs on the TWI "
        "interrupt, started by the timer tick, so the CPU sleeps through the bus transfer.",
        "",
        f"At 200 Hz a tick with its SAMPLE keeps the 16 MHz AVR awake for about "
        f"{awake_200 / 100 * 16e6 / 200:,.0f} cycles ({awake_200 / 100 / 200 * 1e3:.2f} ms: sensor read "
        "interrupts, filter, frame, UART interrupts; 19,840 with the polled read and the shift-loop CRC before). "
        f"At a 1000 Hz tick with every 3rd sample sent (115200 baud) about {awake_1000 / 100 * 16e6 / 1000:,.0f} "
        f"cycles a tick ({awake_1000:.0f} % of the CPU): every tick is served (`tests/firmware/test_rate.py` "
        "checks consecutive sequence numbers and tx_dropped = 0). Sending every sample at 1000 Hz (500000 baud) "
        "would take a little more than the whole CPU, so the firmware sends at most 800 SAMPLE frames a second "
        "(docs/protocol.md, Bandwidth).",
    ])
    print(md)
    if not args.no_write:
        benchdoc.update_section(args.bench, md)
    return 0
