"""Tilt-filter accuracy harness: our C filter against x-io Fusion, accelerometer-only tilt and the
hobby Euler-angle complementary filter, all on the same raw MPU-6050 samples.

Raw counts come from `rig.imu_model` (noise, gyro and accel bias, scale error, 16-bit rounding)
on the truth of a scripted trajectory (`rig/data/accuracy.yaml` by default). The accelerometer is
calibrated (or not) with the firmware's own calibration math from simulated still poses. Tilt
error = angle between estimated and true gravity; RMS and maximum per segment.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path

import numpy as np

from rig import filterlib
from rig.imu_model import ACCEL_COUNTS_PER_G, GYRO_COUNTS_PER_DPS, SensorErrors, raw_counts
from rig.script import TiltScript, load_script
from rig.trajectory import gravity_from_euler

TRAJECTORY = Path(str(resources.files("rig") / "data" / "accuracy.yaml"))

# (name, start s, end s) of rig/data/accuracy.yaml, contiguous.
SEGMENTS = (
    ("still start", 0.0, 3.0),
    ("slow tilts to 35 deg", 3.0, 20.0),
    ("flicks to 300 deg/s", 20.0, 28.0),
    ("to the shake pose", 28.0, 31.0),
    ("shaking 1.5 g, 5-10 Hz", 31.0, 41.0),
    ("yaw turn at 30 deg tilt", 41.0, 52.0),
    ("level and hold", 52.0, 56.01),
)
FILTERS = ("ours", "fusion", "accel_only", "euler_cf")
FILTER_TITLES = {"ours": "our C filter", "fusion": "Fusion 1.3", "accel_only": "accel only",
                 "euler_cf": "Euler CF 0.98"}
CALIBRATIONS = ("six", "level", "none")
STARTUP_S = 2.0          # start-up gyro average (s), given to every gyro-based filter
CAL_POSE_S = 1.0         # length of each calibration pose (s)
CAL_POSE_TILT_DEG = 1.5  # how far off the ideal pose the user holds the board
FUSION_REJECTION_TIMEOUT_S = 5.0  # imufusion 1.3 takes the rejection timeout in seconds


@dataclass
class RawRun:
    """Truth and raw samples of one trajectory; accel counts already calibrated as named."""

    t: np.ndarray               # (n,) s
    gravity_true: np.ndarray    # (n,3) unit, down, board frame
    accel: np.ndarray           # (n,3) int16 counts, after calibration
    gyro: np.ndarray            # (n,3) int16 counts
    rate_hz: int
    calibration: str
    cal: filterlib.AccelCal | None = None


@dataclass
class Result:
    """Tilt errors (deg) of every filter on one RawRun."""

    run: RawRun
    errors_deg: dict[str, np.ndarray] = field(default_factory=dict)
    flags: np.ndarray | None = None   # our filter's flags per sample

    def segment_stats(self, name: str) -> list[tuple[str, float, float]]:
        """(segment, RMS deg, max deg) per segment, then ("overall", ...), for filter `name`."""
        err, t = self.errors_deg[name], self.run.t
        rows = []
        for seg, t0, t1 in SEGMENTS:
            sel = (t >= t0) & (t < t1)
            rows.append((seg, rms(err[sel]), float(err[sel].max())))
        rows.append(("overall", rms(err), float(err.max())))
        return rows

    def overall_rms(self, name: str) -> float:
        """RMS tilt error over the whole trajectory (deg)."""
        return rms(self.errors_deg[name])

    def segment_max(self, name: str, segment: str) -> float:
        """Maximum tilt error in one segment (deg)."""
        return next(m for s, _r, m in self.segment_stats(name) if s == segment)

    def settle_time(self, name: str, limit_deg: float = 1.0) -> float:
        """Time (s) after which the error stays under limit_deg for the rest of the still start."""
        t0, t1 = SEGMENTS[0][1], SEGMENTS[0][2]
        sel = (self.run.t >= t0) & (self.run.t < t1)
        err, t = self.errors_deg[name][sel], self.run.t[sel]
        bad = np.nonzero(err >= limit_deg)[0]
        return 0.0 if len(bad) == 0 else float(t[bad[-1]] + 1.0 / self.run.rate_hz - t0)


def rms(x: np.ndarray) -> float:
    """Root mean square."""
    return float(np.sqrt(np.mean(np.square(x))))


def tilt_error_deg(est: np.ndarray, truth: np.ndarray) -> np.ndarray:
    """Angle (deg) between estimated and true gravity directions, (n,3) each."""
    est = np.asarray(est, dtype=float)
    cross = np.linalg.norm(np.cross(est, truth), axis=1)
    dot = np.einsum("ij,ij->i", est, truth)
    return np.degrees(np.arctan2(cross, dot))


# --- raw samples and calibration --------------------------------------------------------------

POSES_UP = np.array([[1, 0, 0], [-1, 0, 0], [0, 1, 0], [0, -1, 0], [0, 0, 1], [0, 0, -1]], dtype=float)


def pose_samples(up_board: np.ndarray, sensor: SensorErrors, rng: np.random.Generator, rate_hz: int,
                 tilt_deg: float = CAL_POSE_TILT_DEG) -> np.ndarray:
    """Raw accel counts (n,3) of the board held still with board axis `up_board` pointing up,
    tilted a little (tilt_deg about a random horizontal axis), for CAL_POSE_S."""
    n = int(CAL_POSE_S * rate_hz)
    axis = rng.standard_normal(3)
    axis -= axis.dot(up_board) * up_board
    axis /= np.linalg.norm(axis)
    a = math.radians(tilt_deg)
    # Rodrigues: the ideal reading (up direction in the board frame) rotated a little
    up = up_board * math.cos(a) + np.cross(axis, up_board) * math.sin(a) + axis * axis.dot(up_board) * (1 - math.cos(a))
    accel, _gyro = raw_counts(np.tile(up, (n, 1)), np.zeros((n, 3)), sensor, rng)
    return accel


def calibrate(kind: str, sensor: SensorErrors, seed: int, rate_hz: int) -> filterlib.AccelCal:
    """The firmware's accelerometer calibration from simulated still poses: "six" positions,
    "level" (flat on the desk) or "none" (identity)."""
    cal = filterlib.AccelCal()
    rng = np.random.default_rng([seed, 0xCA1])
    if kind == "six":
        code = cal.six([pose_samples(up, sensor, rng, rate_hz) for up in POSES_UP])
    elif kind == "level":
        # the method takes the desk as level: a tilted desk would become an offset
        code = cal.level(pose_samples(POSES_UP[4], sensor, rng, rate_hz, tilt_deg=0.0))
    elif kind == "none":
        code = filterlib.CAL_OK
    else:
        raise ValueError(f"calibration must be one of {CALIBRATIONS}, not {kind!r}")
    if code != filterlib.CAL_OK:
        raise RuntimeError(f"{kind} calibration failed: {filterlib.CAL_RESULTS.get(code, code)}")
    return cal


def raw_run(script: TiltScript, calibration: str = "six") -> RawRun:
    """Truth and raw samples of `script`, accel calibrated by `calibration`."""
    t = script.sample_times()
    truth = script.trajectory.truth(t)
    rng = np.random.default_rng(script.seed)
    accel, gyro = raw_counts(truth.specific_force, truth.angular_rate, script.sensor, rng)
    cal = calibrate(calibration, script.sensor, script.seed, script.rate_hz)
    if calibration != "none":
        accel = cal.apply(accel)
    return RawRun(t=t, gravity_true=truth.gravity, accel=accel, gyro=gyro, rate_hz=script.rate_hz,
                  calibration=calibration, cal=cal)


# --- the filters --------------------------------------------------------------------------------

def startup_gyro_offset_dps(gyro_dps: np.ndarray, rate_hz: int) -> np.ndarray:
    """Mean gyro rate (deg/s, 3) over the first STARTUP_S (board still)."""
    return gyro_dps[: int(STARTUP_S * rate_hz)].mean(axis=0)


def run_ours(run: RawRun) -> tuple[np.ndarray, np.ndarray]:
    """Our C filter through the host library: gravity from the Q14 output (as SAMPLE carries it)
    (n,3) float, and the flags (n,)."""
    f = filterlib.TiltFilter(run.rate_hz)
    _q30, q14, flags = f.run(run.accel, run.gyro)
    return q14.astype(float) / 16384.0, flags


def run_fusion(run: RawRun, gain: float = 0.5) -> np.ndarray:
    """x-io Fusion (imufusion 1.3): start-up gyro offset (2 s average) then its Bias; gravity
    down (n,3)."""
    import imufusion

    accel_g = run.accel.astype(float) / ACCEL_COUNTS_PER_G
    gyro_dps = run.gyro.astype(float) / GYRO_COUNTS_PER_DPS
    ahrs = imufusion.Ahrs()
    ahrs.set_settings(imufusion.AhrsSettings(
        sample_rate=float(run.rate_hz), convention=imufusion.CONVENTION_NWU, gain=gain,
        gyroscope_range=500.0, acceleration_rejection=10.0, magnetic_rejection=0.0,
        rejection_timeout=FUSION_REJECTION_TIMEOUT_S))
    bias = imufusion.Bias()
    bias.set_settings(imufusion.BiasSettings(sample_rate=float(run.rate_hz), stationary_threshold=3.0,
                                             stationary_period=3.0))
    offset = startup_gyro_offset_dps(gyro_dps, run.rate_hz)
    bias.set_offset(offset)
    out = np.empty_like(accel_g)
    n_start = int(STARTUP_S * run.rate_hz)
    for i in range(len(accel_g)):
        # during the start-up average Fusion has no offset yet (it only exists at 2 s): use the
        # running mean so far, as our filter does
        if i < n_start:
            bias.set_offset(gyro_dps[: i + 1].mean(axis=0))
        elif i == n_start:
            bias.set_offset(offset)
        ahrs.update_no_magnetometer(bias.update(gyro_dps[i]), accel_g[i])
        out[i] = -np.asarray(ahrs.get_gravity())
    return out


def run_accel_only(run: RawRun) -> np.ndarray:
    """Tilt from the accelerometer alone: gravity down = -a/|a| (n,3)."""
    a = run.accel.astype(float)
    return -a / np.linalg.norm(a, axis=1, keepdims=True)


def run_euler_cf(run: RawRun, alpha: float = 0.98) -> np.ndarray:
    """The hobby-code complementary filter on roll and pitch angles: angle = alpha * (angle +
    rate * dt) + (1 - alpha) * accel angle, body rates x/y taken as roll/pitch rates; start-up
    gyro offset removed. Gravity down (n,3)."""
    accel_g = run.accel.astype(float) / ACCEL_COUNTS_PER_G
    rates = np.radians(run.gyro.astype(float) / GYRO_COUNTS_PER_DPS)
    rates -= np.radians(startup_gyro_offset_dps(run.gyro.astype(float) / GYRO_COUNTS_PER_DPS, run.rate_hz))
    dt = 1.0 / run.rate_hz
    roll_acc = np.arctan2(accel_g[:, 1], accel_g[:, 2])
    pitch_acc = np.arctan2(-accel_g[:, 0], np.hypot(accel_g[:, 1], accel_g[:, 2]))
    roll, pitch = np.empty(len(accel_g)), np.empty(len(accel_g))
    r, p = roll_acc[0], pitch_acc[0]
    for i in range(len(accel_g)):
        r = alpha * (r + rates[i, 0] * dt) + (1 - alpha) * roll_acc[i]
        p = alpha * (p + rates[i, 1] * dt) + (1 - alpha) * pitch_acc[i]
        roll[i], pitch[i] = r, p
    return gravity_from_euler(roll, pitch)


def evaluate(script: TiltScript, calibration: str = "six", filters=FILTERS) -> Result:
    """Run the filters on one raw run of `script`; tilt errors per filter."""
    run = raw_run(script, calibration)
    result = Result(run=run)
    for name in filters:
        if name == "ours":
            est, result.flags = run_ours(run)
        elif name == "fusion":
            est = run_fusion(run)
        elif name == "accel_only":
            est = run_accel_only(run)
        elif name == "euler_cf":
            est = run_euler_cf(run)
        else:
            raise ValueError(f"unknown filter {name!r}")
        result.errors_deg[name] = tilt_error_deg(est, run.gravity_true)
    return result


@dataclass
class BoardRun:
    """What the emulated board sent for a whole script: SAMPLE fields as arrays, and the ACKs."""

    t: np.ndarray            # (n,) s, device time of each sample
    gravity_q14: np.ndarray  # (n,3) int16, the firmware's own filter output
    accel: np.ndarray        # (n,3) int16 raw counts (before the board's calibration)
    gyro: np.ndarray         # (n,3) int16 raw counts
    flags: np.ndarray        # (n,) uint8 SAMPLE flags
    acks: list
    decoder_stats: dict


def run_on_emulated_board(script: TiltScript, commands=(), timeout_s: float = 120.0) -> BoardRun:
    """Run `script` to its end on the emulated board (the firmware .elf in simavr, as fast as it
    goes); the samples up to the script's duration. `commands` (rig.protocol.Command) are sent with the start byte, so they reach the board
    in its first milliseconds of emulated time."""
    import time

    import serial

    from rig import protocol
    from rig.board import START_BYTE, BoardOptions, EmulatedBoard
    from rig.errors import Failure

    end_us = int(script.duration * 1e6)
    samples, acks = [], []
    with EmulatedBoard(script, BoardOptions(speed=0.0)) as board:
        with serial.Serial(board.port, 115200, timeout=0.2) as ser:
            ser.write(START_BYTE + b"".join(protocol.encode(c) for c in commands))
            dec = protocol.Decoder()
            deadline = time.monotonic() + timeout_s
            while not samples or samples[-1].t_us < end_us:
                if time.monotonic() > deadline:
                    raise Failure(f"emulated board: {len(samples)} samples after {timeout_s} s")
                for frame in dec.feed(ser.read(max(1, ser.in_waiting))):
                    if isinstance(frame, protocol.Sample):
                        samples.append(frame)
                    elif isinstance(frame, protocol.Ack):
                        acks.append(frame)
    samples = [x for x in samples if x.t_us <= end_us]  # the script's span, the same every run
    return BoardRun(
        t=np.array([x.t_us for x in samples], dtype=np.int64) / 1e6,
        gravity_q14=np.array([x.gravity_q14 for x in samples], dtype=np.int16),
        accel=np.array([x.accel for x in samples], dtype=np.int16),
        gyro=np.array([x.gyro for x in samples], dtype=np.int16),
        flags=np.array([x.flags for x in samples], dtype=np.uint8),
        acks=acks, decoder_stats=dec.stats.as_dict())


def load_default() -> TiltScript:
    """The fixed accuracy trajectory."""
    return load_script(TRAJECTORY)


__all__ = ["SEGMENTS", "FILTERS", "TRAJECTORY", "Result", "RawRun", "BoardRun", "evaluate", "load_default",
           "tilt_error_deg", "raw_run", "calibrate", "run_on_emulated_board"]
