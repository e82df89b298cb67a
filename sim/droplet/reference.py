"""Plain NumPy reference of the moving droplet's frame kernel (sim.droplet.kernel), for the tests.

Built from the other references (following_step_ref, interpolation_step_ref, the closed-form
cap written out, np.interp for the tables) so that a mistake in the kernel's composition shows.
Closed-form sink-in only.
"""
from __future__ import annotations

import math

import numpy as np

from sim.droplet import kernel as K
from sim.droplet.tables import FOLLOW_SLOPE_STEP
from sim.movement.following import following_step_ref
from sim.movement.interpolation import I_FORM, N_STATE, interpolation_step_ref
from sim.shape.yu import extra_term_ref


def _unit_tangent(v, up):
    t = np.asarray(v, dtype=np.float64) - np.dot(v, up) * up
    n = float(np.linalg.norm(t))
    return (t / n if n > 0.0 else t), n


def _lookup_2d(table, step0, step1, x0, x1):
    u = min(max(x0 / step0, 0.0), table.shape[0] - 1.0)
    i = min(int(u), table.shape[0] - 2)
    cols = np.arange(table.shape[1]) * step1
    x1 = min(max(x1, 0.0), cols[-1])
    a, b = np.interp(x1, cols, table[i]), np.interp(x1, cols, table[i + 1])
    return a + (b - a) * (u - i)


def layout_ref(s, cfg, yu_table, yu_step, sep_table, sep_step):
    """Reference of kernel.layout on a copy-free state array s (modified in place)."""
    up = s[K.S_NORMAL:K.S_NORMAL + 3].copy()
    ball_r = s[K.S_CAP_R] / cfg[K.C_SURFACE_RATIO]
    slope = s[K.S_EFF_SLOPE]
    following = int(cfg[K.C_METHOD]) == K.FOLLOWING
    if following:
        d = float(np.linalg.norm(s[K.S_OFFSET:K.S_OFFSET + 3]))
        ball_r *= _lookup_2d(sep_table, FOLLOW_SLOPE_STEP, sep_step, slope, d / ball_r)
    s[K.S_TRAIL:K.S_TRAIL + 3] = s[K.S_LEAD:K.S_LEAD + 3] + (s[K.S_OFFSET:K.S_OFFSET + 3] if following else 0.0)
    s[K.S_BALL_R] = ball_r
    s[K.S_BALL_Q] = cfg[K.C_BALL_Q]
    fwd, n = _unit_tangent(s[K.S_HEADING:K.S_HEADING + 3], up)
    if n < 1e-9:
        fwd, _ = _unit_tangent(np.array([1.0, 0.0, 0.0]) if abs(up[0]) < 0.9 else np.array([0.0, 1.0, 0.0]), up)
    origin = s[K.S_LEAD:K.S_LEAD + 3] - (s[K.S_CAP_ZC] * up if s[K.S_ON_SURFACE] > 0.5 else 0.0)
    frame = np.stack([np.cross(up, fwd), up, fwd])
    s[K.S_YU:K.S_YU + 16] = np.concatenate([origin, frame.reshape(9), [ball_r * cfg[K.C_SURFACE_RATIO], slope,
                                            extra_term_ref(slope),
                                            np.interp(slope, np.arange(len(yu_table)) * yu_step, yu_table)]])


def advance_ref(state, cfg, yu_table, yu_step, sep_table, sep_step, dt, center, velocity, normal, gravity,
                contact_angle, airborne):
    """Reference of kernel.advance_kernel (closed-form sink-in): returns the new state array."""
    s = np.array(state, dtype=np.float64)
    center, velocity = np.asarray(center, dtype=np.float64), np.asarray(velocity, dtype=np.float64)
    normal, gravity = np.asarray(normal, dtype=np.float64), np.asarray(gravity, dtype=np.float64)
    r0 = s[K.S_R0]
    nn = float(np.linalg.norm(normal))
    on_surface = (not airborne) and nn > 0.5
    if on_surface:
        s[K.S_NORMAL:K.S_NORMAL + 3] = normal / nn
    up = s[K.S_NORMAL:K.S_NORMAL + 3].copy()
    s[K.S_ON_SURFACE] = 1.0 if on_surface else 0.0
    s[K.S_CENTER:K.S_CENTER + 3] = center
    target = 0.0
    gn = float(np.linalg.norm(gravity))
    if on_surface and gn > 0.0:
        target = math.acos(min(max(-float(np.dot(gravity, up)) / gn, 0.0), 1.0))
    s[K.S_SLOPE] += (target - s[K.S_SLOPE]) * (1.0 - math.exp(-dt / cfg[K.C_SHAPE_TAU]))
    heading = s[K.S_HEADING:K.S_HEADING + 3].copy()
    if on_surface:
        wanted, speed = _unit_tangent(velocity, up)
        if speed == 0.0:
            wanted = heading.copy()
        h, hn = _unit_tangent(heading, up)
        if hn > 1e-9:
            heading = h
    else:
        speed = float(np.linalg.norm(velocity))
        wanted = velocity / speed if speed > 0.0 else heading.copy()
    moving = speed > cfg[K.C_MOVE_SPEED] * r0
    if int(cfg[K.C_METHOD]) == K.FOLLOWING:
        if on_surface:  # the trail lies in the surface's plane (issue 16: no landing swell)
            off = s[K.S_OFFSET:K.S_OFFSET + 3]
            tv = s[K.S_TRAIL_VEL:K.S_TRAIL_VEL + 3]
            s[K.S_OFFSET:K.S_OFFSET + 3] = off - float(off @ up) * up
            s[K.S_TRAIL_VEL:K.S_TRAIL_VEL + 3] = tv - float((tv - velocity) @ up) * up
        e, vt = following_step_ref(s[K.S_OFFSET:K.S_OFFSET + 3], s[K.S_TRAIL_VEL:K.S_TRAIL_VEL + 3], velocity, dt,
                                   cfg[K.C_OMEGA], cfg[K.C_MAX_DIST] * s[K.S_CAP_R])
        s[K.S_OFFSET:K.S_OFFSET + 3], s[K.S_TRAIL_VEL:K.S_TRAIL_VEL + 3] = e, vt
        if moving:
            heading = wanted.copy()
        s[K.S_HEADING:K.S_HEADING + 3] = heading
        s[K.S_EFF_SLOPE] = s[K.S_SLOPE]
    else:
        block = s[K.S_INTERP:K.S_INTERP + N_STATE].copy()
        block[0:3] = heading
        block = interpolation_step_ref(block, wanted, moving, dt, cfg[K.C_ALPHA], cfg[K.C_STEP], cfg[K.C_OPPOSITE],
                                       cfg[K.C_REFORM])
        s[K.S_INTERP:K.S_INTERP + N_STATE] = block
        s[K.S_EFF_SLOPE] = s[K.S_SLOPE] * block[I_FORM]
    h = s[K.S_HEADING:K.S_HEADING + 3]
    hn = float(np.linalg.norm(h))
    s[K.S_HEADING:K.S_HEADING + 3] = h / hn if hn >= 1e-12 else (1.0, 0.0, 0.0)
    if on_surface:
        t = min(max(contact_angle, math.radians(1.0)), math.pi)
        c = math.cos(t)
        r = (s[K.S_VOLUME] / (4.0 / 3.0 * math.pi * (1 - c) ** 2 * (2 + c) / 4)) ** (1 / 3)
        s[K.S_CAP_R], s[K.S_CAP_ZC] = r, -r * c
        s[K.S_LEAD:K.S_LEAD + 3] = center - r0 * up + s[K.S_CAP_ZC] * up
    else:
        s[K.S_CAP_R], s[K.S_CAP_ZC] = r0, 0.0
        s[K.S_LEAD:K.S_LEAD + 3] = center
    layout_ref(s, cfg, yu_table, yu_step, sep_table, sep_step)
    return s
