"""Contact angle and sink-in: Young's equation (2.16), the spherical cap (2.17-2.18), the thesis's
normal search, and clipping a droplet mesh at its contact plane."""
from __future__ import annotations

from sim.contact.cap import cap_radius, cap_shape_factor, cap_volume, sink_closed_form, sphere_radius, sphere_volume
from sim.contact.search import lower_step_by_step, match_height, sink_by_normal_search
from sim.contact.young import young_contact_angle, young_residual

__all__ = [
    "cap_radius", "cap_shape_factor", "cap_volume", "sink_closed_form", "sphere_radius", "sphere_volume",
    "lower_step_by_step", "match_height", "sink_by_normal_search", "young_contact_angle", "young_residual",
]
