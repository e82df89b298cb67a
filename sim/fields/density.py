"""The thesis's four density functions (equations 1.2-1.5) as numba kernels of s = (r / R)^2.

Every kernel works on the squared normalised distance s so that no square root is needed; each
returns the density f(s) and its derivative df/ds. The field is sum_i q_i f_i (equation 1.1);
d/dp of one ball's term is q_i * df/ds * 2 (p - c_i) / R_i^2.

- Blinn (1.2): f = exp(-a r^2). The thesis gives no scale for a; we tie it to the influence radius
  R with a = 4 ln 2 / R^2, so that f = 1/2 at r = R/2 exactly as for Wyvill (1.5). Its support is
  infinite, so it is cut where f falls below BLINN_CUTOFF (1e-6), at r = 2.23 R.
- Murakami (1.3): f = (1 - s)^2 for s <= 1.
- Nishimura (1.4), "nishimura": the original of Nishimura et al. (1985): 1 - 3 s for r <= R/3
  and (3/2) (1 - r/R)^2 for R/3 < r <= R, continuous in value (2/3) and slope (-2/R in r,
  -3 in s) at r = R/3 and falling to 0 with zero slope at R. The outer branch needs sqrt(s).
- "nishimura_printed": equation 1.4 as the thesis prints it, 3/2 (1 - s) outside R/3: it jumps
  from 2/3 up to 4/3 at r = R/3 (the thesis's Figure 1.2b) and is not monotone; kept only under
  this name, for the thesis's experiments.
- Wyvill (1.5): f = -4/9 s^3 + 17/9 s^2 - 22/9 s + 1 for s <= 1.
"""
from __future__ import annotations

import math

from numba import njit

BLINN, MURAKAMI, NISHIMURA, WYVILL, NISHIMURA_PRINTED = 0, 1, 2, 3, 4
DENSITY_CODES = {"blinn": BLINN, "murakami": MURAKAMI, "nishimura": NISHIMURA, "wyvill": WYVILL,
                 "nishimura_printed": NISHIMURA_PRINTED}

BLINN_A = 4.0 * math.log(2.0)
BLINN_CUTOFF = 1e-6
# Support of each kind in units of s = (r/R)^2 (Blinn: where exp(-a s) = BLINN_CUTOFF).
BLINN_S_MAX = math.log(1.0 / BLINN_CUTOFF) / BLINN_A
S_MAX = (BLINN_S_MAX, 1.0, 1.0, 1.0, 1.0)


def support_factor(kind: int) -> float:
    """Support radius of one ball divided by its influence radius R (dimensionless)."""
    return math.sqrt(S_MAX[kind])


@njit(cache=True, inline="always")
def density(kind, s):
    """Density f(s) of one ball at s = (r/R)^2 (0 outside the support)."""
    if kind == WYVILL:
        if s >= 1.0:
            return 0.0
        return 1.0 + s * (-22.0 / 9.0 + s * (17.0 / 9.0 - s * (4.0 / 9.0)))
    if kind == MURAKAMI:
        if s >= 1.0:
            return 0.0
        return (1.0 - s) * (1.0 - s)
    if kind == NISHIMURA:
        if s >= 1.0:
            return 0.0
        if s <= 1.0 / 9.0:
            return 1.0 - 3.0 * s
        u = 1.0 - math.sqrt(s)
        return 1.5 * u * u
    if kind == NISHIMURA_PRINTED:
        if s >= 1.0:
            return 0.0
        if s <= 1.0 / 9.0:
            return 1.0 - 3.0 * s
        return 1.5 * (1.0 - s)
    if s >= BLINN_S_MAX:
        return 0.0
    return math.exp(-BLINN_A * s)


@njit(cache=True, inline="always")
def density_ds(kind, s):
    """Density f(s) and its derivative df/ds at s = (r/R)^2 (both 0 outside the support)."""
    if kind == WYVILL:
        if s >= 1.0:
            return 0.0, 0.0
        f = 1.0 + s * (-22.0 / 9.0 + s * (17.0 / 9.0 - s * (4.0 / 9.0)))
        d = -22.0 / 9.0 + s * (34.0 / 9.0 - s * (12.0 / 9.0))
        return f, d
    if kind == MURAKAMI:
        if s >= 1.0:
            return 0.0, 0.0
        return (1.0 - s) * (1.0 - s), -2.0 * (1.0 - s)
    if kind == NISHIMURA:
        if s >= 1.0:
            return 0.0, 0.0
        if s <= 1.0 / 9.0:
            return 1.0 - 3.0 * s, -3.0
        r = math.sqrt(s)
        u = 1.0 - r
        return 1.5 * u * u, -1.5 * u / r
    if kind == NISHIMURA_PRINTED:
        if s >= 1.0:
            return 0.0, 0.0
        if s <= 1.0 / 9.0:
            return 1.0 - 3.0 * s, -3.0
        return 1.5 * (1.0 - s), -1.5
    if s >= BLINN_S_MAX:
        return 0.0, 0.0
    f = math.exp(-BLINN_A * s)
    return f, -BLINN_A * f


@njit(cache=True)
def density_bounds(kind, s_lo, s_hi):
    """Lower and upper bound of f(s) over s in [s_lo, s_hi] (used by the octree's split test)."""
    lo = density(kind, s_hi)
    hi = density(kind, s_lo)
    if kind == NISHIMURA_PRINTED and s_lo < 1.0 / 9.0 <= s_hi:
        # Not monotonic: jumps up from 2/3 to 4/3 at s = 1/9.
        hi = max(hi, 4.0 / 3.0)
        lo = min(lo, 2.0 / 3.0)
    return lo, hi
