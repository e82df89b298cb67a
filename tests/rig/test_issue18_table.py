"""Issue 18, row by row: no traceback, no hang, no lost file. In-process through rig.cli.main where
the row is about a message; a subprocess where it is about signals, processes and kill -9."""
from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
import serial

import rig  # noqa: F401 - registers replay://
from rig.cli import main
from rig.trace import read_trace

from .cli_checks import CLI, GOOD_SCRIPT, assert_one_line

pytestmark = pytest.mark.timeout(120)

CONTROL = b"keyframes:\n  - {t: 0}\n\x00\x07\n"
DEEP = "keyframes: " + "[" * 3000 + "]" * 3000 + "\n"


def cli(capsys, *argv):
    code = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return code, out, err


@pytest.fixture
def files(tmp_path):
    (tmp_path / "c.yaml").write_bytes(CONTROL)
    (tmp_path / "ok.yaml").write_text(GOOD_SCRIPT)
    (tmp_path / "adir").mkdir()
    (tmp_path / "notes.txt").write_text("mine\n")
    (tmp_path / "balls.yaml").write_text("balls:\n  - {center: [0, 0, 0], radius: 1}\n")
    return tmp_path


@pytest.mark.parametrize("argv", [["synth", "C", "-o", "X"], ["inspect", "C"], ["replay", "C"],
                                  ["board", "--trajectory", "C"], ["demo", "--script", "C"],
                                  ["run", "--emulated", "C", "--headless", "--out", "D"]])
def test_row_control_character_in_a_tilt_script(argv, files, capsys):
    sub = {"C": files / "c.yaml", "X": files / "x.mcap", "D": files / "out"}
    code, _, err = cli(capsys, *[sub.get(a, a) for a in argv])
    assert_one_line(code, err, 2, f"{files / 'c.yaml'}:3:", "control character 0x00")


@pytest.mark.slow
@pytest.mark.parametrize("kind", ["script", "balls", "scene"])
def test_row_deeply_nested_yaml(kind, files, capsys):
    f = files / "deep.yaml"
    f.write_text(DEEP if kind == "script" else DEEP.replace("keyframes", "balls" if kind == "balls" else "solids"))
    argv = {"script": ["synth", f, "-o", files / "x.mcap"],
            "balls": ["mesh", f, "--cube-size", "0.1", "-o", files / "m.ply"],
            "scene": ["run", "--scene", f, "--trace", files / "ok.yaml", "--headless", "--out", files / "o"]}[kind]
    code, _, err = cli(capsys, *argv)
    assert_one_line(code, err, 2, f"{f}:1:", "nested more than")


@pytest.mark.parametrize("head", ["duration: 1.0e+9\n", "rate_hz: 10000\nduration: 100000\n"])
def test_row_huge_duration_or_rate_is_refused_with_estimate_and_limit(head, files, capsys):
    f = files / "long.yaml"
    f.write_text(head + GOOD_SCRIPT)
    code, _, err = cli(capsys, "synth", f, "-o", files / "x.mcap")
    line = assert_one_line(code, err, 2, f"{f}:", "needs about", "memory limit of 2 GiB", "--max-memory")
    assert "TiB" in line or "GiB" in line


def test_row_max_memory_raises_the_limit(files, capsys):
    f = files / "long.yaml"
    f.write_text("duration: 2000\n" + GOOD_SCRIPT)  # 400,001 samples: ~640 MiB estimated
    code, _, err = cli(capsys, "inspect", f, "--max-memory", "100M")
    assert_one_line(code, err, 2, "memory limit of 100 MiB")


@pytest.mark.parametrize("content", [CONTROL, DEEP.encode(), b"duration: 1.0e+9\n" + GOOD_SCRIPT.encode(),
                                     b"\xff\xfe", b""])
def test_row_replay_url_raises_serial_exception_with_the_line(content, files):
    f = files / "bad.yaml"
    f.write_bytes(content)
    with pytest.raises(serial.SerialException) as info:
        serial.serial_for_url(f"replay://{f}")
    text = str(info.value)
    assert str(f) in text and "\n" not in text


def test_row_replay_url_bad_form(files):
    with pytest.raises((serial.SerialException, ValueError), match="replay://PATH"):
        serial.serial_for_url("replay://")


@pytest.mark.parametrize("link", ["nodir/tty", "adir"])
def test_row_link_into_missing_folder_or_onto_folder(link, files, capsys, trace_path):
    code, _, err = cli(capsys, "replay", trace_path, "--pty", "--link", files / link)
    assert_one_line(code, err, 2, "--link")
    assert not [p for p in files.rglob("*tmp*")]  # no stray temporary symlink
    assert list((files / "adir").iterdir()) == []


@pytest.mark.parametrize("command", ["replay", "board"])
def test_row_link_onto_an_existing_file_keeps_the_file(command, files, capsys, trace_path):
    argv = (["replay", trace_path, "--pty"] if command == "replay" else ["board", "--trajectory", files / "ok.yaml"])
    code, _, err = cli(capsys, *argv, "--link", files / "notes.txt")
    assert_one_line(code, err, 2, "notes.txt", "already there")
    assert (files / "notes.txt").read_text() == "mine\n" and not (files / "notes.txt").is_symlink()


def test_row_invalid_utf8_ball_file(files, capsys):
    f = files / "garbage.yaml"
    f.write_bytes(b"balls:\n  - {center: [0, 0, 0], radius: 1}\n\xc3\x28\n")
    code, _, err = cli(capsys, "mesh", f, "--cube-size", "0.1", "-o", files / "m.ply")
    assert_one_line(code, err, 2, f"{f}:3:", "not UTF-8", "byte offset 42")


def test_row_cube_size_that_cannot_fit_in_memory(files, capsys):
    code, _, err = cli(capsys, "mesh", files / "balls.yaml", "--cube-size", "1e-5", "-o", files / "m.ply")
    assert_one_line(code, err, 2, "--cube-size 1e-05", "needs about", "TiB", "memory limit")
    assert not (files / "m.ply").exists()


@pytest.mark.parametrize("value", ["0", "-1", "nan"])
def test_row_run_cube_size_checked_before_the_run_starts(value, files, capsys, trace_path):
    code, _, err = cli(capsys, "run", "--trace", trace_path, "--headless", "--out", files / "o", "--cube-size", value)
    assert_one_line(code, err, 2, "--cube-size")
    assert not (files / "o").exists()


def test_row_run_out_naming_a_file(files, capsys, trace_path):
    code, _, err = cli(capsys, "run", "--trace", trace_path, "--headless", "--out", files / "notes.txt")
    assert_one_line(code, err, 2, "notes.txt", "not a folder")


@pytest.mark.parametrize("argv", [["record", "--port", "replay://T", "-o", "O", "--duration", "nan"],
                                  ["board", "--trajectory", "S", "--speed", "nan"]])
def test_row_nan_refused(argv, files, capsys, trace_path):
    sub = {"replay://T": f"replay://{trace_path}", "O": files / "r.mcap", "S": files / "ok.yaml"}
    code, _, err = cli(capsys, *[sub.get(a, a) for a in argv])
    assert_one_line(code, err, 2, "nan", "finite")


@pytest.mark.parametrize("out", ["adir", "nodir/m.ply"])
def test_row_unwritable_mesh_output_is_exit_2(out, files, capsys):
    code, _, err = cli(capsys, "mesh", files / "balls.yaml", "--cube-size", "0.2", "-o", files / out)
    assert_one_line(code, err, 2, out.split("/")[0])


@pytest.mark.parametrize("text", ["", "- 1\n- 2\n"])
def test_row_mesh_messages_are_one_line(text, files, capsys):
    f = files / "b.yaml"
    f.write_text(text)
    code, _, err = cli(capsys, "mesh", f, "--cube-size", "0.2", "-o", files / "m.ply")
    assert_one_line(code, err, 2, f"{f}:1:")


@pytest.fixture
def cut_trace(tmp_path, trace_path):
    cut = tmp_path / "cut.mcap"
    data = trace_path.read_bytes()
    cut.write_bytes(data[: len(data) * 2 // 3])
    return cut


def test_row_repair_exits_0_and_the_repaired_file_opens_in_make_reader(cut_trace, capsys):
    from mcap.reader import make_reader

    code, _, err = cli(capsys, "inspect", cut_trace)
    assert_one_line(code, err, 2, "--repair", "droplet-rig inspect")
    fixed = cut_trace.with_name("fixed.mcap")
    code, out, err = cli(capsys, "inspect", cut_trace, "--repair", fixed)
    assert code == 0 and err == "" and "repaired" in out
    with open(fixed, "rb") as f:
        messages = list(make_reader(f).iter_messages())
    assert len(messages) > 100


def test_row_replay_of_a_cut_trace_warns_once(cut_trace, capsys):
    code, out, err = cli(capsys, "replay", cut_trace, "--speed", "0")
    assert code == 0 and "SAMPLE" in out
    assert err.count("warning") == 1, err


def test_privacy_no_host_name_unless_asked(files, capsys, trace_path):
    import socket

    assert "host" not in read_trace(trace_path).metadata["rig"]
    out = files / "r.mcap"
    code, _, err = cli(capsys, "record", "--port", f"replay://{trace_path}?speed=0", "-o", out, "--quiet",
                       "--meta", "host")
    assert code == 0, err
    assert read_trace(out).metadata["rig"]["host"] == socket.gethostname()


@pytest.mark.slow
def test_reopened_link_feeds_nothing_from_another_board(tmp_path, script_path):
    from rig import protocol as P
    from rig.link import Link
    from rig.pty import PtyServer
    from rig.replay_source import load_schedule

    other = tmp_path / "other.yaml"
    other.write_text("sensor: {who_am_i: 0x70}\n" + GOOD_SCRIPT)
    path = tmp_path / "ttyB"
    server = PtyServer(load_schedule(script_path, speed=1, loop=True), link=path).start()
    link = Link(str(path)).start()
    try:
        deadline = time.monotonic() + 10
        while link.stats.frames < 20 and time.monotonic() < deadline:
            time.sleep(0.02)
        assert link.identity is not None
        server.close()
        while link.connected and time.monotonic() < deadline:
            time.sleep(0.02)
        link.drain()
        server = PtyServer(load_schedule(other, speed=1, loop=True), link=path).start()
        assert link.get(timeout=2.0) is None  # the other board's frames never reach the consumer
        assert link.stats.wrong_board >= 1, link.stats.as_dict()
        assert "another board" in link.stats.last_error
    finally:
        link.stop()
        server.close()
    assert not isinstance(link.get(0), P.Sample)


# --- processes: signals and kill -9 ------------------------------------------------------------

def _children(pid: int) -> list[int]:
    out = []
    for task in Path(f"/proc/{pid}/task").glob("*/children"):
        out += [int(x) for x in task.read_text().split()]
    return out


def _alive(pid: int) -> bool:
    try:
        state = Path(f"/proc/{pid}/stat").read_text().split(")")[-1].split()[0]
    except FileNotFoundError:
        return False
    return state != "Z"


def _as_from_a_shell() -> None:
    """In the child before exec: SIGINT and SIGTERM as an interactive shell gives them (default,
    unblocked). A process that starts with SIGINT ignored keeps ignoring it (the Unix rule for
    background jobs, which Python follows): a test run started in the background (`make test &`
    from a script) hands SIG_IGN to every child, and these tests then timed out."""
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, signal.SIG_DFL)
    signal.pthread_sigmask(signal.SIG_UNBLOCK, {signal.SIGINT, signal.SIGTERM})


def _spawn(*argv, **kw):
    return subprocess.Popen([str(CLI), *map(str, argv)], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            preexec_fn=_as_from_a_shell, **kw)


@pytest.mark.slow
@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_replay_pty_cleans_up_on_signal(sig, tmp_path, trace_path):
    link = tmp_path / "tty"
    proc = _spawn("replay", trace_path, "--pty", "--loop", "--link", link)
    try:
        pty = proc.stdout.readline().strip()
        assert pty.startswith("/dev/") and os.readlink(link) == pty
        proc.send_signal(sig)
        _, err = proc.communicate(timeout=60)  # a hang guard: a loaded machine is slow to stop
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode in (0, 130), err
    assert "Traceback" not in err
    assert not link.is_symlink() and not list(tmp_path.glob(".*"))


@pytest.mark.slow
@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_board_stops_its_emulator_and_removes_its_files_on_signal(sig, tmp_path):
    script = tmp_path / "s.yaml"
    script.write_text("duration: 30\n" + GOOD_SCRIPT)
    link = tmp_path / "tty"
    proc = _spawn("board", "--trajectory", script, "--link", link)
    try:
        pty = proc.stdout.readline().strip()
        assert pty.startswith("/dev/"), proc.stderr.read()
        kids = _children(proc.pid)
        assert kids
        cmd = Path(f"/proc/{kids[0]}/cmdline").read_text().split("\0")
        table_dir = Path(cmd[cmd.index("--table") + 1]).parent
        assert table_dir.is_dir()
        proc.send_signal(sig)
        _, err = proc.communicate(timeout=20)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert "Traceback" not in err
    deadline = time.monotonic() + 5
    while any(_alive(k) for k in kids) and time.monotonic() < deadline:
        time.sleep(0.05)
    assert not any(_alive(k) for k in kids), "tilt-emu left running"
    assert not table_dir.exists(), "the emulator's temporary folder was left behind"
    assert not link.is_symlink(), "the --link symlink was left behind"


@pytest.mark.slow
def test_record_killed_keeps_all_but_its_last_flush_and_inspect_says_how_to_repair(tmp_path, script_path):
    from mcap.reader import make_reader

    from rig.pty import PtyServer
    from rig.replay_source import load_schedule

    out = tmp_path / "k.mcap"
    with PtyServer(load_schedule(script_path, speed=1, loop=True)) as server:
        proc = _spawn("record", "--port", server.path, "-o", out, "--quiet")
        try:
            deadline = time.monotonic() + 15
            while time.monotonic() < deadline and not server.client_attached:
                time.sleep(0.05)
            time.sleep(1.5)
            killed_ns = time.time_ns()
            proc.kill()
            proc.wait(10)
        finally:
            if proc.poll() is None:
                proc.kill()
        sent_at_kill = server.bytes_sent
    trace = read_trace(out)
    assert not trace.recovery.complete and len(trace.raw) > 50
    lost_s = (killed_ns - trace.raw[-1][0]) * 1e-9
    assert lost_s <= 0.25 + 0.05, lost_s  # flushed every 0.2 s, checked every 0.05 s
    assert len(trace.raw_bytes) <= sent_at_kill
    res = subprocess.run([str(CLI), "inspect", str(out)], capture_output=True, text=True, timeout=60)
    line = assert_one_line(res.returncode, res.stderr, 2, "--repair")
    assert "cut short" in line
    fixed = tmp_path / "fixed.mcap"
    res = subprocess.run([str(CLI), "inspect", str(out), "--repair", str(fixed)], capture_output=True, text=True,
                         timeout=60)
    assert res.returncode == 0, res.stderr
    from mcap_protobuf.decoder import DecoderFactory

    with open(fixed, "rb") as f:  # /rig/raw holds rig.SerialChunk protobuf messages (issue 19)
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        raw = [m for _, _, _, m in reader.iter_decoded_messages(topics=["/rig/raw"])]
    assert b"".join(m.data for m in raw) == trace.raw_bytes


@pytest.mark.slow
def test_record_sigint_closes_the_file(tmp_path, script_path):
    from rig.pty import PtyServer
    from rig.replay_source import load_schedule

    out = tmp_path / "i.mcap"
    with PtyServer(load_schedule(script_path, speed=1, loop=True)) as server:
        proc = _spawn("record", "--port", server.path, "-o", out, "--quiet")
        try:
            deadline = time.monotonic() + 15
            while time.monotonic() < deadline and not server.client_attached:
                time.sleep(0.05)
            time.sleep(0.5)
            proc.send_signal(signal.SIGINT)
            _, err = proc.communicate(timeout=60)  # a hang guard: a loaded machine is slow to stop
        finally:
            if proc.poll() is None:
                proc.kill()
    assert proc.returncode == 0, err
    assert read_trace(out).recovery.complete


@pytest.mark.slow
@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_run_stops_the_emulated_board_and_keeps_no_temporary_file(sig, tmp_path):
    script = tmp_path / "s.yaml"
    script.write_text("duration: 60\n" + GOOD_SCRIPT)
    outdir = tmp_path / "out"
    env = dict(os.environ, DROPLET_HEADLESS="1")
    proc = _spawn("run", "--emulated", script, "--headless", "--speed", "1", "--out", outdir, "--quiet", env=env)
    try:
        deadline = time.monotonic() + 90
        kids = []
        while time.monotonic() < deadline and not kids and proc.poll() is None:
            kids = [k for k in _children(proc.pid) if "tilt-emu" in Path(f"/proc/{k}/cmdline").read_text()]
            time.sleep(0.1)
        assert kids, proc.stderr.read() if proc.poll() is not None else "no tilt-emu started"
        cmd = Path(f"/proc/{kids[0]}/cmdline").read_text().split("\0")
        table_dir = Path(cmd[cmd.index("--table") + 1]).parent
        time.sleep(2.0)
        proc.send_signal(sig)
        _, err = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert "Traceback" not in err, err
    assert not any(_alive(k) for k in kids)
    assert not table_dir.exists(), "the emulator's temporary folder was left behind"
    assert not [p.name for p in outdir.glob(".*")], "a temporary output was left"


def test_python_minus_m_help_is_quick():
    res = subprocess.run([sys.executable, "-m", "rig.cli", "--help"], capture_output=True, text=True, timeout=60)
    assert res.returncode == 0


def test_a_trace_too_big_for_the_memory_limit_is_refused_before_it_is_read(trace_path, capsys):
    code, _, err = cli(capsys, "inspect", trace_path, "--max-memory", "1M")
    assert_one_line(code, err, 2, str(trace_path), "needs about", "memory limit of 1 MiB")
    with pytest.raises(serial.SerialException, match="memory limit"):
        os.environ["DROPLET_MAX_MEMORY"] = "1M"
        try:
            serial.serial_for_url(f"replay://{trace_path}")
        finally:
            del os.environ["DROPLET_MAX_MEMORY"]


def test_outputs_to_a_device_are_written_in_place_never_renamed_over_it(files, capsys, trace_path):
    import stat

    for argv in (["synth", files / "ok.yaml", "-o", os.devnull], ["inspect", trace_path, "--csv", os.devnull]):
        code, _, err = cli(capsys, *argv)
        assert code == 0, err
        assert stat.S_ISCHR(os.stat(os.devnull).st_mode)
    assert not [p for p in Path("/dev").glob(".null.*")]


def test_link_replaces_only_an_earlier_pty_link(files, capsys, trace_path):
    mine = files / "usb"
    os.symlink("/dev/ttyUSB0", mine)  # the user's own link to a real serial port
    code, _, err = cli(capsys, "replay", trace_path, "--pty", "--link", mine)
    assert_one_line(code, err, 2, "usb", "not a pty link of ours")
    assert os.readlink(mine) == "/dev/ttyUSB0"
