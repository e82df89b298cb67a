"""Reading a level from YAML (`sim/scenes/*.yaml`) into a `sim.scene.Scene`.

Every error names the file and the line (from the YAML node marks). Units in the file: metres,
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
import yaml

from sim.errors import SimInputError

DEFAULT_COLORS = {
    "floor": (0.55, 0.57, 0.60),
    "ramp": (0.75, 0.55, 0.30),
    "slide": (0.30, 0.55, 0.80),
    "border": (0.35, 0.30, 0.28),
}


class SceneError(SimInputError):
    """A scene file that cannot be used; the message starts with `file:line:`."""


class _Reader:
    """Walks composed YAML nodes, converting values and raising errors with file:line."""

    def __init__(self, source: str):
        self.source = source

    def fail(self, node: yaml.Node | None, message: str) -> SceneError:
        line = node.start_mark.line + 1 if node is not None else 1
        return SceneError(f"{self.source}:{line}: {message}")

    def mapping(self, node: yaml.Node, what: str) -> dict[str, tuple[yaml.Node, yaml.Node]]:
        if not isinstance(node, yaml.MappingNode):
            raise self.fail(node, f"{what} must be a mapping")
        out: dict[str, tuple[yaml.Node, yaml.Node]] = {}
        for key, value in node.value:
            if not isinstance(key, yaml.ScalarNode):
                raise self.fail(key, f"{what}: keys must be plain names")
            if key.value in out:
                raise self.fail(key, f"{what}: key {key.value!r} given twice")
            out[key.value] = (key, value)
        return out

    def check_keys(self, items: dict, allowed: set[str], node: yaml.Node, what: str) -> None:
        for name, (key, _) in items.items():
            if name not in allowed:
                raise self.fail(key, f"{what}: unknown key {name!r} (allowed: {', '.join(sorted(allowed))})")

    def sequence(self, node: yaml.Node, what: str) -> list[yaml.Node]:
        if not isinstance(node, yaml.SequenceNode):
            raise self.fail(node, f"{what} must be a list")
        return list(node.value)

    def scalar(self, node: yaml.Node, what: str):
        if not isinstance(node, yaml.ScalarNode):
            raise self.fail(node, f"{what} must be a single value")
        return yaml.SafeLoader("").construct_object(node, deep=True)

    def text(self, node: yaml.Node, what: str) -> str:
        value = self.scalar(node, what)
        if not isinstance(value, str) or not value:
            raise self.fail(node, f"{what} must be a non-empty name")
        return value

    def number(self, node: yaml.Node, what: str, positive: bool = False) -> float:
        value = self.scalar(node, what)
        if isinstance(value, str) and node.style is None:
            try:  # YAML 1.1 reads 1e-3 (no dot) as text
                value = float(value)
            except ValueError:
                pass
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
            raise self.fail(node, f"{what} must be a finite number, not {node.value!r}")
        if positive and value <= 0:
            raise self.fail(node, f"{what} must be positive, not {value}")
        return float(value)

    def integer(self, node: yaml.Node, what: str) -> int:
        value = self.scalar(node, what)
        if isinstance(value, bool) or not isinstance(value, int) or value < 1:
            raise self.fail(node, f"{what} must be a positive integer, not {node.value!r}")
        return value

    def vector(self, node: yaml.Node, what: str, n: int) -> np.ndarray:
        items = self.sequence(node, what)
        if len(items) != n:
            raise self.fail(node, f"{what} must have {n} numbers, not {len(items)}")
        return np.array([self.number(v, f"{what}[{i}]") for i, v in enumerate(items)], dtype=np.float64)

    def required(self, items: dict, key: str, node: yaml.Node, what: str) -> yaml.Node:
        if key not in items:
            raise self.fail(node, f"{what}: missing key {key!r}")
        return items[key][1]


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


def _top_height(reader: _Reader, solids: dict, name_node: yaml.Node, name: str, xy: np.ndarray,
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


def parse_scene(text: str, source: str):
    """Build a Scene from YAML text; `source` names the file in errors and in Scene.source."""
    from sim.scene import SOLID_KINDS, Scene, Solid, StaticDropletSpec

    reader = _Reader(source)
    try:
        root = yaml.compose(text)
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None) or getattr(exc, "context_mark", None)
        line = mark.line + 1 if mark is not None else 1
        problem = getattr(exc, "problem", None) or str(exc).splitlines()[0]
        raise SceneError(f"{source}:{line}: YAML syntax error: {problem}") from None
    if root is None:
        raise SceneError(f"{source}:1: the scene file is empty")
    top = reader.mapping(root, "scene")
    reader.check_keys(top, {"name", "gravity", "defaults", "droplet", "solids", "static_droplets"}, root, "scene")

    name = reader.text(reader.required(top, "name", root, "scene"), "name")
    gravity = reader.number(top["gravity"][1], "gravity", positive=True) if "gravity" in top else 9.80665
    default_angle, default_friction = math.radians(90.0), 0.03
    if "defaults" in top:
        d = reader.mapping(top["defaults"][1], "defaults")
        reader.check_keys(d, {"contact_angle_deg", "friction"}, top["defaults"][1], "defaults")
        if "contact_angle_deg" in d:
            default_angle = math.radians(reader.number(d["contact_angle_deg"][1], "contact_angle_deg"))
        if "friction" in d:
            default_friction = reader.number(d["friction"][1], "friction")

    solids: dict[str, Solid] = {}
    for node in reader.sequence(reader.required(top, "solids", root, "scene"), "solids"):
        s = reader.mapping(node, "solid")
        common = {"name", "kind", "contact_angle_deg", "friction", "color"}
        solid_name = reader.text(reader.required(s, "name", node, "solid"), "solid name")
        if solid_name in solids:
            raise reader.fail(s["name"][1], f"solid name {solid_name!r} used twice")
        kind_node = reader.required(s, "kind", node, f"solid {solid_name!r}")
        kind = reader.text(kind_node, "kind")
        if kind not in SOLID_KINDS:
            raise reader.fail(kind_node, f"kind must be one of {', '.join(SOLID_KINDS)}, not {kind!r}")
        what = f"solid {solid_name!r}"
        if "min" in s or "max" in s:
            reader.check_keys(s, common | {"min", "max"}, node, what)
            lo = reader.vector(reader.required(s, "min", node, what), "min", 3)
            hi = reader.vector(reader.required(s, "max", node, what), "max", 3)
            if np.any(hi <= lo):
                raise reader.fail(s["max"][1], f"{what}: max must exceed min on every axis")
            center, half, rotation = 0.5 * (lo + hi), 0.5 * (hi - lo), np.eye(3)
        elif "start" in s:
            reader.check_keys(s, common | {"start", "heading_deg", "slope_deg", "length", "width", "thickness"},
                              node, what)
            center, half, rotation = plank(
                reader.vector(s["start"][1], "start", 3),
                math.radians(reader.number(reader.required(s, "heading_deg", node, what), "heading_deg")),
                math.radians(reader.number(reader.required(s, "slope_deg", node, what), "slope_deg")),
                reader.number(reader.required(s, "length", node, what), "length", positive=True),
                reader.number(reader.required(s, "width", node, what), "width", positive=True),
                reader.number(reader.required(s, "thickness", node, what), "thickness", positive=True),
            )
        elif "center" in s:
            reader.check_keys(s, common | {"center", "half_extents", "rotation_deg"}, node, what)
            center = reader.vector(s["center"][1], "center", 3)
            half = reader.vector(reader.required(s, "half_extents", node, what), "half_extents", 3)
            if np.any(half <= 0):
                raise reader.fail(s["half_extents"][1], f"{what}: half_extents must be positive")
            angles = reader.vector(s["rotation_deg"][1], "rotation_deg", 3) if "rotation_deg" in s else np.zeros(3)
            rotation = _rotation_xyz(*np.radians(angles))
        else:
            raise reader.fail(node, f"{what}: give min/max, start/heading_deg/slope_deg/length/width/thickness, "
                                    "or center/half_extents")
        angle = default_angle
        if "contact_angle_deg" in s:
            deg = reader.number(s["contact_angle_deg"][1], "contact_angle_deg")
            if not 0.0 < deg < 180.0:
                raise reader.fail(s["contact_angle_deg"][1], "contact_angle_deg must lie in (0, 180)")
            angle = math.radians(deg)
        friction = reader.number(s["friction"][1], "friction") if "friction" in s else default_friction
        if friction < 0:
            raise reader.fail(s["friction"][1], "friction must not be negative")
        color = DEFAULT_COLORS[kind]
        if "color" in s:
            rgb = reader.vector(s["color"][1], "color", 3)
            if np.any(rgb < 0) or np.any(rgb > 1):
                raise reader.fail(s["color"][1], "color components must lie in [0, 1]")
            color = tuple(float(c) for c in rgb)
        solids[solid_name] = Solid(solid_name, kind, center, half, rotation, angle, color, friction)

    droplet_node = reader.required(top, "droplet", root, "scene")
    d = reader.mapping(droplet_node, "droplet")
    reader.check_keys(d, {"on", "at", "radius"}, droplet_node, "droplet")
    radius = reader.number(reader.required(d, "radius", droplet_node, "droplet"), "droplet radius", positive=True)
    on_node = reader.required(d, "on", droplet_node, "droplet")
    solid, point = _top_height(reader, solids, on_node, reader.text(on_node, "on"),
                               reader.vector(reader.required(d, "at", droplet_node, "droplet"), "at", 2), "droplet")
    start = point + solid.top_normal() * radius

    statics: list[StaticDropletSpec] = []
    seen: set[str] = set()

    def add_static(name: str, name_node, on_node, xy: np.ndarray, r: float) -> None:
        if name in seen:
            raise reader.fail(name_node, f"static droplet name {name!r} used twice")
        seen.add(name)
        on = reader.text(on_node, "on")
        _, p = _top_height(reader, solids, on_node, on, xy, f"static droplet {name!r}")
        statics.append(StaticDropletSpec(name, p, r, on))

    if "static_droplets" in top:
        for node in reader.sequence(top["static_droplets"][1], "static_droplets"):
            s = reader.mapping(node, "static droplet")
            if "grid" in s:
                reader.check_keys(s, {"grid"}, node, "static droplet grid")
                gnode = s["grid"][1]
                g = reader.mapping(gnode, "grid")
                reader.check_keys(g, {"prefix", "on", "origin", "spacing", "cols", "rows", "radius"}, gnode, "grid")
                prefix = reader.text(reader.required(g, "prefix", gnode, "grid"), "prefix")
                origin = reader.vector(reader.required(g, "origin", gnode, "grid"), "origin", 2)
                spacing = reader.vector(reader.required(g, "spacing", gnode, "grid"), "spacing", 2)
                cols = reader.integer(reader.required(g, "cols", gnode, "grid"), "cols")
                rows = reader.integer(reader.required(g, "rows", gnode, "grid"), "rows")
                r = reader.number(reader.required(g, "radius", gnode, "grid"), "radius", positive=True)
                on_node = reader.required(g, "on", gnode, "grid")
                for j in range(rows):
                    for i in range(cols):
                        xy = origin + spacing * np.array([i, j], dtype=np.float64)
                        add_static(f"{prefix}{j * cols + i + 1:02d}", g["prefix"][1], on_node, xy, r)
            else:
                reader.check_keys(s, {"name", "on", "at", "radius"}, node, "static droplet")
                name_node = reader.required(s, "name", node, "static droplet")
                add_static(
                    reader.text(name_node, "name"), name_node, reader.required(s, "on", node, "static droplet"),
                    reader.vector(reader.required(s, "at", node, "static droplet"), "at", 2),
                    reader.number(reader.required(s, "radius", node, "static droplet"), "radius", positive=True),
                )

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
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise SceneError(f"{path}: no such scene file") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise SceneError(f"{path}: cannot read the scene file ({exc})") from None
    return parse_scene(text, str(path))
