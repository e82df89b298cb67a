"""The moving droplet's per-frame update as one numba kernel: movement, slope, frame, sink-in.

Everything the droplet derives from the world's physics state lands in one float64 state vector
(layout S_*), so `MovingDroplet.advance` is one kernel call and `state_array()` is a copy of it.

Inputs per frame (world frame, SI): centre of the droplet's rest sphere (radius r0, resting on a
surface it is r0 above the contact point along the normal), velocity, the surface normal and its
contact angle, airborne, the effective gravity (m/s^2).
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit

from sim.contact.cap import sink_closed_form
from sim.contact.search import lower_step_by_step, match_height
from sim.droplet.tables import FOLLOW_SLOPE_STEP
from sim.movement.following import following_step
from sim.movement.interpolation import I_FORM, I_HELD, N_STATE, interpolation_step  # noqa: F401
from sim.surface.yu_transform import extra_term

FOLLOWING, INTERPOLATION = 0, 1
METHODS = {"following": FOLLOWING, "interpolation": INTERPOLATION}

# state layout
S_VOLUME, S_R0 = 0, 1
S_CENTER = 2  # (3) rest-sphere centre last passed in
S_OFFSET = 5  # (3) following: trail ball minus lead ball
S_TRAIL_VEL = 8  # (3) following: trail ball velocity
S_SLOPE = 11  # smoothed slope degree (rad)
S_CAP_R, S_CAP_ZC = 12, 13  # cap sphere radius, its centre height over the contact plane (m)
S_LEAD, S_TRAIL = 14, 17  # (3) each: ball centres (m)
S_BALL_R, S_BALL_Q = 20, 21  # influence radius R (m) and q of each ball
S_NORMAL = 22  # (3) up axis of the frame (last surface normal)
S_ON_SURFACE = 25
S_YU = 26  # (16) YU transform parameters
S_MERGE_U = 42  # merge progress 0..1 (-1 when not merging)
S_EFF_SLOPE = 43
S_INTERP = 44  # (N_STATE) interpolation: heading (3), form, held, clock, target (3); heading shared
S_HEADING = S_INTERP
N_STATE_DROPLET = S_INTERP + N_STATE

# config layout
C_METHOD, C_OMEGA, C_MAX_DIST, C_ALPHA, C_STEP, C_OPPOSITE, C_REFORM, C_SHAPE_TAU = range(8)
C_SURFACE_RATIO, C_MOVE_SPEED, C_BALL_Q, C_MERGE_SPEED, C_SINK = 8, 9, 10, 11, 12
N_CONFIG = 13
SINK_TOLERANCE = math.radians(2.0)  # thesis method: normals within this of the contact angle
SINK_STEPS = 200  # thesis method: lowering steps per cap height


@njit(cache=True)
def table_lookup(table, step: float, x: float) -> float:
    """Linear interpolation in a table sampled at 0, step, 2 step, ... (clamped at both ends)."""
    u = x / step
    if u <= 0.0:
        return table[0]
    i = int(u)
    if i >= table.shape[0] - 1:
        return table[table.shape[0] - 1]
    f = u - i
    return table[i] * (1.0 - f) + table[i + 1] * f


@njit(cache=True)
def table_lookup_2d(table, step0: float, step1: float, x0: float, x1: float) -> float:
    """Bilinear interpolation in table[i, j] sampled at (i step0, j step1), clamped."""
    u = min(max(x0 / step0, 0.0), table.shape[0] - 1.0)
    v = min(max(x1 / step1, 0.0), table.shape[1] - 1.0)
    i = min(int(u), table.shape[0] - 2)
    j = min(int(v), table.shape[1] - 2)
    fu, fv = u - i, v - j
    return ((table[i, j] * (1.0 - fv) + table[i, j + 1] * fv) * (1.0 - fu)
            + (table[i + 1, j] * (1.0 - fv) + table[i + 1, j + 1] * fv) * fu)


@njit(cache=True)
def _normalize(v, fallback0: float, fallback1: float, fallback2: float) -> None:
    n = math.sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2])
    if n < 1e-12:
        v[0], v[1], v[2] = fallback0, fallback1, fallback2
    else:
        v[0] /= n
        v[1] /= n
        v[2] /= n


@njit(cache=True)
def _tangent_unit(v, up, out) -> float:
    """out = unit of v projected on the plane normal to up; returns the projected length."""
    d = v[0] * up[0] + v[1] * up[1] + v[2] * up[2]
    for i in range(3):
        out[i] = v[i] - d * up[i]
    n = math.sqrt(out[0] * out[0] + out[1] * out[1] + out[2] * out[2])
    if n > 0.0:
        for i in range(3):
            out[i] /= n
    return n


@njit(cache=True)
def layout(state, cfg, yu_table, yu_step: float, sep_table, sep_step: float) -> None:
    """Place the balls and the YU parameters from the state's movement, slope and cap fields."""
    up = state[S_NORMAL:S_NORMAL + 3]
    r_cap = state[S_CAP_R]
    ball_r = r_cap / cfg[C_SURFACE_RATIO]
    slope = state[S_EFF_SLOPE]
    if int(cfg[C_METHOD]) == FOLLOWING:
        off = state[S_OFFSET:S_OFFSET + 3]
        d = math.sqrt(off[0] * off[0] + off[1] * off[1] + off[2] * off[2])
        ball_r *= table_lookup_2d(sep_table, FOLLOW_SLOPE_STEP, sep_step, slope, d / ball_r)
    for i in range(3):
        state[S_TRAIL + i] = state[S_LEAD + i]
        if int(cfg[C_METHOD]) == FOLLOWING:
            state[S_TRAIL + i] += state[S_OFFSET + i]
    state[S_BALL_R] = ball_r
    state[S_BALL_Q] = cfg[C_BALL_Q]
    # frame rows: side = up x forward, up, forward
    fwd = np.empty(3)
    if _tangent_unit(state[S_HEADING:S_HEADING + 3], up, fwd) < 1e-9:
        helper = np.array([1.0, 0.0, 0.0]) if abs(up[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
        _tangent_unit(helper, up, fwd)
    side0 = up[1] * fwd[2] - up[2] * fwd[1]
    side1 = up[2] * fwd[0] - up[0] * fwd[2]
    side2 = up[0] * fwd[1] - up[1] * fwd[0]
    p = state[S_YU:S_YU + 16]
    if state[S_ON_SURFACE] > 0.5:
        # origin on the contact plane: Yu's map is symmetric about it, so the droplet stays on it
        for i in range(3):
            p[i] = state[S_LEAD + i] - state[S_CAP_ZC] * up[i]
    else:
        for i in range(3):
            p[i] = state[S_LEAD + i]
    p[3], p[4], p[5] = side0, side1, side2
    p[6], p[7], p[8] = up[0], up[1], up[2]
    p[9], p[10], p[11] = fwd[0], fwd[1], fwd[2]
    p[12] = ball_r * cfg[C_SURFACE_RATIO]  # the cap radius, scaled with the balls (Following)
    p[13] = slope
    p[14] = extra_term(slope)
    p[15] = table_lookup(yu_table, yu_step, slope)


@njit(cache=True)
def advance_kernel(state, cfg, yu_table, yu_step: float, sep_table, sep_step: float, dt: float,
                   center, velocity, normal, gravity, contact_angle: float, airborne: bool,
                   unit_vertices, unit_normals) -> int:
    """One frame of the moving droplet (see the module docstring); dt in s.

    unit_vertices/unit_normals: the resting droplet's mesh at radius 1 m for the thesis's sink-in
    (cfg C_SINK = 1); unused (may be empty) for the closed form. Returns 0, or 1 (state left
    alone) when an input is not finite or dt is negative.
    """
    ok = math.isfinite(dt) and dt >= 0.0 and math.isfinite(contact_angle)
    for i in range(3):
        ok = ok and math.isfinite(center[i]) and math.isfinite(velocity[i]) and math.isfinite(normal[i]) \
            and math.isfinite(gravity[i])
    if not ok:
        return 1
    r0 = state[S_R0]
    up = state[S_NORMAL:S_NORMAL + 3]
    nn = math.sqrt(normal[0] * normal[0] + normal[1] * normal[1] + normal[2] * normal[2])
    on_surface = (not airborne) and nn > 0.5
    if on_surface:
        for i in range(3):
            up[i] = normal[i] / nn
    state[S_ON_SURFACE] = 1.0 if on_surface else 0.0
    for i in range(3):
        state[S_CENTER + i] = center[i]
    # slope degree: angle between -g and the surface normal, eased with the shape time constant
    target = 0.0
    gn = math.sqrt(gravity[0] * gravity[0] + gravity[1] * gravity[1] + gravity[2] * gravity[2])
    if on_surface and gn > 0.0:
        c = -(gravity[0] * up[0] + gravity[1] * up[1] + gravity[2] * up[2]) / gn
        target = math.acos(min(max(c, 0.0), 1.0))
    ease = 1.0 - math.exp(-dt / cfg[C_SHAPE_TAU]) if cfg[C_SHAPE_TAU] > 0.0 else 1.0
    state[S_SLOPE] += (target - state[S_SLOPE]) * ease
    # movement
    wanted = state[S_HEADING:S_HEADING + 3].copy()  # kept when there is no speed
    if on_surface:
        speed = _tangent_unit(velocity, up, wanted)
        if speed == 0.0:
            for i in range(3):
                wanted[i] = state[S_HEADING + i]
    else:
        speed = math.sqrt(velocity[0] ** 2 + velocity[1] ** 2 + velocity[2] ** 2)
        if speed > 0.0:
            for i in range(3):
                wanted[i] = velocity[i] / speed
    moving = speed > cfg[C_MOVE_SPEED] * r0
    heading = state[S_HEADING:S_HEADING + 3]
    if on_surface:
        h = np.empty(3)
        if _tangent_unit(heading, up, h) > 1e-9:
            for i in range(3):
                heading[i] = h[i]
    if int(cfg[C_METHOD]) == FOLLOWING:
        if on_surface:
            # On a surface the trail lies in its plane: an offset along the normal (what the fall
            # left, the lead accelerating away from the trail) would keep the trailing ball above
            # the sunk-in lead, and the cut cap would hold up to twice its water (issue 16)
            off = state[S_OFFSET:S_OFFSET + 3]
            tv = state[S_TRAIL_VEL:S_TRAIL_VEL + 3]
            d = off[0] * up[0] + off[1] * up[1] + off[2] * up[2]
            dv = (tv[0] - velocity[0]) * up[0] + (tv[1] - velocity[1]) * up[1] + (tv[2] - velocity[2]) * up[2]
            for i in range(3):
                off[i] -= d * up[i]
                tv[i] -= dv * up[i]
        following_step(state[S_OFFSET:S_OFFSET + 3], state[S_TRAIL_VEL:S_TRAIL_VEL + 3], velocity, dt,
                       cfg[C_OMEGA], cfg[C_MAX_DIST] * state[S_CAP_R])
        if moving:
            for i in range(3):
                heading[i] = wanted[i]
        state[S_EFF_SLOPE] = state[S_SLOPE]
    else:
        interpolation_step(state[S_INTERP:S_INTERP + N_STATE], wanted, moving, dt, cfg[C_ALPHA], cfg[C_STEP],
                           cfg[C_OPPOSITE], cfg[C_REFORM])
        state[S_EFF_SLOPE] = state[S_SLOPE] * state[S_INTERP + I_FORM]
    _normalize(heading, 1.0, 0.0, 0.0)
    # sink-in by the contact angle (closed form), every frame
    if on_surface:
        if cfg[C_SINK] > 0.5:
            r_cap, zc = sink_by_search(state[S_VOLUME], r0, contact_angle, unit_vertices, unit_normals)
        else:
            r_cap, _h, zc = sink_closed_form(state[S_VOLUME], contact_angle)
        state[S_CAP_R] = r_cap
        state[S_CAP_ZC] = zc
        for i in range(3):
            state[S_LEAD + i] = center[i] - r0 * up[i] + zc * up[i]
    else:
        state[S_CAP_R] = r0
        state[S_CAP_ZC] = 0.0
        for i in range(3):
            state[S_LEAD + i] = center[i]
    layout(state, cfg, yu_table, yu_step, sep_table, sep_step)
    return 0


@njit(cache=True)
def sink_by_search(volume: float, r0: float, contact_angle: float, unit_vertices, unit_normals):
    """The thesis's sink-in on the resting droplet's unit mesh: (cap radius, centre height) m."""
    zero = np.zeros(3)
    up = np.array([0.0, 0.0, 1.0])
    tol = SINK_TOLERANCE
    height, count = match_height(unit_vertices, unit_normals, zero, up, contact_angle, tol)
    while count == 0 and tol < math.pi:
        tol *= 2.0
        height, count = match_height(unit_vertices, unit_normals, zero, up, contact_angle, tol)
    r, _h, zc, _steps = lower_step_by_step(volume, r0, height, SINK_STEPS)
    return r, zc


def held(state) -> bool:
    """True while the interpolation droplet stops for the opposite-direction rule."""
    return bool(state[S_INTERP + I_HELD] > 0.5)
