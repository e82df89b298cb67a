"""Replaying a route's written trace through the world, as the board's byte stream would bring it.

The trace (rig.script YAML) is synthesised into the SAMPLE byte stream by `rig.synth` (gravity
is the trajectory's truth in Q14), decoded by `rig.protocol.Decoder`, and stepped through
`World.step`: the same path a recorded or emulated board takes, minus the serial port.
"""
from __future__ import annotations

from pathlib import Path

from rig import protocol as P
from rig.script import load_script
from rig.synth import synthesize
from sim.routes.autopilot import TRACES_DIR, check_drive
from sim.routes.catalog import ROUTES, Route


def trace_path(route) -> Path:
    """The bundled trace file of a route (a Route or its name)."""
    name = route.name if isinstance(route, Route) else str(route)
    return TRACES_DIR / f"{name}.yaml"


def trace_samples(path) -> list:
    """The SAMPLEs a board running the trace at `path` sends, decoded from the synthesised bytes."""
    script = load_script(path)
    decoder = P.Decoder()
    samples = []
    for _t_ns, chunk in synthesize(script).chunks:
        samples.extend(f for f in decoder.feed(chunk) if isinstance(f, P.Sample))
    return samples


def replay(route, path=None, method: str | None = None):
    """Step a fresh world through a route's trace; returns (world, problems against the route)."""
    import numpy as np

    from sim.world import World

    route = ROUTES[route] if isinstance(route, str) else route
    world = World.from_scene(route.scene, method=method or route.method)
    path_rows = [(0.0, *world.droplet_position)]
    for sample in trace_samples(path or trace_path(route)):
        world.step((sample,))
        if sample.t_us % 50_000 == 0:
            path_rows.append((sample.t_us * 1e-6, *world.droplet_position))
    path_rows.append((world.t_us * 1e-6, *world.droplet_position))
    return world, check_drive(route, world.events, np.array(path_rows))
