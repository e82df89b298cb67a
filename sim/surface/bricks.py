"""Surface-following marching cubes over bricks of B^3 cells (method "marching", alias "bricks").

The flood (after Triquet et al.) runs over bricks instead of cells: brick (I, J, K) holds the
cells (B*I .. B*I + B - 1, ...) of the grid h * (i, j, k). A queued brick evaluates the field
densely on its (B + 1)^3 corners with only the balls whose support reaches the brick (a candidate
list per brick), runs marching cubes over its cells with the case table of sim.surface.tables
(same ambiguity rule, so neighbouring bricks agree on every shared face) and queues each
neighbour across a face whose corners have both signs (the surface can only leave a brick
through such a face). Seeds: scans along the axis lines through the grid corner nearest each
ball centre (seed_keys).

Shared corners get bit-identical float32 values in both bricks (coordinates are global index * h, the
candidates are summed in ball order, a ball out of reach adds exactly 0), so the signs agree.
Each edge crossing becomes one vertex: edges inside a brick through a dense per-brick scratch
array; edges inside a brick face through the face's record (the vertex ids of its 2B(B-1)
inner edges, shared by the two bricks, found through the brick records); edges on a line where
four bricks meet through a small hash table keyed by (global corner, axis). Memory is the brick
table and records, the face records, the edge-line table, the centre-vertex list and the mesh
buffers: it follows the surface, there is no grid.

One pass per brick: its crossed edges (linear interpolation; then the brick's new vertices in
chunks of CHUNK: field and gradient for all of them at once, ball by ball and vectorised over
the vertices, a safeguarded Newton step along each edge, again for those whose step was not below
NEWTON_TOL * h; analytic normal; cells.flood's rules), then its cells' loops become triangles
(a centre vertex for strongly bent loops, as cells.flood does, put on the surface in one batch
per brick, or at the end through a transform; other loops are fanned from their first
vertex).

The regions that run this flood (one thread or two, and their join): sim.surface.regions.

Counters that a kernel hands to another kernel start as np.int64(0), not 0: while numba types
the caller, such a counter is Literal[int](0) until its loop's other assignments are typed, and
numba compiles the callee once for that transient literal type and again for int64 (the brick
batch was compiled four times per process, and the surface engine's warm-up took 2.4 times as
long).
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit

from sim.fields.cull import field_at
from sim.fields.density import BLINN, WYVILL, density, density_ds
from sim.surface.args import COORD_LIMIT, FA_H, FA_KIND, FA_PACKED, FA_SAG, FA_T0, FA_TKIND
from sim.surface.bits import popcount, trailing_zeros
from sim.surface.cells import (
    CENTRE_TOL,
    EMPTY,
    NEWTON_TOL,
    bracketed_step,
    fan_around,
    fan_from_first,
    field_grad_world,
    home_slot,
    lands_on_surface,
    loop_sag,
    loop_sums,
    newton_step,
    pack,
    settle_on_surface,
    unpack,
)
from sim.surface.transform import KIND_IDENTITY, apply, inverse_point

# cells per brick edge, a compile-time constant of the kernels (their loops over a brick's
# corners then unroll); 8 was the best size on the bench workloads (docs/benchmarks.md)
BRICK = 8
# new vertices refined together (the scratch rows of _refine_new_vertices hold this many)
CHUNK = 64
# counters of the kernel: bricks, corner evaluations, field evaluations, vertices, triangles,
# work bytes
N_BRICKS, N_CORNERS, N_EVALS, N_VERTS, N_TRIS, WORK_BYTES = range(6)
# columns of a brick record (brec) after its six face records: the vertex and triangle rows
# where the brick's own begin
BR_VERT0, BR_TRI0 = 6, 7
# rows of the vertex scratch pp (CHUNK columns): the points, their field and gradient, the low
# end of their bracket of steps; the gathered copies of the moving ones (_evaluate_moving); a
# centre's direction; the high end of the bracket; whether a centre's last step landed
(P_X, P_Y, P_Z, P_F, P_GX, P_GY, P_GZ, P_LO, Q_X, Q_Y, Q_Z, Q_F, Q_GX, Q_GY, Q_GZ, P_UX, P_UY,
 P_UZ, P_HI, P_LANDED) = range(20)


@njit(cache=True)
def _grow1(a, used, need):
    b = np.empty(max(a.shape[0] + a.shape[0] // 2, used + need), a.dtype)
    b[:used] = a[:used]
    return b


@njit(cache=True, inline="always")
def _cell_rows(rowbits, lj, lk):
    """The inside bits of the four corner rows (along x) of the brick's cells (., lj, lk):
    rows (lj, lk), (lj + 1, lk), (lj, lk + 1), (lj + 1, lk + 1)."""
    N = BRICK + 1
    return (rowbits[lj + lk * N], rowbits[lj + 1 + lk * N], rowbits[lj + (lk + 1) * N],
            rowbits[lj + 1 + (lk + 1) * N])


@njit(cache=True, inline="always")
def _cell_case(ra, rb, rc, rd, li):
    """The marching-cubes case of cell li of the rows of _cell_rows: corner c = (x, y, z) bits
    0, 1 from row (lj, lk), 2, 3 from (lj + 1, lk), 4, 5 from (lj, lk + 1), 6, 7 from
    (lj + 1, lk + 1)."""
    return (((ra >> li) & 3) | (((rb >> li) & 3) << 2) | (((rc >> li) & 3) << 4)
            | (((rd >> li) & 3) << 6))


@njit(cache=True, inline="always")
def _loop_bounds(loop_t, rowbits, masks):
    """Centre vertices and triangles the cells of one brick (inside bits of its corner rows
    rowbits, mixed cells masks[3]) can make at most: a loop of n > 3 vertices a centre and n
    triangles, a loop of 3 one triangle. Returns (centres, triangles)."""
    B = BRICK
    n_c = n_t = 0
    for lk in range(B):
        for lj in range(B):
            ra, rb, rc, rd = _cell_rows(rowbits, lj, lk)
            mixed = masks[3, lj + lk * B]
            while mixed != 0:
                li = trailing_zeros(mixed)
                mixed &= mixed - 1
                cube = _cell_case(ra, rb, rc, rd, li)
                pos = 1
                for _lp in range(loop_t[cube, 0]):
                    n = loop_t[cube, pos]
                    pos += n + 1
                    if n > 3:
                        n_c += 1
                        n_t += n
                    else:
                        n_t += 1
    return n_c, n_t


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
def _add_key(keys, queue, top, key):
    """Append key to queue[:top] unless the key set `keys` (open addressing, EMPTY = free) has
    it. Returns (keys, queue, top), grown when needed."""
    if (top + 1) * 2 > keys.shape[0]:
        grown = np.full(2 * keys.shape[0], EMPTY, np.int64)
        for t in range(top):
            grown[_probe(grown, queue[t])] = queue[t]
        keys = grown
    slot = _probe(keys, key)
    if keys[slot] == EMPTY:
        keys[slot] = key
        if top + 1 > queue.shape[0]:
            queue = _grow1(queue, top, 1)
        queue[top] = key
        top += 1
    return keys, queue, top


@njit(cache=True)
def _seed(fa, reach):
    """Bricks holding a sign change on the axis lines through the grid corner nearest each ball
    centre, through the transform (the field by sim.fields.cull.field_at). Returns (keys,
    evaluations)."""
    kind, packed, meta, dims, starts, items, T0, tkind, tparams = fa[:9]
    h = fa[FA_H]
    B = BRICK
    keys = np.full(64, EMPTY, np.int64)
    queue = np.empty(64, np.int64)
    top = np.int64(0)
    evals = 0
    for b in range(packed.shape[0]):
        cx, cy, cz = inverse_point(tkind, tparams, packed[b, 0], packed[b, 1], packed[b, 2])
        ci = int(math.floor(cx / h + 0.5))  # the nearest corner: inside any ball wider than h sqrt(3) / 2
        cj = int(math.floor(cy / h + 0.5))
        ck = int(math.floor(cz / h + 0.5))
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
                r = apply(tkind, tparams, i * h, j * h, k * h)
                # rounded to float32 as the bricks' corner values
                cur = np.float32(field_at(kind, packed, meta, dims, starts, items, r[0], r[1], r[2])) > T0
                if step > 0 and cur != prev:
                    keys, queue, top = _add_key(keys, queue, top,
                                                pack((i - di) // B, (j - dj) // B, (k - dk) // B))
                prev = cur
            evals += 2 * n + 1
    return queue[:top].copy(), evals


@njit(cache=True)
def _grow_kept(a, lo, used, need):
    """a (rows, columns) grown by half (or to used + need rows), rows lo:used kept (a region of
    two starts at row lo; the rows below belong to the other)."""
    b = np.empty((max(a.shape[0] + a.shape[0] // 2, used + need), a.shape[1]), a.dtype)
    # through flat views (a is C-contiguous): numba's copy of 2-D row slices took 2.5 to 4x
    # longer here at 5,000 to 20,000 rows
    c = a.shape[1]
    b.reshape(-1)[lo * c:used * c] = a.reshape(-1)[lo * c:used * c]
    return b


@njit(cache=True, inline="always")
def _probe(keys, key):
    """Slot of key in an open-addressing table keyed by int64 (the key's slot or the free slot
    where it belongs)."""
    mask = keys.shape[0] - 1
    s = home_slot(key, mask)
    while keys[s] != EMPTY and keys[s] != key:
        s = (s + 1) & mask
    return s


@njit(cache=True, inline="always")
def _balls_reaching(packed, ccx, x0, x1, y0, y1, z0, z1):
    """The balls whose support reaches the box [x0, x1] x [y0, y1] x [z0, z1] (m), in ball
    order, as columns (cx, cy, cz, 1/R^2, q, support^2) of ccx. Returns their count."""
    nc = np.int64(0)  # not 0: see the module docstring
    for b in range(packed.shape[0]):
        cx, cy, cz = packed[b, 0], packed[b, 1], packed[b, 2]
        ex = x0 - cx if cx < x0 else (cx - x1 if cx > x1 else 0.0)
        ey = y0 - cy if cy < y0 else (cy - y1 if cy > y1 else 0.0)
        ez = z0 - cz if cz < z0 else (cz - z1 if cz > z1 else 0.0)
        if ex * ex + ey * ey + ez * ez >= packed[b, 5]:
            continue
        for c in range(6):
            ccx[c, nc] = packed[b, c]
        nc += 1
    return nc


@njit(cache=True, inline="always", error_model="numpy")
def _field_batch(kind, ccx, nc, X, Y, Z, F, GX, GY, GZ, n):
    """Field F and gradient G at the points (X, Y, Z)[:n] (m), summed over the candidate balls
    ccx[:, :nc] (columns cx, cy, cz, 1/R^2, q, support^2) in order, vectorised over the
    points."""
    for u in range(n):
        F[u] = 0.0
        GX[u] = 0.0
        GY[u] = 0.0
        GZ[u] = 0.0
    for t in range(nc):
        cx, cy, cz, inv, qb, s2 = ccx[0, t], ccx[1, t], ccx[2, t], ccx[3, t], ccx[4, t], ccx[5, t]
        if kind == WYVILL:
            for u in range(n):
                dx = X[u] - cx
                dy = Y[u] - cy
                dz = Z[u] - cz
                dd = dx * dx + dy * dy + dz * dz
                s = dd * inv
                w0 = 1.0 + s * (-22.0 / 9.0 + s * (17.0 / 9.0 - s * (4.0 / 9.0)))
                w1 = -22.0 / 9.0 + s * (34.0 / 9.0 - s * (12.0 / 9.0))
                reach = dd < s2 and s < 1.0
                w0 = w0 if reach else 0.0
                w1 = w1 if reach else 0.0
                F[u] += qb * w0
                kk = 2.0 * qb * w1 * inv
                GX[u] += kk * dx
                GY[u] += kk * dy
                GZ[u] += kk * dz
        else:
            for u in range(n):
                dx = X[u] - cx
                dy = Y[u] - cy
                dz = Z[u] - cz
                dd = dx * dx + dy * dy + dz * dz
                if dd < s2:
                    w0, w1 = density_ds(kind, dd * inv)
                    F[u] += qb * w0
                    kk = 2.0 * qb * w1 * inv
                    GX[u] += kk * dx
                    GY[u] += kk * dy
                    GZ[u] += kk * dz


@njit(cache=True, inline="always", error_model="numpy")
def _evaluate_moving(kind, ccx, nc, pp, todo, first, n, nleft):
    """Field and gradient into pp[P_F:P_GZ + 1] at the points pp[P_X:P_Z + 1] still moving: all
    n of them on the first round, else the nleft listed in todo, gathered into rows Q_* so that
    the batch stays
    contiguous (vectorised) and scattered back."""
    PX, PY, PZ, PF, PGX, PGY, PGZ = pp[P_X], pp[P_Y], pp[P_Z], pp[P_F], pp[P_GX], pp[P_GY], pp[P_GZ]
    if first:
        _field_batch(kind, ccx, nc, PX, PY, PZ, PF, PGX, PGY, PGZ, n)
        return
    QX, QY, QZ, QF, QGX, QGY, QGZ = pp[Q_X], pp[Q_Y], pp[Q_Z], pp[Q_F], pp[Q_GX], pp[Q_GY], pp[Q_GZ]
    for u in range(nleft):
        p = todo[u]
        QX[u] = PX[p]
        QY[u] = PY[p]
        QZ[u] = PZ[p]
    _field_batch(kind, ccx, nc, QX, QY, QZ, QF, QGX, QGY, QGZ, nleft)
    for u in range(nleft):
        p = todo[u]
        PF[p] = QF[u]
        PGX[p] = QGX[u]
        PGY[p] = QGY[u]
        PGZ[p] = QGZ[u]


@njit(cache=True, error_model="numpy")
def _refine_new_vertices(fa, ccx, nc, pp, pend, todo, npend, verts, norms, nv):
    """Put the npend new vertices of a brick (start points pp[P_X:P_Z + 1], edge axis and inside
    bit in pend, the bracket of steps along the edge pp[P_LO], pp[P_HI]) on the surface and write them with
    their normals as vertices nv, nv + 1, ... Without a transform: field and gradient for all
    of them at once (_field_batch over the brick's candidates ccx[:, :nc]), then a safeguarded
    Newton step along each edge (cells.bracketed_step);
    those whose step was not below NEWTON_TOL * h are gathered and evaluated again (at most 4
    evaluations, as _newton). The normal is from the last evaluation (cells.flood's rules).
    With a transform: _newton for each. Returns the field evaluations."""
    kind, packed, meta, dims, starts, items, T0, tkind, tparams = fa[:9]
    h = fa[FA_H]
    PX, PY, PZ, PF, PGX, PGY, PGZ = pp[P_X], pp[P_Y], pp[P_Z], pp[P_F], pp[P_GX], pp[P_GY], pp[P_GZ]
    PLO = pp[P_LO]
    PHI = pp[P_HI]
    evals = 0
    if tkind == KIND_IDENTITY:
        nleft = npend
        for it in range(4):
            if nleft == 0:
                break
            _evaluate_moving(kind, ccx, nc, pp, todo, it == 0, npend, nleft)
            evals += nleft
            m = 0
            for u in range(nleft):
                p = todo[u] if it > 0 else u
                ax = pend[0, p]
                slope = PGX[p] if ax == 0 else (PGY[p] if ax == 1 else PGZ[p])
                lo_s, hi_s, step = bracketed_step(PF[p] - T0, slope, PLO[p], PHI[p], pend[1, p] == 1)
                if ax == 0:
                    PX[p] += step
                elif ax == 1:
                    PY[p] += step
                else:
                    PZ[p] += step
                PLO[p] = lo_s - step
                PHI[p] = hi_s - step
                if abs(step) >= NEWTON_TOL * h:
                    todo[m] = p
                    m += 1
            nleft = m
    for p in range(npend):
        ax = pend[0, p]
        sign = 1.0 if pend[1, p] else -1.0
        ux = 1.0 if ax == 0 else 0.0
        uy = 1.0 if ax == 1 else 0.0
        uz = 1.0 if ax == 2 else 0.0
        if tkind == KIND_IDENTITY:
            px, py, pz = PX[p], PY[p], PZ[p]
            f, gx, gy, gz = PF[p], PGX[p], PGY[p], PGZ[p]
            gl = math.sqrt(gx * gx + gy * gy + gz * gz)
            along_g = gx if ax == 0 else (gy if ax == 1 else gz)
            if gl > 0.0 and (abs(f - T0) <= 0.05 * gl * h or -along_g * sign >= 0.0):
                nx, ny, nz = -gx / gl, -gy / gl, -gz / gl
            elif gl > 0.0:
                nx, ny, nz = gx / gl, gy / gl, gz / gl
            else:
                nx, ny, nz = sign * ux, sign * uy, sign * uz
        else:
            px, py, pz, nx, ny, nz, ne_ = _newton(
                kind, packed, meta, dims, starts, items, T0, tkind, tparams, h,
                PX[p], PY[p], PZ[p], ux, uy, uz, PLO[p], PHI[p], sign)
            evals += ne_
        vid = nv + p
        verts[vid, 0] = px
        verts[vid, 1] = py
        verts[vid, 2] = pz
        norms[vid, 0] = nx
        norms[vid, 1] = ny
        norms[vid, 2] = nz
    return evals


@njit(cache=True, error_model="numpy")
def _refine_centre_batch(fa, ccx, nc, pp, todo, verts, norms, centres, c_lo, c_hi):
    """Centre vertices centres[c_lo:c_hi] (at most CHUNK) onto the surface along the unit
    direction held in their normal rows, within h, with their analytic normals: _newton's steps,
    rules and tolerance (CENTRE_TOL), with the field of the candidate balls ccx[:, :nc]
    evaluated for all of them at once (_field_batch); one the steps did not bring onto the
    surface goes there along the gradient (cells.project_to_surface). Returns the field
    evaluations."""
    kind, packed, meta, dims, starts, items, T0, tkind, tparams = fa[:9]
    h = fa[FA_H]
    PX, PY, PZ, PF, PGX, PGY, PGZ = pp[P_X], pp[P_Y], pp[P_Z], pp[P_F], pp[P_GX], pp[P_GY], pp[P_GZ]
    PLO = pp[P_LO]
    UX, UY, UZ, PHI, LANDED = pp[P_UX], pp[P_UY], pp[P_UZ], pp[P_HI], pp[P_LANDED]
    n = c_hi - c_lo
    for u in range(n):
        v = centres[c_lo + u]
        PX[u] = verts[v, 0]
        PY[u] = verts[v, 1]
        PZ[u] = verts[v, 2]
        UX[u] = norms[v, 0]
        UY[u] = norms[v, 1]
        UZ[u] = norms[v, 2]
        PLO[u] = -h
        PHI[u] = h
        LANDED[u] = 0.0
    evals = 0
    nleft = n
    for it in range(4):
        if nleft == 0:
            break
        _evaluate_moving(kind, ccx, nc, pp, todo, it == 0, n, nleft)
        evals += nleft
        m = 0
        for u in range(nleft):
            p = todo[u] if it > 0 else u
            slope = PGX[p] * UX[p] + PGY[p] * UY[p] + PGZ[p] * UZ[p]
            lo_s, hi_s, step, stop = newton_step(PF[p] - T0, slope, PLO[p], PHI[p], False, True)
            if stop:
                continue
            PX[p] += step * UX[p]
            PY[p] += step * UY[p]
            PZ[p] += step * UZ[p]
            PLO[p] = lo_s - step
            PHI[p] = hi_s - step
            if abs(step) >= CENTRE_TOL * h:
                todo[m] = p
                m += 1
            elif lands_on_surface(PF[p] - T0, slope, step,
                                  PGX[p] * PGX[p] + PGY[p] * PGY[p] + PGZ[p] * PGZ[p], h):
                LANDED[p] = 1.0
        nleft = m
    for u in range(n):
        v = centres[c_lo + u]
        PX[u], PY[u], PZ[u], PF[u], gx, gy, gz, reached, ne_ = settle_on_surface(
            kind, packed, meta, dims, starts, items, T0, tkind, tparams, h, PX[u], PY[u], PZ[u],
            PF[u], PGX[u], PGY[u], PGZ[u], LANDED[u] != 0.0, False)
        evals += ne_
        gl = math.sqrt(gx * gx + gy * gy + gz * gz)
        along = gx * UX[u] + gy * UY[u] + gz * UZ[u]
        if gl > 0.0 and (reached or -along >= 0.0):
            nx, ny, nz = -gx / gl, -gy / gl, -gz / gl
        elif gl > 0.0:
            nx, ny, nz = gx / gl, gy / gl, gz / gl
        else:
            nx, ny, nz = UX[u], UY[u], UZ[u]
        verts[v, 0] = PX[u]
        verts[v, 1] = PY[u]
        verts[v, 2] = PZ[u]
        norms[v, 0] = nx
        norms[v, 1] = ny
        norms[v, 2] = nz
    return evals


@njit(cache=True, inline="always")
def wyvill32(t):
    """Wyvill's density (1 - s)^2 (1 - 4 s / 9) at s = t in float32, t clamped to 1 (the term is
    then exactly 0: no branch, so the loops over corners vectorise). The one formula of the
    brick corners, the seeds' rays and lines and _corner_field: they round alike, so a seed
    sees the signs its brick will."""
    one = np.float32(1.0)
    t = min(t, one)
    return (one - t) * (one - t) * (one - np.float32(4.0 / 9.0) * t)


@njit(cache=True, inline="always")
def _add_wyvill_ball(vals, xy, d2x, d2y, d2z, qf):
    """One Wyvill ball (weight qf, float32) added to the brick's corner values, plane by plane
    (NN corners a loop, long enough to vectorise: 8 float32 lanes), its scaled squared
    distances per axis in d2x, d2y, d2z, summed (d2y + d2z) + d2x as the seeds do."""
    N = BRICK + 1
    NN = N * N
    for lj in range(N):
        for li in range(N):
            xy[0, li + lj * N] = d2x[li]
            xy[1, li + lj * N] = d2y[lj]
    for lk in range(N):
        dz = d2z[lk]
        if dz >= np.float32(1.0):
            continue
        plane = lk * NN
        for r in range(NN):
            vals[plane + r] += qf * wyvill32((xy[1, r] + dz) + xy[0, r])


@njit(cache=True, inline="always")
def _add_ball_rows(kind, vals, d2x, d2y, d2z, qb):
    """One ball of another density added row by row (a row whose (d2y + d2z) is out of the
    support is skipped, but for Blinn's, which has none)."""
    N = BRICK + 1
    NN = N * N
    for lk in range(N):
        for lj in range(N):
            syz = d2y[lj] + d2z[lk]
            if syz >= 1.0 and kind != BLINN:
                continue
            row = lj * N + lk * NN
            for li in range(N):
                vals[row + li] += qb * density(kind, syz + d2x[li])


@njit(cache=True, inline="always")
def _corner_values(fa, vals, xy, ccx, d2x, d2y, d2z, i0, j0, k0):
    """The field on the (B + 1)^3 corners of the brick whose lowest corner is (i0, j0, k0) into
    vals (float32, x fastest: as the peers' grids; the signs and the start of each vertex's
    refinement need no more). Without a transform from the candidate balls (those reaching the
    brick, in ball order, into the columns of ccx: also the vertex batch's), else every corner
    through the transform and the culling index. Returns the candidates' count (0 with a
    transform)."""
    kind, packed, meta, dims, starts, items, T0, tkind, tparams = fa[:9]
    h = fa[FA_H]
    B = BRICK
    N = B + 1
    NN = N * N
    for c in range(NN * N):
        vals[c] = 0.0
    if tkind != KIND_IDENTITY:
        for lk in range(N):
            for lj in range(N):
                for li in range(N):
                    r = apply(tkind, tparams, (i0 + li) * h, (j0 + lj) * h, (k0 + lk) * h)
                    vals[li + lj * N + lk * NN] = field_at(kind, packed, meta, dims, starts, items,
                                                           r[0], r[1], r[2])
        return 0
    nc = _balls_reaching(packed, ccx, i0 * h, (i0 + B) * h, j0 * h, (j0 + B) * h, k0 * h,
                         (k0 + B) * h)
    for b in range(nc):
        cx, cy, cz, inv, qb = ccx[0, b], ccx[1, b], ccx[2, b], ccx[3, b], ccx[4, b]
        for m in range(N):
            d = (i0 + m) * h - cx
            d2x[m] = d * d * inv
            d = (j0 + m) * h - cy
            d2y[m] = d * d * inv
            d = (k0 + m) * h - cz
            d2z[m] = d * d * inv
        if kind == WYVILL:
            _add_wyvill_ball(vals, xy, d2x, d2y, d2z, np.float32(qb))
        else:
            _add_ball_rows(kind, vals, d2x, d2y, d2z, qb)
    return nc


@njit(cache=True, inline="always")
def _row_bits(vals, rowbits, T0):
    """The inside bits of each corner row along x (bit li), so that crossed edges, faces and
    cell cases come from a few bit operations per row instead of a load per corner."""
    N = BRICK + 1
    for row_i in range(N * N):
        bits = 0
        for li in range(N):
            bits |= (1 if vals[row_i * N + li] > T0 else 0) << li
        rowbits[row_i] = bits


@njit(cache=True, inline="always")
def _row_masks(rowbits, masks):
    """The crossed edges of each row (masks[ax, row]: bit a for the edge from corner a of the
    row along ax) and the cells with both signs (masks[3, lj + lk * B]: bit li; a cell is
    uniform when its 8 corners, bits li, li + 1 of its 4 rows, are all in or all out).
    Returns (crossed edges, mixed cells)."""
    B = BRICK
    N = B + 1
    full_b = (1 << B) - 1
    n_cross = 0
    n_mixed = 0
    for cc in range(N):
        for bb in range(N):
            r0 = rowbits[bb + cc * N]
            m = (r0 ^ (r0 >> 1)) & full_b
            masks[0, bb + cc * N] = m
            n_cross += popcount(m)
            if bb < B:
                m = r0 ^ rowbits[bb + 1 + cc * N]
                masks[1, bb + cc * N] = m
                n_cross += popcount(m)
            if cc < B:
                m = r0 ^ rowbits[bb + (cc + 1) * N]
                masks[2, bb + cc * N] = m
                n_cross += popcount(m)
            if bb < B and cc < B:
                r1, r2, r3 = rowbits[bb + 1 + cc * N], rowbits[bb + (cc + 1) * N], rowbits[bb + 1 + (cc + 1) * N]
                all_in = r0 & r1 & r2 & r3
                any_in = r0 | r1 | r2 | r3
                m = ~(all_in & (all_in >> 1)) & (any_in | (any_in >> 1)) & full_b
                masks[3, bb + cc * B] = m
                n_mixed += popcount(m)
    return n_cross, n_mixed


@njit(cache=True, inline="always")
def _lacks_room(verts, tris, centres, nv, nt, ncen, n_new, max_c, max_t):
    """Whether the mesh buffers may lack room for n_new more vertices, max_c centres and max_t
    triangles."""
    return (nv + n_new + max_c > verts.shape[0] or nt + max_t > tris.shape[0]
            or ncen + max_c > centres.shape[0])


@njit(cache=True, inline="always")
def _mixed_faces(rowbits):
    """The brick's faces whose corners have both signs (bit 2 axis + side): a face has both when
    its rows' OR is not all 0 and their AND not all 1. Faces x = 0, B are bits 0, B of every
    row; y = 0, B the rows lj = 0, B; z = 0, B the rows lk = 0, B."""
    B = BRICK
    N = B + 1
    full_n = (1 << N) - 1
    or_x, and_x = 0, full_n
    for row_i in range(N * N):
        or_x |= rowbits[row_i]
        and_x &= rowbits[row_i]
    or_y0, and_y0, or_y1, and_y1 = 0, full_n, 0, full_n
    or_z0, and_z0, or_z1, and_z1 = 0, full_n, 0, full_n
    for u in range(N):
        or_y0 |= rowbits[u * N]
        and_y0 &= rowbits[u * N]
        or_y1 |= rowbits[B + u * N]
        and_y1 &= rowbits[B + u * N]
        or_z0 |= rowbits[u]
        and_z0 &= rowbits[u]
        or_z1 |= rowbits[u + B * N]
        and_z1 &= rowbits[u + B * N]
    return ((1 if (or_x & 1) != 0 and (and_x & 1) == 0 else 0)
            | (2 if (or_x >> B) & 1 != 0 and (and_x >> B) & 1 == 0 else 0)
            | (4 if or_y0 != 0 and and_y0 != full_n else 0)
            | (8 if or_y1 != 0 and and_y1 != full_n else 0)
            | (16 if or_z0 != 0 and and_z0 != full_n else 0)
            | (32 if or_z1 != 0 and and_z1 != full_n else 0))


@njit(cache=True, inline="always")
def _neighbour_record(bkeys, bval, brkey, brec, nrec, ni, nj, nk):
    """The record of brick (ni, nj, nk), queued (a new record at the end) if it is new, or -1
    beyond the key range. Returns (record, records)."""
    B = BRICK
    if not (abs(ni * B) <= COORD_LIMIT and abs(nj * B) <= COORD_LIMIT and abs(nk * B) <= COORD_LIMIT):
        return -1, nrec
    key = pack(ni, nj, nk)
    s = _probe(bkeys, key)
    if bkeys[s] == EMPTY:
        bkeys[s] = key
        bval[s] = nrec
        brkey[nrec] = key
        for m in range(6):
            brec[nrec, m] = -1
        nrec += 1
    return bval[s], nrec


@njit(cache=True, inline="always")
def _link_faces(bkeys, bval, brkey, brec, frec, handoff, rec, I, J, K, mixed_faces, sa, lo_i,
                hi_i, nrec, nh, nf, fhead):
    """Each face of brick record rec whose corners have both signs: the surface leaves the brick
    there, so the neighbour is queued (or handed off, beyond the region's bounds lo_i .. hi_i - 1
    along sa), and the face gets the record of vertex ids shared by both bricks (the
    neighbour's if it has one, else one from the free list or a new one). Returns (records,
    handoffs, face records, first free face record, kept: the faces whose record was made here
    for a neighbour that will read it)."""
    FL = 2 * BRICK * (BRICK - 1)  # face-interior edges of one brick face
    kept = 0
    for fc in range(6):
        if (mixed_faces >> fc) & 1 == 0:
            continue
        ax = fc >> 1
        d = 1 if (fc & 1) else -1
        ni, nj, nk = I + d if ax == 0 else I, J + d if ax == 1 else J, K + d if ax == 2 else K
        nrec_n = -1
        n_along = ni if sa == 0 else (nj if sa == 1 else nk)
        if n_along < lo_i or n_along >= hi_i:
            handoff[nh] = pack(ni, nj, nk)
            nh += 1
        else:
            nrec_n, nrec = _neighbour_record(bkeys, bval, brkey, brec, nrec, ni, nj, nk)
        fr = brec[rec, fc]
        if fr >= 0:
            continue
        if nrec_n >= 0:
            fr = brec[nrec_n, fc ^ 1]
        if fr < 0:
            if fhead >= 0:
                fr = fhead
                fhead = frec[fr, 0]
            else:
                fr = nf
                nf += 1
            for m in range(FL):
                frec[fr, m] = -1
            if nrec_n >= 0:
                kept |= 1 << fc
        brec[rec, fc] = fr
        if nrec_n >= 0:
            brec[nrec_n, fc ^ 1] = fr
    return nrec, nh, nf, fhead, kept


@njit(cache=True, inline="always")
def _free_faces(frec, brec, rec, mixed_faces, kept, fhead):
    """The face records of brick rec that no other brick will read back on the free list (threaded
    through their first slot). Returns the new head."""
    for fc in range(6):
        if (mixed_faces >> fc) & 1 and not (kept >> fc) & 1:
            fr = brec[rec, fc]
            frec[fr, 0] = fhead
            fhead = fr
    return fhead


@njit(cache=True, inline="always")
def _edge_line_vertex(ekeys, eax, eval_, key, ax, vid_new):
    """The vertex of the edge from corner `key` along ax on a line where four bricks meet, from
    the edge-line table, or vid_new entered for it. Returns (vertex id, 1 if entered here)."""
    emask = ekeys.shape[0] - 1
    slot = (home_slot(key, emask) + ax) & emask
    while ekeys[slot] != EMPTY and not (ekeys[slot] == key and eax[slot] == ax):
        slot = (slot + 1) & emask
    if ekeys[slot] != EMPTY:
        return eval_[slot], 0
    ekeys[slot] = key
    eax[slot] = ax
    eval_[slot] = vid_new
    return vid_new, 1


@njit(cache=True, inline="always")
def _face_vertex(frec, brec, rec, ax, f1, f2, p1, p2, along, vid_new):
    """The vertex of an edge inside a face of brick record rec (along ax; p1 on axis f1 and p2 on
    f2 are its local coordinates across it, one of them 0 or B) from the face's record, or
    vid_new entered there."""
    B = BRICK
    if p1 == 0 or p1 == B:
        fc = 2 * f1 + (1 if p1 == B else 0)
        other = p2
    else:
        fc = 2 * f2 + (1 if p2 == B else 0)
        other = p1
    lower_axis = 1 if fc >> 1 == 0 else 0
    fslot = (0 if ax == lower_axis else B * (B - 1)) + along + B * (other - 1)
    fr = brec[rec, fc]
    vid = frec[fr, fslot]
    if vid < 0:
        vid = vid_new
        frec[fr, fslot] = vid
    return vid


@njit(cache=True, inline="always")
def _start_vertex(pp, pend, u, vals, q, ax, gi, gj, gk, h, T0):
    """Row u of the vertex scratch for a new vertex on the edge from corner q (global corner
    (gi, gj, gk)) along ax: its linear-interpolation start (rounded to float32 as stored), the
    bracket of steps along the edge, the edge's axis and whether its lower corner is inside."""
    N = BRICK + 1
    v0 = vals[q]
    v1 = vals[q + (1 if ax == 0 else (N if ax == 1 else N * N))]
    tt = min(1.0, max(0.0, (T0 - v0) / (v1 - v0)))
    sx = np.float32(gi * h)
    sy = np.float32(gj * h)
    sz = np.float32(gk * h)
    if ax == 0:
        sx = np.float32(np.float64(sx) + tt * h)
        pp[P_LO, u] = gi * h - np.float64(sx)
    elif ax == 1:
        sy = np.float32(np.float64(sy) + tt * h)
        pp[P_LO, u] = gj * h - np.float64(sy)
    else:
        sz = np.float32(np.float64(sz) + tt * h)
        pp[P_LO, u] = gk * h - np.float64(sz)
    pp[P_HI, u] = pp[P_LO, u] + h
    pp[P_X, u] = sx
    pp[P_Y, u] = sy
    pp[P_Z, u] = sz
    pend[0, u] = ax
    pend[1, u] = 1 if v0 > T0 else 0


@njit(cache=True, inline="always", error_model="numpy")
def _crossings(fa, ccx, nc, masks, vals, ev, ekeys, eax, eval_, frec, brec, rec, seam, pp, pend, todo,
               verts, norms, i0, j0, k0, b_along, sa, lo_i, hi_i, ne, nv, ns):
    """One pass over the brick's crossed edges (its lowest corner (i0, j0, k0), its face records
    brec[rec, 0:6]): an edge inside the brick gets a new vertex; one inside a face looks its vertex up
    in the face record; one on a line where two faces meet (shared by four bricks) in the
    edge-line table. ev[3 q + ax] gets the vertex id of the edge from corner q along ax (no reset
    is needed: the cells read only crossed edges). New vertices get their ids now (nv + their
    rank) and are refined in chunks of CHUNK (_refine_new_vertices); a new one on the region's
    bounding planes (index lo_i * B or hi_i * B along sa) is listed in `seam`. Returns (edge-line
    edges, vertices, seam entries, field evaluations)."""
    T0, h = fa[FA_T0], fa[FA_H]
    B = BRICK
    N = B + 1
    NN = N * N
    evals = 0
    npend = np.int64(0)
    for ax in range(3):
        for cc in range(B if ax == 2 else N):
            for bb in range(B if ax == 1 else N):
                crossed = masks[ax, bb + cc * N]
                row_q = bb * N + cc * NN
                # the crossed edges of the row, lowest first (no test per bit)
                while crossed != 0:
                    a = trailing_zeros(crossed)
                    crossed &= crossed - 1
                    q = a + row_q
                    # local coordinates across the edge (p1 on axis f1, p2 on f2) and along it
                    if ax == 0:
                        p1, p2, f1, f2, along = bb, cc, 1, 2, a
                    elif ax == 1:
                        p1, p2, f1, f2, along = a, cc, 0, 2, bb
                    else:
                        p1, p2, f1, f2, along = a, bb, 0, 1, cc
                    on1 = p1 == 0 or p1 == B
                    on2 = p2 == 0 or p2 == B
                    vid = nv + npend
                    if on1 and on2:
                        vid, added = _edge_line_vertex(ekeys, eax, eval_,
                                                       pack(i0 + a, j0 + bb, k0 + cc), ax, vid)
                        ne += added
                    elif on1 or on2:
                        vid = _face_vertex(frec, brec, rec, ax, f1, f2, p1, p2, along, vid)
                    ev[3 * q + ax] = vid
                    if vid != nv + npend:
                        continue
                    c_along = a if sa == 0 else (bb if sa == 1 else cc)
                    if ax != sa and ((c_along == 0 and b_along == lo_i)
                                     or (c_along == B and b_along == hi_i - 1)):
                        seam[ns, 0] = pack(i0 + a, j0 + bb, k0 + cc)
                        seam[ns, 1] = ax
                        seam[ns, 2] = vid
                        ns += 1
                    _start_vertex(pp, pend, npend, vals, q, ax, i0 + a, j0 + bb, k0 + cc, h, T0)
                    npend += 1
                    if npend == CHUNK:
                        evals += _refine_new_vertices(fa, ccx, nc, pp, pend, todo, npend,
                                                      verts, norms, nv)
                        nv += npend
                        npend = 0
    # the rest of the new vertices (a full chunk was refined as it filled)
    evals += _refine_new_vertices(fa, ccx, nc, pp, pend, todo, npend, verts, norms, nv)
    return ne, nv + npend, ns, evals


@njit(cache=True, inline="always")
def _brick_triangles(loop_t, eoff, rowbits, masks, ev, lv, verts, norms, tris, centres, nv, nt,
                     ncen, sag_tol, sag_limit):
    """The loops of crossing vertices of the brick's mixed cells as triangles: a fan around a
    new centre vertex (listed in centres, refined later) when the loop bends more than the sag
    tolerance allows (cells.loop_sag, as the cell flood decides), else a fan from the loop's
    first vertex. Returns (vertices, triangles, centres)."""
    B = BRICK
    N = B + 1
    NN = N * N
    for lk in range(B):
        for lj in range(B):
            ra, rb, rc, rd = _cell_rows(rowbits, lj, lk)
            mixed = masks[3, lj + lk * B]
            while mixed != 0:
                li = trailing_zeros(mixed)
                mixed &= mixed - 1
                base3 = 3 * (li + lj * N + lk * NN)
                cube = _cell_case(ra, rb, rc, rd, li)
                pos = 1
                for _lp in range(loop_t[cube, 0]):
                    n = loop_t[cube, pos]
                    for m in range(n):
                        lv[m] = ev[base3 + eoff[loop_t[cube, pos + 1 + m]]]
                    pos += n + 1
                    if n > 3 and sag_tol < 1e30 and loop_sag(verts, norms, lv, 0, n) > sag_limit:
                        cx, cy, cz, mx, my, mz = loop_sums(verts, norms, lv, 0, n)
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
                            nt = fan_around(tris, nt, nv, lv, 0, n)
                            nv += 1
                            continue
                    nt = fan_from_first(tris, nt, lv, 0, n)
    return nv, nt, ncen


@njit(cache=True, error_model="numpy")
def _brick_batch(fa, loop_t, eoff, bkeys, bval, brkey, brec, nrec_in, head_in,
                 frec, nf_in, fhead_in, ekeys, eax, eval_, ne_in, verts, norms, nv_in, tris, nt_in,
                 centres, ncen_in, vals, xy, rowbits, masks, ev, ccx, d2x, d2y, d2z, pend, pp, counters,
                 sa, lo_i, hi_i, handoff, nh_in, seam, ns_in):
    """Process queued bricks until the queue is empty or a buffer could overflow in the next
    brick (the caller grows it). The queue is the brick records from head on: bricks are
    flooded breadth first, in the order they were found; a brick's record keeps its six face
    records and the vertex and triangle rows where it began (columns BR_VERT0, BR_TRI0). Only
    bricks whose index along axis sa (0, 1, 2: x, y, z) is in lo_i .. hi_i - 1 belong to this
    region: a neighbour beyond goes to `handoff` (its key), and each new vertex on an edge in the
    region's bounding planes goes to `seam` (key, axis, vertex id), so two regions can be joined.
    A face record is needed only until both bricks of its face have read it: the second frees it
    onto a list threaded through the records' first slot (head fhead), so face records take the
    flood's front, not the whole surface. Returns (head, n_records, face records used, first
    free face record, n_edge_line_edges, n_verts, n_tris, n_centres, n_handoff, n_seam, and the
    vertices, triangles and centres that the mesh buffers lacked room for, 0 if they did not).
    Arrays are never reassigned here (numba would count references on every iteration)."""
    packed, tkind, h = fa[FA_PACKED], fa[FA_TKIND], fa[FA_H]
    B = BRICK  # a compile-time constant: the loops over a brick's corners unroll
    N3 = (B + 1) ** 3
    head, nrec, nf, fhead, ne, nv, nt, ncen, nh, ns = (head_in, nrec_in, nf_in, fhead_in, ne_in,
                                                       nv_in, nt_in, ncen_in, nh_in, ns_in)
    sag_tol = fa[FA_SAG]
    sag_limit = (8.0 * sag_tol * h) ** 2
    lv = np.empty(12, np.int64)
    corners = 0
    evals = 0
    need_v = need_t = need_c = 0
    todo = np.empty(CHUNK, np.int64)
    bounded = lo_i > -COORD_LIMIT or hi_i < COORD_LIMIT
    while head < nrec:
        if (nrec + 6) * 2 > bkeys.shape[0] or nrec + 6 > brkey.shape[0] or nf + 6 > frec.shape[0] \
                or (ne + 12 * B) * 2 > ekeys.shape[0] \
                or ((nh + 6 > handoff.shape[0] or ns + 2 * B * (B + 1) > seam.shape[0]) and bounded):
            break
        rec = head
        head += 1
        I, J, K = unpack(brkey[rec])
        i0, j0, k0 = I * B, J * B, K * B
        nc = _corner_values(fa, vals, xy, ccx, d2x, d2y, d2z, i0, j0, k0)
        corners += N3
        _row_bits(vals, rowbits, fa[FA_T0])
        n_cross, n_mixed = _row_masks(rowbits, masks)
        # room in the mesh buffers for this brick: a new vertex per crossed edge at most; a
        # cell with both signs has at most 4 loops (centres) and 12 triangles, and as each
        # crossed edge is in at most 4 cells' loops, the loops have at most 4 n_cross vertices
        # in all, so at most n_cross loops of 4 or more (centres) and 4 n_cross triangles. Near
        # the end of a buffer the brick's own loops bound it closer (a growth copies the
        # buffers); if still short, the brick goes back on the queue and the caller grows them
        max_c, max_t = min(4 * n_mixed, n_cross), min(12 * n_mixed, 4 * n_cross)
        if _lacks_room(verts, tris, centres, nv, nt, ncen, n_cross, max_c, max_t):
            max_c, max_t = _loop_bounds(loop_t, rowbits, masks)
            if _lacks_room(verts, tris, centres, nv, nt, ncen, n_cross, max_c, max_t):
                need_v, need_t, need_c = n_cross + max_c, max_t, max_c
                corners -= N3
                head -= 1
                break
        # where this brick's vertices and triangles begin (its triangles are one run: the join
        # of two regions finds through these the triangles that can hold a given vertex)
        brec[rec, BR_VERT0] = nv
        brec[rec, BR_TRI0] = nt
        mixed_faces = _mixed_faces(rowbits)
        nrec, nh, nf, fhead, kept = _link_faces(bkeys, bval, brkey, brec, frec, handoff, rec,
                                                I, J, K, mixed_faces, sa, lo_i, hi_i, nrec, nh,
                                                nf, fhead)
        b_along = I if sa == 0 else (J if sa == 1 else K)  # along the regions' split axis
        ne, nv, ns, ev_ = _crossings(fa, ccx, nc, masks, vals, ev, ekeys, eax, eval_, frec, brec,
                                     rec, seam, pp, pend, todo, verts, norms, i0, j0, k0, b_along,
                                     sa, lo_i, hi_i, ne, nv, ns)
        evals += ev_
        fhead = _free_faces(frec, brec, rec, mixed_faces, kept, fhead)
        first_centre = ncen
        nv, nt, ncen = _brick_triangles(loop_t, eoff, rowbits, masks, ev, lv, verts, norms, tris,
                                        centres, nv, nt, ncen, sag_tol, sag_limit)
        if ncen > first_centre and tkind == KIND_IDENTITY:
            # the brick's centre vertices onto the surface, in one batch; their Newton steps
            # stay within h of their cell, so the candidates are the balls reaching the brick
            # grown by h (ccx is free again)
            nc = _balls_reaching(packed, ccx, i0 * h - h, (i0 + B) * h + h, j0 * h - h,
                                 (j0 + B) * h + h, k0 * h - h, (k0 + B) * h + h)
            for c0 in range(first_centre, ncen, CHUNK):
                evals += _refine_centre_batch(fa, ccx, nc, pp, todo, verts, norms, centres, c0,
                                              min(ncen, c0 + CHUNK))
    counters[N_CORNERS] += corners
    counters[N_EVALS] += evals
    return head, nrec, nf, fhead, ne, nv, nt, ncen, nh, ns, need_v, need_t, need_c


@njit(cache=True, inline="always", error_model="numpy")
def _newton(kind, packed, meta, dims, starts, items, T0, tkind, tparams, h,
            px, py, pz, ux, uy, uz, lo_s, hi_s, sign):
    """Newton steps on f = T0 from p along the unit direction u, kept within [lo_s, hi_s] (m)
    of p (on an edge, a span of h, as a bracket: cells.bracketed_step), until a step is below
    NEWTON_TOL * h (CENTRE_TOL * h off an edge; at most 4 evaluations), the field through the
    culling index (and the transform); off an edge, a point the steps did not bring onto the
    surface goes there along the gradient (cells.project_to_surface). Returns (x, y, z, nx, ny,
    nz, evaluations): the normal is -grad f / |grad f| where Newton converged, else oriented
    towards the outside (sign: +1 when u points from inside to out), as in cells.flood."""
    f = gx = gy = gz = 0.0
    evals = 0
    on_edge = hi_s - lo_s < 1.5 * h  # an edge spans h, a centre's range 2h
    landed = False
    for _it in range(4):
        f, gx, gy, gz = field_grad_world(kind, packed, meta, dims, starts, items, tkind, tparams,
                                         px, py, pz)
        evals += 1
        slope = gx * ux + gy * uy + gz * uz
        lo_s, hi_s, step, stop = newton_step(f - T0, slope, lo_s, hi_s, on_edge, sign > 0.0)
        if stop:
            break
        px += step * ux
        py += step * uy
        pz += step * uz
        lo_s -= step
        hi_s -= step
        if abs(step) < (NEWTON_TOL if on_edge else CENTRE_TOL) * h:
            landed = lands_on_surface(f - T0, slope, step, gx * gx + gy * gy + gz * gz, h)
            break
    px, py, pz, f, gx, gy, gz, reached, ne_ = settle_on_surface(
        kind, packed, meta, dims, starts, items, T0, tkind, tparams, h, px, py, pz, f, gx, gy, gz,
        landed, on_edge)
    evals += ne_
    gl = math.sqrt(gx * gx + gy * gy + gz * gz)
    along = gx * ux + gy * uy + gz * uz
    if gl > 0.0 and (reached or -along * sign >= 0.0):
        return px, py, pz, -gx / gl, -gy / gl, -gz / gl, evals
    if gl > 0.0:
        return px, py, pz, gx / gl, gy / gl, gz / gl, evals
    return px, py, pz, sign * ux, sign * uy, sign * uz, evals


@njit(cache=True, error_model="numpy")
def _refine_centres(fa, verts, norms, centres, n_centres, counters):
    """Centre vertices centres[:n_centres] onto the surface along the unit direction held in
    their normal rows (within h), with their analytic normals."""
    kind, packed, meta, dims, starts, items, T0, tkind, tparams = fa[:9]
    h = fa[FA_H]
    evals = 0
    for c in range(n_centres):
        v = centres[c]
        px, py, pz, nx, ny, nz, ne = _newton(
            kind, packed, meta, dims, starts, items, T0, tkind, tparams, h,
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


@njit(cache=True, inline="always")
def _corner_field(kind, packed, cand, nc, h, i, j, k):
    """The field at grid corner (i, j, k) as _brick_batch computes it (float32, the candidate
    balls cand[:nc] in ball order, the terms summed (d2y + d2z) + d2x), so the seeds see the
    bricks' signs."""
    f = np.float32(0.0)
    for t in range(nc):
        ob = cand[t]
        inv = packed[ob, 3]
        d = i * h - packed[ob, 0]
        d2x = np.float32(d * d * inv)
        d = j * h - packed[ob, 1]
        d2y = np.float32(d * d * inv)
        d = k * h - packed[ob, 2]
        d2z = np.float32(d * d * inv)
        syz = d2y + d2z
        if kind == WYVILL:
            f += np.float32(packed[ob, 4]) * wyvill32(syz + d2x)
        elif syz < 1.0 or kind == BLINN:
            # rounded to float32 after each ball, as the bricks' stores are
            f = np.float32(f + packed[ob, 4] * density(kind, syz + d2x))
    return f


@njit(cache=True)
def _seed_identity(fa, reach, axis):
    """_seed without a transform, and cheaper: a ball whose nearest corner is inside seeds its
    component from the first crossings on the rays along +axis and -axis (0, 1, 2: x, y, z)
    from that corner; only the other balls scan their three whole lines. The field is summed
    with the corner formula of _brick_batch (same float32 terms in the same order, so a seed
    brick's own corners show the same signs). Returns (keys, evaluations)."""
    kind, packed = fa[FA_KIND], fa[FA_PACKED]
    T0 = fa[FA_T0]
    h = fa[FA_H]
    B = BRICK
    nb = packed.shape[0]
    keys = np.full(64, EMPTY, np.int64)
    queue = np.empty(64, np.int64)
    top = np.int64(0)
    evals = 0
    line = np.empty(16, np.float32)
    cand = np.empty(nb, np.int64)
    for b in range(nb):
        cx, cy, cz = packed[b, 0], packed[b, 1], packed[b, 2]
        ci = int(math.floor(cx / h + 0.5))  # the nearest corner: inside any ball wider than h sqrt(3) / 2
        cj = int(math.floor(cy / h + 0.5))
        ck = int(math.floor(cz / h + 0.5))
        # the balls whose support reaches the ray's line through that corner (the others add 0)
        nc = 0
        for ob in range(nb):
            dx, dy, dz = ci * h - packed[ob, 0], cj * h - packed[ob, 1], ck * h - packed[ob, 2]
            if axis == 0:
                across = dy * dy + dz * dz
            elif axis == 1:
                across = dx * dx + dz * dz
            else:
                across = dx * dx + dy * dy
            if across < packed[ob, 5]:
                cand[nc] = ob
                nc += 1
        evals += 1
        if _corner_field(kind, packed, cand, nc, h, ci, cj, ck) > T0:
            # the nearest corner is inside: the first crossing on the ray along +axis from it
            # seeds its component (the field is 0 beyond every support, and T0 > 0), and the
            # first along -axis too, so that both halves of a two-thread split across that
            # axis get seeds
            di, dj, dk = (1 if axis == 0 else 0), (1 if axis == 1 else 0), (1 if axis == 2 else 0)
            for sign in (1, -1):
                i, j, k = ci + sign * di, cj + sign * dj, ck + sign * dk
                steps = 1
                while _corner_field(kind, packed, cand, nc, h, i, j, k) > T0:
                    i, j, k = i + sign * di, j + sign * dj, k + sign * dk
                    steps += 1
                evals += steps
                if sign < 0:  # the crossed edge's lower corner is the outside one
                    i, j, k = i + di, j + dj, k + dk
                keys, queue, top = _add_key(keys, queue, top,
                                            pack((i - di) // B, (j - dj) // B, (k - dk) // B))
            continue
        # else the three whole lines, for components that hold no ball's nearest corner
        n = int(reach[b] / h) + 2
        steps = 2 * n + 1
        if line.shape[0] < steps:
            line = np.empty(2 * steps, np.float32)
        for line_axis in range(3):  # (not `axis`: the next inside ball still rays along that)
            # corners (i, j, k) = c + (s - n) * e_line_axis, s = 0 .. 2n
            i_lo = ci - n if line_axis == 0 else ci
            j_lo = cj - n if line_axis == 1 else cj
            k_lo = ck - n if line_axis == 2 else ck
            for s in range(steps):
                line[s] = 0.0
            for ob in range(nb):
                ox, oy, oz = packed[ob, 0], packed[ob, 1], packed[ob, 2]
                inv = packed[ob, 3]
                qb = packed[ob, 4]
                # distance from the line (the fixed coordinates) against the support
                fx = 0.0 if line_axis == 0 else i_lo * h - ox
                fy = 0.0 if line_axis == 1 else j_lo * h - oy
                fz = 0.0 if line_axis == 2 else k_lo * h - oz
                if (fx * fx + fy * fy + fz * fz) >= packed[ob, 5]:
                    continue
                qf = np.float32(qb)
                # the fixed coordinates' terms once; the term along the line per step
                gx = np.float32(fx * fx * inv)
                gy = np.float32(fy * fy * inv)
                gz = np.float32(fz * fz * inv)
                lo_a = i_lo if line_axis == 0 else (j_lo if line_axis == 1 else k_lo)
                o_a = ox if line_axis == 0 else (oy if line_axis == 1 else oz)
                for s in range(steps):
                    d = (lo_a + s) * h - o_a
                    a2 = np.float32(d * d * inv)
                    if line_axis == 0:
                        syz = gy + gz
                        t = syz + a2
                    elif line_axis == 1:
                        syz = a2 + gz
                        t = syz + gx
                    else:
                        syz = gy + a2
                        t = syz + gx
                    if kind == WYVILL:
                        line[s] += qf * wyvill32(t)
                    elif syz < 1.0 or kind == BLINN:
                        line[s] += qb * density(kind, t)
            evals += steps
            for s in range(1, steps):
                if (line[s] > T0) == (line[s - 1] > T0):
                    continue
                # the brick holding the crossed edge's lower corner
                i = i_lo + (s - 1 if line_axis == 0 else 0)
                j = j_lo + (s - 1 if line_axis == 1 else 0)
                k = k_lo + (s - 1 if line_axis == 2 else 0)
                keys, queue, top = _add_key(keys, queue, top, pack(i // B, j // B, k // B))
    return queue[:top].copy(), evals


@njit(cache=True)
def seed_keys(fa, reach, axis):
    """The seed bricks (keys, each once) of the axis scans through each ball's nearest corner (without a
    transform, the inside balls' rays along `axis`: _seed_identity), and the field evaluations
    they took."""
    if fa[FA_TKIND] == KIND_IDENTITY:
        return _seed_identity(fa, reach, axis)
    return _seed(fa, reach)
