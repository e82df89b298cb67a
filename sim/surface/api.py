"""`extract`: the Python front of the extractors (argument checks, workspaces, the Mesh): the brick
flood (method "marching", alias "bricks": sim.surface.regions over sim.surface.bricks) and the
octree (method "octree": sim.surface.octree over the cell flood of sim.surface.cells)."""
from __future__ import annotations

import math

import numpy as np

from sim.fields import Balls
from sim.mesh import Mesh
from sim.surface import cells, tables
from sim.surface.args import COORD_LIMIT, ExtractStats, check_range, field_args, world_reach
from sim.surface.cells import WS_COUNTERS, WS_NORMS, WS_TRIS, WS_VERTS
from sim.surface.transform import KIND_IDENTITY, PointTransform

# "marching" (alias "bricks") is the brick flood of sim.surface.bricks
METHODS = ("marching", "octree", "bricks")


def _extent(balls: Balls, transform: PointTransform | None):
    """World-space centres, support radii, the supports' box (lo, hi) and its largest absolute
    coordinate (a float) in m; cached on the balls when there is no transform (per-frame calls
    then cost no NumPy reductions)."""
    if transform is None or transform.kind == KIND_IDENTITY:
        got = balls._cache.get("extent")
        if got is not None:
            return got
    centers, reach = world_reach(balls, transform)
    lo, hi = (centers - reach[:, None]).min(axis=0), (centers + reach[:, None]).max(axis=0)
    got = (centers, reach, lo, hi, float(max(np.abs(lo).max(), np.abs(hi).max())))
    if transform is None or transform.kind == KIND_IDENTITY:
        balls._cache["extent"] = got
    return got


def new_workspace_for(balls: Balls, h: float, reach: np.ndarray):
    """A cell-flood workspace sized from the balls' surfaces (an estimate; it grows if short)."""
    # The summed sphere areas (overlapping balls share surface, so this is on the high side:
    # growing the buffers later costs more than the untouched capacity).
    area = float(np.sum(4.0 * math.pi * (0.6 * reach) ** 2))
    cells_est = area / (h * h)
    return cells.new_workspace(int(1.1 * cells_est), int(1.05 * cells_est), int(2.1 * cells_est))


def _mesh(ws) -> Mesh:
    """The mesh of a cell-flood workspace."""
    cnt = ws[WS_COUNTERS]
    nv, nt = int(cnt[cells.N_VERTS]), int(cnt[cells.N_TRIS])
    # views, not copies: the spare capacity is counted in ExtractStats.work_bytes
    return Mesh(ws[WS_VERTS][:nv], ws[WS_NORMS][:nv], ws[WS_TRIS][:nt])


def extract_with_stats(balls: Balls, cube_size: float, method: str = "marching",
                       max_depth: int | None = None,
                       transform: PointTransform | None = None,
                       threads: int | None = None) -> tuple[Mesh, ExtractStats]:
    """Like `extract`, also returning what the extraction used (ExtractStats)."""
    if method not in METHODS:
        raise ValueError(f"method must be one of {METHODS}, got {method!r}")
    if not (cube_size is not None and math.isfinite(cube_size) and cube_size > 0) and max_depth is None:
        raise ValueError(f"cube size must be positive, got {cube_size!r}")
    if max_depth is not None and not (isinstance(max_depth, (int, np.integer)) and 0 <= max_depth <= 16):
        raise ValueError(f"max depth must be an integer from 0 to 16, got {max_depth!r}")
    if len(balls) == 0:
        return Mesh.empty(), ExtractStats(0, 0, 0)
    centers, reach, lo, hi, far = _extent(balls, transform)
    if method in ("marching", "bricks"):
        from sim.surface.regions import extract_bricks

        h = float(cube_size)
        if not far / h <= COORD_LIMIT - 8:  # the origin is 0: check_range raises with the numbers
            check_range(lo, hi, (0.0, 0.0, 0.0), h)
        return extract_bricks(balls, h, transform, reach, threads=threads)
    from sim.surface.octree import octree_extract, root_cube

    origin, size, depth = root_cube(lo, hi, cube_size, max_depth)
    h = size / (1 << depth)
    fa = field_args(balls, transform, origin, h)
    ws = new_workspace_for(balls, h, reach)
    ws = octree_extract(ws, fa, tables.LOOP_TABLE, tables.EDGE_TABLE, tables.FACE_MASKS, depth)
    idx = balls.index()
    cnt = ws[WS_COUNTERS]
    stats = ExtractStats(int(cnt[cells.EVALS]), int(cnt[cells.N_PAGES]) * cells.PAGE,
                         cells.workspace_bytes(ws) + idx.starts.nbytes + idx.items.nbytes)
    return _mesh(ws), stats


def extract(balls: Balls, cube_size: float, method: str = "marching", max_depth: int | None = None,
            transform: PointTransform | None = None, threads: int | None = None) -> Mesh:
    """Triangle mesh of the surface sum_i q_i f_i = T0 of `balls` (closed, outward normals).

    cube_size: marching-cube edge length h in m (marching), or the finest octree cube wanted when
    max_depth is None (octree: depth = smallest with root / 2^depth <= cube_size).
    max_depth: octree depth (the root cube spans the balls' supports). transform: evaluate the
    field at transform(p) (the droplet deformation), see sim.surface.transform. threads
    (marching only): 1, 2, or None for two threads on big surfaces when the machine has two cores
    (sim.surface.regions.PARALLEL_MIN_CELLS); the same surface either way.
    """
    return extract_with_stats(balls, cube_size, method, max_depth, transform, threads)[0]


def warm() -> None:
    """Compile (or load from the numba cache) every kernel that extract runs: the brick flood on
    one thread and on two (big surfaces use two by default), and the octree, each with and
    without a transform."""
    b = Balls(np.array([[0.0, 0.0, 0.0], [0.7, 0.0, 0.0]]), np.ones(2), np.ones(2))
    affine = PointTransform.affine(np.eye(3) * 1.1, (0.1, 0.0, 0.0))
    for transform in (None, affine):
        for threads in (1, 2):
            extract(b, 0.25, threads=threads, transform=transform)
        extract(b, 0.25, method="octree", transform=transform)
