"""Reading a level from YAML (`sim/scenes/*.yaml`) into a `sim.scene.Scene`.

Read by sim.yaml_reader (the project's one YAML reader); every error names the file and the line. Units in the file: metres,
degrees (converted to radians here). Format:

    name: thesis
    gravity: 9.80665                 # m/s^2 (optional)
    defaults: {contact_angle_deg: 90, friction: 0.03}
    droplet: {on: floor_4, at: [11, 2], radius: 0.5}   # start: centre one radius above that top
    solids:
      - {name: floor_1, kind: floor, min: [0, 0, -0.5], max: [20, 48, 0]}   # axis-aligned box
      - {name: ramp_a, kind: ramp, start: [14, 8, 3], heading_deg: 90, slope_deg: 10,
         length: 6, width: 2, thickness: 0.2}    # a plank: top face starts at `start`, mid-edge
      - {name: b, kind: border, center: [..], half_extents: [..], rotation_deg: [rx, ry, rz]}
    static_droplets:
      - {name: drop_a, on: floor_4, at: [16, 4], radius: 0.35}
      - {grid: {prefix: c, on: floor_4, origin: [1.5, 1.5], spacing: [1.4, 1.4], cols: 5,
         rows: 4, radius: 0.25}}
"""
from __future__ import annotations

import math
from importlib import resources
from pathlib import Path

import numpy as np

from sim.yaml_reader import Node, Reader, YamlInputError, read_file

MAX_COORD = 1e6          # metres: any coordinate or length of a level
MAX_GRID = 10000          # static droplets in one grid

DEFAULT_COLORS = {
    "floor": (0.55, 0.57, 0.60),
    "ramp": (0.75, 0.55, 0.30),
    "slide": (0.30, 0.55, 0.80),
    "border": (0.35, 0.30, 0.28),
}


class SceneError(YamlInputError):
    """A scene file that cannot be used; the message starts with `file:line:`."""


def _vec(reader: Reader, node: Node, what: str, n: int) -> np.ndarray:
    return np.array(reader.vector(node, what, n, minimum=-MAX_COORD, maximum=MAX_COORD), dtype=np.float64)


def _length(reader: Reader, node: Node, what: str) -> float:
    return float(reader.number(node, what, above=0, maximum=MAX_COORD))


def _rotation_xyz(rx: float, ry: float, rz: float) -> np.ndarray:
    """R = Rz(rz) Ry(ry) Rx(rx) for angles in radians; columns are the box axes in the world."""
    cx, sx, cy, sy, cz, sz = math.cos(rx), math.sin(rx), math.cos(ry), math.sin(ry), math.cos(rz), math.sin(rz)
    rot_x = np.array([[1, 0, 0], [0, cx, -sx], [0, sx, cx]])
    rot_y = np.array([[cy, 0, sy], [0, 1, 0], [-sy, 0, cy]])
    rot_z = np.array([[cz, -sz, 0], [sz, cz, 0], [0, 0, 1]])
    return rot_z @ rot_y @ rot_x


def plank(start: np.ndarray, heading: float, slope: float, length: float, width: float,
          thickness: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Box of an inclined plank (ramp or slide): (center, half_extents, rotation).

    start: midpoint of the top face's starting edge (m); heading: horizontal direction of travel
    (rad from +x toward +y); slope: rise angle (rad, negative descends); the box's x axis runs
    along the plank, its z axis is the top face's normal.
    """
    along = np.array([math.cos(heading) * math.cos(slope), math.sin(heading) * math.cos(slope), math.sin(slope)])
    across = np.array([-math.sin(heading), math.cos(heading), 0.0])
    normal = np.cross(along, across)
    rotation = np.column_stack([along, across, normal])
    half = np.array([0.5 * length, 0.5 * width, 0.5 * thickness])
    center = start + along * half[0] - normal * half[2]
    return center, half, rotation


def _top_height(reader: Reader, solids: dict, name_node: Node, name: str, xy: np.ndarray,
                what: str):
    """The solid named `name` and the point of its top face above (x, y)."""
    if name not in solids:
        raise reader.fail(name_node, f"{what}: no solid named {name!r}")
    solid = solids[name]
    n = solid.top_normal()
    if abs(n[2]) < 1e-6:
        raise reader.fail(name_node, f"{what}: solid {name!r} has a vertical top face")
    top_center = solid.center + n * solid.half_extents[2]
    z = top_center[2] - (n[0] * (xy[0] - top_center[0]) + n[1] * (xy[1] - top_center[1])) / n[2]
    point = np.array([xy[0], xy[1], z])
    local = solid.rotation.T @ (point - solid.center)
    if np.any(np.abs(local[:2]) > solid.half_extents[:2] + 1e-9):
        raise reader.fail(name_node, f"{what}: point ({xy[0]}, {xy[1]}) is not on the top of {name!r}")
    return solid, point


_SOLID_COMMON = ("name", "kind", "contact_angle_deg", "friction", "color")
_SOLID_SHAPES = {
    "min": ("min", "max"),
    "start": ("start", "heading_deg", "slope_deg", "length", "width", "thickness"),
    "center": ("center", "half_extents", "rotation_deg"),
}


def _solid(reader: Reader, node: Node, solids: dict, default_angle: float, default_friction: float):
    from sim.scene import SOLID_KINDS, Solid

    s = reader.mapping(node, "solid", required=("name",))
    solid_name = reader.text(s["name"], "solid name")
    if solid_name in solids:
        raise reader.fail(s["name"], f"solid name {solid_name!r} used twice")
    what = f"solid {solid_name!r}"
    shape = next((k for k in _SOLID_SHAPES if k in s or (k == "min" and "max" in s)), None)
    if shape is None:
        raise reader.fail(node, f"{what}: give min/max, start/heading_deg/slope_deg/length/width/thickness, "
                                "or center/half_extents")
    allowed = _SOLID_COMMON + _SOLID_SHAPES[shape]
    required = ("kind",) + (_SOLID_SHAPES[shape][:-1] if shape == "center" else _SOLID_SHAPES[shape])
    s = reader.mapping(node, what, allowed, required)
    kind = reader.text(s["kind"], "kind", SOLID_KINDS)
    if shape == "min":
        lo, hi = _vec(reader, s["min"], "min", 3), _vec(reader, s["max"], "max", 3)
        if np.any(hi <= lo):
            raise reader.fail(s["max"], f"{what}: max must exceed min on every axis")
        center, half, rotation = 0.5 * (lo + hi), 0.5 * (hi - lo), np.eye(3)
    elif shape == "start":
        center, half, rotation = plank(
            _vec(reader, s["start"], "start", 3),
            math.radians(reader.number(s["heading_deg"], "heading_deg", -360, 360)),
            math.radians(reader.number(s["slope_deg"], "slope_deg", -90, 90)),
            _length(reader, s["length"], "length"), _length(reader, s["width"], "width"),
            _length(reader, s["thickness"], "thickness"))
    else:
        center = _vec(reader, s["center"], "center", 3)
        half = np.array(reader.vector(s["half_extents"], "half_extents", 3, above=0, maximum=MAX_COORD))
        angles = (np.array(reader.vector(s["rotation_deg"], "rotation_deg", 3, minimum=-360, maximum=360))
                  if "rotation_deg" in s else np.zeros(3))
        rotation = _rotation_xyz(*np.radians(angles))
    angle = default_angle
    if "contact_angle_deg" in s:
        deg = reader.number(s["contact_angle_deg"], "contact_angle_deg")
        if not 0.0 < deg < 180.0:
            raise reader.fail(s["contact_angle_deg"], "contact_angle_deg must lie in (0, 180)")
        angle = math.radians(deg)
    friction = float(reader.number(s["friction"], "friction", 0, 10)) if "friction" in s else default_friction
    color = DEFAULT_COLORS[kind]
    if "color" in s:
        color = tuple(float(c) for c in reader.vector(s["color"], "color", 3, minimum=0, maximum=1))
    return Solid(solid_name, kind, center, half, rotation, angle, color, friction)


def parse_scene(text: str, source: str):
    """Build a Scene from YAML text; `source` names the file in errors and in Scene.source."""
    from sim.scene import Scene, StaticDropletSpec

    reader = Reader(source, SceneError)
    root = reader.root(text)
    if root is None:
        raise SceneError(f"{source}:1: the scene file is empty")
    top = reader.mapping(root, "scene", ("name", "gravity", "defaults", "droplet", "solids", "static_droplets"),
                         required=("name", "solids", "droplet"))
    name = reader.text(top["name"], "name")
    gravity = float(reader.number(top["gravity"], "gravity", above=0, maximum=1000)) if "gravity" in top else 9.80665
    default_angle, default_friction = math.radians(90.0), 0.03
    if "defaults" in top:
        d = reader.mapping(top["defaults"], "defaults", ("contact_angle_deg", "friction"))
        if "contact_angle_deg" in d:
            default_angle = math.radians(reader.number(d["contact_angle_deg"], "contact_angle_deg", above=0,
                                                       maximum=180))
        if "friction" in d:
            default_friction = float(reader.number(d["friction"], "friction", 0, 10))

    solids: dict = {}
    for node in reader.sequence(top["solids"], "solids"):
        solid = _solid(reader, node, solids, default_angle, default_friction)
        solids[solid.name] = solid

    d = reader.mapping(top["droplet"], "droplet", ("on", "at", "radius"), required=("on", "at", "radius"))
    radius = _length(reader, d["radius"], "droplet radius")
    solid, point = _top_height(reader, solids, d["on"], reader.text(d["on"], "on"), _vec(reader, d["at"], "at", 2),
                               "droplet")
    start = point + solid.top_normal() * radius

    statics: list = []
    seen: set = set()

    def add_static(name: str, name_node, on_node, xy: np.ndarray, r: float) -> None:
        if name in seen:
            raise reader.fail(name_node, f"static droplet name {name!r} used twice")
        seen.add(name)
        on = reader.text(on_node, "on")
        _, p = _top_height(reader, solids, on_node, on, xy, f"static droplet {name!r}")
        statics.append(StaticDropletSpec(name, p, r, on))

    for node in reader.sequence(top["static_droplets"], "static_droplets") if "static_droplets" in top else ():
        s = reader.mapping(node, "static droplet")
        if "grid" in s:
            reader.mapping(node, "static droplet grid", ("grid",))
            g = reader.mapping(s["grid"], "grid", ("prefix", "on", "origin", "spacing", "cols", "rows", "radius"),
                               required=("prefix", "on", "origin", "spacing", "cols", "rows", "radius"))
            prefix = reader.text(g["prefix"], "prefix")
            origin = _vec(reader, g["origin"], "origin", 2)
            spacing = _vec(reader, g["spacing"], "spacing", 2)
            cols = int(reader.number(g["cols"], "cols", 1, MAX_GRID, integer=True))
            rows = int(reader.number(g["rows"], "rows", 1, MAX_GRID, integer=True))
            if cols * rows > MAX_GRID:
                raise reader.fail(g["rows"], f"grid: cols x rows must be at most {MAX_GRID}, not {cols * rows}")
            r = _length(reader, g["radius"], "radius")
            for j in range(rows):
                for i in range(cols):
                    xy = origin + spacing * np.array([i, j], dtype=np.float64)
                    add_static(f"{prefix}{j * cols + i + 1:02d}", g["prefix"], g["on"], xy, r)
        else:
            s = reader.mapping(node, "static droplet", ("name", "on", "at", "radius"),
                               required=("name", "on", "at", "radius"))
            add_static(reader.text(s["name"], "name"), s["name"], s["on"], _vec(reader, s["at"], "at", 2),
                       _length(reader, s["radius"], "radius"))

    return Scene(name, tuple(solids.values()), tuple(statics), start, radius, gravity, source)


def scene_path(path_or_name: str | Path) -> Path:
    """A bundled scene's file for a bare name ("thesis"), else the path itself."""
    p = Path(path_or_name)
    if p.suffix == "" and len(p.parts) == 1:
        return Path(str(resources.files("sim.scenes") / f"{p.name}.yaml"))
    return p


def load_scene(path_or_name: str | Path):
    """Load a Scene from a file path or a bundled scene's name; SceneError names file and line."""
    path = scene_path(path_or_name)
    return parse_scene(read_file(path, "scene file", SceneError), str(path))
