"""`droplet-rig mesh BALLS.yaml --cube-size H [--method marching|octree] [--max-depth D] -o out.ply`"""
from __future__ import annotations

import argparse
import math
from pathlib import Path

import numpy as np
import yaml

from rig.errors import BadInput, Failure

HELP = "extract the metaball surface of a BALLS.yaml file into a binary PLY with normals"

EXAMPLE = "density: wyvill\nthreshold: 0.5\nballs:\n  - {center: [0, 0, 0], radius: 1.0, q: 1.0}"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("balls", type=Path, help="YAML file: density, threshold, balls: [{center, radius, q}]")
    parser.add_argument("--cube-size", type=float, default=None, help="marching-cube edge length (scene units)")
    parser.add_argument("--method", choices=("marching", "octree"), default="marching")
    parser.add_argument("--max-depth", type=int, default=None, help="octree depth (octree only)")
    parser.add_argument("-o", "--output", type=Path, required=True, help="output .ply")


def _where(path: Path, node) -> str:
    return f"{path}:{node.start_mark.line + 1}"


def _number(path: Path, node, what: str) -> float:
    if not isinstance(node, yaml.ScalarNode):
        raise BadInput(f"{_where(path, node)}: {what} must be a number")
    try:
        value = float(yaml.safe_load(node.value) if node.value.strip() else "")
    except (TypeError, ValueError):
        raise BadInput(f"{_where(path, node)}: {what} must be a number, got {node.value!r}") from None
    if not math.isfinite(value):
        raise BadInput(f"{_where(path, node)}: {what} must be finite, got {node.value!r}")
    return value


def load_balls(path: Path):
    """Parse BALLS.yaml into sim.fields.Balls; BadInput names the file and line."""
    from sim.fields import DENSITY_CODES, Balls

    try:
        text = path.read_text()
    except OSError as exc:
        raise BadInput(f"{path}: cannot read: {exc.strerror}") from None
    try:
        root = yaml.compose(text)
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        line = f":{mark.line + 1}" if mark is not None else ""
        raise BadInput(f"{path}{line}: not valid YAML: {getattr(exc, 'problem', exc)}") from None
    if not isinstance(root, yaml.MappingNode):
        raise BadInput(f"{path}:1: expected a mapping like:\n{EXAMPLE}")
    fields = {}
    for key, value in root.value:
        if key.value not in ("density", "threshold", "balls"):
            raise BadInput(f"{_where(path, key)}: unknown key {key.value!r} (density, threshold, balls)")
        fields[key.value] = value
    density = "wyvill"
    if "density" in fields:
        density = str(fields["density"].value).lower()
        if density not in DENSITY_CODES:
            raise BadInput(f"{_where(path, fields['density'])}: density must be one of {sorted(DENSITY_CODES)}")
    threshold = _number(path, fields["threshold"], "threshold") if "threshold" in fields else 0.5
    if threshold <= 0:
        raise BadInput(f"{_where(path, fields['threshold'])}: threshold must be positive")
    if "balls" not in fields or not isinstance(fields["balls"], yaml.SequenceNode) or not fields["balls"].value:
        raise BadInput(f"{path}:{_where(path, root).split(':')[-1]}: 'balls' must be a non-empty list")
    centers, radii, qs = [], [], []
    for item in fields["balls"].value:
        if not isinstance(item, yaml.MappingNode):
            raise BadInput(f"{_where(path, item)}: each ball is a mapping {{center: [x, y, z], radius: R, q: 1.0}}")
        ball = {k.value: v for k, v in item.value}
        unknown = set(ball) - {"center", "radius", "q"}
        if unknown:
            raise BadInput(f"{_where(path, item)}: unknown ball key {sorted(unknown)[0]!r}")
        if "center" not in ball or "radius" not in ball:
            raise BadInput(f"{_where(path, item)}: a ball needs center and radius")
        c = ball["center"]
        if not isinstance(c, yaml.SequenceNode) or len(c.value) != 3:
            raise BadInput(f"{_where(path, c)}: center must be [x, y, z]")
        centers.append([_number(path, v, "center coordinate") for v in c.value])
        r = _number(path, ball["radius"], "radius")
        if r <= 0:
            raise BadInput(f"{_where(path, ball['radius'])}: radius must be positive")
        radii.append(r)
        q = _number(path, ball["q"], "q") if "q" in ball else 1.0
        if q < 0:
            raise BadInput(f"{_where(path, ball['q'])}: q must not be negative")
        qs.append(q)
    return Balls(np.array(centers), np.array(radii), np.array(qs), density=density, threshold=threshold)


def run(args: argparse.Namespace) -> int:
    from sim.surface import extract
    from sim.surface.ply import write_ply

    balls = load_balls(args.balls)
    if args.method == "marching" and args.max_depth is not None:
        raise BadInput("--max-depth applies to --method octree only")
    if args.cube_size is None and not (args.method == "octree" and args.max_depth is not None):
        raise BadInput("--cube-size is required (or --method octree --max-depth D)")
    if args.cube_size is not None and not (math.isfinite(args.cube_size) and args.cube_size > 0):
        raise BadInput(f"--cube-size must be positive, got {args.cube_size}")
    if args.max_depth is not None and not 0 <= args.max_depth <= 16:
        raise BadInput(f"--max-depth must be from 0 to 16, got {args.max_depth}")
    try:
        mesh = extract(balls, args.cube_size, method=args.method, max_depth=args.max_depth)
    except ValueError as exc:
        raise BadInput(f"{args.balls}: {exc}") from None
    try:
        write_ply(args.output, mesh, comment=f"droplet-rig mesh {args.balls.name} method {args.method}")
    except OSError as exc:
        raise Failure(f"{args.output}: cannot write: {exc.strerror}") from None
    print(f"{args.output}: {len(mesh.vertices)} vertices, {len(mesh.triangles)} triangles, "
          f"area {mesh.area():.6g}, volume {mesh.volume():.6g}")
    return 0
