"""What the surface tests share: the workloads, mesh checks (closed, oriented, normals against
faces), independent NumPy references (a fine-grid volume, a lone ball's inside radius, a
full-grid marching-cubes count) and the cell flood of sim.surface.cells driven on the brick
flood's grid, for comparisons between the two kernels."""
from __future__ import annotations

import functools

import numpy as np

from sim.fields import Balls
from sim.fields.reference import field_reference, gradient_reference
from sim.surface import api, cells, tables
from sim.surface.args import SAG_TOLERANCE, field_args, world_reach

R_SURFACE = 0.5  # Wyvill, R = 1, q = 1, T0 = 0.5: the sphere's radius is exactly R / 2


def one_ball(center=(0.013, -0.021, 0.034)):
    return Balls(np.array([center]), np.ones(1), np.ones(1), density="wyvill", threshold=0.5)


def two_balls():
    return Balls(np.array([[0.0, 0, 0], [0.8, 0, 0]]), np.ones(2), np.ones(2))


def twenty_balls():
    rng = np.random.default_rng(2012)
    return Balls(rng.uniform([0, 0, 0], [3, 3, 1], (20, 3)), np.ones(20), np.ones(20))


WORKLOADS = {"one_ball": one_ball, "two_balls": two_balls, "twenty_balls": twenty_balls}

# found by hypothesis: a coarse Blinn surface where one loop's centre vertex, moved along the
# loop's mean normal, stays about h from the surface (centres, radii, q, density, T0, h)
BENT_LOOP = ([(-0.28125, -0.1796875, -0.125), (1.0, -1.125, 0.0), (-1.0625, 0.046875, 0.0),
              (0.25, -1.0, -0.9765625), (0.0, 0.0, 1.0), (0.0, 0.0, 1.0)],
             [0.875, 1.359375, 1.375, 0.796875, 1.0, 0.5],
             [0.96875, 0.9375, 1.11328125, 1.0, 1.0, 1.0], "blinn", 0.5, 0.2)


def edge_report(mesh):
    """(undirected edges not in exactly two triangles, directed edges used twice or unmatched)."""
    t = mesh.triangles.astype(np.int64)
    directed = np.concatenate([t[:, [0, 1]], t[:, [1, 2]], t[:, [2, 0]]])
    n = int(t.max()) + 1 if len(t) else 1
    code = directed[:, 0] * n + directed[:, 1]
    reverse = directed[:, 1] * n + directed[:, 0]
    _, counts = np.unique(code, return_counts=True)
    doubled = int((counts > 1).sum())
    unmatched = int((~np.isin(reverse, code)).sum())
    und = np.sort(directed, axis=1)
    _, ucounts = np.unique(und[:, 0] * n + und[:, 1], return_counts=True)
    return int((ucounts != 2).sum()), doubled + unmatched


def assert_closed(mesh):
    """Each edge in exactly two triangles, used once in each direction (consistent orientation)."""
    bad_count, bad_direction = edge_report(mesh)
    assert len(mesh.triangles) > 0
    assert bad_count == 0, f"{bad_count} edges not shared by exactly two triangles"
    assert bad_direction == 0, f"{bad_direction} directed edges break consistent orientation"


def vertex_face_normal_agreement(mesh):
    """Per vertex: the dot of its normal with the area-weighted normal of its triangles (unit)."""
    v = mesh.vertices.astype(np.float64)
    t = mesh.triangles.astype(np.int64)
    fn = np.cross(v[t[:, 1]] - v[t[:, 0]], v[t[:, 2]] - v[t[:, 0]])
    acc = np.zeros_like(v)
    for c in range(3):
        np.add.at(acc, t[:, c], fn)
    length = np.linalg.norm(acc, axis=1)
    ok = length > 0
    return np.einsum("ij,ij->i", acc[ok] / length[ok, None], mesh.normals[ok].astype(np.float64))


def fine_grid_volume(balls, spacing, lo, hi):
    """Volume of {f > T0} from the NumPy reference field on a grid: each voxel counts its filled
    fraction clamp(1/2 + d / spacing, 0, 1) with d = (f - T0) / |grad f| (second-order)."""
    axes = [np.arange(lo[a] + spacing / 2, hi[a], spacing) for a in range(3)]
    total = 0.0
    X, Y = np.meshgrid(axes[0], axes[1], indexing="ij")
    for z in axes[2]:
        pts = np.column_stack([X.ravel(), Y.ravel(), np.full(X.size, z)])
        f = field_reference(balls, pts) - balls.threshold
        near = np.abs(f) < 0.5
        frac = (f > 0).astype(np.float64)
        g = np.linalg.norm(gradient_reference(balls, pts[near]), axis=1)
        d = np.where(g > 0, f[near] / np.maximum(g, 1e-300), np.sign(f[near]) * spacing)
        frac[near] = np.clip(0.5 + d / spacing, 0.0, 1.0)
        total += frac.sum()
    return total * spacing**3


@functools.cache
def reference_volume(workload: str) -> float:
    """fine_grid_volume of WORKLOADS[workload] (spacing 0.025, the centres' box grown by 1),
    computed once per test process: it depends on the balls only."""
    balls = WORKLOADS[workload]()
    lo = balls.centers.min(axis=0) - 1.0
    hi = balls.centers.max(axis=0) + 1.0
    return fine_grid_volume(balls, 0.025, lo, hi)


def inside_radius(ball: Balls) -> float:
    """Radius (m) out to which a lone ball at the origin is inside (field > T0), by the NumPy
    reference on a fine radial profile (0 when its centre is not inside)."""
    r = np.linspace(0.0, 3.0 * float(ball.radii[0]), 30001)
    inside = field_reference(ball, np.stack([r, np.zeros_like(r), np.zeros_like(r)], axis=1)) > ball.threshold
    return float(r[np.argmin(inside)]) if inside[0] else 0.0


def full_grid_counts(balls, h, ranges):
    """The vertices (crossed grid edges) and triangles (the case table's, no centre vertices) of
    marching cubes over the full grid h * (i, j, k), i, j, k over `ranges` (three index arrays),
    counted by NumPy from the reference field."""
    I, J, K = np.meshgrid(*ranges, indexing="ij")
    pts = np.column_stack([I.ravel(), J.ravel(), K.ravel()]) * h
    inside = (field_reference(balls, pts) > balls.threshold).reshape(I.shape)
    crossings = sum(int((np.diff(inside, axis=a) != 0).sum()) for a in range(3))
    case = np.zeros(np.array(I.shape) - 1, np.int64)
    for c in range(8):
        dx, dy, dz = c & 1, (c >> 1) & 1, c >> 2
        case |= inside[dx:dx + case.shape[0], dy:dy + case.shape[1], dz:dz + case.shape[2]].astype(np.int64) << c
    triangles = 0
    for row in tables.LOOP_TABLE[case.ravel()]:
        pos = 1
        for _ in range(row[0]):
            triangles += int(row[pos]) - 2
            pos += row[pos] + 1
    return crossings, triangles


def cell_flood_mesh(balls, h, transform=None, sag_tolerance=SAG_TOLERANCE):
    """The cell flood of sim.surface.cells (the octree's) on the brick flood's grid h * (i, j, k),
    seeded here: each cell holding a sign change (by the NumPy reference field) on the axis lines
    through the grid corner nearest a ball centre, across its support."""
    fa = field_args(balls, transform, np.zeros(3), h, sag_tolerance)
    centers, reach = world_reach(balls, transform)
    ws = api.new_workspace_for(balls, h, reach)
    for centre, r in zip(centers, reach):
        nearest = np.floor(np.asarray(centre) / h + 0.5).astype(np.int64)
        n = int(r / h) + 2
        for axis in range(3):
            idx = np.tile(nearest, (2 * n + 1, 1))
            idx[:, axis] += np.arange(-n, n + 1)
            pts = idx * h
            if transform is not None:
                pts = transform.apply(pts)[0]
            inside = field_reference(balls, pts) > balls.threshold
            for t in np.nonzero(inside[1:] != inside[:-1])[0]:
                ws = cells.push(ws, int(idx[t, 0]), int(idx[t, 1]), int(idx[t, 2]))
    ws = cells.flood(ws, fa, tables.LOOP_TABLE, tables.EDGE_TABLE, tables.FACE_MASKS)
    return api._mesh(ws)


def triangle_keys(mesh):
    """Each triangle as the float32 bit patterns of its corners, rotated so the smallest comes
    first (orientation kept): meshes equal up to vertex order give equal sorted lists."""
    bits = mesh.vertices.view(np.uint32).astype(np.int64)
    key = (bits[:, 0] << 42) ^ (bits[:, 1] << 21) ^ bits[:, 2]
    t = key[mesh.triangles.astype(np.int64)]
    first = np.argmin(t, axis=1)
    rows = np.arange(len(t))[:, None]
    rolled = t[rows, (first[:, None] + np.arange(3)[None, :]) % 3]
    return sorted(map(tuple, rolled.tolist()))
