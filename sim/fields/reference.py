"""Plain NumPy references of the density functions, the field and its gradient (for the tests).

Written from the thesis's equations 1.1-1.5 directly in r (not in s = (r/R)^2 as the kernels).
"""
from __future__ import annotations

import math

import numpy as np

BLINN_A = 4.0 * math.log(2.0)


def density_reference(kind: str, r: np.ndarray, R: float) -> np.ndarray:
    """f_i(r) of equations 1.2-1.5 for distances r (m) and influence radius R (m)."""
    x = np.asarray(r, dtype=np.float64) / R
    if kind == "wyvill":
        f = -4.0 / 9.0 * x**6 + 17.0 / 9.0 * x**4 - 22.0 / 9.0 * x**2 + 1.0
        return np.where(x < 1.0, f, 0.0)
    if kind == "murakami":
        return np.where(x < 1.0, (1.0 - x**2) ** 2, 0.0)
    if kind == "nishimura":  # Nishimura et al. 1985
        inner = 1.0 - 3.0 * x**2
        outer = 1.5 * (1.0 - x) ** 2
        return np.where(x <= 1.0 / 3.0, inner, np.where(x < 1.0, outer, 0.0))
    if kind == "nishimura_printed":  # thesis eq. 1.4 as printed
        inner = 1.0 - 3.0 * x**2
        outer = 1.5 * (1.0 - x**2)
        return np.where(x <= 1.0 / 3.0, inner, np.where(x < 1.0, outer, 0.0))
    if kind == "blinn":
        f = np.exp(-BLINN_A * x**2)
        return np.where(f > 1e-6, f, 0.0)
    raise ValueError(kind)


def density_derivative_reference(kind: str, r: np.ndarray, R: float) -> np.ndarray:
    """df_i/dr (1/m) by differentiating equations 1.2-1.5 in r."""
    x = np.asarray(r, dtype=np.float64) / R
    if kind == "wyvill":
        d = (-24.0 / 9.0 * x**5 + 68.0 / 9.0 * x**3 - 44.0 / 9.0 * x) / R
        return np.where(x < 1.0, d, 0.0)
    if kind == "murakami":
        return np.where(x < 1.0, -4.0 * x * (1.0 - x**2) / R, 0.0)
    if kind == "nishimura":
        return np.where(x <= 1.0 / 3.0, -6.0 * x / R, np.where(x < 1.0, -3.0 * (1.0 - x) / R, 0.0))
    if kind == "nishimura_printed":
        return np.where(x <= 1.0 / 3.0, -6.0 * x / R, np.where(x < 1.0, -3.0 * x / R, 0.0))
    if kind == "blinn":
        f = np.exp(-BLINN_A * x**2)
        return np.where(f > 1e-6, -2.0 * BLINN_A * x * f / R, 0.0)
    raise ValueError(kind)


def field_reference(balls, points: np.ndarray) -> np.ndarray:
    """sum_i q_i f_i(|p - c_i|) at each point (m, 3), looping over every ball."""
    points = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    f = np.zeros(len(points))
    for c, R, q in zip(balls.centers, balls.radii, balls.q):
        r = np.linalg.norm(points - c, axis=1)
        f += q * density_reference(balls.density, r, R)
    return f


def gradient_reference(balls, points: np.ndarray) -> np.ndarray:
    """Gradient (m, 3) in 1/m: sum_i q_i f_i'(r) (p - c_i) / r."""
    points = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    g = np.zeros((len(points), 3))
    for c, R, q in zip(balls.centers, balls.radii, balls.q):
        d = points - c
        r = np.linalg.norm(d, axis=1)
        safe = np.where(r > 0, r, 1.0)
        g += (q * density_derivative_reference(balls.density, r, R) / safe)[:, None] * d
    return g
