"""A thesis route's bundled trace replayed through the world, the droplet kept per frame.

The trace (rig/routes/traces/<route>.yaml) becomes SAMPLEs as a board would send them
(rig.routes.replay.trace_samples, 200 Hz); `record` steps a fresh World through them one by one
and every `frame_every` samples keeps a Frame: the moving droplet's metaballs and deformation at
that device time, what the surface extraction of that frame is given. Deterministic: the same
trace gives the same frames, events and World.state_hash().
"""
from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from rig.routes.catalog import ROUTES
from rig.routes.replay import trace_samples


@dataclass
class Frame:
    """The moving droplet at one frame: device time (us), Balls, PointTransform or None, centre
    (3,) m, airborne."""

    t_us: int
    balls: object
    transform: object
    center: np.ndarray
    airborne: bool


@lru_cache(maxsize=8)
def route_samples(route: str, merge: str = "thesis") -> tuple:
    """The decoded SAMPLEs of a route's bundled trace for the merge mode (route d has its own for
    momentum merges, rig.sources.route_trace); cached: synthesis is not what we time."""
    from rig.sources import route_trace

    return tuple(trace_samples(route_trace(route, merge)))


def new_world(route: str, method: str, merge: str = "thesis", scene=None):
    """A fresh World on the route's level (or on `scene`, a Scene) with this movement and merge."""
    from sim.scene_file import load_scene
    from sim.world import World

    world = World(scene if scene is not None else load_scene(ROUTES[route].scene), method=method, merge=merge)
    return world


def snapshot(world) -> Frame:
    d = world.droplet
    return Frame(int(world.sim_t_us or 0), d.balls(), d.transform(), world.droplet_position.copy(),
                 bool(world.body.support < 0))


@lru_cache(maxsize=4)
def record(route: str, method: str = "following", frame_every: int = 4, merge: str = "thesis"):
    """(world at the end, [Frame]) of the route's trace replayed with this movement method
    (cached: chapters 4 and 7 share route (a)'s frames; callers read, never change them)."""
    world = new_world(route, method, merge)
    frames = []
    for i, sample in enumerate(route_samples(route)):
        world.step((sample,))
        if i % frame_every == 0:
            frames.append(snapshot(world))
    return world, frames


def summary(world) -> dict:
    """What must be identical between runs: the milestones and the state hash."""
    return {"events": [f"{e.t_us} {e.kind} {e.subject}" for e in world.events], "state_hash": world.state_hash()}
