"""The thesis level and the scene loader's errors (file:line)."""
from __future__ import annotations

import math

import numpy as np
import pytest

from sim.errors import SimInputError
from sim.scene_file import SceneError, load_scene, parse_scene


@pytest.fixture(scope="module")
def thesis():
    return load_scene("thesis")


def top_point(solid, along: float) -> np.ndarray:
    """Point on the middle line of a solid's top face, `along` in [-1, 1] of its length."""
    return solid.center + solid.rotation @ (solid.half_extents * np.array([along, 0.0, 1.0]))


def test_thesis_level_has_the_appendix_b_parts(thesis):
    by_kind = {}
    for s in thesis.solids:
        by_kind.setdefault(s.kind, []).append(s)
        assert 0.0 < s.contact_angle < math.pi
        assert np.allclose(s.rotation.T @ s.rotation, np.eye(3), atol=1e-12)
        assert np.linalg.det(s.rotation) == pytest.approx(1.0)
    floors = sorted(by_kind["floor"], key=lambda s: s.center[2])
    assert len(floors) == 4 and len(by_kind["slide"]) == 1
    assert len(by_kind["ramp"]) >= 3 and len(by_kind["border"]) >= 4
    tops = [f.center[2] + f.half_extents[2] for f in floors]
    assert np.all(np.diff(tops) > 0.5)  # stacked: each floor higher
    # terraces: each higher floor covers a part of the one below, leaving a step exposed
    for lower, upper in zip(floors, floors[1:]):
        lo_max = lower.center + lower.half_extents
        up_max = upper.center + upper.half_extents
        assert up_max[1] < lo_max[1]
    assert len({s.contact_angle for s in thesis.solids}) >= 4  # surfaces differ


def test_the_moving_droplet_starts_on_the_top_floor(thesis):
    top = max((s for s in thesis.solids if s.kind == "floor"), key=lambda s: s.center[2])
    assert top.name == "floor_4"
    assert thesis.start[2] == pytest.approx(top.center[2] + top.half_extents[2] + thesis.droplet_radius)


def test_one_ramp_ends_in_the_air_and_the_slide_links_two_floors(thesis):
    ramp = thesis.solid("ramp_air")
    end = top_point(ramp, 1.0)
    floor_4 = thesis.solid("floor_4")
    assert end[1] > floor_4.center[1] + floor_4.half_extents[1]  # beyond the top terrace's edge
    assert end[2] > floor_4.center[2] + floor_4.half_extents[2]  # and above it: in the air
    slide = thesis.solid("slide")
    start, foot = top_point(slide, -1.0), top_point(slide, 1.0)
    assert start[2] == pytest.approx(2.0) and foot[2] == pytest.approx(1.0)
    assert math.degrees(math.acos(slide.top_normal()[2])) == pytest.approx(20.0)


def test_static_droplets_include_a_cluster_of_twenty(thesis):
    names = [d.name for d in thesis.static_droplets]
    cluster = [n for n in names if n.startswith("c")]
    assert len(cluster) == 20 and len(set(names)) == len(names)
    for d in thesis.static_droplets:
        solid = thesis.solid(d.surface)
        local = solid.rotation.T @ (d.position - solid.center)
        assert local[2] == pytest.approx(solid.half_extents[2])  # on the top face
        assert np.all(np.abs(local[:2]) <= solid.half_extents[:2])


GOOD = """\
name: t
droplet: {on: base, at: [1, 1], radius: 0.5}
solids:
  - {name: base, kind: floor, min: [0, 0, -1], max: [4, 4, 0]}
"""


@pytest.mark.parametrize(
    "text, line, words",
    [
        (GOOD.replace("kind: floor", "kind: flor"), 4, "kind must be one of"),
        (GOOD.replace("max: [4, 4, 0]", "max: [4, 4]"), 4, "max must be a list of 3 numbers"),
        (GOOD.replace("max: [4, 4, 0]", "max: [4, x, 0]"), 4, "max[1] must be a number"),
        (GOOD.replace("radius: 0.5", "radius: -2"), 2, "must be above 0"),
        (GOOD.replace("at: [1, 1]", "at: [9, 1]"), 2, "is not on the top of 'base'"),
        (GOOD.replace("on: base", "on: nowhere"), 2, "no solid named 'nowhere'"),
        (GOOD + "  - {name: base, kind: floor, min: [0, 0, -1], max: [4, 4, 0]}\n", 5, "used twice"),
        (GOOD + "colour: red\n", 5, "unknown key 'colour'"),
        (GOOD.replace("{name: base,", "{name: base, contact_angle_deg: 190,"), 4, "contact_angle_deg"),
        (GOOD.replace("solids:\n", "solids:\n  - [1, 2\n"), 5, "YAML syntax error"),
        (GOOD + "static_droplets:\n  - {name: s, on: base, at: [1, 2]}\n", 6, "missing key 'radius'"),
    ],
)
def test_bad_scene_names_file_and_line(text, line, words):
    with pytest.raises(SceneError) as info:
        parse_scene(text, "level.yaml")
    message = str(info.value)
    assert message.startswith(f"level.yaml:{line}: "), message
    assert words in message
    assert isinstance(info.value, SimInputError)


def test_bad_scene_file_on_disk(tmp_path):
    path = tmp_path / "broken.yaml"
    path.write_text(GOOD.replace("radius: 0.5", "radius: big"))
    with pytest.raises(SceneError, match=rf"^{path}:2: droplet radius must be a number"):
        load_scene(path)
    with pytest.raises(SceneError, match="no such scene file"):
        load_scene(tmp_path / "missing.yaml")


def test_good_scene_parses(tmp_path):
    scene = parse_scene(GOOD, "level.yaml")
    assert scene.solid("base").friction == 0.03
    assert np.allclose(scene.start, [1, 1, 0.5])
    assert scene.gravity == pytest.approx(9.80665)
