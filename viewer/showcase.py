"""Renders a thesis route for the README: a picture mid-route and a short video.

    python -m viewer.showcase [--route a] [--out docs/images] [--size 960x540] [--fps 24]

The autopilot (sim.routes.drive) finds the route's tilt keyframes; their trajectory is sampled
at 200 Hz into TiltSamples that step a fresh sim.world.World, as a board's stream would; every
1/fps s of device time one FrameState is rendered headless. The HUD shows the render time of the
previous frame as its frame time (there is no display loop) and the sim + surface time apart.
"""
from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

from viewer.frame import FrameState
from viewer.video import parse_size

RATE_HZ = 200


def route_frames(route_name: str, fps: float, stride: int = 1):
    """FrameStates of the route every 1/fps s of device time (every `stride`-th one), and its length (s)."""
    from rig.trajectory import Trajectory
    from sim.routes import ROUTES, drive
    from sim.routes.autopilot import sample_for
    from sim.world import World

    route = ROUTES[route_name]
    keyframes, _events = drive(route)
    duration = keyframes[-1].t
    truth = Trajectory(list(keyframes), interpolation="linear").truth(np.arange(0, int(duration * RATE_HZ) + 1) / RATE_HZ)
    samples = [sample_for(float(t), i, g) for i, (t, g) in enumerate(zip(truth.t, truth.gravity))]

    def frames():
        world = World.from_scene(route.scene, method=route.method)
        per_frame = RATE_HZ / fps
        k, i = 0, 0
        while i < len(samples):
            end = min(len(samples), int(round((k + 1) * per_frame)))
            t0 = time.perf_counter()
            world.step(samples[i:end])
            i, k = end, k + 1
            if k % stride:
                continue
            meshes = world.meshes()
            sim_ms = (time.perf_counter() - t0) * 1e3
            hud = {"t_s": world.t_us * 1e-6, "sim_ms": sim_ms, "source": f"route {route.name} (autopilot)",
                   "surface": {"method": f"marching cubes, {route.method}",
                               "cube_size": world.droplet.default_cube_size() / float(world.droplet.balls().radii.max()),
                               "triangles": int(sum(len(m.triangles) for _, m in meshes))},
                   "status": ", ".join(f"{e.kind} {e.subject}" for e in world.events[-2:])}
            yield FrameState(world.scene, meshes, world.droplet_position.copy(), world.gravity_board.copy(), hud)

    return frames, duration


def render_route(route_name: str, out: Path, video_size=(640, 360), picture_size=(960, 540), fps: float = 20.0,
                 picture_at: float = 0.45, gif_size=(320, 180), gif_every: int = 3) -> list[Path]:
    """One pass over the route: MP4 at video_size, GIF (every gif_every-th frame), PNG at picture_at."""
    from viewer.context import create_headless
    from viewer.renderer import Renderer
    from viewer.video import VideoWriter, save_png

    frames, duration = route_frames(route_name, fps)
    ctx = create_headless()
    video, picture, small = Renderer(ctx, video_size), Renderer(ctx, picture_size), Renderer(ctx, gif_size)
    mp4 = VideoWriter(out / f"route-{route_name}.mp4", fps)
    gif = VideoWriter(out / f"route-{route_name}.gif", fps / gif_every)
    pic_index = int(picture_at * duration * fps)
    render_ms = float("nan")
    png = out / f"route-{route_name}.png"
    for k, frame in enumerate(frames()):
        # No display here: the HUD's frame time is what drawing the previous frame cost (render +
        # GPU finish); the sim and surface time has its own line.
        hud = dict(frame.hud, frame_ms=render_ms, fps=1e3 / render_ms if render_ms == render_ms else None)
        frame = FrameState(frame.scene, frame.meshes, frame.focus, frame.gravity_board, hud)
        t0 = time.perf_counter()
        video.render(frame)
        ctx.finish()
        render_ms = (time.perf_counter() - t0) * 1e3
        for r in (video, picture):
            r.hud.record_frame(render_ms)
        mp4.append(video.read_rgb())
        if k % gif_every == 0:
            small.render(frame, draw_hud=False)
            gif.append(small.read_rgb())
        if k == pic_index:
            picture.render(frame)
            save_png(picture.read_rgb(), png)
    paths = [mp4.close(), gif.close(), png]
    for r in (video, picture, small):
        r.release()
    ctx.release()
    return paths


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--route", default="a")
    parser.add_argument("--out", default="docs/images")
    parser.add_argument("--size", default="640x360", type=parse_size, help="video size WxH")
    parser.add_argument("--picture-size", default="960x540", type=parse_size)
    parser.add_argument("--fps", default=20.0, type=float)
    parser.add_argument("--picture-at", default=0.45, type=float, help="fraction of the route for the picture")
    args = parser.parse_args(argv)
    paths = render_route(args.route, Path(args.out), args.size, args.picture_size, args.fps, args.picture_at)
    print("wrote " + ", ".join(str(p) for p in paths))
    return 0


if __name__ == "__main__":
    sys.exit(main())
