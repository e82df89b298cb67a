"""Yu's deformation (eqs. 2.3-2.10), the extra-term mapping, the frame alignment (2.11-2.15)."""
from __future__ import annotations

import math

import numpy as np
import pytest

from sim.shape import (
    deform_local,
    extra_term,
    friction,
    h_poly,
    map_points,
    rotate_about_side,
    rotate_about_up,
    scales,
    slope_angle,
    surface_frame,
    thesis_frame,
    volume_table,
    yu_apply,
    yu_params,
)
from sim.shape.deform import RAY_COUNT, deformed_volume, map_points_ref
from sim.shape.yu import deform_local_ref, extra_term_ref

R = 0.5


def test_h_polynomial_hand_values():
    assert h_poly(0.0) == 0.0
    assert h_poly(1.0) == pytest.approx(7 / 8 + 9 / 4 + 15 / 8)  # 5
    assert h_poly(-1.0) == pytest.approx(-0.5)
    assert h_poly(0.5) == pytest.approx(1.609375)
    assert h_poly(-0.5) == pytest.approx(-0.484375)


def test_friction_eq_2_4_hand_values():
    # theta 30 deg: |G_w| = 1/2; |v| / R = 0.25
    assert friction(0.1, 0.25 * R, R, math.radians(30)) == pytest.approx(0.5 - 0.5 * 0.25)
    assert friction(-0.1, 0.25 * R, R, math.radians(30)) == pytest.approx(-0.5 - 0.5 * 0.25)
    assert friction(0.1, 3 * R, R, math.radians(30)) == pytest.approx(0.0)  # |v|/R clamped to 1


def test_scales_at_rest_are_equal_so_the_droplet_is_a_sphere():
    for p in [(0.1, 0.2, 0.3), (-0.4, 0.1, -0.2), (0.0, -0.45, 0.1)]:
        su, sv, sw = scales(*p, R, 0.0, -1.0 / 3.0)
        assert (su, sv, sw) == pytest.approx((2 / 3, 2 / 3, 2 / 3))


def test_scales_hand_values_at_45_and_90_degrees():
    # 45 deg, point (0, R/2, R/2): r_w = -1/2, h = -0.484375, F = s - s/2
    s = math.sqrt(0.5)
    su, sv, sw = scales(0.0, 0.5 * R, 0.5 * R, R, math.radians(45), 1.3)
    assert su == pytest.approx(1 - s / 3)
    assert sv == pytest.approx(1.3 + s - 0.484375 * s)
    assert sw == pytest.approx(1 - (s + s - (s - 0.5 * s)) / 3)
    assert (su, sv, sw) == pytest.approx((0.764298, 1.664602, 0.646447), abs=1e-6)
    # 90 deg, tail point (0, 0, -R/2): r_w = 1/2, F = -1
    su, sv, sw = scales(0.0, 0.0, -0.5 * R, R, math.pi / 2, 1.3)
    assert (su, sv, sw) == pytest.approx((1.0, 1.3 + 1.609375, 1.0 / 3.0))


def test_extra_term_mapping():
    assert extra_term(0.0) == pytest.approx(-1 / 3)
    assert extra_term(math.radians(45)) == pytest.approx(1.3)
    assert extra_term(math.radians(90)) == pytest.approx(1.3)
    assert extra_term(math.radians(22.5)) == pytest.approx(-1 / 3 + (1.3 + 1 / 3) / 2)
    u = 1 / 45
    assert extra_term(math.radians(1)) == pytest.approx(-1 / 3 + (1.3 + 1 / 3) * (3 * u * u - 2 * u ** 3))
    for deg in np.linspace(0, 90, 37):
        assert extra_term(math.radians(deg)) == pytest.approx(extra_term_ref(math.radians(deg)))
    values = [extra_term(math.radians(d)) for d in range(0, 91)]
    assert all(b >= a for a, b in zip(values, values[1:]))


def test_rest_deformation_is_identity():
    rng = np.random.default_rng(1)
    for p in rng.normal(size=(50, 3)) * 0.4:
        out = deform_local(*p, R, 0.0, extra_term(0.0))
        assert out[:3] == pytest.approx(tuple(p), abs=1e-15)
        assert (out[3], out[4], out[5], out[6], out[7]) == pytest.approx((1, 1, 0, 0, 1), abs=1e-15)


@pytest.mark.parametrize("deg", [1, 10, 45, 72, 90])
def test_kernel_matches_numpy_reference(deg):
    rng = np.random.default_rng(deg)
    pts = rng.normal(size=(400, 3)) * 0.5
    slope = math.radians(deg)
    ref = deform_local_ref(pts, R, slope, extra_term(slope))
    got = np.array([deform_local(*p, R, slope, extra_term(slope))[:3] for p in pts])
    np.testing.assert_allclose(got, ref, rtol=1e-13, atol=1e-15)
    params = yu_params(np.array([0.3, -0.2, 1.0]), surface_frame([0.1, -0.3, 1.0], [1.0, 2.0, 0.0]), R, slope)
    np.testing.assert_allclose(map_points(params, pts)[0], map_points_ref(params, pts), rtol=1e-12, atol=1e-14)


@pytest.mark.parametrize("deg", [10, 45, 90])
def test_jacobian_matches_central_differences(deg):
    rng = np.random.default_rng(100 + deg)
    params = yu_params(np.array([0.1, 0.2, 0.3]), surface_frame([0.2, 0.1, 1.0], [1.0, 0.3, 0.0]), R, math.radians(deg))
    pts = rng.uniform(-0.6, 0.6, size=(300, 3)) + params[0:3]
    # keep away from the kinks of Yu's piecewise terms (z = 0, |y| = 0 or R, |z| = R in local axes)
    local = (pts - params[0:3]) @ params[3:12].reshape(3, 3).T * params[15]
    ok = (np.abs(local[:, 2]) > 0.02) & (np.abs(np.abs(local[:, 2]) - R) > 0.02) & (np.abs(local[:, 1]) > 0.02) \
        & (np.abs(np.abs(local[:, 1]) - R) > 0.02)
    pts = pts[ok]
    _, jac = map_points(params, pts)
    e = 1e-6
    num = np.stack([(map_points(params, pts + e * d)[0] - map_points(params, pts - e * d)[0]) / (2 * e)
                    for d in np.eye(3)], axis=2)
    np.testing.assert_allclose(jac, num, atol=1e-7)
    t = yu_apply(params, *pts[0])
    np.testing.assert_allclose(np.array(t[3:]).reshape(3, 3), jac[0], rtol=1e-14)


def test_rotation_equations_hand_values():
    a = math.radians(90)
    np.testing.assert_allclose(rotate_about_up((1, 0, 0), a), (0, 0, -1), atol=1e-15)
    np.testing.assert_allclose(rotate_about_up((0, 0, 1), a), (1, 0, 0), atol=1e-15)
    np.testing.assert_allclose(rotate_about_side((0, 1, 0), a), (0, 0, 1), atol=1e-15)
    b = math.radians(30)
    np.testing.assert_allclose(rotate_about_side((0, 1, 2), b),
                               (0, math.cos(b) - 2 * math.sin(b), math.sin(b) + 2 * math.cos(b)), atol=1e-15)
    np.testing.assert_allclose(rotate_about_up((1, 5, 2), b),
                               (math.sin(b) * 2 + math.cos(b), 5, math.cos(b) * 2 - math.sin(b)), atol=1e-15)


@pytest.mark.parametrize("alpha,beta", [(0.0, 0.0), (0.7, 0.0), (-1.2, 0.3), (2.5, -0.4)])
def test_surface_frame_reproduces_the_thesis_frame(alpha, beta):
    m = thesis_frame(alpha, beta)
    np.testing.assert_allclose(m @ m.T, np.eye(3), atol=1e-14)
    np.testing.assert_allclose(surface_frame(m[1], m[2]), m, atol=1e-12)


def test_slope_from_gravity_and_normal():
    assert slope_angle([0, 0, -9.8], [0, 0, 1]) == pytest.approx(0.0)
    t = math.radians(10)
    assert math.degrees(slope_angle([9.8 * math.sin(t), 0, -9.8 * math.cos(t)], [0, 0, 1])) == pytest.approx(10)
    r = math.radians(20)
    ramp = [-math.sin(r), 0, math.cos(r)]  # rising toward +x
    assert math.degrees(slope_angle([0, 0, -1], ramp)) == pytest.approx(20)
    # tilt toward +x (down the x axis) on that ramp: the ramp's slope and the tilt add up
    assert math.degrees(slope_angle([-math.sin(t), 0, -math.cos(t)], ramp)) == pytest.approx(30)
    assert math.degrees(slope_angle([0, 0, 1], [0, 0, 1])) == pytest.approx(90)  # hanging: clamped


def test_volume_table():
    assert deformed_volume(0.0, RAY_COUNT) == pytest.approx(4 * math.pi / 3, rel=1e-9)
    t = volume_table()
    assert t[0] == 1.0 and np.all(t > 0.5) and np.all(t <= 1.0)


def test_yu_is_registered_in_the_surface_hook():
    from sim.fields import Balls
    from sim.surface import KIND_YU, PointTransform, extract

    params = yu_params(np.array([0.2, 0.0, 0.1]), surface_frame([0, 0, 1], [1, 1, 0]), R, math.radians(30))
    t = PointTransform(KIND_YU, params)
    pts = np.random.default_rng(3).normal(size=(50, 3)) * 0.4
    q, jac = t.apply(pts)
    q2, jac2 = map_points(params, pts)
    np.testing.assert_allclose(q, q2, rtol=1e-14)
    np.testing.assert_allclose(jac, jac2, rtol=1e-14)
    balls = Balls(np.array([[0.2, 0.0, 0.1]]), np.array([1.0]), np.array([1.0]), density="wyvill", threshold=0.5)
    rest = PointTransform(KIND_YU, yu_params(np.array([0.2, 0.0, 0.1]), np.eye(3), R, 0.0))
    a, b = extract(balls, 0.05), extract(balls, 0.05, transform=rest)
    assert b.volume() == pytest.approx(a.volume(), rel=1e-6)
    for deg in (10, 45, 90):
        p = yu_params(np.array([0.2, 0.0, 0.1]), surface_frame([0, 0, 1], [1, 0, 0]), R, math.radians(deg))
        m = extract(balls, 0.04, transform=PointTransform(KIND_YU, p))
        assert m.volume() == pytest.approx(a.volume(), rel=0.01)  # the volume scale keeps it
        assert 0.2 - m.vertices[:, 0].min() > 1.15 * (m.vertices[:, 0].max() - 0.2)  # a tail behind
