"""Per-density constants of the droplet: surface radius of one ball, two-ball volume table, the
unit sphere mesh for the thesis's normal search. Each is computed once per (density, threshold).

- surface ratio rho: one ball of influence radius R and q = 1 has its surface at rho R (Wyvill at
  T0 = 1/2: exactly 1/2).
- following table: Following splits the droplet into two balls of q = 1/2 each; the factor on R
  that keeps its volume for a ball distance and a slope (see `following_table`).
"""
from __future__ import annotations

import math
from functools import cache

import numpy as np
from numba import njit

from sim.fields.density import DENSITY_CODES, density
from sim.surface.yu_transform import deform_local, extra_term

BALL_Q = 0.5
FOLLOW_SLOPE_STEP = math.radians(5.0)
FOLLOW_U_STEP = 0.05  # d / R_rest
FOLLOW_U_MAX = 1.2  # the Following's maximum distance stays below this
FOLLOW_POLAR = 32  # Gauss-Legendre nodes in the cosine to the forward axis
FOLLOW_AZIMUTHS = 12  # per quarter turn


@njit(cache=True)
def _field_two(kind: int, q: float, delta: float, x: float, rho: float) -> float:
    return q * density(kind, x * x + rho * rho) + q * density(kind, (x - delta) ** 2 + rho * rho)


@njit(cache=True)
def two_ball_volume(kind: int, q: float, threshold: float, delta: float, slices: int) -> float:
    """Volume enclosed by two balls (R = 1, q each) at distance delta, by slices along the axis
    (an independent check of `following_volume` at slope 0, used by the tests)."""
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


@cache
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


@njit(cache=True)
def _inside(kind: int, threshold: float, delta: float, rho: float, slope: float, extra: float, c: float,
            x: float, y: float, z: float) -> bool:
    """In local (side, up, forward) coordinates: lead ball at 0, trail at -delta forward (R = 1)."""
    d = deform_local(c * x, c * y, c * z, rho, slope, extra)
    f = BALL_Q * density(kind, d[0] * d[0] + d[1] * d[1] + d[2] * d[2])
    f += BALL_Q * density(kind, d[0] * d[0] + d[1] * d[1] + (d[2] + delta) ** 2)
    return f >= threshold


@njit(cache=True)
def _ray_length(kind: int, threshold: float, delta: float, rho: float, slope: float, extra: float, c: float,
                ux: float, uy: float, uz: float) -> float:
    """Distance from the lead's centre to the first surface crossing along a unit direction."""
    lo, hi, t = 0.0, 6.0, 0.05
    while t < 6.0:
        if not _inside(kind, threshold, delta, rho, slope, extra, c, t * ux, t * uy, t * uz):
            hi = t
            break
        lo = t
        t += 0.05
    for _ in range(30):
        mid = 0.5 * (lo + hi)
        if _inside(kind, threshold, delta, rho, slope, extra, c, mid * ux, mid * uy, mid * uz):
            lo = mid
        else:
            hi = mid
    return 0.5 * (lo + hi)


@njit(cache=True)
def following_volume(kind: int, threshold: float, delta: float, rho: float, slope: float, extra: float, c: float,
                     mu, weights, azimuths: int) -> float:
    """Volume of the Following droplet: balls (R = 1, q = 1/2) at 0 and at -delta forward, seen
    through Yu's map (radius rho, volume scale c); V = integral of t^3 / 3 over directions.

    Directions: Gauss-Legendre nodes mu (weights) in the cosine to the forward axis, where the
    tail lies, times the midpoint rule in azimuth over a quarter turn (the shape is mirror
    symmetric in side and in up).
    """
    total = 0.0
    dphi = 0.5 * math.pi / azimuths
    for i in range(mu.shape[0]):
        uz = mu[i]
        rxy = math.sqrt(max(0.0, 1.0 - uz * uz))
        for j in range(azimuths):
            phi = (j + 0.5) * dphi
            r = _ray_length(kind, threshold, delta, rho, slope, extra, c, rxy * math.cos(phi), rxy * math.sin(phi), uz)
            total += weights[i] * dphi * r * r * r / 3.0
    return 4.0 * total


@cache
def following_table(density_name: str, threshold: float) -> np.ndarray:
    """Factor s on the balls' R (and Yu's radius) that keeps the Following droplet's volume,
    at slopes 0, FOLLOW_SLOPE_STEP, ... 90 deg (rows) and u = d / R_rest = 0, FOLLOW_U_STEP, ...
    (columns); d the distance of the two balls.

    Two balls of q = 1/2 enclose less than one ball once apart (Wyvill's halves vanish at
    d = R), and Yu's map changes that further. The droplet is homogeneous in R (with Yu's radius
    rho R and d scaled alike), so V(R, d) = R^3 v(d / R): s = (V_sphere / v(delta))^(1/3) at
    delta = u / s, tabulated over delta and inverted (u(delta) rises while the pair is one body).
    About 0.3 s once per process and (density, threshold).
    """
    from sim.shape.deform import volume_scale

    kind = DENSITY_CODES[density_name]
    rho = surface_ratio(density_name, threshold)
    sphere = 4.0 / 3.0 * math.pi * rho**3
    slopes = np.arange(0.0, math.pi / 2 + 1e-12, FOLLOW_SLOPE_STEP)
    grid = np.arange(0.0, FOLLOW_U_MAX + 1e-12, FOLLOW_U_STEP)
    deltas = np.linspace(0.0, 1.0, 11)
    mu, w = np.polynomial.legendre.leggauss(FOLLOW_POLAR)
    table = np.empty((len(slopes), len(grid)))
    for i, slope in enumerate(slopes):
        e, c = extra_term(float(slope)), volume_scale(float(slope))
        s = np.array([(sphere / max(following_volume(kind, threshold, float(d), rho, float(slope), e, c, mu, w,
                                                     FOLLOW_AZIMUTHS), 1e-12)) ** (1 / 3) for d in deltas])
        u = deltas * s
        rising = np.concatenate([[True], np.diff(u) > 0])
        last = len(u) if rising.all() else int(np.argmin(rising))
        table[i] = np.interp(grid, u[:last], s[:last])
    return table


@cache
def unit_sphere_mesh(density_name: str, threshold: float, cells_per_radius: int = 16):
    """The droplet's resting metaball sphere of radius 1 m, extracted (for the normal search)."""
    from sim.fields import Balls
    from sim.surface import extract

    rho = surface_ratio(density_name, threshold)
    balls = Balls(np.zeros((1, 3)), np.array([1.0 / rho]), np.array([1.0]), density=density_name, threshold=threshold)
    m = extract(balls, 1.0 / cells_per_radius)
    return (np.ascontiguousarray(m.vertices, dtype=np.float64), np.ascontiguousarray(m.normals, dtype=np.float64))
