"""What water must do at every step, measured on a World's state (issue 16).

Four invariants, each a number (0 is perfect):

- `volume`: for each visible droplet mesh, |V_mesh / V_water - 1|, where V_water is the
  droplet's water (the moving droplet's own while it merges plus the static droplet it is
  merging with, whose ball is drawn inside its mesh);
- `mesh_depth`: the deepest visible vertex inside any solid, over the radius of the droplet it
  belongs to (the radius of the sphere of its water);
- `body_depth`: how far the physics sphere reaches into any solid, over its radius;
- `water`: |total water / total water at the start - 1| (moving droplet plus the static droplets
  still there; a static droplet being merged counts once).

`measure(world)` gives the four for the world's state now (`mesh` False skips the two that need
the surface extracted). `Monitor` keeps the worst of each over a run with the time it happened:
`Monitor.frame(world)` after each rendered frame, and, attached with `World.probe`, every stepped
substep for the body's penetration and the water. Targets (DESIGN.md, issue 16): volume 0.02,
mesh_depth 0.02, body_depth 0 (the sphere leaves a box within a substep, TOLERANCE_BODY allows
for rounding), water 1e-9.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

__all__ = ["TARGETS", "Measure", "MeshMemo", "Monitor", "body_depth", "mesh_depth", "measure", "total_water"]

TARGETS = {"volume": 0.02, "mesh_depth": 0.02, "body_depth": 1e-6, "water": 1e-9}
# a vertex this close to a face (relative to the droplet's radius) lies on it: the contact disc
# is cut exactly in the plane of the top face, in float32
ON_FACE = 1e-5


def _solid_arrays(scene):
    solids = scene.solids
    centers = np.array([s.center for s in solids], dtype=np.float64).reshape(-1, 3)
    half = np.array([s.half_extents for s in solids], dtype=np.float64).reshape(-1, 3)
    rot = np.array([s.rotation for s in solids], dtype=np.float64).reshape(-1, 3, 3)
    return centers, half, rot


def depth_in_solids(scene, points) -> tuple[float, int]:
    """(deepest penetration in m of any of the points (n, 3) into any solid, its solid index);
    0.0 and -1 when none is inside. Depth of a point in a box: its distance to the nearest face."""
    p = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    best, where = 0.0, -1
    if len(p) == 0:
        return best, where
    centers, half, rot = _solid_arrays(scene)
    lo, hi = p.min(axis=0), p.max(axis=0)
    for k in range(len(centers)):
        bound = float(np.linalg.norm(half[k]))
        if np.any(lo > centers[k] + bound) or np.any(hi < centers[k] - bound):
            continue
        local = (p - centers[k]) @ rot[k]
        gap = half[k] - np.abs(local)  # > 0 on every axis: inside
        d = gap.min(axis=1)
        m = float(d.max())
        if m > best:
            best, where = m, k
    return best, where


def body_depth(world) -> float:
    """Penetration (m) of the physics sphere into the deepest solid: radius minus the distance of
    its centre to the box (plus the depth of the centre when it is inside); 0 when clear."""
    body = world.body
    if len(body.centers) == 0:
        return 0.0
    c = body.state[0:3]
    h = float(body.state[6])
    local = np.einsum("kji,kj->ki", body.rot, c - body.centers)  # R^T (c - centre) per box
    q = np.clip(local, -body.half, body.half)
    dist = np.sqrt(((local - q) ** 2).sum(axis=1))
    inside = h + (body.half - np.abs(local)).min(axis=1)
    pen = np.where(dist > 0.0, h - dist, inside)
    return max(0.0, float(pen.max()))


def total_water(world) -> float:
    """The level's water (m^3): the moving droplet and every static droplet still in the level."""
    return float(world.droplet.volume + sum(s.volume for s in world.statics))


def _mesh_waters(world, cube_size=None):
    """[(name, mesh, water m^3)] of what is drawn."""
    out = []
    merging = world.droplet.merging_with
    for name, mesh in world.meshes(cube_size):
        if name == "droplet":
            water = world.droplet.volume
            if merging is not None:
                water += next(s.volume for s in world.statics if s.name == merging)
        else:
            water = next(s.volume for s in world.statics if s.name == name)
        out.append((name, mesh, water))
    return out


class MeshMemo:
    """The volume (m^3) and depth in the solids (m) of the meshes of one frame, kept for the next
    frame: the world hands out the same Mesh object for a static droplet every frame (the viewer
    uploads it once), so a run measures each static mesh once, not every frame. Holds only the
    meshes of the latest frame (`keep`)."""

    def __init__(self) -> None:
        self._seen: dict[int, dict] = {}  # id(mesh) -> {"mesh": the mesh, held so its id is not reused, ...}

    def _get(self, mesh, what: str, compute) -> float:
        entry = self._seen.get(id(mesh))
        if entry is None or entry["mesh"] is not mesh:
            entry = self._seen[id(mesh)] = {"mesh": mesh}
        if what not in entry:
            entry[what] = compute()
        return entry[what]

    def volume(self, mesh) -> float:
        """The mesh's enclosed volume (m^3)."""
        return self._get(mesh, "volume", mesh.volume)

    def depth(self, scene, mesh) -> float:
        """The deepest of the mesh's vertices inside any of the scene's solids (m)."""
        return self._get(mesh, "depth", lambda: depth_in_solids(scene, mesh.vertices)[0])

    def keep(self, meshes) -> None:
        """Forget every mesh but these."""
        ids = {id(m) for m in meshes}
        self._seen = {k: v for k, v in self._seen.items() if k in ids}


def mesh_depth(world, meshes=None, memo: MeshMemo | None = None) -> float:
    """Deepest visible vertex inside any solid, over the radius of its droplet's water.
    meshes: [(name, mesh, water m^3)] of what is drawn (None: the world's now)."""
    worst = 0.0
    memo = MeshMemo() if memo is None else memo
    for _name, mesh, water in meshes if meshes is not None else _mesh_waters(world):
        r = (3.0 * water / (4.0 * math.pi)) ** (1.0 / 3.0)
        d = memo.depth(world.scene, mesh)
        worst = max(worst, d / r - ON_FACE if d / r > ON_FACE else 0.0)
    return worst


@dataclass
class Measure:
    """The four invariants of one state (see the module docstring); None: not measured."""

    volume: float | None
    mesh_depth: float | None
    body_depth: float
    water: float
    worst_volume_name: str = ""


def measure(world, water0: float | None = None, mesh: bool = True, cube_size=None,
            memo: MeshMemo | None = None) -> Measure:
    """The invariants of the world's state now. water0: the level's water at the start (None:
    the water now, so `water` is 0). memo: the previous frame's mesh measures (Monitor's)."""
    water = total_water(world)
    w0 = water if water0 is None else water0
    body = body_depth(world) / world.body.radius
    if not mesh:
        return Measure(None, None, body, abs(water / w0 - 1.0))
    items = _mesh_waters(world, cube_size)
    memo = MeshMemo() if memo is None else memo
    memo.keep([m for _name, m, _w in items])
    vol, vol_name = 0.0, ""
    for name, m, w in items:
        e = abs(memo.volume(m) / w - 1.0)
        if e > vol:
            vol, vol_name = e, name
    return Measure(vol, mesh_depth(world, items, memo), body, abs(water / w0 - 1.0), vol_name)


@dataclass
class Worst:
    value: float = 0.0
    t_us: int | None = None
    where: str = ""


@dataclass
class Monitor:
    """The worst of each invariant over a run: `frame(world)` per rendered frame (all four),
    `substep(world)` per stepped substep (body and water; `World.probe = monitor.substep`).
    Also kept, without a target: `volume_raw`, the moving droplet's mesh volume error before
    sim.droplet.visible scaled it (how much the shape model itself is off)."""

    water0: float | None = None
    cube_size: float | None = None
    worst: dict = field(default_factory=lambda: {k: Worst() for k in (*TARGETS, "volume_raw")})
    frames: int = 0
    substeps: int = 0
    memo: MeshMemo = field(default_factory=MeshMemo, repr=False)

    def _keep(self, key: str, value: float, t_us, where: str = "") -> None:
        w = self.worst[key]
        if value > w.value:
            w.value, w.t_us, w.where = float(value), t_us, where

    def _start(self, world) -> None:
        if self.water0 is None:
            self.water0 = total_water(world)

    def substep(self, world) -> None:
        """Body penetration and water after one stepped substep."""
        self._start(world)
        self.substeps += 1
        t = world.sim_t_us
        self._keep("body_depth", body_depth(world) / world.body.radius, t, "body")
        self._keep("water", abs(total_water(world) / self.water0 - 1.0), t)

    def frame(self, world) -> Measure:
        """All four invariants of a rendered frame's state."""
        self._start(world)
        self.frames += 1
        m = measure(world, self.water0, cube_size=self.cube_size, memo=self.memo)
        t = world.sim_t_us
        self._keep("volume", m.volume, t, m.worst_volume_name)
        fit = getattr(world, "last_fit", None)
        if fit is not None and fit.raw_volume > 0:
            self._keep("volume_raw", abs(fit.scale ** -3 - 1.0), t, "droplet, before the fit")
        self._keep("mesh_depth", m.mesh_depth, t)
        self._keep("body_depth", m.body_depth, t, "body")
        self._keep("water", m.water, t)
        return m

    def failures(self) -> list[str]:
        """One line per invariant over its target."""
        return [line for key, line in zip(TARGETS, self.lines()) if self.worst[key].value > TARGETS[key]]

    def lines(self) -> list[str]:
        """One line per invariant: worst value, target, when (device time) and where."""
        names = {"volume": "visible volume / water - 1", "mesh_depth": "mesh depth in solids / radius",
                 "body_depth": "body depth in solids / radius", "water": "total water drift (relative)"}
        out = []
        for key, target in TARGETS.items():
            w = self.worst[key]
            when = "" if w.t_us is None else f" at {w.t_us / 1e6:.3f} s"
            where = f" ({w.where})" if w.where and w.where != "body" else ""
            flag = "ok" if w.value <= target else "OVER"
            out.append(f"{names[key]:32s} {w.value:10.3g}  target {target:g}  {flag}{when}{where}")
        w = self.worst["volume_raw"]
        if w.t_us is not None:
            out.append(f"{'(volume before the visible fit)':32s} {w.value:10.3g}  at {w.t_us / 1e6:.3f} s")
        return out
