"""Droplets: the moving one (movement, shape, sink-in every frame, merging) and the static ones."""
from __future__ import annotations

from sim.droplet.moving import CELLS_PER_RADIUS, MovingDroplet
from sim.droplet.static import StaticDroplet, make_static_droplets

__all__ = ["CELLS_PER_RADIUS", "MovingDroplet", "StaticDroplet", "make_static_droplets", "warm"]


def warm() -> None:
    """Compile the droplet kernels (numba cache): a frame of each method and sink-in, a mesh."""
    import numpy as np

    for method in ("following", "interpolation"):
        for sink in ("closed", "thesis"):
            d = MovingDroplet(np.zeros(3), 0.5, method=method, sink_method=sink)
            d.advance(0.01, np.zeros(3), np.array([0.1, 0.0, 0.0]), np.array([0.0, 0.0, 1.0]), 1.5, False,
                      gravity=np.array([0.5, 0.0, -9.8]))
    d.mesh()
    StaticDroplet("warm", np.zeros(3), 0.3, np.array([0.0, 0.0, 1.0]), 1.5, sink_method="thesis").mesh()
