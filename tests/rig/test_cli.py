"""The real console script: exit codes 0/1/2, one-line errors without tracebacks, outputs."""
import csv
import json
import os
import subprocess
import time

import pytest

from rig.trace import read_trace

COMMANDS = ["ports", "record", "inspect", "replay", "synth", "demo", "calibrate", "board"]


@pytest.mark.slow
@pytest.mark.parametrize("command", COMMANDS)
def test_help_everywhere(cli, command):
    proc = cli(command, "--help")
    assert proc.returncode == 0 and "usage: droplet-rig " + command in proc.stdout


@pytest.mark.slow
def test_no_command_and_bad_usage_exit_2(cli):
    assert cli().returncode == 2
    assert cli("inspect").returncode == 2
    assert cli("frobnicate").returncode == 2


@pytest.mark.slow
def test_synth_then_inspect_json_and_csv(cli, script_path, tmp_path):
    out = tmp_path / "t.mcap"
    proc = cli("synth", script_path, "-o", out)
    assert proc.returncode == 0, proc.stderr
    assert "wrote" in proc.stdout and out.exists()
    csv_path = tmp_path / "t.csv"
    proc = cli("inspect", out, "--json", "--csv", csv_path)
    assert proc.returncode == 0, proc.stderr
    summary = json.loads(proc.stdout)
    assert summary["complete"] and summary["decoder"]["crc_errors"] == 1
    assert summary["hello"]["name"] == "synth" and summary["sample_rate_hz"] == pytest.approx(200.0)
    assert summary["pitch_deg"][1] == pytest.approx(30.0, abs=0.01)
    with open(csv_path) as f:
        assert len(list(csv.DictReader(f))) == summary["samples"] == summary["csv_rows"]
    text = cli("inspect", out)
    assert text.returncode == 0 and "SAMPLE" in text.stdout and "crc_errors 1" in text.stdout


@pytest.mark.slow
def test_yaml_error_names_file_and_line(cli, tmp_path, one_line_error):
    bad = tmp_path / "bad.yaml"
    bad.write_text("keyframes:\n  - {t: 0}\n  - {t: 1, pich: 4}\n")
    one_line_error(cli("synth", bad, "-o", tmp_path / "x.mcap"), 2, f"{bad}:3:", "unknown key 'pich'")
    assert not (tmp_path / "x.mcap").exists()
    one_line_error(cli("inspect", bad), 2, f"{bad}:3:")


@pytest.mark.slow
def test_truncated_mcap_inspect_says_how_much_was_recovered(cli, trace_path, tmp_path, one_line_error):
    cut = tmp_path / "cut.mcap"
    data = trace_path.read_bytes()
    cut.write_bytes(data[: len(data) * 2 // 3])
    proc = cli("inspect", cut)
    err = one_line_error(proc, 2, str(cut), "recovered the first", "bytes")
    assert "cut short" in err
    assert "SAMPLE" in proc.stdout  # what was recovered is still shown
    proc = cli("inspect", cut, "--json")
    assert proc.returncode == 2 and json.loads(proc.stdout)["complete"] is False


@pytest.mark.slow
def test_corrupt_and_missing_traces(cli, tmp_path, one_line_error):
    junk = tmp_path / "junk.mcap"
    junk.write_bytes(os.urandom(500))
    one_line_error(cli("inspect", junk), 2, "not an MCAP file")
    one_line_error(cli("inspect", tmp_path / "none.mcap"), 2, "no such file")
    one_line_error(cli("replay", junk), 2, "not an MCAP file")


@pytest.mark.slow
def test_record_missing_port_creates_no_file(cli, tmp_path, one_line_error):
    out = tmp_path / "r.mcap"
    one_line_error(cli("record", "--port", "/dev/ttyNOPE9", "-o", out), 2, "/dev/ttyNOPE9", "no such serial port")
    assert not out.exists()
    one_line_error(cli("record", "--port", "replay:///nope.mcap", "-o", out), 2, "no such file")
    one_line_error(cli("record", "--port", "x", "-o", out, "--duration", "-1"), 2, "--duration")


def test_record_busy_port(cli, tmp_path, one_line_error, script_path):
    from rig.ports import open_port
    from rig.pty import PtyServer
    from rig.replay_source import load_schedule

    with PtyServer(load_schedule(script_path), wait_for_client=False) as server:
        holder = open_port(server.path)
        try:
            one_line_error(cli("record", "--port", server.path, "-o", tmp_path / "b.mcap"), 2, "busy")
        finally:
            holder.close()


@pytest.mark.slow
def test_record_from_replay_is_byte_identical_to_the_source(cli, trace_path, tmp_path):
    out = tmp_path / "rec.mcap"
    proc = cli("record", "--port", f"replay://{trace_path}?speed=0", "-o", out, "--quiet")
    assert proc.returncode == 0, proc.stderr
    recorded = read_trace(out)
    assert recorded.recovery.complete
    assert recorded.raw_bytes == read_trace(trace_path).raw_bytes
    assert recorded.metadata["rig"]["port"].startswith("replay://")


@pytest.mark.slow
def test_record_a_pty_for_a_duration_then_sigterm_safe(cli, script_path, tmp_path):
    from rig.pty import PtyServer
    from rig.replay_source import load_schedule

    out = tmp_path / "pty.mcap"
    with PtyServer(load_schedule(script_path, speed=1, loop=True)) as server:
        proc = cli("record", "--port", server.path, "-o", out, "--duration", "1.0", "--quiet")
    assert proc.returncode == 0, proc.stderr
    trace = read_trace(out)
    assert trace.recovery.complete and len(trace.raw) > 50
    assert trace.raw_bytes.startswith(read_trace_bytes_prefix(script_path, 200))


def read_trace_bytes_prefix(script_path, n):
    from rig.script import load_script
    from rig.synth import synthesize

    return b"".join(d for _, d in synthesize(load_script(script_path)).chunks)[:n]


CLI_PATH = os.path.join(os.path.dirname(__file__), "..", "..", ".venv", "bin", "droplet-rig")


@pytest.mark.slow
def test_record_stopped_by_sigterm_closes_the_file(script_path, tmp_path):
    from rig.pty import PtyServer
    from rig.replay_source import load_schedule

    out = tmp_path / "term.mcap"
    with PtyServer(load_schedule(script_path, speed=1, loop=True)) as server:
        proc = subprocess.Popen([CLI_PATH, "record", "--port", server.path, "-o", str(out), "--quiet"],
                                stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        try:
            deadline = time.monotonic() + 15
            while time.monotonic() < deadline and not server.client_attached:
                time.sleep(0.05)
            time.sleep(0.8)
            proc.terminate()
            stdout, stderr = proc.communicate(timeout=15)
        finally:
            if proc.poll() is None:
                proc.kill()
                proc.wait()
    assert proc.returncode == 0, stderr
    assert "recorded" in stdout
    trace = read_trace(out)
    assert trace.recovery.complete and trace.raw


@pytest.mark.slow
def test_replay_pty_serves_a_trace_to_a_serial_program(trace_path, tmp_path):
    import serial

    from rig.trace import read_trace as rt

    proc = subprocess.Popen([CLI_PATH, "replay", str(trace_path), "--pty", "--speed", "8", "--linger", "0.5"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        path = proc.stdout.readline().strip()
        assert path.startswith("/dev/pts/"), (path, proc.stderr.read() if proc.poll() is not None else "")
        port = serial.Serial(path, timeout=0.2)
        raw = rt(trace_path).raw_bytes
        got = bytearray()
        t0 = time.monotonic()
        while len(got) < len(raw) and time.monotonic() - t0 < 15:
            got += port.read(65536)
        port.close()
        assert bytes(got) == raw
        assert proc.wait(timeout=15) == 0
        assert "sent" in proc.stderr.read()
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()


@pytest.mark.slow
def test_replay_prints_frames(cli, trace_path):
    proc = cli("replay", trace_path, "--speed", "0")
    assert proc.returncode == 0, proc.stderr
    lines = proc.stdout.splitlines()
    assert lines[0].startswith("HELLO") and sum(1 for x in lines if x.startswith("SAMPLE")) > 500
    assert "crc_errors 1" in proc.stderr
    js = cli("replay", trace_path, "--speed", "0", "--json")
    assert json.loads(js.stdout.splitlines()[1])["seq"] == 0


@pytest.mark.slow
def test_replay_bad_options(cli, trace_path, one_line_error):
    one_line_error(cli("replay", trace_path, "--speed", "-2"), 2, "--speed")
    one_line_error(cli("replay", trace_path, "--pty", "--speed", "0"), 2, "--speed 0")


@pytest.mark.slow
def test_ports_json(cli):
    proc = cli("ports", "--json")
    assert proc.returncode == 0 and isinstance(json.loads(proc.stdout), list)
    assert cli("ports").returncode == 0


@pytest.mark.slow
def test_demo_prints_a_real_summary(cli):
    proc = cli("demo")
    assert proc.returncode == 0, proc.stderr
    out = proc.stdout
    for words in ("SAMPLE", "decoder", "crc_errors 1", "tilt", "vs truth", "demo-tilt", "replay://"):
        assert words in out, words


@pytest.mark.slow
def test_bench_decoder_quick_runs_without_writing(cli):
    proc = cli("bench", "decoder", "--quick", "--no-write", timeout=300)
    assert proc.returncode == 0, proc.stderr
    assert "frames/s" in proc.stdout and "per-byte Python decoder" in proc.stdout


@pytest.mark.slow
def test_record_killed_with_sigkill_then_inspect_reports_the_recovery(script_path, tmp_path, cli, one_line_error):
    import signal

    from rig.pty import PtyServer
    from rig.replay_source import load_schedule

    out = tmp_path / "killed.mcap"
    with PtyServer(load_schedule(script_path, speed=1, loop=True)) as server:
        proc = subprocess.Popen([CLI_PATH, "record", "--port", server.path, "-o", str(out), "--quiet"],
                                stdout=subprocess.PIPE, stderr=subprocess.PIPE)
        try:
            deadline = time.monotonic() + 15
            while time.monotonic() < deadline and not server.client_attached:
                time.sleep(0.05)
            time.sleep(1.5)
        finally:
            proc.send_signal(signal.SIGKILL)
            proc.wait(timeout=15)
    trace = read_trace(out)
    assert not trace.recovery.complete
    stream = read_trace_bytes_prefix(script_path, 10**9)
    assert len(trace.raw_bytes) > 31 * 100  # about 1 s at 200 Hz was on disk (flushed every 0.25 s)
    assert (stream * 3).startswith(trace.raw_bytes)
    proc = cli("inspect", out)
    one_line_error(proc, 2, "recovered the first")
    assert "SAMPLE" in proc.stdout


@pytest.mark.slow
def test_inspect_repair_writes_a_complete_trace_of_what_was_recovered(cli, trace_path, tmp_path):
    cut = tmp_path / "cut.mcap"
    data = trace_path.read_bytes()
    cut.write_bytes(data[: len(data) // 2])
    fixed = tmp_path / "fixed.mcap"
    proc = cli("inspect", cut, "--repair", fixed)
    assert proc.returncode == 0 and "repaired" in proc.stdout  # issue 18: repaired is success
    recovered, repaired = read_trace(cut), read_trace(fixed)
    assert repaired.recovery.complete and repaired.raw == recovered.raw and repaired.raw
    assert repaired.metadata["rig"]["repaired_from"] == str(cut)
    assert cli("inspect", fixed).returncode == 0
