"""Start-up motions: a board in a person's hand while it boots, then held still.

The scripts in `rig/data/startup/` tilt the board around by hand (different speeds, tilts up to
30 deg, yaw, a little hand translation) during its first 3 s after reset and then hold it still
(at a tilt, put down flat, upside down). The board counts as held still from the first keyframe
of its final hold (the last keyframes with the same angles; no shaking after it). Measured from
then on, for a filter's gravity against the truth:

- time to 1 deg: the time after the hand stops from which the tilt error stays under 1 deg up
  to the end of the script (0 when it never reaches 1 deg after the hand stops);
- RMS and maximum of the tilt error from 0.5 s after the hand stops to the end.

Goal (issue 17): time to 1 deg <= 0.5 s and RMS after <= 1 deg, on the emulated board.
Fusion (imufusion) runs on the same raw counts as shipped: its own start-up gain ramp and its
own `Bias` from a zero offset, since no still start-up exists to average; and, as its best case,
given the script's true gyro bias (an oracle no board has).
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from rig import accuracy
from rig.script import TiltScript, load_script

STARTUP_DIR = Path(__file__).resolve().parent / "data" / "startup"
SETTLE_LIMIT_DEG = 1.0
SETTLE_GOAL_S = 0.5
RMS_GOAL_DEG = 1.0


def scripts() -> list[TiltScript]:
    """The start-up motion scripts, by file name."""
    return [load_script(p) for p in sorted(STARTUP_DIR.glob("*.yaml"))]


def held_still_from(script: TiltScript) -> float:
    """Time (s) from which the board is held still to the end: the first keyframe of the final
    run of keyframes with the same angles, and no shaking after it."""
    frames = script.keyframes
    k = len(frames) - 1
    last = frames[-1]
    while k > 0 and (frames[k - 1].pitch, frames[k - 1].roll, frames[k - 1].yaw) == (last.pitch, last.roll, last.yaw):
        k -= 1
    t = frames[k].t
    for sh in script.shake:
        t = max(t, sh.to_s)
    return float(t)


@dataclass
class Settling:
    """How one filter settled after the hand stopped."""

    time_to_limit_s: float  # from the hand stopping until the error stays under the limit
    rms_after_deg: float    # RMS error from SETTLE_GOAL_S after the hand stopped to the end
    max_after_deg: float

    @property
    def reached(self) -> bool:
        return self.time_to_limit_s <= SETTLE_GOAL_S and self.rms_after_deg <= RMS_GOAL_DEG


def settling(t: np.ndarray, err_deg: np.ndarray, t_still: float, rate_hz: int,
             limit_deg: float = SETTLE_LIMIT_DEG) -> Settling:
    """Settling of tilt errors `err_deg` at times `t` after the board is held still at t_still."""
    after = t >= t_still
    bad = np.nonzero(after & (err_deg >= limit_deg))[0]
    time_to = 0.0 if len(bad) == 0 else float(t[bad[-1]] + 1.0 / rate_hz - t_still)
    late = t >= t_still + SETTLE_GOAL_S
    return Settling(time_to, accuracy.rms(err_deg[late]), float(err_deg[late].max()))


def run_fusion_as_shipped(t: np.ndarray, accel: np.ndarray, gyro: np.ndarray, rate_hz: int,
                          offset_dps=None) -> np.ndarray:
    """imufusion on raw counts with its defaults for a start: gain 0.5 with its start-up ramp,
    acceleration rejection 10 deg, rejection timeout 5 s, its Bias from a zero offset
    (stationary below 3 deg/s for 3 s), or from `offset_dps` (3,) when given; gravity down (n,3)."""
    import imufusion

    accel_g = accel.astype(float) / accuracy.ACCEL_COUNTS_PER_G
    gyro_dps = gyro.astype(float) / accuracy.GYRO_COUNTS_PER_DPS
    ahrs = imufusion.Ahrs()
    ahrs.set_settings(imufusion.AhrsSettings(
        sample_rate=float(rate_hz), convention=imufusion.CONVENTION_NWU, gain=0.5, gyroscope_range=500.0,
        acceleration_rejection=10.0, magnetic_rejection=0.0, rejection_timeout=accuracy.FUSION_REJECTION_TIMEOUT_S))
    bias = imufusion.Bias()
    bias.set_settings(imufusion.BiasSettings(sample_rate=float(rate_hz), stationary_threshold=3.0,
                                             stationary_period=3.0))
    if offset_dps is not None:
        bias.set_offset(np.asarray(offset_dps, dtype=float))
    out = np.empty_like(accel_g)
    for i in range(len(accel_g)):
        ahrs.update_no_magnetometer(bias.update(gyro_dps[i]), accel_g[i])
        out[i] = -np.asarray(ahrs.get_gravity())
    return out


@dataclass
class StartupResult:
    """One start-up script: ours (gravity from the Q14 output) and Fusion's settling."""

    name: str
    t_still: float
    ours: Settling
    fusion: Settling
    fusion_known_bias: Settling  # Fusion given the script's true gyro bias (an oracle: its best case)
    ours_err: np.ndarray
    t: np.ndarray


def evaluate_counts(script: TiltScript, t: np.ndarray, gravity_ours: np.ndarray, accel: np.ndarray,
                    gyro: np.ndarray) -> StartupResult:
    """Settling of our gravity output (n,3 unit vectors) and Fusion's on the same raw counts."""
    truth = script.trajectory.truth(t).gravity
    t_still = held_still_from(script)
    ours = accuracy.tilt_error_deg(gravity_ours, truth)
    fusion = accuracy.tilt_error_deg(run_fusion_as_shipped(t, accel, gyro, script.rate_hz), truth)
    known = np.degrees(script.sensor.gyro_bias_rad_s)
    oracle = accuracy.tilt_error_deg(run_fusion_as_shipped(t, accel, gyro, script.rate_hz, known), truth)
    return StartupResult(script.name, t_still, settling(t, ours, t_still, script.rate_hz),
                         settling(t, fusion, t_still, script.rate_hz), settling(t, oracle, t_still, script.rate_hz),
                         ours, t)


def evaluate_host(script: TiltScript) -> StartupResult:
    """Our filter through the host library on counts from rig.imu_model (uncalibrated)."""
    run = accuracy.raw_run(script, "none")
    gravity, _flags = accuracy.run_ours(run)
    return evaluate_counts(script, run.t, gravity, run.accel, run.gyro)


def evaluate_board(script: TiltScript) -> StartupResult:
    """The firmware's own SAMPLE gravity on the emulated board, Fusion on the SAMPLEs' raw counts."""
    run = accuracy.run_on_emulated_board(script)
    return evaluate_counts(script, run.t, run.gravity_q14.astype(float) / 16384, run.accel, run.gyro)


__all__ = ["STARTUP_DIR", "scripts", "held_still_from", "settling", "Settling", "StartupResult",
           "evaluate_host", "evaluate_board", "evaluate_counts", "run_fusion_as_shipped"]
