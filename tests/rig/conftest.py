"""Fixtures for the rig tests: a small tilt script with every fault, its synthesized trace, the CLI."""
from __future__ import annotations

import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
CLI = ROOT / ".venv" / "bin" / "droplet-rig"

SCRIPT = textwrap.dedent("""\
    name: test-tilt
    rate_hz: 200
    seed: 5
    duration: 4.0
    keyframes:
      - {t: 0}
      - {t: 1.5, pitch: 30}
      - {t: 3.0, pitch: -15, roll: 20, yaw: 40}
    shake:
      - {from: 3.2, to: 3.6, amplitude_g: 1.0, freq_hz: 5, axis: [0, 1, 0]}
    sensor: {accel_noise_mg: 3, gyro_noise_dps: 0.05, gyro_bias_dps: [1, -2, 0.5]}
    faults:
      - {at: 0.5, kind: garbage, bytes: 40}
      - {at: 1.0, kind: crc_error}
      - {at: 1.6, kind: gap, duration: 0.1}
      - {at: 2.2, kind: truncate}
      - {at: 2.6, kind: unplug, duration: 0.3}
""")


@pytest.fixture(scope="session")
def script_path(tmp_path_factory) -> Path:
    path = tmp_path_factory.mktemp("scripts") / "test-tilt.yaml"
    path.write_text(SCRIPT)
    return path


@pytest.fixture(scope="session")
def trace_path(tmp_path_factory, script_path) -> Path:
    from rig.synth import write_synth_trace

    out = tmp_path_factory.mktemp("traces") / "test-tilt.mcap"
    write_synth_trace(script_path, out)
    return out


def run_cli(*args, timeout=60, **kw) -> subprocess.CompletedProcess:
    """Run the real console script; returns the completed process (text mode)."""
    cmd = [str(CLI) if CLI.exists() else sys.executable, *([] if CLI.exists() else ["-m", "rig.cli"]), *map(str, args)]
    return subprocess.run(cmd, capture_output=True, text=True, timeout=timeout, cwd=ROOT, **kw)


def assert_one_line_error(proc: subprocess.CompletedProcess, code: int, *words: str) -> str:
    """The process failed with `code` and one line on stderr, no traceback, containing `words`."""
    assert proc.returncode == code, (proc.returncode, proc.stdout, proc.stderr)
    err = proc.stderr.strip()
    assert "Traceback" not in proc.stderr, proc.stderr
    assert len(err.splitlines()) == 1, err
    for w in words:
        assert w in err, (w, err)
    return err


@pytest.fixture
def cli():
    """The CLI runner: cli(*args) -> CompletedProcess."""
    return run_cli


@pytest.fixture
def one_line_error():
    """The checker for a one-line error: one_line_error(proc, code, *words) -> the line."""
    return assert_one_line_error
