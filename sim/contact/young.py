"""Young's equilibrium of a droplet on a solid (thesis eq. 2.16): the physics behind the angle."""
from __future__ import annotations

import math


def young_residual(contact_angle: float, gamma_sa: float, gamma_sl: float, gamma: float) -> float:
    """Eq. 2.16: gamma_SA - gamma_SL - gamma cos(theta) (N/m); zero at equilibrium."""
    return gamma_sa - gamma_sl - gamma * math.cos(contact_angle)


def young_contact_angle(gamma_sa: float, gamma_sl: float, gamma: float) -> float:
    """The contact angle (rad) solving eq. 2.16 for the three tensions (N/m).

    cos(theta) = (gamma_SA - gamma_SL) / gamma; beyond +-1 the liquid wets completely (0) or
    not at all (pi), where no angle satisfies the equation.
    """
    if gamma <= 0.0:
        raise ValueError(f"surface tension must be positive, got {gamma}")
    c = (gamma_sa - gamma_sl) / gamma
    return math.acos(min(max(c, -1.0), 1.0))
