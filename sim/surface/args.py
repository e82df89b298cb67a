"""What the surface kernels take and give beside the mesh: the packed field arguments (`fa`) for
a set of balls, a transform, a grid origin and a cube size; the balls' reach through the
transform; the statistics of one extraction. Below sim.surface.api and sim.surface.regions,
which both use it.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from sim.fields import Balls
from sim.surface.transform import KIND_IDENTITY, PointTransform

# A loop of 4 or more crossings gets a centre vertex on the surface when its estimated sag
# exceeds this fraction of the cube size (see cells._needs_centre).
SAG_TOLERANCE = 0.04


@dataclass(frozen=True)
class ExtractStats:
    """What one extraction used: field evaluations, corner slots in its pages, and the bytes of
    its working buffers (block table, pages, queue, unused mesh-buffer capacity, ball index)."""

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
