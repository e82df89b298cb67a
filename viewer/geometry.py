"""Vertex data for the level (oriented boxes) and test shapes (icospheres), float32 for the GPU."""
from __future__ import annotations

import numpy as np

from sim.mesh import Mesh
from sim.scene import Scene, Solid

# Faces of the unit box: (normal axis, sign); corners listed counter-clockwise from outside.
_FACE_CORNERS = {
    (0, +1): [(1, -1, -1), (1, 1, -1), (1, 1, 1), (1, -1, 1)],
    (0, -1): [(-1, 1, -1), (-1, -1, -1), (-1, -1, 1), (-1, 1, 1)],
    (1, +1): [(1, 1, -1), (-1, 1, -1), (-1, 1, 1), (1, 1, 1)],
    (1, -1): [(-1, -1, -1), (1, -1, -1), (1, -1, 1), (-1, -1, 1)],
    (2, +1): [(-1, -1, 1), (1, -1, 1), (1, 1, 1), (-1, 1, 1)],
    (2, -1): [(-1, 1, -1), (1, 1, -1), (1, -1, -1), (-1, -1, -1)],
}

# Per-vertex layout of the level buffer: position (3), normal (3), colour (3), top-face flag (1).
LEVEL_FLOATS_PER_VERTEX = 10


def box_vertices(solid: Solid) -> np.ndarray:
    """Triangles of one solid as a flat (36, 10) float32 array: position, normal, colour, is_top."""
    rot = np.asarray(solid.rotation, dtype=np.float64)
    half = np.asarray(solid.half_extents, dtype=np.float64)
    center = np.asarray(solid.center, dtype=np.float64)
    rows = []
    for (axis, sign), corners in _FACE_CORNERS.items():
        normal_local = np.zeros(3)
        normal_local[axis] = sign
        normal = rot @ normal_local
        pts = [center + rot @ (np.array(c, dtype=np.float64) * half) for c in corners]
        is_top = 1.0 if (axis, sign) == (2, +1) else 0.0
        for i in (0, 1, 2, 0, 2, 3):
            rows.append([*pts[i], *normal, *solid.color, is_top])
    return np.asarray(rows, dtype=np.float32)


def level_vertices(scene: Scene) -> np.ndarray:
    """All solids of the scene as one (36 * n, 10) float32 triangle list."""
    if not scene.solids:
        return np.zeros((0, LEVEL_FLOATS_PER_VERTEX), np.float32)
    return np.concatenate([box_vertices(s) for s in scene.solids])


def scene_bounds(scene: Scene) -> tuple[np.ndarray, np.ndarray]:
    """Axis-aligned bounds (min (3,), max (3,)) of all solids and the start, metres."""
    pts = [np.asarray(scene.start, float)[None, :]] + [s.corners() for s in scene.solids]
    allp = np.concatenate(pts)
    return allp.min(axis=0), allp.max(axis=0)


def water_vertices(meshes: list[tuple[str, Mesh]]) -> tuple[np.ndarray, np.ndarray]:
    """Interleaved (n, 6) float32 position+normal array and (m, 3) uint32 indices of all meshes."""
    parts = [m for _name, m in meshes if len(m.triangles)]
    n_v = sum(len(m.vertices) for m in parts)
    n_t = sum(len(m.triangles) for m in parts)
    verts = np.empty((n_v, 6), np.float32)
    tris = np.empty((n_t, 3), np.uint32)
    v = t = 0
    for m in parts:
        nv, nt = len(m.vertices), len(m.triangles)
        verts[v:v + nv, :3] = m.vertices
        verts[v:v + nv, 3:] = m.normals
        np.add(m.triangles, np.uint32(v), out=tris[t:t + nt])
        v, t = v + nv, t + nt
    return verts, tris


def bounding_spheres(meshes: list[Mesh]) -> np.ndarray:
    """(k, 4) centre of the bounding box and half its largest extent (m) of each non-empty mesh."""
    parts = [m for m in meshes if len(m.vertices)]
    if not parts:
        return np.zeros((0, 4))
    allv = np.concatenate([m.vertices for m in parts]) if len(parts) > 1 else parts[0].vertices
    starts = np.cumsum([0] + [len(m.vertices) for m in parts[:-1]])
    lo = np.minimum.reduceat(allv, starts, axis=0).astype(np.float64)
    hi = np.maximum.reduceat(allv, starts, axis=0).astype(np.float64)
    return np.hstack([(lo + hi) / 2.0, (hi - lo).max(axis=1, keepdims=True) / 2.0])


def icosphere(subdivisions: int, radius: float = 1.0, center=(0.0, 0.0, 0.0)) -> Mesh:
    """Icosphere Mesh with 20 * 4**subdivisions triangles, counter-clockwise from outside."""
    t = (1.0 + 5.0**0.5) / 2.0
    v = [(-1, t, 0), (1, t, 0), (-1, -t, 0), (1, -t, 0), (0, -1, t), (0, 1, t), (0, -1, -t), (0, 1, -t),
         (t, 0, -1), (t, 0, 1), (-t, 0, -1), (-t, 0, 1)]
    f = [(0, 11, 5), (0, 5, 1), (0, 1, 7), (0, 7, 10), (0, 10, 11), (1, 5, 9), (5, 11, 4), (11, 10, 2),
         (10, 7, 6), (7, 1, 8), (3, 9, 4), (3, 4, 2), (3, 2, 6), (3, 6, 8), (3, 8, 9), (4, 9, 5),
         (2, 4, 11), (6, 2, 10), (8, 6, 7), (9, 8, 1)]
    verts = [np.array(p, float) / np.linalg.norm(p) for p in v]
    faces = f
    for _ in range(subdivisions):
        cache: dict[tuple[int, int], int] = {}

        def mid(a: int, b: int, cache: dict = cache) -> int:
            key = (min(a, b), max(a, b))
            if key not in cache:
                p = verts[a] + verts[b]
                verts.append(p / np.linalg.norm(p))
                cache[key] = len(verts) - 1
            return cache[key]

        new = []
        for a, b, c in faces:
            ab, bc, ca = mid(a, b), mid(b, c), mid(c, a)
            new += [(a, ab, ca), (b, bc, ab), (c, ca, bc), (ab, bc, ca)]
        faces = new
    unit = np.asarray(verts, dtype=np.float64)
    return Mesh((unit * radius + np.asarray(center, float)).astype(np.float32), unit.astype(np.float32),
                np.asarray(faces, dtype=np.uint32))
