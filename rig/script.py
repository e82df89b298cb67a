"""Scripted tilt traces (YAML): keyframes, shaking, sensor errors, faults.

File units: seconds, degrees, mg, deg/s. Inside (`TiltScript`): SI (s, rad, g, rad/s).
Errors raise rig.errors.BadInput as "FILE:LINE: message" (the line of the offending key/value).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import yaml

from rig.errors import BadInput
from rig.imu_model import SensorErrors
from rig.trajectory import INTERPOLATIONS, Keyframe, Shake, Trajectory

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


# --- YAML node walking with line numbers -------------------------------------------------------

class _Ctx:
    def __init__(self, path: str, loader: yaml.SafeLoader):
        self.path = path
        self.loader = loader

    def fail(self, node: yaml.Node, message: str) -> BadInput:
        return BadInput(f"{self.path}:{node.start_mark.line + 1}: {message}")

    def scalar(self, node: yaml.Node, what: str):
        if not isinstance(node, yaml.ScalarNode):
            raise self.fail(node, f"{what} must be a single value")
        return self.loader.construct_object(node, deep=True)

    def number(self, node, what, minimum=None, maximum=None, integer=False) -> float:
        value = self.scalar(node, what)
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise self.fail(node, f"{what} must be a number, not {value!r}")
        if integer and not isinstance(value, int):
            raise self.fail(node, f"{what} must be an integer, not {value!r}")
        if not math.isfinite(value):
            raise self.fail(node, f"{what} must be finite")
        if minimum is not None and value < minimum:
            raise self.fail(node, f"{what} must be >= {minimum}, not {value}")
        if maximum is not None and value > maximum:
            raise self.fail(node, f"{what} must be <= {maximum}, not {value}")
        return value

    def vector3(self, node, what) -> tuple[float, float, float]:
        if not isinstance(node, yaml.SequenceNode) or len(node.value) != 3:
            raise self.fail(node, f"{what} must be a list of 3 numbers")
        return tuple(float(self.number(item, what)) for item in node.value)

    def mapping(self, node, what, allowed, required=()) -> dict:
        """Map key -> (key_node, value_node); rejects unknown, duplicate and missing keys."""
        if not isinstance(node, yaml.MappingNode):
            raise self.fail(node, f"{what} must be a mapping")
        out = {}
        for key_node, value_node in node.value:
            key = self.scalar(key_node, f"a key of {what}")
            if key not in allowed:
                raise self.fail(key_node, f"unknown key {key!r} in {what} (allowed: {', '.join(allowed)})")
            if key in out:
                raise self.fail(key_node, f"duplicate key {key!r} in {what}")
            out[key] = (key_node, value_node)
        for key in required:
            if key not in out:
                raise self.fail(node, f"{what} lacks the key {key!r}")
        return out

    def sequence(self, node, what) -> list:
        if not isinstance(node, yaml.SequenceNode):
            raise self.fail(node, f"{what} must be a list")
        return node.value


def _keyframes(ctx: _Ctx, node) -> list[Keyframe]:
    items = ctx.sequence(node, "keyframes")
    if not items:
        raise ctx.fail(node, "keyframes must not be empty")
    frames, last_t = [], None
    for i, item in enumerate(items):
        what = f"keyframe {i}"
        m = ctx.mapping(item, what, ("t", "pitch", "roll", "yaw"), required=("t",))
        t = float(ctx.number(m["t"][1], f"{what}: t", minimum=0))
        if last_t is not None and t <= last_t:
            raise ctx.fail(m["t"][1], f"{what}: t = {t} must be later than the previous keyframe ({last_t})")
        last_t = t
        angles = {k: math.radians(ctx.number(m[k][1], f"{what}: {k}", -360, 360)) if k in m else 0.0
                  for k in ("pitch", "roll", "yaw")}
        if abs(angles["pitch"]) >= math.radians(90):
            raise ctx.fail(m["pitch"][1], f"{what}: pitch must be strictly between -90 and 90 degrees")
        frames.append(Keyframe(t=t, **angles))
    return frames


def _shake(ctx: _Ctx, node) -> list[Shake]:
    out = []
    for i, item in enumerate(ctx.sequence(node, "shake")):
        what = f"shake {i}"
        m = ctx.mapping(item, what, ("from", "to", "amplitude_g", "freq_hz", "axis"),
                        required=("from", "to", "amplitude_g", "freq_hz"))
        start = float(ctx.number(m["from"][1], f"{what}: from", minimum=0))
        end = float(ctx.number(m["to"][1], f"{what}: to", minimum=0))
        if end <= start:
            raise ctx.fail(m["to"][1], f"{what}: 'to' must be later than 'from'")
        axis = (1.0, 0.0, 0.0)
        if "axis" in m:
            axis = ctx.vector3(m["axis"][1], f"{what}: axis")
            if not any(axis):
                raise ctx.fail(m["axis"][1], f"{what}: axis must not be zero")
        out.append(Shake(start, end, float(ctx.number(m["amplitude_g"][1], f"{what}: amplitude_g", 0, 16)),
                         float(ctx.number(m["freq_hz"][1], f"{what}: freq_hz", 0, 1000)), axis))
    return out


_SENSOR_KEYS = ("accel_noise_mg", "gyro_noise_dps", "gyro_bias_dps", "accel_bias_mg",
                "accel_scale_error", "gyro_scale_error", "who_am_i")


def _sensor(ctx: _Ctx, node) -> SensorErrors:
    m = ctx.mapping(node, "sensor", _SENSOR_KEYS)
    kw = {}
    if "accel_noise_mg" in m:
        kw["accel_noise_g"] = ctx.number(m["accel_noise_mg"][1], "sensor: accel_noise_mg", 0) / 1000.0
    if "gyro_noise_dps" in m:
        kw["gyro_noise_rad_s"] = math.radians(ctx.number(m["gyro_noise_dps"][1], "sensor: gyro_noise_dps", 0))
    if "gyro_bias_dps" in m:
        kw["gyro_bias_rad_s"] = tuple(math.radians(v) for v in ctx.vector3(m["gyro_bias_dps"][1], "sensor: gyro_bias_dps"))
    if "accel_bias_mg" in m:
        kw["accel_bias_g"] = tuple(v / 1000.0 for v in ctx.vector3(m["accel_bias_mg"][1], "sensor: accel_bias_mg"))
    for key in ("accel_scale_error", "gyro_scale_error"):
        if key in m:
            kw[key] = ctx.vector3(m[key][1], f"sensor: {key}")
    if "who_am_i" in m:
        kw["who_am_i"] = int(ctx.number(m["who_am_i"][1], "sensor: who_am_i", 0, 255, integer=True))
    return SensorErrors(**kw)


def _faults(ctx: _Ctx, node) -> list[Fault]:
    out = []
    for i, item in enumerate(ctx.sequence(node, "faults")):
        what = f"fault {i}"
        m = ctx.mapping(item, what, ("at", "kind", "bytes", "duration"), required=("at", "kind"))
        kind = ctx.scalar(m["kind"][1], f"{what}: kind")
        if kind not in FAULT_KINDS:
            raise ctx.fail(m["kind"][1], f"{what}: kind must be one of {', '.join(FAULT_KINDS)}, not {kind!r}")
        at = float(ctx.number(m["at"][1], f"{what}: at", minimum=0))
        nbytes, duration = 0, 0.0
        if kind == "garbage":
            if "bytes" not in m:
                raise ctx.fail(item, f"{what}: garbage needs 'bytes'")
            nbytes = int(ctx.number(m["bytes"][1], f"{what}: bytes", 1, 1_000_000, integer=True))
        elif "bytes" in m:
            raise ctx.fail(m["bytes"][0], f"{what}: 'bytes' only applies to garbage")
        if kind in ("gap", "unplug"):
            if "duration" not in m:
                raise ctx.fail(item, f"{what}: {kind} needs 'duration'")
            duration = float(ctx.number(m["duration"][1], f"{what}: duration", minimum=0))
        elif "duration" in m:
            raise ctx.fail(m["duration"][0], f"{what}: 'duration' only applies to gap and unplug")
        out.append(Fault(at, kind, nbytes, duration))
    return out


_TOP_KEYS = ("name", "rate_hz", "seed", "duration", "interpolation", "keyframes", "shake", "sensor", "faults")


def parse_script(text: str, path: str = "<script>") -> TiltScript:
    """Parse the YAML text of a tilt script; `path` names it in error messages."""
    loader = yaml.SafeLoader(text)
    try:
        try:
            root = loader.get_single_node()
        except yaml.MarkedYAMLError as exc:
            mark = exc.problem_mark or exc.context_mark
            line = mark.line + 1 if mark else 0
            raise BadInput(f"{path}:{line}: YAML syntax error: {exc.problem or exc.context}") from None
        except yaml.YAMLError as exc:
            raise BadInput(f"{path}: YAML error: {exc}") from None
        if root is None:
            raise BadInput(f"{path}:1: the file is empty")
        ctx = _Ctx(path, loader)
        try:
            m = ctx.mapping(root, "the script", _TOP_KEYS, required=("keyframes",))
        except yaml.YAMLError as exc:
            raise BadInput(f"{path}: YAML error: {exc}") from None
        return _build(ctx, m, path)
    finally:
        loader.dispose()


def _build(ctx: _Ctx, m: dict, path: str) -> TiltScript:
    try:
        keyframes = _keyframes(ctx, m["keyframes"][1])
        name = str(ctx.scalar(m["name"][1], "name")) if "name" in m else Path(path).stem
        rate = int(ctx.number(m["rate_hz"][1], "rate_hz", 1, 10000, integer=True)) if "rate_hz" in m else 200
        seed = int(ctx.number(m["seed"][1], "seed", 0, integer=True)) if "seed" in m else 0
        duration = keyframes[-1].t
        if "duration" in m:
            duration = float(ctx.number(m["duration"][1], "duration", minimum=0))
        interpolation = "smooth"
        if "interpolation" in m:
            interpolation = ctx.scalar(m["interpolation"][1], "interpolation")
            if interpolation not in INTERPOLATIONS:
                raise ctx.fail(m["interpolation"][1],
                               f"interpolation must be one of {', '.join(INTERPOLATIONS)}, not {interpolation!r}")
        shake = _shake(ctx, m["shake"][1]) if "shake" in m else []
        sensor = _sensor(ctx, m["sensor"][1]) if "sensor" in m else SensorErrors()
        faults = _faults(ctx, m["faults"][1]) if "faults" in m else []
    except yaml.YAMLError as exc:  # a bad scalar (e.g. an invalid timestamp) while constructing
        mark = getattr(exc, "problem_mark", None)
        raise BadInput(f"{path}:{mark.line + 1 if mark else 0}: {getattr(exc, 'problem', exc)}") from None
    return TiltScript(name=name, rate_hz=rate, seed=seed, duration=duration, interpolation=interpolation,
                      keyframes=keyframes, shake=shake, sensor=sensor, faults=faults, path=path)


def load_script(path) -> TiltScript:
    """Load a tilt script from a YAML file; BadInput names the file and line of any error."""
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise BadInput(f"{p}: no such file") from None
    except UnicodeDecodeError as exc:
        raise BadInput(f"{p}: not UTF-8 text (byte offset {exc.start})") from None
    except OSError as exc:
        raise BadInput(f"{p}: cannot read: {exc.strerror}") from None
    return parse_script(text, str(p))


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
