"""`replay TRACE --report` and `run --report`: the run's frames, simulation, milestones and the
per-stage latency, through the daemon's own path (replay:// -> Link -> Session -> World -> viewer)."""
from __future__ import annotations

import json

import pytest

from rig.cli import main
from rig.routes.board_traces import board_trace_path

STAGES = {"parse", "sim", "surface", "render", "sample_to_mesh", "sample_to_frame"}


def check_structure(report: dict) -> None:
    assert set(report["frames"]) == {"ok", "crc_errors", "dropped", "bytes_skipped"}
    assert set(report["sim"]) == {"steps", "held_tilts", "final_state_sha256", "water_start", "water_end", "merges"}
    assert set(report["timing_ms"]) == STAGES
    for m in report["milestones"]:
        assert set(m) == {"name", "t", "subject"}
    times = [m["t"] for m in report["milestones"]]
    assert times == sorted(times)


def _replay_report(path) -> dict:
    """The --report of route c's board trace replayed without rendering, as fast as it goes."""
    assert main(["replay", str(board_trace_path("c")), "--report", str(path), "--no-render", "--speed", "0"]) == 0
    return json.loads(path.read_text())


@pytest.fixture(scope="module")
def replay_report(tmp_path_factory) -> dict:
    return _replay_report(tmp_path_factory.mktemp("replay") / "r.json")


@pytest.mark.slow
def test_replay_report_without_rendering(replay_report):
    report = replay_report
    check_structure(report)
    assert 0 < report["sim"]["steps"] < report["frames"]["ok"]  # the SAMPLEs (HELLO and STATUS aside)
    assert report["frames"]["crc_errors"] == 0 and report["frames"]["dropped"] == 0
    assert report["sim"]["water_end"] == pytest.approx(report["sim"]["water_start"], rel=1e-9)
    t = report["timing_ms"]
    assert t["sample_to_mesh"]["n"] == report["sim"]["steps"]   # each sample reached a mesh
    assert t["render"]["n"] == 0 and t["sample_to_frame"]["n"] == 0  # nothing drawn
    assert t["sample_to_mesh"]["p50"] <= t["sample_to_mesh"]["p99"] <= t["sample_to_mesh"]["max"]
    assert {"name": "stopped", "subject": "floor_4"}.items() <= report["milestones"][-1].items()  # route c's


@pytest.mark.slow
def test_replay_report_twice_gives_the_same_simulation(replay_report, tmp_path):
    again = _replay_report(tmp_path / "r.json")
    assert again["sim"] == replay_report["sim"]
    assert again["milestones"] == replay_report["milestones"]


@pytest.mark.slow
def test_run_report_with_rendering_times_every_stage(tmp_path):
    out = tmp_path / "run.json"
    rc = main(["run", "--trace", str(board_trace_path("c")), "--headless", "--duration", "1.5", "--fps", "10",
               "--size", "160x120", "--out", str(tmp_path / "o"), "--report", str(out), "--quiet"])
    assert rc == 0
    report = json.loads(out.read_text())
    check_structure(report)
    t = report["timing_ms"]
    assert t["render"]["n"] >= 14 and t["sample_to_frame"]["n"] == report["sim"]["steps"]
    assert t["sample_to_frame"]["p50"] >= t["sample_to_mesh"]["p50"] > 0
