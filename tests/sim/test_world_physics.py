"""The droplet's physics in the thesis level (sim.physics.Body): falls, slide, borders, friction."""
from __future__ import annotations

import math

import numpy as np
import pytest

from sim.physics import DRAG, Body
from sim.physics_kernel import run_substeps
from sim.scene_file import load_scene

G0 = 9.80665


def gravity(pitch_deg: float = 0.0, roll_deg: float = 0.0) -> np.ndarray:
    """Effective gravity in the level (m/s^2) for a board at this pitch and roll."""
    p, r = math.radians(pitch_deg), math.radians(roll_deg)
    return G0 * np.array([math.sin(p), -math.sin(r) * math.cos(p), -math.cos(r) * math.cos(p)])


@pytest.fixture(scope="module")
def scene():
    return load_scene("thesis")


def kinds(body):
    return [(e.kind, e.subject) for e in body.events]


def record(body, g, steps):
    """Run `steps` single substeps, returning (t s, centre, support) per substep."""
    out = []
    for i in range(steps):
        body.run(g, 1, i * body.substep_us)
        out.append(((i + 1) * body.dt, body.center, body.support))
    return out


def test_start_rests_on_top_floor(scene):
    body = Body(scene)
    assert body.names[body.support] == "floor_4"
    assert body.center[2] == pytest.approx(3.0 + scene.droplet_radius)
    body.run(gravity(), 2000, 0)
    assert np.all(body.velocity == 0.0)  # a level board: it stays put
    assert body.center[2] == pytest.approx(3.0 + scene.droplet_radius, abs=1e-9)
    assert body.events == []


def test_fall_off_an_edge_is_ballistic(scene):
    body = Body(scene)
    r = body.radius
    body.place([11.0, 11.0, 3.0 + r], [0.0, 2.0, 0.0])
    rows = record(body, gravity(), 3000)
    air = [i for i, row in enumerate(rows) if row[2] < 0]
    assert air, "never left the floor"
    first, last = air[0], air[-1]
    assert air == list(range(first, last + 1))  # one flight, no contact in between
    # left over the edge: the last contact was with the edge line of floor_4 (y = 12, z = 3)
    edge = rows[first - 1][1]
    assert np.hypot(edge[1] - 12.0, edge[2] - 3.0) == pytest.approx(r, abs=1e-6)
    # the flight from its first free substep: constant gravity, exact parabola
    t0, c0, _ = rows[first]
    v0 = (rows[first + 1][1] - c0) / body.dt - 0.5 * np.array([0.0, 0.0, -G0]) * body.dt
    for t, c, _ in rows[first:last + 1]:
        tau = t - t0
        expect_z = c0[2] + v0[2] * tau - 0.5 * G0 * tau * tau
        assert c[2] == pytest.approx(expect_z, abs=1e-9)
        assert c[1] == pytest.approx(c0[1] + v0[1] * tau, abs=1e-9)
        assert c[0] == pytest.approx(11.0, abs=1e-12)
    # lands on floor_3 when the parabola reaches one radius above its top (within a substep)
    a, b, c = -0.5 * G0, v0[2], c0[2] - (2.0 + r)
    t_land = t0 + (-b - math.sqrt(b * b - 4 * a * c)) / (2 * a)
    t_contact = rows[last + 1][0]
    assert abs(t_contact - t_land) <= body.dt
    assert kinds(body)[:3] == [("airborne", "floor_4"), ("landed", "floor_3"), ("reached_floor", "floor_3")]
    assert rows[-1][1][2] == pytest.approx(2.0 + r, abs=1e-9)


def test_fast_droplet_leaves_the_edge_at_once_slow_one_rolls_over_it(scene):
    fast = Body(scene)
    fast.place([11.0, 11.9, 3.5], [0.0, 4.0, 0.0])  # v^2/r = 32 m/s^2 > g: separates at the edge
    rows = record(fast, gravity(), 200)
    first = next(i for i, row in enumerate(rows) if row[2] < 0)
    assert rows[first - 1][1][1] == pytest.approx(12.0, abs=4.0 * fast.dt + 1e-9)
    slow = Body(scene)
    slow.place([11.0, 11.95, 3.5], [0.0, 0.3, 0.0])  # v^2/r = 0.18 m/s^2: pivots about the edge first
    rows = record(slow, gravity(), 2000)
    first = next(i for i, row in enumerate(rows) if row[2] < 0)
    y_leave = rows[first - 1][1][1]
    assert y_leave > 12.0 + 0.3 * slow.radius  # rolled well over the edge line before falling


def test_slide_takes_the_droplet_one_floor_down(scene):
    body = Body(scene)
    r = body.radius
    body.place([5.5, 23.6, 2.0 + r], [0.0, 1.0, 0.0])
    body.run(gravity(), 6000, 0)  # level board: the slide's own slope does it
    ks = kinds(body)
    assert ("on_slide", "slide") in ks
    i = ks.index(("on_slide", "slide"))
    assert ("reached_floor", "floor_2") in ks[i:]
    assert body.names[body.support] == "floor_2"
    assert body.center[2] == pytest.approx(1.0 + r, abs=1e-9)
    assert body.center[1] > 26.7  # past the slide's foot
    assert ks[-1] == ("stopped", "floor_2")


def test_stops_at_the_border(scene):
    body = Body(scene)
    r = body.radius
    body.place([16.0, 2.5, 3.0 + r], [0.0, 0.0, 0.0])
    body.run(gravity(pitch_deg=12.0), 5000, 0)  # tilt toward +x, held against the wall
    assert kinds(body) == [("hit", "border_right"), ("stopped", "border_right")]
    assert body.center[0] == pytest.approx(20.0 - r, abs=1e-9)
    assert np.linalg.norm(body.velocity) < 1e-9
    # the wall takes the normal velocity at once (a droplet does not bounce): it stops on impact
    assert body.events[0].t_us == body.events[1].t_us
    assert 2.0 < body.events[0].t_us * 1e-6 < 4.0


def test_terminal_speed_grows_with_tilt_and_matches_the_friction_model(scene):
    speeds = []
    for tilt in (5.0, 10.0, 15.0):
        body = Body(scene)
        body.place([1.0, 6.5, 3.5], [0.0, 0.0, 0.0])
        body.run(gravity(pitch_deg=tilt), 4000, 0)  # 4 s of rolling toward +x on floor_4
        a = math.radians(tilt)
        mu = scene.solid("floor_4").friction
        terminal = G0 * (math.sin(a) - mu * math.cos(a)) / DRAG
        v = np.linalg.norm(body.velocity)
        # the kernel's recursion, by hand: v <- (v + g_t dt)(1 - DRAG dt) - mu g_n dt
        ref, dt = 0.0, body.dt
        for _ in range(4000):
            ref = max(0.0, (ref + G0 * math.sin(a) * dt) * (1.0 - DRAG * dt) - mu * G0 * math.cos(a) * dt)
        assert v == pytest.approx(ref, rel=1e-9)
        # and the continuous model v(t) = terminal (1 - exp(-DRAG t)) within half a percent
        assert v == pytest.approx(terminal * (1.0 - math.exp(-DRAG * 4.0)), rel=5e-3)
        speeds.append(v)
    assert speeds[0] < speeds[1] < speeds[2]


def test_below_the_rolling_threshold_it_does_not_start(scene):
    mu = scene.solid("floor_4").friction
    tilt = math.degrees(math.atan(mu)) * 0.9
    body = Body(scene)
    start = body.center
    body.run(gravity(pitch_deg=tilt), 3000, 0)
    assert np.array_equal(body.center[:2], start[:2])
    body.run(gravity(pitch_deg=math.degrees(math.atan(mu)) * 1.2), 3000, 0)
    assert body.center[0] > start[0] + 0.01


def test_level_board_lets_a_rolling_droplet_stop(scene):
    body = Body(scene)
    body.place([5.0, 7.0, 3.5], [1.0, 0.0, 0.0])
    body.run(gravity(), 5000, 0)
    assert kinds(body) == [("stopped", "floor_4")]
    assert np.linalg.norm(body.velocity) == 0.0


def test_climbs_the_ramp_and_flies_off_its_end(scene):
    body = Body(scene)
    r = body.radius
    body.place([14.0, 6.0, 3.0 + r], [0.0, 0.0, 0.0])
    top = 0.0
    for i in range(6000):
        body.run(gravity(roll_deg=-25.0), 1, i * 1000)  # roll < 0 tilts the board toward +y
        top = max(top, body.center[2])
    ks = kinds(body)
    assert ks[:2] == [("on_ramp", "ramp_air"), ("airborne", "ramp_air")]
    assert ("landed", "floor_3") in ks
    ramp = scene.solid("ramp_air")
    end_top = (ramp.center + ramp.rotation @ (ramp.half_extents * [1, 0, 1]))[2]
    assert top > end_top + 0.9 * r  # it really went up the ramp


def test_kernel_matches_its_python_reference(scene):
    """The compiled substep kernel against the same code run by the Python interpreter."""
    body = Body(scene)
    args = lambda state, out: (state, gravity(pitch_deg=8.0, roll_deg=-14.0), body.dt, 3000, body.centers,  # noqa: E731
                               body.half, body.rot, body.bound, body.friction, body.drag, body.static_centers,
                               body.static_radii, body.static_active.copy(), *out)
    outs = [[np.empty(3000, np.int64), np.empty(3000, np.int64), np.empty(3000)] for _ in range(2)]
    s1, s2 = body.state.copy(), body.state.copy()
    r1 = run_substeps(*args(s1, outs[0]))
    r2 = run_substeps.py_func(*args(s2, outs[1]))
    assert r1 == r2
    np.testing.assert_allclose(s1, s2, rtol=0, atol=1e-9)
    np.testing.assert_array_equal(outs[0][0], outs[1][0])


def test_climbs_the_link_ramp_from_floor_3_up_to_floor_4(scene):
    body = Body(scene)
    r = body.radius
    body.place([17.0, 19.0, 2.0 + r], [0.0, 0.0, 0.0])
    body.run(gravity(roll_deg=20.0), 8000, 0)  # roll > 0 tilts the board toward -y
    assert kinds(body)[:2] == [("on_ramp", "ramp_link"), ("reached_floor", "floor_4")]
    assert body.center[2] == pytest.approx(3.0 + r, abs=1e-9)
    assert body.center[1] < 12.0
