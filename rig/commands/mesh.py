"""`droplet-rig mesh BALLS.yaml --cube-size H [--method marching|octree] [--max-depth D] -o out.ply`"""
from __future__ import annotations

import argparse
import math
from pathlib import Path

import numpy as np

from rig import validate
from rig.errors import BadInput, Failure
from sim.yaml_reader import Reader, YamlInputError

HELP = "extract the metaball surface of a BALLS.yaml file into a binary PLY with normals"

def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("balls", type=Path, help="YAML file: density, threshold, balls: [{center, radius, q}]")
    parser.add_argument("--cube-size", type=float, default=None, help="marching-cube edge length (scene units)")
    parser.add_argument("--method", choices=("marching", "octree"), default="marching")
    parser.add_argument("--max-depth", type=int, default=None, help="octree depth (octree only)")
    parser.add_argument("-o", "--output", type=Path, required=True, help="output .ply")


class BallsError(BadInput, YamlInputError):
    """A ball file that cannot be used: `FILE:LINE: message` (a BadInput, exit code 2)."""


MAX_BALLS = 100_000
MAX_COORD = 1e6
# Memory of a surface extraction per surface cell (vertices, normals, triangles, the flood's
# tables): tracemalloc's peak was 27 bytes per estimated cell for 2 balls at h = 0.05; 100 leaves
# room for denser clusters. A ball of influence radius R has at most 4 pi R^2 / h^2 surface cells
# at cube size h.
BYTES_PER_CELL = 100


def load_balls(path: Path):
    """Parse BALLS.yaml into sim.fields.Balls; BallsError (a BadInput) names the file and line."""
    from sim.fields import DENSITY_CODES, Balls

    reader, root = Reader.open(path, "ball file", BallsError)
    if root is None:
        raise BallsError(f"{path}:1: the ball file is empty (expected density, threshold, balls)")
    top = reader.mapping(root, "the ball file", ("density", "threshold", "balls"), required=("balls",))
    density = "wyvill"
    if "density" in top:
        density = reader.text(top["density"], "density", sorted(DENSITY_CODES)).lower()
    threshold = float(reader.number(top["threshold"], "threshold", above=0, maximum=1e6)) if "threshold" in top else 0.5
    items = reader.sequence(top["balls"], "balls", min_items=1)
    if len(items) > MAX_BALLS:
        raise reader.fail(top["balls"], f"balls: at most {MAX_BALLS} balls, not {len(items)}")
    centers, radii, qs = [], [], []
    for i, item in enumerate(items):
        what = f"ball {i}"
        ball = reader.mapping(item, what, ("center", "radius", "q"), required=("center", "radius"))
        centers.append(reader.vector(ball["center"], f"{what}: center", 3, minimum=-MAX_COORD, maximum=MAX_COORD))
        radii.append(float(reader.number(ball["radius"], f"{what}: radius", above=0, maximum=MAX_COORD)))
        qs.append(float(reader.number(ball["q"], f"{what}: q", 0, 1e6)) if "q" in ball else 1.0)
    return Balls(np.array(centers, dtype=float), np.array(radii), np.array(qs), density=density, threshold=threshold)


def memory_estimate(radii, cube_size: float) -> float:
    """Bytes an extraction at cube size h needs at most (see BYTES_PER_CELL)."""
    area = sum(4.0 * math.pi * float(r) ** 2 for r in radii)
    return (area / cube_size ** 2 + 64 * len(radii)) * BYTES_PER_CELL


def run(args: argparse.Namespace) -> int:
    from sim.surface import extract
    from sim.surface.ply import write_ply

    if args.method == "marching" and args.max_depth is not None:
        raise BadInput("--max-depth applies to --method octree only")
    if args.cube_size is None and not (args.method == "octree" and args.max_depth is not None):
        raise BadInput("--cube-size is required (or --method octree --max-depth D)")
    validate.number("--cube-size", args.cube_size, above=0, maximum=MAX_COORD)
    validate.number("--max-depth", args.max_depth, minimum=0, maximum=16)
    validate.input_file(args.balls, "ball")
    validate.output_file(args.output, "mesh")
    balls = load_balls(args.balls)
    h = args.cube_size
    if h is None or args.max_depth is not None:  # the octree's finest cube: its root spans the supports
        lo = (balls.centers - balls.radii[:, None]).min(axis=0)
        hi = (balls.centers + balls.radii[:, None]).max(axis=0)
        h_depth = float((hi - lo).max()) / 2 ** args.max_depth
        h = h_depth if h is None else max(h, h_depth)
    what = (f"--cube-size {args.cube_size:g}" if args.max_depth is None else f"--max-depth {args.max_depth}")
    validate.check_memory(memory_estimate(balls.radii, h), f"{args.balls}: {what} on {len(balls.radii)} balls")
    try:
        mesh = extract(balls, args.cube_size, method=args.method, max_depth=args.max_depth)
    except ValueError as exc:
        raise BadInput(f"{args.balls}: {' '.join(str(exc).split())}") from None
    except MemoryError:
        raise Failure(f"{args.balls}: out of memory while extracting (try a larger --cube-size)") from None
    try:
        with validate.atomic_output(args.output) as tmp:
            write_ply(tmp, mesh, comment=f"droplet-rig mesh {args.balls.name} method {args.method}")
    except OSError as exc:
        raise Failure(f"{args.output}: cannot write: {exc.strerror or exc}") from None
    print(f"{args.output}: {len(mesh.vertices)} vertices, {len(mesh.triangles)} triangles, "
          f"area {mesh.area():.6g}, volume {mesh.volume():.6g}")
    return 0
