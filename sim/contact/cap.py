"""The spherical cap a droplet becomes when it sinks in by its contact angle (eqs. 2.17-2.18).

The droplet keeps its volume V (a sphere of radius r0): it becomes a cap of a larger sphere of
radius r, cut by the surface plane at the contact angle theta. Heights are along the surface
normal, relative to the plane: the cap height h = r (1 - cos theta), the sphere centre at
h - r = -r cos theta (below the plane when theta < 90 degrees).

Note on eq. 2.18: the thesis prints r = V / (pi h^2) + h, but solving eq. 2.17,
V = pi h^2 (3 r - h) / 3, for r gives r = V / (pi h^2) + h / 3; `cap_radius` implements the latter.
"""
from __future__ import annotations

import math

from numba import njit


@njit(cache=True)
def cap_volume(h: float, r: float) -> float:
    """Eq. 2.17: volume (m^3) of a cap of height h (m) of a sphere of radius r (m)."""
    return math.pi * h * h * (3.0 * r - h) / 3.0


@njit(cache=True)
def cap_radius(volume: float, h: float) -> float:
    """Eq. 2.18 (solved correctly): sphere radius (m) of the cap of height h (m) holding volume (m^3)."""
    return volume / (math.pi * h * h) + h / 3.0


@njit(cache=True)
def cap_shape_factor(contact_angle: float) -> float:
    """(1 - cos t)^2 (2 + cos t) / 4: the cap's volume over that of its whole sphere."""
    c = math.cos(contact_angle)
    return (1.0 - c) * (1.0 - c) * (2.0 + c) / 4.0


@njit(cache=True)
def sink_closed_form(volume: float, contact_angle: float):
    """Closed-form sink-in: (r, h, centre height) in m of the cap of this volume (m^3) and angle (rad).

    From eq. 2.17 with h = r (1 - cos t): V = (4/3) pi r^3 (1 - cos t)^2 (2 + cos t) / 4.
    The angle is clamped to [1 deg, 180 deg] (a perfectly wetting film has no finite radius).
    """
    t = min(max(contact_angle, math.radians(1.0)), math.pi)
    r = (volume / ((4.0 / 3.0) * math.pi * cap_shape_factor(t))) ** (1.0 / 3.0)
    h = r * (1.0 - math.cos(t))
    return r, h, h - r


def sphere_radius(volume: float) -> float:
    """Radius (m) of the sphere of this volume (m^3)."""
    return (3.0 * volume / (4.0 * math.pi)) ** (1.0 / 3.0)


def sphere_volume(radius: float) -> float:
    """Volume (m^3) of a sphere of this radius (m)."""
    return 4.0 / 3.0 * math.pi * radius**3
