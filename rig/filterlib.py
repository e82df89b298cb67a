"""ctypes binding of the firmware's tilt filter and accelerometer calibration (firmware/core).

The functions run from the host build of the C core, `firmware/build/host/libtiltcore.so`
(`make -C firmware host`; loaded by rig.hostlib, rebuilt on first use when missing or stale), so the host computes
exactly what the ATmega328P computes. Counts: accel 8192 per g, gyro 65.5 per deg/s, board frame.
"""
from __future__ import annotations

import ctypes
from pathlib import Path

import numpy as np

from rig import hostlib

ROOT = hostlib.ROOT
FIRMWARE = hostlib.FIRMWARE
LIBRARY = hostlib.LIBRARY

FLAG_ACCEL_REJECTED = 0x01
FLAG_GYRO_BIAS_LEARNING = 0x02
FLAG_STILL = 0x04
FLAG_RECOVERING = 0x80

CAL_OK, CAL_BAD_COUNT, CAL_NOT_LEVEL, CAL_BAD_RANGE = 0, 1, 2, 3
CAL_RESULTS = {CAL_OK: "ok", CAL_BAD_COUNT: "no samples", CAL_NOT_LEVEL: "wrong pose",
               CAL_BAD_RANGE: "offset or scale out of range"}

_I16x3 = ctypes.c_int16 * 3
_I32x3 = ctypes.c_int32 * 3
_lib: ctypes.CDLL | None = None


class AccelCalStruct(ctypes.Structure):
    """tf_accel_cal of firmware/core/accel_cal.h."""

    _fields_ = [("offset", ctypes.c_int16 * 3), ("scale_q14", ctypes.c_int16 * 3), ("valid", ctypes.c_uint8)]


build_library = hostlib.build_library
library_is_stale = hostlib.library_is_stale

def _protos() -> dict:
    vp, u16, u8 = ctypes.c_void_p, ctypes.c_uint16, ctypes.c_uint8
    i16p, i32p = ctypes.POINTER(ctypes.c_int16), ctypes.POINTER(ctypes.c_int32)
    cal_p = ctypes.POINTER(AccelCalStruct)
    return {
        "tf_filter_size": ([], u16),
        "tf_init": ([vp, u16], None),
        "tf_set_rate": ([vp, u16], None),
        "tf_reset": ([vp], None),
        "tf_reconverge": ([vp], None),
        "tf_update": ([vp, i16p, i16p], None),
        "tf_gravity_q14": ([vp, i16p], None),
        "tf_gravity_q30": ([vp, i32p], None),
        "tf_flags": ([vp], u8),
        "tf_set_gyro_bias": ([vp, i16p], None),
        "tf_gyro_bias_q16": ([vp, i32p], None),
        "tf_accel_cal_identity": ([cal_p], None),
        "tf_accel_cal_apply": ([cal_p, i16p, i16p], None),
        "tf_accel_cal_level": ([cal_p, i32p, u16], u8),
        "tf_accel_cal_six": ([cal_p, i32p, ctypes.POINTER(u16)], u8),
    }


def load(path: Path | None = None) -> ctypes.CDLL:
    """The host core library (rig.hostlib: rebuilt first if missing or older than its sources)
    with the filter prototypes declared; `path`: another build of it, loaded as it is."""
    global _lib
    if path is None:
        if _lib is None:
            _lib = hostlib.declare(hostlib.library(), _protos())
        return _lib
    return hostlib.declare(hostlib.open_library(Path(path)), _protos(), Path(path))


def _i16_ptr(a: np.ndarray):
    return a.ctypes.data_as(ctypes.POINTER(ctypes.c_int16))


class TiltFilter:
    """One tf_filter of the C core: feed calibrated counts, read the gravity direction (down)."""

    def __init__(self, rate_hz: int = 200, lib: ctypes.CDLL | None = None):
        self._lib = lib or load()
        self._buf = ctypes.create_string_buffer(int(self._lib.tf_filter_size()))
        self._lib.tf_init(self._buf, int(rate_hz))

    def set_rate(self, rate_hz: int) -> None:
        """Change the sample rate (Hz), keeping estimate and bias."""
        self._lib.tf_set_rate(self._buf, int(rate_hz))

    def reset(self) -> None:
        """Re-initialise from the next accelerometer sample (after sensor loss)."""
        self._lib.tf_reset(self._buf)

    def reconverge(self) -> None:
        """The accelerometer calibration changed: fast gain for 1/2 s, estimate and bias kept."""
        self._lib.tf_reconverge(self._buf)

    def set_gyro_bias(self, bias_counts) -> None:
        """Set the gyro bias (counts, 3) and end the start-up learning."""
        self._lib.tf_set_gyro_bias(self._buf, _I16x3(*(int(b) for b in bias_counts)))

    def update(self, accel, gyro) -> None:
        """One step with accel (3 counts, 8192/g) and gyro (3 counts, 65.5 per deg/s)."""
        self._lib.tf_update(self._buf, _I16x3(*(int(v) for v in accel)), _I16x3(*(int(v) for v in gyro)))

    @property
    def gravity_q14(self) -> tuple[int, int, int]:
        """Gravity (down), board frame, Q14 ints, as the SAMPLE frame carries it."""
        out = _I16x3()
        self._lib.tf_gravity_q14(self._buf, out)
        return tuple(out)

    @property
    def gravity_q30(self) -> tuple[int, int, int]:
        """Gravity (down), board frame, Q30 ints (the filter's state)."""
        out = _I32x3()
        self._lib.tf_gravity_q30(self._buf, out)
        return tuple(out)

    @property
    def gravity(self) -> np.ndarray:
        """Gravity (down), board frame, float unit vector from the Q30 state."""
        return np.array(self.gravity_q30, dtype=float) / float(1 << 30)

    @property
    def flags(self) -> int:
        """FLAG_* bits of the last update."""
        return int(self._lib.tf_flags(self._buf))

    @property
    def gyro_bias_counts(self) -> np.ndarray:
        """Gyro bias estimate, counts (float, from Q16)."""
        out = _I32x3()
        self._lib.tf_gyro_bias_q16(self._buf, out)
        return np.array(tuple(out), dtype=float) / 65536.0

    def run(self, accel: np.ndarray, gyro: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Feed (n,3) int16 accel and gyro counts; returns gravity Q30 (n,3) int32, gravity Q14
        (n,3) int16 and flags (n,) uint8 after each update."""
        accel = np.ascontiguousarray(accel, dtype=np.int16)
        gyro = np.ascontiguousarray(gyro, dtype=np.int16)
        if accel.shape != gyro.shape or accel.ndim != 2 or accel.shape[1] != 3:
            raise ValueError(f"accel and gyro must both be (n, 3), got {accel.shape} and {gyro.shape}")
        n = len(accel)
        q30 = np.empty((n, 3), dtype=np.int32)
        q14 = np.empty((n, 3), dtype=np.int16)
        flags = np.empty(n, dtype=np.uint8)
        lib, buf = self._lib, self._buf
        a_base, g_base = accel.ctypes.data, gyro.ctypes.data
        q30_base, q14_base = q30.ctypes.data, q14.ctypes.data
        i16p, i32p = ctypes.POINTER(ctypes.c_int16), ctypes.POINTER(ctypes.c_int32)
        for i in range(n):
            lib.tf_update(buf, ctypes.cast(a_base + 6 * i, i16p), ctypes.cast(g_base + 6 * i, i16p))
            lib.tf_gravity_q30(buf, ctypes.cast(q30_base + 12 * i, i32p))
            lib.tf_gravity_q14(buf, ctypes.cast(q14_base + 6 * i, i16p))
            flags[i] = lib.tf_flags(buf)
        return q30, q14, flags


class AccelCal:
    """One tf_accel_cal of the C core: offset and scale per axis, solved from averaged poses."""

    def __init__(self, lib: ctypes.CDLL | None = None):
        self._lib = lib or load()
        self.struct = AccelCalStruct()
        self._lib.tf_accel_cal_identity(ctypes.byref(self.struct))

    @property
    def offset(self) -> tuple[int, int, int]:
        """Offsets, counts."""
        return tuple(self.struct.offset)

    @property
    def scale_q14(self) -> tuple[int, int, int]:
        """Scales, Q14 (16384 = 1.0)."""
        return tuple(self.struct.scale_q14)

    @property
    def valid(self) -> bool:
        """True once solved."""
        return bool(self.struct.valid)

    def apply(self, raw: np.ndarray) -> np.ndarray:
        """Calibrated counts (n,3) int16 from raw counts (n,3) (or one (3,) sample)."""
        raw = np.ascontiguousarray(np.atleast_2d(raw), dtype=np.int16)
        out = np.empty_like(raw)
        cal = ctypes.byref(self.struct)
        for i in range(len(raw)):
            self._lib.tf_accel_cal_apply(cal, _i16_ptr(raw[i]), _i16_ptr(out[i]))
        return out

    def level(self, raw_still: np.ndarray) -> int:
        """Flat-on-desk calibration from raw samples (n,3) of the still, level board; CAL_* code."""
        raw_still = np.asarray(raw_still, dtype=np.int64)
        sums = _I32x3(*(int(v) for v in raw_still.sum(axis=0)))
        return int(self._lib.tf_accel_cal_level(ctypes.byref(self.struct), sums, len(raw_still)))

    def six(self, poses: list[np.ndarray]) -> int:
        """Six-position calibration from raw samples of poses +x,-x,+y,-y,+z,-z up; CAL_* code."""
        if len(poses) != 6:
            raise ValueError(f"six poses needed, got {len(poses)}")
        sums = (ctypes.c_int32 * 18)(*(int(v) for p in poses for v in np.asarray(p, dtype=np.int64).sum(axis=0)))
        counts = (ctypes.c_uint16 * 6)(*(len(p) for p in poses))
        return int(self._lib.tf_accel_cal_six(ctypes.byref(self.struct), sums, counts))
