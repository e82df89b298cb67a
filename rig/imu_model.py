"""MPU-6050 sensor model: ideal truth -> raw accelerometer and gyroscope counts.

Ranges as the firmware configures them: accel +-4 g (8192 counts/g), gyro +-500 deg/s
(65.5 counts per deg/s). Synthesized traces and the emulated board both use this model.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

ACCEL_COUNTS_PER_G = 8192.0
GYRO_COUNTS_PER_DPS = 65.5
WHO_AM_I_MPU6050 = 0x68


@dataclass(frozen=True)
class SensorErrors:
    """Sensor errors, SI inside: accelerations in g, rates in rad/s, scale errors as fractions."""

    accel_noise_g: float = 0.0                      # RMS per axis
    gyro_noise_rad_s: float = 0.0                   # RMS per axis
    gyro_bias_rad_s: tuple[float, float, float] = (0.0, 0.0, 0.0)
    accel_bias_g: tuple[float, float, float] = (0.0, 0.0, 0.0)
    accel_scale_error: tuple[float, float, float] = (0.0, 0.0, 0.0)  # 0.01 = reads 1 % high
    gyro_scale_error: tuple[float, float, float] = (0.0, 0.0, 0.0)
    who_am_i: int = WHO_AM_I_MPU6050


def _to_counts(values: np.ndarray) -> np.ndarray:
    """Round to the nearest count and saturate like the sensor's 16-bit registers."""
    return np.clip(np.rint(values), -32768, 32767).astype(np.int16)


def raw_counts(specific_force_g: np.ndarray, angular_rate_rad_s: np.ndarray,
               sensor: SensorErrors, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """Raw (accel, gyro) int16 counts (n,3) each, from ideal readings with errors and seeded noise.

    specific_force_g: (n,3) in g; angular_rate_rad_s: (n,3) in rad/s; noise drawn from `rng`
    (accel first, then gyro, so a seed gives the same counts everywhere).
    """
    sf = np.asarray(specific_force_g, dtype=float)
    w = np.asarray(angular_rate_rad_s, dtype=float)
    accel_noise = rng.standard_normal(sf.shape) * sensor.accel_noise_g
    gyro_noise = rng.standard_normal(w.shape) * sensor.gyro_noise_rad_s
    accel_g = sf * (1.0 + np.asarray(sensor.accel_scale_error)) + np.asarray(sensor.accel_bias_g) + accel_noise
    gyro = w * (1.0 + np.asarray(sensor.gyro_scale_error)) + np.asarray(sensor.gyro_bias_rad_s) + gyro_noise
    return _to_counts(accel_g * ACCEL_COUNTS_PER_G), _to_counts(np.degrees(gyro) * GYRO_COUNTS_PER_DPS)
