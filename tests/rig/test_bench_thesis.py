"""`droplet-rig bench thesis --quick` on a reduced set (chapters 4 and 7, two runs), twice: the
report's structure, the plots, and that everything but the times repeats exactly (the `det`
part of --json: milestones, triangle counts, state hashes). No time is checked."""
from __future__ import annotations

import json
import subprocess

import pytest

from tests.rig.conftest import CLI

ONLY = "ch4,ch7"


def _run(tmp, tag):
    out = tmp / tag
    out.mkdir()
    cmd = [str(CLI), "bench", "thesis", "--quick", "--runs", "2", "--only", ONLY, "--json", str(out / "r.json"),
           "--plots", str(out / "plots"), "--doc", str(out / "doc.md")]
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=900)
    assert proc.returncode == 0, proc.stderr[-3000:]
    return out, proc


@pytest.fixture(scope="module")
def two_runs(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("thesis")
    return _run(tmp, "one"), _run(tmp, "two")


@pytest.mark.slow
def test_report_structure(two_runs):
    (out, proc), _ = two_runs
    doc = (out / "doc.md").read_text()
    for heading in ("# The thesis's experiments", "## Chapter 4", "## Chapter 7", "## Conclusions"):
        assert heading in doc
    assert "## Chapter 5" not in doc  # not asked for
    conclusions = doc.split("## Conclusions")[1].strip().splitlines()
    assert len(conclusions) == 2 + 5  # header, rule, the thesis's five conclusions
    assert "Tables 4.1, 4.2" in doc  # the thesis's numbers beside ours
    for name in ("fig4_1", "fig7_1", "fig7_2"):
        png = out / "plots" / f"{name}.png"
        assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
        assert f"plots/{name}.png" in doc
    assert "[" in proc.stderr and "/" in proc.stderr  # the progress bar
    r = json.loads((out / "r.json").read_text())
    assert set(r["det"]) == {"ch4", "ch7"}
    assert len(r["results"]["ch4"]["surface"]["marching"]["runs"]) == 2


def test_deterministic_but_the_times(two_runs):
    (a, _), (b, _) = two_runs
    ra, rb = (json.loads((x / "r.json").read_text()) for x in (a, b))
    assert ra["det"] == rb["det"]
    route = ra["det"]["ch4"]["route"]
    assert [e.split()[1] for e in route["events"]][:1] == ["merged"]  # route (a) starts with its merge
    assert ra["det"]["ch4"]["marching"]["triangles"] > 0
