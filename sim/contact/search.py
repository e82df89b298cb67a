"""The thesis's sink-in (chapter 2.3, appendix A.3): search the droplet's surface for the points
whose normal meets the solid at the contact angle, then lower the droplet step by step, the
radius recomputed from the kept volume at every step (eq. 2.18), until the solid plane reaches
the height of those points.

On a droplet surface the contact line lies where the outward normal m satisfies
m . n = cos(theta) (n the solid's normal): the bottom point for 180 degrees, the equator for 90.
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit

from sim.contact.cap import cap_radius


@njit(cache=True)
def match_height(vertices, normals, center, up, contact_angle: float, tolerance: float):
    """Mean height along up (m, relative to center) of the vertices whose normal is within
    tolerance (rad) of the contact angle to up, and how many there are."""
    total = 0.0
    count = 0
    cos_lo = math.cos(min(contact_angle + tolerance, math.pi))
    cos_hi = math.cos(max(contact_angle - tolerance, 0.0))
    for i in range(vertices.shape[0]):
        nx, ny, nz = normals[i, 0], normals[i, 1], normals[i, 2]
        length = math.sqrt(nx * nx + ny * ny + nz * nz)
        if length == 0.0:
            continue
        c = (nx * up[0] + ny * up[1] + nz * up[2]) / length
        if cos_lo <= c <= cos_hi:
            total += (vertices[i, 0] - center[0]) * up[0] + (vertices[i, 1] - center[1]) * up[1] + (vertices[i, 2] - center[2]) * up[2]
            count += 1
    if count == 0:
        return 0.0, 0
    return total / count, count


@njit(cache=True)
def lower_step_by_step(volume: float, radius: float, height_ratio: float, steps_per_height: int):
    """Lower a sphere of radius (m) into the plane until its contact-angle points (at
    height_ratio * r above the centre) reach the plane.

    Each step lowers the cap's top by h / steps_per_height (a fixed fraction of the cap height) and recomputes r from the kept volume
    (eq. 2.18), so every intermediate cap holds the volume; the loop stops once the plane is at
    the height of the matching points, h <= r (1 - height_ratio).
    Returns (r, h, centre height relative to the plane, steps taken), lengths in m.
    """
    r = radius
    h = 2.0 * radius
    steps = 0
    while h > r * (1.0 - height_ratio) and steps < 10_000_000:
        h_next = h * (1.0 - 1.0 / steps_per_height)
        if h_next <= 0.0:
            break
        h = h_next
        r = cap_radius(volume, h)
        steps += 1
    return r, h, h - r, steps


def sink_by_normal_search(vertices: np.ndarray, normals: np.ndarray, center, up, contact_angle: float,
                          volume: float, radius: float, tolerance: float = math.radians(2.0),
                          steps_per_height: int = 200):
    """The thesis's method on a droplet mesh (vertices, normals (n, 3)) of a sphere of radius (m)
    around center: returns (r, h, centre height) in m like `sink_closed_form`.

    The tolerance doubles until at least one vertex matches (a coarse mesh may have none).
    """
    v = np.ascontiguousarray(vertices, dtype=np.float64)
    n = np.ascontiguousarray(normals, dtype=np.float64)
    c = np.asarray(center, dtype=np.float64)
    u = np.asarray(up, dtype=np.float64) / np.linalg.norm(up)
    tol = tolerance
    while True:
        height, count = match_height(v, n, c, u, float(contact_angle), tol)
        if count > 0 or tol >= math.pi:
            break
        tol *= 2.0
    if count == 0:
        raise ValueError("sink_by_normal_search: the mesh has no usable normals")
    r, h, zc, _ = lower_step_by_step(float(volume), float(radius), height / radius, int(steps_per_height))
    return r, h, zc
