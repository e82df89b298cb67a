"""Matrices for the viewer: board tilt from gravity, camera look-at and perspective (float64, column vectors)."""
from __future__ import annotations

import math

import numpy as np


def pitch_roll(gravity_board: np.ndarray) -> tuple[float, float]:
    """Pitch and roll (rad) of a board from the unit gravity vector in its frame (docs/protocol.md)."""
    gx, gy, gz = (float(v) for v in gravity_board)
    return math.atan2(gx, math.hypot(gy, gz)), math.atan2(-gy, -gz)


def board_rotation(pitch: float, roll: float) -> np.ndarray:
    """Board-to-world rotation R = Ry(pitch) Rx(roll) (yaw 0), (3, 3)."""
    cp, sp, cr, sr = math.cos(pitch), math.sin(pitch), math.cos(roll), math.sin(roll)
    ry = np.array([[cp, 0.0, sp], [0.0, 1.0, 0.0], [-sp, 0.0, cp]])
    rx = np.array([[1.0, 0.0, 0.0], [0.0, cr, -sr], [0.0, sr, cr]])
    return ry @ rx


def gravity_from_pitch_roll(pitch: float, roll: float) -> np.ndarray:
    """Unit gravity (down) in the board frame for a board at pitch, roll (rad): R^T (0, 0, -1)."""
    return np.array([math.sin(pitch), -math.sin(roll) * math.cos(pitch), -math.cos(roll) * math.cos(pitch)])


def tilt_matrix(gravity_board: np.ndarray, pivot: np.ndarray) -> np.ndarray:
    """4x4 model matrix that tilts the level about `pivot` (m) as the board is tilted.

    A zero or non-finite gravity vector leaves the level untilted.
    """
    g = np.asarray(gravity_board, dtype=np.float64)
    n = float(np.linalg.norm(g)) if np.all(np.isfinite(g)) else 0.0
    rot = board_rotation(*pitch_roll(g / n)) if n > 1e-9 else np.eye(3)
    m = np.eye(4)
    m[:3, :3] = rot
    m[:3, 3] = np.asarray(pivot, dtype=np.float64) - rot @ np.asarray(pivot, dtype=np.float64)
    return m


Z_UP = np.array([0.0, 0.0, 1.0])


def look_at(eye: np.ndarray, target: np.ndarray, up: np.ndarray = Z_UP) -> np.ndarray:
    """4x4 view matrix of a camera at `eye` looking at `target`."""
    eye, target = np.asarray(eye, float), np.asarray(target, float)
    f = target - eye
    f /= np.linalg.norm(f)
    s = np.cross(f, up)
    if np.linalg.norm(s) < 1e-9:  # looking straight along up: pick any side vector
        s = np.cross(f, np.array([0.0, 1.0, 0.0]))
    s /= np.linalg.norm(s)
    u = np.cross(s, f)
    m = np.eye(4)
    m[0, :3], m[1, :3], m[2, :3] = s, u, -f
    m[:3, 3] = -m[:3, :3] @ eye
    return m


def perspective(fovy: float, aspect: float, near: float, far: float) -> np.ndarray:
    """4x4 OpenGL perspective projection; fovy in rad."""
    f = 1.0 / math.tan(fovy / 2.0)
    m = np.zeros((4, 4))
    m[0, 0], m[1, 1] = f / aspect, f
    m[2, 2] = (far + near) / (near - far)
    m[2, 3] = 2.0 * far * near / (near - far)
    m[3, 2] = -1.0
    return m


def gl_matrix(m: np.ndarray) -> bytes:
    """Bytes of a 4x4 (or 3x3) matrix in the column-major float32 order GLSL expects."""
    return np.ascontiguousarray(np.asarray(m, dtype=np.float32).T).tobytes()
