"""A small level built in code: two floors joined by a ramp, a lower floor and a border.

Used by the viewer's tests and the render benchmark when no scene file is given, and as the
fallback level of `render_headless` demos. Metres, z up, the board frame.
"""
from __future__ import annotations

import math

import numpy as np

from sim.scene import Scene, Solid, StaticDropletSpec

DROPLET_RADIUS = 0.02  # m


def _rot_y(angle: float) -> np.ndarray:
    c, s = math.cos(angle), math.sin(angle)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def _solid(name, kind, center, half, rotation=None, color=(0.7, 0.7, 0.7), contact_deg=90.0) -> Solid:
    return Solid(name=name, kind=kind, center=np.asarray(center, float), half_extents=np.asarray(half, float),
                 rotation=np.eye(3) if rotation is None else rotation, contact_angle=math.radians(contact_deg),
                 color=color)


def sample_level() -> Scene:
    """Upper floor (sand), a ramp (orange) up to a ledge (teal), a lower floor (blue-grey), a border."""
    ramp_angle = math.radians(18.0)
    ramp_len = 0.16
    ramp_center_x = 0.05
    ramp_rise = math.sin(ramp_angle) * ramp_len
    solids = (
        _solid("floor_upper", "floor", (0.0, 0.0, 0.0), (0.20, 0.14, 0.01), color=(0.80, 0.68, 0.45)),
        _solid("ramp", "ramp", (ramp_center_x, 0.0, 0.01 + ramp_rise / 2.0 + 0.004),
               (ramp_len / 2.0, 0.05, 0.004), rotation=_rot_y(-ramp_angle), color=(0.90, 0.45, 0.15)),
        _solid("ledge", "floor", (0.20, 0.0, 0.01 + ramp_rise / 2.0 + 0.004), (0.06, 0.07, ramp_rise / 2.0 + 0.004),
               color=(0.20, 0.60, 0.55)),
        _solid("floor_lower", "floor", (0.05, 0.0, -0.12), (0.32, 0.22, 0.01), color=(0.45, 0.50, 0.62)),
        _solid("border_back", "border", (0.0, -0.15, 0.02), (0.20, 0.01, 0.02), color=(0.55, 0.52, 0.50)),
    )
    statics = (StaticDropletSpec("static_1", np.array([-0.08, -0.06, 0.01]), 0.012, "floor_upper"),)
    return Scene(name="sample", solids=solids, static_droplets=statics,
                 start=np.array([-0.12, 0.03, 0.01 + DROPLET_RADIUS]), droplet_radius=DROPLET_RADIUS,
                 source="viewer.sample_level")


def resting_drop(position: np.ndarray, radius: float, subdivisions: int = 3, flatten: float = 0.8):
    """An icosphere droplet of `radius` (m) flattened to `flatten` of its height, resting on the
    surface point `position` (scene z up): a stand-in shape where no metaball mesh is at hand."""
    from sim.mesh import Mesh
    from viewer.geometry import icosphere

    unit = icosphere(subdivisions)
    scale = np.array([1.0, 1.0, flatten])
    verts = unit.vertices.astype(np.float64) * radius * scale
    verts[:, 2] += radius * flatten
    normals = unit.normals.astype(np.float64) / scale
    normals /= np.linalg.norm(normals, axis=1, keepdims=True)
    return Mesh((verts + np.asarray(position, float)).astype(np.float32), normals.astype(np.float32), unit.triangles)


def sample_frame(scene: Scene | None = None, pitch: float = 0.0, roll: float = 0.0, subdivisions: int = 3,
                 position: np.ndarray | None = None, hud: dict | None = None):
    """A FrameState of `scene` (default: sample_level()) with icosphere droplets: the moving one with
    its centre at `position` (default scene.start), the statics resting where the scene puts them."""
    from viewer.frame import FrameState
    from viewer.transforms import gravity_from_pitch_roll

    scene = scene or sample_level()
    center = np.asarray(scene.start if position is None else position, float)
    r = scene.droplet_radius
    meshes = [("moving", resting_drop(center - np.array([0.0, 0.0, 0.8 * r]), r, subdivisions))]
    for spec in scene.static_droplets:
        meshes.append((spec.name, resting_drop(spec.position, spec.radius, max(subdivisions - 1, 1))))
    info = {"surface": {"method": f"icosphere {subdivisions}", "cube_size": None}, "source": "sample frame"}
    info.update(hud or {})
    return FrameState(scene, meshes, center, gravity_from_pitch_roll(pitch, roll), info)
