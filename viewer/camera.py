"""The camera: orbits the droplet it follows at a fixed azimuth/elevation in the display world."""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from viewer.transforms import look_at, perspective


@dataclass
class Camera:
    """A follow camera. azimuth: direction from the target to the eye, rad from +x towards +y
    (default +pi/2: the eye is on the +y side looking along -y, where the thesis level descends
    towards the viewer; the board's +x is then to the left);
    elevation (rad) above the horizon; distance (m) from the target, None: fit to the scene;
    fovy (rad)."""

    azimuth: float = math.pi / 2
    elevation: float = math.radians(38.0)
    distance: float | None = None
    fovy: float = math.radians(45.0)

    def eye(self, target: np.ndarray, distance: float) -> np.ndarray:
        """Eye position (m) for this target and distance."""
        ce = math.cos(self.elevation)
        offset = np.array([ce * math.cos(self.azimuth), ce * math.sin(self.azimuth), math.sin(self.elevation)])
        return np.asarray(target, float) + distance * offset

    def matrices(self, target: np.ndarray, distance: float, aspect: float, depth_range: float):
        """(view, projection, eye) for a target point (m); depth_range (m) sizes the far plane."""
        eye = self.eye(target, distance)
        near = max(distance * 0.02, 1e-4)
        far = distance + max(depth_range, distance) * 2.0
        return look_at(eye, target), perspective(self.fovy, aspect, near, far), eye

    def screen_axes(self) -> tuple[np.ndarray, np.ndarray]:
        """Unit vectors (display world, horizontal) pointing screen-right and screen-up (away)."""
        right = np.array([-math.sin(self.azimuth), math.cos(self.azimuth), 0.0])
        away = np.array([-math.cos(self.azimuth), -math.sin(self.azimuth), 0.0])
        return right, away
