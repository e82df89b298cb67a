"""Surface-following marching cubes over bricks of B^3 cells (method "bricks").

The flood (after Triquet et al.) runs over bricks instead of cells: brick (I, J, K) holds the
cells (B*I .. B*I + B - 1, ...) of the grid h * (i, j, k). A queued brick evaluates the field
densely on its (B + 1)^3 corners with only the balls whose support reaches the brick (a candidate
list per brick), runs marching cubes over its cells with the case table of sim.surface.tables
(same ambiguity rule, so neighbouring bricks agree on every shared face) and queues each
neighbour across a face whose corners have both signs (the surface can only leave a brick
through such a face). Seeds: the axis scans through every ball centre of sim.surface.marching.

Shared corners get bit-identical values in both bricks (coordinates are global index * h, the
candidates are summed in ball order), so the signs agree. Each edge crossing becomes one vertex:
edges inside a brick through a dense per-brick scratch array, edges on brick faces through a
small hash table keyed by (global corner, axis). Memory is the brick table, the face-edge table,
the centre-vertex list and the mesh buffers: it follows the surface, there is no grid.

One pass per brick: its crossed edges (linear interpolation, then Newton steps on the analytic
field along the edge, analytic normal; cells.flood's rules), then its cells' loops become triangles
(a centre vertex for strongly bent loops, refined at the end, as cells.flood does).
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit

from sim.fields.cull import field_at, field_grad_at
from sim.fields.density import BLINN, WYVILL, density, density_ds
from sim.surface.cells import COORD_LIMIT, EMPTY, NEWTON_TOL, culling_cell, home_slot, pack, unpack
from sim.surface.transform import KIND_IDENTITY, apply, inverse_point

BRICK = 5  # cells per brick edge (measured with 3 to 8 on the bench workloads: 5 is best or near it)
# counters of the kernel: bricks, corner evaluations, field evaluations, vertices, triangles,
# work bytes
N_BRICKS, N_CORNERS, N_EVALS, N_VERTS, N_TRIS, WORK_BYTES = range(6)


@njit(cache=True)
def _grow1(a, used, need):
    b = np.empty(max(2 * a.shape[0], used + need), a.dtype)
    b[:used] = a[:used]
    return b


@njit(cache=True)
def _grow3(a, used, need):
    b = np.empty((max(2 * a.shape[0], used + need), 3), a.dtype)
    b[:used] = a[:used]
    return b


@njit(cache=True)
def _rehash(keys, axes, vals):
    """An (key, axis) -> value table at twice the capacity (EMPTY keys are free slots)."""
    cap = 2 * keys.shape[0]
    mask = cap - 1
    nk = np.full(cap, EMPTY, np.int64)
    na = np.zeros(cap, np.int8)
    nv = np.empty(cap, np.int32)
    for s in range(keys.shape[0]):
        if keys[s] != EMPTY:
            t = (home_slot(keys[s], mask) + axes[s]) & mask
            while nk[t] != EMPTY:
                t = (t + 1) & mask
            nk[t] = keys[s]
            na[t] = axes[s]
            nv[t] = vals[s]
    return nk, na, nv


@njit(cache=True)
def _seed(fa, B, reach, bkeys, bax, bval, queue):
    """Bricks holding a sign change on the axis lines through each ball centre: queued and marked
    in the brick table (value 0). Returns (bkeys, bax, bval, queue, queued, n_bricks, evals)."""
    kind, packed, meta, dims, starts, items, T0, tkind, tparams = fa[:9]
    h = fa[12]
    g0, g1, g2, ginv = meta[0], meta[1], meta[2], meta[3]
    gd0, gd1, gd2 = dims[0], dims[1], dims[2]
    top = 0
    nb = 0
    evals = 0
    for b in range(packed.shape[0]):
        cx, cy, cz = inverse_point(fa[7], fa[8], packed[b, 0], packed[b, 1], packed[b, 2])
        ci = int(math.floor(cx / h))
        cj = int(math.floor(cy / h))
        ck = int(math.floor(cz / h))
        n = int(reach[b] / h) + 2
        for axis in range(3):
            di = 1 if axis == 0 else 0
            dj = 1 if axis == 1 else 0
            dk = 1 if axis == 2 else 0
            i, j, k = ci - n * di - di, cj - n * dj - dj, ck - n * dk - dk
            prev = False
            for step in range(2 * n + 1):
                i += di
                j += dj
                k += dk
                # the field at corner (i, j, k), written out: numba counts references of the
                # arrays handed to a helper on every call (cells.py's performance note)
                x, y, z = i * h, j * h, k * h
                if tkind != KIND_IDENTITY:
                    r = apply(tkind, tparams, x, y, z)
                    x, y, z = r[0], r[1], r[2]
                f = 0.0
                cell = culling_cell(g0, g1, g2, ginv, gd0, gd1, gd2, x, y, z)
                if cell >= 0:
                    for t in range(starts[cell], starts[cell + 1]):
                        ib = items[t]
                        dx = x - packed[ib, 0]
                        dy = y - packed[ib, 1]
                        dz = z - packed[ib, 2]
                        dd = dx * dx + dy * dy + dz * dz
                        if dd < packed[ib, 5]:
                            f += packed[ib, 4] * density(kind, dd * packed[ib, 3])
                cur = f > T0
                if step > 0 and cur != prev:
                    if (nb + 1) * 2 > bkeys.shape[0]:
                        bkeys, bax, bval = _rehash(bkeys, bax, bval)
                    key = pack((i - di) // B, (j - dj) // B, (k - dk) // B)
                    mask = bkeys.shape[0] - 1
                    s = home_slot(key, mask)
                    while bkeys[s] != EMPTY and bkeys[s] != key:
                        s = (s + 1) & mask
                    if bkeys[s] == EMPTY:
                        bkeys[s] = key
                        bval[s] = 0
                        nb += 1
                        if top + 1 > queue.shape[0]:
                            queue = _grow1(queue, top, 1)
                        queue[top] = key
                        top += 1
                prev = cur
            evals += 2 * n + 1
    return bkeys, bax, bval, queue, top, nb, evals


@njit(cache=True, error_model="numpy")
def _brick_batch(fa, B, loop_t, edge_t, bkeys, bval, queue, top_in, nb_in,
                 ekeys, eax, eval_, ne_in, verts, norms, nv_in, tris, nt_in, centres, ncen_in,
                 vals, ins, rowbits, ev, cand, d2x, d2y, d2z, counters):
    """Process queued bricks until the queue is empty or a buffer could overflow in the next
    brick (the caller grows it). Returns (top, n_bricks, n_face_edges, n_verts, n_tris, n_centres).
    Arrays are never reassigned here (numba would count references on every iteration)."""
    kind, packed, meta, dims, starts, items, T0, tkind, tparams = fa[:9]
    h = fa[12]
    N = B + 1
    NN = N * N
    N3 = NN * N
    top = top_in
    nb = nb_in
    ne = ne_in
    nv = nv_in
    nt = nt_in
    ncen = ncen_in
    sag_tol = fa[13]
    sag_limit = (8.0 * sag_tol * h) ** 2
    lv = np.empty(12, np.int64)
    corners = 0
    evals = 0
    g0, g1, g2, ginv = meta[0], meta[1], meta[2], meta[3]
    gd0, gd1, gd2 = dims[0], dims[1], dims[2]
    max_v = 3 * B * NN
    max_c = 4 * B * B * B
    max_t = 12 * B * B * B
    max_e = 6 * 2 * B * N
    full_b = (1 << B) - 1
    full_n = (1 << N) - 1
    doff = np.empty(8, np.int64)
    for c in range(8):
        doff[c] = (c & 1) + N * ((c >> 1) & 1) + NN * (c >> 2)
    while top > 0:
        if (nb + 6) * 2 > bkeys.shape[0] or (ne + max_e) * 2 > ekeys.shape[0] \
                or nv + max_v + max_c > verts.shape[0] or nt + max_t > tris.shape[0] \
                or ncen + max_c > centres.shape[0] or top + 6 > queue.shape[0]:
            break
        top -= 1
        I, J, K = unpack(queue[top])
        i0, j0, k0 = I * B, J * B, K * B
        # field on the brick's corners
        for c in range(N3):
            vals[c] = 0.0
        nc = 0
        if tkind == KIND_IDENTITY:
            x0, x1 = i0 * h, (i0 + B) * h
            y0, y1 = j0 * h, (j0 + B) * h
            z0, z1 = k0 * h, (k0 + B) * h
            for b in range(packed.shape[0]):
                cx, cy, cz = packed[b, 0], packed[b, 1], packed[b, 2]
                ex = x0 - cx if cx < x0 else (cx - x1 if cx > x1 else 0.0)
                ey = y0 - cy if cy < y0 else (cy - y1 if cy > y1 else 0.0)
                ez = z0 - cz if cz < z0 else (cz - z1 if cz > z1 else 0.0)
                s2 = packed[b, 5]
                if ex * ex + ey * ey + ez * ez >= s2:
                    continue
                cand[nc] = b
                nc += 1
                inv = packed[b, 3]
                qb = packed[b, 4]
                for m in range(N):
                    d = (i0 + m) * h - cx
                    d2x[m] = d * d * inv
                    d = (j0 + m) * h - cy
                    d2y[m] = d * d * inv
                    d = (k0 + m) * h - cz
                    d2z[m] = d * d * inv
                for lk in range(N):
                    for lj in range(N):
                        syz = d2y[lj] + d2z[lk]
                        if syz >= 1.0 and kind != BLINN:
                            continue
                        row = lj * N + lk * NN
                        if kind == WYVILL:
                            # (1 - s)^2 (1 - 4 s / 9), exactly 0 from s = 1 on: no branch, so
                            # the row vectorises
                            for li in range(N):
                                t = min(syz + d2x[li], 1.0)
                                vals[row + li] += qb * ((1.0 - t) * (1.0 - t) * (1.0 - (4.0 / 9.0) * t))
                        else:
                            for li in range(N):
                                vals[row + li] += qb * density(kind, syz + d2x[li])
        else:
            for lk in range(N):
                for lj in range(N):
                    for li in range(N):
                        r = apply(tkind, tparams, (i0 + li) * h, (j0 + lj) * h, (k0 + lk) * h)
                        vals[li + lj * N + lk * NN] = field_at(kind, packed, meta, dims, starts, items,
                                                               r[0], r[1], r[2])
        corners += N3
        for c in range(N3):
            ins[c] = 1 if vals[c] > T0 else 0
        # the inside bits of each corner row along x (bit li), so crossed edges and cell cases
        # come from a few bit operations per row instead of a load per corner
        for row_i in range(NN):
            bits = 0
            for li in range(N):
                bits |= np.int64(ins[row_i * N + li]) << li
            rowbits[row_i] = bits
        # crossings: one pass over the brick's edges (each crossed edge gets its vertex, looked up
        # in the face-edge table when the edge lies on a brick face); no reset of ev is needed,
        # the cells below read only crossed edges
        for ax in range(3):
            for cc in range(B if ax == 2 else N):
                for bb in range(B if ax == 1 else N):
                    r0 = rowbits[bb + cc * N]
                    if ax == 0:
                        crossed = (r0 ^ (r0 >> 1)) & full_b
                    elif ax == 1:
                        crossed = r0 ^ rowbits[bb + 1 + cc * N]
                    else:
                        crossed = r0 ^ rowbits[bb + (cc + 1) * N]
                    if crossed == 0:
                        continue
                    for a in range(B if ax == 0 else N):
                        if (crossed >> a) & 1 == 0:
                            continue
                        q = a + bb * N + cc * NN
                        vid = -1
                        gi, gj, gk = i0 + a, j0 + bb, k0 + cc
                        # on a brick face unless both other local indices are inner
                        if ax == 0:
                            face = bb == 0 or bb == B or cc == 0 or cc == B
                        elif ax == 1:
                            face = a == 0 or a == B or cc == 0 or cc == B
                        else:
                            face = a == 0 or a == B or bb == 0 or bb == B
                        slot = -1
                        if face:
                            key = pack(gi, gj, gk)
                            emask = ekeys.shape[0] - 1
                            slot = (home_slot(key, emask) + ax) & emask
                            while ekeys[slot] != EMPTY and not (ekeys[slot] == key and eax[slot] == ax):
                                slot = (slot + 1) & emask
                            if ekeys[slot] != EMPTY:
                                vid = eval_[slot]
                        if vid < 0:
                            v0 = vals[q]
                            v1 = vals[q + (1 if ax == 0 else (N if ax == 1 else NN))]
                            tt = min(1.0, max(0.0, (T0 - v0) / (v1 - v0)))
                            verts[nv, 0] = gi * h
                            verts[nv, 1] = gj * h
                            verts[nv, 2] = gk * h
                            verts[nv, ax] += tt * h
                            lower = gi if ax == 0 else (gj if ax == 1 else gk)
                            px = np.float64(verts[nv, 0])
                            py = np.float64(verts[nv, 1])
                            pz = np.float64(verts[nv, 2])
                            lo_s = lower * h - (px if ax == 0 else (py if ax == 1 else pz))
                            # Newton along the edge (kept on it); inline: numba counts
                            # references of arrays handed to a helper, ~50 ns a call
                            ux = 1.0 if ax == 0 else 0.0
                            uy = 1.0 if ax == 1 else 0.0
                            uz = 1.0 if ax == 2 else 0.0
                            hi_s = lo_s + h
                            f = gx = gy = gz = 0.0
                            for _it in range(4):
                                X, Y, Z = px, py, pz
                                j00 = j11 = j22 = 1.0
                                j01 = j02 = j10 = j12 = j20 = j21 = 0.0
                                if tkind != KIND_IDENTITY:
                                    X, Y, Z, j00, j01, j02, j10, j11, j12, j20, j21, j22 = apply(
                                        tkind, tparams, px, py, pz)
                                    cell = culling_cell(g0, g1, g2, ginv, gd0, gd1, gd2, X, Y, Z)
                                    t_lo = starts[cell] if cell >= 0 else 0
                                    t_hi = starts[cell + 1] if cell >= 0 else 0
                                else:
                                    t_lo = 0
                                    t_hi = nc
                                f = gx = gy = gz = 0.0
                                for t in range(t_lo, t_hi):
                                    ib = items[t] if tkind != KIND_IDENTITY else cand[t]
                                    dx = X - packed[ib, 0]
                                    dy = Y - packed[ib, 1]
                                    dz = Z - packed[ib, 2]
                                    dd = dx * dx + dy * dy + dz * dz
                                    if dd < packed[ib, 5]:
                                        inv = packed[ib, 3]
                                        w0, w1 = density_ds(kind, dd * inv)
                                        qb = packed[ib, 4]
                                        f += qb * w0
                                        kk = 2.0 * qb * w1 * inv
                                        gx += kk * dx
                                        gy += kk * dy
                                        gz += kk * dz
                                if tkind != KIND_IDENTITY:
                                    gx, gy, gz = (j00 * gx + j10 * gy + j20 * gz,
                                                  j01 * gx + j11 * gy + j21 * gz,
                                                  j02 * gx + j12 * gy + j22 * gz)
                                evals += 1
                                slope = gx * ux + gy * uy + gz * uz
                                if slope == 0.0:
                                    break
                                step = -(f - T0) / slope
                                if step < lo_s:
                                    step = 0.5 * lo_s
                                elif step > hi_s:
                                    step = 0.5 * hi_s
                                px += step * ux
                                py += step * uy
                                pz += step * uz
                                lo_s -= step
                                hi_s -= step
                                if abs(step) < NEWTON_TOL * h:
                                    break
                            gl = math.sqrt(gx * gx + gy * gy + gz * gz)
                            along = gx * ux + gy * uy + gz * uz
                            sign = 1.0 if v0 > T0 else -1.0
                            if gl > 0.0 and (abs(f - T0) <= 0.05 * gl * h or -along * sign >= 0.0):
                                nx, ny, nz = -gx / gl, -gy / gl, -gz / gl
                            elif gl > 0.0:
                                nx, ny, nz = gx / gl, gy / gl, gz / gl
                            else:
                                nx, ny, nz = sign * ux, sign * uy, sign * uz
                            verts[nv, 0] = px
                            verts[nv, 1] = py
                            verts[nv, 2] = pz
                            norms[nv, 0] = nx
                            norms[nv, 1] = ny
                            norms[nv, 2] = nz
                            vid = nv
                            nv += 1
                            if face:
                                ekeys[slot] = key
                                eax[slot] = ax
                                eval_[slot] = vid
                                ne += 1
                        ev[3 * q + ax] = vid
        # cells: their loops of crossing vertices
        for lk in range(B):
            for lj in range(B):
                ra = rowbits[lj + lk * N]
                rb = rowbits[lj + 1 + lk * N]
                rc = rowbits[lj + (lk + 1) * N]
                rd = rowbits[lj + 1 + (lk + 1) * N]
                if ra == rb and ra == rc and ra == rd and (ra == 0 or ra == full_n):
                    continue
                for li in range(B):
                    base = li + lj * N + lk * NN
                    # corner c = (x, y, z) bits: 0, 1 from row (lj, lk), 2, 3 from (lj + 1, lk),
                    # 4, 5 from (lj, lk + 1), 6, 7 from (lj + 1, lk + 1)
                    cube = (((ra >> li) & 3) | (((rb >> li) & 3) << 2) | (((rc >> li) & 3) << 4)
                            | (((rd >> li) & 3) << 6))
                    if cube == 0 or cube == 255:
                        continue
                    nloops = loop_t[cube, 0]
                    pos = 1
                    for lp in range(nloops):
                        n = loop_t[cube, pos]
                        for m in range(n):
                            e = loop_t[cube, pos + 1 + m]
                            lv[m] = ev[3 * (base + doff[edge_t[e, 0]]) + edge_t[e, 1]]
                        pos += n + 1
                        # a fan around a centre vertex when the loop bends more than the sag
                        # tolerance allows, else from the vertex with the shortest diagonals
                        # (cells.flood's rules; the centre is refined by _refine_centres)
                        centre = -1
                        if n > 3 and sag_tol < 1e30:
                            worst = 0.0
                            half = n // 2
                            for m in range(n - half):
                                va = lv[m]
                                vb = lv[m + half]
                                ex = verts[va, 0] - verts[vb, 0]
                                ey = verts[va, 1] - verts[vb, 1]
                                ez = verts[va, 2] - verts[vb, 2]
                                mx = norms[va, 0] - norms[vb, 0]
                                my = norms[va, 1] - norms[vb, 1]
                                mz = norms[va, 2] - norms[vb, 2]
                                worst = max(worst, (ex * ex + ey * ey + ez * ez) * (mx * mx + my * my + mz * mz))
                            if worst > sag_limit:
                                cx = cy = cz = mx = my = mz = 0.0
                                for m in range(n):
                                    va = lv[m]
                                    cx += verts[va, 0]
                                    cy += verts[va, 1]
                                    cz += verts[va, 2]
                                    mx += norms[va, 0]
                                    my += norms[va, 1]
                                    mz += norms[va, 2]
                                ml = math.sqrt(mx * mx + my * my + mz * mz)
                                if ml > 0.0:
                                    verts[nv, 0] = cx / n
                                    verts[nv, 1] = cy / n
                                    verts[nv, 2] = cz / n
                                    norms[nv, 0] = mx / ml
                                    norms[nv, 1] = my / ml
                                    norms[nv, 2] = mz / ml
                                    centres[ncen] = nv
                                    ncen += 1
                                    centre = nv
                                    nv += 1
                        if centre >= 0:
                            for m in range(n):
                                tris[nt, 0] = centre
                                tris[nt, 1] = lv[m]
                                tris[nt, 2] = lv[m + 1 if m + 1 < n else 0]
                                nt += 1
                            continue
                        best = 0
                        if n > 3:
                            best_len = np.inf
                            for o in range(n):
                                total = 0.0
                                va = lv[o]
                                for m in range(2, n - 1):
                                    w = o + m
                                    vb = lv[w - n if w >= n else w]
                                    ex = verts[va, 0] - verts[vb, 0]
                                    ey = verts[va, 1] - verts[vb, 1]
                                    ez = verts[va, 2] - verts[vb, 2]
                                    total += ex * ex + ey * ey + ez * ez
                                if total < best_len:
                                    best_len = total
                                    best = o
                        for m in range(1, n - 1):
                            w = best + m
                            tris[nt, 0] = lv[best]
                            tris[nt, 1] = lv[w - n if w >= n else w]
                            w += 1
                            tris[nt, 2] = lv[w - n if w >= n else w]
                            nt += 1
        # neighbours across faces whose corners have both signs
        for fc in range(6):
            ax = fc >> 1
            side = B if (fc & 1) else 0
            stride_a = 1 if ax == 0 else (N if ax == 1 else NN)
            su = N if ax == 0 else 1
            sw = N if ax == 2 else NN
            first = ins[side * stride_a]
            mixed = False
            for u in range(N):
                for w in range(N):
                    if ins[side * stride_a + u * su + w * sw] != first:
                        mixed = True
                        break
                if mixed:
                    break
            if not mixed:
                continue
            d = 1 if (fc & 1) else -1
            key = pack(I + d if ax == 0 else I, J + d if ax == 1 else J, K + d if ax == 2 else K)
            bmask = bkeys.shape[0] - 1
            s = home_slot(key, bmask)
            while bkeys[s] != EMPTY and bkeys[s] != key:
                s = (s + 1) & bmask
            if bkeys[s] == EMPTY:
                ni, nj, nk = unpack(key)
                if abs(ni * B) > COORD_LIMIT or abs(nj * B) > COORD_LIMIT or abs(nk * B) > COORD_LIMIT:
                    continue
                bkeys[s] = key
                bval[s] = 0
                nb += 1
                queue[top] = key
                top += 1
    counters[N_CORNERS] += corners
    counters[N_EVALS] += evals
    return top, nb, ne, nv, nt, ncen


@njit(cache=True, inline="always", error_model="numpy")
def _newton(kind, packed, meta, dims, starts, items, T0, tkind, tparams, h, cand, nc,
            px, py, pz, ux, uy, uz, lo_s, hi_s, sign):
    """Newton steps on f = T0 from p along the unit direction u, kept within [lo_s, hi_s] (m)
    of p, until a step is below NEWTON_TOL * h (at most 4 evaluations). The field sums the
    candidate balls cand[:nc] (nc >= 0, no transform) or goes through the culling index.
    Returns (x, y, z, nx, ny, nz, evaluations): the normal is -grad f / |grad f| where Newton
    converged, else oriented towards the outside (sign: +1 when u points from inside to out),
    as in cells.flood."""
    f = gx = gy = gz = 0.0
    evals = 0
    for _it in range(4):
        if nc >= 0:
            f = gx = gy = gz = 0.0
            for t in range(nc):
                b = cand[t]
                dx = px - packed[b, 0]
                dy = py - packed[b, 1]
                dz = pz - packed[b, 2]
                dd = dx * dx + dy * dy + dz * dz
                if dd < packed[b, 5]:
                    inv = packed[b, 3]
                    v0, v1 = density_ds(kind, dd * inv)
                    qb = packed[b, 4]
                    f += qb * v0
                    kk = 2.0 * qb * v1 * inv
                    gx += kk * dx
                    gy += kk * dy
                    gz += kk * dz
        elif tkind == KIND_IDENTITY:
            f, gx, gy, gz = field_grad_at(kind, packed, meta, dims, starts, items, px, py, pz)
        else:
            X, Y, Z, j00, j01, j02, j10, j11, j12, j20, j21, j22 = apply(tkind, tparams, px, py, pz)
            f, gx, gy, gz = field_grad_at(kind, packed, meta, dims, starts, items, X, Y, Z)
            gx, gy, gz = (j00 * gx + j10 * gy + j20 * gz, j01 * gx + j11 * gy + j21 * gz,
                          j02 * gx + j12 * gy + j22 * gz)
        evals += 1
        slope = gx * ux + gy * uy + gz * uz
        if slope == 0.0:
            break
        step = -(f - T0) / slope
        # stay inside the allowed range: go halfway to the bound Newton would cross
        if step < lo_s:
            step = 0.5 * lo_s
        elif step > hi_s:
            step = 0.5 * hi_s
        px += step * ux
        py += step * uy
        pz += step * uz
        lo_s -= step
        hi_s -= step
        if abs(step) < NEWTON_TOL * h:
            break
    gl = math.sqrt(gx * gx + gy * gy + gz * gz)
    along = gx * ux + gy * uy + gz * uz
    converged = abs(f - T0) <= 0.05 * gl * h  # within about h / 20 of the surface
    if gl > 0.0 and (converged or -along * sign >= 0.0):
        return px, py, pz, -gx / gl, -gy / gl, -gz / gl, evals
    if gl > 0.0:
        return px, py, pz, gx / gl, gy / gl, gz / gl, evals
    return px, py, pz, sign * ux, sign * uy, sign * uz, evals


@njit(cache=True, error_model="numpy")
def _refine_centres(fa, verts, norms, centres, n_centres, counters):
    """Centre vertices centres[:n_centres] onto the surface along the unit direction held in
    their normal rows (within h), with their analytic normals."""
    kind, packed, meta, dims, starts, items, T0, tkind, tparams = fa[:9]
    h = fa[12]
    none = np.empty(0, np.int32)
    evals = 0
    for c in range(n_centres):
        v = centres[c]
        px, py, pz, nx, ny, nz, ne = _newton(
            kind, packed, meta, dims, starts, items, T0, tkind, tparams, h, none, -1,
            np.float64(verts[v, 0]), np.float64(verts[v, 1]), np.float64(verts[v, 2]),
            np.float64(norms[v, 0]), np.float64(norms[v, 1]), np.float64(norms[v, 2]), -h, h, 1.0)
        evals += ne
        verts[v, 0] = px
        verts[v, 1] = py
        verts[v, 2] = pz
        norms[v, 0] = nx
        norms[v, 1] = ny
        norms[v, 2] = nz
    counters[N_EVALS] += evals


@njit(cache=True)
def brick_extract_kernel(fa, B, reach, loop_t, edge_t, est_cells):
    """The whole extraction: returns (vertices float32 (n, 3), normals, triangles uint32 (m, 3),
    counters [bricks, corners, field evaluations, vertices, triangles, work bytes])."""
    counters = np.zeros(6, np.int64)
    cap = 64
    while cap < 4 * max(16, est_cells // (B * B)):
        cap *= 2
    bkeys = np.full(cap, EMPTY, np.int64)
    bax = np.zeros(cap, np.int8)
    bval = np.zeros(cap, np.int32)
    queue = np.empty(256, np.int64)
    bkeys, bax, bval, queue, top, nb, evals = _seed(fa, B, reach, bkeys, bax, bval, queue)
    counters[N_EVALS] += evals
    ecap = 64
    while ecap < max(64, est_cells):
        ecap *= 2
    ekeys = np.full(ecap, EMPTY, np.int64)
    eax = np.zeros(ecap, np.int8)
    eval_ = np.empty(ecap, np.int32)
    nvc = max(256, est_cells + 3 * B * (B + 1) ** 2)
    verts = np.empty((nvc, 3), np.float32)
    norms = np.empty((nvc, 3), np.float32)
    cand = np.empty(fa[1].shape[0], np.int32)
    tris = np.empty((max(256, 2 * est_cells), 3), np.uint32)
    centres = np.empty(max(256, est_cells // 8), np.int32)
    N = B + 1
    vals = np.empty(N ** 3)
    ins = np.empty(N ** 3, np.uint8)
    rowbits = np.empty(N ** 2, np.int64)
    ev = np.empty(3 * N ** 3, np.int32)
    d2x = np.empty(N)
    d2y = np.empty(N)
    d2z = np.empty(N)
    ne = 0
    nv = 0
    nt = 0
    ncen = 0
    grow_v = 3 * B * N * N + 4 * B ** 3
    while True:
        top, nb, ne, nv, nt, ncen = _brick_batch(fa, B, loop_t, edge_t, bkeys, bval, queue, top, nb,
                                                 ekeys, eax, eval_, ne, verts, norms, nv, tris, nt,
                                                 centres, ncen, vals, ins, rowbits, ev, cand, d2x, d2y,
                                                 d2z, counters)
        if top == 0:
            break
        if (nb + 6) * 2 > bkeys.shape[0]:
            bkeys, bax, bval = _rehash(bkeys, bax, bval)
        if (ne + 12 * B * N) * 2 > ekeys.shape[0]:
            ekeys, eax, eval_ = _rehash(ekeys, eax, eval_)
        if nv + grow_v > verts.shape[0]:
            verts = _grow3(verts, nv, grow_v)
            norms = _grow3(norms, nv, grow_v)
        if nt + 12 * B ** 3 > tris.shape[0]:
            tris = _grow3(tris, nt, 12 * B ** 3)
        if ncen + 4 * B ** 3 > centres.shape[0]:
            centres = _grow1(centres, ncen, 4 * B ** 3)
        if top + 6 > queue.shape[0]:
            queue = _grow1(queue, top, 6)
    _refine_centres(fa, verts, norms, centres, ncen, counters)
    counters[N_BRICKS] = nb
    counters[N_VERTS] = nv
    counters[N_TRIS] = nt
    work = (bkeys.nbytes + bax.nbytes + bval.nbytes + queue.nbytes + ekeys.nbytes + eax.nbytes
            + eval_.nbytes + cand.nbytes + centres.nbytes + vals.nbytes + ins.nbytes + rowbits.nbytes
            + ev.nbytes
            + (verts.shape[0] - nv) * 12 + (norms.shape[0] - nv) * 12 + (tris.shape[0] - nt) * 12)
    counters[WORK_BYTES] = work
    return verts[:nv], norms[:nv], tris[:nt], counters


def extract_bricks(balls, h: float, transform, reach: np.ndarray, brick: int = BRICK,
                   sag_tolerance: float | None = None):
    """Mesh and ExtractStats of the surface of `balls` at cube size h (m) by the brick flood;
    reach: the balls' world-space support radii (m), from sim.surface.api.world_reach."""
    from sim.mesh import Mesh
    from sim.surface import api, tables

    fa = api.field_args(balls, transform, (0.0, 0.0, 0.0), h,
                        api.SAG_TOLERANCE if sag_tolerance is None else sag_tolerance)
    # the summed sphere areas over h^2: an estimate of the surface cells (buffers grow if short)
    est = int(np.sum(4.0 * math.pi * (0.6 * reach) ** 2) / (h * h))
    verts, norms, tris, cnt = brick_extract_kernel(fa, int(brick), reach, tables.LOOP_TABLE,
                                                   tables.EDGE_TABLE, est)
    idx = balls.index()
    stats = api.ExtractStats(int(cnt[N_EVALS] + cnt[N_CORNERS]), int(cnt[N_CORNERS]),
                             int(cnt[WORK_BYTES]) + idx.starts.nbytes + idx.items.nbytes)
    return Mesh(verts, norms, tris), stats
