"""Shared pytest options: `--port` runs the hardware tests against a real board; the
`emulated_board` fixture (a real board with --port, else the emulated one)."""
from __future__ import annotations

import os
import shutil
import subprocess
from pathlib import Path

import pytest
from hypothesis import settings

# CI explores the same hypothesis examples every run (a red CI is reproducible); at the desk the
# examples vary from run to run. No deadline: a loaded 2-core machine is not a failure.
settings.register_profile("ci", derandomize=True, deadline=None, print_blob=True)
settings.register_profile("dev", deadline=None, print_blob=True)
settings.load_profile("ci" if os.environ.get("CI") else "dev")


def pytest_addoption(parser):
    parser.addoption(
        "--port",
        default=None,
        help="serial port of a real board (e.g. /dev/ttyUSB0) for the hardware tests; "
        "without it they run on the emulated board",
    )


# --- hardware tests: the real board with --port, else the emulated board ----------------------
# A test taking the `emulated_board` fixture gets an open pyserial port of a board that has just
# started (its HELLO is the first frame to come). `@pytest.mark.board(script=..., speed=...,
# unplug=[(a, b)], who_am_i=..., eeprom=...)` configures the emulated board; tests marked `emulator_only`
# need the emulator's powers (unplugging the sensor, a clone's WHO_AM_I, scripted motion, byte
# comparisons) and are skipped on real hardware.
DEFAULT_BOARD_SCRIPT = Path(__file__).resolve().parent.parent / "rig" / "data" / "firmware" / "still_biased.yaml"


def pytest_configure(config):
    config.addinivalue_line("markers", "emulator_only: needs the emulated board's powers; skipped with --port")
    config.addinivalue_line("markers", "board(script, speed, unplug, who_am_i, eeprom): how the emulated board runs")


def pytest_collection_modifyitems(config, items):
    if not config.getoption("--port"):
        return
    skip = pytest.mark.skip(reason="needs the emulated board (unplug, clone WHO_AM_I, scripted motion)")
    for item in items:
        if item.get_closest_marker("emulator_only"):
            item.add_marker(skip)


@pytest.fixture
def emulated_board(request):
    """An open serial port of a freshly started board: --port's real board or the emulated one."""
    import serial

    from rig.board import START_BYTE, BoardOptions, EmulatedBoard

    port = request.config.getoption("--port")
    if port:
        # Opening resets an Uno/Nano (DTR): its HELLO comes after the bootloader, in 1-2 s. No start
        # byte here: a real board runs by itself, and a byte could confuse an old bootloader.
        ser = serial.Serial(port, 115200, timeout=0.2)
        yield ser
        ser.close()
        return
    kw = dict(request.node.get_closest_marker("board").kwargs) if request.node.get_closest_marker("board") else {}
    options = BoardOptions(speed=kw.get("speed", 0.0), unplug=list(kw.get("unplug", [])),
                           who_am_i=kw.get("who_am_i"), eeprom=kw.get("eeprom"))
    board = EmulatedBoard(kw.get("script", DEFAULT_BOARD_SCRIPT), options)
    board.start()
    ser = serial.Serial(board.port, 115200, timeout=0.2)
    ser.write(START_BYTE)
    try:
        yield ser
    finally:
        ser.close()
        try:
            board.wait(10)  # the emulator ends when the host closes the port
        finally:
            board.close()


# --- a virtual display for the window tests ---------------------------------------------------
@pytest.fixture
def xvfb_display():
    """The DISPLAY (":N") of an Xvfb server started for this test (skip if Xvfb is missing)."""
    if shutil.which("Xvfb") is None:
        pytest.skip("Xvfb is not installed (scripts/install-system-packages.sh installs xvfb)")
    read_fd, write_fd = os.pipe()
    proc = subprocess.Popen(["Xvfb", "-displayfd", str(write_fd), "-screen", "0", "800x600x24", "-nolisten", "tcp"],
                            pass_fds=(write_fd,), stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    os.close(write_fd)
    with os.fdopen(read_fd) as r:
        number = r.readline().strip()  # Xvfb writes the display number it chose once it is ready
    if not number:
        proc.kill()
        pytest.fail(f"Xvfb did not start: {proc.stderr.read().decode(errors='replace')[-500:]}")
    yield f":{number}"
    proc.terminate()
    proc.wait(timeout=10)


# --- no serial reader outlives its test ------------------------------------------------------
# pty numbers are reused: a Link left running (reconnect on) after its test's pty closed reopens
# the same /dev/pts/N when a later test's server gets that number, holds its exclusive lock and
# eats its bytes (seen as "/dev/pts/0: busy: another program has it open" in a record test).
@pytest.fixture(autouse=True)
def _no_leftover_link_threads():
    import threading

    before = {t.ident for t in threading.enumerate()}
    yield
    left = [t for t in threading.enumerate()
            if t.ident not in before and t.is_alive() and t.name.startswith("link ")]
    if left:
        for t in left:
            t.join(2.0)
        left = [t for t in left if t.is_alive()]
    assert not left, f"serial reader threads still running after the test: {[t.name for t in left]}"
