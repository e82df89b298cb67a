"""Per-point transforms applied before the field is evaluated (the droplet deformation hook).

A `PointTransform` maps a world point p to the point T(p) where the metaball field is evaluated;
the extracted surface is {p : f(T(p)) = T0} and its normals are J^T grad f with J = dT/dp.

Kinds: IDENTITY (0), AFFINE (1: T(p) = A p + b, params = A row-major (9) then b (3)) and YU (2:
Yu's deformation, thesis section 2.2, implemented by the droplet code).

The YU map lives beside this module (`sim.surface.yu_transform`: numpy, numba and math only),
so the surface engine compiles it without importing the droplet code; `sim.shape` builds its
parameters. numba's cache does not notice edits of a called function in another file, so
sim.fields drops the cached kernels of sim.fields and sim.surface at import when any of their
sources changed (sim.fields.kernel_cache).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numba import njit

from sim.surface.yu_transform import yu_apply as _yu_apply

KIND_IDENTITY, KIND_AFFINE, KIND_YU = 0, 1, 2


@njit(cache=True, inline="always")
def apply(kind, params, x, y, z):
    """T(p) and its Jacobian: returns (X, Y, Z, j00, j01, j02, j10, j11, j12, j20, j21, j22)."""
    if kind == KIND_AFFINE:
        a = params
        return (a[0] * x + a[1] * y + a[2] * z + a[9],
                a[3] * x + a[4] * y + a[5] * z + a[10],
                a[6] * x + a[7] * y + a[8] * z + a[11],
                a[0], a[1], a[2], a[3], a[4], a[5], a[6], a[7], a[8])
    if kind == KIND_YU:
        return _yu_apply(params, x, y, z)
    return x, y, z, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0


@njit(cache=True)
def inverse_point(kind, params, tx, ty, tz):
    """World point p with T(p) = (tx, ty, tz), by Newton's method from p = target (m)."""
    x, y, z = tx, ty, tz
    if kind == KIND_IDENTITY:
        return x, y, z
    for _ in range(20):
        X, Y, Z, a, b, c, d, e, f, g, h, i = apply(kind, params, x, y, z)
        rx, ry, rz = X - tx, Y - ty, Z - tz
        det = a * (e * i - f * h) - b * (d * i - f * g) + c * (d * h - e * g)
        if det == 0.0:
            break
        dx = (rx * (e * i - f * h) - b * (ry * i - f * rz) + c * (ry * h - e * rz)) / det
        dy = (a * (ry * i - f * rz) - rx * (d * i - f * g) + c * (d * rz - ry * g)) / det
        dz = (a * (e * rz - ry * h) - b * (d * rz - ry * g) + rx * (d * h - e * g)) / det
        x -= dx
        y -= dy
        z -= dz
        if abs(dx) + abs(dy) + abs(dz) < 1e-13 * (1.0 + abs(x) + abs(y) + abs(z)):
            break
    return x, y, z


@njit(cache=True)
def apply_points(kind, params, points):
    """T(p) (m, 3) and Jacobians (m, 3, 3) for points (m, 3)."""
    out = np.empty_like(points)
    jac = np.empty((points.shape[0], 3, 3))
    for k in range(points.shape[0]):
        r = apply(kind, params, points[k, 0], points[k, 1], points[k, 2])
        out[k, 0], out[k, 1], out[k, 2] = r[0], r[1], r[2]
        for m in range(9):
            jac[k, m // 3, m % 3] = r[3 + m]
    return out, jac


@dataclass(frozen=True)
class PointTransform:
    """kind (KIND_*) and its float64 parameter vector; see the module docstring."""

    kind: int
    params: np.ndarray

    def __post_init__(self) -> None:
        p = np.ascontiguousarray(np.asarray(self.params, dtype=np.float64).ravel())
        object.__setattr__(self, "params", p)
        if self.kind == KIND_AFFINE and len(p) != 12:
            raise ValueError("an AFFINE transform needs 12 parameters (A row-major, then b)")
        if self.kind not in (KIND_IDENTITY, KIND_AFFINE, KIND_YU):
            raise ValueError(f"unknown transform kind {self.kind}")

    @staticmethod
    def identity() -> PointTransform:
        """T(p) = p."""
        return PointTransform(KIND_IDENTITY, np.zeros(1))

    @staticmethod
    def affine(matrix, offset=(0.0, 0.0, 0.0)) -> PointTransform:
        """T(p) = matrix @ p + offset (matrix (3, 3), offset (3,) in m)."""
        m = np.asarray(matrix, dtype=np.float64).reshape(3, 3)
        return PointTransform(KIND_AFFINE, np.concatenate([m.ravel(), np.asarray(offset, dtype=np.float64).ravel()]))

    def apply(self, points) -> tuple[np.ndarray, np.ndarray]:
        """T(p) (m, 3) and the Jacobians (m, 3, 3) at points (m, 3)."""
        return apply_points(self.kind, self.params, np.ascontiguousarray(np.asarray(points, dtype=np.float64).reshape(-1, 3)))

    def inverse(self, point) -> np.ndarray:
        """The world point that T maps onto `point` (3,), by Newton's method."""
        return np.array(inverse_point(self.kind, self.params, *map(float, point)))


__all__ = ["PointTransform", "KIND_IDENTITY", "KIND_AFFINE", "KIND_YU", "apply", "inverse_point"]
