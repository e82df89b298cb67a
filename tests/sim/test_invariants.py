"""Issue 16: water behaves like water at every step (sim.invariants).

The routes a-d of the thesis level, both movement methods, their bundled traces stepped sample by
sample with the world's substep probe on (the body's penetration and the level's water at every
substep): routes a and c with every rendered frame's state measured where something happens
(30 frames/s of device time for half a second after any event and while merging) and 2 frames/s
elsewhere; all four routes at the full 30 frames/s everywhere, and most stress cases, are in the
`slow` set (-m slow).
Then stress scenes of our own: falls onto floors and
slides at contact angles 20-160 deg on a tilted board, a ramp's foot, a floor's edge, merges at
speed, at rest, on a slope and in a chain, measured at every frame.
"""
from __future__ import annotations

import math
import textwrap

import numpy as np
import pytest

from sim.invariants import TARGETS, Monitor, body_depth, depth_in_solids, measure, total_water
from sim.scene_file import load_scene
from sim.world import World

FPS = 30.0
SPARSE_FPS = 2.0
DENSE_AFTER_EVENT_US = 500_000
METHODS = ("following", "interpolation")


def gravity_board(pitch_deg: float = 0.0, roll_deg: float = 0.0) -> np.ndarray:
    """Gravity in the board's frame (unit) for a board at this pitch (tips toward +x) and roll (+y)."""
    p, r = math.radians(pitch_deg), math.radians(roll_deg)
    return np.array([math.sin(p), -math.sin(r) * math.cos(p), -math.cos(r) * math.cos(p)])


def run_samples(world, samples, monitor, dense=False):
    """Step (t_us, gravity) samples one at a time; measure frames every 1/FPS s of device time
    (dense) or where something happens (see the module docstring)."""
    world.probe = monitor.substep
    period, sparse = int(1e6 / FPS), int(1e6 / SPARSE_FPS)
    next_us = None
    last_event_us = -10**12
    seen = 0
    for t_us, g in samples:
        if next_us is None:
            next_us = t_us
        while t_us > next_us:
            busy = world.merging or next_us - last_event_us < DENSE_AFTER_EVENT_US
            if dense or busy or (next_us // period) % (sparse // period) == 0:
                monitor.frame(world)
            next_us += period
        world.step_one(t_us, g)
        if len(world.events) > seen:
            last_event_us = world.events[-1].t_us
            seen = len(world.events)
    monitor.frame(world)
    return monitor


def assert_targets(monitor, what):
    bad = monitor.failures()
    assert not bad, f"{what}:\n" + "\n".join(monitor.lines())


# --- the thesis routes ------------------------------------------------------------------------
def route_samples(route):
    from rig.routes.replay import trace_path, trace_samples

    return [(s.t_us, np.asarray(s.gravity, dtype=np.float64)) for s in trace_samples(trace_path(route))]


@pytest.fixture(scope="module")
def traces():
    return {r: route_samples(r) for r in "abcd"}


# the quick set: routes a (a fall, a landing, a ramp's foot, a merge) and c, both methods,
# measured where something happens; b and d (the slide and twenty merges) only in the slow set's
# every-frame runs below, which measure every frame these would and the rest
@pytest.mark.slow
@pytest.mark.parametrize("method", METHODS)
@pytest.mark.parametrize("route", "ac")
def test_routes_hold_the_invariants(traces, route, method):
    from rig.routes.catalog import ROUTES

    world = World.from_scene(ROUTES[route].scene, method=method)
    mon = run_samples(world, traces[route], Monitor())
    assert mon.substeps > 10_000 and mon.frames > 30  # frames measured: 2/s, 30/s near events
    assert_targets(mon, f"route {route}, {method}")


@pytest.mark.slow
@pytest.mark.parametrize("method", METHODS)
@pytest.mark.parametrize("route", "abcd")
def test_routes_hold_the_invariants_every_frame(traces, route, method):
    from rig.routes.catalog import ROUTES

    world = World.from_scene(ROUTES[route].scene, method=method)
    assert_targets(run_samples(world, traces[route], Monitor(), dense=True), f"route {route}, {method}")


def test_a_monitor_measures_a_static_mesh_once_and_as_measure_does(traces, monkeypatch):
    """Monitor keeps the latest frame's mesh measures (sim.invariants.MeshMemo): a static
    droplet's mesh, the same object every frame, is measured in its first frame only, the moving
    droplet's every frame; the frames' measures equal measure()'s without a memo."""
    import sim.invariants as invariants
    from rig.routes.catalog import ROUTES

    measured = []
    depth = invariants.depth_in_solids
    monkeypatch.setattr(invariants, "depth_in_solids", lambda scene, p: (measured.append(len(p)), depth(scene, p))[1])
    world = World.from_scene(ROUTES["a"].scene, method="following")
    assert world.statics
    mon = Monitor()
    per_frame = []
    for start in (0, 50, 100):
        for t_us, g in traces["a"][start:start + 50]:
            world.step_one(t_us, g)
        measured.clear()
        got = mon.frame(world)
        per_frame.append(len(measured))
        assert got == measure(world, mon.water0)
    assert per_frame == [1 + len(world.statics), 1, 1]


# --- stress scenes ----------------------------------------------------------------------------
def scene_file(tmp_path, body: str):
    path = tmp_path / "scene.yaml"
    path.write_text(textwrap.dedent(body))
    return load_scene(path)


def hold(pitch=0.0, roll=0.0, seconds=2.0, rate_hz=200, t0_us=0):
    g = gravity_board(pitch, roll)
    n = int(seconds * rate_hz)
    return [(t0_us + int(i * 1e6 / rate_hz), g) for i in range(n + 1)]


FLOOR = """\
name: stress
droplet: {{on: floor, at: [5, 5], radius: 0.5}}
solids:
  - {{name: floor, kind: floor, min: [0, 0, -1], max: [20, 20, 0], contact_angle_deg: {angle}}}
  - {{name: low, kind: floor, min: [0, 20, -3], max: [20, 30, -2], contact_angle_deg: {angle}}}
{extra}
"""


FALL_CASES = [("following", 20), ("following", 160), ("interpolation", 90),
              *(pytest.param(m, a, marks=pytest.mark.slow) for m, a in
                [("following", 45), ("following", 90), ("following", 135), ("interpolation", 20),
                 ("interpolation", 45), ("interpolation", 135), ("interpolation", 160)])]


@pytest.mark.slow
@pytest.mark.parametrize("method, angle", FALL_CASES)
def test_fall_onto_a_tilted_floor_and_slide(tmp_path, method, angle):
    """Thrown from 1.5 m up onto a floor tilted 6 deg, then sliding down it (contact angle).
    Frames every 1/30 s for the 0.6 s after the landing, 4 per second elsewhere (a flat cap at
    20 deg has ~10x the cells of a sphere at the default cube size)."""
    scene = scene_file(tmp_path, FLOOR.format(angle=angle, extra=""))
    world = World(scene, method=method)
    world.body.place([5.0, 5.0, 2.0], [1.0, 0.5, 0.0])
    mon = run_samples(world, hold(pitch=6.0, roll=3.0, seconds=1.4), Monitor())
    assert any(e.kind == "landed" for e in world.events)
    assert_targets(mon, f"fall, {angle} deg, {method}")


@pytest.mark.slow
@pytest.mark.parametrize("method", ["following", pytest.param("interpolation", marks=pytest.mark.slow)])
def test_over_a_floor_edge_onto_the_floor_below(tmp_path, method):
    scene = scene_file(tmp_path, FLOOR.format(angle=80, extra=""))
    world = World(scene, method=method)
    world.body.place([5.0, 19.2, 0.5], [0.0, 1.5, 0.0])
    mon = run_samples(world, hold(roll=-5.0, seconds=1.5), Monitor(), dense=True)
    assert world.body.names[world.body.support] == "low"
    assert_targets(mon, f"floor edge, {method}")


RAMP = """\
  - {name: ramp, kind: ramp, start: [5, 8, 0], heading_deg: 90, slope_deg: 20, length: 5, width: 3,
     thickness: 0.2, contact_angle_deg: 60, friction: 0.04}
"""


@pytest.mark.slow
@pytest.mark.parametrize("method", ["following", pytest.param("interpolation", marks=pytest.mark.slow)])
def test_down_a_ramp_onto_the_floor_at_its_foot(tmp_path, method):
    """Issue 16: the cap cut at the ramp's plane sank into the floor behind the ramp's foot."""
    scene = scene_file(tmp_path, FLOOR.format(angle=70, extra=RAMP))
    world = World(scene, method=method)
    top = np.array([5.0, 8.0 + 3.0 * math.cos(math.radians(20)), 3.0 * math.sin(math.radians(20))])
    n = np.array([0.0, -math.sin(math.radians(20)), math.cos(math.radians(20))])
    world.body.place(top + n * (0.5 + 1e-6), [0.0, 0.0, 0.0])
    mon = run_samples(world, hold(roll=3.0, seconds=2.5), Monitor(), dense=True)
    assert world.body.names[world.body.support] == "floor" and world.body.center[1] < 8.0
    assert_targets(mon, f"ramp foot, {method}")


def merge_scene(tmp_path, statics: str, angle=80, extra=""):
    return scene_file(tmp_path, FLOOR.format(angle=angle, extra=extra) + "static_droplets:\n" + statics)


@pytest.mark.slow
@pytest.mark.parametrize("method, merge", [("following", "momentum"), ("interpolation", "momentum"),
                                           ("following", "thesis"),
                                           pytest.param("interpolation", "thesis", marks=pytest.mark.slow)])
def test_merge_at_speed(tmp_path, method, merge):
    scene = merge_scene(tmp_path, "  - {name: s1, on: floor, at: [8, 5], radius: 0.4}\n")
    world = World(scene, method=method, merge=merge)
    world.body.place(world.body.center, [2.0, 0.0, 0.0])
    mon = run_samples(world, hold(pitch=4.0, seconds=3.6), Monitor())
    assert [e.subject for e in world.events if e.kind == "merged"] == ["s1"]
    assert_targets(mon, f"merge at speed, {method}")


@pytest.mark.slow
@pytest.mark.parametrize("method", ["following", pytest.param("interpolation", marks=pytest.mark.slow)])
def test_merge_at_rest(tmp_path, method):
    """Put down touching a static droplet on a level board: merges where it stands."""
    scene = merge_scene(tmp_path, "  - {name: s1, on: floor, at: [5.85, 5], radius: 0.4}\n")
    world = World(scene, method=method)
    mon = run_samples(world, hold(seconds=2.5), Monitor(), dense=True)
    assert [e.subject for e in world.events if e.kind == "merged"] == ["s1"]
    assert_targets(mon, f"merge at rest, {method}")


@pytest.mark.slow
@pytest.mark.parametrize("method, merge", [("following", "momentum"),
                                           *(pytest.param(m, g, marks=pytest.mark.slow) for m, g in
                                             [("interpolation", "momentum"), ("following", "thesis"),
                                              ("interpolation", "thesis")])])
def test_merge_chain_on_a_slope(tmp_path, method, merge):
    """Three static droplets in a row on a ramp, taken one after the other rolling down it."""
    statics = "".join(f"  - {{name: s{i}, on: ramp, at: [5, {y}], radius: 0.3}}\n"
                      for i, y in enumerate((11.5, 10.6, 9.7)))
    scene = merge_scene(tmp_path, statics, extra=RAMP)
    world = World(scene, method=method, merge=merge)
    top = np.array([5.0, 8.0 + 4.6 * math.cos(math.radians(20)), 4.6 * math.sin(math.radians(20))])
    n = np.array([0.0, -math.sin(math.radians(20)), math.cos(math.radians(20))])
    world.body.place(top + n * (0.5 + 1e-6), [0.0, 0.0, 0.0])
    water0 = total_water(world)
    mon = run_samples(world, hold(roll=2.0, seconds=6.0), Monitor())
    assert [e.subject for e in world.events if e.kind == "merged"] == ["s0", "s1", "s2"]
    assert total_water(world) == pytest.approx(water0, rel=1e-12)
    assert_targets(mon, f"merge chain on a slope, {method}")


# --- the old behaviours, one by one (each failed before issue 16) ----------------------------
def test_landing_does_not_swell_the_mesh(tmp_path):
    """Following: after a fall the trailing ball kept its in-flight offset along the normal above
    the sunk-in lead: the droplet's own mesh (before any fit) held up to 2x its water."""
    scene = scene_file(tmp_path, FLOOR.format(angle=90, extra=""))
    world = World(scene, method="following")
    world.body.place([5.0, 5.0, 3.0], [1.5, 0.0, 0.0])
    worst = 0.0
    for t_us, g in hold(seconds=1.5):
        world.step_one(t_us, g)
        if t_us % 20_000 == 0 and world.droplet.on_surface:
            worst = max(worst, abs(world.droplet.mesh().volume() / world.droplet.volume - 1.0))
    assert any(e.kind == "landed" for e in world.events)
    assert worst < 0.05, worst


def test_body_not_inside_the_floor_when_a_merge_ends(tmp_path):
    scene = merge_scene(tmp_path, "  - {name: s1, on: floor, at: [5.85, 5], radius: 0.45}\n")
    world = World(scene, method="following")
    depths = []
    world.probe = lambda w: depths.append(body_depth(w) / w.body.radius)
    for t_us, g in hold(seconds=2.0):
        world.step_one(t_us, g)
    assert any(e.kind == "merged" for e in world.events)
    assert max(depths) <= TARGETS["body_depth"]


@pytest.mark.slow
def test_merge_keeps_the_water_in_view(tmp_path):
    scene = merge_scene(tmp_path, "  - {name: s1, on: floor, at: [5.85, 5], radius: 0.45}\n")
    world = World(scene, method="following")
    worst = 0.0
    for t_us, g in hold(seconds=2.0):
        world.step_one(t_us, g)
        if t_us % 10_000 == 0:
            worst = max(worst, measure(world).volume)
    assert any(e.kind == "merged" for e in world.events)
    assert worst <= TARGETS["volume"]


def test_ramp_foot_mesh_stays_out_of_the_floor(tmp_path):
    scene = scene_file(tmp_path, FLOOR.format(angle=70, extra=RAMP))
    world = World(scene, method="following")
    n = np.array([0.0, -math.sin(math.radians(20)), math.cos(math.radians(20))])
    foot = np.array([5.0, 8.0 + 0.3 * math.cos(math.radians(20)), 0.3 * math.sin(math.radians(20))])
    world.body.place(foot + n * (0.5 + 1e-6), [0.0, 0.0, 0.0])
    world.step_one(0, gravity_board())
    world.step_one(10_000, gravity_board())
    (_, mesh), r = world.meshes()[0], world.droplet.radius
    depth, _k = depth_in_solids(scene, mesh.vertices)
    assert depth / r <= TARGETS["mesh_depth"]


@pytest.mark.slow
@pytest.mark.parametrize("method, angle, tilt", [("following", 30, 15), ("interpolation", 30, 6),
                                                 ("following", 150, 15),
                                                 *(pytest.param(m, a, t, marks=pytest.mark.slow) for m, a, t in
                                                   [("following", 30, 6), ("interpolation", 30, 15),
                                                    ("interpolation", 150, 15)])])
def test_moving_volume_does_not_depend_on_the_contact_angle(tmp_path, method, angle, tilt):
    scene = scene_file(tmp_path, FLOOR.format(angle=angle, extra=""))
    world = World(scene, method=method)
    worst = 0.0
    for t_us, g in hold(pitch=tilt, seconds=1.0):
        world.step_one(t_us, g)
        if t_us % 50_000 == 0:
            worst = max(worst, measure(world).volume)
    assert worst <= TARGETS["volume"]


@pytest.mark.parametrize("angle", [30, 45, 120])
def test_static_thesis_sink_mesh_holds_its_water(angle):
    from sim.droplet.static import StaticDroplet

    d = StaticDroplet("s", [0.0, 0.0, 0.0], 0.4, [0.0, 0.0, 1.0], math.radians(angle), sink_method="thesis")
    assert d.mesh().volume() == pytest.approx(d.volume, rel=0.02)


def test_interpolation_travels_along_its_turning_heading():
    """Thesis 2.2.2, fig. 2.6: after the velocity turns by 90 deg the droplet goes on along its
    facing, which turns in alpha steps, instead of jumping onto the new path; the drawn droplet
    stays within LAG_MAX radii of the physics body and rejoins it. Before issue 16 only the
    facing turned and the droplet's centre stayed on the body's at every step."""
    from sim.droplet import MovingDroplet
    from sim.droplet.moving import LAG_MAX

    r, dt = 0.5, 1.0 / 60.0
    d = MovingDroplet([0.0, 0.0, r], r, method="interpolation")
    up, angle = np.array([0.0, 0.0, 1.0]), math.radians(90.0)
    body = np.array([0.0, 0.0, r])
    v = np.array([1.0, 0.0, 0.0])
    drawn = []
    for i in range(90):
        if i == 30:
            v = np.array([0.0, 1.0, 0.0])
        body = body + v * dt
        d.advance(dt, body, v, up, angle, False)
        drawn.append(d.balls().centers[0].copy())
        assert np.linalg.norm(d.lag) <= LAG_MAX * r + 1e-12
    step = drawn[33] - drawn[30]  # three frames after the turn: the facing is still near +x
    assert step[0] > 0.5 * np.linalg.norm(step)
    assert np.linalg.norm(d.lag) < 0.01 * r  # caught up a second later
