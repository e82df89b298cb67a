"""Shared pytest options: `--port` runs the hardware tests against a real board."""
from __future__ import annotations


def pytest_addoption(parser):
    parser.addoption(
        "--port",
        default=None,
        help="serial port of a real board (e.g. /dev/ttyUSB0) for the hardware tests; "
        "without it they run on the emulated board",
    )
