"""FrameState: everything the renderer needs to draw one frame, handed over by whoever runs the sim."""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from sim.mesh import Mesh
from sim.scene import Scene


@dataclass
class FrameState:
    """One frame to draw.

    scene: the level (sim.scene.Scene, metres, z up, board frame).
    meshes: [(name, Mesh)] of the water: the moving droplet first, then the static droplets, in
        the scene frame (metres).
    focus: (3,) point the camera follows (the moving droplet's centre), scene frame, metres.
    gravity_board: (3,) gravity direction in the board frame (unit, down); the level is drawn
        tilted as the board is, like a marble maze.
    hud: what the HUD shows; every key is optional:
        "fps" (1/s) and "frame_ms" (ms): filled in by viewer.app from the display loop if absent;
        "sim_ms" (ms): time the simulation and surface extraction took for this frame;
        "pitch", "roll" (rad): default derived from gravity_board;
        "link": {"frames_per_s", "dropped", "crc_errors", "latency_ms"} (no "link": "no board");
        "surface": {"method", "cube_size" (relative to the influence radius, as in the thesis),
            "triangles"} (triangles default: counted from meshes);
        "source": one line naming where the tilt comes from ("board /dev/ttyUSB0", "keyboard", ...);
        "t_s": device time in seconds; "status": one extra line (events, warnings).
    """

    scene: Scene
    meshes: list[tuple[str, Mesh]]
    focus: np.ndarray
    gravity_board: np.ndarray
    hud: dict = field(default_factory=dict)

    def droplet_triangles(self) -> int:
        """Number of triangles of all water meshes."""
        return int(sum(len(m.triangles) for _, m in self.meshes))
