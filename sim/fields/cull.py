"""Ball culling: a coarse uniform grid over the balls' supports listing, per cell, the balls
whose support reaches into that cell (grown by a margin), so that a field evaluation loops over
a handful of candidates instead of every ball.

The grid covers only the union of supports, so its size depends on the balls, not on the cube
size; points outside it have no candidates (the field there is 0 by construction). For a few
balls (WHOLE_MAX_BALLS), and for kernels that seldom evaluate through an index, the index is
one cell spanning all space that lists every ball (BallIndex.whole): the same field, without
the cost of building a grid.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache

import numpy as np
from numba import njit

from sim.fields.density import density, density_ds

MAX_CELLS = 1 << 18
# up to this many balls, Balls.index() is the one-cell index (BallIndex.whole): a field
# evaluation then tests each ball's distance, about what the grid's lists save at so few balls,
# and the index costs nothing to make instead of ~55 us (1 ball) for the grid
WHOLE_MAX_BALLS = 8


@njit(cache=True)
def _visit_cells(packed, origin, cell, dims, margin, counts, items, fill, write):
    """For every ball and every grid cell its grown support reaches: count, or write the ball."""
    ny, nz = dims[1], dims[2]
    for b in range(packed.shape[0]):
        reach = math.sqrt(packed[b, 5]) + margin
        lo0 = max(0, int(math.floor((packed[b, 0] - reach - origin[0]) / cell)))
        lo1 = max(0, int(math.floor((packed[b, 1] - reach - origin[1]) / cell)))
        lo2 = max(0, int(math.floor((packed[b, 2] - reach - origin[2]) / cell)))
        hi0 = min(dims[0] - 1, int(math.floor((packed[b, 0] + reach - origin[0]) / cell)))
        hi1 = min(dims[1] - 1, int(math.floor((packed[b, 1] + reach - origin[1]) / cell)))
        hi2 = min(dims[2] - 1, int(math.floor((packed[b, 2] + reach - origin[2]) / cell)))
        for ix in range(lo0, hi0 + 1):
            for iy in range(lo1, hi1 + 1):
                for iz in range(lo2, hi2 + 1):
                    d2 = _box_dist2(packed[b, 0], origin[0] + ix * cell, cell)
                    d2 += _box_dist2(packed[b, 1], origin[1] + iy * cell, cell)
                    d2 += _box_dist2(packed[b, 2], origin[2] + iz * cell, cell)
                    if d2 <= reach * reach:
                        c = (ix * ny + iy) * nz + iz
                        if write:
                            items[fill[c]] = b
                            fill[c] += 1
                        else:
                            counts[c] += 1


@njit(cache=True, inline="always")
def _box_dist2(v, x0, width):
    """Squared distance from coordinate v to the interval [x0, x0 + width]."""
    if v < x0:
        return (x0 - v) * (x0 - v)
    if v > x0 + width:
        return (v - x0 - width) * (v - x0 - width)
    return 0.0


@njit(cache=True)
def build_index(packed, origin, cell, dims, margin):
    """Fill the CSR candidate lists: returns starts (ncell + 1,) int32 and items int32."""
    ncell = dims[0] * dims[1] * dims[2]
    counts = np.zeros(ncell + 1, np.int32)
    none = np.zeros(0, np.int32)
    _visit_cells(packed, origin, cell, dims, margin, counts, none, none, False)
    total = 0
    for c in range(ncell):
        cnt = counts[c]
        counts[c] = total
        total += cnt
    counts[ncell] = total
    items = np.empty(total, np.int32)
    fill = counts[:-1].copy()
    _visit_cells(packed, origin, cell, dims, margin, counts, items, fill, True)
    return counts, items


@dataclass(frozen=True)
class BallIndex:
    """Candidate lists of a Balls: meta = [ox, oy, oz, 1/cell, cell, margin] (m), dims (3,) int64,
    starts (ncell + 1,) int32, items int32 (ball indices)."""

    meta: np.ndarray
    dims: np.ndarray
    starts: np.ndarray
    items: np.ndarray

    @staticmethod
    def build(balls) -> BallIndex:
        """Index the balls with cells of a quarter of the largest support radius (coarser if huge);
        the lists are grown by a margin of a quarter cell (the octree uses it for small cubes)."""
        packed = balls.packed()
        if len(packed) == 0:
            meta = np.array([0.0, 0.0, 0.0, 1.0, 1.0, 0.0])
            return BallIndex(meta, np.ones(3, np.int64), np.zeros(2, np.int32), np.zeros(0, np.int32))
        support = np.sqrt(packed[:, 5])
        cell = 0.25 * float(support.max())
        margin = 0.25 * cell
        lo = (packed[:, :3] - support[:, None]).min(axis=0) - margin
        hi = (packed[:, :3] + support[:, None]).max(axis=0) + margin
        extent = hi - lo
        while np.prod(np.ceil(extent / cell) + 1) > MAX_CELLS:
            cell *= 1.5
        dims = (np.ceil(extent / cell).astype(np.int64) + 1)
        starts, items = build_index(packed, lo, cell, dims, margin)
        meta = np.array([lo[0], lo[1], lo[2], 1.0 / cell, cell, margin])
        return BallIndex(meta, dims, starts, items)

    @staticmethod
    def whole(balls) -> BallIndex:
        """The index of one cell spanning all space (1/cell = 0: every point is in it) that
        lists every ball in order: a field evaluation through it sums the same balls, in the same
        order, as through build's grid, so the same bits (outside every support each ball adds
        nothing, where the grid has no cell). A margin of 0 tells the octree to test every ball
        itself. Shared between Balls of the same count (no kernel writes an index)."""
        return _whole_of(len(balls))


@lru_cache(maxsize=64)
def _whole_of(n: int) -> BallIndex:
    return BallIndex(np.array([0.0, 0.0, 0.0, 0.0, math.inf, 0.0]), np.ones(3, np.int64),
                     np.array([0, n], np.int32), np.arange(n, dtype=np.int32))


@njit(cache=True, inline="always")
def cell_of(meta, dims, x, y, z):
    """Index of the culling cell holding (x, y, z), or -1 outside the grid."""
    fx = (x - meta[0]) * meta[3]
    fy = (y - meta[1]) * meta[3]
    fz = (z - meta[2]) * meta[3]
    if fx < 0.0 or fy < 0.0 or fz < 0.0:
        return -1
    ix, iy, iz = int(fx), int(fy), int(fz)
    if ix >= dims[0] or iy >= dims[1] or iz >= dims[2]:
        return -1
    return (ix * dims[1] + iy) * dims[2] + iz


@njit(cache=True, inline="always")
def field_at(kind, packed, meta, dims, starts, items, x, y, z):
    """Field sum_i q_i f_i at (x, y, z) over the culled candidates (dimensionless)."""
    c = cell_of(meta, dims, x, y, z)
    if c < 0:
        return 0.0
    f = 0.0
    for t in range(starts[c], starts[c + 1]):
        b = items[t]
        dx = x - packed[b, 0]
        dy = y - packed[b, 1]
        dz = z - packed[b, 2]
        d2 = dx * dx + dy * dy + dz * dz
        if d2 < packed[b, 5]:
            f += packed[b, 4] * density(kind, d2 * packed[b, 3])
    return f


@njit(cache=True, inline="always")
def field_grad_at(kind, packed, meta, dims, starts, items, x, y, z):
    """Field and its gradient (1/m) at (x, y, z): returns (f, gx, gy, gz)."""
    c = cell_of(meta, dims, x, y, z)
    f = 0.0
    gx = 0.0
    gy = 0.0
    gz = 0.0
    if c < 0:
        return f, gx, gy, gz
    for t in range(starts[c], starts[c + 1]):
        b = items[t]
        dx = x - packed[b, 0]
        dy = y - packed[b, 1]
        dz = z - packed[b, 2]
        d2 = dx * dx + dy * dy + dz * dz
        if d2 < packed[b, 5]:
            inv = packed[b, 3]
            v, dv = density_ds(kind, d2 * inv)
            q = packed[b, 4]
            f += q * v
            k = 2.0 * q * dv * inv
            gx += k * dx
            gy += k * dy
            gz += k * dz
    return f, gx, gy, gz
