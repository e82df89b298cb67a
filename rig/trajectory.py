"""Tilt trajectories: the truth of a board's motion, from keyframes of Euler angles.

Orientation (board to world): R = Rz(yaw) Ry(pitch) Rx(roll), world z up, g0 = 9.80665 m/s^2.
Everything here is vectorised NumPy, SI inside (seconds, radians, rad/s); accelerations in g.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

G0 = 9.80665  # standard gravity, m/s^2

INTERPOLATIONS = ("linear", "smooth")


@dataclass(frozen=True)
class Keyframe:
    """One pose of the board at time `t` (s); angles in radians."""

    t: float
    pitch: float = 0.0
    roll: float = 0.0
    yaw: float = 0.0


@dataclass(frozen=True)
class Shake:
    """Sinusoidal linear acceleration of the board, world frame, active for from_s <= t < to_s."""

    from_s: float
    to_s: float
    amplitude_g: float
    freq_hz: float
    axis: tuple[float, float, float] = (1.0, 0.0, 0.0)


@dataclass
class Truth:
    """What the board really did at times `t` (n,) s.

    gravity (n,3): unit vector pointing down, board frame.
    specific_force (n,3): ideal accelerometer reading in g (flat at rest: (0, 0, +1)).
    angular_rate (n,3): ideal gyro reading in rad/s, board frame.
    euler (n,3): roll, pitch, yaw in rad.
    rotation (n,3,3): board-to-world rotation matrices.
    """

    t: np.ndarray
    gravity: np.ndarray
    specific_force: np.ndarray
    angular_rate: np.ndarray
    euler: np.ndarray
    rotation: np.ndarray = field(repr=False)


def rotation_matrices(roll: np.ndarray, pitch: np.ndarray, yaw: np.ndarray) -> np.ndarray:
    """Board-to-world rotations R = Rz(yaw) Ry(pitch) Rx(roll) for angle arrays (rad); (n,3,3)."""
    cr, sr = np.cos(roll), np.sin(roll)
    cp, sp = np.cos(pitch), np.sin(pitch)
    cy, sy = np.cos(yaw), np.sin(yaw)
    r = np.empty(np.shape(roll) + (3, 3))
    r[..., 0, 0] = cy * cp
    r[..., 0, 1] = cy * sp * sr - sy * cr
    r[..., 0, 2] = cy * sp * cr + sy * sr
    r[..., 1, 0] = sy * cp
    r[..., 1, 1] = sy * sp * sr + cy * cr
    r[..., 1, 2] = sy * sp * cr - cy * sr
    r[..., 2, 0] = -sp
    r[..., 2, 1] = cp * sr
    r[..., 2, 2] = cp * cr
    return r


def gravity_from_euler(roll: np.ndarray, pitch: np.ndarray) -> np.ndarray:
    """Unit gravity (down) in the board frame: (sin p, -sin r cos p, -cos r cos p); (n,3)."""
    cp = np.cos(pitch)
    return np.stack([np.sin(pitch), -np.sin(roll) * cp, -np.cos(roll) * cp], axis=-1)


def body_rates(euler: np.ndarray, euler_rates: np.ndarray) -> np.ndarray:
    """Angular velocity in the board frame (rad/s) from ZYX Euler angles and their rates; (n,3)."""
    roll, pitch = euler[:, 0], euler[:, 1]
    droll, dpitch, dyaw = euler_rates[:, 0], euler_rates[:, 1], euler_rates[:, 2]
    cr, sr = np.cos(roll), np.sin(roll)
    cp, sp = np.cos(pitch), np.sin(pitch)
    return np.stack(
        [
            droll - dyaw * sp,
            dpitch * cr + dyaw * sr * cp,
            -dpitch * sr + dyaw * cr * cp,
        ],
        axis=-1,
    )


class Trajectory:
    """Keyframed orientation plus optional shaking; `truth(t)` gives the ideal sensor values."""

    def __init__(self, keyframes: list[Keyframe], interpolation: str = "smooth",
                 shake: list[Shake] | None = None):
        if not keyframes:
            raise ValueError("a trajectory needs at least one keyframe")
        if interpolation not in INTERPOLATIONS:
            raise ValueError(f"interpolation must be one of {INTERPOLATIONS}, not {interpolation!r}")
        times = np.array([k.t for k in keyframes], dtype=float)
        if np.any(np.diff(times) <= 0):
            raise ValueError("keyframe times must increase strictly")
        self.keyframes = list(keyframes)
        self.interpolation = interpolation
        self.shake = list(shake or [])
        self._times = times
        # columns roll, pitch, yaw (rad)
        self._angles = np.array([[k.roll, k.pitch, k.yaw] for k in keyframes], dtype=float)

    @property
    def end_time(self) -> float:
        """Time of the last keyframe (s)."""
        return float(self._times[-1])

    def euler(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Euler angles (roll, pitch, yaw) and their time derivatives at times t (s); (n,3) each."""
        t = np.atleast_1d(np.asarray(t, dtype=float))
        times, angles = self._times, self._angles
        if len(times) == 1:
            return np.repeat(angles, len(t), axis=0), np.zeros((len(t), 3))
        seg = np.clip(np.searchsorted(times, t, side="right") - 1, 0, len(times) - 2)
        t0, t1 = times[seg], times[seg + 1]
        span = t1 - t0
        u = np.clip((t - t0) / span, 0.0, 1.0)
        inside = ((t >= t0) & (t <= t1)).astype(float)  # outside the keyframes: hold, zero rate
        if self.interpolation == "smooth":
            s = u * u * (3.0 - 2.0 * u)
            ds = 6.0 * u * (1.0 - u) / span
        else:
            s = u
            ds = 1.0 / span
        delta = angles[seg + 1] - angles[seg]
        euler = angles[seg] + delta * s[:, None]
        rates = delta * (ds * inside)[:, None]
        return euler, rates

    def linear_acceleration(self, t: np.ndarray) -> np.ndarray:
        """Linear acceleration of the board in the world frame, in g; (n,3)."""
        t = np.atleast_1d(np.asarray(t, dtype=float))
        acc = np.zeros((len(t), 3))
        for sh in self.shake:
            axis = np.asarray(sh.axis, dtype=float)
            axis = axis / np.linalg.norm(axis)
            active = (t >= sh.from_s) & (t < sh.to_s)
            wave = sh.amplitude_g * np.sin(2.0 * np.pi * sh.freq_hz * (t - sh.from_s)) * active
            acc += wave[:, None] * axis[None, :]
        return acc

    def truth(self, t: np.ndarray) -> Truth:
        """Ideal sensor values at times t (s): see `Truth`."""
        t = np.atleast_1d(np.asarray(t, dtype=float))
        euler, rates = self.euler(t)
        rot = rotation_matrices(euler[:, 0], euler[:, 1], euler[:, 2])
        gravity = gravity_from_euler(euler[:, 0], euler[:, 1])
        # specific force = R^T (a_lin - g_world) / g0, with g_world = (0, 0, -g0)
        f_world = self.linear_acceleration(t)
        f_world[:, 2] += 1.0
        specific_force = np.einsum("nji,nj->ni", rot, f_world)
        return Truth(
            t=t,
            gravity=gravity,
            specific_force=specific_force,
            angular_rate=body_rates(euler, rates),
            euler=euler,
            rotation=rot,
        )
