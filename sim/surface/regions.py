"""The brick flood of sim.surface.bricks run by regions: one thread, or two (method "marching").

Two threads (extract_bricks(threads=2), the default for big surfaces on two cores): space is
cut across x, y or z at the brick plane that best halves the estimated surface (split_plane);
each thread floods its half from the seeds there (the kernels release the GIL) into its own
rows of one set of mesh buffers, split as the estimate is. A neighbour across the
plane is handed over instead of queued, and handed-over bricks the other half has not met are
flooded in further rounds, so a surface reaching a half only through the plane is found too.
Both halves compute the vertices on the plane from the same corner values and balls, bit for
bit; join_regions gives region 1's copies region 0's ids, so the mesh is closed across the
plane, and moves region 1's part down to follow region 0's in the same buffers (no second
mesh is held).
"""
from __future__ import annotations

import math
import os

import numpy as np
from numba import njit

from sim.fields.density import S_MAX, density
from sim.mesh import Mesh
from sim.surface import tables
from sim.surface.args import (
    COORD_LIMIT,
    FA_H,
    FA_KIND,
    FA_PACKED,
    FA_T0,
    FA_TKIND,
    FA_TPARAMS,
    SAG_TOLERANCE,
    ExtractStats,
    field_args,
)
from sim.surface.bricks import (
    BR_TRI0,
    BR_VERT0,
    BRICK,
    CHUNK,
    N_BRICKS,
    N_CORNERS,
    N_EVALS,
    N_TRIS,
    N_VERTS,
    WORK_BYTES,
    _brick_batch,
    _grow1,
    _grow_kept,
    _probe,
    _refine_centres,
    _rehash,
    seed_keys,
)
from sim.surface.cells import EMPTY, home_slot, unpack
from sim.surface.threads import both
from sim.surface.transform import KIND_IDENTITY, inverse_point

# surfaces of at least this many estimated cells (surface_cells) are extracted by two threads
# (when asked for None and the machine has two cores): below it the hand-over and the join cost
# more than the second thread saves (docs/benchmarks.md has the interleaved timings)
PARALLEL_MIN_CELLS = 5000

FAR = 1 << 40  # region bound meaning "no bound"
# A region's state (new_region) is a tuple of arrays (numba keeps no objects between calls), its
# slots: the brick table (keys, axes unused, record of each key), brick keys and records, face
# records, the edge-line table (keys, axes, vertex ids), the mesh buffers, the centre list, the
# hand-off list, the seam list, and `cnt`
(ST_BKEYS, ST_BAX, ST_BVAL, ST_BRKEY, ST_BREC, ST_FREC, ST_EKEYS, ST_EAX, ST_EVAL, ST_VERTS,
 ST_NORMS, ST_TRIS, ST_CENTRES, ST_HANDOFF, ST_SEAM, ST_CNT) = range(16)
# the slots of `cnt`: the first queued record (records HEAD .. are queued), records, face
# records (rows used), edge-line edges, the next vertex and triangle rows, centres, hand-offs,
# seam entries, the first free face record, the region's first vertex and triangle rows; then
# from STATE on the six counters of sim.surface.bricks (N_BRICKS ..)
(HEAD, N_RECORDS, N_FACE_RECORDS, N_EDGE_LINES, NEXT_VERT, NEXT_TRI, N_CENTRES, N_HANDOFF, N_SEAM,
 FREE_FACE, V_START, T_START) = range(12)
STATE = 12
# the two-thread plan of brick_extract_kernel (in place of its counters): the split brick plane,
# the vertex and triangle rows where region 1's part of the shared buffers begins, the axis
PLAN_SPLIT, PLAN_V_SPLIT, PLAN_T_SPLIT, PLAN_AXIS = range(4)
# points per ball's iso-sphere in the surface-area estimate (Fibonacci lattice)
AREA_SAMPLES = 32


@njit(cache=True)
def _iso_radii(fa):
    """Radius (m) of each ball's own iso-surface, where q f(s) = T0 (bisection on s; 0 for a
    ball too weak to reach T0 alone)."""
    kind, packed, T0 = fa[FA_KIND], fa[FA_PACKED], fa[FA_T0]
    out = np.zeros(packed.shape[0])
    last_q, last_s = -1.0, 0.0  # s depends only on q (balls mostly share one): solved once each
    for b in range(packed.shape[0]):
        qb = packed[b, 4]
        if qb != last_q:
            last_q, last_s = qb, 0.0
            if qb * density(kind, 0.0) > T0:
                s_lo, s_hi = 0.0, S_MAX[kind]
                for _ in range(40):
                    mid = 0.5 * (s_lo + s_hi)
                    if qb * density(kind, mid) > T0:
                        s_lo = mid
                    else:
                        s_hi = mid
                last_s = s_lo
        out[b] = math.sqrt(last_s / packed[b, 3])
    return out


@njit(cache=True, nogil=True)
def _surface_samples(fa, xs, ws):
    """Area of the union of each ball's own iso-sphere (m^2), from AREA_SAMPLES lattice points
    per sphere tested against the spheres that overlap it (all pairs tested first: small next
    to the extraction of that many balls). When xs (3, n) and ws have room
    (AREA_SAMPLES per ball), the coordinates (m, in mesh space: through the transform's
    inverse) and area (m^2) of each exposed point go there. Returns (area,
    points written)."""
    packed = fa[FA_PACKED]
    n = packed.shape[0]
    keep = xs.shape[1] >= AREA_SAMPLES * n
    r = _iso_radii(fa)
    golden = math.pi * (3.0 - math.sqrt(5.0))
    unit = np.empty((AREA_SAMPLES, 3))
    for k in range(AREA_SAMPLES):
        z = 1.0 - (2 * k + 1) / AREA_SAMPLES
        rho = math.sqrt(1.0 - z * z)
        unit[k, 0] = rho * math.cos(golden * k)
        unit[k, 1] = rho * math.sin(golden * k)
        unit[k, 2] = z
    near = np.empty(n, np.int64)
    area = 0.0
    m_out = 0
    for b in range(n):
        if r[b] == 0.0:
            continue
        m = 0
        for o in range(n):
            dx, dy, dz = packed[o, 0] - packed[b, 0], packed[o, 1] - packed[b, 1], packed[o, 2] - packed[b, 2]
            if o != b and r[o] > 0.0 and dx * dx + dy * dy + dz * dz < (r[b] + r[o]) ** 2:
                near[m] = o
                m += 1
        share = 4.0 * math.pi * r[b] * r[b] / AREA_SAMPLES
        exposed = AREA_SAMPLES
        if m > 0 or keep:
            for k in range(AREA_SAMPLES):
                x = packed[b, 0] + r[b] * unit[k, 0]
                y = packed[b, 1] + r[b] * unit[k, 1]
                z = packed[b, 2] + r[b] * unit[k, 2]
                covered = False
                for t in range(m):
                    o = near[t]
                    dx, dy, dz = x - packed[o, 0], y - packed[o, 1], z - packed[o, 2]
                    if dx * dx + dy * dy + dz * dz < r[o] * r[o]:
                        covered = True
                        break
                if covered:
                    exposed -= 1
                elif keep:
                    xs[0, m_out], xs[1, m_out], xs[2, m_out] = inverse_point(fa[FA_TKIND], fa[FA_TPARAMS], x, y, z)
                    ws[m_out] = share
                    m_out += 1
        area += share * exposed
    return area, m_out


@njit(cache=True, nogil=True)
def surface_cells(fa):
    """Estimated surface area of the balls in cells of h^2: the area of the union of each
    ball's own iso-sphere (_surface_samples). Only sizes the first buffers (they grow if
    short); blending changes the true area by some percent."""
    return int(_surface_samples(fa, np.empty((3, 0)), np.empty(0))[0] / (fa[FA_H] * fa[FA_H]))


@njit(cache=True, nogil=True)
def _split_from_samples(fa, xs, ws, m, area):
    """split_plane from _surface_samples' exposed points xs[:, :m], ws[:m] (total `area`): for
    each axis their areas summed per brick slab, and the brick plane whose share below is
    nearest one half; the axis whose plane comes nearest (x first on a tie)."""
    n = fa[FA_PACKED].shape[0]
    width = BRICK * fa[FA_H]
    if m == 0 or area <= 0.0:
        mid = 0.0
        for b in range(n):
            mid += inverse_point(fa[FA_TKIND], fa[FA_TPARAMS], fa[FA_PACKED][b, 0], fa[FA_PACKED][b, 1], fa[FA_PACKED][b, 2])[0] / n
        return 0, int(math.floor(mid / width + 0.5)), 0.5
    best_axis, best, best_share = 0, 0, -1.0
    for axis in range(3):
        lo = hi = int(math.floor(xs[axis, 0] / width))
        for t in range(m):
            slab = int(math.floor(xs[axis, t] / width))
            lo = min(lo, slab)
            hi = max(hi, slab)
        slabs = np.zeros(hi - lo + 1)
        for t in range(m):
            slabs[int(math.floor(xs[axis, t] / width)) - lo] += ws[t]
        # plane lo + c has the slabs before c below it
        below = 0.0
        for c in range(hi - lo + 2):
            share = below / area
            if abs(share - 0.5) < abs(best_share - 0.5):
                best_axis, best, best_share = axis, lo + c, share
            if c <= hi - lo:
                below += slabs[c]
    return best_axis, best, best_share


@njit(cache=True, nogil=True)
def split_plane(fa):
    """The axis (0, 1, 2: x, y, z) and brick plane (index along it: at split * B * h) that best
    halve the estimated surface (the exposed points of _surface_samples, by area, per brick
    slab), so that two regions get about equal shares, and the share of the estimate below it
    (0.5 when there is none). Returns (axis, split, share)."""
    n = fa[FA_PACKED].shape[0]
    xs = np.empty((3, AREA_SAMPLES * n))
    ws = np.empty(AREA_SAMPLES * n)
    area, m = _surface_samples(fa, xs, ws)
    return _split_from_samples(fa, xs, ws, m, area)


@njit(cache=True, nogil=True)
def _vertex_capacity(fa, cells):
    """First vertex capacity of a mesh of `cells` estimated surface cells: 1.6 per cell, plus
    12 (h / r)^2 per cell (at most 2, tapering to 0 from r = 8 h to 10 h) for the centre
    vertices of coarse cube sizes (r: the balls' mean iso-sphere radius), fitted to the bench
    workloads: growing mid-flood costs a copy of the buffers, spare rows are memory."""
    r = _iso_radii(fa)
    total, n = 0.0, 0
    for b in range(r.shape[0]):
        if r[b] > 0.0:
            total += r[b]
            n += 1
    coarse = 0.0
    if n > 0:
        x = total / (n * fa[FA_H])  # r / h
        coarse = min(12.0 / (x * x), 2.0) * min(1.0, max(0.0, (10.0 - x) / 2.0))
    return int((1.6 + coarse) * cells) + 64


@njit(cache=True, nogil=True)
def mesh_buffers(fa, cells):
    """Vertex, normal and triangle buffers for a mesh of `cells` estimated surface cells
    (_vertex_capacity rows; twice as many triangles, as a closed mesh has)."""
    nvc = _vertex_capacity(fa, cells)
    return (np.empty((nvc, 3), np.float32), np.empty((nvc, 3), np.float32),
            np.empty((2 * nvc, 3), np.uint32))


@njit(cache=True, nogil=True)
def new_region(fa, est_cells, verts, norms, tris, v_start, t_start, seam_rows):
    """Empty state of one region's brick flood: tables sized for a surface of est_cells cells
    (surface_cells), writing its mesh into verts, norms, tris (mesh_buffers) from rows v_start
    and t_start on (a vertex's id is its row), a seam list of seam_rows (0 for a region with no
    bound). All grow when short (a grown mesh buffer is the region's own, no longer the one it
    was given). The tuple's slots are ST_*, those of its last, `cnt`, HEAD .. T_START and the
    six counters from STATE on."""
    B = BRICK
    # sizes from the bench workloads (docs/benchmarks.md): bricks about 1.4 x est_cells / B^2,
    # face records in use at once (the flood's front) under half the bricks, edge-line edges
    # about the bricks. A brick begins only with room for 6 more records and face records (the
    # tables do not grow mid-brick): 6 more than that, so that small floods (8 bricks) need no
    # growth
    est_bricks = int(1.5 * est_cells / (B * B)) + 14
    cap = 64
    while cap < 2 * est_bricks:
        cap *= 2
    bkeys = np.full(cap, EMPTY, np.int64)
    bax = np.zeros(cap, np.int8)
    bval = np.zeros(cap, np.int32)
    brkey = np.empty(est_bricks, np.int64)
    brec = np.empty((est_bricks, 8), np.int32)
    frec = np.empty((est_bricks // 2 + 8, 2 * B * (B - 1)), np.int32)
    ecap = 256
    while ecap < 2 * est_bricks:
        ecap *= 2
    ekeys = np.full(ecap, EMPTY, np.int64)
    eax = np.zeros(ecap, np.int8)
    eval_ = np.empty(ecap, np.int32)
    centres = np.empty(verts.shape[0] // 6 + 256, np.int32)
    handoff = np.empty(64 if seam_rows > 0 else 0, np.int64)
    seam = np.empty((seam_rows, 3), np.int64)
    cnt = np.zeros(STATE + 6, np.int64)
    cnt[NEXT_VERT], cnt[NEXT_TRI], cnt[V_START], cnt[T_START] = v_start, t_start, v_start, t_start
    cnt[FREE_FACE] = -1  # no face record free yet
    return (bkeys, bax, bval, brkey, brec, frec, ekeys, eax, eval_, verts, norms, tris, centres,
            handoff, seam, cnt)


@njit(cache=True, nogil=True)
def _room_for_bricks(bkeys, bax, bval, brkey, brec, nrec, need):
    """The brick table and records grown so that `need` more bricks fit."""
    while (nrec + need) * 2 > bkeys.shape[0]:
        bkeys, bax, bval = _rehash(bkeys, bax, bval)
    if nrec + need > brkey.shape[0]:
        brkey = _grow1(brkey, nrec, need)
        brec = _grow_kept(brec, 0, nrec, need)
    return bkeys, bax, bval, brkey, brec


@njit(cache=True, nogil=True)
def flood_region(fa, loop_t, edge_t, st, seeds, sa, lo_i, hi_i):
    """Run the brick flood of the region of bricks whose index along axis sa (I, J or K for
    sa = 0, 1, 2) is in lo_i .. hi_i - 1 from the seed bricks (keys) it does not know yet,
    until its queue is empty. Returns the updated state; its handoff list holds the
    neighbour bricks beyond the region that the surface enters (this call's only)."""
    (bkeys, bax, bval, brkey, brec, frec, ekeys, eax, eval_, verts, norms, tris, centres,
     handoff, seam, cnt) = st
    head, nrec, nf, ne = cnt[HEAD], cnt[N_RECORDS], cnt[N_FACE_RECORDS], cnt[N_EDGE_LINES]
    nv, nt, ncen = cnt[NEXT_VERT], cnt[NEXT_TRI], cnt[N_CENTRES]
    fhead = cnt[FREE_FACE]
    B = BRICK
    nh = np.int64(0)
    ns = cnt[N_SEAM]
    bounded = lo_i > -COORD_LIMIT or hi_i < COORD_LIMIT  # else no handoffs nor seam entries
    bkeys, bax, bval, brkey, brec = _room_for_bricks(bkeys, bax, bval, brkey, brec, nrec,
                                                     seeds.shape[0])
    for t in range(seeds.shape[0]):
        key = seeds[t]
        if unpack(key)[sa] < lo_i or unpack(key)[sa] >= hi_i:
            continue
        s = _probe(bkeys, key)
        if bkeys[s] == EMPTY:
            bkeys[s] = key
            bval[s] = nrec
            brkey[nrec] = key
            brec[nrec, :] = -1
            nrec += 1
    N = B + 1
    vals = np.empty(N ** 3, np.float32)
    xy = np.empty((2, N * N), np.float32)
    rowbits = np.empty(N ** 2, np.int64)
    masks = np.empty((4, N ** 2), np.int64)
    ev = np.empty(3 * N ** 3, np.int32)
    d2x = np.empty(N, np.float32)
    d2y = np.empty(N, np.float32)
    d2z = np.empty(N, np.float32)
    ccx = np.empty((6, fa[FA_PACKED].shape[0]))
    pend = np.empty((2, CHUNK), np.int64)
    pp = np.empty((20, CHUNK))
    eoff = np.empty(12, np.int64)
    for e in range(12):
        c = edge_t[e, 0]
        eoff[e] = 3 * ((c & 1) + N * ((c >> 1) & 1) + N * N * (c >> 2)) + edge_t[e, 1]
    counters = np.zeros(6, np.int64)
    while head < nrec:
        head, nrec, nf, fhead, ne, nv, nt, ncen, nh, ns, need_v, need_t, need_c = _brick_batch(
            fa, loop_t, eoff, bkeys, bval, brkey, brec, nrec, head, frec, nf, fhead,
            ekeys, eax, eval_, ne, verts, norms, nv, tris, nt, centres, ncen,
            vals, xy, rowbits, masks, ev, ccx, d2x, d2y, d2z, pend, pp, counters,
            sa, lo_i, hi_i, handoff, nh, seam, ns)
        if head == nrec:
            break
        bkeys, bax, bval, brkey, brec = _room_for_bricks(bkeys, bax, bval, brkey, brec, nrec, 6)
        if nf + 6 > frec.shape[0]:
            frec = _grow_kept(frec, 0, nf, 6)
        if (ne + 12 * B) * 2 > ekeys.shape[0]:
            ekeys, eax, eval_ = _rehash(ekeys, eax, eval_)
        if nv + need_v > verts.shape[0]:
            verts = _grow_kept(verts, cnt[V_START], nv, need_v)
            norms = _grow_kept(norms, cnt[V_START], nv, need_v)
        if nt + need_t > tris.shape[0]:
            tris = _grow_kept(tris, cnt[T_START], nt, need_t)
        if ncen + need_c > centres.shape[0]:
            centres = _grow1(centres, ncen, need_c)
        if bounded and nh + 6 > handoff.shape[0]:
            handoff = _grow1(handoff, nh, 6)
        if bounded and ns + 2 * B * N > seam.shape[0]:
            seam = _grow_kept(seam, 0, ns, 2 * B * N)
    (cnt[HEAD], cnt[N_RECORDS], cnt[N_FACE_RECORDS], cnt[N_EDGE_LINES], cnt[NEXT_VERT], cnt[NEXT_TRI], cnt[N_CENTRES],
     cnt[N_HANDOFF], cnt[N_SEAM], cnt[FREE_FACE]) = (
        head, nrec, nf, ne, nv, nt, ncen, nh, ns, fhead)
    for c in range(6):
        cnt[STATE + c] += counters[c]
    # the per-brick scratch of this call (each call has its own, one at a time)
    scratch = (vals.nbytes + xy.nbytes + rowbits.nbytes + masks.nbytes + ev.nbytes + 3 * d2x.nbytes + ccx.nbytes
               + pend.nbytes + pp.nbytes + eoff.nbytes + 8 * CHUNK + 8 * 12)
    cnt[STATE + WORK_BYTES] = max(cnt[STATE + WORK_BYTES], scratch)
    return (bkeys, bax, bval, brkey, brec, frec, ekeys, eax, eval_, verts, norms, tris, centres,
            handoff, seam, cnt)


@njit(cache=True, nogil=True)
def flood_new_region(fa, reach, loop_t, edge_t, est_cells, seeds, own_seeds, verts, norms, tris,
                     v_lo, v_hi, t_lo, t_hi, sa, lo_i, hi_i):
    """A bounded region's new_region, writing its mesh into rows v_lo:v_hi of verts and norms
    and t_lo:t_hi of tris (shared buffers: the other region has the rest; ids are rows of the
    whole buffers), and its first flood_region (bricks lo_i .. hi_i - 1 along axis sa), from
    the seeds of seed_keys (own_seeds: computed here, so that the two threads seed at once) or
    else from `seeds`. One call (each call with the state tuple costs ~10 us of boxing)."""
    seed_evals = 0
    if own_seeds:
        seeds, seed_evals = seed_keys(fa, reach, sa)
    st = new_region(fa, est_cells, verts[:v_hi], norms[:v_hi], tris[:t_hi], v_lo, t_lo,
                    4 * BRICK * (BRICK + 1))
    st[ST_CNT][STATE + N_EVALS] += seed_evals  # both regions seed: both count it
    return flood_region(fa, loop_t, edge_t, st, seeds, sa, lo_i, hi_i)


@njit(cache=True, nogil=True)
def unknown_bricks(bkeys, keys, n):
    """The keys among keys[:n] that a region whose brick table is bkeys has not met (in order,
    no repeats)."""
    out = np.empty(n, np.int64)
    m = 0
    for t in range(n):
        key = keys[t]
        if bkeys[_probe(bkeys, key)] == EMPTY:
            fresh = True
            for u in range(m):
                if out[u] == key:
                    fresh = False
                    break
            if fresh:
                out[m] = key
                m += 1
    return out[:m]


@njit(cache=True, nogil=True)
def _region_counters(fa, st):
    """Refine the region's centre vertices (through a transform; without one each brick did);
    counters of the region (bricks, corners, field evaluations, vertices, triangles, work bytes:
    its tables and scratch, not its mesh buffers)."""
    cnt = st[ST_CNT]
    verts, norms, centres = st[ST_VERTS], st[ST_NORMS], st[ST_CENTRES]
    counters = np.zeros(6, np.int64)
    if fa[FA_TKIND] != KIND_IDENTITY:  # without a transform each brick refined its own
        _refine_centres(fa, verts, norms, centres, cnt[N_CENTRES], counters)
    out = cnt[STATE:STATE + 6].copy()
    out[N_EVALS] += counters[N_EVALS]
    out[N_BRICKS] = cnt[N_RECORDS]
    out[N_VERTS] = cnt[NEXT_VERT] - cnt[V_START]
    out[N_TRIS] = cnt[NEXT_TRI] - cnt[T_START]
    work = st[ST_BKEYS].nbytes + st[ST_BRKEY].nbytes + st[ST_EKEYS].nbytes + st[ST_HANDOFF].nbytes + st[ST_SEAM].nbytes
    work += st[ST_BAX].nbytes + st[ST_BVAL].nbytes + st[ST_BREC].nbytes + st[ST_FREC].nbytes + st[ST_EAX].nbytes + st[ST_EVAL].nbytes
    out[WORK_BYTES] = work + st[ST_CENTRES].nbytes + cnt[STATE + WORK_BYTES]  # tables, centres, scratch
    return out


@njit(cache=True, nogil=True)
def finish_region(fa, st):
    """_region_counters of a region alone, its work bytes with its spare mesh capacity."""
    out = _region_counters(fa, st)
    cnt = st[ST_CNT]
    out[WORK_BYTES] += (st[ST_VERTS].shape[0] - cnt[NEXT_VERT]) * 24 + (st[ST_TRIS].shape[0] - cnt[NEXT_TRI]) * 12
    return out


@njit(cache=True, nogil=True)
def region_mesh(st):
    """The mesh arrays of one region (views of its buffers)."""
    cnt = st[ST_CNT]
    return st[ST_VERTS][:cnt[NEXT_VERT]], st[ST_NORMS][:cnt[NEXT_VERT]], st[ST_TRIS][:cnt[NEXT_TRI]]


@njit(cache=True)
def _renumber(tris, t_lo, t_hi, v_split, first_move, tail_new, twin_bits, keys, vals):
    """Triangles t_lo:t_hi renumbered: an id from first_move on to tail_new[id - first_move];
    a seam twin (bit id - v_split of twin_bits set) to its value in the table keys -> vals; the
    rest kept."""
    for t in range(t_lo, t_hi):
        for c in range(3):
            v = np.int64(tris[t, c])
            if v >= first_move:
                tris[t, c] = tail_new[v - first_move]
            elif v >= v_split:
                b = v - v_split
                if (twin_bits[b >> 6] >> np.uint64(b & 63)) & np.uint64(1):
                    tris[t, c] = vals[_probe(keys, v)]


@njit(cache=True)
def _seam_twins(st0, st1, sa, split_i):
    """Region 1's vertices on the plane between the regions that region 0 made for the same
    edges (both computed them from the same corner values and balls, bit for bit): (their ids
    in region 1, in region 0, count)."""
    c0, c1 = st0[ST_CNT], st1[ST_CNT]
    seam0, seam1 = st0[ST_SEAM], st1[ST_SEAM]
    plane = split_i * BRICK
    cap = 64
    while cap < 2 * c0[N_SEAM] + 2:
        cap *= 2
    keys = np.full(cap, EMPTY, np.int64)
    axes = np.zeros(cap, np.int8)
    ids = np.empty(cap, np.int64)
    mask = cap - 1
    for t in range(c0[N_SEAM]):
        key = seam0[t, 0]
        if unpack(key)[sa] != plane:
            continue
        s = (home_slot(key, mask) + seam0[t, 1]) & mask
        while keys[s] != EMPTY:
            s = (s + 1) & mask
        keys[s] = key
        axes[s] = seam0[t, 1]
        ids[s] = seam0[t, 2]
    old = np.empty(c1[N_SEAM], np.int64)
    new = np.empty(c1[N_SEAM], np.int64)
    n = 0
    for t in range(c1[N_SEAM]):
        key = seam1[t, 0]
        if unpack(key)[sa] != plane:
            continue
        ax = seam1[t, 1]
        s = (home_slot(key, mask) + ax) & mask
        while keys[s] != EMPTY and not (keys[s] == key and axes[s] == ax):
            s = (s + 1) & mask
        if keys[s] != EMPTY:
            old[n] = seam1[t, 2]
            new[n] = ids[s]
            n += 1
    return old, new, n


@njit(cache=True)
def _join_in_place(st0, st1, sa, split_i, verts, norms, tris, v_split, t_split, old, new, nd):
    """join_regions when both regions kept the rows they were given: region 1's rows stay where
    they are but for the last ones, which move down into the holes (the rows between region
    0's last and region 1's first, and the rows of region 1's seam twins); only the triangles
    that can hold a twin or a moved vertex are renumbered: those of region 1's bricks next to
    the plane and those from the brick that made the first moved vertex on (brick records keep
    where each brick's vertices and triangles begin). Returns (vertex rows, triangle rows, bytes
    allocated)."""
    c0, c1 = st0[ST_CNT], st1[ST_CNT]
    n0, nt0, e1, et1 = c0[NEXT_VERT], c0[NEXT_TRI], c1[NEXT_VERT], c1[NEXT_TRI]
    nv = n0 + (e1 - v_split) - nd
    nt = nt0 + (et1 - t_split)
    first_move = max(nv, v_split)
    # the twins: a bit per region 1 row, their region 0 ids in a table (and in tail_new for
    # those in the tail, whose rows are dropped)
    twin_bits = np.zeros((e1 - v_split) // 64 + 1, np.uint64)
    cap = 64
    while cap < 2 * nd + 2:
        cap *= 2
    keys = np.full(cap, EMPTY, np.int64)
    vals = np.empty(cap, np.int64)
    tail_new = np.empty(e1 - first_move, np.int64)
    for d in range(nd):
        b = old[d] - v_split
        twin_bits[b >> 6] |= np.uint64(1) << np.uint64(b & 63)
        s = _probe(keys, old[d])
        keys[s] = old[d]
        vals[s] = new[d]
        if old[d] >= first_move:
            tail_new[old[d] - first_move] = new[d]
    # holes: the gap after region 0's rows, then the twins' rows below nv; movers: the rows
    # from first_move on that are not twins (as many as the holes)
    hole = n0
    gap_end = min(v_split, nv)
    twin = 0
    for p in range(first_move, e1):
        b = p - v_split
        if (twin_bits[b >> 6] >> np.uint64(b & 63)) & np.uint64(1):
            continue  # a twin: dropped
        if hole < gap_end:
            dst = hole
            hole += 1
        else:
            while old[twin] >= nv:
                twin += 1
            dst = old[twin]
            twin += 1
        for c in range(3):
            verts[dst, c] = verts[p, c]
            norms[dst, c] = norms[p, c]
        tail_new[p - first_move] = dst
    # the first triangle that can hold a moved vertex: the first of the brick that made row
    # first_move (its vertices come before its triangles, later bricks' triangles after)
    brkey, brec, nrec = st1[ST_BRKEY], st1[ST_BREC], c1[N_RECORDS]
    t_moved = et1
    if first_move < e1:
        r = nrec - 1
        while r > 0 and brec[r, BR_VERT0] > first_move:
            r -= 1
        t_moved = brec[r, BR_TRI0]
    # each triangle renumbered once: the plane's bricks' up to scan_end, then all from there
    # (the last, from t_tail on, then move into the gap after region 0's triangles)
    t_tail = max(nt, t_split)
    scan_end = min(t_moved, t_tail)
    for r in range(nrec):
        if unpack(brkey[r])[sa] != split_i:
            continue
        hi = brec[r + 1, BR_TRI0] if r + 1 < nrec else et1
        _renumber(tris, brec[r, BR_TRI0], min(hi, scan_end), v_split, first_move, tail_new, twin_bits,
                  keys, vals)
    _renumber(tris, scan_end, et1, v_split, first_move, tail_new, twin_bits, keys, vals)
    for t in range(t_tail, et1):
        for c in range(3):
            tris[nt0 + t - t_tail, c] = tris[t, c]
    return nv, nt, twin_bits.nbytes + keys.nbytes + vals.nbytes + tail_new.nbytes


@njit(cache=True, nogil=True)
def join_regions(st0, st1, sa, split_i, verts, norms, tris, v_split, t_split):
    """One mesh from region 0 (bricks below split_i along axis sa) and region 1 (the rest):
    region 1's triangles take region 0's ids for the vertices on the plane between them
    (_seam_twins), so the mesh is closed across it. verts, norms, tris: the buffers both were
    given (region 0 the rows below v_split and t_split, region 1 the rest; ids are rows). When
    neither region grew buffers of its own, _join_in_place; else region 1's part is copied
    after region 0's, into region 0's buffers, grown if short (each row moves to a lower or the
    same row, in order, so nothing is overwritten before it is read when both are the given
    ones). Returns (vertices, normals, triangles, bytes allocated here)."""
    c0, c1 = st0[ST_CNT], st1[ST_CNT]
    n0, nt0, e1, et1 = c0[NEXT_VERT], c0[NEXT_TRI], c1[NEXT_VERT], c1[NEXT_TRI]
    old, new, nd = _seam_twins(st0, st1, sa, split_i)
    extra = old.nbytes + new.nbytes
    if (st0[ST_VERTS].shape[0] == v_split and st0[ST_TRIS].shape[0] == t_split
            and st1[ST_VERTS].shape[0] == verts.shape[0] and st1[ST_TRIS].shape[0] == tris.shape[0]):
        nv, nt, more = _join_in_place(st0, st1, sa, split_i, verts, norms, tris, v_split, t_split,
                                      old, new, nd)
        return verts[:nv], norms[:nv], tris[:nt], extra + more
    n1 = e1 - v_split
    remap = np.full(n1, -1, np.int32)
    for d in range(nd):
        remap[old[d] - v_split] = new[d]
    nv = n0
    for v in range(n1):
        if remap[v] < 0:
            remap[v] = nv
            nv += 1
    extra += remap.nbytes
    # region 0's buffers: the given ones unless it grew its own
    if st0[ST_VERTS].shape[0] != v_split:
        verts, norms = st0[ST_VERTS], st0[ST_NORMS]
    if st0[ST_TRIS].shape[0] != t_split:
        tris = st0[ST_TRIS]
    if nv > verts.shape[0]:
        verts = _grow_kept(verts, 0, n0, nv - n0)
        norms = _grow_kept(norms, 0, n0, nv - n0)
        extra += verts.nbytes + norms.nbytes
    nt1 = et1 - t_split
    if nt0 + nt1 > tris.shape[0]:
        tris = _grow_kept(tris, 0, nt0, nt1)
        extra += tris.nbytes
    v1, n1_, t1 = st1[ST_VERTS], st1[ST_NORMS], st1[ST_TRIS]
    for v in range(n1):
        w = remap[v]
        if w >= n0:
            for c in range(3):
                verts[w, c] = v1[v_split + v, c]
                norms[w, c] = n1_[v_split + v, c]
    for t in range(nt1):
        for c in range(3):
            tris[nt0 + t, c] = remap[np.int64(t1[t_split + t, c]) - v_split]
    return verts[:nv], norms[:nv], tris[:nt0 + nt1], extra


@njit(cache=True, nogil=True)
def finish_two(fa, st0, st1, sa, split_i, verts, norms, tris, v_split, t_split):
    """_region_counters of both and join_regions in one call: (vertices, normals, triangles,
    counters of both; work bytes with every mesh buffer alive at the join less the mesh: the
    shared ones, any a region grew for itself, any the join grew)."""
    cnt = _region_counters(fa, st0) + _region_counters(fa, st1)
    live = verts.nbytes + norms.nbytes + tris.nbytes
    if st0[ST_VERTS].shape[0] != v_split:
        live += st0[ST_VERTS].nbytes + st0[ST_NORMS].nbytes
    if st0[ST_TRIS].shape[0] != t_split:
        live += st0[ST_TRIS].nbytes
    if st1[ST_VERTS].shape[0] != verts.shape[0]:
        live += st1[ST_VERTS].nbytes + st1[ST_NORMS].nbytes
    if st1[ST_TRIS].shape[0] != tris.shape[0]:
        live += st1[ST_TRIS].nbytes
    mv, mn, mt, grown = join_regions(st0, st1, sa, split_i, verts, norms, tris, v_split, t_split)
    cnt[WORK_BYTES] += live + grown - mv.shape[0] * 24 - mt.shape[0] * 12
    cnt[N_BRICKS] = st0[ST_CNT][N_RECORDS] + st1[ST_CNT][N_RECORDS]
    return mv, mn, mt, cnt


@njit(cache=True, nogil=True)
def hand_over_or_join(fa, st0, st1, new0, new1, sa, split_i, verts, norms, tris, v_split, t_split):
    """After a round of both regions' floods: the bricks each must flood next (those the other
    handed over, from its list when new0 / new1 says it was refilled this round, that it has
    not met), or, when there are none, finish_two. One call for both (each costs ~10 us of
    boxing). Returns (bricks for region 0, for region 1, vertices, normals, triangles,
    counters), the mesh empty while bricks remain."""
    none = st0[ST_HANDOFF][:0]
    s0 = unknown_bricks(st0[ST_BKEYS], st1[ST_HANDOFF], st1[ST_CNT][N_HANDOFF]) if new1 else none
    s1 = unknown_bricks(st1[ST_BKEYS], st0[ST_HANDOFF], st0[ST_CNT][N_HANDOFF]) if new0 else none
    if s0.shape[0] > 0 or s1.shape[0] > 0:
        return s0, s1, verts[:0], norms[:0], tris[:0], np.zeros(6, np.int64)
    mv, mn, mt, cnt = finish_two(fa, st0, st1, sa, split_i, verts, norms, tris, v_split, t_split)
    return s0, s1, mv, mn, mt, cnt


@njit(cache=True, nogil=True)
def brick_extract_kernel(fa, reach, loop_t, edge_t, est_cells, below):
    """The whole one-thread extraction in one call (a call with the region tuple costs ~10 us
    of boxing), with the surface estimate (surface_cells) when est_cells < 0. Returns
    (estimate, vertices, normals, triangles, counters). When the estimate is `below` or more,
    nothing is flooded: the caller runs two threads, and this returns their plan instead of a
    mesh: the shared mesh buffers (mesh_buffers) and, in place of the counters, the split brick
    plane (split_plane), the vertex row and the triangle row where region 1's part begins (the
    rows split as the estimate is) and the split axis."""
    est = surface_cells(fa) if est_cells < 0 else est_cells
    if est >= below:
        # the split samples the estimate again, keeping its points (keeping them on every
        # extraction would cost the one-thread ones too)
        axis, split, share = split_plane(fa)
        verts, norms, tris = mesh_buffers(fa, est)
        plan = np.zeros(6, np.int64)
        plan[PLAN_SPLIT] = split
        plan[PLAN_V_SPLIT] = int(share * verts.shape[0])
        plan[PLAN_T_SPLIT] = int(share * tris.shape[0])
        plan[PLAN_AXIS] = axis
        return est, verts, norms, tris, plan
    zero = np.int64(0)
    seeds, seed_evals = seed_keys(fa, reach, zero)
    verts, norms, tris = mesh_buffers(fa, est)
    st = new_region(fa, est, verts, norms, tris, zero, zero, zero)
    st = flood_region(fa, loop_t, edge_t, st, seeds, zero, -FAR, np.int64(FAR))
    cnt = finish_region(fa, st)
    cnt[N_EVALS] += seed_evals
    verts, norms, tris = region_mesh(st)
    return est, verts, norms, tris, cnt


_CORES = os.cpu_count() or 1  # read once: os.cpu_count() costs ~20 us a call here


def _auto_threshold() -> int:
    """The estimated surface cells from which threads=None uses two threads: PARALLEL_MIN_CELLS
    on machines with at least two cores (big surfaces repay the hand-over, about 0.1 ms),
    never on one core."""
    return PARALLEL_MIN_CELLS if _CORES >= 2 else FAR


def _flood_two(fa, reach, est, plan, verts, norms, tris, seeds=None, split=None, axis=0):
    """Both regions (bricks below `split` along `axis` and the rest; both from the plan of
    brick_extract_kernel unless split is given) flooded at once into the shared mesh buffers,
    the second on the worker thread (the kernels release the GIL; each computes the seeds
    itself unless `seeds` are given, so the worker's start overlaps them), then bricks handed
    over until neither region has one the other sent it, then joined. Returns (vertices, normals,
    triangles, counters, bricks of each region)."""
    lt, et = tables.LOOP_TABLE, tables.EDGE_TABLE
    own = seeds is None
    if own:
        seeds = _NO_SEEDS
    if split is None:
        split, axis = int(plan[PLAN_SPLIT]), int(plan[PLAN_AXIS])
    v_split, t_split = int(plan[PLAN_V_SPLIT]), int(plan[PLAN_T_SPLIT])
    nv, nt = verts.shape[0], tris.shape[0]
    st0, st1 = both(
        (flood_new_region, (fa, reach, lt, et, est // 2, seeds, own, verts, norms, tris,
                            0, v_split, 0, t_split, axis, -FAR, split)),
        (flood_new_region, (fa, reach, lt, et, est // 2, seeds, own, verts, norms, tris,
                            v_split, nv, t_split, nt, axis, split, FAR)))
    ran0 = ran1 = True
    while True:
        s0, s1, mv, mn, mt, cnt = hand_over_or_join(fa, st0, st1, ran0, ran1, axis, split, verts,
                                                    norms, tris, v_split, t_split)
        ran0, ran1 = len(s0) > 0, len(s1) > 0
        if ran0 and ran1:
            st0, st1 = both((flood_region, (fa, lt, et, st0, s0, axis, -FAR, split)),
                             (flood_region, (fa, lt, et, st1, s1, axis, split, FAR)))
        elif ran0:
            st0 = flood_region(fa, lt, et, st0, s0, axis, -FAR, split)
        elif ran1:
            st1 = flood_region(fa, lt, et, st1, s1, axis, split, FAR)
        else:
            return mv, mn, mt, cnt, (int(st0[ST_CNT][N_RECORDS]), int(st1[ST_CNT][N_RECORDS]))


_NO_SEEDS = np.empty(0, np.int64)


def extract_bricks(balls, h: float, transform, reach: np.ndarray,
                   sag_tolerance: float | None = None, threads: int | None = None):
    """Mesh and ExtractStats of the surface of `balls` at cube size h (m) by the brick flood.

    reach: the balls' world-space support radii (m), from sim.surface.args.world_reach.
    threads: 1, 2, or None for two on big surfaces (PARALLEL_MIN_CELLS) when the machine has
    two cores; the mesh is the same surface either way (vertex order differs), and the same for
    the same threads."""
    if threads not in (None, 1, 2):
        raise ValueError(f"threads must be 1 or 2, got {threads!r}")
    # without a transform the kernels cull by their own candidate lists and go through the index
    # only for a centre vertex that its Newton steps left off the surface: the one-cell index,
    # which costs no grid to build
    identity = transform is None or transform.kind == KIND_IDENTITY
    idx = balls.whole_index() if identity else balls.index()
    fa = field_args(balls, transform, (0.0, 0.0, 0.0), h,
                    SAG_TOLERANCE if sag_tolerance is None else sag_tolerance, idx)
    # one call estimates and, unless two threads are due, extracts
    below = FAR if threads == 1 else (0 if threads == 2 else _auto_threshold())
    est, verts, norms, tris, cnt = brick_extract_kernel(fa, reach, tables.LOOP_TABLE,
                                                        tables.EDGE_TABLE, -1, below)
    if est >= below:  # cnt is the plan of the two regions
        verts, norms, tris, cnt, _ = _flood_two(fa, reach, est, cnt, verts, norms, tris)
    c = cnt.tolist()  # Python ints at once (NumPy scalars cost a microsecond each)
    stats = ExtractStats(c[N_EVALS] + c[N_CORNERS], c[N_CORNERS],
                             c[WORK_BYTES] + idx.starts.nbytes + idx.items.nbytes)
    return Mesh.of_checked(verts, norms, tris), stats
