"""What the surface kernels take and give beside the mesh: the packed field arguments (`fa`) for
a set of balls, a transform, a grid origin and a cube size, and the names of its slots; the
balls' reach through the transform; the range check of a grid's corner keys; the statistics of
one extraction. Below sim.surface.api, sim.surface.regions and the kernels, which all use it.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from sim.fields import Balls
from sim.surface.transform import KIND_IDENTITY, PointTransform

# A loop of 4 or more crossings gets a centre vertex on the surface when its estimated sag
# exceeds this fraction of the cube size (see cells.sag_exceeds).
SAG_TOLERANCE = 0.04

# The slots of the field-argument tuple `fa` (field_args): density kind, packed balls (rows cx,
# cy, cz, 1/R^2, q, support^2), the culling index (meta, dims, starts, items:
# sim.fields.cull.BallIndex), threshold T0, transform kind and parameters, grid origin (m),
# cube size h (m), sag tolerance (fraction of h). The kernels index fa with these module
# constants, which numba reads as literals: the same code as fa[12]. `fa[:9]` is the field
# with its index and transform, as field_grad_world and friends take it.
(FA_KIND, FA_PACKED, FA_META, FA_DIMS, FA_STARTS, FA_ITEMS, FA_T0, FA_TKIND, FA_TPARAMS,
 FA_OX, FA_OY, FA_OZ, FA_H, FA_SAG) = range(14)

# corner indices are offset by 2^20 into 21 bits of a key (sim.surface.cells.pack)
COORD_LIMIT = (1 << 20) - 2


@dataclass(frozen=True)
class ExtractStats:
    """What one extraction used: field evaluations (corners included); grid corners (the brick
    flood: those evaluated; the octree's cell flood: the corner slots of its pages); the bytes
    of its working buffers beside the mesh (brick flood: brick and edge-line tables, face
    records, centre list, per-brick scratch, the two-thread join's tables; cell flood: corner
    pages, block table, queue; both: unused mesh-buffer capacity and the ball index)."""

    field_evals: int
    corners: int
    work_bytes: int


_NO_PARAMS = np.zeros(1)  # the kernels' transform parameters without a transform (never written)


def _transform_args(transform: PointTransform | None) -> tuple[int, np.ndarray]:
    if transform is None:
        return KIND_IDENTITY, _NO_PARAMS
    return int(transform.kind), transform.params


def field_args(balls: Balls, transform: PointTransform | None, origin, h: float,
               sag_tolerance: float = SAG_TOLERANCE, index=None) -> tuple:
    """The `fa` tuple of sim.surface.cells for these balls, transform, grid origin and cube size
    (with the balls' culling index, or `index`: a sim.fields.cull.BallIndex of the balls)."""
    idx = balls.index() if index is None else index
    tkind, tparams = _transform_args(transform)
    return (int(balls.kind), balls.packed(), idx.meta, idx.dims, idx.starts, idx.items,
            float(balls.threshold), tkind, tparams, float(origin[0]), float(origin[1]),
            float(origin[2]), float(h), float(sag_tolerance))


def world_reach(balls: Balls, transform: PointTransform | None) -> tuple[np.ndarray, np.ndarray]:
    """World-space centres (n, 3) and support radii (n,) of the balls, through the transform."""
    support = balls.support_radii()
    if transform is None or transform.kind == KIND_IDENTITY:
        return balls.centers, support
    centers = np.array([transform.inverse(c) for c in balls.centers])
    _, jac = transform.apply(centers)
    inv_norm = np.array([np.linalg.norm(np.linalg.inv(j), 2) for j in jac])
    return centers, support * inv_norm


def check_range(lo: np.ndarray, hi: np.ndarray, origin, h: float) -> None:
    """Refuse extents whose corner indices would not fit the 21-bit keys."""
    # six Python floats: this runs on every extraction, where NumPy reductions cost microseconds;
    # "not <=" also refuses NaN
    far = [abs(float(end[a]) - float(origin[a])) / h for end in (lo, hi) for a in range(3)]
    if not all(d <= COORD_LIMIT - 8 for d in far):
        raise ValueError(f"cube size {h} is too small for balls spanning {lo} .. {hi} "
                         f"(more than {COORD_LIMIT} cells from the origin)")
