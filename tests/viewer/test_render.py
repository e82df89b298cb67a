"""A rendered frame of a known state: the droplet where it projects, the level's colours where they
belong, contact shadows, refraction. Image statistics with tolerances, never byte equality."""
from __future__ import annotations

import math

import numpy as np
import pytest

from sim.scene_file import load_scene
from viewer.frame import FrameState
from viewer.sample_level import sample_frame, sample_level


def srgb(color) -> np.ndarray:
    """Linear RGB to the gamma-encoded value the shaders write (gamma 2.0, close to sRGB)."""
    return np.sqrt(np.asarray(color, float))


def chroma(rgb) -> np.ndarray:
    """Colour with the brightness divided out (sums to 1)."""
    rgb = np.asarray(rgb, float)
    return rgb / max(rgb.sum(), 1e-9)


def _patch(image, x, y, half=2):
    xi, yi = int(round(x)), int(round(y))
    return image[yi - half: yi + half + 1, xi - half: xi + half + 1].reshape(-1, 3).astype(float).mean(axis=0)


def _render(renderer, frame, hud=False):
    renderer.render(frame, draw_hud=hud)
    return renderer.read_rgb()


def _without_water(frame):
    return FrameState(frame.scene, [], frame.focus, frame.gravity_board, frame.hud)


def _projected_radius(renderer, frame, center, radius):
    right, _ = renderer.camera.screen_axes()
    a = np.array(renderer.project(frame, center))
    b = np.array(renderer.project(frame, np.asarray(center) + radius * right))
    return float(np.linalg.norm(b - a))


@pytest.mark.parametrize("pitch_deg,roll_deg", [(0, 0), (10, -6)])
def test_droplet_pixels_lie_around_its_projected_position(renderer, pitch_deg, roll_deg):
    frame = sample_frame(pitch=math.radians(pitch_deg), roll=math.radians(roll_deg))
    frame = FrameState(frame.scene, frame.meshes[:1], frame.focus, frame.gravity_board, {})
    with_drop = _render(renderer, frame).astype(int)
    without = _render(renderer, _without_water(frame)).astype(int)
    changed = np.abs(with_drop - without).max(axis=2) > 20
    ys, xs = np.nonzero(changed)
    mesh = frame.meshes[0][1]
    center = (mesh.vertices.min(axis=0) + mesh.vertices.max(axis=0)) / 2
    px, py = renderer.project(frame, center)
    radius_px = _projected_radius(renderer, frame, center, frame.scene.droplet_radius)
    assert radius_px > 10  # the camera follows the droplet: it is big on screen
    assert len(xs) > 0.5 * math.pi * radius_px**2  # most of its disc differs from the floor behind it
    # Changed pixels: the droplet's silhouette plus its contact shadow, which lies below it on screen.
    assert abs(xs.mean() - px) < 0.3 * radius_px
    assert py - 1.25 * radius_px < ys.min() < py - 0.4 * radius_px
    assert py < ys.mean() < py + 0.8 * radius_px
    assert ys.max() < py + 2.5 * radius_px
    assert xs.max() - xs.min() == pytest.approx(2 * radius_px, rel=0.35)
    far = (np.hypot(xs - px, ys - py) > 3.0 * radius_px).sum()
    assert far < 0.02 * len(xs)  # nothing changes far from the droplet
    # The highlight: the brightest droplet pixel is near white.
    assert with_drop[changed].max() >= 235


BETWEEN_FLOOR_AND_RAMP = np.array([-0.02, 0.0, 0.03])  # m: camera focus with floor and ramp in view


def test_level_colours_where_the_solids_project(renderer):
    scene = sample_level()
    frame = sample_frame(scene, position=BETWEEN_FLOOR_AND_RAMP)
    frame = FrameState(scene, [], frame.focus, frame.gravity_board, {})
    image = _render(renderer, frame)
    checked = 0
    for solid, offset in ((scene.solid("floor_upper"), (-0.07, 0.02)), (scene.solid("ramp"), (0.0, 0.0)),
                          (scene.solid("border_back"), (0.0, 0.0))):
        top = solid.center + solid.rotation @ (np.array([offset[0], offset[1], 0.0]) + [0, 0, solid.half_extents[2]])
        x, y = renderer.project(frame, top)
        assert 5 <= x < renderer.size[0] - 5 and 5 <= y < renderer.size[1] - 5, solid.name
        got = _patch(image, x, y)
        np.testing.assert_allclose(chroma(got), chroma(srgb(solid.color)), atol=0.05, err_msg=solid.name)
        checked += 1
    assert checked == 3
    sky = image[2:6, :, :].reshape(-1, 3).astype(float).mean(axis=0)  # top rows: the sky gradient
    assert sky[2] > sky[0] + 20  # blue


def test_tilt_moves_the_level_on_screen(renderer):
    scene = sample_level()
    ramp = scene.solid("ramp")
    top = ramp.center + ramp.rotation @ np.array([0.0, 0.0, ramp.half_extents[2]])
    flat = sample_frame(scene, position=BETWEEN_FLOOR_AND_RAMP)
    tilted = sample_frame(scene, position=BETWEEN_FLOOR_AND_RAMP, pitch=math.radians(15), roll=math.radians(8))
    p0 = np.array(renderer.project(flat, top))
    p1 = np.array(renderer.project(tilted, top))
    assert np.linalg.norm(p1 - p0) > 5
    for frame, p in ((flat, p0), (tilted, p1)):
        image = _render(renderer, FrameState(scene, [], frame.focus, frame.gravity_board, {}))
        np.testing.assert_allclose(chroma(_patch(image, *p)), chroma(srgb(ramp.color)), atol=0.05)


def test_contact_shadow_darkens_the_floor_around_a_droplet(renderer):
    scene = sample_level()
    frame = sample_frame(scene)
    mesh = frame.meshes[0][1]
    r = scene.droplet_radius
    lifted = type(mesh)(mesh.vertices + np.float32([0, 0, 0.2 * r]), mesh.normals, mesh.triangles)
    frame = FrameState(scene, [("moving", lifted)], frame.focus, frame.gravity_board, {})
    floor_z = scene.solid("floor_upper").center[2] + scene.solid("floor_upper").half_extents[2]
    right, _ = renderer.camera.screen_axes()
    below = np.array([frame.focus[0], frame.focus[1], floor_z])
    with_drop = _render(renderer, frame)
    without = _render(renderer, _without_water(frame))
    for side in (-1.0, 1.0):  # beside the droplet's silhouette, left and right on screen
        x, y = renderer.project(frame, below + side * 1.05 * r * right)
        assert _patch(with_drop, x, y, 1).sum() < 0.92 * _patch(without, x, y, 1).sum()
    x, y = renderer.project(frame, below + 5 * r * right)  # far away: no shadow
    assert _patch(with_drop, x, y, 1).sum() == pytest.approx(_patch(without, x, y, 1).sum(), rel=0.03)


def test_water_refracts_the_colour_behind_it(renderer):
    """The droplet is transparent: its middle shows the hue of the solid behind it, and moving the
    droplet over another solid changes that hue."""
    scene = sample_level()
    hues = {}
    for name in ("floor_upper", "ledge"):
        solid = scene.solid(name)
        spot = solid.center + np.array([0.0, 0.0, solid.half_extents[2] + scene.droplet_radius])
        frame = sample_frame(scene, position=spot)
        frame = FrameState(scene, frame.meshes[:1], frame.focus, frame.gravity_board, {})
        image = _render(renderer, frame)
        mesh = frame.meshes[0][1]
        x, y = renderer.project(frame, (mesh.vertices.min(axis=0) + mesh.vertices.max(axis=0)) / 2)
        hues[name] = chroma(_patch(image, x, y, 2))
        behind = chroma(srgb(solid.color))
        assert np.abs(hues[name] - behind).max() < 0.08, name
    assert hues["floor_upper"][0] > hues["floor_upper"][2]  # sand: red over blue
    assert hues["ledge"][2] > hues["ledge"][0]  # teal: blue over red


def test_hud_text_and_help_panel_are_drawn(renderer):
    frame = sample_frame(hud={"fps": 59.9, "frame_ms": 16.7, "link": {"frames_per_s": 200, "dropped": 1,
                                                                          "crc_errors": 2, "latency_ms": 3.5}})
    bare = _render(renderer, frame, hud=False).astype(int)
    hud = _render(renderer, frame, hud=True).astype(int)
    w, h = renderer.size
    panel = (slice(6, 60), slice(6, 160))
    assert hud[panel].mean() < bare[panel].mean() - 30  # the dark panel behind the text
    assert (hud[panel].max(axis=2) > 200).sum() > 50  # white glyph pixels in it
    renderer.hud.show_help = True
    helped = _render(renderer, frame, hud=True).astype(int)
    centre = (slice(h // 2 - 20, h // 2 + 20), slice(w // 2 - 60, w // 2 + 60))
    assert helped[centre].mean() < hud[centre].mean() - 40
    renderer.hud.show_help = False


def test_thesis_scene_renders_with_its_static_droplets(renderer):
    scene = load_scene("thesis")
    frame = sample_frame(scene, subdivisions=2)
    assert len(frame.meshes) == 1 + len(scene.static_droplets)
    image = _render(renderer, frame)
    lo = _render(renderer, _without_water(frame))
    assert (np.abs(image.astype(int) - lo.astype(int)).max(axis=2) > 20).sum() > 200


def test_new_meshes_are_uploaded_and_unchanged_ones_reused(renderer):
    """Each frame's meshes are drawn, also when a new Mesh replaces one (never a stale upload)."""
    scene = sample_level()
    a = sample_frame(scene)
    right, _ = renderer.camera.screen_axes()
    mesh = a.meshes[0][1]
    shifted = type(mesh)(mesh.vertices + np.float32(2.5 * scene.droplet_radius * right), mesh.normals, mesh.triangles)
    b = FrameState(scene, [("moving", shifted)], a.focus, a.gravity_board, {})
    a = FrameState(scene, a.meshes[:1], a.focus, a.gravity_board, {})
    img_a = _render(renderer, a)
    assert np.array_equal(_render(renderer, a), img_a)  # same objects again: same picture
    img_b = _render(renderer, b)
    x, y = renderer.project(b, np.asarray(a.focus) + 2.5 * scene.droplet_radius * right)
    assert np.abs(img_b.astype(int) - img_a.astype(int)).max() > 50
    assert np.abs(_patch(img_b, x, y) - _patch(img_a, x, y)).max() > 10  # the droplet moved there


def test_a_broken_mesh_or_focus_does_not_crash_the_renderer(renderer):
    scene = sample_level()
    good = sample_frame(scene)
    mesh = good.meshes[0][1]
    bad_vertices = mesh.vertices.copy()
    bad_vertices[::7] = np.nan
    broken = type(mesh)(bad_vertices, mesh.normals, mesh.triangles)
    _render(renderer, FrameState(scene, [("moving", broken)], good.focus, good.gravity_board, {}))
    image = _render(renderer, FrameState(scene, good.meshes, np.array([np.nan, 0, 0]), np.zeros(3), {}))
    assert image.shape == (renderer.size[1], renderer.size[0], 3)


@pytest.mark.slow
@pytest.mark.parametrize("size", [(320, 240), (640, 480), (1280, 720), (1920, 1080), (3840, 2160)])
def test_hud_is_sized_from_the_frame(renderer, size):
    """Issue 16: the HUD covers at most a quarter of the frame (at 320x240 its panel alone covered
    59% x 61%) and its text stays readable (12-pixel font cells, never shrunk; bigger on big
    frames). Measured on the rendered pixels: those the HUD changes, with and without it."""
    from viewer.hud import hud_scale

    frame = sample_frame(hud={"fps": 59.9, "frame_ms": 16.7, "sim_ms": 2.5, "t_s": 12.25, "status": "landed floor_4",
                              "source": "trace route a.yaml", "surface": {"method": "marching", "cube_size": 0.0625,
                                                                        "triangles": 1716},
                              "link": {"frames_per_s": 200, "dropped": 1, "crc_errors": 2, "latency_ms": 3.5}})
    renderer.resize(size)
    try:
        bare = _render(renderer, frame, hud=False).astype(int)
        hud = _render(renderer, frame, hud=True).astype(int)
    finally:
        renderer.resize((320, 240))
    changed = np.abs(hud - bare).max(axis=2) > 0
    w, h = size
    assert changed.sum() <= 0.25 * w * h, changed.mean()
    ys, xs = np.nonzero(changed[: h // 2, : w // 2])  # the statistics panel's pixel box
    assert (xs.max() - xs.min()) * (ys.max() - ys.min()) <= 0.25 * w * h
    scale = hud_scale(size)
    assert scale >= 1 and (scale >= 2) == (min(w / 960, h / 540) >= 2)
    assert (hud[: h // 2, : w // 2].max(axis=2) > 200).sum() > 100 * scale * scale  # white glyphs drawn
