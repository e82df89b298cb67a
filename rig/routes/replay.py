"""Replaying a route's written trace through the world, as the board's byte stream would bring it.

The trace (rig.script YAML) is synthesised into the SAMPLE byte stream by `rig.synth` (gravity
is the trajectory's truth in Q14), decoded by `rig.protocol.Decoder`, and stepped through
`World.step`: the same path a recorded or emulated board takes, minus the serial port.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from rig import protocol as P
from rig.routes.autopilot import TRACES_DIR, check_drive
from rig.routes.catalog import ROUTES, Route
from rig.script import load_script
from rig.synth import synthesize


def trace_path(route) -> Path:
    """The bundled trace file of a route (a Route or its name)."""
    name = route.name if isinstance(route, Route) else str(route)
    return TRACES_DIR / f"{name}.yaml"


def trace_samples(path, sensor=None, filtered: bool = False) -> list:
    """The SAMPLEs a board running the trace at `path` sends, decoded from the synthesised bytes.

    sensor: a rig.imu_model.SensorErrors to use instead of the trace's own (noise, biases).
    filtered: replace each SAMPLE's gravity by what the firmware's tilt filter (the C core, host
    build, through rig.filterlib) makes of its raw accel/gyro counts, as the emulated board does.
    """
    script = load_script(path)
    if sensor is not None:
        script.sensor = sensor
    decoder = P.Decoder()
    samples = []
    for _t_ns, chunk in synthesize(script).chunks:
        samples.extend(f for f in decoder.feed(chunk) if isinstance(f, P.Sample))
    if filtered:
        from rig.filterlib import TiltFilter

        accel = np.array([s.accel for s in samples], dtype=np.int16).reshape(-1, 3)
        gyro = np.array([s.gyro for s in samples], dtype=np.int16).reshape(-1, 3)
        _q30, q14, _flags = TiltFilter(script.rate_hz).run(accel, gyro)
        samples = [P.Sample(s.seq, s.t_us, tuple(int(v) for v in g), s.accel, s.gyro, s.flags)
                   for s, g in zip(samples, q14)]
    return samples


def replay(route, path=None, method: str | None = None, sensor=None, filtered: bool = False,
           merge: str = "thesis"):
    """Step a fresh world through a route's trace; returns (world, problems against the route).

    sensor, filtered: as for `trace_samples`; merge: the world's merge mode (sim.world.MERGE_MODES).
    """
    samples = trace_samples(path or trace_path(route), sensor=sensor, filtered=filtered)
    return replay_samples(route, samples, method, merge)


def replay_samples(route, samples, method: str | None = None, merge: str = "thesis"):
    """Step a fresh world of a route's scene through SAMPLEs (from any source: a trace, a port);
    returns (world, problems of its events and path against the route's milestones)."""
    from sim.world import World

    route = ROUTES[route] if isinstance(route, str) else route
    world = World.from_scene(route.scene, method=method or route.method, merge=merge)
    path_rows = [(0.0, *world.droplet_position)]
    for sample in samples:
        world.step((sample,))
        if sample.t_us % 50_000 == 0:
            path_rows.append((sample.t_us * 1e-6, *world.droplet_position))
    path_rows.append((world.t_us * 1e-6, *world.droplet_position))
    return world, check_drive(route, world.events, np.array(path_rows))
