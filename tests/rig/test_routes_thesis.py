"""The thesis routes: the autopilot drives each one through its milestones, the written trace
replays (synthesised SAMPLE bytes -> Decoder -> World.step) to the same events."""
from __future__ import annotations

import math

import pytest

from rig.imu_model import SensorErrors
from rig.routes import ROUTES, RouteFailed, check_drive, drive, drive_world, write_trace
from rig.routes.autopilot import MAX_RATE_DEG_S, MAX_TILT_DEG, event_matches
from rig.routes.catalog import Leg, Route
from rig.routes.replay import replay, trace_path, trace_samples
from rig.script import load_script
from sim.world import World


def summary(events):
    return [(e.t_us, e.kind, e.subject) for e in events]


@pytest.fixture(scope="module")
def drives():
    """Each route driven once by the autopilot: name -> (keyframes, events)."""
    return {name: drive(name) for name in sorted(ROUTES)}


@pytest.mark.slow
@pytest.mark.parametrize("name", sorted(ROUTES))
def test_route_milestones_in_order(drives, name):
    route = ROUTES[name]
    keyframes, events = drives[name]
    # the milestones appear in this order (a subsequence of the events)
    rest = iter(events)
    for kind, pattern in route.milestones:
        assert any(event_matches(e, kind, pattern) for e in rest), (kind, pattern, summary(events))
    if name == "d":
        merged = [e.subject for e in events if e.kind == "merged"]
        assert sorted(merged) == [f"c{i:02d}" for i in range(1, 21)]
    times = [e.t_us for e in events]
    assert times == sorted(times)
    # the tilt the autopilot used stays inside its limits
    for k0, k1 in zip(keyframes, keyframes[1:]):
        for a0, a1 in ((k0.pitch, k1.pitch), (k0.roll, k1.roll)):
            assert abs(math.degrees(a1)) <= MAX_TILT_DEG + 1e-9
            assert abs(math.degrees(a1 - a0)) / (k1.t - k0.t) <= MAX_RATE_DEG_S + 1e-6


@pytest.mark.slow
@pytest.mark.parametrize("name", sorted(ROUTES))
def test_written_trace_replays_to_the_same_events(drives, name, tmp_path):
    keyframes, events = drives[name]
    path = write_trace(name, keyframes, tmp_path / f"{name}.yaml")
    script = load_script(path)
    assert script.rate_hz == 200 and script.interpolation == "linear"
    assert [(k.t, k.pitch, k.roll) for k in script.keyframes] == [(k.t, k.pitch, k.roll) for k in keyframes]
    world, problems = replay(name, path)
    assert problems == []
    assert summary(world.events) == summary(events)


@pytest.mark.slow
@pytest.mark.parametrize("name", sorted(ROUTES))
def test_bundled_trace_replays_to_its_milestones(name):
    """rig/routes/traces/<route>.yaml (what `make demo` plays; regenerate: python -m rig.routes)."""
    world, problems = replay(name)
    assert problems == []
    assert load_script(trace_path(name)).keyframes[0].t == 0.0


@pytest.mark.slow
@pytest.mark.parametrize("method", ["following", "interpolation"])
@pytest.mark.parametrize("name", sorted(ROUTES))
def test_bundled_trace_keeps_its_milestones_with_momentum_merges(name, method):
    """Issue 16: `droplet-rig run` merges with momentum by default and plays the bundled trace
    for that mode: the thesis's traces for a-c, route d's own (driven with momentum merges:
    python -m rig.routes --merge momentum d); the milestones come in order."""
    from rig.sources import route_trace

    world, problems = replay(name, route_trace(name, "momentum"), method=method, merge="momentum")
    assert problems == []


@pytest.mark.slow
def test_interpolation_method_drives_route_b_too():
    _, events = drive("b", method="interpolation")
    assert ("on_slide", "slide") in [(e.kind, e.subject) for e in events]


def test_a_route_that_cannot_be_driven_fails_clearly():
    # a leg waiting for an event that cannot happen on this level
    route = Route("x", "-", "impossible", (Leg((11.0, 3.0), ("event", "on_slide", "slide"), timeout_s=2.0),), ())
    with pytest.raises(RouteFailed, match="leg 0"):
        drive_world(route, World.from_scene("thesis"))


def test_check_catches_missing_and_forbidden_milestones(drives):
    _, events = drives["c"]
    route = ROUTES["a"]
    import numpy as np

    problems = check_drive(route, events, np.array([[0.0, 11.0, 2.0, 3.5]]))
    assert any("milestone 0" in p for p in problems)
    strict = Route("y", "-", "-", (), (("stopped", "floor_4"),), forbidden=(("stopped", "*"),))
    assert any("forbidden stopped" in p for p in check_drive(strict, events, np.zeros((1, 4))))


@pytest.mark.slow
@pytest.mark.parametrize("name", sorted(ROUTES))
def test_bundled_trace_survives_the_firmware_filter_and_sensor_errors(name):
    """Open loop through the C tilt filter (host build) with noise and gyro bias, as the emulated
    board will record it: the route still produces its milestones."""
    sensor = SensorErrors(accel_noise_g=0.003, gyro_noise_rad_s=math.radians(0.05),
                          gyro_bias_rad_s=tuple(math.radians(v) for v in (2.0, -3.0, 1.5)))
    samples = trace_samples(trace_path(name), sensor=sensor, filtered=True)
    exact = trace_samples(trace_path(name))
    assert [s.t_us for s in samples] == [s.t_us for s in exact]
    assert any(a.gravity_q14 != b.gravity_q14 for a, b in zip(samples, exact))  # really filtered
    world, problems = replay(name, sensor=sensor, filtered=True)
    assert problems == []
