"""`droplet-rig bench render`: ms per frame at 640x480 and 1280x720 against the droplet's triangle count.

The droplet meshes come from the real surface extraction (sim.surface.extract on the droplet's
metaballs at cube sizes relative to the influence radius) where that code is present, else from
icospheres of several subdivisions. Each frame uploads a fresh mesh (as the live sim does),
renders level + water (+ HUD) and waits for the GPU (ctx.finish); read-back for video is timed
separately. Side by side: the full frame, the frame without HUD, and the level alone.
"""
from __future__ import annotations

import argparse
import math
import os
import statistics
import time

import numpy as np

from rig import benchdoc
from sim.mesh import Mesh
from viewer.context import create_headless
from viewer.frame import FrameState
from viewer.geometry import icosphere
from viewer.renderer import Renderer
from viewer.sample_level import sample_frame, sample_level

SIZES = ((640, 480), (1280, 720))
CUBE_SIZES = (0.2, 0.15, 0.1, 0.075, 0.05)  # relative to the influence radius (thesis ch. 7)
GOAL_CUBE = 0.075
FPS_GOAL_CPU = 30.0
FPS_GOAL_GPU = 240.0


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """No options beyond bench's --quick and --no-write."""


def _metaball_meshes(scene) -> list[tuple[str, Mesh, float | None]] | None:
    """(label, mesh, cube size) from sim.surface.extract on the droplet's metaballs, or None."""
    try:
        from sim.surface import extract
    except ImportError:
        return None
    r = scene.droplet_radius
    center = np.asarray(scene.start, float)
    droplet = _resting_droplet(center, r)
    if droplet is not None:
        balls, origin = droplet.balls(), "MovingDroplet"
    else:
        from sim.fields import Balls

        balls = Balls(centers=center[None, :], radii=np.array([r / _wyvill_surface_fraction()]), q=np.array([1.0]),
                      density="wyvill", threshold=0.5)
        origin = "one Wyvill metaball"
    influence = float(np.max(balls.radii))
    out = []
    for cs in CUBE_SIZES:
        if droplet is not None:
            mesh = droplet.mesh(cube_size=cs * influence)
        else:
            mesh = extract(balls, cs * influence, method="marching")
        out.append((f"{origin}, cube {cs:g}", mesh, cs))
    return out


def _resting_droplet(center: np.ndarray, radius: float):
    """sim.droplet's MovingDroplet resting on a level floor (contact angle 90 deg), or None if absent."""
    try:
        from sim.droplet.moving import MovingDroplet
    except ImportError:
        return None
    droplet = MovingDroplet(center, radius)
    droplet.advance(0.01, center, np.zeros(3), np.array([0.0, 0.0, 1.0]), math.radians(90.0), False)
    return droplet


def _wyvill_surface_fraction() -> float:
    """Distance / influence radius where one Wyvill ball of q = 1 reaches T0 = 0.5 (bisection)."""
    from sim.fields import Balls, field

    ball = Balls(centers=np.zeros((1, 3)), radii=np.array([1.0]), q=np.array([1.0]), density="wyvill", threshold=0.5)
    lo, hi = 0.0, 1.0
    for _ in range(50):
        mid = (lo + hi) / 2
        lo, hi = (mid, hi) if field(ball, np.array([[mid, 0.0, 0.0]]))[0] > 0.5 else (lo, mid)
    return (lo + hi) / 2


def _icosphere_meshes(scene) -> list[tuple[str, Mesh, float | None]]:
    r = scene.droplet_radius
    center = np.asarray(scene.start, float)
    return [(f"icosphere {k}", icosphere(k, r, center), None) for k in range(4, 7)]


def _thesis_frame() -> FrameState | None:
    """The thesis level at the start of a route (sim.world.World: moving + static droplets), or None."""
    try:
        from sim.world import World
    except ImportError:
        return None
    world = World.from_scene("thesis")
    meshes = world.meshes()
    hud = {"surface": {"method": "marching", "triangles": sum(len(m.triangles) for _, m in meshes)}}
    return FrameState(world.scene, meshes, world.droplet_position.copy(), world.gravity_board.copy(), hud)


def _fresh(mesh: Mesh) -> Mesh:
    """A new Mesh object with copied arrays, so the renderer uploads it like a new sim frame."""
    return Mesh(mesh.vertices.copy(), mesh.normals.copy(), mesh.triangles.copy())


def _time_one(renderer: Renderer, frame: FrameState, draw_hud: bool, fresh_mesh: bool) -> tuple[float, float]:
    """ms of one frame (upload + render + finish) and of its read-back."""
    ctx = renderer.ctx
    meshes = [(n, _fresh(m)) for n, m in frame.meshes] if fresh_mesh else frame.meshes
    f = FrameState(frame.scene, meshes, frame.focus, frame.gravity_board, frame.hud)
    t0 = time.perf_counter()
    renderer.render(f, draw_hud=draw_hud)
    ctx.finish()
    t1 = time.perf_counter()
    renderer.read_rgb()
    t2 = time.perf_counter()
    return (t1 - t0) * 1e3, (t2 - t1) * 1e3


def time_side_by_side(cases: dict, frames: int) -> dict:
    """Median (render ms, read-back ms) per case {key: (renderer, frame, draw_hud, fresh_mesh)}.

    The cases take turns frame by frame, so a load that comes and goes on a shared machine
    falls on all of them alike.
    """
    for case in cases.values():  # warm-up: shader compilation, first uploads
        _time_one(*case)
    samples = {key: ([], []) for key in cases}
    for _ in range(frames):
        for key, case in cases.items():
            render_ms, read_ms = _time_one(*case)
            samples[key][0].append(render_ms)
            samples[key][1].append(read_ms)
    return {key: (statistics.median(r), statistics.median(b)) for key, (r, b) in samples.items()}


def run(args: argparse.Namespace) -> int:
    """Measure and write the "render" section of docs/benchmarks.md (unless --no-write)."""
    frames = 8 if getattr(args, "quick", False) else 40
    load_before = os.getloadavg()[0]
    scene = sample_level()
    ctx = create_headless()
    # The real droplet at the thesis's cube sizes, then icospheres for the scaling to more triangles.
    meshes = (_metaball_meshes(scene) or []) + _icosphere_meshes(scene)
    renderer_name = ctx.info.get("GL_RENDERER", "?")
    thesis = _thesis_frame()
    renderers = {size: Renderer(ctx, size) for size in SIZES}
    cases = {}
    for size, renderer in renderers.items():
        for i in range(30):
            renderer.hud.record_frame(12.0 + 10.0 * math.sin(i / 4.0) ** 2)
        base = sample_frame(scene, pitch=math.radians(6), roll=math.radians(-4))
        cases[(size, "level")] = (renderer, FrameState(scene, [], base.focus, base.gravity_board, base.hud), True, False)
        for label, mesh, cs in meshes:
            hud = dict(base.hud, surface={"method": label, "cube_size": cs, "triangles": len(mesh.triangles)})
            frame = FrameState(scene, [("moving", mesh)], base.focus, base.gravity_board, hud)
            cases[(size, label, "hud")] = (renderer, frame, True, True)
            cases[(size, label, "nohud")] = (renderer, frame, False, True)
        if thesis is not None:
            cases[(size, "thesis")] = (renderer, thesis, True, True)
    results = time_side_by_side(cases, frames)
    for renderer in renderers.values():
        renderer.release()
    ctx.release()

    lines = [
        "## render: viewer frame time against droplet triangles",
        "",
        f"`droplet-rig bench render{' --quick' if frames == 8 else ''}` — {benchdoc.machine_line()}; "
        f"OpenGL renderer: {renderer_name}; LP_NUM_THREADS={os.environ.get('LP_NUM_THREADS', 'unset')}; "
        f"load average before / after: {load_before:.1f} / {os.getloadavg()[0]:.1f}. "
        f"Median of {frames} frames per row, the rows taking turns frame by frame; each frame uploads new "
        "droplet meshes, draws the sample level "
        "(5 boxes, contact shadows), the water (refraction copy, Fresnel, highlights) and the HUD, then "
        "waits for the GPU (`ctx.finish`). Read-back (for video) is the extra ms of `read_rgb()`. "
        "No MSAA. Taken on a machine shared with other jobs: numbers are noisy.",
        "",
        "| droplet mesh | triangles | 640x480 ms | 640x480 fps | no HUD ms | read-back ms "
        "| 1280x720 ms | 1280x720 fps | no HUD ms | read-back ms |",
        "|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|",
    ]
    lo, hi = SIZES
    lvl_lo, lvl_hi = results[(lo, "level")], results[(hi, "level")]
    lines.append(f"| none (level only, with HUD) | 0 | {lvl_lo[0]:.1f} | {1e3 / lvl_lo[0]:.0f} | - | {lvl_lo[1]:.1f} "
                 f"| {lvl_hi[0]:.1f} | {1e3 / lvl_hi[0]:.0f} | - | {lvl_hi[1]:.1f} |")
    goal_row = None
    for label, mesh, cs in meshes:
        a, an = results[(lo, label, "hud")], results[(lo, label, "nohud")]
        b, bn = results[(hi, label, "hud")], results[(hi, label, "nohud")]
        lines.append(f"| {label} | {len(mesh.triangles):,} | {a[0]:.1f} | {1e3 / a[0]:.0f} | {an[0]:.1f} | {a[1]:.1f} "
                     f"| {b[0]:.1f} | {1e3 / b[0]:.0f} | {bn[0]:.1f} | {b[1]:.1f} |")
        if cs == GOAL_CUBE:
            goal_row = (label, len(mesh.triangles), 1e3 / a[0], 1e3 / b[0])
    if (lo, "thesis") in results:
        a, b = results[(lo, "thesis")], results[(hi, "thesis")]
        lines.append(f"| thesis level at the start (World: {len(thesis.meshes)} droplets) | {thesis.droplet_triangles():,} "
                     f"| {a[0]:.1f} | {1e3 / a[0]:.0f} | - | {a[1]:.1f} | {b[0]:.1f} | {1e3 / b[0]:.0f} | - | {b[1]:.1f} |")
    lines.append("")
    if goal_row:
        label, tris, fps_lo, fps_hi = goal_row
        verdict = "reached" if fps_lo >= FPS_GOAL_CPU else "NOT reached"
        lines.append(f"Goal >= {FPS_GOAL_CPU:.0f} fps at 640x480 with the droplet at cube size {GOAL_CUBE} "
                     f"({tris:,} triangles): {fps_lo:.0f} fps here, {verdict}. "
                     f"1280x720: {fps_hi:.0f} fps (the >= {FPS_GOAL_GPU:.0f} fps goal is for a GPU).")
    else:
        lines.append("sim.surface.extract is not available in this checkout: only icosphere rows; "
                     f"the cube-size-{GOAL_CUBE} row appears once the surface code is present.")
    text = "\n".join(lines)
    print(text)
    if not getattr(args, "no_write", False):
        path = benchdoc.update_section("render", text)
        print(f"wrote {path}")
    return 0
