"""The brick flood of sim.surface.bricks run by regions: one thread, or two (method "marching").

Two threads (extract_bricks(threads=2), the default for big surfaces on two cores): space is
cut at a brick plane x = split * B * h near the balls' median; each thread floods its half from
the seeds there (the kernels release the GIL). A neighbour across the plane is handed over
instead of queued, and handed-over bricks the other half has not met are flooded in further
rounds, so a surface reaching a half only through the plane is found too. Both halves compute
the vertices on the plane from the same corner values and balls, bit for bit; join_regions
gives region 1's copies region 0's ids, so the mesh is closed across the plane.
"""
from __future__ import annotations

import math
import os

import numpy as np
from numba import njit

from sim.surface.bricks import (BRICK, CHUNK, N_BRICKS, N_CORNERS, N_EVALS, N_TRIS, N_VERTS, WORK_BYTES,
                                _brick_batch, _grow1, _grow2, _grow3, _probe, _refine_centres, _rehash,
                                seed_keys)
from sim.fields.density import S_MAX, density
from sim.surface.cells import COORD_LIMIT, EMPTY, home_slot, unpack
from sim.surface.transform import KIND_IDENTITY

# surfaces of at least this many estimated cells (surface_cells) are extracted by two threads
# (when asked for None and the machine has two cores): below it the hand-over costs more than
# it saves (bench runs: 2 balls at h = 0.02, 14,000 cells, and 20 balls at h <= 0.05, 12,000
# and more, gain; 1 ball at 0.02, 7,900, 20 balls at 0.075, 5,400, 2 balls at 0.03, 6,300, lose
# or break even)
PARALLEL_MIN_CELLS = 10000

FAR = 1 << 40  # region bound meaning "no bound"
STATE = 10  # the region's counts before its six counters in `cnt`
# points per ball's iso-sphere in the surface-area estimate (Fibonacci lattice)
AREA_SAMPLES = 32


@njit(cache=True)
def _iso_radii(fa):
    """Radius (m) of each ball's own iso-surface, where q f(s) = T0 (bisection on s; 0 for a
    ball too weak to reach T0 alone)."""
    kind, packed, T0 = fa[0], fa[1], fa[6]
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


@njit(cache=True)
def surface_cells(fa):
    """Estimated surface area of the balls in cells of h^2: the area of the union of each
    ball's own iso-sphere, from AREA_SAMPLES lattice points per sphere tested against the
    spheres that overlap it (all pairs tested first: ~1 ms at 1,000 balls, small next to their
    extraction). Only sizes the first buffers (they grow if short); blending changes the true
    area by some percent."""
    packed = fa[1]
    h = fa[12]
    n = packed.shape[0]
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
    for b in range(n):
        if r[b] == 0.0:
            continue
        m = 0
        for o in range(n):
            dx, dy, dz = packed[o, 0] - packed[b, 0], packed[o, 1] - packed[b, 1], packed[o, 2] - packed[b, 2]
            if o != b and r[o] > 0.0 and dx * dx + dy * dy + dz * dz < (r[b] + r[o]) ** 2:
                near[m] = o
                m += 1
        exposed = AREA_SAMPLES
        if m > 0:
            for k in range(AREA_SAMPLES):
                x = packed[b, 0] + r[b] * unit[k, 0]
                y = packed[b, 1] + r[b] * unit[k, 1]
                z = packed[b, 2] + r[b] * unit[k, 2]
                for t in range(m):
                    o = near[t]
                    dx, dy, dz = x - packed[o, 0], y - packed[o, 1], z - packed[o, 2]
                    if dx * dx + dy * dy + dz * dz < r[o] * r[o]:
                        exposed -= 1
                        break
        area += 4.0 * math.pi * r[b] * r[b] * exposed / AREA_SAMPLES
    return int(area / (h * h))


@njit(cache=True, nogil=True)
def _vertex_capacity(fa, cells):
    """First vertex capacity of a mesh of `cells` estimated surface cells: 1.6 per cell (1.35
    to 1.5 measured), plus 12 (h / r)^2 per cell for the centre vertices of coarse cube sizes
    (r: the balls' mean iso-sphere radius; measured up to 3 vertices per cell in all at
    r = 2.5 h, none above r = 10 h). Growing mid-flood cost up to 10% at coarse sizes."""
    r = _iso_radii(fa)
    total, n = 0.0, 0
    for b in range(r.shape[0]):
        if r[b] > 0.0:
            total += r[b]
            n += 1
    coarse = 0.0 if n == 0 else 12.0 * (fa[12] * n / total) ** 2
    return int((1.6 + min(coarse, 2.0)) * cells) + 64


@njit(cache=True, nogil=True)
def new_region(fa, est_cells, mesh_cells, seam_rows):
    """Empty state of one region's brick flood: tables sized for a surface of est_cells cells
    (surface_cells), mesh buffers for mesh_cells, a seam list of seam_rows (0 for a region with
    no bound). All grow when short. A tuple of arrays (numba keeps no objects between calls);
    the last, `cnt`, holds the first queued record (records head .. are queued), records, face records (the rows used), edge-line edges,
    vertices, triangles, centres, handoffs, seam entries, the first free face record, then the
    six counters."""
    B = BRICK
    # measured on the bench workloads (Wyvill, 1 to 20 balls, h = 0.2 to 0.02): bricks 1.35 to
    # 1.45 x est_cells / B^2, face records in use at once 0.5 to 1.2 x bricks (the flood's
    # front), edge-line edges about the bricks, vertices 1.35 to 1.5 x est_cells (more with
    # centres at coarse h), triangles 2 x vertices
    est_bricks = int(1.5 * est_cells / (B * B)) + 8
    cap = 64
    while cap < 2 * est_bricks:
        cap *= 2
    bkeys = np.full(cap, EMPTY, np.int64)
    bax = np.zeros(cap, np.int8)
    bval = np.zeros(cap, np.int32)
    brkey = np.empty(est_bricks, np.int64)
    brec = np.empty((est_bricks, 6), np.int32)
    frec = np.empty((3 * est_bricks // 4 + 8, 2 * B * (B - 1)), np.int32)
    ecap = 256
    while ecap < 2 * est_bricks:
        ecap *= 2
    ekeys = np.full(ecap, EMPTY, np.int64)
    eax = np.zeros(ecap, np.int8)
    eval_ = np.empty(ecap, np.int32)
    nvc = _vertex_capacity(fa, mesh_cells)
    verts = np.empty((nvc, 3), np.float32)
    norms = np.empty((nvc, 3), np.float32)
    tris = np.empty((2 * nvc, 3), np.uint32)
    centres = np.empty(mesh_cells // 4 + 256, np.int32)
    handoff = np.empty(64 if seam_rows > 0 else 0, np.int64)
    seam = np.empty((seam_rows, 3), np.int64)
    cnt = np.zeros(STATE + 6, np.int64)
    cnt[9] = -1  # no face record free yet
    return (bkeys, bax, bval, brkey, brec, frec, ekeys, eax, eval_, verts, norms, tris, centres,
            handoff, seam, cnt)


@njit(cache=True, nogil=True)
def _room_for_bricks(bkeys, bax, bval, brkey, brec, nrec, need):
    """The brick table and records grown so that `need` more bricks fit."""
    while (nrec + need) * 2 > bkeys.shape[0]:
        bkeys, bax, bval = _rehash(bkeys, bax, bval)
    if nrec + need > brkey.shape[0]:
        brkey = _grow1(brkey, nrec, need)
        brec = _grow2(brec, nrec, need)
    return bkeys, bax, bval, brkey, brec


@njit(cache=True, nogil=True)
def flood_region(fa, loop_t, edge_t, st, seeds, lo_i, hi_i):
    """Run the brick flood of region lo_i <= I < hi_i from the seed bricks (keys) it does not
    know yet, until its queue is empty. Returns the updated state; its handoff list holds the
    neighbour bricks beyond the region that the surface enters (this call's only)."""
    (bkeys, bax, bval, brkey, brec, frec, ekeys, eax, eval_, verts, norms, tris, centres,
     handoff, seam, cnt) = st
    head, nrec, nf, ne, nv, nt, ncen = cnt[0], cnt[1], cnt[2], cnt[3], cnt[4], cnt[5], cnt[6]
    fhead = cnt[9]
    B = BRICK
    nh = 0
    ns = cnt[8]
    bounded = lo_i > -COORD_LIMIT or hi_i < COORD_LIMIT  # else no handoffs nor seam entries
    bkeys, bax, bval, brkey, brec = _room_for_bricks(bkeys, bax, bval, brkey, brec, nrec,
                                                     seeds.shape[0])
    for t in range(seeds.shape[0]):
        key = seeds[t]
        if unpack(key)[0] < lo_i or unpack(key)[0] >= hi_i:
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
    ccx = np.empty((6, fa[1].shape[0]))
    pend = np.empty((2, CHUNK), np.int64)
    pp = np.empty((19, CHUNK))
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
            lo_i, hi_i, handoff, nh, seam, ns)
        if head == nrec:
            break
        bkeys, bax, bval, brkey, brec = _room_for_bricks(bkeys, bax, bval, brkey, brec, nrec, 6)
        if nf + 6 > frec.shape[0]:
            frec = _grow2(frec, nf, 6)
        if (ne + 12 * B) * 2 > ekeys.shape[0]:
            ekeys, eax, eval_ = _rehash(ekeys, eax, eval_)
        if nv + need_v > verts.shape[0]:
            verts = _grow3(verts, nv, need_v)
            norms = _grow3(norms, nv, need_v)
        if nt + need_t > tris.shape[0]:
            tris = _grow3(tris, nt, need_t)
        if ncen + need_c > centres.shape[0]:
            centres = _grow1(centres, ncen, need_c)
        if bounded and nh + 6 > handoff.shape[0]:
            handoff = _grow1(handoff, nh, 6)
        if bounded and ns + 2 * B * N > seam.shape[0]:
            seam = _grow3(seam, ns, 2 * B * N)
    cnt[0], cnt[1], cnt[2], cnt[3], cnt[4], cnt[5], cnt[6], cnt[7], cnt[8], cnt[9] = (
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
def flood_new_region(fa, loop_t, edge_t, est_cells, mesh_cells, seeds, lo_i, hi_i):
    """new_region (of a bounded region) and its first flood_region in one call (each call with
    the state tuple costs ~10 us of boxing)."""
    return flood_region(fa, loop_t, edge_t, new_region(fa, est_cells, mesh_cells, 4 * BRICK * (BRICK + 1)),
                        seeds, lo_i, hi_i)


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
def finish_region(fa, st):
    """Refine the region's centre vertices (through a transform; without one each brick did);
    counters of the region (bricks, corners, field evaluations, vertices, triangles, work
    bytes)."""
    cnt = st[15]
    verts, norms, centres = st[9], st[10], st[12]
    counters = np.zeros(6, np.int64)
    if fa[7] != KIND_IDENTITY:  # without a transform each brick refined its own
        _refine_centres(fa, verts, norms, centres, cnt[6], counters)
    out = cnt[STATE:STATE + 6].copy()
    out[N_EVALS] += counters[N_EVALS]
    out[N_BRICKS] = cnt[1]
    out[N_VERTS] = cnt[4]
    out[N_TRIS] = cnt[5]
    work = st[0].nbytes + st[3].nbytes + st[6].nbytes + st[13].nbytes + st[14].nbytes
    work += st[1].nbytes + st[2].nbytes + st[4].nbytes + st[5].nbytes + st[7].nbytes + st[8].nbytes
    work += st[12].nbytes + (verts.shape[0] - cnt[4]) * 24 + (st[11].shape[0] - cnt[5]) * 12
    out[WORK_BYTES] = work + cnt[STATE + WORK_BYTES]  # tables, spare mesh capacity, scratch
    return out


@njit(cache=True, nogil=True)
def region_mesh(st):
    """The mesh arrays of one region (views of its buffers)."""
    cnt = st[15]
    return st[9][:cnt[4]], st[10][:cnt[4]], st[11][:cnt[5]]


@njit(cache=True, nogil=True)
def join_regions(st0, st1, split_i):
    """One mesh from region 0 (I < split_i) and region 1 (I >= split_i): region 1's vertices on
    the plane between them are the ones region 0 made for the same edges (both computed them
    from the same corner values and balls, bit for bit), so its triangles take region 0's ids
    there. Region 0's buffers receive region 1's part (grown if short). Returns (vertices,
    normals, triangles, extra bytes used by the join)."""
    c0, c1 = st0[15], st1[15]
    nv0, nt0, nv1, nt1 = c0[4], c0[5], c1[4], c1[5]
    seam0, seam1 = st0[14], st1[14]
    plane = split_i * BRICK
    cap = 64
    while cap < 2 * c0[8] + 2:
        cap *= 2
    keys = np.full(cap, EMPTY, np.int64)
    axes = np.zeros(cap, np.int8)
    ids = np.empty(cap, np.int64)
    mask = cap - 1
    for t in range(c0[8]):
        key = seam0[t, 0]
        if unpack(key)[0] != plane:
            continue
        s = (home_slot(key, mask) + seam0[t, 1]) & mask
        while keys[s] != EMPTY:
            s = (s + 1) & mask
        keys[s] = key
        axes[s] = seam0[t, 1]
        ids[s] = seam0[t, 2]
    remap = np.full(nv1, -1, np.int64)
    for t in range(c1[8]):
        key = seam1[t, 0]
        if unpack(key)[0] != plane:
            continue
        ax = seam1[t, 1]
        s = (home_slot(key, mask) + ax) & mask
        while keys[s] != EMPTY and not (keys[s] == key and axes[s] == ax):
            s = (s + 1) & mask
        if keys[s] != EMPTY:
            remap[seam1[t, 2]] = ids[s]
    nv = nv0
    for v in range(nv1):
        if remap[v] < 0:
            remap[v] = nv
            nv += 1
    verts, norms, tris = st0[9], st0[10], st0[11]
    if nv > verts.shape[0]:
        verts = _grow3(verts, nv0, nv - nv0)
        norms = _grow3(norms, nv0, nv - nv0)
    if nt0 + nt1 > tris.shape[0]:
        tris = _grow3(tris, nt0, nt1)
    v1, n1, t1 = st1[9], st1[10], st1[11]
    for v in range(nv1):
        w = remap[v]
        if w >= nv0:
            verts[w, 0] = v1[v, 0]
            verts[w, 1] = v1[v, 1]
            verts[w, 2] = v1[v, 2]
            norms[w, 0] = n1[v, 0]
            norms[w, 1] = n1[v, 1]
            norms[w, 2] = n1[v, 2]
    for t in range(nt1):
        tris[nt0 + t, 0] = remap[t1[t, 0]]
        tris[nt0 + t, 1] = remap[t1[t, 1]]
        tris[nt0 + t, 2] = remap[t1[t, 2]]
    extra = keys.nbytes + axes.nbytes + ids.nbytes + remap.nbytes
    return verts[:nv], norms[:nv], tris[:nt0 + nt1], extra


@njit(cache=True, nogil=True)
def finish_two(fa, st0, st1, split_i):
    """finish_region of both regions and join_regions in one call: (vertices, normals,
    triangles, counters of both; work bytes with region 1's mesh, a temporary copy)."""
    cnt = finish_region(fa, st0) + finish_region(fa, st1)
    nv0, nt0 = st0[15][4], st0[15][5]
    spare_v, spare_t = st0[9].shape[0] - nv0, st0[11].shape[0] - nt0
    verts, norms, tris, extra = join_regions(st0, st1, split_i)
    # region 1's mesh is a temporary copy; the part of region 0's spare capacity that the join
    # filled is mesh now, not spare
    filled = min(spare_v, verts.shape[0] - nv0) * 24 + min(spare_t, tris.shape[0] - nt0) * 12
    cnt[WORK_BYTES] += extra + st1[15][4] * 24 + st1[15][5] * 12 - filled
    cnt[N_BRICKS] = st0[15][1] + st1[15][1]
    return verts, norms, tris, cnt


@njit(cache=True, nogil=True)
def brick_extract_kernel(fa, reach, loop_t, edge_t, est_cells, below):
    """The whole one-thread extraction in one call (a call with the region tuple costs ~10 us
    of boxing), with the surface estimate (surface_cells) when est_cells < 0. When the estimate
    is `below` or more, nothing is flooded (the caller runs two threads). Returns (estimate,
    vertices, normals, triangles, counters)."""
    est = surface_cells(fa) if est_cells < 0 else est_cells
    cnt = np.zeros(6, np.int64)
    if est >= below:
        none = np.empty((0, 3), np.float32)
        return est, none[:0], none[:0], np.empty((0, 3), np.uint32)[:0], cnt
    seeds, seed_evals = seed_keys(fa, reach)
    st = new_region(fa, est, est, 0)
    st = flood_region(fa, loop_t, edge_t, st, seeds, -FAR, FAR)
    cnt = finish_region(fa, st)
    cnt[N_EVALS] += seed_evals
    verts, norms, tris = region_mesh(st)
    return est, verts, norms, tris, cnt


_POOL = []


def _worker():
    """The one extra thread that floods the second region (created on first use)."""
    if not _POOL:
        from concurrent.futures import ThreadPoolExecutor

        _POOL.append(ThreadPoolExecutor(max_workers=1, thread_name_prefix="surface"))
    return _POOL[0]


_CORES = os.cpu_count() or 1  # read once: os.cpu_count() costs ~20 us a call here


def _auto_threshold() -> int:
    """The estimated surface cells from which threads=None uses two threads: PARALLEL_MIN_CELLS
    on machines with at least two cores (big surfaces repay the hand-over, about 0.1 ms),
    never on one core."""
    return PARALLEL_MIN_CELLS if _CORES >= 2 else FAR


def _flood_two(fa, centers, seeds, est, h, split=None):
    """Both regions (bricks I < split and I >= split; split from the balls' median x unless
    given) flooded at once, the second on the worker thread (the kernels release the GIL), then
    bricks handed over until neither region has one the other sent it. Returns the two states
    and the split brick index."""
    from sim.surface import tables

    lt, et = tables.LOOP_TABLE, tables.EDGE_TABLE
    if split is None:
        split = int(math.floor(float(np.median(centers[:, 0])) / (BRICK * h) + 0.5))
    job = _worker().submit(flood_new_region, fa, lt, et, est // 2, est // 2, seeds, split, FAR)
    st0 = flood_new_region(fa, lt, et, est // 2, est, seeds, -FAR, split)
    st1 = job.result()
    s0 = unknown_bricks(st0[0], st1[13], st1[15][7])
    s1 = unknown_bricks(st1[0], st0[13], st0[15][7])
    while len(s0) or len(s1):
        ran0, ran1 = len(s0) > 0, len(s1) > 0
        if ran0 and ran1:
            job = _worker().submit(flood_region, fa, lt, et, st1, s1, split, FAR)
            st0 = flood_region(fa, lt, et, st0, s0, -FAR, split)
            st1 = job.result()
        elif ran0:
            st0 = flood_region(fa, lt, et, st0, s0, -FAR, split)
        else:
            st1 = flood_region(fa, lt, et, st1, s1, split, FAR)
        s0 = unknown_bricks(st0[0], st1[13], st1[15][7]) if ran1 else seeds[:0]
        s1 = unknown_bricks(st1[0], st0[13], st0[15][7]) if ran0 else seeds[:0]
    return st0, st1, split


def extract_bricks(balls, h: float, transform, reach: np.ndarray,
                   sag_tolerance: float | None = None, threads: int | None = None,
                   centers: np.ndarray | None = None):
    """Mesh and ExtractStats of the surface of `balls` at cube size h (m) by the brick flood.

    reach, centers: the balls' world-space support radii (m) and centres, from
    sim.surface.api.world_reach (centers only matter for two threads). threads: 1, 2, or None
    for two on big surfaces (PARALLEL_MIN_CELLS) when the machine has two cores; the mesh is
    the same surface either way (vertex order differs), and the same for the same threads."""
    from sim.mesh import Mesh
    from sim.surface import api, tables

    if threads not in (None, 1, 2):
        raise ValueError(f"threads must be 1 or 2, got {threads!r}")
    fa = api.field_args(balls, transform, (0.0, 0.0, 0.0), h,
                        api.SAG_TOLERANCE if sag_tolerance is None else sag_tolerance)
    # one call estimates and, unless two threads are due, extracts
    below = FAR if threads == 1 else (0 if threads == 2 else _auto_threshold())
    est, verts, norms, tris, cnt = brick_extract_kernel(fa, reach, tables.LOOP_TABLE,
                                                        tables.EDGE_TABLE, -1, below)
    if est >= below:
        seeds, seed_evals = seed_keys(fa, reach)
        if centers is None:
            centers = balls.centers
        st0, st1, split = _flood_two(fa, np.asarray(centers), seeds, est, h)
        verts, norms, tris, cnt = finish_two(fa, st0, st1, split)
        cnt[N_EVALS] += seed_evals
    idx = balls.index()
    c = cnt.tolist()  # Python ints at once (NumPy scalars cost a microsecond each)
    stats = api.ExtractStats(c[N_EVALS] + c[N_CORNERS], c[N_CORNERS],
                             c[WORK_BYTES] + idx.starts.nbytes + idx.items.nbytes)
    return Mesh(verts, norms, tris), stats
