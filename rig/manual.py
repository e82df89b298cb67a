"""Tilt without a board: arrow keys / WASD or a mouse drag in the viewer's window (reported to
`ManualTilt`, a viewer.app.TiltControls) tilt the level, producing the same
rig.protocol.TiltSample stream a board sends (gravity in Q14, raw accel/gyro counts, rising t_us).

The clock of the samples is this process's monotonic clock (the stand-in for the board's clock);
tests inject their own.
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np

from rig.protocol import TiltSample
from viewer.transforms import gravity_from_pitch_roll

ACCEL_COUNTS_PER_G = 8192  # docs/protocol.md: +-4 g
GYRO_COUNTS_PER_DPS = 65.5  # +-500 deg/s
Q14 = 16384


def make_sample(seq: int, t_us: int, pitch: float, roll: float, pitch_rate: float = 0.0,
                roll_rate: float = 0.0) -> TiltSample:
    """A TiltSample of a board held still at pitch, roll (rad) turning at the given rates (rad/s).

    accel: the ideal accelerometer at rest (-gravity in g, counts); gyro: the board-frame rate of
    R = Ry(pitch) Rx(roll): (roll_rate, pitch_rate cos(roll), -pitch_rate sin(roll)), counts.
    """
    g = gravity_from_pitch_roll(pitch, roll)
    q14 = tuple(int(round(v * Q14)) for v in g)
    accel = tuple(int(round(-v * ACCEL_COUNTS_PER_G)) for v in g)
    rate = (roll_rate, pitch_rate * math.cos(roll), -pitch_rate * math.sin(roll))
    gyro = tuple(int(round(math.degrees(w) * GYRO_COUNTS_PER_DPS)) for w in rate)
    return TiltSample(seq=seq, t_us=int(t_us), gravity_q14=q14, accel=accel, gyro=gyro, flags=0)


@dataclass
class ManualTilt:
    """Keyboard and mouse tilt of the level. Call the `key_*`/`drag` handlers from the window's
    events (directions in screen terms), and `poll()` once per frame for the new samples.

    rate_hz: samples per second of device time (like a board); max_tilt (rad); key_rate (rad/s)
    while an arrow key is held; drag_gain (rad per pixel of mouse drag).
    """

    rate_hz: float = 200.0
    max_tilt: float = math.radians(40.0)
    key_rate: float = math.radians(50.0)
    drag_gain: float = math.radians(0.25)
    clock: callable = time.monotonic
    pitch: float = 0.0
    roll: float = 0.0
    # Board-frame directions of screen-right and screen-up for the default Camera (eye on +y).
    screen_right: np.ndarray = field(default_factory=lambda: np.array([-1.0, 0.0, 0.0]))
    screen_away: np.ndarray = field(default_factory=lambda: np.array([0.0, -1.0, 0.0]))
    _held: dict = field(default_factory=dict)
    _seq: int = 0
    _t_us: int | None = None
    _last_clock: float | None = None
    _t0: float | None = None

    def set_screen_axes(self, right: np.ndarray, away: np.ndarray) -> None:
        """Board-frame horizontal directions of screen-right and screen-up (from the camera)."""
        self.screen_right = np.asarray(right, float)
        self.screen_away = np.asarray(away, float)

    def key_down(self, direction: str) -> None:
        """Start tilting towards 'left', 'right', 'up' (away from the viewer) or 'down'."""
        if direction not in ("left", "right", "up", "down"):
            raise ValueError(f"unknown tilt direction {direction!r}")
        self._held[direction] = True

    def key_up(self, direction: str) -> None:
        """Stop tilting towards this direction."""
        self._held.pop(direction, None)

    def level(self) -> None:
        """Put the board flat."""
        self.pitch = self.roll = 0.0

    def drag(self, dx: float, dy: float) -> None:
        """A mouse drag of (dx right, dy down) pixels: the level drops towards the drag."""
        self._tilt_towards(dx * self.drag_gain, -dy * self.drag_gain)

    def _tilt_towards(self, right: float, away: float) -> None:
        # The droplet rolls towards the low side: lowering direction d (board frame, horizontal)
        # is pitch += d_x, roll -= d_y (pitch > 0 lowers +x, roll > 0 raises +y).
        d = right * self.screen_right + away * self.screen_away
        self.pitch = max(-self.max_tilt, min(self.max_tilt, self.pitch + float(d[0])))
        self.roll = max(-self.max_tilt, min(self.max_tilt, self.roll - float(d[1])))

    def poll(self) -> list[TiltSample]:
        """Samples at rate_hz from the last poll up to now, the held keys applied along the way."""
        now = self.clock()
        if self._last_clock is None:
            self._last_clock, self._t0 = now, now
            self._t_us = 0
            return [self._emit(0.0, 0.0)]
        step_us = int(round(1e6 / self.rate_hz))
        now_us = int(round((now - self._t0) * 1e6))
        right = (1.0 if self._held.get("right") else 0.0) - (1.0 if self._held.get("left") else 0.0)
        away = (1.0 if self._held.get("up") else 0.0) - (1.0 if self._held.get("down") else 0.0)
        out = []
        while self._t_us + step_us <= now_us:
            dt = step_us * 1e-6
            before = (self.pitch, self.roll)
            self._tilt_towards(right * self.key_rate * dt, away * self.key_rate * dt)
            self._t_us += step_us
            out.append(self._emit((self.pitch - before[0]) / dt, (self.roll - before[1]) / dt))
        self._last_clock = now
        return out

    def _emit(self, pitch_rate: float, roll_rate: float) -> TiltSample:
        s = make_sample(self._seq, self._t_us, self.pitch, self.roll, pitch_rate, roll_rate)
        self._seq = (self._seq + 1) & 0xFFFF
        return s

    def gravity(self) -> np.ndarray:
        """Current gravity direction (board frame, unit, down)."""
        return gravity_from_pitch_roll(self.pitch, self.roll)
