"""replay:// pyserial handler and the pty server: bytes, virtual clock, timeouts, writes, errors."""
import os
import time

import pytest
import serial

import rig  # noqa: F401 - registers replay://
from rig import protocol_replay
from rig.pty import PtyServer
from rig.replay_source import ByteSchedule, load_schedule
from rig.trace import read_trace


def _read_all(port, limit_s=20.0):
    out, t0 = bytearray(), time.monotonic()
    while time.monotonic() - t0 < limit_s:
        data = port.read(65536)
        out += data
        if not data and getattr(port, "finished", False):
            break
    return bytes(out)


def test_handler_module_imports_and_is_found_by_pyserial(trace_path):
    assert "rig" in serial.protocol_handler_packages
    port = serial.serial_for_url(f"replay://{trace_path}?speed=0", timeout=0.05)
    assert isinstance(port, protocol_replay.Serial)
    port.close()


def test_speed_zero_serves_the_raw_bytes_exactly(trace_path):
    port = serial.serial_for_url(f"replay://{trace_path}?speed=0", timeout=0.05)
    assert _read_all(port) == read_trace(trace_path).raw_bytes
    assert port.finished and port.read(10) == b""
    port.close()


def test_yaml_source_is_synthesized_on_the_fly(script_path, trace_path):
    port = serial.serial_for_url(f"replay://{script_path}?speed=0", timeout=0.05)
    assert _read_all(port) == read_trace(trace_path).raw_bytes
    port.close()


def test_read_with_timeout_returns_what_arrived(trace_path):
    total = len(read_trace(trace_path).raw_bytes)
    port = serial.serial_for_url(f"replay://{trace_path}?speed=1", timeout=0.3)
    t0 = time.monotonic()
    data = port.read(total)
    waited = time.monotonic() - t0
    assert 0 < len(data) < total            # 0.3 s of a 4 s trace
    assert waited >= 0.25                   # it waited for the timeout, not returned early
    port.timeout = 0
    assert len(port.read(total)) < total // 4  # timeout 0: what has arrived, not the whole trace
    port.timeout = None
    assert len(port.read(100)) == 100       # no timeout: waits for exactly n bytes
    port.close()


def test_in_waiting_grows_on_the_virtual_clock(trace_path):
    port = serial.serial_for_url(f"replay://{trace_path}?speed=4", timeout=0)
    first = port.in_waiting
    time.sleep(0.3)
    assert port.in_waiting > first
    port.reset_input_buffer()
    assert port.in_waiting < 200
    port.close()


def test_writes_are_accepted_and_logged(trace_path, caplog):
    port = serial.serial_for_url(f"replay://{trace_path}?speed=0")
    with caplog.at_level("DEBUG", logger="rig.replay"):
        assert port.write(b"\x02\x10\x01\x00") == 4
    assert port.writes[0][1] == b"\x02\x10\x01\x00"
    assert "02100100" in caplog.text
    port.close()
    with pytest.raises(serial.PortNotOpenError):
        port.read(1)


def test_loop_starts_over(trace_path):
    raw = read_trace(trace_path).raw_bytes
    port = serial.serial_for_url(f"replay://{trace_path}?speed=0&loop=1", timeout=0.05)
    data = port.read(len(raw) * 2 + 10)
    assert data == raw + raw + raw[:10]
    assert not port.finished
    port.close()


@pytest.mark.parametrize("url, words", [
    ("replay://", "path is missing"),
    ("replay:///nonexistent/x.mcap", "no such file"),
    ("replay://{trace}?speed=fast", "bad value speed"),
    ("replay://{trace}?speed=-1", "bad value speed"),
    ("replay://{trace}?loop=2", "bad value loop"),
    ("replay://{trace}?colour=red", "unknown option"),
])
def test_bad_urls_say_what_is_wrong(url, words, trace_path):
    with pytest.raises(serial.SerialException, match=words):
        serial.serial_for_url(url.format(trace=trace_path))


def test_truncated_trace_replays_what_was_recovered(trace_path, tmp_path):
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(trace_path.read_bytes()[: trace_path.stat().st_size // 2])
    sched = load_schedule(cut, speed=0)
    assert sched.warning and "recovered" in sched.warning
    assert read_trace(trace_path).raw_bytes.startswith(sched.data) and sched.data


def test_schedule_arrival_times():
    s = ByteSchedule.from_chunks([(0, b"ab"), (1_000_000_000, b"cde"), (2_000_000_000, b"f")], speed=2.0)
    assert [s.available(x) for x in (0.0, 0.49, 0.5, 0.99, 1.0, 5.0)] == [2, 2, 5, 5, 6, 6]
    assert s.next_arrival(0.1) == pytest.approx(0.5)
    assert s.next_arrival(1.2) is None
    looped = ByteSchedule.from_chunks([(0, b"ab"), (1_000_000_000, b"c")], speed=1.0, loop=True)
    assert looped.available(1.0) == 3 and looped.available(1.02) == 5
    assert looped.slice(2, 7) == b"cabca"


def test_pty_server_serves_a_trace_to_a_serial_client(trace_path):
    raw = read_trace(trace_path).raw_bytes
    with PtyServer(load_schedule(trace_path, speed=20)) as server:
        assert os.path.exists(server.path)
        port = serial.Serial(server.path, timeout=0.2)
        port.write(b"\x01\x10\x05\x00")
        got = bytearray()
        t0 = time.monotonic()
        while len(got) < len(raw) and time.monotonic() - t0 < 10:
            got += port.read(65536)
        port.close()
        assert bytes(got) == raw
        assert server.wait(5)
        deadline = time.monotonic() + 2
        while not server.writes and time.monotonic() < deadline:
            time.sleep(0.02)
        assert server.writes[0][1] == b"\x01\x10\x05\x00"


def test_pty_link_is_a_symlink_removed_on_close(trace_path, tmp_path):
    link = tmp_path / "board"
    server = PtyServer(load_schedule(trace_path, speed=1), link=link).start()
    assert os.readlink(link) == server.path
    server.close()
    assert not link.exists() and not link.is_symlink()
