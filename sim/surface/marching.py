"""Marching cubes with surface following (after Triquet et al., thesis section 2.1.1).

Seeds: along the three axis lines through the grid corner nearest every ball centre, across the
ball's whole support, each edge whose end values straddle T0 gives a seed cell; so every surface
component that holds such a corner inside (any ball whose own inside region is wider than
h sqrt(3) / 2 has one), or that those lines cross, is found. The flood (sim.surface.cells)
then spreads over neighbouring cells across faces the surface crosses. Memory: a hash table of
the corners the surface touches; there is no grid and so no grid bound.
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit

from sim.surface.cells import COORD_LIMIT, EVALS, flood, push, value_at
from sim.surface.transform import inverse_point


@njit(cache=True)
def seed_and_flood(ws, fa, loop_t, edge_t, face_m, reach):
    """Seed from every ball (axis scans through the grid corner nearest its centre) and flood;
    returns the workspace."""
    packed = fa[1]
    T0 = fa[6]
    h = fa[12]
    for b in range(packed.shape[0]):
        cx, cy, cz = inverse_point(fa[7], fa[8], packed[b, 0], packed[b, 1], packed[b, 2])
        # the scans pass through the grid corner nearest the centre: within h sqrt(3) / 2 of
        # it, so inside any ball whose own inside region is wider (the lower corner can be
        # h sqrt(3) away, and the scans then missed small spheres)
        ci = int(math.floor((cx - fa[9]) / h + 0.5))
        cj = int(math.floor((cy - fa[10]) / h + 0.5))
        ck = int(math.floor((cz - fa[11]) / h + 0.5))
        n = int(reach[b] / h) + 2
        for axis in range(3):
            di = 1 if axis == 0 else 0
            dj = 1 if axis == 1 else 0
            dk = 1 if axis == 2 else 0
            i, j, k = ci - n * di, cj - n * dj, ck - n * dk
            prev = value_at(fa, fa[9] + i * h, fa[10] + j * h, fa[11] + k * h) > T0
            for _ in range(2 * n):
                i += di
                j += dj
                k += dk
                cur = value_at(fa, fa[9] + i * h, fa[10] + j * h, fa[11] + k * h) > T0
                if cur != prev:
                    ws = push(ws, i - di, j - dj, k - dk)
                prev = cur
            ws[9][EVALS] += 2 * n + 1
        ws = flood(ws, fa, loop_t, edge_t, face_m)
    return ws


def check_range(lo: np.ndarray, hi: np.ndarray, origin: np.ndarray, h: float) -> None:
    """Refuse extents whose corner indices would not fit the 21-bit keys."""
    # six Python floats: this runs on every extraction, where NumPy reductions cost microseconds;
    # "not <=" also refuses NaN
    far = [abs(float(end[a]) - float(origin[a])) / h for end in (lo, hi) for a in range(3)]
    if not all(d <= COORD_LIMIT - 8 for d in far):
        raise ValueError(f"cube size {h} is too small for balls spanning {lo} .. {hi} "
                         f"(more than {COORD_LIMIT} cells from the origin)")
