"""The thesis's octree (section 2.1.2): the root cube spans the balls' supports; a cube is split
into 8 while it may hold surface, down to the maximum depth.

"May hold surface" is decided with bounds, not samples: for each ball the distance from its
centre to the cube's bounding sphere (mapped through the transform, radius scaled by the
Jacobian's norm) ranges over [d_min, d_max], so its density lies between f(d_max) and f(d_min)
(sim.fields.density.density_bounds); the cube is skipped when the summed bounds stay on one side
of T0. Cubes at the maximum depth that may hold surface are the leaves; each is handed to the
cell code (sim.surface.cells.flood), which triangulates it with shared, refined vertices.

Cracks: every leaf lies at the same (maximum) depth, so leaves on the surface form one uniform
grid and neighbouring leaves share their faces' corners and edge vertices exactly: no cracks and
no T-junctions (coarser cubes are only ever empty space). The flood also crosses into any face
neighbour the surface enters, so even a leaf the bounds missed could not leave a hole.
Memory: the traversal keeps a stack of at most 7 * depth + 1 cubes; the corner pages grow with
the surface only.
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit

from sim.fields.cull import cell_of
from sim.fields.density import density_bounds
from sim.surface.args import FA_H, FA_OX, FA_OY, FA_OZ
from sim.surface.cells import flood, push
from sim.surface.transform import KIND_IDENTITY, apply

FLOOD_BATCH = 256


def root_cube(lo: np.ndarray, hi: np.ndarray, cube_size: float | None, max_depth: int | None):
    """Root cube (origin (3,), side m) around the box lo..hi and the depth to use: max_depth, or
    the smallest depth whose cubes are at most cube_size."""
    size = float(np.max(hi - lo)) * 1.0001
    centre = 0.5 * (lo + hi)
    origin = centre - 0.5 * size
    if max_depth is None:
        depth = max(0, int(math.ceil(math.log2(size / cube_size))))
        if depth > 16:
            raise ValueError(f"cube size {cube_size} needs octree depth {depth} (> 16)")
    else:
        depth = int(max_depth)
    return origin, size, depth


@njit(cache=True)
def _may_hold_surface(fa, cx, cy, cz, radius):
    """Whether the sphere (world centre, radius m) may contain points on both sides of T0."""
    kind, packed, meta, dims, starts, items, T0, tkind, tparams = fa[:9]
    x, y, z = cx, cy, cz
    rad = radius
    if tkind != KIND_IDENTITY:
        r = apply(tkind, tparams, cx, cy, cz)
        x, y, z = r[0], r[1], r[2]
        fro = 0.0
        for m in range(9):
            fro += r[3 + m] * r[3 + m]
        rad = radius * math.sqrt(fro)
    lo = 0.0
    hi = 0.0
    use_index = rad <= meta[5]
    cell = cell_of(meta, dims, x, y, z) if use_index else -1
    if use_index and cell < 0:
        return False  # no ball reaches this far: the field is 0 < T0 throughout
    n = starts[cell + 1] - starts[cell] if use_index else packed.shape[0]
    for t in range(n):
        b = items[starts[cell] + t] if use_index else t
        dx = x - packed[b, 0]
        dy = y - packed[b, 1]
        dz = z - packed[b, 2]
        d = math.sqrt(dx * dx + dy * dy + dz * dz)
        dmax = d + rad
        if (d - rad) ** 2 >= packed[b, 5] and d > rad:
            continue
        dmin = max(0.0, d - rad)
        inv = packed[b, 3]
        flo, fhi = density_bounds(kind, dmin * dmin * inv, dmax * dmax * inv)
        lo += packed[b, 4] * flo
        hi += packed[b, 4] * fhi
    return lo <= T0 < hi


@njit(cache=True)
def _traverse(fa, depth, nodes, state, leaves):
    """Continue the depth-first traversal (node stack `nodes`, its height in state[0]) until the
    stack is empty or `leaves` is full; returns how many leaf cells were written."""
    ox, oy, oz, h = fa[FA_OX], fa[FA_OY], fa[FA_OZ], fa[FA_H]
    top = state[0]
    n = 0
    while top > 0 and n < leaves.shape[0]:
        top -= 1
        level, i, j, k = nodes[top, 0], nodes[top, 1], nodes[top, 2], nodes[top, 3]
        side = (1 << (depth - level)) * h
        cx = ox + (i + 0.5) * side
        cy = oy + (j + 0.5) * side
        cz = oz + (k + 0.5) * side
        if not _may_hold_surface(fa, cx, cy, cz, 0.5 * math.sqrt(3.0) * side):
            continue
        if level == depth:
            leaves[n, 0] = i
            leaves[n, 1] = j
            leaves[n, 2] = k
            n += 1
            continue
        for c in range(8):
            nodes[top, 0] = level + 1
            nodes[top, 1] = 2 * i + (c & 1)
            nodes[top, 2] = 2 * j + ((c >> 1) & 1)
            nodes[top, 3] = 2 * k + (c >> 2)
            top += 1
    state[0] = top
    return n


@njit(cache=True)
def octree_extract(ws, fa, loop_t, edge_t, face_m, depth):
    """Traverse the octree down to `depth`, triangulating the surface leaves; returns ws.
    Leaves are handed to the flood in batches (the traversal itself never touches ws)."""
    nodes = np.zeros((7 * depth + 8, 4), np.int64)  # level, i, j, k (in cubes of that level)
    state = np.ones(1, np.int64)  # the root is on the stack
    leaves = np.empty((FLOOD_BATCH, 3), np.int64)
    while state[0] > 0:
        n = _traverse(fa, depth, nodes, state, leaves)
        for m in range(n):
            ws = push(ws, leaves[m, 0], leaves[m, 1], leaves[m, 2])
        ws = flood(ws, fa, loop_t, edge_t, face_m)
    return ws
