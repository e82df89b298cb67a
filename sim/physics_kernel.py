"""The droplet's rigid-body step on the level's oriented boxes: one numba kernel, fixed substeps.

The droplet is a sphere of contact radius h (m) whose centre moves under the effective gravity g
(m/s^2, level frame). Supported (touching a surface that faces up against gravity) it feels full
gravity, the contact removes the velocity into the surface, and the tangential velocity loses
`(friction * normal_load + drag * speed) * dt` (rolling resistance, Coulomb-like so that a
level board lets it stop, plus a viscous term so the speed saturates); airborne it flies on the
exact parabola of constant gravity. Contacts push the sphere out of every box it enters
(perfectly inelastic along the contact normal: a droplet does not bounce).

State vector (float64, STATE_SIZE): centre (0:3), velocity (3:6), contact radius h (6), support
normal (7:10), support solid index (10, -1 airborne), wall solid index (11, -1 none).
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit

STATE_SIZE = 12
CONTACT_EPS = 1e-7  # m: a surface this close to the sphere counts as touching
SUPPORT_COS = 0.5  # a contact normal within 60 deg of "up against gravity" supports the droplet


@njit(cache=True)
def _contact_pass(state, up, centers, half, rot, bound):
    """Resolve penetration with every box once; returns (support index, up-dot, normal, wall)."""
    h = state[6]
    best = -1
    best_up = -2.0
    bn0 = 0.0
    bn1 = 0.0
    bn2 = 0.0
    wall = -1
    for k in range(centers.shape[0]):
        d0 = state[0] - centers[k, 0]
        d1 = state[1] - centers[k, 1]
        d2 = state[2] - centers[k, 2]
        reach = bound[k] + h + CONTACT_EPS
        if d0 * d0 + d1 * d1 + d2 * d2 > reach * reach:
            continue
        # centre in the box's frame: local = R^T d
        l0 = rot[k, 0, 0] * d0 + rot[k, 1, 0] * d1 + rot[k, 2, 0] * d2
        l1 = rot[k, 0, 1] * d0 + rot[k, 1, 1] * d1 + rot[k, 2, 1] * d2
        l2 = rot[k, 0, 2] * d0 + rot[k, 1, 2] * d1 + rot[k, 2, 2] * d2
        q0 = min(max(l0, -half[k, 0]), half[k, 0])
        q1 = min(max(l1, -half[k, 1]), half[k, 1])
        q2 = min(max(l2, -half[k, 2]), half[k, 2])
        e0 = l0 - q0
        e1 = l1 - q1
        e2 = l2 - q2
        dist = math.sqrt(e0 * e0 + e1 * e1 + e2 * e2)
        if dist > 0.0:
            if dist >= h + CONTACT_EPS:
                continue
            m0 = e0 / dist
            m1 = e1 / dist
            m2 = e2 / dist
            push = h - dist
        else:
            # centre inside the box: leave through the nearest face
            g0 = half[k, 0] - abs(l0)
            g1 = half[k, 1] - abs(l1)
            g2 = half[k, 2] - abs(l2)
            m0 = 0.0
            m1 = 0.0
            m2 = 0.0
            if g2 <= g0 and g2 <= g1:
                m2 = 1.0 if l2 >= 0.0 else -1.0
                depth = g2
            elif g1 <= g0:
                m1 = 1.0 if l1 >= 0.0 else -1.0
                depth = g1
            else:
                m0 = 1.0 if l0 >= 0.0 else -1.0
                depth = g0
            push = h + depth
        # normal in the level frame: n = R m
        n0 = rot[k, 0, 0] * m0 + rot[k, 0, 1] * m1 + rot[k, 0, 2] * m2
        n1 = rot[k, 1, 0] * m0 + rot[k, 1, 1] * m1 + rot[k, 1, 2] * m2
        n2 = rot[k, 2, 0] * m0 + rot[k, 2, 1] * m1 + rot[k, 2, 2] * m2
        if push > 0.0:
            state[0] += n0 * push
            state[1] += n1 * push
            state[2] += n2 * push
        vn = state[3] * n0 + state[4] * n1 + state[5] * n2
        if vn < 0.0:
            state[3] -= vn * n0
            state[4] -= vn * n1
            state[5] -= vn * n2
        u = n0 * up[0] + n1 * up[1] + n2 * up[2]
        if u > SUPPORT_COS:
            if u > best_up:
                best_up = u
                best = k
                bn0 = n0
                bn1 = n1
                bn2 = n2
        else:
            wall = k
    return best, bn0, bn1, bn2, wall


@njit(cache=True)
def run_substeps(state, gravity, dt, n_steps, centers, half, rot, bound, friction, drag,
                 static_centers, static_radii, static_active, support_out, wall_out, speed_out):
    """Advance `state` by up to n_steps substeps of dt (s) under constant gravity (m/s^2).

    Writes per substep the support index, the wall index and the speed (m/s). Stops early
    after the substep in which the sphere touches an active static droplet. Returns
    (substeps done, index of the touched static droplet or -1).
    """
    gnorm = math.sqrt(gravity[0] ** 2 + gravity[1] ** 2 + gravity[2] ** 2)
    up = np.empty(3)
    for a in range(3):
        up[a] = -gravity[a] / gnorm if gnorm > 0.0 else (1.0 if a == 2 else 0.0)
    for i in range(n_steps):
        sup = int(state[10])
        if sup >= 0:
            for a in range(3):
                state[3 + a] += gravity[a] * dt
            n0 = state[7]
            n1 = state[8]
            n2 = state[9]
            load = -(gravity[0] * n0 + gravity[1] * n1 + gravity[2] * n2)
            if load < 0.0:
                load = 0.0
            vn = state[3] * n0 + state[4] * n1 + state[5] * n2
            t0 = state[3] - vn * n0
            t1 = state[4] - vn * n1
            t2 = state[5] - vn * n2
            speed = math.sqrt(t0 * t0 + t1 * t1 + t2 * t2)
            loss = (friction[sup] * load + drag * speed) * dt
            keep = 0.0 if speed <= loss else 1.0 - loss / speed
            state[3] = vn * n0 + t0 * keep
            state[4] = vn * n1 + t1 * keep
            state[5] = vn * n2 + t2 * keep
            for a in range(3):
                state[a] += state[3 + a] * dt
        else:
            for a in range(3):
                state[a] += state[3 + a] * dt + 0.5 * gravity[a] * dt * dt
                state[3 + a] += gravity[a] * dt
        best, b0, b1, b2, wall = _contact_pass(state, up, centers, half, rot, bound)
        # a second pass settles corners where two boxes push against each other
        best2, c0, c1, c2, wall2 = _contact_pass(state, up, centers, half, rot, bound)
        if best2 >= 0:
            best, b0, b1, b2 = best2, c0, c1, c2
        if wall2 >= 0:
            wall = wall2
        state[10] = best
        state[11] = wall
        if best >= 0:
            state[7] = b0
            state[8] = b1
            state[9] = b2
        support_out[i] = best
        wall_out[i] = wall
        speed_out[i] = math.sqrt(state[3] ** 2 + state[4] ** 2 + state[5] ** 2)
        for j in range(static_centers.shape[0]):
            if static_active[j]:
                dx = state[0] - static_centers[j, 0]
                dy = state[1] - static_centers[j, 1]
                dz = state[2] - static_centers[j, 2]
                reach = state[6] + static_radii[j]
                if dx * dx + dy * dy + dz * dz <= reach * reach:
                    return i + 1, j
    return n_steps, -1
