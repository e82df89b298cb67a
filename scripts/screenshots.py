"""Headless PNGs for docs/fidelity.md: a landing and a merge in progress, with the visible
volume against the water printed in the HUD's status line.

python scripts/screenshots.py [out folder, default docs/images]
Route a's bundled trace (following): the frame 0.1 s after its landing on floor_3 (the old model
swelled to 1.44x there). Route d's trace with momentum merges: a frame in the middle of the first
merge's blend.
"""
from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

from rig.routes.catalog import ROUTES
from rig.routes.replay import trace_path, trace_samples
from sim.invariants import measure
from sim.world import World
from viewer.app import render_headless
from viewer.frame import FrameState


def snapshot(world, path: Path, label: str) -> None:
    m = measure(world)
    meshes = world.meshes()
    hud = {"source": label, "t_s": world.t_us * 1e-6,
           "status": f"visible volume / water - 1 = {m.volume:+.4f}" if m.volume is not None else ""}
    frame = FrameState(world.scene, meshes, np.array(world.droplet_position), np.array(world.gravity_board), hud)
    render_headless(iter([frame]), path, size=(960, 540))
    print(f"{path}: t = {world.t_us / 1e6:.3f} s, volume error {m.volume:.4f}, mesh depth {m.mesh_depth:.4f}")


def first(world, samples, cond, after_us=0):
    t_hit = None
    for s in samples:
        world.step((s,))
        if t_hit is None and cond(world):
            t_hit = world.t_us
        if t_hit is not None and world.t_us >= t_hit + after_us:
            return True
    return False


def main(out="docs/images") -> int:
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    world = World.from_scene(ROUTES["a"].scene, method="following")
    first(world, trace_samples(trace_path("a")), lambda w: any(e.kind == "landed" for e in w.events), 100_000)
    snapshot(world, out / "landing.png", "route a, following: 0.1 s after landing")
    world = World.from_scene(ROUTES["d"].scene, method="following", merge="momentum")
    first(world, trace_samples(trace_path("d")), lambda w: w.merging, 150_000)
    snapshot(world, out / "merge.png", "route d, momentum merge: mid-blend")
    return 0


if __name__ == "__main__":
    sys.exit(main(*sys.argv[1:]))
