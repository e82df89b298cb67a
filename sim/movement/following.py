"""Following (thesis 2.2.1): the droplet is two metaballs joined by a spring.

The leading ball goes where the physics puts the droplet; the trailing ball hangs on a critically
damped spring behind it: e'' = -omega^2 e - 2 omega T' with e = T - L the trail's offset and T' its
velocity. At a constant lead speed v the offset settles at -2 v / omega (faster -> longer), and
the spring is integrated exactly over a step (lead velocity constant within the step), so any dt
is stable and the result depends only on the inputs. At the maximum distance the trail is pulled
along (its outward relative speed removed): it catches up faster and the distance stops growing.
On a ramp the trail keeps moving along the floor for a while (part of the droplet stays behind);
in a fall it lags the accelerating lead (the droplet stretches).
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit


@njit(cache=True)
def following_step(offset, trail_velocity, lead_velocity, dt: float, omega: float, max_distance: float) -> None:
    """Advance the trail's offset (3,) m and velocity (3,) m/s in place by dt (s).

    lead_velocity (3,) m/s, omega the spring's angular frequency (rad/s), max_distance in m.
    """
    a = math.exp(-omega * dt)
    for i in range(3):
        v = lead_velocity[i]
        y0 = offset[i] + 2.0 * v / omega
        dy0 = trail_velocity[i] - v
        b = dy0 + omega * y0
        y = (y0 + b * dt) * a
        dy = (dy0 - omega * b * dt) * a
        offset[i] = y - 2.0 * v / omega
        trail_velocity[i] = dy + v
    d = math.sqrt(offset[0] * offset[0] + offset[1] * offset[1] + offset[2] * offset[2])
    if d > max_distance:
        k = max_distance / d
        radial = 0.0
        for i in range(3):
            offset[i] *= k
            radial += (trail_velocity[i] - lead_velocity[i]) * offset[i]
        radial /= max_distance
        if radial > 0.0:
            for i in range(3):
                trail_velocity[i] -= radial * offset[i] / max_distance


def following_step_ref(offset, trail_velocity, lead_velocity, dt, omega, max_distance):
    """NumPy reference of `following_step`: returns new (offset, trail_velocity) arrays."""
    e = np.array(offset, dtype=np.float64)
    vt = np.array(trail_velocity, dtype=np.float64)
    v = np.array(lead_velocity, dtype=np.float64)
    y0 = e + 2.0 * v / omega
    dy0 = vt - v
    b = dy0 + omega * y0
    a = np.exp(-omega * dt)
    e = (y0 + b * dt) * a - 2.0 * v / omega
    vt = (dy0 - omega * b * dt) * a + v
    d = np.linalg.norm(e)
    if d > max_distance:
        e = e * max_distance / d
        u = e / max_distance
        radial = float(np.dot(vt - v, u))
        if radial > 0.0:
            vt = vt - radial * u
    return e, vt
