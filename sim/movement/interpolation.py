"""Interpolation (thesis 2.2.2): one metaball whose facing direction turns in steps of alpha.

While moving, a change of direction larger than alpha is taken in steps of alpha, one step per
`step_interval` seconds of device time. A wanted direction inside the opposite range (within
`opposite_half_angle` of straight back, the grey area of thesis figure 2.7) is not turned to:
the droplet holds still, its form relaxes to the sphere, and once round it faces the new
direction at once and goes, its form growing back.

State vector (float64, N_STATE): heading (3, unit, in the surface's plane), form (0 sphere .. 1
full Yu shape), held (1.0 while stopped for the opposite rule), clock (s since the last turn step),
target (3: the wanted direction that caused the stop; the droplet faces it when it goes, also
when the world has stopped it meanwhile and it has no speed of its own).
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit

I_HEADING, I_FORM, I_HELD, I_CLOCK, I_TARGET = 0, 3, 4, 5, 6
N_STATE = 9
SPHERE_FORM = 1e-3  # form below which the droplet counts as round again


@njit(cache=True)
def angle_between(a, b) -> float:
    """Angle (rad) between two unit vectors (3,)."""
    c = a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
    return math.acos(min(max(c, -1.0), 1.0))


@njit(cache=True)
def turn_toward(heading, target, max_angle: float) -> None:
    """Rotate unit heading (3,) toward unit target (3,) by at most max_angle (rad), in place."""
    phi = angle_between(heading, target)
    if phi <= max_angle:
        for i in range(3):
            heading[i] = target[i]
        return
    # the component of target perpendicular to heading spans the turning plane
    c = heading[0] * target[0] + heading[1] * target[1] + heading[2] * target[2]
    px = target[0] - c * heading[0]
    py = target[1] - c * heading[1]
    pz = target[2] - c * heading[2]
    n = math.sqrt(px * px + py * py + pz * pz)
    if n < 1e-12:
        return
    ca, sa = math.cos(max_angle), math.sin(max_angle)
    hx = ca * heading[0] + sa * px / n
    hy = ca * heading[1] + sa * py / n
    hz = ca * heading[2] + sa * pz / n
    m = math.sqrt(hx * hx + hy * hy + hz * hz)
    heading[0], heading[1], heading[2] = hx / m, hy / m, hz / m


@njit(cache=True)
def interpolation_step(state, wanted, moving: bool, dt: float, alpha: float, step_interval: float,
                       opposite_half_angle: float, reform_time: float) -> None:
    """Advance the interpolation state (N_STATE,) in place by dt (s).

    wanted (3,) unit direction of motion on the surface; moving: the droplet has speed;
    alpha (rad) per step of step_interval (s); reform_time (s) from full shape to sphere.
    """
    heading = state[I_HEADING:I_HEADING + 3]
    rate = dt / reform_time
    if state[I_HELD] > 0.5:
        state[I_FORM] = max(0.0, state[I_FORM] - rate)
        if state[I_FORM] <= SPHERE_FORM:
            state[I_FORM] = 0.0
            state[I_HELD] = 0.0
            state[I_CLOCK] = 0.0
            for i in range(3):
                heading[i] = wanted[i] if moving else state[I_TARGET + i]
        return
    if moving:
        if angle_between(heading, wanted) > math.pi - opposite_half_angle:
            state[I_HELD] = 1.0
            state[I_FORM] = max(0.0, state[I_FORM] - rate)
            for i in range(3):
                state[I_TARGET + i] = wanted[i]
            return
        state[I_CLOCK] += dt
        while state[I_CLOCK] >= step_interval:
            state[I_CLOCK] -= step_interval
            turn_toward(heading, wanted, alpha)
    state[I_FORM] = min(1.0, state[I_FORM] + rate)


def interpolation_step_ref(state, wanted, moving, dt, alpha, step_interval, opposite_half_angle, reform_time):
    """Plain-Python reference of `interpolation_step`: returns the new state array."""
    s = np.array(state, dtype=np.float64)
    h = s[0:3].copy()
    w = np.asarray(wanted, dtype=np.float64)
    rate = dt / reform_time

    def angle(a, b):
        return math.acos(min(max(float(np.dot(a, b)), -1.0), 1.0))

    if s[I_HELD] > 0.5:
        s[I_FORM] = max(0.0, s[I_FORM] - rate)
        if s[I_FORM] <= SPHERE_FORM:
            s[I_FORM], s[I_HELD], s[I_CLOCK] = 0.0, 0.0, 0.0
            h = w.copy() if moving else s[I_TARGET:I_TARGET + 3].copy()
        s[0:3] = h
        return s
    if moving:
        if angle(h, w) > math.pi - opposite_half_angle:
            s[I_HELD] = 1.0
            s[I_FORM] = max(0.0, s[I_FORM] - rate)
            s[I_TARGET:I_TARGET + 3] = w
            return s
        s[I_CLOCK] += dt
        while s[I_CLOCK] >= step_interval:
            s[I_CLOCK] -= step_interval
            phi = angle(h, w)
            if phi <= alpha:
                h = w.copy()
            else:
                p = w - np.dot(w, h) * h
                p /= np.linalg.norm(p)
                h = math.cos(alpha) * h + math.sin(alpha) * p
                h /= np.linalg.norm(h)
    s[I_FORM] = min(1.0, s[I_FORM] + rate)
    s[0:3] = h
    return s
