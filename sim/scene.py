"""The level's geometry: the contract between the world (physics) and the viewer (drawing).

World frame: right-handed, z up, metres. The level lies in the board's frame: a board lying flat
(gravity (0, 0, -1) in its frame) means the level is level. Every solid is an oriented box.
The loader of `sim/scenes/*.yaml` (owned by the behaviour code) builds a `Scene` from a file.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

SOLID_KINDS = ("floor", "ramp", "slide", "border")


@dataclass(frozen=True)
class Solid:
    """An oriented box of the level.

    center: (3,) world position in metres; half_extents: (3,) half sizes along the box's own
    x, y, z axes in metres; rotation: (3, 3) matrix whose columns are the box's axes in the world
    frame (the top face, which droplets roll on, is the box's +z face); contact_angle: the water
    contact angle of its surface in radians; color: linear RGB in [0, 1].
    """

    name: str
    kind: str
    center: np.ndarray
    half_extents: np.ndarray
    rotation: np.ndarray
    contact_angle: float
    color: tuple[float, float, float]
    friction: float = 0.03  # rolling resistance: tangential deceleration per unit normal load

    def top_normal(self) -> np.ndarray:
        """Unit outward normal of the top (+z) face in the world frame."""
        return self.rotation[:, 2].copy()

    def corners(self) -> np.ndarray:
        """The 8 corners (8, 3) in the world frame, index bits (x, y, z) = (bit0, bit1, bit2)."""
        signs = np.array([[(i >> k & 1) * 2 - 1 for k in range(3)] for i in range(8)], dtype=np.float64)
        return self.center + (signs * self.half_extents) @ self.rotation.T


@dataclass(frozen=True)
class StaticDropletSpec:
    """A droplet resting in the level at start: where it sits and how big it is (metres)."""

    name: str
    position: np.ndarray  # (3,) point on the surface it rests on
    radius: float  # radius of the sphere of the same volume
    surface: str  # name of the solid it rests on


@dataclass(frozen=True)
class Scene:
    """A whole level: solids, static droplets, the moving droplet's start."""

    name: str
    solids: tuple[Solid, ...]
    static_droplets: tuple[StaticDropletSpec, ...]
    start: np.ndarray  # (3,) start position of the moving droplet's centre, metres
    droplet_radius: float  # radius of the moving droplet at start, metres
    gravity: float = 9.81  # m/s^2
    source: str = ""  # file it was loaded from
    extra: dict = field(default_factory=dict)

    def solid(self, name: str) -> Solid:
        """The solid with this name (KeyError if none)."""
        for s in self.solids:
            if s.name == name:
                return s
        raise KeyError(name)

