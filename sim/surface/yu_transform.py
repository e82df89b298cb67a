"""The YU point map for the surface extractor's hook (sim.surface.transform, kind YU).

Self-contained (numpy, numba, math only), as the hook requires: the extractor's numba cache is
dropped when this file changes. The equations are documented in sim.shape.yu; the parameter
layout in sim.shape.deform.
"""
from __future__ import annotations

import math

from numba import njit

EXTRA_AT_REST = -1.0 / 3.0
EXTRA_MAX = 1.3
EXTRA_FULL_SLOPE = math.radians(45.0)
REST_SCALE = 2.0 / 3.0  # every scale at theta = 0 with the rest extra term
MIN_SCALE = 0.05  # floor of the w scale: eq. 2.9 dips below 0 near 72 deg at the tail edge


@njit(cache=True)
def h_poly(r_w: float) -> float:
    """Eq. 2.5: h(r_w) = 7/8 r^3 + 9/4 r^2 + 15/8 r (dimensionless)."""
    return ((0.875 * r_w + 2.25) * r_w + 1.875) * r_w


@njit(cache=True)
def h_poly_derivative(r_w: float) -> float:
    """dh/dr_w of eq. 2.5."""
    return (2.625 * r_w + 4.5) * r_w + 1.875


@njit(cache=True)
def extra_term(slope: float) -> float:
    """The variable extra term of eq. 2.10 for a slope degree in radians (see module doc)."""
    u = slope / EXTRA_FULL_SLOPE
    if u <= 0.0:
        return EXTRA_AT_REST
    if u >= 1.0:
        return EXTRA_MAX
    return EXTRA_AT_REST + (EXTRA_MAX - EXTRA_AT_REST) * u * u * (3.0 - 2.0 * u)


@njit(cache=True)
def deform_local(x, y, z, radius, slope, extra):
    """Yu's deformed point (eqs. 2.3, 2.7, 2.8/2.10, 2.9) normalised by the rest scale 2/3.

    Returns the mapped local point (3 floats) and the non-zero Jacobian entries
    (j00, j11, j12, j21, j22) of d(out)/d(x, y, z). At slope 0 the map is the identity.
    radius R in metres, slope in radians.
    """
    g_v = math.cos(slope)
    g_w = math.sin(slope)
    k = 1.0 / REST_SCALE
    r_raw = -z / radius
    r_w = min(max(r_raw, -1.0), 1.0)
    s_u = 1.0 - g_v / 3.0
    s_v = extra + g_v + h_poly(r_w) * g_w
    ds_v_dz = 0.0
    if -1.0 < r_raw < 1.0:
        ds_v_dz = -g_w * h_poly_derivative(r_w) / radius
    rho_raw = abs(y) / radius
    rho = min(rho_raw, 1.0)
    sign = 1.0 if z > 0.0 else (-1.0 if z < 0.0 else 0.0)
    s_w = 1.0 - (g_v + g_w - (sign * g_w - g_w * rho)) / 3.0
    ds_w_dy = 0.0
    if rho_raw < 1.0:
        ds_w_dy = -(g_w / 3.0) * (1.0 if y > 0.0 else (-1.0 if y < 0.0 else 0.0)) / radius
    if s_w < MIN_SCALE:
        s_w = MIN_SCALE
        ds_w_dy = 0.0
    return (k * x * s_u, k * y * s_v, k * z * s_w,
            k * s_u, k * s_v, k * y * ds_v_dz, k * z * ds_w_dy, k * s_w)


@njit(cache=True)
def yu_apply(params, x, y, z):
    """T(p) and its Jacobian (row-major) for the YU parameter vector (sim.shape.deform layout).

    l = c F (p - o); d = Yu(l); T = o + F^T d; J = c F^T Jd F (F rows at params[3:12]).
    """
    c = params[15]
    dx = x - params[0]
    dy = y - params[1]
    dz = z - params[2]
    f00, f01, f02 = params[3], params[4], params[5]
    f10, f11, f12 = params[6], params[7], params[8]
    f20, f21, f22 = params[9], params[10], params[11]
    lx = c * (f00 * dx + f01 * dy + f02 * dz)
    ly = c * (f10 * dx + f11 * dy + f12 * dz)
    lz = c * (f20 * dx + f21 * dy + f22 * dz)
    d0, d1, d2, a00, a11, a12, a21, a22 = deform_local(lx, ly, lz, params[12], params[13], params[14])
    X = params[0] + f00 * d0 + f10 * d1 + f20 * d2
    Y = params[1] + f01 * d0 + f11 * d1 + f21 * d2
    Z = params[2] + f02 * d0 + f12 * d1 + f22 * d2
    # M = Jd F (rows): row0 = a00 F0, row1 = a11 F1 + a12 F2, row2 = a21 F1 + a22 F2
    m00, m01, m02 = a00 * f00, a00 * f01, a00 * f02
    m10, m11, m12 = a11 * f10 + a12 * f20, a11 * f11 + a12 * f21, a11 * f12 + a12 * f22
    m20, m21, m22 = a21 * f10 + a22 * f20, a21 * f11 + a22 * f21, a21 * f12 + a22 * f22
    # J = c F^T M
    j00 = c * (f00 * m00 + f10 * m10 + f20 * m20)
    j01 = c * (f00 * m01 + f10 * m11 + f20 * m21)
    j02 = c * (f00 * m02 + f10 * m12 + f20 * m22)
    j10 = c * (f01 * m00 + f11 * m10 + f21 * m20)
    j11 = c * (f01 * m01 + f11 * m11 + f21 * m21)
    j12 = c * (f01 * m02 + f11 * m12 + f21 * m22)
    j20 = c * (f02 * m00 + f12 * m10 + f22 * m20)
    j21 = c * (f02 * m01 + f12 * m11 + f22 * m21)
    j22 = c * (f02 * m02 + f12 * m12 + f22 * m22)
    return X, Y, Z, j00, j01, j02, j10, j11, j12, j20, j21, j22
