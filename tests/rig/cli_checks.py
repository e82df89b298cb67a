"""Shared by the bad-input suite and the issue 18 table tests: a valid tilt script and the check of
a one-line error."""
from __future__ import annotations

from pathlib import Path

CLI = Path(__file__).resolve().parents[2] / ".venv" / "bin" / "droplet-rig"  # the console script

GOOD_SCRIPT = "keyframes:\n  - {t: 0}\n  - {t: 0.5, pitch: 5}\n"


def assert_one_line(code: int, err: str, expected_code: int, *words: str) -> str:
    assert "Traceback" not in err, err
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert code == expected_code, (code, err)
    for word in words:
        assert word in lines[0], (word, lines[0])
    return lines[0]
