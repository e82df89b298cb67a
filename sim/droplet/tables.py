"""Per-density constants of the droplet: surface radius of one ball, two-ball volume table, the
unit sphere mesh for the thesis's normal search. Each is computed once per (density, threshold).

- surface ratio rho: one ball of influence radius R and q = 1 has its surface at rho R (Wyvill at
  T0 = 1/2: exactly 1/2).
- separation table: Following splits the droplet into two balls of q = 1/2 each; apart they
  enclose less than one ball (at d = R Wyvill's halves vanish). The volume of two balls at
  distance d, by axisymmetric integration (slices along the axis, the slice radius by bisection),
  gives the factor on R that keeps the volume, tabulated over d / R_rest.
"""
from __future__ import annotations

import math
from functools import lru_cache

import numpy as np
from numba import njit

from sim.fields.density import DENSITY_CODES, density

SEP_STEP = 0.01  # table step in d / R_rest
SEP_MAX = 1.5  # table end (d / R_rest); the following's max distance stays below it
BALL_Q = 0.5


@njit(cache=True)
def _field_two(kind: int, q: float, delta: float, x: float, rho: float) -> float:
    return q * density(kind, x * x + rho * rho) + q * density(kind, (x - delta) ** 2 + rho * rho)


@njit(cache=True)
def two_ball_volume(kind: int, q: float, threshold: float, delta: float, slices: int) -> float:
    """Volume enclosed by two balls (R = 1, q each) at distance delta, by slices along the axis."""
    x0, x1 = -1.0, delta + 1.0
    dx = (x1 - x0) / slices
    total = 0.0
    for i in range(slices):
        x = x0 + (i + 0.5) * dx
        if _field_two(kind, q, delta, x, 0.0) < threshold:
            continue
        lo, hi = 0.0, 1.5
        for _ in range(48):
            mid = 0.5 * (lo + hi)
            if _field_two(kind, q, delta, x, mid) >= threshold:
                lo = mid
            else:
                hi = mid
        total += math.pi * lo * lo * dx
    return total


@lru_cache(maxsize=None)
def surface_ratio(density_name: str, threshold: float) -> float:
    """rho: the surface of one ball (q = 1) lies at rho R. Raises if q = 1 stays below threshold."""
    kind = DENSITY_CODES[density_name]
    if density(kind, 0.0) < threshold:
        raise ValueError(f"a ball of q = 1 has no surface at threshold {threshold} ({density_name})")
    lo, hi = 0.0, 3.0
    for _ in range(80):
        mid = 0.5 * (lo + hi)
        if density(kind, mid * mid) >= threshold:
            lo = mid
        else:
            hi = mid
    return 0.5 * (lo + hi)


@lru_cache(maxsize=None)
def separation_table(density_name: str, threshold: float) -> np.ndarray:
    """Factor on R (>= 1) keeping the two-ball volume, sampled at d / R_rest = 0, SEP_STEP, ...

    For a wanted distance u = d / R_rest the balls get R = R_rest s with delta = d / R = u / s
    and V(delta) R^3 = V(0) R_rest^3, i.e. s = (V(0) / V(delta))^(1/3); solved by tabulating
    u(delta) = delta s(delta) and inverting it (monotonic while the pair stays one body).
    """
    kind = DENSITY_CODES[density_name]
    v0 = two_ball_volume(kind, BALL_Q, threshold, 0.0, 1200)
    deltas = np.linspace(0.0, 1.0, 401)
    s = np.array([(v0 / max(two_ball_volume(kind, BALL_Q, threshold, float(d), 1200), 1e-12)) ** (1 / 3) for d in deltas])
    u = deltas * s
    ok = np.concatenate([[True], np.diff(u) > 0])
    last = int(np.argmin(ok)) if not ok.all() else len(u)
    u, s = u[:last], s[:last]
    grid = np.arange(0.0, SEP_MAX + 1e-12, SEP_STEP)
    return np.interp(grid, u, s)


@lru_cache(maxsize=None)
def unit_sphere_mesh(density_name: str, threshold: float, cells_per_radius: int = 8):
    """The droplet's resting metaball sphere of radius 1 m, extracted (for the normal search)."""
    from sim.fields import Balls
    from sim.surface import extract

    rho = surface_ratio(density_name, threshold)
    balls = Balls(np.zeros((1, 3)), np.array([1.0 / rho]), np.array([1.0]), density=density_name, threshold=threshold)
    m = extract(balls, 1.0 / cells_per_radius)
    return (np.ascontiguousarray(m.vertices, dtype=np.float64), np.ascontiguousarray(m.normals, dtype=np.float64))
