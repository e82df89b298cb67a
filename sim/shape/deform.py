"""Yu's deformation as a world-space point map for the surface extractor (kind YU).

A world point p goes to the local frame, l = c * frame @ (p - origin); Yu's map (sim.shape.yu)
scales it; it goes back, q = origin + frame^T @ d(l). The field is evaluated at q, normals are
J^T grad f with J = c * frame^T @ Jd @ frame. c is the volume scale: Yu's map does not keep the
volume, so c = (V_deformed / V_sphere)^(1/3) for the slope, from a table computed once
(`volume_scale`), brings the deformed single ball back to the volume of its sphere.

The kernel itself is sim.surface.yu_transform.yu_apply (registered as kind YU in sim.surface.transform).
Parameter vector (float64, N_PARAMS): origin (3), frame rows side, up, forward (9), radius R (m),
slope (rad), extra term, volume scale c.
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit

from sim.surface.yu_transform import deform_local, extra_term, yu_apply

P_ORIGIN, P_FRAME, P_RADIUS, P_SLOPE, P_EXTRA, P_SCALE = 0, 3, 12, 13, 14, 15
N_PARAMS = 16

TABLE_STEP = math.radians(2.0)
TABLE_SLOPES = np.arange(0.0, math.pi / 2 + 1e-12, TABLE_STEP)
RAY_COUNT = 1200


@njit(cache=True)
def map_points(params, points):
    """Vectorised YU map: points (m, 3) m -> mapped (m, 3), Jacobians (m, 3, 3)."""
    m = points.shape[0]
    out = np.empty((m, 3))
    jac = np.empty((m, 3, 3))
    for k in range(m):
        r = yu_apply(params, points[k, 0], points[k, 1], points[k, 2])
        out[k, 0], out[k, 1], out[k, 2] = r[0], r[1], r[2]
        for e in range(9):
            jac[k, e // 3, e % 3] = r[3 + e]
    return out, jac


def map_points_ref(params: np.ndarray, points: np.ndarray) -> np.ndarray:
    """NumPy reference of `map_points` (points only), built on sim.shape.yu.deform_local_ref."""
    from sim.shape.yu import deform_local_ref

    o = params[0:3]
    frame = params[3:12].reshape(3, 3)
    local = params[P_SCALE] * (np.asarray(points, dtype=np.float64) - o) @ frame.T
    d = deform_local_ref(local, params[P_RADIUS], params[P_SLOPE], params[P_EXTRA])
    return o + d @ frame


@njit(cache=True)
def _deformed_norm(t: float, ux: float, uy: float, uz: float, slope: float, extra: float) -> float:
    r = deform_local(t * ux, t * uy, t * uz, 1.0, slope, extra)
    return math.sqrt(r[0] * r[0] + r[1] * r[1] + r[2] * r[2])


@njit(cache=True)
def deformed_volume(slope: float, rays: int) -> float:
    """Volume of {p : |d(p)| <= 1} for R = 1 (a unit sphere at slope 0), by ray integration.

    Rays on a Fibonacci sphere; along each the first crossing of |d| = 1 is bracketed by
    marching and refined by bisection; V = 4 pi / n * sum t^3 / 3.
    """
    extra = extra_term(slope)
    golden = math.pi * (3.0 - math.sqrt(5.0))
    total = 0.0
    for i in range(rays):
        uz = 1.0 - (2.0 * i + 1.0) / rays
        rxy = math.sqrt(max(0.0, 1.0 - uz * uz))
        ux = rxy * math.cos(golden * i)
        uy = rxy * math.sin(golden * i)
        lo, hi = 0.0, 0.0
        step = 0.05
        t = step
        while t < 8.0:
            if _deformed_norm(t, ux, uy, uz, slope, extra) > 1.0:
                hi = t
                break
            lo = t
            t += step
        if hi == 0.0:
            hi = 8.0
        for _ in range(40):
            mid = 0.5 * (lo + hi)
            if _deformed_norm(mid, ux, uy, uz, slope, extra) > 1.0:
                hi = mid
            else:
                lo = mid
        r = 0.5 * (lo + hi)
        total += r * r * r / 3.0
    return 4.0 * math.pi * total / rays


_TABLE: np.ndarray | None = None


def volume_table() -> np.ndarray:
    """Volume scale c at TABLE_SLOPES (computed once per process, about 50 ms)."""
    global _TABLE
    if _TABLE is None:
        sphere = 4.0 * math.pi / 3.0
        _TABLE = np.array([(deformed_volume(float(s), RAY_COUNT) / sphere) ** (1.0 / 3.0) for s in TABLE_SLOPES])
        _TABLE[0] = 1.0  # identity map at slope 0; the ray estimate differs by its quadrature error only
    return _TABLE


def volume_scale(slope: float) -> float:
    """c(slope): linear interpolation in `volume_table` (slope in rad, clamped to 0..pi/2)."""
    return float(np.interp(min(max(slope, 0.0), math.pi / 2), TABLE_SLOPES, volume_table()))


def yu_params(origin, frame, radius: float, slope: float, keep_volume: bool = True) -> np.ndarray:
    """Parameter vector of the YU map: origin (3,) m, frame (3, 3) rows side/up/forward, radius m,
    slope rad. keep_volume applies the volume scale of the slope."""
    p = np.empty(N_PARAMS)
    p[0:3] = origin
    p[3:12] = np.asarray(frame, dtype=np.float64).reshape(9)
    p[P_RADIUS] = radius
    p[P_SLOPE] = slope
    p[P_EXTRA] = extra_term(slope)
    p[P_SCALE] = volume_scale(slope) if keep_volume else 1.0
    return p
