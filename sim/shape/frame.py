"""Frame alignment (thesis eqs. 2.11-2.15) and the slope degree.

The thesis rotates the point about the up axis by alpha (facing direction, eqs. 2.11-2.13) and
then about the side axis by beta (incline, eqs. 2.14-2.15), in Unity's y-up local order
(x side, y up, z forward). `thesis_frame` is that composition as a matrix; `surface_frame` builds
the same frame from a surface normal and a heading, which also covers a droplet crossing a ramp
sideways (a roll the two thesis angles cannot express). Rows of a frame are the local axes
(side, up, forward) in world coordinates: local = frame @ (p - origin).
"""
from __future__ import annotations

import math

import numpy as np


def rotate_about_up(point, alpha: float) -> np.ndarray:
    """Eqs. 2.11-2.13: x' = sin(a) z + cos(a) x, z' = cos(a) z - sin(a) x, y' = y (alpha in rad)."""
    x, y, z = (float(c) for c in point)
    return np.array([math.sin(alpha) * z + math.cos(alpha) * x, y, math.cos(alpha) * z - math.sin(alpha) * x])


def rotate_about_side(point, beta: float) -> np.ndarray:
    """Eqs. 2.14-2.15: y' = cos(b) y - sin(b) z, z' = sin(b) y + cos(b) z, x' = x (beta in rad)."""
    x, y, z = (float(c) for c in point)
    return np.array([x, math.cos(beta) * y - math.sin(beta) * z, math.sin(beta) * y + math.cos(beta) * z])


def thesis_frame(alpha: float, beta: float) -> np.ndarray:
    """The 3x3 matrix of eq. 2.11-2.13 followed by eq. 2.14-2.15 (rows: side, up, forward)."""
    columns = [rotate_about_side(rotate_about_up(e, alpha), beta) for e in np.eye(3)]
    return np.stack(columns, axis=1)


def surface_frame(normal, heading) -> np.ndarray:
    """Rows (side, up, forward): up = unit normal, forward = heading projected on the surface.

    If the heading is (nearly) along the normal, any tangent direction is taken, deterministically.
    """
    up = np.asarray(normal, dtype=np.float64)
    up = up / np.linalg.norm(up)
    h = np.asarray(heading, dtype=np.float64)
    forward = h - np.dot(h, up) * up
    n = np.linalg.norm(forward)
    if n < 1e-9 * max(1.0, float(np.linalg.norm(h))):
        helper = np.array([1.0, 0.0, 0.0]) if abs(up[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
        forward = helper - np.dot(helper, up) * up
        n = np.linalg.norm(forward)
    forward = forward / n
    side = np.cross(up, forward)
    return np.stack([side, up, forward])


def slope_angle(gravity, normal) -> float:
    """Slope degree (rad, 0..pi/2): angle between the effective gravity's 'up' (-g) and the normal.

    Covers both a tilted board on a level floor and a ramp; past 90 degrees (hanging under a
    surface) it stays at 90.
    """
    g = np.asarray(gravity, dtype=np.float64)
    n = np.asarray(normal, dtype=np.float64)
    gn, nn = float(np.linalg.norm(g)), float(np.linalg.norm(n))
    if gn == 0.0 or nn == 0.0:
        return 0.0
    c = -float(np.dot(g, n)) / (gn * nn)
    return math.acos(min(max(c, 0.0), 1.0))


def downslope(gravity, normal) -> np.ndarray:
    """Tangential part of the gravity on the surface (same units as gravity; zero when level)."""
    g = np.asarray(gravity, dtype=np.float64)
    n = np.asarray(normal, dtype=np.float64)
    n = n / np.linalg.norm(n)
    return g - np.dot(g, n) * n
