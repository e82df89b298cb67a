"""Droplet movement: Following (two metaballs on a spring) and Interpolation (one metaball turning
in steps of alpha, stopping for the opposite direction), thesis chapter 2.2 and appendix A.2."""
from __future__ import annotations

from sim.movement.following import following_step, following_step_ref
from sim.movement.interpolation import (
    I_CLOCK,
    I_FORM,
    I_HEADING,
    I_HELD,
    N_STATE,
    angle_between,
    interpolation_step,
    interpolation_step_ref,
    turn_toward,
)

__all__ = [
    "following_step", "following_step_ref", "interpolation_step", "interpolation_step_ref", "turn_toward",
    "angle_between", "I_CLOCK", "I_FORM", "I_HEADING", "I_HELD", "N_STATE",
]
