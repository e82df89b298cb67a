"""Generated bad-input suite: every command against missing, empty, garbage, truncated and hostile
files (control characters, deep nesting, huge numbers, NaN, wrong types, duplicate keys, aliases,
tags), bad arguments and unwritable outputs. Each case must exit with its code (2: bad input or
usage) and exactly one line on stderr that names the file or the argument; never a traceback,
never a hang (a timeout per case).

The CLI runs in-process (rig.cli.main) so the few hundred cases stay quick; the cases are built
from three tables (file contents x the commands that read that kind of file, bad arguments,
unwritable outputs), not written one by one.
"""
from __future__ import annotations

import os
import textwrap
from pathlib import Path

import pytest

from rig.cli import main

from .cli_checks import GOOD_SCRIPT, assert_one_line

pytestmark = pytest.mark.timeout(60)

GOOD_BALLS = "balls:\n  - {center: [0, 0, 0], radius: 1}\n"
GOOD_SCENE = textwrap.dedent("""\
    name: tiny
    droplet: {on: base, at: [1, 1], radius: 0.5}
    solids:
      - {name: base, kind: floor, min: [0, 0, -1], max: [4, 4, 0]}
""")
DEEP = "[" * 3000 + "]" * 3000

# Hostile contents, the same for every YAML format ({good} is a valid file of that format).
SYNTAX_CASES = {
    "empty": b"",
    "only-comment": b"# nothing here\n",
    "garbage-binary": bytes(range(256)) * 4,
    "invalid-utf8": b"{good}\xff\xfe\xfa\n",
    "control-chars": b"{good}\x00\x07\x1b\n",
    "control-char-in-value": b"name: a\x07b\n{good}",
    "truncated-flow": b"{good}extra: [1, {a: ",
    "unclosed-quote": b"{good}name: \"abc\n",
    "bad-indent": b"{good}  - : :\n -\n",
    "deep-nesting": ("{good}extra: " + DEEP + "\n").encode(),
    "deep-mapping": ("{good}extra: " + "{a: " * 2000 + "1" + "}" * 2000 + "\n").encode(),
    "top-level-list": b"- 1\n- 2\n",
    "top-level-scalar": b"42\n",
    "top-level-nan": b".nan\n",
    "duplicate-top-key": b"{good}{good}",
    "unknown-key": b"{good}colour: red\n",
    "alias": b"base: &b {t: 0}\n{good}again: *b\n",
    "tag": b"{good}extra: !!python/object/apply:os.system ['echo hi']\n",
    "two-documents": b"{good}---\n{good}",
    "complex-key": b"? [1, 2]\n: 3\n{good}",
    "null-key": b"{good}~: 3\n",
    "huge-line": b"name: " + b"x" * 200_000 + b"\n{good}",
}

# A value put where the format wants a positive number.
VALUE_CASES = {
    "nan": ".nan", "inf": ".inf", "minus-inf": "-.inf", "huge-float": "1e999",
    "huge-int": "1" + "0" * 40, "negative": "-5", "text": "abc", "quoted-number": "'1'",
    "list": "[1, 2]", "mapping": "{a: 1}", "bool": "true", "null": "~", "timestamp": "2001-12-14",
    "sexagesimal": "1:30", "hex-garbage": "0xZZ",
}
FORMATS = {  # format: (good text, text with VALUE in a number's place)
    "script": (GOOD_SCRIPT, "keyframes:\n  - {t: 0}\n  - {t: VALUE}\n"),
    "balls": (GOOD_BALLS, "balls:\n  - {center: [0, 0, 0], radius: VALUE}\n"),
    "scene": (GOOD_SCENE, GOOD_SCENE.replace("radius: 0.5", "radius: VALUE")),
}
SCRIPT_ONLY = {  # memory bounds and ranges of a tilt script
    "huge-duration": "duration: 1.0e+9\n" + GOOD_SCRIPT,
    "huge-rate-duration": "rate_hz: 10000\nduration: 100000\n" + GOOD_SCRIPT,
    "rate-too-high": "rate_hz: 1000000\n" + GOOD_SCRIPT,
    "seed-negative": "seed: -1\n" + GOOD_SCRIPT,
    "garbage-bytes-huge": GOOD_SCRIPT + "faults:\n  - {at: 0, kind: garbage, bytes: 1e12}\n",
    "keyframes-not-list": "keyframes: 5\n",
    "keyframe-not-mapping": "keyframes:\n  - 5\n",
    "keyframes-empty": "keyframes: []\n",
    "times-backwards": "keyframes:\n  - {t: 1}\n  - {t: 0}\n",
    "duplicate-inner-key": "keyframes:\n  - {t: 0, t: 1}\n",
    "pitch-90": "keyframes:\n  - {t: 0, pitch: 90}\n",
    "many-aliases": "a: &a [1]\nb: [*a, *a, *a]\n" + GOOD_SCRIPT,
}

# Commands that read each format; F is the file, OUT an output path in the case's folder.
READERS = {
    "script": [
        ["synth", "F", "-o", "OUT.mcap"],
        ["inspect", "F"],
        ["replay", "F"],
        ["board", "--trajectory", "F"],
        ["demo", "--script", "F"],
        ["run", "--emulated", "F", "--headless", "--out", "OUTDIR"],
        ["run", "--trace", "F", "--headless", "--out", "OUTDIR"],
    ],
    "balls": [["mesh", "F", "--cube-size", "0.2", "-o", "OUT.ply"]],
    "scene": [["run", "--scene", "F", "--trace", "GOOD", "--headless", "--out", "OUTDIR"]],
}
MCAP_READERS = [["inspect", "F"], ["replay", "F"], ["record", "--port", "replay://F?speed=0", "-o", "OUT.mcap"],
                ["run", "--trace", "F", "--headless", "--out", "OUTDIR"]]


def _file_cases():
    for fmt, (good, with_value) in FORMATS.items():
        contents = {name: raw.replace(b"{good}", good.encode()) for name, raw in SYNTAX_CASES.items()}
        contents.update({f"value-{name}": with_value.replace("VALUE", v).encode() for name, v in VALUE_CASES.items()})
        if fmt == "script":
            contents.update({name: text.encode() for name, text in SCRIPT_ONLY.items()})
        contents["missing"] = None
        contents["folder"] = "folder"
        for argv in READERS[fmt]:
            for name, data in contents.items():
                if argv[0] == "run" and not name.startswith(("value-n", "deep", "control", "invalid", "missing")):
                    continue  # run reads the same readers as the commands above: a sample of the cases
                yield pytest.param(fmt, argv, data, id=f"{'-'.join(a for a in argv[:2])}[{fmt}:{name}]")


def _materialize(tmp_path: Path, data, suffix: str) -> Path:
    path = tmp_path / f"input{suffix}"
    if data == "folder":
        path.mkdir()
    elif data is not None:
        path.write_bytes(data)
    return path


def _argv(argv, tmp_path: Path, f: Path) -> list[str]:
    good = tmp_path / "good.yaml"
    good.write_text(GOOD_SCRIPT)
    subst = {"F": str(f), "OUT.mcap": str(tmp_path / "out.mcap"), "OUT.ply": str(tmp_path / "out.ply"),
             "OUTDIR": str(tmp_path / "outdir"), "GOOD": str(good)}
    return [subst.get(a, a).replace("replay://F", f"replay://{f}") if a.startswith("replay://") else subst.get(a, a)
            for a in argv]


def run_cli(argv, capsys) -> tuple[int, str, str]:
    code = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return code, out, err


def _no_outputs(tmp_path: Path) -> None:
    left = [p.name for p in tmp_path.iterdir() if p.name.startswith(".") or p.name in ("out.mcap", "out.ply")]
    assert not left, left  # no output, no temporary file


@pytest.mark.slow
@pytest.mark.parametrize("fmt, argv, data", list(_file_cases()))
def test_bad_file(fmt, argv, data, tmp_path, capsys):
    f = _materialize(tmp_path, data, ".yaml")
    code, _, err = run_cli(_argv(argv, tmp_path, f), capsys)
    assert_one_line(code, err, 2, str(f))
    _no_outputs(tmp_path)


MCAP_CASES = {"missing": None, "folder": "folder", "empty": b"", "garbage": bytes(range(256)) * 8,
              "magic-only": b"\x89MCAP0\r\n", "magic-then-garbage": b"\x89MCAP0\r\n" + b"\xff" * 300}


@pytest.mark.parametrize("argv", MCAP_READERS, ids=lambda a: "-".join(a[:1]))
@pytest.mark.parametrize("name", list(MCAP_CASES))
def test_bad_trace(argv, name, tmp_path, capsys):
    f = _materialize(tmp_path, MCAP_CASES[name], ".mcap")
    code, _, err = run_cli(_argv(argv, tmp_path, f), capsys)
    assert_one_line(code, err, 2, str(f))
    _no_outputs(tmp_path)


# (argv, a word the one line must hold); every one exits 2 before anything starts.
BAD_ARGS = [
    (["mesh", "B", "--cube-size", v, "-o", "OUT.ply"], "--cube-size") for v in ("nan", "0", "-1", "inf", "x", "1e-7")
] + [
    (["mesh", "B", "-o", "OUT.ply"], "--cube-size"),
    (["mesh", "B", "--method", "octree", "--max-depth", "40", "-o", "OUT.ply"], "--max-depth"),
    (["mesh", "B", "--cube-size", "0.1", "--max-depth", "3", "-o", "OUT.ply"], "--max-depth"),
    (["mesh", "B", "--cube-size", "0.001", "-o", "OUT.ply", "--max-memory", "1M"], "memory limit"),
    (["mesh", "B", "--cube-size", "0.1", "-o", "OUT.ply", "--max-memory", "lots"], "--max-memory"),
    (["mesh", "B"], "--output"),
    (["replay", "S", "--speed", "nan"], "--speed"),
    (["replay", "S", "--speed", "-1"], "--speed"),
    (["replay", "S", "--speed", "inf"], "--speed"),
    (["replay", "S", "--pty", "--speed", "0"], "--speed"),
    (["replay", "S", "--link", "x"], "--link"),
    (["replay", "S", "--pty", "--linger", "nan"], "--linger"),
    (["board", "--trajectory", "S", "--speed", "nan"], "--speed"),
    (["board", "--trajectory", "S", "--speed", "-2"], "--speed"),
    (["board", "--trajectory", "S", "--who-am-i", "0x1ff"], "--who-am-i"),
    (["board", "--trajectory", "S", "--unplug-sensor", "5:1"], "--unplug-sensor"),
    (["board", "--trajectory", "S", "--unplug-sensor", "nan:1"], "--unplug-sensor"),
    (["record", "--port", "x", "-o", "OUT.mcap", "--duration", "nan"], "--duration"),
    (["record", "--port", "x", "-o", "OUT.mcap", "--duration", "0"], "--duration"),
    (["record", "--port", "x", "-o", "OUT.mcap", "--duration", "-5"], "--duration"),
    (["record", "--port", "x", "-o", "OUT.mcap", "--baud", "0"], "--baud"),
    (["record", "--port", "/dev/ttyNOPE9", "-o", "OUT.mcap"], "/dev/ttyNOPE9"),
    (["record", "--port", "replay://", "-o", "OUT.mcap"], "replay://"),
    (["record", "--port", "replay://S?speed=abc", "-o", "OUT.mcap"], "speed"),
    (["record", "--port", "replay://S?bogus=1", "-o", "OUT.mcap"], "bogus"),
    (["demo", "--speed", "nan"], "--speed"),
    (["synth", "S"], "--output"),
    (["inspect"], "trace"),
    (["frobnicate"], "frobnicate"),
    (["synth", "S", "-o", "OUT.mcap", "--no-such-option"], "--no-such-option"),
] + [
    (["run", "--trace", "S", "--headless", "--out", "OUTDIR", opt, v], opt)
    for opt, values in (("--cube-size", ("0", "-1", "nan", "2")), ("--fps", ("0", "nan")),
                        ("--duration", ("nan", "-1", "0")), ("--speed", ("nan", "-1")), ("--size", ("0x0", "big")),
                        ("--video", ("run.avi", "../x.mp4")), ("--baud", ("0",)))
    for v in values
] + [
    (["run", "--trace", "S", "--headless", "--out", "OUTDIR", "--cube-size", "0.0001"], "memory limit"),
    (["run", "--trace", "S", "--headless", "--out", "OUTDIR", "--route", "z"], "--route"),
]


@pytest.mark.parametrize("argv, word", BAD_ARGS, ids=lambda v: " ".join(v) if isinstance(v, list) else None)
def test_bad_argument(argv, word, tmp_path, capsys):
    script = tmp_path / "s.yaml"
    script.write_text(GOOD_SCRIPT)
    balls = tmp_path / "b.yaml"
    balls.write_text(GOOD_BALLS)
    subst = {"S": str(script), "B": str(balls), "OUT.mcap": str(tmp_path / "out.mcap"),
             "OUT.ply": str(tmp_path / "out.ply"), "OUTDIR": str(tmp_path / "outdir")}
    args = [subst.get(a, a.replace("replay://S", f"replay://{script}")) for a in argv]
    code, _, err = run_cli(args, capsys)
    assert_one_line(code, err, 2, word)
    _no_outputs(tmp_path)
    assert not (tmp_path / "outdir").exists()


# Outputs that cannot be written: a folder, a file in a missing folder, a file where a folder is
# wanted, a link onto a file of the user's. (As root, permission bits do not stop a write.)
UNWRITABLE = [
    (["synth", "S", "-o", "DIR"], "DIR"),
    (["synth", "S", "-o", "NODIR/x.mcap"], "NODIR"),
    (["synth", "S", "-o", "FILE/x.mcap"], "FILE"),
    (["mesh", "B", "--cube-size", "0.2", "-o", "DIR"], "DIR"),
    (["mesh", "B", "--cube-size", "0.2", "-o", "NODIR/m.ply"], "NODIR"),
    (["inspect", "T", "--csv", "DIR"], "DIR"),
    (["inspect", "T", "--csv", "NODIR/x.csv"], "NODIR"),
    (["inspect", "T", "--repair", "NODIR/x.mcap"], "NODIR"),
    (["inspect", "T", "--repair", "T"], "--repair"),
    (["record", "--port", "replay://T?speed=0", "-o", "DIR"], "DIR"),
    (["record", "--port", "replay://T?speed=0", "-o", "NODIR/r.mcap"], "NODIR"),
    (["replay", "T", "--pty", "--link", "FILE"], "FILE"),
    (["replay", "T", "--pty", "--link", "DIR"], "DIR"),
    (["replay", "T", "--pty", "--link", "NODIR/tty"], "NODIR"),
    (["replay", "T", "--pty", "--link", "OTHERLINK"], "OTHERLINK"),
    (["board", "--trajectory", "S", "--link", "FILE"], "FILE"),
    (["board", "--trajectory", "S", "--link", "NODIR/tty"], "NODIR"),
    (["board", "--trajectory", "S", "--eeprom", "DIR"], "DIR"),
    (["run", "--trace", "S", "--headless", "--out", "FILE"], "FILE"),
    (["run", "--trace", "S", "--headless", "--out", "NODIR/deeper"], "NODIR"),
    (["run", "--trace", "S", "--headless", "--out", "OUTDIR", "--record", "NODIR/r.mcap"], "NODIR"),
    (["run", "--trace", "S", "--headless", "--out", "OUTDIR", "--record", "DIR"], "DIR"),
]


@pytest.mark.parametrize("argv, word", UNWRITABLE, ids=lambda v: " ".join(v) if isinstance(v, list) else None)
def test_unwritable_output(argv, word, tmp_path, capsys, trace_path):
    script = tmp_path / "s.yaml"
    script.write_text(GOOD_SCRIPT)
    balls = tmp_path / "b.yaml"
    balls.write_text(GOOD_BALLS)
    user_file = tmp_path / "notes.txt"
    user_file.write_text("the user's own notes\n")
    (tmp_path / "adir").mkdir()
    os.symlink(str(user_file), tmp_path / "otherlink")
    subst = {"S": str(script), "B": str(balls), "T": str(trace_path), "DIR": str(tmp_path / "adir"),
             "NODIR": str(tmp_path / "nodir"), "FILE": str(user_file), "OTHERLINK": str(tmp_path / "otherlink"),
             "OUTDIR": str(tmp_path / "outdir")}
    args = []
    for a in argv:
        for key in sorted(subst, key=len, reverse=True):
            if a == key or a.startswith(key + "/") or a.startswith(f"replay://{key}?"):
                a = a.replace(key, subst[key], 1)
                break
        args.append(a)
    code, _, err = run_cli(args, capsys)
    assert_one_line(code, err, 2, subst.get(word, word))
    assert user_file.read_text() == "the user's own notes\n" and not user_file.is_symlink()
    assert os.readlink(tmp_path / "otherlink") == str(user_file)
    assert list((tmp_path / "adir").iterdir()) == []
    assert not (tmp_path / "nodir").exists()
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".")]
