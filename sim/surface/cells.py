"""The shared cell machinery of both extractors: a hash table keyed by grid corner, the
marching-cubes step of one cell, and the surface-following flood.

Grid: corner (i, j, k) sits at origin + h * (i, j, k); cell (i, j, k) is the cube whose lowest
corner is corner (i, j, k). Indices are unbounded in practice (|i| < 2^20, about 10^6 cells per
axis); nothing is allocated per grid, only per corner that the surface touches.

One hash table entry per corner holds its field value (float32), flags (bit 0: value computed,
bit 1: the cell with this lowest corner has been visited, i.e. the thesis's timestamp) and the
vertex index of the crossing on each of the three edges leaving the corner along +x, +y, +z
(-1 when none yet). So each edge crossing is computed once and shared by the (up to four)
cells around the edge. Slots are chosen by hashing 4x4x4 blocks of corners and placing the 64
corners of a block in 64 consecutive slots, so that neighbouring corners share cache lines.
Linear probing; the table doubles (rehash) before it is 60% full.

Workspace tuple `ws`: keys, vals, flags, edges, verts, norms, tris, stack, counters, scratch_slots,
scratch_vals, scratch_loop; counters = [n_keys, n_verts, n_tris, stack_top, mask, field_evals].
Field arguments `fa`: (density kind, packed balls, index meta, dims, starts, items, T0,
transform kind, transform params, origin x, y, z, h).
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit

from sim.fields.cull import field_at, field_grad_at
from sim.surface.transform import KIND_IDENTITY, apply

EMPTY = -1
OFFSET = 1 << 20
COORD_LIMIT = OFFSET - 2
N_KEYS, N_VERTS, N_TRIS, TOP, MASK, EVALS = range(6)


@njit(cache=True)
def pack(i, j, k):
    """Corner/cell (i, j, k) -> one int64 key (each index offset by 2^20 into 21 bits)."""
    return ((i + OFFSET) << 42) | ((j + OFFSET) << 21) | (k + OFFSET)


@njit(cache=True)
def unpack(key):
    """Inverse of pack."""
    return (key >> 42) - OFFSET, ((key >> 21) & 0x1FFFFF) - OFFSET, (key & 0x1FFFFF) - OFFSET


@njit(cache=True)
def home_slot(i, j, k, mask):
    """First slot probed for corner (i, j, k): hashed 4x4x4 block, then the corner's place in it."""
    b = ((i >> 2) * 0x9E3779B1) ^ ((j >> 2) * 0x85EBCA77) ^ ((k >> 2) * 0xC2B2AE3D)
    b ^= b >> 17
    return ((b << 6) | ((i & 3) | ((j & 3) << 2) | ((k & 3) << 4))) & mask


def new_workspace(n_corners: int, n_verts: int, n_tris: int):
    """Allocate a workspace for about this many corners, vertices and triangles."""
    cap = 64
    while cap * 0.6 < n_corners + 64:
        cap *= 2
    counters = np.zeros(6, np.int64)
    counters[MASK] = cap - 1
    return (np.full(cap, EMPTY, np.int64), np.empty(cap, np.float32), np.zeros(cap, np.uint8),
            np.empty(cap * 3, np.int32), np.empty((max(n_verts, 64), 3), np.float32),
            np.empty((max(n_verts, 64), 3), np.float32), np.empty((max(n_tris, 64), 3), np.uint32),
            np.empty(max(256, n_corners // 8), np.int64), counters, np.empty(8, np.int64), np.empty(8, np.float64),
            np.empty(12, np.int64))


@njit(cache=True)
def _insert_raw(keys, mask, key, i, j, k):
    s = home_slot(i, j, k, mask)
    while keys[s] != EMPTY and keys[s] != key:
        s = (s + 1) & mask
    return s


@njit(cache=True)
def _rehash(ws):
    keys, vals, flags, edges, verts, norms, tris, stack, cnt, sl, sv, lv = ws
    cap = 2 * keys.shape[0]
    mask = cap - 1
    nk = np.full(cap, EMPTY, np.int64)
    nv = np.empty(cap, np.float32)
    nf = np.zeros(cap, np.uint8)
    ne = np.empty(cap * 3, np.int32)
    for s in range(keys.shape[0]):
        key = keys[s]
        if key != EMPTY:
            i, j, k = unpack(key)
            t = _insert_raw(nk, mask, key, i, j, k)
            nk[t] = key
            nv[t] = vals[s]
            nf[t] = flags[s]
            ne[3 * t] = edges[3 * s]
            ne[3 * t + 1] = edges[3 * s + 1]
            ne[3 * t + 2] = edges[3 * s + 2]
    cnt[MASK] = mask
    return (nk, nv, nf, ne, verts, norms, tris, stack, cnt, sl, sv, lv)


@njit(cache=True)
def ensure(ws, keys_needed, verts_needed, tris_needed, stack_needed):
    """Grow the workspace (doubling) so that the next step has room; returns the workspace."""
    cnt = ws[8]
    if (cnt[N_KEYS] + keys_needed) * 5 > ws[0].shape[0] * 3:
        ws = _rehash(ws)
    keys, vals, flags, edges, verts, norms, tris, stack, cnt, sl, sv, lv = ws
    grown = False
    if cnt[N_VERTS] + verts_needed > verts.shape[0]:
        n = max(2 * verts.shape[0], cnt[N_VERTS] + verts_needed)
        v2 = np.empty((n, 3), np.float32)
        n2 = np.empty((n, 3), np.float32)
        v2[:cnt[N_VERTS]] = verts[:cnt[N_VERTS]]
        n2[:cnt[N_VERTS]] = norms[:cnt[N_VERTS]]
        verts, norms, grown = v2, n2, True
    if cnt[N_TRIS] + tris_needed > tris.shape[0]:
        n = max(2 * tris.shape[0], cnt[N_TRIS] + tris_needed)
        t2 = np.empty((n, 3), np.uint32)
        t2[:cnt[N_TRIS]] = tris[:cnt[N_TRIS]]
        tris, grown = t2, True
    if cnt[TOP] + stack_needed > stack.shape[0]:
        n = max(2 * stack.shape[0], cnt[TOP] + stack_needed)
        s2 = np.empty(n, np.int64)
        s2[:cnt[TOP]] = stack[:cnt[TOP]]
        stack, grown = s2, True
    if grown:
        return (keys, vals, flags, edges, verts, norms, tris, stack, cnt, sl, sv, lv)
    return ws


@njit(cache=True)
def slot(ws, i, j, k):
    """Slot of corner (i, j, k), inserted (value not yet computed) when absent."""
    keys = ws[0]
    cnt = ws[8]
    mask = cnt[MASK]
    key = pack(i, j, k)
    s = home_slot(i, j, k, mask)
    while True:
        kk = keys[s]
        if kk == key:
            return s
        if kk == EMPTY:
            keys[s] = key
            ws[2][s] = 0
            e = ws[3]
            e[3 * s] = -1
            e[3 * s + 1] = -1
            e[3 * s + 2] = -1
            cnt[N_KEYS] += 1
            return s
        s = (s + 1) & mask


@njit(cache=True)
def value_at(fa, x, y, z):
    """Field at world point (x, y, z) (through the transform)."""
    if fa[7] != KIND_IDENTITY:
        r = apply(fa[7], fa[8], x, y, z)
        x, y, z = r[0], r[1], r[2]
    return field_at(fa[0], fa[1], fa[2], fa[3], fa[4], fa[5], x, y, z)


@njit(cache=True)
def value_grad_at(fa, x, y, z):
    """Field and its world-space gradient J^T grad f at world point (x, y, z)."""
    if fa[7] == KIND_IDENTITY:
        return field_grad_at(fa[0], fa[1], fa[2], fa[3], fa[4], fa[5], x, y, z)
    r = apply(fa[7], fa[8], x, y, z)
    f, gx, gy, gz = field_grad_at(fa[0], fa[1], fa[2], fa[3], fa[4], fa[5], r[0], r[1], r[2])
    return (f, r[3] * gx + r[6] * gy + r[9] * gz, r[4] * gx + r[7] * gy + r[10] * gz,
            r[5] * gx + r[8] * gy + r[11] * gz)


@njit(cache=True)
def corner_value(ws, fa, i, j, k):
    """Field value at corner (i, j, k), computed once and kept in the table."""
    s = slot(ws, i, j, k)
    flags = ws[2]
    if (flags[s] & 1) == 0:
        h = fa[12]
        ws[1][s] = value_at(fa, fa[9] + i * h, fa[10] + j * h, fa[11] + k * h)
        flags[s] |= 1
        ws[8][EVALS] += 1
    return s


@njit(cache=True)
def _new_vertex(ws, fa, i, j, k, axis, v0, v1):
    """Vertex where the edge from corner (i, j, k) along `axis` crosses T0: linear interpolation,
    then one Newton step on the analytic field kept inside the bracketing sub-interval (a secant
    step when Newton leaves it). Normal: -grad f normalised (outward), at the interpolated point."""
    T0 = fa[6]
    h = fa[12]
    t = (T0 - v0) / (v1 - v0)
    t = min(1.0, max(0.0, t))
    p = np.empty(3)
    p[0] = fa[9] + i * h
    p[1] = fa[10] + j * h
    p[2] = fa[11] + k * h
    base = p[axis]
    p[axis] = base + t * h
    f, gx, gy, gz = value_grad_at(fa, p[0], p[1], p[2])
    ws[8][EVALS] += 1
    g_axis = gx if axis == 0 else (gy if axis == 1 else gz)
    r = f - T0
    if (r > 0.0) == (v0 - T0 > 0.0):
        lo, flo, hi, fhi = t, r, 1.0, v1 - T0
    else:
        lo, flo, hi, fhi = 0.0, v0 - T0, t, r
    slope = g_axis * h
    t2 = t - r / slope if slope != 0.0 else -1.0
    if not (lo <= t2 <= hi):
        t2 = lo + (hi - lo) * flo / (flo - fhi) if flo != fhi else t
    p[axis] = base + t2 * h
    n = ws[8][N_VERTS]
    verts = ws[4]
    norms = ws[5]
    verts[n, 0] = p[0]
    verts[n, 1] = p[1]
    verts[n, 2] = p[2]
    gl = math.sqrt(gx * gx + gy * gy + gz * gz)
    if gl > 0.0:
        norms[n, 0] = -gx / gl
        norms[n, 1] = -gy / gl
        norms[n, 2] = -gz / gl
    else:
        # flat field: the edge direction from inside to outside
        norms[n, 0] = 0.0
        norms[n, 1] = 0.0
        norms[n, 2] = 0.0
        norms[n, axis] = 1.0 if v0 > v1 else -1.0
    ws[8][N_VERTS] = n + 1
    return n


@njit(cache=True)
def _needs_centre(ws, fa, lv, n):
    """Whether a loop bends enough to deserve a centre vertex: its estimated sag (the widest
    vertex pair's distance times the angle between their normals, over 8, as for a circular
    arc) exceeds fa[13] * h."""
    verts = ws[4]
    norms = ws[5]
    worst = 0.0
    for a in range(n):
        for b in range(a + 1, n):
            va = lv[a]
            vb = lv[b]
            dx = verts[va, 0] - verts[vb, 0]
            dy = verts[va, 1] - verts[vb, 1]
            dz = verts[va, 2] - verts[vb, 2]
            ex = norms[va, 0] - norms[vb, 0]
            ey = norms[va, 1] - norms[vb, 1]
            ez = norms[va, 2] - norms[vb, 2]
            est = (dx * dx + dy * dy + dz * dz) * (ex * ex + ey * ey + ez * ez)
            if est > worst:
                worst = est
    tol = 8.0 * fa[13] * fa[12]
    return worst > tol * tol


@njit(cache=True)
def _centre_vertex(ws, fa, lv, n):
    """A vertex on the surface near the loop's centroid: one Newton step along the mean normal."""
    verts = ws[4]
    norms = ws[5]
    cx = cy = cz = 0.0
    nx = ny = nz = 0.0
    for m in range(n):
        v = lv[m]
        cx += verts[v, 0]
        cy += verts[v, 1]
        cz += verts[v, 2]
        nx += norms[v, 0]
        ny += norms[v, 1]
        nz += norms[v, 2]
    cx /= n
    cy /= n
    cz /= n
    f, gx, gy, gz = value_grad_at(fa, cx, cy, cz)
    ws[8][EVALS] += 1
    nl = math.sqrt(nx * nx + ny * ny + nz * nz)
    if nl > 0.0:
        nx /= nl
        ny /= nl
        nz /= nl
        slope = gx * nx + gy * ny + gz * nz
        if slope != 0.0:
            step = -(f - fa[6]) / slope
            h = fa[12]
            step = min(h, max(-h, step))
            cx += step * nx
            cy += step * ny
            cz += step * nz
    k = ws[8][N_VERTS]
    verts[k, 0] = cx
    verts[k, 1] = cy
    verts[k, 2] = cz
    gl = math.sqrt(gx * gx + gy * gy + gz * gz)
    if gl > 0.0:
        norms[k, 0] = -gx / gl
        norms[k, 1] = -gy / gl
        norms[k, 2] = -gz / gl
    else:
        norms[k, 0] = nx
        norms[k, 1] = ny
        norms[k, 2] = nz
    ws[8][N_VERTS] = k + 1
    return k


@njit(cache=True)
def push(ws, i, j, k):
    """Queue cell (i, j, k) unless it was visited (the caller reserved room with ensure)."""
    s = slot(ws, i, j, k)
    flags = ws[2]
    if (flags[s] & 2) == 0:
        flags[s] |= 2
        cnt = ws[8]
        ws[7][cnt[TOP]] = pack(i, j, k)
        cnt[TOP] += 1


@njit(cache=True)
def process_cell(ws, fa, loop_t, edge_t, face_m, i, j, k):
    """Triangulate cell (i, j, k) and queue the neighbours across faces the surface crosses."""
    sl = ws[9]
    sv = ws[10]
    vals = ws[1]
    T0 = fa[6]
    cube = 0
    for c in range(8):
        s = corner_value(ws, fa, i + (c & 1), j + ((c >> 1) & 1), k + (c >> 2))
        sl[c] = s
        v = vals[s]
        sv[c] = v
        if v > T0:
            cube |= 1 << c
    if cube == 0 or cube == 255:
        return
    edges = ws[3]
    tris = ws[6]
    verts = ws[4]
    lv = ws[11]
    cnt = ws[8]
    nt = cnt[N_TRIS]
    pos = 1
    for _ in range(loop_t[cube, 0]):
        n = loop_t[cube, pos]
        for m in range(n):
            e = loop_t[cube, pos + 1 + m]
            lc = edge_t[e, 0]
            ax = edge_t[e, 1]
            s = sl[lc]
            vid = edges[3 * s + ax]
            if vid < 0:
                vid = _new_vertex(ws, fa, i + (lc & 1), j + ((lc >> 1) & 1), k + (lc >> 2), ax,
                                  sv[lc], sv[lc | (1 << ax)])
                edges[3 * s + ax] = vid
            lv[m] = vid
        pos += n + 1
        if n > 3 and _needs_centre(ws, fa, lv, n):
            c = _centre_vertex(ws, fa, lv, n)
            for m in range(n):
                tris[nt, 0] = c
                tris[nt, 1] = lv[m]
                tris[nt, 2] = lv[(m + 1) % n]
                nt += 1
            continue
        # Fan from the loop vertex whose diagonals are shortest (for a quad: the shorter
        # diagonal), which keeps the triangles closest to the curved surface.
        best = 0
        if n > 3:
            best_len = np.inf
            for o in range(n):
                total = 0.0
                for m in range(2, n - 1):
                    a = lv[o]
                    b = lv[(o + m) % n]
                    dx = verts[a, 0] - verts[b, 0]
                    dy = verts[a, 1] - verts[b, 1]
                    dz = verts[a, 2] - verts[b, 2]
                    total += dx * dx + dy * dy + dz * dz
                if total < best_len:
                    best_len = total
                    best = o
        for m in range(1, n - 1):
            tris[nt, 0] = lv[best]
            tris[nt, 1] = lv[(best + m) % n]
            tris[nt, 2] = lv[(best + m + 1) % n]
            nt += 1
    cnt[N_TRIS] = nt
    for f in range(6):
        fm = face_m[f]
        b = cube & fm
        if b != 0 and b != fm:
            d = 1 if (f & 1) else -1
            ax = f >> 1
            if ax == 0:
                push(ws, i + d, j, k)
            elif ax == 1:
                push(ws, i, j + d, k)
            else:
                push(ws, i, j, k + d)


@njit(cache=True)
def flood(ws, fa, loop_t, edge_t, face_m, max_tris):
    """Process queued cells until the queue is empty; returns the (possibly grown) workspace."""
    while ws[8][TOP] > 0:
        ws = ensure(ws, 14, 16, max_tris, 6)
        cnt = ws[8]
        top = cnt[TOP] - 1
        cnt[TOP] = top
        i, j, k = unpack(ws[7][top])
        if abs(i) > COORD_LIMIT or abs(j) > COORD_LIMIT or abs(k) > COORD_LIMIT:
            continue
        process_cell(ws, fa, loop_t, edge_t, face_m, i, j, k)
    return ws


def workspace_bytes(ws) -> int:
    """Bytes of the workspace's arrays except the used parts of the mesh buffers."""
    total = sum(a.nbytes for a in ws)
    cnt = ws[8]
    return total - int(cnt[N_VERTS]) * 24 - int(cnt[N_TRIS]) * 12
