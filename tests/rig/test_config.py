"""rig.yaml: found in the working folder or given with --config, overridden by the command line,
errors with file and line through the one YAML reader."""
from __future__ import annotations

import os
from contextlib import contextmanager

import pytest
import yaml

from rig.cli import main


@contextmanager
def working_folder(path):
    before = os.getcwd()
    os.chdir(path)
    try:
        yield
    finally:
        os.chdir(before)


def printed_config(capsys, *argv) -> dict:
    assert main(["run", *argv, "--print-config"]) == 0
    return yaml.safe_load(capsys.readouterr().out)


def test_rig_yaml_in_the_working_folder_sets_run_and_the_command_line_wins(tmp_path, capsys):
    (tmp_path / "rig.yaml").write_text(
        "baud: 57600\nmovement: interpolation\nmerge: thesis\nfps: 20\nsize: [320, 240]\n"
        "commands: [LEVEL]\nrate_hz: 500\nrecord: runs/r.mcap\nroute: c\n")
    with working_folder(tmp_path):
        got = printed_config(capsys)
        assert got["baud"] == 57600 and got["movement"] == "interpolation" and got["merge"] == "thesis"
        assert got["fps"] == 20 and got["size"] == [320, 240] and got["commands"] == ["LEVEL"]
        assert got["rate_hz"] == 500 and got["route"] == "c"
        assert got["record"] == str(tmp_path.resolve() / "runs" / "r.mcap")  # relative to the file
        over = printed_config(capsys, "--fps", "60", "--movement", "following")
        assert over["fps"] == 60 and over["movement"] == "following" and over["baud"] == 57600


def test_config_given_explicitly_and_defaults_without_one(tmp_path, capsys):
    conf = tmp_path / "lab.yaml"
    conf.write_text("cube_size: 0.2\nscene: level.yaml\n")
    with working_folder(tmp_path / ".."):
        got = printed_config(capsys, "--config", str(conf))
    assert got["cube_size"] == 0.2 and got["scene"] == str(tmp_path.resolve() / "level.yaml")
    empty = tmp_path / "empty"
    empty.mkdir()
    with working_folder(empty):
        plain = printed_config(capsys)
    assert plain["fps"] == 30.0 and plain["merge"] == "momentum" and plain["port"] is None


@pytest.mark.parametrize("text, needle", [
    ("fps: 20\nfbs: 30\n", ":2: unknown key 'fbs'"),
    ("fps: 20\nfps: 30\n", ":2:"),
    ("movement: sideways\n", ":1: movement must be one of following, interpolation"),
    ("rate_hz: 5000\n", ":1: rate_hz must be from 100 to 1000"),
    ("size: [320]\n", ":1: size must be a list of 2 numbers"),
    ("headless: yes\n", ":1: headless must be true or false"),
    ("fps: [[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[1]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]\n", ":1:"),
    ("- a\n- b\n", ":1: the config must be a mapping"),
])
def test_a_bad_config_is_one_line_naming_file_and_line(tmp_path, capsys, text, needle):
    conf = tmp_path / "rig.yaml"
    conf.write_text(text)
    assert main(["run", "--config", str(conf), "--print-config"]) == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1, err
    assert f"{conf}{needle}" in err, err


def test_a_missing_config_file_is_bad_input(tmp_path, capsys):
    assert main(["run", "--config", str(tmp_path / "nope.yaml"), "--print-config"]) == 2
    assert "no such config file" in capsys.readouterr().err


@pytest.mark.slow
def test_surface_and_density_from_the_config_reach_the_world(tmp_path, capsys):
    from rig.commands.run import _make_world

    conf = tmp_path / "rig.yaml"
    conf.write_text("surface: octree\ndensity: murakami\n")
    got = printed_config(capsys, "--config", str(conf))
    assert got["surface"] == "octree" and got["density"] == "murakami"

    class Args:
        scene, movement, merge, density, surface = "thesis", "following", "momentum", "murakami", "octree"

    world = _make_world(Args)
    assert world.droplet.surface == "octree" and world.droplet.density == "murakami"
    assert all(s.density == "murakami" for s in world.statics)
