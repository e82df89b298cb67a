"""Contact angle and sink-in: Young (2.16), the cap (2.17, 2.18), the thesis's search, clipping."""
from __future__ import annotations

import math

import numpy as np
import pytest

from sim.contact import (
    cap_radius,
    cap_volume,
    lower_step_by_step,
    match_height,
    sink_by_normal_search,
    sink_closed_form,
    sphere_volume,
    young_contact_angle,
    young_residual,
)
from sim.contact.clip import clip_to_cap
from sim.fields import Balls
from sim.surface import extract


def fibonacci_sphere(n: int) -> np.ndarray:
    k = np.arange(n)
    z = 1 - (2 * k + 1) / n
    r = np.sqrt(1 - z * z)
    phi = k * math.pi * (3 - math.sqrt(5))
    return np.stack([r * np.cos(phi), r * np.sin(phi), z], axis=1)


def test_young_equation_hand_values():
    # cos(theta) = (0.05 - 0.02) / 0.06 = 1/2 -> 60 degrees
    theta = young_contact_angle(0.05, 0.02, 0.06)
    assert math.degrees(theta) == pytest.approx(60.0)
    assert young_residual(theta, 0.05, 0.02, 0.06) == pytest.approx(0.0, abs=1e-15)
    assert young_residual(math.radians(90), 0.05, 0.02, 0.06) == pytest.approx(0.03)
    assert young_contact_angle(0.02, 0.02, 0.072) == pytest.approx(math.pi / 2)
    assert young_contact_angle(0.2, 0.0, 0.072) == 0.0  # complete wetting
    assert young_contact_angle(0.0, 0.2, 0.072) == pytest.approx(math.pi)
    with pytest.raises(ValueError):
        young_contact_angle(0.1, 0.1, 0.0)


def test_cap_volume_eq_2_17_hand_values():
    assert cap_volume(0.5, 1.0) == pytest.approx(math.pi * 0.25 * 2.5 / 3)  # 0.654498
    assert cap_volume(1.0, 1.0) == pytest.approx(2 * math.pi / 3)  # hemisphere
    assert cap_volume(2.0, 1.0) == pytest.approx(4 * math.pi / 3)  # sphere


def test_cap_radius_inverts_eq_2_17():
    # The thesis prints r = V/(pi h^2) + h; for a hemisphere of r = 1 that gives 5/3, not 1.
    v = 2 * math.pi / 3
    assert v / (math.pi * 1.0) + 1.0 == pytest.approx(5 / 3)
    assert cap_radius(v, 1.0) == pytest.approx(1.0)
    for h, r in [(0.3, 1.0), (1.7, 2.0), (0.01, 0.2)]:
        assert cap_radius(cap_volume(h, r), h) == pytest.approx(r)


def test_closed_form_sink_in_hand_values():
    v = sphere_volume(1.0)
    r, h, zc = sink_closed_form(v, math.radians(90))
    assert (r, h, zc) == pytest.approx((2 ** (1 / 3), 2 ** (1 / 3), 0.0), abs=1e-12)
    r, h, zc = sink_closed_form(v, math.pi)
    assert (r, h, zc) == pytest.approx((1.0, 2.0, 1.0))
    r, h, zc = sink_closed_form(v, math.radians(60))  # (1/2)^2 (5/2) / 4 = 0.15625 of the sphere
    assert r == pytest.approx(0.15625 ** (-1 / 3))
    assert h == pytest.approx(r / 2) and zc == pytest.approx(-r / 2)
    for deg in (20, 45, 70, 100, 135, 170):
        r, h, zc = sink_closed_form(v, math.radians(deg))
        assert cap_volume(h, r) == pytest.approx(v, rel=1e-12)
        assert -zc / r == pytest.approx(math.cos(math.radians(deg)))


def test_step_by_step_lowering_keeps_the_volume():
    v = sphere_volume(0.3)
    for ratio in (0.9, 0.5, 0.0, -0.5, -0.99):
        r, h, zc, steps = lower_step_by_step(v, 0.3, ratio, 200)
        assert cap_volume(h, r) == pytest.approx(v, rel=1e-12)
        assert h == pytest.approx(r * (1 - ratio), rel=0.02)  # one step of h/200 and r moving with it
        assert zc == pytest.approx(h - r)
        assert steps > 0


def test_match_height_against_numpy():
    pts = fibonacci_sphere(5000) * 0.7 + np.array([1.0, 2.0, 3.0])
    nrm = (pts - np.array([1.0, 2.0, 3.0])) / 0.7
    up = np.array([0.0, 0.0, 1.0])
    for deg in (30, 90, 150):
        t, tol = math.radians(deg), math.radians(2)
        ang = np.arccos(np.clip(nrm @ up, -1, 1))
        sel = np.abs(ang - t) <= tol
        height, count = match_height(pts, nrm, np.array([1.0, 2.0, 3.0]), up, t, tol)
        assert count == int(sel.sum())
        assert height == pytest.approx(float(((pts[sel] - [1, 2, 3]) @ up).mean()))
        assert height / 0.7 == pytest.approx(math.cos(t), abs=0.02)


@pytest.mark.parametrize("deg", [60, 90, 120, 150, 180])
def test_thesis_search_agrees_with_closed_form(deg):
    pts = fibonacci_sphere(20000)
    v = sphere_volume(1.0)
    r1, h1, z1 = sink_closed_form(v, math.radians(deg))
    r2, h2, z2 = sink_by_normal_search(pts, pts, np.zeros(3), [0, 0, 1], math.radians(deg), v, 1.0)
    assert r2 == pytest.approx(r1, rel=0.01)
    assert h2 == pytest.approx(h1, rel=0.015)
    assert cap_volume(h2, r2) == pytest.approx(v, rel=1e-12)


def test_thesis_search_on_an_extracted_droplet_mesh():
    balls = Balls(np.zeros((1, 3)), np.array([1.0]), np.array([1.0]), density="wyvill", threshold=0.5)
    mesh = extract(balls, 0.05)  # sphere of radius 0.5
    v = sphere_volume(0.5)
    for deg in (70, 100, 135):
        r1, h1, _ = sink_closed_form(v, math.radians(deg))
        r2, h2, _ = sink_by_normal_search(mesh.vertices, mesh.normals, np.zeros(3), [0, 0, 1], math.radians(deg), v, 0.5)
        assert r2 == pytest.approx(r1, rel=0.015)
        assert h2 == pytest.approx(h1, rel=0.02)


def _closed_at_the_rim(mesh, z=0.0):
    """The cut wall and the disc meet edge to edge: every edge without a reversed partner (by
    index) lies on the plane, and its reverse exists between vertices at the same positions
    (the disc repeats the rim vertices with its own normal)."""
    t = mesh.triangles.astype(np.int64)
    e = np.concatenate([t[:, [0, 1]], t[:, [1, 2]], t[:, [2, 0]]])
    directed = set(map(tuple, e.tolist()))
    open_edges = [(a, b) for a, b in directed if (b, a) not in directed]
    v = mesh.vertices
    if not open_edges:
        return True
    ends = np.array(open_edges)
    if np.abs(v[ends.reshape(-1), 2] - z).max() > 1e-6:
        return False
    by_pos = {(v[a].tobytes(), v[b].tobytes()) for a, b in open_edges}
    return all((pb, pa) in by_pos for pa, pb in by_pos)


def test_clip_to_cap_gives_a_closed_cap_of_the_right_volume():
    balls = Balls(np.array([[0.0, 0.0, 0.1]]), np.array([1.0]), np.array([1.0]), density="wyvill", threshold=0.5)
    mesh = extract(balls, 0.04)
    cap = clip_to_cap(mesh, [0.0, 0.0, 0.0], [0.0, 0.0, 1.0])
    h = 0.6
    assert cap.volume() == pytest.approx(cap_volume(h, 0.5), rel=0.01)
    assert cap.vertices[:, 2].min() >= -1e-6
    assert _closed_at_the_rim(cap)
    bottom = cap.vertices[:, 2] < 1e-6
    assert np.allclose(cap.normals[bottom & (np.abs(cap.normals[:, 2] + 1) < 1e-6)], [0, 0, -1])
    # planes that miss the mesh
    assert clip_to_cap(mesh, [0, 0, -1], [0, 0, 1]).volume() == pytest.approx(mesh.volume())
    assert len(clip_to_cap(mesh, [0, 0, 1], [0, 0, 1]).triangles) == 0
    # tilted plane
    n = np.array([0.3, -0.2, 1.0]) / np.linalg.norm([0.3, -0.2, 1.0])
    tilted = clip_to_cap(mesh, [0, 0, 0.1], n)
    assert tilted.volume() == pytest.approx(mesh.volume() / 2, rel=0.01)


def test_step_by_step_lowering_matches_a_plain_loop():
    def plain(volume, radius, ratio, steps):
        r, h, n = radius, 2 * radius, 0
        while h > r * (1 - ratio):
            h = h * (1 - 1 / steps)
            r = volume / (math.pi * h * h) + h / 3
            n += 1
        return r, h, h - r, n

    for ratio in (0.7, 0.1, -0.6):
        got = lower_step_by_step(sphere_volume(0.25), 0.25, ratio, 150)
        assert got == pytest.approx(plain(sphere_volume(0.25), 0.25, ratio, 150), rel=1e-13)
