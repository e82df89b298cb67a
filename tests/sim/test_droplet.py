"""Moving and static droplets: rest, sink-in every frame, resolution, merging, ramps, falls."""
from __future__ import annotations

import math

import numpy as np
import pytest

from sim.contact import cap_volume, sink_closed_form, sphere_volume
from sim.droplet import CELLS_PER_RADIUS, MovingDroplet, StaticDroplet, make_static_droplets

UP = np.array([0.0, 0.0, 1.0])
G = np.array([0.0, 0.0, -9.80665])


def tilt(deg):
    t = math.radians(deg)
    return 9.80665 * np.array([math.sin(t), 0.0, -math.cos(t)])


@pytest.mark.parametrize("method", ["following", "interpolation"])
def test_a_droplet_at_rest_keeps_its_shape_and_volume(method):
    c = np.array([1.0, 2.0, 0.5])
    d = MovingDroplet(c, 0.5, method=method)
    d.advance(0.01, c, np.zeros(3), UP, math.radians(80), False, gravity=G)
    first = d.state_array()
    m0 = d.mesh()
    for _ in range(300):
        d.advance(0.005, c, np.zeros(3), UP, math.radians(80), False, gravity=G)
    np.testing.assert_array_equal(d.state_array(), first)
    m1 = d.mesh()
    np.testing.assert_array_equal(m1.vertices, m0.vertices)
    assert d.transform() is None  # slope 0: a round cap
    assert m1.volume() == pytest.approx(d.volume, rel=0.01)
    assert d.volume == pytest.approx(sphere_volume(0.5))
    assert m1.vertices[:, 2].min() == pytest.approx(0.0, abs=1e-6)  # sits on the floor (z = 0)


@pytest.mark.parametrize("deg", [60, 90, 120])
def test_the_moving_droplet_sinks_in_by_the_contact_angle_every_frame(deg):
    c = np.array([0.0, 0.0, 0.4])
    d = MovingDroplet(c, 0.4)
    d.advance(0.01, c, np.zeros(3), UP, math.radians(deg), False, gravity=G)
    r, h, zc = sink_closed_form(sphere_volume(0.4), math.radians(deg))
    assert d.cap == pytest.approx((r, zc))
    m = d.mesh()
    assert m.vertices[:, 2].max() == pytest.approx(h, rel=0.01)
    assert m.volume() == pytest.approx(cap_volume(h, r), rel=0.015)
    # the next frame on another surface sinks in by that surface's angle
    d.advance(0.01, c, np.zeros(3), UP, math.radians(150), False, gravity=G)
    r2, _, zc2 = sink_closed_form(sphere_volume(0.4), math.radians(150))
    assert d.cap == pytest.approx((r2, zc2))


def test_thesis_sink_method_for_the_moving_droplet_agrees_with_closed_form():
    c = np.array([0.0, 0.0, 0.4])
    a = MovingDroplet(c, 0.4, sink_method="closed")
    b = MovingDroplet(c, 0.4, sink_method="thesis")
    for deg in (70, 100, 140):
        a.advance(0.01, c, np.zeros(3), UP, math.radians(deg), False, gravity=G)
        b.advance(0.01, c, np.zeros(3), UP, math.radians(deg), False, gravity=G)
        assert b.cap[0] == pytest.approx(a.cap[0], rel=0.02)


@pytest.mark.parametrize("method", ["following", "interpolation"])
@pytest.mark.parametrize("deg", [0, 10, 45])
def test_volume_kept_while_moving_on_a_slope(method, deg):
    d = MovingDroplet(np.array([0.0, 0.0, 0.5]), 0.5, method=method)
    c, v = np.array([0.0, 0.0, 0.5]), np.array([1.0, 0.0, 0.0])
    for _ in range(200):
        c = c + v * 0.005
        d.advance(0.005, c, v, UP, math.radians(90), False, gravity=tilt(deg))
    assert d.slope == pytest.approx(math.radians(deg), abs=1e-4)  # eased over shape_time = 0.08 s
    assert d.mesh().volume() == pytest.approx(d.volume, rel=0.012)


def test_slope_shape_is_longer_behind():
    d = MovingDroplet(np.array([0.0, 0.0, 0.5]), 0.5, method="interpolation")
    c, v = np.array([0.0, 0.0, 0.5]), np.array([1.0, 0.0, 0.0])
    for _ in range(100):
        c = c + v * 0.005
        d.advance(0.005, c, v, UP, math.radians(90), False, gravity=tilt(45))
    m = d.mesh()
    lead = d.balls().centers[0]
    front = m.vertices[:, 0].max() - lead[0]
    back = lead[0] - m.vertices[:, 0].min()
    assert back > 1.5 * front
    assert m.vertices[:, 2].max() < 0.7 * 0.5 * 2 ** (1 / 3)  # flatter than the resting hemisphere


def test_default_resolution_keeps_the_triangle_count_as_the_droplet_grows():
    counts = []
    for r in (0.2, 0.5, 1.3):
        c = np.array([0.0, 0.0, r])
        d = MovingDroplet(c, r)
        d.advance(0.01, c, np.zeros(3), UP, math.radians(90), False, gravity=G)
        assert d.default_cube_size() == pytest.approx(r * 2 ** (1 / 3) / CELLS_PER_RADIUS)
        counts.append(len(d.mesh().triangles))
    assert max(counts) <= 1.05 * min(counts)


def test_following_trail_stays_behind_on_a_ramp():
    d = MovingDroplet(np.array([0.0, 0.0, 0.3]), 0.3, method="following")
    ramp = math.radians(25)
    n_ramp = np.array([-math.sin(ramp), 0.0, math.cos(ramp)])
    c, dt, speed = np.array([0.0, 0.0, 0.3]), 0.005, 1.0
    for _ in range(100):  # along the floor
        c = c + np.array([speed * dt, 0, 0])
        d.advance(dt, c, np.array([speed, 0, 0]), UP, math.radians(90), False, gravity=G)
    v_up = speed * np.array([math.cos(ramp), 0.0, math.sin(ramp)])
    for _ in range(40):  # up the ramp
        c = c + v_up * dt
        d.advance(dt, c, v_up, n_ramp, math.radians(90), False, gravity=G)
    lead, trail = d.balls().centers
    assert trail[2] < lead[2] - 0.05  # part of the droplet is still low
    assert trail[0] < lead[0]


def test_following_stretches_in_a_fall_and_interpolation_rounds():
    out = {}
    for method in ("following", "interpolation"):
        d = MovingDroplet(np.array([0.0, 0.0, 5.0]), 0.5, method=method)
        c, v = np.array([0.0, 0.0, 5.0]), np.array([1.0, 0.0, 0.0])
        for _ in range(80):
            v = v + G * 0.005
            c = c + v * 0.005
            d.advance(0.005, c, v, np.zeros(3), math.pi / 2, True, gravity=G)
        m = d.mesh()
        ext = m.vertices.max(axis=0) - m.vertices.min(axis=0)
        out[method] = ext
        assert m.volume() == pytest.approx(d.volume, rel=0.012)
        assert d.transform() is None or d.slope < 1e-3
    assert out["following"][2] > 1.1 * out["following"][1]  # taller than wide: stretched
    assert out["interpolation"][2] == pytest.approx(out["interpolation"][1], rel=0.02)  # a sphere


def test_interpolation_holds_for_the_opposite_direction():
    d = MovingDroplet(np.array([0.0, 0.0, 0.5]), 0.5, method="interpolation")
    c = np.array([0.0, 0.0, 0.5])
    for _ in range(50):
        d.advance(0.005, c, np.array([0.8, 0, 0]), UP, math.pi / 2, False, gravity=tilt(15))
    assert not d.held and d.slope > 0.2
    d.advance(0.005, c, np.array([-0.8, 0, 0]), UP, math.pi / 2, False, gravity=tilt(-15))
    assert d.held
    slopes = []
    while d.held:
        d.advance(0.005, c, np.array([-0.8, 0, 0]), UP, math.pi / 2, False, gravity=tilt(-15))
        slopes.append(d.slope)
    assert slopes[-1] == 0.0  # round again before it goes
    np.testing.assert_allclose(d.heading, [-1, 0, 0], atol=1e-12)


def test_interpolation_goes_the_new_way_when_the_world_held_it_still():
    """The world stops the droplet while it is held: it must still face the new direction after,
    so that setting off that way does not stop it again."""
    d = MovingDroplet(np.array([0.0, 0.0, 0.5]), 0.5, method="interpolation")
    c = np.array([0.0, 0.0, 0.5])
    for _ in range(50):
        d.advance(0.005, c, np.array([0.8, 0, 0]), UP, math.pi / 2, False, gravity=tilt(15))
    d.advance(0.005, c, np.array([-0.8, 0, 0]), UP, math.pi / 2, False, gravity=tilt(-15))
    assert d.held
    frames = 0
    while d.held:
        d.advance(0.005, c, np.zeros(3), UP, math.pi / 2, False, gravity=tilt(-15))  # stopped by the world
        frames += 1
    assert frames < 100
    np.testing.assert_allclose(d.heading, [-1, 0, 0], atol=1e-12)
    for k in range(40):  # sets off the new way from rest: no second stop
        d.advance(0.005, c, np.array([-0.02 * k, 0, 0]), UP, math.pi / 2, False, gravity=tilt(-15))
        assert not d.held


def test_same_inputs_same_state():
    def run():
        d = MovingDroplet(np.array([0.0, 0.0, 0.5]), 0.5, method="following")
        c, v = np.array([0.0, 0.0, 0.5]), np.zeros(3)
        for i in range(300):
            g = tilt(10 * math.sin(i * 0.02))
            v = v + np.array([g[0], 0, 0]) * 0.004
            c = c + v * 0.004
            d.advance(0.004, c, v, UP, math.radians(85), False, gravity=g)
        return d.state_array().tobytes()
    assert run() == run()


@pytest.mark.parametrize("method", ["following", "interpolation"])
def test_merge_keeps_the_volume_within_one_percent(method):
    angle = math.radians(85)
    c = np.array([0.0, 0.0, 0.5])
    d = MovingDroplet(c, 0.5, method=method)
    d.advance(0.01, c, np.zeros(3), UP, angle, False, gravity=G)
    s = StaticDroplet("s1", [0.8, 0.1, 0.0], 0.35, UP, angle)
    before = d.mesh().volume() + s.mesh().volume()
    d.begin_merge(s)
    assert d.held
    steps, distances = 0, []
    meet = (0.5 ** 3 * c + 0.35 ** 3 * np.array([0.8, 0.1, 0.35])) / (0.5 ** 3 + 0.35 ** 3)
    while not d.merge_step(0.002):
        steps += 1
        distances.append(float(np.linalg.norm(d.balls().centers[0, :2] - meet[:2])))
    assert steps > 10  # step by step
    assert all(b < a for a, b in zip(distances, distances[1:]))
    assert d.volume == pytest.approx(sphere_volume(0.5) + sphere_volume(0.35))
    assert d.radius == pytest.approx((0.5 ** 3 + 0.35 ** 3) ** (1 / 3))
    assert not d.held
    after = d.mesh().volume()
    assert after == pytest.approx(before, rel=0.01)
    assert d.mesh().vertices[:, 2].min() == pytest.approx(0.0, abs=1e-6)
    np.testing.assert_allclose(d.center[:2], meet[:2])


def test_static_droplets_from_the_scene():
    from sim.scene_file import load_scene

    scene = load_scene("thesis")
    statics = make_static_droplets(list(scene.static_droplets), scene)
    assert [s.name for s in statics] == [s.name for s in scene.static_droplets]
    for st, spec in zip(statics, scene.static_droplets):
        solid = scene.solid(spec.surface)
        assert st.contact_angle == solid.contact_angle
        np.testing.assert_allclose(st.surface_normal, solid.top_normal())
        r, h, zc = sink_closed_form(sphere_volume(spec.radius), solid.contact_angle)
        assert (st.cap_radius, st.cap_center_height) == pytest.approx((r, zc))
    m = statics[0].mesh()
    assert m.volume() == pytest.approx(statics[0].volume, rel=0.012)
    # the instanced default mesh and an own extraction at the same cube size agree
    own = statics[0].mesh(statics[0].default_cube_size())
    assert own.volume() == pytest.approx(m.volume(), rel=0.01)


def test_static_droplet_thesis_method_and_bad_input():
    a = StaticDroplet("a", [0, 0, 0], 0.3, UP, math.radians(110), sink_method="closed")
    b = StaticDroplet("b", [0, 0, 0], 0.3, UP, math.radians(110), sink_method="thesis")
    assert b.cap_radius == pytest.approx(a.cap_radius, rel=0.015)
    with pytest.raises(ValueError):
        StaticDroplet("c", [0, 0, 0], -1.0, UP, 1.0)
    with pytest.raises(ValueError):
        MovingDroplet(np.zeros(3), 0.5, method="hop")
    from sim.scene import StaticDropletSpec
    from sim.scene_file import load_scene

    scene = load_scene("thesis")
    with pytest.raises(ValueError, match="unknown solid"):
        make_static_droplets([StaticDropletSpec("x", np.zeros(3), 0.2, "nowhere")], scene)


def test_tilted_static_droplet_rests_on_its_plane():
    n = np.array([0.0, -math.sin(0.4), math.cos(0.4)])
    s = StaticDroplet("t", [1.0, 1.0, 1.0], 0.3, n, math.radians(95))
    m = s.mesh()
    heights = (m.vertices.astype(np.float64) - [1.0, 1.0, 1.0]) @ n
    assert heights.min() == pytest.approx(0.0, abs=1e-5)
    assert m.volume() == pytest.approx(s.volume, rel=0.012)


def test_bad_input_leaves_the_state_alone():
    d = MovingDroplet(np.array([0.0, 0.0, 0.5]), 0.5)
    d.advance(0.01, np.array([0.0, 0.0, 0.5]), np.zeros(3), UP, 1.5, False, gravity=G)
    before = d.state_array()
    with pytest.raises(ValueError, match="non-finite"):
        d.advance(0.01, np.array([np.nan, 0.0, 0.5]), np.zeros(3), UP, 1.5, False, gravity=G)
    with pytest.raises(ValueError):
        d.advance(-0.01, np.array([0.0, 0.0, 0.5]), np.zeros(3), UP, 1.5, False, gravity=G)
    np.testing.assert_array_equal(d.state_array(), before)


def test_following_table_at_slope_zero_matches_slice_integration():
    from sim.droplet.tables import BALL_Q, FOLLOW_U_STEP, following_table, two_ball_volume
    from sim.fields.density import WYVILL

    table = following_table("wyvill", 0.5)
    v0 = two_ball_volume(WYVILL, BALL_Q, 0.5, 0.0, 2000)
    assert v0 == pytest.approx(4 / 3 * math.pi * 0.125, rel=1e-4)
    for j in (2, 6, 10):
        s = table[0, j]
        delta = j * FOLLOW_U_STEP / s
        assert two_ball_volume(WYVILL, BALL_Q, 0.5, delta, 2000) * s ** 3 == pytest.approx(v0, rel=0.005)


def test_on_a_ramp_the_droplet_lies_on_the_ramp_and_faces_its_way():
    ramp = math.radians(20)
    n = np.array([0.0, -math.sin(ramp), math.cos(ramp)])  # rising toward +y
    down = np.array([0.0, -math.cos(ramp), -math.sin(ramp)])  # down the ramp
    d = MovingDroplet(np.array([0.0, 0.0, 0.4]), 0.4, method="interpolation")
    plane_point = np.array([0.0, 3.0, 1.0])
    c = plane_point + 0.4 * n
    for _ in range(100):
        v = 0.8 * down
        c = c + v * 0.005
        d.advance(0.005, c, v, n, math.radians(90), False, gravity=G)
    assert d.slope == pytest.approx(ramp, abs=1e-3)  # eased in over 0.5 s
    np.testing.assert_allclose(d.heading, down, atol=1e-9)
    m = d.mesh()
    base = c - 0.4 * n
    heights = (m.vertices.astype(np.float64) - base) @ n
    assert heights.min() == pytest.approx(0.0, abs=1e-5)  # flat on the ramp, not on the level floor
    along = (m.vertices.astype(np.float64) - base) @ down
    assert -along.min() > 1.2 * along.max()  # the tail trails up the ramp
    assert m.volume() == pytest.approx(d.volume, rel=0.012)


@pytest.mark.parametrize("method", ["following", "interpolation"])
def test_frame_kernel_matches_the_numpy_reference(method):
    from sim.droplet import kernel as K
    from sim.droplet.reference import advance_ref
    from sim.droplet.tables import FOLLOW_U_STEP
    from sim.shape.deform import TABLE_STEP

    d = MovingDroplet(np.array([0.0, 0.0, 0.5]), 0.5, method=method)
    ref = d.state_array()[:K.N_STATE_DROPLET]  # (interpolation appends its lag to the hashed state)
    rng = np.random.default_rng(11 if method == "following" else 12)
    c = np.array([0.0, 0.0, 0.5])
    normals = [UP, np.array([0.0, -math.sin(0.3), math.cos(0.3)]), np.array([0.2, 0.1, 1.0])]
    held, stretched = 0, 0.0
    for i in range(400):
        dt = float(rng.uniform(0.001, 0.02))
        ang = 0.02 * i + (math.pi if 150 <= i < 160 else 0.0)  # a reversal for the opposite rule
        v = float(rng.uniform(0.0, 1.5)) * np.array([math.cos(ang), math.sin(ang), 0.0])
        n = normals[(i // 60) % 3]
        airborne = 200 <= i < 230
        g = tilt(float(rng.uniform(-30, 30)))
        angle = math.radians(float(rng.uniform(60, 150)))
        c = c + v * dt
        d.advance(dt, c, v, n, angle, airborne, gravity=g)
        ref = advance_ref(ref, d._cfg, d._yu_table, TABLE_STEP, d._sep_table, FOLLOW_U_STEP, dt, c, v, n, g, angle,
                          airborne)
        got = d.state_array()[:len(ref)]
        if method == "interpolation":  # the drawn droplet's lag (issue 16) moves the balls, not the rest
            keep = np.ones(len(ref), dtype=bool)
            keep[K.S_LEAD:K.S_LEAD + 6] = False  # lead and trail
            keep[K.S_YU:K.S_YU + 3] = False  # Yu's origin
            got, ref_cmp = got[keep], ref[keep]
            np.testing.assert_allclose(d.state_array()[K.S_LEAD:K.S_LEAD + 3] - d.lag, ref[K.S_LEAD:K.S_LEAD + 3],
                                       rtol=1e-9, atol=1e-9)
        else:
            ref_cmp = ref
        np.testing.assert_allclose(got, ref_cmp, rtol=1e-9, atol=1e-12)
        held += d.held
        stretched = max(stretched, float(np.linalg.norm(ref[K.S_OFFSET:K.S_OFFSET + 3])))
    if method == "interpolation":
        assert held > 0  # the opposite rule was exercised
    else:
        assert stretched > 0.1  # the spring and the volume table were exercised


def test_following_volume_kernel_against_a_numpy_grid_count():
    from sim.droplet.tables import BALL_Q, following_volume
    from sim.shape.deform import volume_scale
    from sim.shape.yu import deform_local_ref
    from sim.surface.yu_transform import extra_term

    rho, delta, slope = 0.5, 0.3, math.radians(45)
    e, c = extra_term(slope), volume_scale(slope)
    mu, w = np.polynomial.legendre.leggauss(32)
    got = following_volume(3, 0.5, delta, rho, slope, e, c, mu, w, 12)
    h = 0.02
    axis_side = np.arange(-1.2, 1.2, h) + h / 2
    axis_up = np.arange(-0.6, 0.6, h) + h / 2
    axis_fwd = np.arange(-3.2, 1.2, h) + h / 2
    inside = 0
    for x in axis_side:  # slices keep the memory small
        yy, zz = np.meshgrid(axis_up, axis_fwd, indexing="ij")
        pts = np.stack([np.full(yy.size, x), yy.ravel(), zz.ravel()], axis=1)
        d = deform_local_ref(c * pts, rho, slope, e)
        s1 = (d ** 2).sum(axis=1)
        s2 = d[:, 0] ** 2 + d[:, 1] ** 2 + (d[:, 2] + delta) ** 2

        def wyvill(s):
            return np.where(s < 1.0, 1 + s * (-22 / 9 + s * (17 / 9 - s * 4 / 9)), 0.0)

        inside += int((BALL_Q * wyvill(s1) + BALL_Q * wyvill(s2) >= 0.5).sum())
    assert got == pytest.approx(inside * h ** 3, rel=0.015)


def test_merging_with_names_the_static_inside_the_droplet():
    c = np.array([0.0, 0.0, 0.5])
    d = MovingDroplet(c, 0.5)
    d.advance(0.01, c, np.zeros(3), UP, math.radians(90), False, gravity=G)
    s = StaticDroplet("s7", [0.7, 0.0, 0.0], 0.3, UP, math.radians(90))
    assert d.merging_with is None and len(d.balls()) == 2
    d.begin_merge(s)
    assert d.merging_with == "s7" and len(d.balls()) == 3
    while not d.merge_step(0.01):
        pass
    assert d.merging_with is None and len(d.balls()) == 2
