"""Scripted tilt traces (YAML): keyframes, shaking, sensor errors, faults.

File units: seconds, degrees, mg, deg/s. Inside (`TiltScript`): SI (s, rad, g, rad/s).
Read by sim.yaml_reader (the project's one YAML reader: YAML 1.2 numbers and booleans, no
duplicate keys, nesting limited); errors raise ScriptError, a rig.errors.BadInput, as
"FILE:LINE: message" (the line of the offending key/value). A script whose duration times rate
would need more memory than rig.validate's limit is refused when it is read.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import yaml

from rig import validate
from rig.errors import BadInput
from rig.imu_model import SensorErrors
from rig.trajectory import INTERPOLATIONS, Keyframe, Shake, Trajectory
from sim.yaml_reader import Reader, YamlInputError, read_file

FAULT_KINDS = ("garbage", "crc_error", "gap", "truncate", "unplug")


@dataclass(frozen=True)
class Fault:
    """A fault injected at time `at` (s): garbage (`bytes` random bytes), crc_error, gap
    (`duration` s of frames not sent), truncate (one frame cut short), unplug (sensor off the
    bus for `duration` s)."""

    at: float
    kind: str
    bytes: int = 0
    duration: float = 0.0


@dataclass
class TiltScript:
    """A loaded tilt script, SI inside. `trajectory` gives the truth."""

    name: str
    rate_hz: int
    seed: int
    duration: float
    interpolation: str
    keyframes: list[Keyframe]
    shake: list[Shake] = field(default_factory=list)
    sensor: SensorErrors = field(default_factory=SensorErrors)
    faults: list[Fault] = field(default_factory=list)
    path: str | None = None

    @property
    def trajectory(self) -> Trajectory:
        """The keyframed trajectory with its shaking."""
        return Trajectory(self.keyframes, self.interpolation, self.shake)

    def sample_times(self) -> np.ndarray:
        """Times (s) of the SAMPLE frames: 0, 1/rate, ... up to and including `duration`."""
        n = int(math.floor(self.duration * self.rate_hz + 1e-9)) + 1
        return np.arange(n) / float(self.rate_hz)


# --- reading (through sim.yaml_reader, the project's one YAML reader) --------------------------

class ScriptError(BadInput, YamlInputError):
    """A tilt script that cannot be used: `FILE:LINE: message` (a BadInput of rig, exit code 2)."""


MAX_TIME_S = 1e9        # keyframe times and durations (31 years: the memory estimate decides)
MAX_SEED = 2 ** 32 - 1  # the emulated board takes a 32-bit seed
# Peak memory to synthesize one SAMPLE (numpy truth and counts, the frame list, the joined chunks)
# and to tabulate one millisecond for the emulated board: tracemalloc's peaks were 524 and 280
# bytes (60 s at 1 kHz); three and 1.4 times that leave room for the trace or schedule built next.
SYNTH_BYTES_PER_SAMPLE = 1600
TABLE_BYTES_PER_ROW = 400


def _keyframes(r: Reader, node) -> list[Keyframe]:
    items = r.sequence(node, "keyframes", min_items=1)
    frames, last_t = [], None
    for i, item in enumerate(items):
        what = f"keyframe {i}"
        m = r.mapping(item, what, ("t", "pitch", "roll", "yaw"), required=("t",))
        t = float(r.number(m["t"], f"{what}: t", 0, MAX_TIME_S))
        if last_t is not None and t <= last_t:
            raise r.fail(m["t"], f"{what}: t = {t} must be later than the previous keyframe ({last_t})")
        last_t = t
        angles = {k: math.radians(r.number(m[k], f"{what}: {k}", -360, 360)) if k in m else 0.0
                  for k in ("pitch", "roll", "yaw")}
        if abs(angles["pitch"]) >= math.radians(90):
            raise r.fail(m["pitch"], f"{what}: pitch must be strictly between -90 and 90 degrees")
        frames.append(Keyframe(t=t, **angles))
    return frames


def _shake(r: Reader, node) -> list[Shake]:
    out = []
    for i, item in enumerate(r.sequence(node, "shake")):
        what = f"shake {i}"
        m = r.mapping(item, what, ("from", "to", "amplitude_g", "freq_hz", "axis"),
                      required=("from", "to", "amplitude_g", "freq_hz"))
        start = float(r.number(m["from"], f"{what}: from", 0, MAX_TIME_S))
        end = float(r.number(m["to"], f"{what}: to", 0, MAX_TIME_S))
        if end <= start:
            raise r.fail(m["to"], f"{what}: 'to' must be later than 'from'")
        axis = (1.0, 0.0, 0.0)
        if "axis" in m:
            axis = tuple(float(v) for v in r.vector(m["axis"], f"{what}: axis", 3, minimum=-1e6, maximum=1e6))
            if not any(axis):
                raise r.fail(m["axis"], f"{what}: axis must not be zero")
        out.append(Shake(start, end, float(r.number(m["amplitude_g"], f"{what}: amplitude_g", 0, 16)),
                         float(r.number(m["freq_hz"], f"{what}: freq_hz", 0, 1000)), axis))
    return out


_SENSOR_KEYS = ("accel_noise_mg", "gyro_noise_dps", "gyro_bias_dps", "accel_bias_mg",
                "accel_scale_error", "gyro_scale_error", "who_am_i")


def _sensor(r: Reader, node) -> SensorErrors:
    m = r.mapping(node, "sensor", _SENSOR_KEYS)
    kw = {}

    def vec(key, lo, hi):
        return tuple(float(v) for v in r.vector(m[key], f"sensor: {key}", 3, minimum=lo, maximum=hi))

    if "accel_noise_mg" in m:
        kw["accel_noise_g"] = r.number(m["accel_noise_mg"], "sensor: accel_noise_mg", 0, 16000) / 1000.0
    if "gyro_noise_dps" in m:
        kw["gyro_noise_rad_s"] = math.radians(r.number(m["gyro_noise_dps"], "sensor: gyro_noise_dps", 0, 2000))
    if "gyro_bias_dps" in m:
        kw["gyro_bias_rad_s"] = tuple(math.radians(v) for v in vec("gyro_bias_dps", -2000, 2000))
    if "accel_bias_mg" in m:
        kw["accel_bias_g"] = tuple(v / 1000.0 for v in vec("accel_bias_mg", -16000, 16000))
    for key in ("accel_scale_error", "gyro_scale_error"):
        if key in m:
            kw[key] = vec(key, -1, 1)
    if "who_am_i" in m:
        kw["who_am_i"] = int(r.number(m["who_am_i"], "sensor: who_am_i", 0, 255, integer=True))
    return SensorErrors(**kw)


def _faults(r: Reader, node) -> list[Fault]:
    out = []
    for i, item in enumerate(r.sequence(node, "faults")):
        what = f"fault {i}"
        m = r.mapping(item, what, ("at", "kind", "bytes", "duration"), required=("at", "kind"))
        kind = r.text(m["kind"], f"{what}: kind", FAULT_KINDS)
        at = float(r.number(m["at"], f"{what}: at", 0, MAX_TIME_S))
        nbytes, duration = 0, 0.0
        if kind == "garbage":
            if "bytes" not in m:
                raise r.fail(item, f"{what}: garbage needs 'bytes'")
            nbytes = int(r.number(m["bytes"], f"{what}: bytes", 1, 1_000_000, integer=True))
        elif "bytes" in m:
            raise r.fail(r.key(item, "bytes"), f"{what}: 'bytes' only applies to garbage")
        if kind in ("gap", "unplug"):
            if "duration" not in m:
                raise r.fail(item, f"{what}: {kind} needs 'duration'")
            duration = float(r.number(m["duration"], f"{what}: duration", 0, MAX_TIME_S))
        elif "duration" in m:
            raise r.fail(r.key(item, "duration"), f"{what}: 'duration' only applies to gap and unplug")
        out.append(Fault(at, kind, nbytes, duration))
    return out


_TOP_KEYS = ("name", "rate_hz", "seed", "duration", "interpolation", "keyframes", "shake", "sensor", "faults")


def parse_script(text: str, path: str = "<script>") -> TiltScript:
    """Parse the YAML text of a tilt script; `path` names it in error messages (ScriptError,
    a BadInput: `FILE:LINE: message`)."""
    r = Reader(path, ScriptError)
    root = r.root(text)
    if root is None:
        raise ScriptError(f"{path}:1: the file is empty")
    m = r.mapping(root, "the script", _TOP_KEYS, required=("keyframes",))
    keyframes = _keyframes(r, m["keyframes"])
    name = str(r.text(m["name"], "name")) if "name" in m else Path(path).stem
    rate = int(r.number(m["rate_hz"], "rate_hz", 1, 10000, integer=True)) if "rate_hz" in m else 200
    seed = int(r.number(m["seed"], "seed", 0, MAX_SEED, integer=True)) if "seed" in m else 0
    duration = keyframes[-1].t
    if "duration" in m:
        duration = float(r.number(m["duration"], "duration", 0, MAX_TIME_S))
    _check_memory(r, m.get("duration") or m["keyframes"], duration, rate)
    interpolation = r.text(m["interpolation"], "interpolation", INTERPOLATIONS) if "interpolation" in m else "smooth"
    shake = _shake(r, m["shake"]) if "shake" in m else []
    sensor = _sensor(r, m["sensor"]) if "sensor" in m else SensorErrors()
    faults = _faults(r, m["faults"]) if "faults" in m else []
    return TiltScript(name=name, rate_hz=rate, seed=seed, duration=duration, interpolation=interpolation,
                      keyframes=keyframes, shake=shake, sensor=sensor, faults=faults, path=path)


def memory_estimate(duration_s: float, rate_hz: int) -> int:
    """Bytes a script of this length needs at its peak: synthesizing its samples, or tabulating
    its truth at 1 kHz for the emulated board, whichever is more."""
    samples = math.floor(duration_s * rate_hz + 1e-9) + 1
    rows = math.ceil((duration_s + 1.0) * 1000) + 1
    return max(samples * SYNTH_BYTES_PER_SAMPLE, rows * TABLE_BYTES_PER_ROW)


def _check_memory(r: Reader, node, duration: float, rate: int) -> None:
    try:
        validate.check_memory(memory_estimate(duration, rate),
                              f"a duration of {duration:g} s at {rate} Hz ({math.floor(duration * rate) + 1} samples)")
    except BadInput as exc:
        raise r.fail(node, str(exc)) from None


def load_script(path) -> TiltScript:
    """Load a tilt script from a YAML file; ScriptError (a BadInput) names the file and line."""
    return parse_script(read_file(path, "file", ScriptError), str(Path(path)))


# --- writing ------------------------------------------------------------------------------------

def _num(x: float) -> float | int:
    """Compact number for the file: integers stay integers, floats rounded to 9 significant digits."""
    x = float(x)
    if x.is_integer() and abs(x) < 1e15:
        return int(x)
    return float(f"{x:.9g}")


def _keyframe_dict(k) -> dict:
    if isinstance(k, Keyframe):
        d = {"t": k.t, "pitch": math.degrees(k.pitch), "roll": math.degrees(k.roll), "yaw": math.degrees(k.yaw)}
    else:
        d = dict(k)
    out = {"t": _num(d["t"])}
    for key in ("pitch", "roll", "yaw"):
        if key in d and (key != "yaw" or d[key]):
            out[key] = _num(d[key])
    return out


def _shake_dict(s) -> dict:
    if isinstance(s, Shake):
        return {"from": _num(s.from_s), "to": _num(s.to_s), "amplitude_g": _num(s.amplitude_g),
                "freq_hz": _num(s.freq_hz), "axis": [_num(a) for a in s.axis]}
    return dict(s)


def _sensor_dict(s) -> dict:
    if isinstance(s, SensorErrors):
        return {
            "accel_noise_mg": _num(s.accel_noise_g * 1000.0),
            "gyro_noise_dps": _num(math.degrees(s.gyro_noise_rad_s)),
            "gyro_bias_dps": [_num(math.degrees(v)) for v in s.gyro_bias_rad_s],
            "accel_bias_mg": [_num(v * 1000.0) for v in s.accel_bias_g],
            "accel_scale_error": [_num(v) for v in s.accel_scale_error],
            "gyro_scale_error": [_num(v) for v in s.gyro_scale_error],
            "who_am_i": int(s.who_am_i),
        }
    return dict(s)


def _fault_dict(f) -> dict:
    if isinstance(f, Fault):
        d = {"at": _num(f.at), "kind": f.kind}
        if f.kind == "garbage":
            d["bytes"] = f.bytes
        if f.kind in ("gap", "unplug"):
            d["duration"] = _num(f.duration)
        return d
    return dict(f)


class _FlowList(list):
    """A list written in YAML flow style ([a, b, c])."""


class _FlowDict(dict):
    """A mapping written in YAML flow style ({k: v})."""


class _Dumper(yaml.SafeDumper):
    pass


_Dumper.add_representer(_FlowList, lambda d, v: d.represent_sequence("tag:yaml.org,2002:seq", v, flow_style=True))
_Dumper.add_representer(_FlowDict, lambda d, v: d.represent_mapping("tag:yaml.org,2002:map", v.items(), flow_style=True))


def _flow(d: dict) -> _FlowDict:
    return _FlowDict({k: _FlowList(v) if isinstance(v, (list, tuple)) else v for k, v in d.items()})


def write_script(path, keyframes, **fields) -> Path:
    """Write a tilt script file. `keyframes`: Keyframe objects (rad) or dicts in file units
    (t s, pitch/roll/yaw deg). `fields`: name, rate_hz, seed, duration, interpolation, shake,
    sensor, faults (dataclasses from this package, or dicts in file units). Returns the path."""
    unknown = set(fields) - set(_TOP_KEYS)
    if unknown:
        raise ValueError(f"unknown script fields: {', '.join(sorted(unknown))}")
    doc = {}
    for key in ("name", "rate_hz", "seed", "duration", "interpolation"):
        if fields.get(key) is not None:
            value = fields[key]
            doc[key] = _num(value) if key == "duration" else value
    doc["keyframes"] = [_flow(_keyframe_dict(k)) for k in keyframes]
    if fields.get("shake"):
        doc["shake"] = [_flow(_shake_dict(s)) for s in fields["shake"]]
    if fields.get("sensor") is not None:
        doc["sensor"] = {k: _FlowList(v) if isinstance(v, (list, tuple)) else v
                         for k, v in _sensor_dict(fields["sensor"]).items()}
    if fields.get("faults"):
        doc["faults"] = [_flow(_fault_dict(f)) for f in fields["faults"]]
    p = Path(path)
    p.write_text(yaml.dump(doc, Dumper=_Dumper, sort_keys=False, default_flow_style=False, width=100))
    return p


def script_to_file_fields(script: TiltScript) -> dict:
    """The fields of `script` as write_script() takes them (for saving a loaded script again)."""
    return {"name": script.name, "rate_hz": script.rate_hz, "seed": script.seed, "duration": script.duration,
            "interpolation": script.interpolation, "shake": script.shake, "sensor": script.sensor,
            "faults": script.faults}
