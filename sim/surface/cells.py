"""The cell machinery shared by the surface code: grid keys and their hash (pack, home_slot),
the refinement steps of a vertex (bracketed_step, newton_step, settle_on_surface), the sag test
of a loop, and the cell-by-cell surface-following flood that triangulates the octree's leaves
(sim.surface.octree; the default extractor, sim.surface.bricks, floods bricks instead).

Grid: corner (i, j, k) sits at origin + h * (i, j, k); cell (i, j, k) is the cube whose lowest
corner is corner (i, j, k). Indices are unbounded in practice (|i| < 2^20, about 10^6 cells per
axis); nothing is allocated per grid, only per 4x4x4 block of corners that the surface touches.

Corner store: a hash table maps a block (i >> 2, j >> 2, k >> 2) to a page of 64 corners; per
corner the page holds its field value (float32), flags (bit 0: value computed, bit 1: the cell
with this lowest corner was visited, i.e. the thesis's timestamp) and the vertex index of the
crossing on each of the three edges leaving the corner along +x, +y, +z (-1: none yet). So each
edge crossing is computed once and shared by the (up to four) cells around the edge, and the
corners of a cell lie in at most 8 pages, which an 8-entry cache (one per block parity) keeps at
hand (hashing single corners made every cell touch 14 random cache lines).

Workspace tuple `ws` (slots WS_*): block_keys, block_pages, vals, flags, edges, verts, norms,
tris, stack, counters (slots N_PAGES, N_VERTS, N_TRIS, TOP, MASK, EVALS, N_BLOCKS). Field
arguments `fa`: sim.surface.args.field_args (slots FA_*).

numba increments and decrements reference counts (atomic calls) for every array handed to a
helper function that is not inlined, so the per-cell path (`_flood_batch`) works on local
arrays and calls helpers that are inlined or take scalars only.
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit

from sim.fields.cull import field_at, field_grad_at
from sim.surface.args import (
    COORD_LIMIT,
    FA_DIMS,
    FA_H,
    FA_ITEMS,
    FA_KIND,
    FA_META,
    FA_OX,
    FA_OY,
    FA_OZ,
    FA_PACKED,
    FA_SAG,
    FA_STARTS,
    FA_T0,
    FA_TKIND,
    FA_TPARAMS,
)
from sim.surface.transform import KIND_IDENTITY, apply

EMPTY = -1
OFFSET = 1 << 20  # added to each index of a key (COORD_LIMIT = OFFSET - 2)
N_PAGES, N_VERTS, N_TRIS, TOP, MASK, EVALS, N_BLOCKS = range(7)
# the workspace's slots (new_workspace)
(WS_BKEYS, WS_BPAGES, WS_VALS, WS_FLAGS, WS_EDGES, WS_VERTS, WS_NORMS, WS_TRIS, WS_STACK,
 WS_COUNTERS) = range(10)
PAGE = 64
NEWTON_TOL = 0.05  # stop refining a vertex once a Newton step is below this fraction of h
# the same for a centre vertex: it starts within the loop's sag (a few hundredths of h) of the
# surface and one Newton step from there is off by about curvature x sag^2 / 2, so its first
# step seldom needs a second evaluation to check it (the loop's edge vertices fix the mesh's
# accuracy; a centre only splits a bent loop)
CENTRE_TOL = 0.2


@njit(cache=True, inline="always")
def pack(i, j, k):
    """Corner/cell (i, j, k) -> one int64 key (each index offset by 2^20 into 21 bits)."""
    return ((i + OFFSET) << 42) | ((j + OFFSET) << 21) | (k + OFFSET)


@njit(cache=True, inline="always")
def unpack(key):
    """Inverse of pack."""
    return (key >> 42) - OFFSET, ((key >> 21) & 0x1FFFFF) - OFFSET, (key & 0x1FFFFF) - OFFSET


@njit(cache=True, inline="always")
def home_slot(key, mask):
    """First slot probed for a key: the murmur3 64-bit finaliser, masked. Unsigned arithmetic:
    signed overflow is undefined for LLVM (it folded the signed version into a constant)."""
    x = np.uint64(key)
    x ^= x >> np.uint64(33)
    x *= np.uint64(0xFF51AFD7ED558CCD)
    x ^= x >> np.uint64(33)
    x *= np.uint64(0xC4CEB9FE1A85EC53)
    x ^= x >> np.uint64(33)
    return np.int64(x & np.uint64(mask))


def new_workspace(n_corners: int, n_verts: int, n_tris: int):
    """Allocate a workspace for about this many corners, vertices and triangles."""
    pages = max(8, n_corners // 16)
    cap = 16
    while cap < 2 * pages:
        cap *= 2
    counters = np.zeros(7, np.int64)
    counters[MASK] = cap - 1
    return (np.full(cap, EMPTY, np.int64), np.empty(cap, np.int32), np.empty(pages * PAGE, np.float32),
            np.empty(pages * PAGE, np.uint8), np.empty(pages * PAGE * 3, np.int32),
            np.empty((max(n_verts, 64), 3), np.float32), np.empty((max(n_verts, 64), 3), np.float32),
            np.empty((max(n_tris, 64), 3), np.uint32), np.empty(max(256, n_corners // 8), np.int64), counters)


@njit(cache=True)
def _rehash_blocks(bkeys, bpages):
    """The block table at twice the capacity (all entries reinserted; pages keep their place)."""
    cap = 2 * bkeys.shape[0]
    mask = cap - 1
    nk = np.full(cap, EMPTY, np.int64)
    npg = np.empty(cap, np.int32)
    for s in range(bkeys.shape[0]):
        key = bkeys[s]
        if key != EMPTY:
            t = home_slot(key, mask)
            while nk[t] != EMPTY:
                t = (t + 1) & mask
            nk[t] = key
            npg[t] = bpages[s]
    return nk, npg


@njit(cache=True)
def _grow_pages(vals, flags, edges, used):
    """Page arrays with twice the pages, the first `used` pages copied."""
    n = vals.shape[0] // PAGE * 2
    v = np.empty(n * PAGE, np.float32)
    f = np.empty(n * PAGE, np.uint8)
    e = np.empty(n * PAGE * 3, np.int32)
    v[:used * PAGE] = vals[:used * PAGE]
    f[:used * PAGE] = flags[:used * PAGE]
    e[:used * PAGE * 3] = edges[:used * PAGE * 3]
    return v, f, e


@njit(cache=True)
def _grow_rows(a, used, need):
    """a (n, 3) copied into a larger array (at least doubled) keeping its first `used` rows."""
    b = np.empty((max(2 * a.shape[0], used + need), 3), a.dtype)
    b[:used] = a[:used]
    return b


@njit(cache=True)
def _grow_stack(a, used, need):
    b = np.empty(max(2 * a.shape[0], used + need), a.dtype)
    b[:used] = a[:used]
    return b


@njit(cache=True)
def corner_index(ws, i, j, k):
    """Flat index of corner (i, j, k) in the page arrays, its page created when absent; returns
    (ws, index). Not for the hot path (flood has this inline)."""
    bkeys, bpages, vals, flags, edges, verts, norms, tris, stack, cnt = ws
    if (cnt[N_BLOCKS] + 1) * 2 > bkeys.shape[0]:
        bkeys, bpages = _rehash_blocks(bkeys, bpages)
        cnt[MASK] = bkeys.shape[0] - 1
    if (cnt[N_PAGES] + 1) * PAGE > vals.shape[0]:
        vals, flags, edges = _grow_pages(vals, flags, edges, cnt[N_PAGES])
    mask = cnt[MASK]
    bkey = pack(i >> 2, j >> 2, k >> 2)
    s = home_slot(bkey, mask)
    while bkeys[s] != EMPTY and bkeys[s] != bkey:
        s = (s + 1) & mask
    if bkeys[s] == EMPTY:
        p = cnt[N_PAGES]
        bkeys[s] = bkey
        bpages[s] = p
        cnt[N_PAGES] = p + 1
        cnt[N_BLOCKS] += 1
        flags[p * PAGE:(p + 1) * PAGE] = 0
        edges[p * PAGE * 3:(p + 1) * PAGE * 3] = -1
    p = bpages[s]
    idx = p * PAGE + ((i & 3) | ((j & 3) << 2) | ((k & 3) << 4))
    return (bkeys, bpages, vals, flags, edges, verts, norms, tris, stack, cnt), idx


@njit(cache=True)
def push(ws, i, j, k):
    """Queue cell (i, j, k) unless visited; returns ws (not for the hot path)."""
    ws, idx = corner_index(ws, i, j, k)
    flags = ws[WS_FLAGS]
    stack = ws[WS_STACK]
    cnt = ws[WS_COUNTERS]
    if (flags[idx] & 2) == 0:
        flags[idx] |= 2
        if cnt[TOP] + 1 > stack.shape[0]:
            stack = _grow_stack(stack, cnt[TOP], 1)
            ws = ws[:WS_STACK] + (stack, cnt)
        stack[cnt[TOP]] = pack(i, j, k)
        cnt[TOP] += 1
    return ws


@njit(cache=True)
def value_at(fa, x, y, z):
    """Field at world point (x, y, z) (through the transform); not for the hot path."""
    if fa[FA_TKIND] != KIND_IDENTITY:
        r = apply(fa[FA_TKIND], fa[FA_TPARAMS], x, y, z)
        x, y, z = r[0], r[1], r[2]
    return field_at(fa[FA_KIND], fa[FA_PACKED], fa[FA_META], fa[FA_DIMS], fa[FA_STARTS], fa[FA_ITEMS], x, y, z)


@njit(cache=True, inline="always")
def bracketed_step(df, slope, lo_s, hi_s, inside_below):
    """One safeguarded Newton step on an edge (df = f - T0 at the current point, slope its
    derivative along the edge): the current point replaces the bracket end on its side (the
    bracket [lo_s, hi_s], offsets in m from the current point, always holds a crossing of the
    edge's own sense: inside at the lower end when inside_below), and a step that would leave
    the bracket (or has no slope) bisects it. Plain clamping to the edge could settle on a
    crossing of the opposite sense, or between crossings, where the field along the edge rises
    and falls within one cube. Returns (lo_s, hi_s, step)."""
    if (df > 0.0) == inside_below:
        lo_s = 0.0
    else:
        hi_s = 0.0
    step = 0.5 * (lo_s + hi_s)
    if slope != 0.0:
        newton = -df / slope
        if lo_s <= newton <= hi_s:
            step = newton
    return lo_s, hi_s, step


@njit(cache=True, inline="always")
def field_grad_world(kind, packed, meta, dims, starts, items, tkind, tparams, x, y, z):
    """Field and its gradient (1/m) at the mesh-space point (x, y, z): the field at T(p) through
    the culling index, its gradient through T's Jacobian (sim.surface.transform)."""
    if tkind == KIND_IDENTITY:
        return field_grad_at(kind, packed, meta, dims, starts, items, x, y, z)
    X, Y, Z, j00, j01, j02, j10, j11, j12, j20, j21, j22 = apply(tkind, tparams, x, y, z)
    f, gx, gy, gz = field_grad_at(kind, packed, meta, dims, starts, items, X, Y, Z)
    return (f, j00 * gx + j10 * gy + j20 * gz, j01 * gx + j11 * gy + j21 * gz,
            j02 * gx + j12 * gy + j22 * gz)


@njit(cache=True, inline="always")
def lands_on_surface(df, slope, step, g2, h):
    """Whether a step of `step` m from a point where f - T0 = df, the derivative along the step's
    direction is slope (1/m) and |grad f|^2 = g2 (1/m^2) lands within about h / 20 of the
    surface to first order: Newton's own step does (the refinement then stops without evaluating
    the field there); a step cut short by its range does not."""
    r = df + slope * step
    return r * r <= 0.0025 * g2 * h * h


@njit(cache=True, inline="always")
def settle_on_surface(kind, packed, meta, dims, starts, items, T0, tkind, tparams, h, px, py, pz,
                      f, gx, gy, gz, landed, on_edge):
    """The end of a vertex's Newton steps at (px, py, pz) (m), f and its gradient from the
    last evaluation (before the last step): reached when the last step landed on the surface
    (lands_on_surface) or its start was within about h / 20 of it; a centre (not on_edge) that
    is not goes there along the gradient (project_to_surface). Returns (x, y, z, f, gx, gy, gz,
    reached, evaluations)."""
    reached = landed or abs(f - T0) <= 0.05 * math.sqrt(gx * gx + gy * gy + gz * gz) * h
    evals = 0
    if not on_edge and not reached:
        px, py, pz, f, gx, gy, gz, evals = project_to_surface(
            kind, packed, meta, dims, starts, items, T0, tkind, tparams, h, px, py, pz)
        reached = abs(f - T0) <= 0.05 * math.sqrt(gx * gx + gy * gy + gz * gz) * h
    return px, py, pz, f, gx, gy, gz, reached, evals


@njit(cache=True)
def project_to_surface(kind, packed, meta, dims, starts, items, T0, tkind, tparams, h, px, py, pz):
    """A centre vertex whose Newton steps along its loop's mean normal (kept within h) did not
    reach the surface, as in a strongly bent loop at a coarse h (hypothesis found a Blinn case
    left 0.07 off in field value): steps along the gradient, p -= (f - T0) grad f / |grad f|^2,
    each at most h long, until p is within about h / 20 of the surface (as `converged` in the
    floods), at most 8. Returns (x, y, z, f, gx, gy, gz, evaluations)."""
    f, gx, gy, gz = field_grad_world(kind, packed, meta, dims, starts, items, tkind, tparams,
                                     px, py, pz)
    evals = 1
    for _it in range(8):
        g2 = gx * gx + gy * gy + gz * gz
        if g2 == 0.0 or abs(f - T0) <= 0.05 * math.sqrt(g2) * h:
            break
        s = -(f - T0) / g2
        length = abs(s) * math.sqrt(g2)
        if length > h:
            s *= h / length
        px += s * gx
        py += s * gy
        pz += s * gz
        f, gx, gy, gz = field_grad_world(kind, packed, meta, dims, starts, items, tkind, tparams,
                                         px, py, pz)
        evals += 1
    return px, py, pz, f, gx, gy, gz, evals


@njit(cache=True, inline="always")
def newton_step(df, slope, lo_s, hi_s, on_edge, inside_below):
    """One refinement step from the current point (df = f - T0 there, slope its derivative
    along the direction, [lo_s, hi_s] the allowed offsets in m): on an edge bracketed_step;
    else Newton's step, going halfway to the bound it would cross. Returns (lo_s, hi_s, step,
    stop), stop when there is no slope to follow off an edge."""
    if on_edge:
        lo_s, hi_s, step = bracketed_step(df, slope, lo_s, hi_s, inside_below)
        return lo_s, hi_s, step, False
    if slope == 0.0:
        return lo_s, hi_s, 0.0, True
    step = -df / slope
    if step < lo_s:
        step = 0.5 * lo_s
    elif step > hi_s:
        step = 0.5 * hi_s
    return lo_s, hi_s, step, False


@njit(cache=True)
def flood(ws, fa, loop_t, edge_t, face_m):
    """Process queued cells until the queue is empty: triangulate each cell and queue the
    neighbours across faces the surface crosses. Returns the (possibly grown) workspace.

    Vertices: linear interpolation on the edge, then Newton steps on the analytic field along
    the edge (kept on it) until a step is below NEWTON_TOL * h (usually one evaluation); normal
    = -grad f / |grad f| (outward). A loop of 4 or more crossings whose estimated sag exceeds
    sag_tol * h gets a centre vertex (Newton along the mean normal, within h); otherwise it is
    fanned from its first vertex (the diagonals do not change the area or volume measurably)."""
    bkeys, bpages, vals, flags, edges, verts, norms, tris, stack, cnt = ws
    while True:
        _flood_batch(bkeys, bpages, vals, flags, edges, verts, norms, tris, stack, cnt, fa, loop_t, edge_t, face_m)
        if cnt[TOP] == 0:
            break
        # the batch stopped for room: grow what is short and go on
        if (cnt[N_BLOCKS] + 11) * 2 > bkeys.shape[0]:
            bkeys, bpages = _rehash_blocks(bkeys, bpages)
            cnt[MASK] = bkeys.shape[0] - 1
        if (cnt[N_PAGES] + 11) * PAGE > vals.shape[0]:
            vals, flags, edges = _grow_pages(vals, flags, edges, cnt[N_PAGES])
        if cnt[N_VERTS] + 16 > verts.shape[0]:
            verts = _grow_rows(verts, cnt[N_VERTS], 16)
            norms = _grow_rows(norms, cnt[N_VERTS], 16)
        if cnt[N_TRIS] + 12 > tris.shape[0]:
            tris = _grow_rows(tris, cnt[N_TRIS], 12)
        if cnt[TOP] + 6 > stack.shape[0]:
            stack = _grow_stack(stack, cnt[TOP], 6)
    return (bkeys, bpages, vals, flags, edges, verts, norms, tris, stack, cnt)


@njit(cache=True, inline="always")
def loop_sag(verts, norms, lv, base, n):
    """How much the loop of the n vertices lv[base:base + n] bends: the largest, over pairs of
    opposite vertices a, b, of |v_a - v_b|^2 |n_a - n_b|^2 (m^2). The floods give a loop a centre
    vertex when this exceeds (8 sag_tol h)^2, the sag tolerance's bound."""
    worst = 0.0
    half = n // 2
    for a in range(n - half):
        va = lv[base + a]
        vb = lv[base + a + half]
        ex = verts[va, 0] - verts[vb, 0]
        ey = verts[va, 1] - verts[vb, 1]
        ez = verts[va, 2] - verts[vb, 2]
        mx = norms[va, 0] - norms[vb, 0]
        my = norms[va, 1] - norms[vb, 1]
        mz = norms[va, 2] - norms[vb, 2]
        worst = max(worst, (ex * ex + ey * ey + ez * ez) * (mx * mx + my * my + mz * mz))
    return worst


@njit(cache=True, inline="always")
def loop_sums(verts, norms, lv, base, n):
    """The sums of the positions and of the normals of the loop's vertices lv[base:base + n]
    (a centre vertex starts at their mean, along their mean normal): (cx, cy, cz, mx, my, mz)."""
    cx = cy = cz = mx = my = mz = 0.0
    for m in range(n):
        va = lv[base + m]
        cx += verts[va, 0]
        cy += verts[va, 1]
        cz += verts[va, 2]
        mx += norms[va, 0]
        my += norms[va, 1]
        mz += norms[va, 2]
    return cx, cy, cz, mx, my, mz


@njit(cache=True, inline="always")
def fan_around(tris, nt, c, lv, base, n):
    """The loop lv[base:base + n] as n triangles around its centre vertex c from row nt on;
    returns the next row."""
    for m in range(n):
        tris[nt, 0] = c
        tris[nt, 1] = lv[base + m]
        tris[nt, 2] = lv[base + (m + 1 if m + 1 < n else 0)]
        nt += 1
    return nt


@njit(cache=True, inline="always")
def fan_from_first(tris, nt, lv, base, n):
    """The loop lv[base:base + n] as n - 2 triangles fanned from its first vertex from row nt on
    (the diagonals change neither area nor volume measurably); returns the next row."""
    v0 = lv[base]
    for m in range(1, n - 1):
        tris[nt, 0] = v0
        tris[nt, 1] = lv[base + m]
        tris[nt, 2] = lv[base + m + 1]
        nt += 1
    return nt


@njit(cache=True, inline="always")
def _page_of(bkeys, bpages, flags, edges, cache_key, cache_page, mask, npages, bi, bj, bk):
    """The page of corner block (bi, bj, bk), through the 8-entry cache (one slot per block
    parity), else the block table, where a missing block gets the next page (flags and edge
    vertices cleared). Returns (page, pages)."""
    slot8 = (bi & 1) | ((bj & 1) << 1) | ((bk & 1) << 2)
    bkey = pack(bi, bj, bk)
    if cache_key[slot8] == bkey:
        return cache_page[slot8], npages
    s = home_slot(bkey, mask)
    while bkeys[s] != EMPTY and bkeys[s] != bkey:
        s = (s + 1) & mask
    if bkeys[s] == EMPTY:
        bkeys[s] = bkey
        bpages[s] = npages
        flags[npages * PAGE:(npages + 1) * PAGE] = 0
        edges[npages * PAGE * 3:(npages + 1) * PAGE * 3] = -1
        npages += 1
    p = bpages[s]
    cache_key[slot8] = bkey
    cache_page[slot8] = p
    return p, npages


@njit(cache=True, inline="always")
def _cell_corners(bkeys, bpages, flags, edges, cache_key, cache_page, mask, npages, idx, i, j, k):
    """The page-array indices of the 8 corners of cell (i, j, k) into idx (corner c = (x, y, z)
    bits), pages made as needed; most cells lie inside one block, whose page holds all 8.
    Returns the pages."""
    single = (i & 3) != 3 and (j & 3) != 3 and (k & 3) != 3
    for c in range(1 if single else 8):
        ci = i + (c & 1)
        cj = j + ((c >> 1) & 1)
        ck = k + (c >> 2)
        p, npages = _page_of(bkeys, bpages, flags, edges, cache_key, cache_page, mask, npages,
                             ci >> 2, cj >> 2, ck >> 2)
        idx[c] = p * PAGE + ((ci & 3) | ((cj & 3) << 2) | ((ck & 3) << 4))
    if single:
        base = idx[0]
        for c in range(1, 8):
            idx[c] = base + (c & 1) + ((c & 2) << 1) + ((c & 4) << 2)
    return npages


@njit(cache=True, inline="always")
def _corner_value(fa, x, y, z):
    """The field at the mesh-space point (x, y, z) (through the transform), summed over the balls
    of its culling cell in ball order."""
    kind, packed, meta, dims, starts, items, T0, tkind, tparams = fa[:9]
    if tkind != KIND_IDENTITY:
        r = apply(tkind, tparams, x, y, z)
        x, y, z = r[0], r[1], r[2]
    return field_at(kind, packed, meta, dims, starts, items, x, y, z)


@njit(cache=True, inline="always")
def _cell_values(fa, vals, flags, idx, sv, i, j, k):
    """The field at the cell's 8 corners into sv (each corner computed once, kept in its page)
    and the cell's case (bit c: corner c inside). Returns (case, evaluations)."""
    ox, oy, oz, h = fa[FA_OX], fa[FA_OY], fa[FA_OZ], fa[FA_H]
    cube = 0
    evals = 0
    for c in range(8):
        q = idx[c]
        if (flags[q] & 1) == 0:
            vals[q] = _corner_value(fa, ox + (i + (c & 1)) * h, oy + (j + ((c >> 1) & 1)) * h,
                                    oz + (k + (c >> 2)) * h)
            flags[q] |= 1
            evals += 1
        v = np.float64(vals[q])
        sv[c] = v
        cube |= np.int64(v > fa[FA_T0]) << c
    return cube, evals


@njit(cache=True, inline="always")
def _loop_vertices(fa, loop_t, edge_t, edges, verts, idx, sv, cube, i, j, k, loop_len, loop_v,
                   loop_c, pend, pdir, plim, pout, nv):
    """The cell's loops (loop_len, loop_v[12 lp + m]; loop_c -1: no centre yet): each crossing's
    vertex looked up in its corner's page, or started at the linear interpolation along its
    edge and listed for refinement (pend, direction pdir, step range plim, pout +1: from inside
    out). Returns (vertices, pending, loops)."""
    ox, oy, oz, h, T0 = fa[FA_OX], fa[FA_OY], fa[FA_OZ], fa[FA_H], fa[FA_T0]
    npend = 0
    nloops = loop_t[cube, 0]
    pos = 1
    for lp in range(nloops):
        n = loop_t[cube, pos]
        loop_len[lp] = n
        loop_c[lp] = -1
        for m in range(n):
            e = loop_t[cube, pos + 1 + m]
            lc = edge_t[e, 0]
            ax = edge_t[e, 1]
            q = idx[lc]
            vid = edges[3 * q + ax]
            if vid < 0:
                v0 = sv[lc]
                v1 = sv[lc | (1 << ax)]
                tt = min(1.0, max(0.0, (T0 - v0) / (v1 - v0)))
                verts[nv, 0] = ox + (i + (lc & 1)) * h
                verts[nv, 1] = oy + (j + ((lc >> 1) & 1)) * h
                verts[nv, 2] = oz + (k + (lc >> 2)) * h
                verts[nv, ax] += tt * h
                pend[npend] = nv
                pdir[npend, 0] = 0.0
                pdir[npend, 1] = 0.0
                pdir[npend, 2] = 0.0
                pdir[npend, ax] = 1.0
                plim[npend, 0] = -tt * h
                plim[npend, 1] = (1.0 - tt) * h
                pout[npend] = 1.0 if v0 > T0 else -1.0
                npend += 1
                vid = nv
                nv += 1
                edges[3 * q + ax] = vid
            loop_v[12 * lp + m] = vid
        pos += n + 1
    return nv, npend, nloops


@njit(cache=True, inline="always")
def _loop_centres(fa, verts, norms, nloops, loop_len, loop_v, loop_c, pend, pdir, plim, pout, nv,
                  sag_limit):
    """A centre vertex for each loop of 4 or more that bends more than the sag tolerance allows
    (loop_sag; it needs the loop's final edge vertices): at the loop's mean, listed for
    refinement along the mean normal within h. Returns (vertices, pending)."""
    h = fa[FA_H]
    npend = 0
    for lp in range(nloops):
        n = loop_len[lp]
        if n <= 3 or fa[FA_SAG] >= 1e30:
            continue
        if loop_sag(verts, norms, loop_v, 12 * lp, n) <= sag_limit:
            continue
        cx, cy, cz, nx, ny, nz = loop_sums(verts, norms, loop_v, 12 * lp, n)
        nl = math.sqrt(nx * nx + ny * ny + nz * nz)
        if nl == 0.0:
            continue
        verts[nv, 0] = cx / n
        verts[nv, 1] = cy / n
        verts[nv, 2] = cz / n
        pend[npend] = nv
        pdir[npend, 0] = nx / nl
        pdir[npend, 1] = ny / nl
        pdir[npend, 2] = nz / nl
        plim[npend, 0] = -h
        plim[npend, 1] = h
        pout[npend] = 1.0
        npend += 1
        loop_c[lp] = nv
        nv += 1
    return nv, npend


@njit(cache=True, inline="always")
def _field_grad_culled(fa, x, y, z):
    """Field and gradient (1/m) at the mesh-space point (x, y, z): at T(p), summed over its
    culling cell's balls, the gradient through T's Jacobian."""
    kind, packed, meta, dims, starts, items, T0, tkind, tparams = fa[:9]
    return field_grad_world(kind, packed, meta, dims, starts, items, tkind, tparams, x, y, z)


@njit(cache=True, inline="always")
def _refine_pending(fa, verts, norms, pend, pdir, plim, pout, npend):
    """Newton steps along each pending vertex's direction (until a step is under NEWTON_TOL * h,
    CENTRE_TOL * h for a centre, at most 4 evaluations; settle_on_surface), then its normal:
    -grad f / |grad f| (outward) wherever Newton converged (within about h / 20 of the surface).
    Where it could not (the field jumps, as Nishimura's does at R/3) the gradient says nothing
    about the crossing: the normal is oriented towards the outside end of the edge instead.
    Returns the field evaluations."""
    kind, packed, meta, dims, starts, items, T0, tkind, tparams = fa[:9]
    h = fa[FA_H]
    evals = 0
    for w in range(npend):
        vid = pend[w]
        px = np.float64(verts[vid, 0])
        py = np.float64(verts[vid, 1])
        pz = np.float64(verts[vid, 2])
        lo_s = plim[w, 0]
        hi_s = plim[w, 1]
        on_edge = hi_s - lo_s < 1.5 * h  # an edge spans h, a centre's range 2h
        landed = False
        f = gx = gy = gz = 0.0
        for _it in range(4):
            f, gx, gy, gz = _field_grad_culled(fa, px, py, pz)
            evals += 1
            slope = gx * pdir[w, 0] + gy * pdir[w, 1] + gz * pdir[w, 2]
            lo_s, hi_s, step, stop = newton_step(f - T0, slope, lo_s, hi_s, on_edge, pout[w] > 0.0)
            if stop:
                break
            px += step * pdir[w, 0]
            py += step * pdir[w, 1]
            pz += step * pdir[w, 2]
            lo_s -= step
            hi_s -= step
            if abs(step) < (NEWTON_TOL if on_edge else CENTRE_TOL) * h:
                landed = lands_on_surface(f - T0, slope, step, gx * gx + gy * gy + gz * gz, h)
                break
        px, py, pz, f, gx, gy, gz, reached, ne_ = settle_on_surface(
            kind, packed, meta, dims, starts, items, T0, tkind, tparams, h, px, py, pz,
            f, gx, gy, gz, landed, on_edge)
        evals += ne_
        verts[vid, 0] = px
        verts[vid, 1] = py
        verts[vid, 2] = pz
        gl = math.sqrt(gx * gx + gy * gy + gz * gz)
        along = gx * pdir[w, 0] + gy * pdir[w, 1] + gz * pdir[w, 2]
        if gl > 0.0 and (reached or -along * pout[w] >= 0.0):
            norms[vid, 0] = -gx / gl
            norms[vid, 1] = -gy / gl
            norms[vid, 2] = -gz / gl
        elif gl > 0.0:
            norms[vid, 0] = gx / gl
            norms[vid, 1] = gy / gl
            norms[vid, 2] = gz / gl
        else:
            norms[vid, 0] = pout[w] * pdir[w, 0]
            norms[vid, 1] = pout[w] * pdir[w, 1]
            norms[vid, 2] = pout[w] * pdir[w, 2]
    return evals


@njit(cache=True, inline="always")
def _queue_neighbours(bkeys, bpages, flags, edges, cache_key, cache_page, mask, npages, stack,
                      top, face_m, idx, cube, i, j, k):
    """Queue the neighbours across the cell's faces with both signs, unless visited (the flag
    at the neighbour's lowest corner: one of this cell's corners for +x, +y, +z; looked up for
    -x, -y, -z). Returns (queue top, pages)."""
    for fc in range(6):
        fm = face_m[fc]
        bits = cube & fm
        if bits == 0 or bits == fm:
            continue
        d = 1 if (fc & 1) else -1
        ax = fc >> 1
        ni = i + d if ax == 0 else i
        nj = j + d if ax == 1 else j
        nk = k + d if ax == 2 else k
        if fc & 1:
            q = idx[1 << ax]
        else:
            p, npages = _page_of(bkeys, bpages, flags, edges, cache_key, cache_page, mask, npages,
                                 ni >> 2, nj >> 2, nk >> 2)
            q = p * PAGE + ((ni & 3) | ((nj & 3) << 2) | ((nk & 3) << 4))
        if (flags[q] & 2) != 0:
            continue
        if abs(ni) <= COORD_LIMIT and abs(nj) <= COORD_LIMIT and abs(nk) <= COORD_LIMIT:
            flags[q] |= 2
            stack[top] = pack(ni, nj, nk)
            top += 1
    return top, npages


@njit(cache=True, error_model="numpy")
def _flood_batch(bkeys, bpages, vals, flags, edges, verts, norms, tris, stack, cnt, fa, loop_t, edge_t, face_m):
    """The flood proper, until the queue is empty or some buffer could overflow (then the caller
    grows it). Arrays are never reassigned here: numba would otherwise adjust their reference
    counts on every iteration."""
    mask = cnt[MASK]
    npages = cnt[N_PAGES]
    nv = cnt[N_VERTS]
    nt = cnt[N_TRIS]
    top = cnt[TOP]
    evals = cnt[EVALS]
    idx = np.empty(8, np.int64)
    sv = np.empty(8)
    cache_key = np.full(8, EMPTY, np.int64)
    cache_page = np.zeros(8, np.int64)
    loop_len = np.empty(4, np.int64)
    loop_v = np.empty(4 * 12, np.int64)  # loop lp's vertices from 12 lp on
    loop_c = np.empty(4, np.int64)
    pend = np.empty(16, np.int64)        # vertex ids waiting for their Newton step
    pdir = np.empty((16, 3))             # step direction (unit)
    plim = np.empty((16, 2))             # allowed step range along it (m)
    pout = np.empty(16)                  # +1 / -1: pdir points from inside to outside / back
    sag_limit = (8.0 * fa[FA_SAG] * fa[FA_H]) ** 2
    while top > 0:
        # each new page is a new block: the blocks are counted as pages (cnt[N_BLOCKS])
        nblocks = cnt[N_BLOCKS] + npages - cnt[N_PAGES]
        if ((nblocks + 11) * 2 > bkeys.shape[0] or (npages + 11) * PAGE > vals.shape[0]
                or nv + 16 > verts.shape[0] or nt + 12 > tris.shape[0] or top + 6 > stack.shape[0]):
            break
        top -= 1
        i, j, k = unpack(stack[top])
        npages = _cell_corners(bkeys, bpages, flags, edges, cache_key, cache_page, mask, npages,
                               idx, i, j, k)
        cube, ev_ = _cell_values(fa, vals, flags, idx, sv, i, j, k)
        evals += ev_
        if cube == 0 or cube == 255:
            continue
        nv, npend, nloops = _loop_vertices(fa, loop_t, edge_t, edges, verts, idx, sv, cube, i, j,
                                           k, loop_len, loop_v, loop_c, pend, pdir, plim, pout, nv)
        evals += _refine_pending(fa, verts, norms, pend, pdir, plim, pout, npend)
        nv, npend = _loop_centres(fa, verts, norms, nloops, loop_len, loop_v, loop_c, pend, pdir,
                                  plim, pout, nv, sag_limit)
        evals += _refine_pending(fa, verts, norms, pend, pdir, plim, pout, npend)
        # triangles: a fan around the centre vertex, or from the loop's first vertex
        for lp in range(nloops):
            if loop_c[lp] >= 0:
                nt = fan_around(tris, nt, loop_c[lp], loop_v, 12 * lp, loop_len[lp])
            else:
                nt = fan_from_first(tris, nt, loop_v, 12 * lp, loop_len[lp])
        top, npages = _queue_neighbours(bkeys, bpages, flags, edges, cache_key, cache_page, mask,
                                        npages, stack, top, face_m, idx, cube, i, j, k)
    cnt[MASK] = mask
    cnt[N_BLOCKS] += npages - cnt[N_PAGES]
    cnt[N_PAGES] = npages
    cnt[N_VERTS] = nv
    cnt[N_TRIS] = nt
    cnt[TOP] = top
    cnt[EVALS] = evals


def workspace_bytes(ws) -> int:
    """Bytes of the workspace's arrays except the used parts of the mesh buffers."""
    total = sum(a.nbytes for a in ws)
    cnt = ws[WS_COUNTERS]
    return total - int(cnt[N_VERTS]) * 24 - int(cnt[N_TRIS]) * 12
