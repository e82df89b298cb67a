"""`Balls`: a set of metaballs with one density kind and one threshold (equations 1.1 and 2.2)."""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from sim.fields.density import DENSITY_CODES, support_factor

# Columns of Balls.packed(): centre x, y, z; 1 / R^2; q; squared support radius.
CX, CY, CZ, INV_R2, Q, SUPPORT2 = range(6)


@dataclass(frozen=True)
class Balls:
    """Metaballs: centers (n, 3) m, radii (n,) influence radius R_i in m, q (n,) maximum density,
    density one of "blinn", "murakami", "nishimura", "wyvill", threshold T0 (the surface is
    sum_i q_i f_i = T0, equation 2.2; inside where the sum exceeds T0)."""

    centers: np.ndarray
    radii: np.ndarray
    q: np.ndarray
    density: str = "wyvill"
    threshold: float = 0.5
    _cache: dict = field(default_factory=dict, init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        c = np.ascontiguousarray(np.asarray(self.centers, dtype=np.float64).reshape(-1, 3))
        n = len(c)
        r = np.ascontiguousarray(np.broadcast_to(np.asarray(self.radii, dtype=np.float64), (n,)))
        q = np.ascontiguousarray(np.broadcast_to(np.asarray(self.q, dtype=np.float64), (n,)))
        if self.density not in DENSITY_CODES:
            raise ValueError(f"density must be one of {sorted(DENSITY_CODES)}, got {self.density!r}")
        if not np.all(np.isfinite(c)) or not np.all(np.isfinite(r)) or not np.all(np.isfinite(q)):
            raise ValueError("ball centers, radii and q must be finite")
        if np.any(r <= 0):
            raise ValueError("ball radii must be positive")
        if np.any(q < 0):
            raise ValueError("ball q must not be negative")
        if not (np.isfinite(self.threshold) and self.threshold > 0):
            raise ValueError("threshold must be positive")
        object.__setattr__(self, "centers", c)
        object.__setattr__(self, "radii", r)
        object.__setattr__(self, "q", q)
        object.__setattr__(self, "threshold", float(self.threshold))

    def __len__(self) -> int:
        return len(self.centers)

    @property
    def kind(self) -> int:
        """Numeric density code used by the kernels (sim.fields.density)."""
        return DENSITY_CODES[self.density]

    def support_radii(self) -> np.ndarray:
        """Radius (m) beyond which each ball adds nothing: R_i (Blinn: 2.23 R_i)."""
        return self.radii * support_factor(self.kind)

    def packed(self) -> np.ndarray:
        """(n, 6) float64 rows [cx, cy, cz, 1/R^2, q, support^2] for the kernels."""
        p = self._cache.get("packed")
        if p is None:
            s = self.support_radii()
            p = np.column_stack([self.centers, 1.0 / self.radii**2, self.q, s * s])
            p = np.ascontiguousarray(p)
            self._cache["packed"] = p
        return p

    def index(self):
        """The ball-culling index (sim.fields.cull.BallIndex), built once per Balls: the grid,
        or for a few balls (cull.WHOLE_MAX_BALLS) the one cell listing them all."""
        idx = self._cache.get("index")
        if idx is None:
            from sim.fields.cull import WHOLE_MAX_BALLS, BallIndex

            idx = self.whole_index() if len(self) <= WHOLE_MAX_BALLS else BallIndex.build(self)
            self._cache["index"] = idx
        return idx

    def whole_index(self):
        """The one-cell index listing every ball (sim.fields.cull.BallIndex.whole, shared by all
        Balls of this count), for kernels that seldom evaluate the field through an index."""
        from sim.fields.cull import BallIndex

        return BallIndex.whole(self)
