"""The firmware build (`make -C firmware all`) and the emulator's and CLI's handling of bad input."""
from __future__ import annotations

import subprocess
import sys

import pytest

from rig.bench_firmware import FLASH_MAX, RAM_MAX, sizes
from rig.board import BUILD_DIR, ELF, EMULATOR, ensure_built


def test_firmware_fits_beside_the_bootloader():
    ensure_built()
    flash, ram = sizes()
    assert 2000 < flash <= FLASH_MAX and 100 < ram <= RAM_MAX
    out = subprocess.run(["make", "-C", str(ELF.parent.parent), "size"], capture_output=True, text=True)
    assert out.returncode == 0 and f"flash {flash} B" in out.stdout and f"RAM (static) {ram} B" in out.stdout
    hex_lines = (BUILD_DIR / "tilt.hex").read_text().split()
    assert all(line.startswith(":") for line in hex_lines) and hex_lines[-1] == ":00000001FF"
    assert (BUILD_DIR / "host" / "libtiltcore.so").exists()


def test_emulator_rejects_bad_arguments_and_tables(tmp_path):
    ensure_built()
    assert subprocess.run([str(EMULATOR), "--help"], capture_output=True).returncode == 0
    bad_table = tmp_path / "bad.bin"
    bad_table.write_bytes(b"NOTATABLE" + bytes(40))
    proc = subprocess.run([str(EMULATOR), "--firmware", str(ELF), "--table", str(bad_table)],
                          capture_output=True, text=True)
    assert proc.returncode == 2 and "byte 0" in proc.stderr and proc.stdout == ""
    proc = subprocess.run([str(EMULATOR), "--firmware", str(ELF), "--table", str(bad_table), "--unplug", "5:1"],
                          capture_output=True, text=True)
    assert proc.returncode == 2 and "--unplug" in proc.stderr


@pytest.mark.slow
def test_board_command_bad_input_is_one_line(tmp_path):
    script = tmp_path / "s.yaml"
    script.write_text("keyframes:\n  - {t: 0, pitch: 0, roll: 0}\n  - {t: 1, pitch: 95, roll: 0}\n")
    for args, needle in ([str(tmp_path / "missing.yaml")], "missing.yaml"), ([str(script)], "s.yaml:3"), \
            ([str(script), "--unplug-sensor", "4:2"], "--unplug-sensor"):
        proc = subprocess.run([sys.executable, "-m", "rig.cli", "board", "--trajectory", *args],
                              capture_output=True, text=True, timeout=30)
        assert proc.returncode == 2, proc.stderr
        assert needle in proc.stderr and "Traceback" not in proc.stderr


def test_board_command_runs_until_the_host_closes():
    import serial

    from rig.protocol import Decoder, Hello, Sample

    script = ELF.parent.parent.parent / "rig" / "data" / "firmware" / "still_biased.yaml"
    proc = subprocess.Popen([sys.executable, "-m", "rig.cli", "board", "--trajectory", str(script),
                             "--speed", "0", "--who-am-i", "0x98"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        port = proc.stdout.readline().strip()
        assert port.startswith("/dev/")
        with serial.Serial(port, 115200, timeout=0.2) as ser:
            ser.write(b"\x00")
            dec, frames = Decoder(), []
            while sum(isinstance(f, Sample) for f in frames) < 20:
                frames += dec.feed(ser.read(4096))
        assert isinstance(frames[0], Hello) and frames[0].who_am_i == 0x98
        assert proc.wait(15) == 0, "the board stops when the host closes the port"
    finally:
        if proc.poll() is None:
            proc.kill()
        proc.wait()
        proc.stdout.close()
        proc.stderr.close()
