"""Metaball density fields (thesis equations 1.1-1.5 and 2.2): `Balls`, `field`, `gradient`.

The kernels (numba, cache=True) cull balls through a coarse grid of candidate lists
(sim.fields.cull); `sim.fields.reference` holds the plain NumPy versions the tests compare to.
"""
from __future__ import annotations

import numpy as np

from sim.fields.kernel_cache import drop_stale_kernel_caches

drop_stale_kernel_caches()  # before any kernel is loaded (see sim.fields.kernel_cache)

from sim.fields.balls import Balls  # noqa: E402
from sim.fields.density import BLINN, DENSITY_CODES, MURAKAMI, NISHIMURA, WYVILL  # noqa: E402
from sim.fields.kernels import field_gradient_points, field_points  # noqa: E402

__all__ = ["Balls", "field", "gradient", "field_and_gradient", "warm", "DENSITY_CODES",
           "BLINN", "MURAKAMI", "NISHIMURA", "WYVILL"]


def _points(points) -> np.ndarray:
    return np.ascontiguousarray(np.asarray(points, dtype=np.float64).reshape(-1, 3))


def field(balls: Balls, points) -> np.ndarray:
    """Field sum_i q_i f_i (dimensionless) at points (m, 3) in m -> (m,)."""
    idx = balls.index()
    return field_points(balls.kind, balls.packed(), idx.meta, idx.dims, idx.starts, idx.items, _points(points))


def field_and_gradient(balls: Balls, points) -> tuple[np.ndarray, np.ndarray]:
    """Field (m,) and gradient (m, 3) in 1/m at points (m, 3) in m."""
    idx = balls.index()
    return field_gradient_points(balls.kind, balls.packed(), idx.meta, idx.dims, idx.starts, idx.items, _points(points))


def gradient(balls: Balls, points) -> np.ndarray:
    """Gradient of the field (m, 3) in 1/m at points (m, 3) in m."""
    return field_and_gradient(balls, points)[1]


def warm() -> None:
    """Compile (or load from the on-disk cache) every kernel of this package once."""
    p = np.zeros((2, 3))
    for name in DENSITY_CODES:
        b = Balls(np.zeros((1, 3)), np.ones(1), np.ones(1), density=name, threshold=0.5)
        field(b, p)
        field_and_gradient(b, p)
