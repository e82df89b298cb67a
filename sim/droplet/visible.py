"""The visible droplet: its extracted surface kept out of the level's solids and holding its water.

The droplet's metaball surface is cut at its contact plane (sim.contact.clip). Two things the cut
alone does not give, and that `fit_visible` adds, on the mesh only (the world's state, and so
`state_hash()`, never depends on it):

- Other solids. At the foot of a ramp the ramp's plane runs on under the floor behind it, so the
  cap cut at that plane reaches into the floor; against a wall or a terrace's side the deformed
  droplet may reach into the wall. Each solid a vertex lies inside (deeper than CLIP_TOL of the
  radius) cuts the mesh at its face nearest to the deepest such vertex (up to MAX_CUTS faces).
- The water. The metaball shapes hold the droplet's volume only approximately: Yu's volume
  factor is exact for a whole sphere deformed about its centre, not for a cap deformed about its
  contact plane; two balls merging hold more than their sum while they overlap; a cut by a second
  solid takes water away. The mesh is scaled uniformly by (V_water / V_mesh)^(1/3) about a point
  on every cut plane (on the contact plane; on the line where two cut planes meet), so what lies
  on a cut plane stays on it and nothing crosses it. `Fit.scale` records how far that was; the
  invariants report it (sim.invariants, `volume_fix`) so that a shape model that drifts shows.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from sim.contact.clip import clip_to_cap
from sim.mesh import Mesh

CLIP_TOL = 1e-3  # of the droplet's radius: shallower is on the face
MAX_CUTS = 3
MIN_KEPT = 0.5  # a cut that would keep less than this share of the mesh's volume is not made
MAX_SCALE = 1.5  # a mesh this far off its water is left alone (a broken extraction, not a drift)


@dataclass(frozen=True)
class Fit:
    """What `fit_visible` did: the mesh, its volume before the scale (m^3), the linear scale."""

    mesh: Mesh
    raw_volume: float
    scale: float
    cuts: int


def _solids(scene):
    centers = np.array([s.center for s in scene.solids], dtype=np.float64).reshape(-1, 3)
    half = np.array([s.half_extents for s in scene.solids], dtype=np.float64).reshape(-1, 3)
    rot = np.array([s.rotation for s in scene.solids], dtype=np.float64).reshape(-1, 3, 3)
    return centers, half, rot


def deepest_face(scene, vertices, tol: float, center=None):
    """(point, outward normal) of the face that separates `center` (default: the vertices' mean)
    best from the solid the deepest vertex lies in (the face whose plane it is farthest outside
    of), or None when no vertex lies deeper than tol (m) inside any solid. (The face nearest to
    the deepest vertex would be wrong where a plank's end pokes into the droplet: its underside's
    plane would keep only what lies below it.)"""
    v = np.asarray(vertices, dtype=np.float64)
    if len(v) == 0 or not scene.solids:
        return None
    centers, half, rot = _solids(scene)
    lo, hi = v.min(axis=0), v.max(axis=0)
    c = v.mean(axis=0) if center is None else np.asarray(center, dtype=np.float64)
    best = tol
    face = None
    for k in range(len(centers)):
        b = float(np.linalg.norm(half[k]))
        if np.any(lo > centers[k] + b) or np.any(hi < centers[k] - b):
            continue
        local = (v - centers[k]) @ rot[k]
        gap = half[k] - np.abs(local)
        depth = gap.min(axis=1)
        i = int(np.argmax(depth))
        if depth[i] > best:
            best = float(depth[i])
            lc = (c - centers[k]) @ rot[k]
            out = np.abs(lc) - half[k]  # how far outside each pair of faces the centre lies
            axis = int(np.argmax(out))
            sign = 1.0 if lc[axis] >= 0.0 else -1.0
            n = rot[k][:, axis] * sign
            face = (centers[k] + n * half[k, axis], n)
    return face


def _anchor(planes, near) -> np.ndarray:
    """A point on every plane (least squares for two or more), nearest to `near`."""
    if not planes:
        return near
    # minimise |x - near|^2 subject to n_i . (x - p_i) = 0 (first two planes; a third is kept
    # by the scale only where it passes through the same line)
    ns = np.array([n for _p, n in planes[:2]])
    ds = np.array([float(n @ p) for p, n in planes[:2]])
    # x = near + N^T lam, N N^T lam = d - N near
    g = ns @ ns.T
    rhs = ds - ns @ near
    lam = np.linalg.lstsq(g, rhs, rcond=None)[0]
    return near + ns.T @ lam


def fit_visible(mesh: Mesh, scene, water: float, planes=(), radius: float | None = None) -> Fit:
    """Cut `mesh` (already cut at `planes`, [(point, normal)]) by the solids it reaches into and
    scale it to hold `water` (m^3); see the module docstring."""
    if len(mesh.triangles) == 0 or water <= 0.0:
        return Fit(mesh, 0.0, 1.0, 0)
    r = radius if radius is not None else (3.0 * water / (4.0 * math.pi)) ** (1.0 / 3.0)
    planes = [(np.asarray(p, dtype=np.float64), np.asarray(n, dtype=np.float64)) for p, n in planes]
    cuts = 0
    for _ in range(MAX_CUTS):
        face = deepest_face(scene, mesh.vertices, CLIP_TOL * r)
        if face is None:
            break
        cut = clip_to_cap(mesh, face[0], face[1])
        if len(cut.triangles) == 0 or cut.volume() < MIN_KEPT * mesh.volume():
            break  # not a face the droplet lies beyond: leave it (the invariants will show it)
        mesh = cut
        planes.append(face)
        cuts += 1
    raw = mesh.volume()
    if raw <= 0.0:
        return Fit(mesh, raw, 1.0, cuts)
    s = (water / raw) ** (1.0 / 3.0)
    if not (1.0 / MAX_SCALE < s < MAX_SCALE) or abs(s - 1.0) < 1e-12:
        return Fit(mesh, raw, 1.0, cuts)
    v = mesh.vertices.astype(np.float64)
    anchor = _anchor(planes, v.mean(axis=0))
    v = anchor + s * (v - anchor)
    out = Mesh(v.astype(np.float32), mesh.normals, mesh.triangles)
    return Fit(out, raw, float(s), cuts)
