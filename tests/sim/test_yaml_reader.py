"""sim.yaml_reader: one answer for tilt scripts, scenes and ball files (issue 15, item 4)."""
from __future__ import annotations

import math
import textwrap

import pytest

from sim.errors import SimInputError
from sim.yaml_reader import MAX_DEPTH, Map, Reader, Scalar, Seq, YamlInputError, parse, read_file

SCENE = textwrap.dedent("""\
    name: tiny
    droplet: {on: base, at: [1, 1], radius: RADIUS}
    solids:
      - {name: base, kind: floor, min: [0, 0, -1], max: [4, 4, 0]}
""")


def _three(value: str):
    """The same value read by a tilt script (a keyframe's t) and a scene (the droplet's radius)."""
    from rig.script import parse_script
    from sim.scene_file import parse_scene

    return (parse_script(f"keyframes:\n  - {{t: 0}}\n  - {{t: {value}}}\n", "s.yaml").keyframes[1].t,
            parse_scene(SCENE.replace("RADIUS", value), "l.yaml").droplet_radius)


@pytest.mark.parametrize("text, value", [("1e0", 1.0), ("2", 2.0), (".5", 0.5), ("1.5e-1", 0.15), ("0x2", 2.0),
                                         ("+3", 3.0)])
def test_numbers_read_the_same_in_scripts_and_scenes(text, value):
    t, radius = _three(text)
    assert t == pytest.approx(value) and radius == pytest.approx(value)


@pytest.mark.parametrize("text", ["'1'", "yes", "on", "true", "1:30", "2001-12-14", ".nan", ".inf", "~", "[1]"])
def test_non_numbers_are_refused_the_same_way(text):
    from rig.errors import BadInput
    from rig.script import parse_script
    from sim.scene_file import SceneError, parse_scene

    with pytest.raises(BadInput) as a:
        parse_script(f"keyframes:\n  - {{t: 0}}\n  - {{t: {text}}}\n", "s.yaml")
    with pytest.raises(SceneError) as b:
        parse_scene(SCENE.replace("RADIUS", text), "l.yaml")
    assert str(a.value).startswith("s.yaml:3: keyframe 1: t must be ") and "number" in str(a.value)
    assert str(b.value).startswith("l.yaml:2: droplet radius must be ") and "number" in str(b.value)


def test_plain_scalars_resolve_by_yaml_1_2():
    doc = parse("a: yes\nb: true\nc: 1e3\nd: 0o17\ne: '5'\nf: ~\ng: 1:30\nh: False\n", "x.yaml")
    values = {k: v.value for k, v in doc.values.items()}
    assert values == {"a": "yes", "b": True, "c": 1000.0, "d": 15, "e": "5", "f": None, "g": "1:30", "h": False}
    assert math.isnan(parse("a: .nan\n", "x").values["a"].value)


@pytest.mark.parametrize("text, line, words", [
    ("a: 1\nb: 2\na: 3\n", 3, "duplicate key 'a' (first given at line 1)"),
    ("a: [" * 40 + "]" * 40 + "\n", 1, f"nested more than {MAX_DEPTH} levels deep"),
    ("a: &x 1\nb: *x\n", 1, "anchors"),
    ("a: *x\n", 1, "aliases"),
    ("a: !!python/name:os.system 1\n", 1, "tags"),
    ("a: 1\n---\na: 2\n", 2, "only one YAML document"),
    ("<<: {a: 1}\n", 1, "merge keys"),
    ("a: 1\n\x07\n", 2, "control character 0x07"),
    ("a: 1" + "0" * 40 + "\n", 1, "digits"),
    ("a: [1, 2\n", 2, "YAML syntax error"),
])
def test_errors_are_one_line_with_file_and_line(text, line, words):
    with pytest.raises(YamlInputError) as info:
        parse(text, "f.yaml")
    msg = str(info.value)
    assert msg.startswith(f"f.yaml:{line}: ") and words in msg and "\n" not in msg, msg
    assert isinstance(info.value, SimInputError)


def test_very_deep_nesting_is_an_error_not_a_recursion_error():
    with pytest.raises(YamlInputError, match="nested more than"):
        parse("k: " + "[" * 100_000 + "]" * 100_000, "deep.yaml")


def test_invalid_utf8_names_the_line_and_byte_offset(tmp_path):
    f = tmp_path / "bad.yaml"
    f.write_bytes(b"a: 1\nb: \xe2\x28\xa1\n")
    with pytest.raises(YamlInputError, match=rf"^{f}:2: not UTF-8 text \(byte offset 8: 0xe2\)$"):
        read_file(f)


def test_duplicate_keys_are_refused_in_ball_files_too(tmp_path):
    from rig.commands.mesh import load_balls
    from rig.errors import BadInput

    f = tmp_path / "b.yaml"
    f.write_text("balls:\n  - {center: [0, 0, 0], radius: 1, radius: 2}\n")
    with pytest.raises(BadInput, match=r":2: duplicate key 'radius'"):
        load_balls(f)


def test_walker_checks_types_ranges_and_keys():
    r = Reader("w.yaml")
    doc = r.root("m: {x: 3, y: [1, 2, 3]}\nn: 7\n")
    assert isinstance(doc, Map) and isinstance(doc.values["n"], Scalar) and isinstance(doc.values["m"].values["y"], Seq)
    m = r.mapping(doc.values["m"], "m", ("x", "y"), required=("x",))
    assert r.vector(m["y"], "y", 3) == (1, 2, 3)
    with pytest.raises(YamlInputError, match=r"^w.yaml:2: n must be from 0 to 5, not 7$"):
        r.number(doc.values["n"], "n", 0, 5)
    with pytest.raises(YamlInputError, match="unknown key 'y' in m"):
        r.mapping(doc.values["m"], "m", ("x",))
    with pytest.raises(YamlInputError, match="missing key 'z' in m"):
        r.mapping(doc.values["m"], "m", required=("z",))
