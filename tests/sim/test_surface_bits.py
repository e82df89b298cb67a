"""sim.surface.bits: the bit intrinsics of the brick kernels against Python's integers."""
from __future__ import annotations

import numpy as np
from numba import njit

from sim.surface.bits import popcount, trailing_zeros


@njit(cache=True)
def _both(xs):
    out = np.empty((xs.shape[0], 2), np.int64)
    for i in range(xs.shape[0]):
        out[i, 0] = popcount(xs[i])
        out[i, 1] = trailing_zeros(xs[i]) if xs[i] != 0 else -1
    return out


def test_popcount_and_trailing_zeros_match_python():
    rng = np.random.default_rng(7)
    xs = np.concatenate([rng.integers(-(2**63), 2**63 - 1, 500, dtype=np.int64),
                         np.array([1, 2, 3, 1 << 40, -1, -(2**63), 2**63 - 1, 0], np.int64)])
    got = _both(xs)
    for x, (pop, tz) in zip(xs.tolist(), got.tolist()):
        u = x & (2**64 - 1)  # the int64's bits as an unsigned Python int
        assert pop == bin(u).count("1")
        assert tz == ((u & -u).bit_length() - 1 if u else -1)
