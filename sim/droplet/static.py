"""Static droplets: resting where the scene puts them, sunk in by their surface's contact angle.

Each is one metaball: the cap sphere (radius r from the kept volume, eqs. 2.17-2.18) centred at
height -r cos(theta) over the contact plane (below it when theta < 90 degrees); its mesh is cut
at the plane (sim.contact.clip), so it shows, and holds, the cap.

Meshes at the default resolution (cube size a fixed fraction of the droplet's size) are scaled
copies of one another for the same contact angle and density, so `mesh()` extracts one cap of
radius 1 m per (density, threshold, contact angle) and scales, turns and moves it: 1000 droplets
cost a handful of extractions. An explicit cube size extracts that droplet on its own.
"""
from __future__ import annotations

import math
from functools import lru_cache

import numpy as np

from sim.contact.cap import sink_closed_form, sphere_volume
from sim.contact.search import lower_step_by_step, match_height
from sim.droplet.tables import surface_ratio, unit_sphere_mesh
from sim.fields import Balls
from sim.mesh import Mesh

CELLS_PER_RADIUS = 8
SINK_TOLERANCE = math.radians(2.0)
SINK_STEPS = 200


def rotation_z_to(normal) -> np.ndarray:
    """A rotation matrix (3, 3) taking +z to the unit normal (deterministic for every normal)."""
    n = np.asarray(normal, dtype=np.float64)
    n = n / np.linalg.norm(n)
    helper = np.array([1.0, 0.0, 0.0]) if abs(n[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    x = helper - np.dot(helper, n) * n
    x /= np.linalg.norm(x)
    y = np.cross(n, x)
    return np.stack([x, y, n], axis=1)


def sink_thesis(volume: float, radius: float, contact_angle: float, density: str, threshold: float):
    """The thesis's normal search and step-wise lowering on the resting unit mesh: (r, zc) m."""
    v, n = unit_sphere_mesh(density, threshold)
    up = np.array([0.0, 0.0, 1.0])
    tol = SINK_TOLERANCE
    height, count = match_height(v, n, np.zeros(3), up, contact_angle, tol)
    while count == 0 and tol < math.pi:
        tol *= 2.0
        height, count = match_height(v, n, np.zeros(3), up, contact_angle, tol)
    r, _h, zc, _ = lower_step_by_step(volume, radius, height, SINK_STEPS)
    return r, zc


@lru_cache(maxsize=64)
def _unit_cap_mesh(density: str, threshold: float, zc: float) -> Mesh:
    """The cap of a droplet whose cap sphere has radius 1 m and its centre zc (m) over the plane
    z = 0 (-cos of the contact angle for the closed form; what the sink-in found otherwise: the
    thesis's search stops at its own height, issue 16), resolution default."""
    from sim.contact.clip import clip_to_cap
    from sim.surface import extract

    rho = surface_ratio(density, threshold)
    balls = Balls(np.array([[0.0, 0.0, zc]]), np.array([1.0 / rho]), np.array([1.0]), density=density, threshold=threshold)
    h = min(1.0, 1.0 + zc)
    return clip_to_cap(extract(balls, h / CELLS_PER_RADIUS), np.zeros(3), np.array([0.0, 0.0, 1.0]))


class StaticDroplet:
    """A resting droplet: name, position (3,) m on its surface, radius (m, sphere of its volume),
    surface_normal (3,), contact_angle (rad); sunk in at construction."""

    def __init__(self, name: str, position, radius: float, surface_normal, contact_angle: float,
                 density: str = "wyvill", threshold: float = 0.5, sink_method: str = "closed"):
        if not (math.isfinite(radius) and radius > 0):
            raise ValueError(f"static droplet {name!r}: radius must be positive, got {radius!r}")
        self.name = name
        self.position = np.asarray(position, dtype=np.float64).reshape(3)
        self.radius = float(radius)
        n = np.asarray(surface_normal, dtype=np.float64).reshape(3)
        self.surface_normal = n / np.linalg.norm(n)
        self.contact_angle = float(contact_angle)
        self.density = density
        self.threshold = float(threshold)
        self.volume = sphere_volume(self.radius)
        if sink_method == "closed":
            r, _h, zc = sink_closed_form(self.volume, self.contact_angle)
        elif sink_method == "thesis":
            r, zc = sink_thesis(self.volume, self.radius, self.contact_angle, density, self.threshold)
        else:
            raise ValueError(f"sink_method must be 'closed' or 'thesis', got {sink_method!r}")
        self.cap_radius = float(r)
        self.cap_center_height = float(zc)
        self._rho = surface_ratio(density, self.threshold)
        self._meshes: dict = {}  # cube size (None: default) -> Mesh; a resting droplet never changes

    @property
    def ball_center(self) -> np.ndarray:
        """Centre (3,) m of the cap sphere's metaball."""
        return self.position + self.cap_center_height * self.surface_normal

    def contact_plane(self):
        """(point, normal) of the plane it rests on."""
        return self.position.copy(), self.surface_normal.copy()

    def balls(self) -> Balls:
        """Its one metaball (cap sphere radius over the density's surface ratio)."""
        return Balls(self.ball_center[None, :], np.array([self.cap_radius / self._rho]), np.array([1.0]),
                     density=self.density, threshold=self.threshold)

    def default_cube_size(self) -> float:
        """min(cap radius, cap height) / CELLS_PER_RADIUS (m)."""
        return min(self.cap_radius, self.cap_radius + self.cap_center_height) / CELLS_PER_RADIUS

    def mesh(self, cube_size=None) -> Mesh:
        """The visible cap (m): an instance of the unit cap at the default resolution, or
        extracted on its own at the given cube size. The same Mesh object each call (the viewer
        uploads it once)."""
        key = None if cube_size is None else float(cube_size)
        if key not in self._meshes:
            self._meshes[key] = self._make_mesh(key)
        return self._meshes[key]

    def _make_mesh(self, cube_size: float | None) -> Mesh:
        if cube_size is None:
            unit = _unit_cap_mesh(self.density, self.threshold, round(self.cap_center_height / self.cap_radius, 12))
            rot = rotation_z_to(self.surface_normal)
            v = (unit.vertices.astype(np.float64) * self.cap_radius) @ rot.T + self.position
            nrm = unit.normals.astype(np.float64) @ rot.T
            return Mesh(v.astype(np.float32), nrm.astype(np.float32), unit.triangles.copy())
        from sim.contact.clip import clip_to_cap
        from sim.surface import extract

        return clip_to_cap(extract(self.balls(), float(cube_size)), self.position, self.surface_normal)


def make_static_droplets(specs, scene, density: str = "wyvill", threshold: float = 0.5,
                         sink_method: str = "closed") -> list[StaticDroplet]:
    """StaticDroplets for the scene's specs, each on the top face of its solid (normal and contact
    angle of that solid)."""
    out = []
    for spec in specs:
        try:
            solid = scene.solid(spec.surface)
        except KeyError:
            raise ValueError(f"static droplet {spec.name!r} rests on unknown solid {spec.surface!r}") from None
        out.append(StaticDroplet(spec.name, spec.position, spec.radius, solid.top_normal(), solid.contact_angle,
                                 density=density, threshold=threshold, sink_method=sink_method))
    return out
