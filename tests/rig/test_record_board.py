"""`droplet-rig record` of the emulated board and `droplet-rig board`'s clean stop (issue 17):
real processes, the real firmware in tilt-emu, real ptys and files."""
from __future__ import annotations

import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
import serial

from rig import protocol as P
from rig.board import START_BYTE, BoardOptions, EmulatedBoard
from rig.trace import decode_raw, read_trace

ROOT = Path(__file__).resolve().parents[2]
SCRIPT = ROOT / "rig" / "data" / "firmware" / "still_biased.yaml"
CLI = [sys.executable, "-m", "rig.cli"]


@pytest.mark.slow
def test_record_of_the_emulated_board_records_its_frames_and_what_it_sent(tmp_path):
    out = tmp_path / "board.mcap"
    board = EmulatedBoard(SCRIPT, BoardOptions(speed=1.0))
    with board:
        proc = subprocess.run(CLI + ["record", "--port", board.port, "-o", str(out), "--duration", "2",
                                     "--quiet", "--command", "REQUEST_HELLO", "--command", "set_rate:100"],
                              capture_output=True, text=True, timeout=60, cwd=ROOT)
        assert proc.returncode == 0, proc.stderr
        assert not re.search(r"\b0 frames", proc.stdout) and "(2 commands)" in proc.stdout
        # the host closed the port: the emulator ends by itself
        assert board.wait(10) == 0
    trace = read_trace(out, load_samples=True)
    assert trace.recovery.complete
    frames = [f for _, f in decode_raw(trace.raw)[0]]
    samples = [f for f in frames if isinstance(f, P.Sample)]
    assert isinstance(frames[0], P.Hello) and len(samples) > 100
    acks = [f for f in frames if isinstance(f, P.Ack)]
    assert [(a.command, a.tag, a.result) for a in acks] == [(P.CommandId.REQUEST_HELLO, 1, P.AckResult.OK),
                                                            (P.CommandId.SET_RATE, 2, P.AckResult.OK)]
    # what record sent: the wake-up byte, then the two commands, on /rig/tx and /rig/commands
    sent = b"".join(d for _, d in trace.sent)
    assert sent == START_BYTE + P.encode(P.Command(P.CommandId.REQUEST_HELLO, 1, 0)) + \
        P.encode(P.Command(P.CommandId.SET_RATE, 2, 100))
    assert [(c["type"], c["command"], c["tag"], c["arg"]) for c in trace.commands_json] == [
        ("COMMAND", P.CommandId.REQUEST_HELLO, 1, 0), ("COMMAND", P.CommandId.SET_RATE, 2, 100)]
    steps = [b.t_us - a.t_us for a, b in zip(samples, samples[1:])]
    assert set(steps) == {10000}  # the board took the SET_RATE (sent with the wake-up byte, before its first SAMPLE)
    inspect = subprocess.run(CLI + ["inspect", str(out)], capture_output=True, text=True, timeout=60, cwd=ROOT)
    assert "commands REQUEST_HELLO, SET_RATE" in inspect.stdout


def test_record_rejects_an_unknown_command_in_one_line(tmp_path):
    proc = subprocess.run(CLI + ["record", "--port", "/dev/null", "-o", str(tmp_path / "x.mcap"),
                                 "--command", "LEVELL"], capture_output=True, text=True, timeout=60, cwd=ROOT)
    assert proc.returncode == 2
    assert proc.stderr.count("\n") == 1 and "--command 'LEVELL': unknown command" in proc.stderr
    assert not (tmp_path / "x.mcap").exists()


def _children(pid: int) -> list[int]:
    try:
        text = Path(f"/proc/{pid}/task/{pid}/children").read_text()
    except FileNotFoundError:
        return []
    return [int(x) for x in text.split()]


def _alive(pid: int) -> bool:
    try:
        state = Path(f"/proc/{pid}/stat").read_text().split(")")[-1].split()[0]
    except FileNotFoundError:
        return False
    return state != "Z"


def _start_board_command(link: Path):
    proc = subprocess.Popen(CLI + ["board", "--trajectory", str(SCRIPT), "--speed", "1", "--link", str(link)],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=ROOT)
    port = proc.stdout.readline().strip()
    assert port.startswith("/dev/"), proc.stderr.read() if proc.poll() is not None else port
    deadline = time.monotonic() + 10
    while not _children(proc.pid) and time.monotonic() < deadline:
        time.sleep(0.02)
    (emu,) = _children(proc.pid)
    args = Path(f"/proc/{emu}/cmdline").read_bytes().split(b"\0")
    table = Path(args[args.index(b"--table") + 1].decode())
    assert table.exists() and link.is_symlink() and os.readlink(link) == port
    return proc, port, emu, table.parent


@pytest.mark.slow
@pytest.mark.parametrize("sig,started", [(signal.SIGTERM, False), (signal.SIGINT, False), (signal.SIGTERM, True)],
                         ids=["sigterm-waiting", "sigint-waiting", "sigterm-running"])
def test_board_command_stops_its_emulator_and_removes_its_files_on_a_signal(tmp_path, sig, started):
    link = tmp_path / "board-link"
    proc, port, emu, folder = _start_board_command(link)
    host = None
    try:
        if started:  # a host has woken the board and reads it
            host = serial.Serial(port, 115200, timeout=0.5)
            host.write(START_BYTE)
            assert host.read(64), "the board runs"
        proc.send_signal(sig)
        assert proc.wait(15) == 128 + sig
        deadline = time.monotonic() + 5
        while _alive(emu) and time.monotonic() < deadline:
            time.sleep(0.02)
        assert not _alive(emu), "tilt-emu still running"
        assert not folder.exists() and not link.exists() and not link.is_symlink()
        assert "Traceback" not in proc.stderr.read()
    finally:
        if host is not None:
            host.close()
        if proc.poll() is None:
            proc.kill()
        if _alive(emu):
            os.kill(emu, signal.SIGKILL)
