"""Droplet shape: Yu's deformation (eqs. 2.3-2.10), frame alignment (2.11-2.15), the YU point map."""
from __future__ import annotations

from sim.shape.deform import N_PARAMS, map_points, volume_scale, volume_table, yu_params
from sim.shape.frame import downslope, rotate_about_side, rotate_about_up, slope_angle, surface_frame, thesis_frame
from sim.shape.yu import deform_local, extra_term, friction, h_poly, scales
from sim.surface.yu_transform import yu_apply

__all__ = [
    "N_PARAMS", "map_points", "volume_scale", "volume_table", "yu_apply", "yu_params",
    "downslope", "rotate_about_side", "rotate_about_up", "slope_angle", "surface_frame", "thesis_frame",
    "deform_local", "extra_term", "friction", "h_poly", "scales", "warm",
]


def warm() -> None:
    """Compile the shape kernels (numba cache), build the volume table, and warm the droplet's
    kernels built on them (rig.warm lists sim.shape, not sim.droplet)."""
    import numpy as np

    volume_table()
    p = yu_params(np.zeros(3), np.eye(3), 1.0, 0.3)
    map_points(p, np.zeros((2, 3)))
    from sim.droplet import warm as warm_droplet

    warm_droplet()
