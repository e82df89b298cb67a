"""Yu's droplet deformation (thesis eqs. 2.3-2.10) in the droplet's local frame.

Local frame, as in the thesis (Unity is y-up): x = side (u), y = up along the surface normal (v),
z = forward, the facing direction (w). A point is split into u = (x,0,0), v = (0,y,0), w = (0,0,z)
(eq. 2.3), each part is scaled, and the sum is where the metaball field is evaluated. Scaling a
point by s > 1 before the field makes the shape 1/s as long on that axis.

Gravity is normalised to 1: |G_v| = cos(theta) (perpendicular to the plane), |G_w| = sin(theta)
(along it), theta the slope degree in radians.

The extra term of eq. 2.10 varies with the slope: -1/3 at theta = 0, where it makes all three
scales equal (2/3 each, eq. 2.7-2.9 with G_v = 1, G_w = 0): a resting droplet is a sphere; it
reaches the 1.3 of eq. 2.10 at 45 degrees, the slope where the thesis judged eq. 2.10 natural,
along a smoothstep (zero slope at both ends: 1 degree barely changes the sphere, the thesis's
complaint about eq. 2.10, and no kink at 45); 1.3 above 45 degrees.

Each njit kernel has a plain-Python/NumPy twin (`*_ref`) that the tests compare against.
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit

from sim.surface.yu_transform import (  # noqa: F401  (re-exported: the kernels live beside the hook)
    EXTRA_AT_REST,
    EXTRA_FULL_SLOPE,
    EXTRA_MAX,
    MIN_SCALE,
    REST_SCALE,
    deform_local,
    extra_term,
    h_poly,
    h_poly_derivative,
)


@njit(cache=True)
def friction(z: float, y: float, radius: float, slope: float) -> float:
    """Eq. 2.4: F_theta = sign(w_z)|G_w| - sin(theta)|v|/R, |v|/R clamped to 1 (Yu's domain)."""
    w = math.sin(slope)
    rho = min(abs(y) / radius, 1.0)
    sign = 1.0 if z > 0.0 else (-1.0 if z < 0.0 else 0.0)
    return sign * w - w * rho


@njit(cache=True)
def scales(x: float, y: float, z: float, radius: float, slope: float, extra: float):
    """Eqs. 2.6-2.10: the scale factors (s_u, s_v, s_w) of one local point (x, y, z) in metres.

    r_w = -z/R (eq. 2.6) is clamped to [-1, 1], the domain of Yu's polynomial inside the ball.
    """
    g_v = math.cos(slope)
    g_w = math.sin(slope)
    r_w = min(max(-z / radius, -1.0), 1.0)
    s_u = 1.0 - g_v / 3.0
    s_v = extra + g_v + h_poly(r_w) * g_w
    s_w = 1.0 - (g_v + g_w - friction(z, y, radius, slope)) / 3.0
    return s_u, s_v, max(s_w, MIN_SCALE)


def deform_local_ref(points: np.ndarray, radius: float, slope: float, extra: float) -> np.ndarray:
    """NumPy reference of `deform_local` (no Jacobian): points (m, 3) local metres -> (m, 3)."""
    p = np.asarray(points, dtype=np.float64)
    x, y, z = p[:, 0], p[:, 1], p[:, 2]
    g_v, g_w = np.cos(slope), np.sin(slope)
    r_w = np.clip(-z / radius, -1.0, 1.0)
    h = 7.0 / 8.0 * r_w**3 + 9.0 / 4.0 * r_w**2 + 15.0 / 8.0 * r_w
    f_theta = np.sign(z) * g_w - g_w * np.minimum(np.abs(y) / radius, 1.0)
    s_u = 1.0 - g_v / 3.0
    s_v = extra + g_v + h * g_w
    s_w = np.maximum(1.0 - (g_v + g_w - f_theta) / 3.0, MIN_SCALE)
    return np.stack([x * s_u, y * s_v, z * s_w], axis=1) / REST_SCALE


def extra_term_ref(slope: float) -> float:
    """Plain-Python reference of `extra_term`."""
    u = min(max(slope / EXTRA_FULL_SLOPE, 0.0), 1.0)
    return EXTRA_AT_REST + (EXTRA_MAX - EXTRA_AT_REST) * (3 * u * u - 2 * u * u * u)
