"""rig.ports: listing, VID:PID marking, and one-line errors for missing, busy, permission, bad URL."""
import os
import pwd
import subprocess
from pathlib import Path

import pytest
import serial

from rig.errors import BadInput
from rig.ports import board_kind, describe_open_error, list_ports, open_port
from rig.pty import PtyServer
from rig.replay_source import ByteSchedule


def test_board_ids():
    assert board_kind(0x2341, 0x0043) == "Arduino"
    assert board_kind(0x1A86, 0x7523) == "CH340"
    assert board_kind(0x0403, 0x6001).startswith("FTDI")
    assert board_kind(0x10C4, 0xEA60) == "CP210x"
    assert board_kind(0x1234, 0x5678) is None and board_kind(None, None) is None


def test_list_ports_returns_port_infos():
    for p in list_ports():
        d = p.as_dict()
        assert d["device"] and "likely_board" in d


def test_missing_port():
    with pytest.raises(BadInput, match=r"^/dev/ttyNOPE0: no such serial port.*droplet-rig ports"):
        open_port("/dev/ttyNOPE0")


def test_dangling_link(tmp_path):
    link = tmp_path / "board"
    link.symlink_to(tmp_path / "gone")
    with pytest.raises(BadInput, match="dangling link"):
        open_port(str(link))


def test_busy_port_is_named_busy():
    with PtyServer(ByteSchedule(b"", [], []), wait_for_client=False) as server:
        first = open_port(server.path)
        try:
            with pytest.raises(BadInput, match="busy: another program has it open"):
                open_port(server.path)
        finally:
            first.close()


def test_not_a_serial_port(tmp_path):
    plain = tmp_path / "file"
    plain.write_text("x")
    with pytest.raises(BadInput) as err:
        open_port(str(plain))
    assert str(err.value).startswith(f"{plain}: ")


def test_bad_url():
    with pytest.raises(BadInput, match="protocol 'nosuch' not known"):
        open_port("nosuch://x")


def test_permission_error_text_has_the_dialout_hint():
    exc = serial.SerialException(13, "could not open port /dev/ttyUSB0: [Errno 13] Permission denied")
    text = describe_open_error("/dev/ttyUSB0", exc)
    assert text.startswith("/dev/ttyUSB0: permission denied") and "dialout" in text


@pytest.mark.skipif(os.geteuid() != 0, reason="needs root to run a check as an unprivileged user")
def test_permission_denied_for_a_real_unprivileged_user():
    """A pty owned by root with mode 0600, opened by 'nobody': the real EACCES path.

    Runs the system Python as 'nobody' (the venv's interpreter may sit in root's home) with the
    project and pyserial (pure Python) on its path."""
    try:
        nobody = pwd.getpwnam("nobody")
    except KeyError:
        pytest.skip("no 'nobody' user")
    python = next((p for p in ("/usr/bin/python3", "/usr/local/bin/python3") if os.access(p, os.X_OK)), None)
    if python is None:
        pytest.skip("no system python3 to run as 'nobody'")
    root = Path(__file__).resolve().parents[2]
    env = {"PYTHONPATH": f"{root}{os.pathsep}{Path(serial.__file__).resolve().parents[1]}", "PATH": "/usr/bin:/bin"}
    code = ("import sys; from rig.ports import open_port; from rig.errors import BadInput\n"
            "try:\n open_port(sys.argv[1])\nexcept BadInput as e:\n print(e)\n")
    with PtyServer(ByteSchedule(b"", [], []), wait_for_client=False) as server:
        os.chmod(server.path, 0o600)
        proc = subprocess.run([python, "-c", code, server.path], capture_output=True, text=True, env=env,
                              user=nobody.pw_uid, group=nobody.pw_gid, extra_groups=[], cwd="/", timeout=60)
    if "ModuleNotFoundError" in proc.stderr or "PermissionError" in proc.stderr:
        pytest.skip(f"the project is not importable by 'nobody' here: {proc.stderr.strip().splitlines()[-1]}")
    assert proc.stdout.startswith(f"{server.path}: permission denied"), (proc.stdout, proc.stderr)
    assert "dialout" in proc.stdout
