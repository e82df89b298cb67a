"""Tilt script YAML: loading, SI conversion, errors with file:line, write_script round trip."""
import math
import textwrap

import numpy as np
import pytest

from rig.errors import BadInput
from rig.script import Fault, load_script, parse_script, script_to_file_fields, write_script

FULL = textwrap.dedent("""\
    name: slow-tilt
    rate_hz: 250
    seed: 7
    duration: 12.0
    interpolation: linear
    keyframes:
      - {t: 0, pitch: 0, roll: 0, yaw: 0}
      - {t: 2, pitch: 35, roll: 0}
      - {t: 5, pitch: -10, roll: 20, yaw: 45}
    shake:
      - {from: 4.0, to: 6.0, amplitude_g: 1.5, freq_hz: 7, axis: [1, 0, 0]}
    sensor:
      accel_noise_mg: 3
      gyro_noise_dps: 0.05
      gyro_bias_dps: [2, -3, 1.5]
      accel_bias_mg: [30, -20, 25]
      accel_scale_error: [0.01, 0.0, 0.0]
      gyro_scale_error: [0.0, 0.0, -0.02]
      who_am_i: 0x70
    faults:
      - {at: 3.0, kind: garbage, bytes: 40}
      - {at: 4.0, kind: crc_error}
      - {at: 5.0, kind: gap, duration: 0.2}
      - {at: 6.0, kind: truncate}
      - {at: 7.0, kind: unplug, duration: 1.5}
""")


def test_full_script_loads_in_si(tmp_path):
    path = tmp_path / "s.yaml"
    path.write_text(FULL)
    s = load_script(path)
    assert (s.name, s.rate_hz, s.seed, s.duration, s.interpolation) == ("slow-tilt", 250, 7, 12.0, "linear")
    assert s.keyframes[1].pitch == pytest.approx(math.radians(35))
    assert s.keyframes[2].yaw == pytest.approx(math.radians(45))
    assert s.sensor.accel_noise_g == pytest.approx(0.003)
    assert s.sensor.gyro_bias_rad_s[1] == pytest.approx(math.radians(-3))
    assert s.sensor.accel_bias_g == pytest.approx((0.03, -0.02, 0.025))
    assert s.sensor.who_am_i == 0x70
    assert s.faults[0] == Fault(3.0, "garbage", bytes=40)
    assert s.faults[4] == Fault(7.0, "unplug", duration=1.5)
    assert s.shake[0].amplitude_g == 1.5
    truth = s.trajectory.truth(np.array([2.0]))
    assert math.degrees(truth.euler[0, 1]) == pytest.approx(35)
    assert len(s.sample_times()) == 12 * 250 + 1


def test_defaults():
    s = parse_script("keyframes:\n  - {t: 0}\n  - {t: 3, roll: 10}\n", "x.yaml")
    assert (s.rate_hz, s.seed, s.duration, s.interpolation, s.name) == (200, 0, 3.0, "smooth", "x")
    assert s.faults == [] and s.shake == [] and s.sensor.accel_noise_g == 0


@pytest.mark.parametrize("text, line, words", [
    ("keyframes:\n  - {t: 0}\n  - {t: 1, pich: 3}\n", 3, "unknown key 'pich'"),
    ("keyframes:\n  - {t: 0}\n  - {t: 0, pitch: 3}\n", 3, "later than"),
    ("rate_hz: fast\nkeyframes:\n  - {t: 0}\n", 1, "rate_hz must be a whole number"),
    ("keyframes:\n  - {t: 0}\nfaults:\n  - {at: 1, kind: meteor}\n", 4, "kind must be one of"),
    ("keyframes:\n  - {t: 0}\nfaults:\n  - {at: 1, kind: gap}\n", 4, "needs 'duration'"),
    ("keyframes:\n  - {t: 0}\nsensor:\n  accel_noise_mg: 3\n  gyro_bias_dps: [1, 2]\n", 5, "list of 3"),
    ("keyframes:\n  - {t: 0, pitch: 90}\n", 2, "pitch"),
    ("name: x\nkeyframes: [\n", 3, "YAML syntax error"),
    ("name: x\n", 1, "missing key 'keyframes'"),
    ("keyframes: []\n", 1, "must not be empty"),
    ("keyframes:\n  - {t: 0}\nkeyframes:\n  - {t: 1}\n", 3, "duplicate key"),
    ("", 1, "empty"),
])
def test_errors_name_file_and_line(text, line, words):
    with pytest.raises(BadInput) as err:
        parse_script(text, "route.yaml")
    msg = str(err.value)
    assert msg.startswith(f"route.yaml:{line}: "), msg
    assert words in msg
    assert "\n" not in msg


def test_missing_file_is_bad_input(tmp_path):
    with pytest.raises(BadInput, match="no such file"):
        load_script(tmp_path / "nope.yaml")


def test_write_script_round_trips(tmp_path):
    src = tmp_path / "a.yaml"
    src.write_text(FULL)
    a = load_script(src)
    out = write_script(tmp_path / "b.yaml", a.keyframes, **script_to_file_fields(a))
    b = load_script(out)
    for field in ("name", "rate_hz", "seed", "duration", "interpolation", "faults", "shake"):
        assert getattr(a, field) == getattr(b, field), field
    for ka, kb in zip(a.keyframes, b.keyframes):
        assert (kb.t, kb.pitch, kb.roll, kb.yaw) == pytest.approx((ka.t, ka.pitch, ka.roll, ka.yaw), abs=1e-12)
    for field in a.sensor.__dataclass_fields__:
        assert np.allclose(getattr(a.sensor, field), getattr(b.sensor, field), atol=1e-12), field


def test_write_script_from_dicts(tmp_path):
    out = write_script(tmp_path / "r.yaml", [{"t": 0, "pitch": 0, "roll": 0}, {"t": 1.5, "pitch": 12.5, "roll": -3}],
                       name="route", rate_hz=100)
    s = load_script(out)
    assert s.name == "route" and s.rate_hz == 100 and s.duration == 1.5
    assert math.degrees(s.keyframes[1].pitch) == pytest.approx(12.5)
    with pytest.raises(ValueError):
        write_script(tmp_path / "x.yaml", [{"t": 0}], colour="red")
