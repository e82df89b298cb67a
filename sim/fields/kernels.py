"""numba kernels: the field and its gradient at many points (culled through the BallIndex)."""
from __future__ import annotations

import numpy as np
from numba import njit

from sim.fields.cull import field_at, field_grad_at


@njit(cache=True)
def field_points(kind, packed, meta, dims, starts, items, points):
    """Field value at each of the points (m, 3) m -> (m,) dimensionless."""
    out = np.empty(points.shape[0])
    for p in range(points.shape[0]):
        out[p] = field_at(kind, packed, meta, dims, starts, items, points[p, 0], points[p, 1], points[p, 2])
    return out


@njit(cache=True)
def field_gradient_points(kind, packed, meta, dims, starts, items, points):
    """Field value (m,) and gradient (m, 3) in 1/m at each of the points (m, 3) m."""
    f = np.empty(points.shape[0])
    g = np.empty((points.shape[0], 3))
    for p in range(points.shape[0]):
        v, gx, gy, gz = field_grad_at(kind, packed, meta, dims, starts, items, points[p, 0], points[p, 1], points[p, 2])
        f[p] = v
        g[p, 0] = gx
        g[p, 1] = gy
        g[p, 2] = gz
    return f, g
