"""A board gone silent: its last tilt held, and after STALL_US of silence eased to level.

The world holds the tilt of the last sample until the next one comes (a zero-order hold), and
only moves when a sample comes. A silence (a gap in the board's frames, a stall, a cable pulled)
would freeze the droplet on screen and then move it the whole silence at once when samples come
back, and a level left tilted for ever would send it rolling down a slope nobody holds. So the
session fills any silence longer than HOLD_US with `HeldTilt`s, one every FILL_US of device time
on a grid from the last sample's time: the last sample's gravity up to STALL_US, then turned
towards level along a smoothstep over EASE_US. They are a function of the last sample and the
silence's length alone, so a trace with a gap gives the same state at any frame rate, and a
window that fills a live silence as it happens (by the host clock, LIVE_LAG_US behind it) and a
replay that fills it when the next sample shows the gap put the same tilts in.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

HOLD_US = 50_000    # a silence longer than this is filled (boards send at 100 Hz or faster)
STALL_US = 250_000  # device silence before the tilt starts easing to level
EASE_US = 500_000   # from the last tilt to level, a smoothstep over this long
FILL_US = 5_000     # one held tilt every this much device time during a silence (the board's 200 Hz)
LIVE_LAG_US = 50_000  # a live fill stays this far behind the board's clock (USB latency)
LEVEL = (0.0, 0.0, -1.0)  # gravity of a level board, board frame


@dataclass(frozen=True, slots=True)
class HeldTilt:
    """A tilt the session puts into a silence: device time (us) and gravity (unit, board frame).
    World.step reads only these two fields of a sample."""

    t_us: int
    gravity: tuple[float, float, float]


def eased_gravity(last: tuple[float, float, float], silent_us: int) -> tuple[float, float, float]:
    """The gravity (unit, board frame) held `silent_us` after a sample of gravity `last`: `last`
    itself up to STALL_US, level from STALL_US + EASE_US on, turned along the great circle between."""
    s = min(max((silent_us - STALL_US) / EASE_US, 0.0), 1.0)
    s = s * s * (3.0 - 2.0 * s)
    a = np.asarray(last, dtype=np.float64)
    a = a / np.linalg.norm(a)
    b = np.asarray(LEVEL)
    angle = math.acos(min(max(float(a @ b), -1.0), 1.0))
    if s <= 0.0 or angle < 1e-9:
        return tuple(float(v) for v in (a if s <= 0.0 else b))
    if math.pi - angle < 1e-6:  # upside down: any great circle will do; turn about the board's x axis
        axis = np.array([1.0, 0.0, 0.0])
        ortho = np.cross(axis, a)
        g = a * math.cos(angle * s) + ortho * math.sin(angle * s)
    else:
        g = (a * math.sin((1.0 - s) * angle) + b * math.sin(s * angle)) / math.sin(angle)
    g = g / np.linalg.norm(g)
    return (float(g[0]), float(g[1]), float(g[2]))


def fill(last_t_us: int, last_gravity, until_us: int, after_us: int | None = None) -> list[HeldTilt]:
    """The held tilts of a silence that follows a sample at last_t_us (us) of gravity last_gravity:
    those on the grid last_t_us + k*FILL_US (k >= 1) before until_us (us, exclusive) and after
    after_us (us; what an earlier call already gave), in time order."""
    k = 1 if after_us is None or after_us <= last_t_us else (after_us - last_t_us) // FILL_US + 1
    out = []
    t = last_t_us + k * FILL_US
    while t < until_us:
        out.append(HeldTilt(t, eased_gravity(last_gravity, t - last_t_us)))
        t += FILL_US
    return out
