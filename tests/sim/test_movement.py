"""Following (spring with a maximum distance) and Interpolation (steps of alpha, opposite rule)."""
from __future__ import annotations

import math

import numpy as np
import pytest

from sim.movement import (
    I_CLOCK,
    I_FORM,
    I_HELD,
    N_STATE,
    following_step,
    following_step_ref,
    interpolation_step,
    interpolation_step_ref,
)

OMEGA = 12.0


def run_following(v, dt, steps, max_d=10.0, e=None, vt=None):
    e = np.zeros(3) if e is None else np.array(e, dtype=np.float64)
    vt = np.zeros(3) if vt is None else np.array(vt, dtype=np.float64)
    for _ in range(steps):
        following_step(e, vt, np.asarray(v, dtype=np.float64), dt, OMEGA, max_d)
    return e, vt


def test_following_kernel_matches_reference():
    rng = np.random.default_rng(5)
    for _ in range(200):
        e, vt, v = rng.normal(size=3) * 0.3, rng.normal(size=3), rng.normal(size=3)
        dt, d_max = float(rng.uniform(1e-4, 0.05)), float(rng.uniform(0.1, 0.5))
        e1, vt1 = e.copy(), vt.copy()
        following_step(e1, vt1, v, dt, OMEGA, d_max)
        e2, vt2 = following_step_ref(e, vt, v, dt, OMEGA, d_max)
        np.testing.assert_allclose(e1, e2, rtol=1e-12, atol=1e-14)
        np.testing.assert_allclose(vt1, vt2, rtol=1e-12, atol=1e-14)


def test_trail_settles_two_v_over_omega_behind():
    for speed in (0.1, 0.5, 1.0):
        e, vt = run_following([speed, 0, 0], 0.005, 2000)
        np.testing.assert_allclose(e, [-2 * speed / OMEGA, 0, 0], atol=1e-9)
        np.testing.assert_allclose(vt, [speed, 0, 0], atol=1e-9)
    # faster -> farther behind
    assert run_following([1.0, 0, 0], 0.005, 2000)[0][0] < run_following([0.3, 0, 0], 0.005, 2000)[0][0]


def test_exact_integration_does_not_depend_on_the_step():
    a = run_following([0.4, -0.2, 0.0], 0.001, 1000, e=[0.05, 0, 0], vt=[0, 0.3, 0])
    b = run_following([0.4, -0.2, 0.0], 0.01, 100, e=[0.05, 0, 0], vt=[0, 0.3, 0])
    c = run_following([0.4, -0.2, 0.0], 1.0, 1, e=[0.05, 0, 0], vt=[0, 0.3, 0])
    np.testing.assert_allclose(a[0], b[0], atol=1e-12)
    np.testing.assert_allclose(a[0], c[0], atol=1e-12)


def test_maximum_distance_and_catching_up_faster():
    d_max = 0.1
    e, vt = run_following([3.0, 0, 0], 0.005, 400, max_d=d_max)  # free lag would be 0.5
    assert np.linalg.norm(e) == pytest.approx(d_max)
    assert vt[0] == pytest.approx(3.0)  # at the maximum the trail moves as fast as the lead
    # approaching the maximum the trail's speed jumps up to the lead's
    e = np.zeros(3)
    vt = np.zeros(3)
    speeds = []
    for _ in range(60):
        following_step(e, vt, np.array([3.0, 0, 0]), 0.005, OMEGA, d_max)
        speeds.append(vt[0])
    free_e, free_vt = run_following([3.0, 0, 0], 0.005, 60)
    assert vt[0] > free_vt[0]
    assert all(s2 >= s1 - 1e-12 for s1, s2 in zip(speeds, speeds[1:]))


def test_at_rest_the_trail_comes_back_without_overshoot():
    e, vt = np.array([-0.1, 0.05, 0.0]), np.zeros(3)
    xs = []
    for _ in range(400):
        following_step(e, vt, np.zeros(3), 0.005, OMEGA, 1.0)
        xs.append(e[0])
    assert abs(e[0]) < 1e-6 and abs(e[1]) < 1e-6
    assert max(xs) <= 0.0  # critically damped


def interp_state(heading=(1.0, 0.0, 0.0), form=1.0):
    s = np.zeros(N_STATE)
    s[0:3] = heading
    s[I_FORM] = form
    return s


ALPHA, STEP, OPP, REFORM = math.radians(10), 1 / 60, math.radians(30), 0.15


def direction(deg):
    return np.array([math.cos(math.radians(deg)), math.sin(math.radians(deg)), 0.0])


def test_interpolation_turns_in_steps_of_alpha():
    s = interp_state()
    want = direction(90)
    headings = []
    for _ in range(12):
        interpolation_step(s, want, True, STEP, ALPHA, STEP, OPP, REFORM)
        headings.append(math.degrees(math.atan2(s[1], s[0])))
    assert headings[:9] == pytest.approx([10, 20, 30, 40, 50, 60, 70, 80, 90], abs=1e-9)
    assert headings[9:] == pytest.approx([90, 90, 90])
    assert s[I_HELD] == 0.0
    # steps follow device time, not calls: 4 calls of a quarter interval make one step
    s = interp_state()
    for _ in range(4):
        interpolation_step(s, want, True, STEP / 4, ALPHA, STEP, OPP, REFORM)
    assert math.degrees(math.atan2(s[1], s[0])) == pytest.approx(10, abs=1e-6)


def test_a_wide_turn_outside_the_opposite_range_is_interpolated():
    s = interp_state()
    want = direction(140)  # 140 < 180 - 30: outside the grey range
    for _ in range(14):
        interpolation_step(s, want, True, STEP, ALPHA, STEP, OPP, REFORM)
        assert s[I_HELD] == 0.0
    np.testing.assert_allclose(s[0:3], want, atol=1e-12)


@pytest.mark.parametrize("deg", [180, 160, 200, 151])
def test_opposite_direction_stops_reforms_then_goes(deg):
    s = interp_state()
    want = direction(deg)
    interpolation_step(s, want, True, 0.01, ALPHA, STEP, OPP, REFORM)
    assert s[I_HELD] == 1.0
    np.testing.assert_allclose(s[0:3], [1, 0, 0])  # no turning while held
    forms = [s[I_FORM]]
    while s[I_HELD] == 1.0:
        interpolation_step(s, want, True, 0.01, ALPHA, STEP, OPP, REFORM)
        forms.append(s[I_FORM])
        if s[I_HELD] == 1.0:
            np.testing.assert_allclose(s[0:3], [1, 0, 0])
    assert all(b < a for a, b in zip(forms, forms[1:]))
    assert forms[-1] == 0.0 and len(forms) == pytest.approx(REFORM / 0.01 + 1, abs=1)
    np.testing.assert_allclose(s[0:3], want, atol=1e-12)  # faces the new direction at once
    interpolation_step(s, want, True, 0.03, ALPHA, STEP, OPP, REFORM)
    assert s[I_FORM] == pytest.approx(0.2) and s[I_HELD] == 0.0  # and the shape grows back


def test_after_a_stop_without_speed_it_faces_the_direction_that_stopped_it():
    s = interp_state()
    want = direction(175)
    interpolation_step(s, want, True, 0.01, ALPHA, STEP, OPP, REFORM)
    assert s[I_HELD] == 1.0
    while s[I_HELD] == 1.0:
        interpolation_step(s, np.array([1.0, 0.0, 0.0]), False, 0.01, ALPHA, STEP, OPP, REFORM)  # held still
    np.testing.assert_allclose(s[0:3], want, atol=1e-12)


def test_interpolation_kernel_matches_reference():
    rng = np.random.default_rng(9)
    s1 = interp_state()
    s2 = s1.copy()
    for _ in range(500):
        ang = rng.uniform(0, 2 * math.pi)
        want = np.array([math.cos(ang), math.sin(ang), 0.0])
        moving = bool(rng.uniform() < 0.8)
        dt = float(rng.uniform(0.001, 0.03))
        interpolation_step(s1, want, moving, dt, ALPHA, STEP, OPP, REFORM)
        s2 = interpolation_step_ref(s2, want, moving, dt, ALPHA, STEP, OPP, REFORM)
        np.testing.assert_allclose(s1, s2, atol=1e-12)
    assert s1[I_CLOCK] < STEP
