"""Marching-cubes case tables, generated from first principles (not copied).

Numbering: corner c has offsets (c & 1, c >> 1 & 1, c >> 2 & 1); edge e runs along axis e // 4
from its lower corner; face f = 2 * axis + side. A corner is inside when its value exceeds T0.

Ambiguous faces (two inside corners on one diagonal, two outside on the other) are always
resolved by the same fixed rule: the inside corners are separated (each gets its own segment).
The rule depends only on the face's four signs, so the two cubes sharing a face draw the same
segments there, which makes the extracted surface watertight. Each cube's segments are chained
into closed loops on the cube boundary and every loop becomes a triangle fan (a disc), oriented
so that triangles are counter-clockwise seen from outside (the normal points to lower values).
"""
from __future__ import annotations

import numpy as np


def _other_axes(axis: int) -> tuple[int, int]:
    return [(1, 2), (0, 2), (0, 1)][axis]


def edge_corners(e: int) -> tuple[int, int]:
    """Lower and upper corner of edge e."""
    axis, r = divmod(e, 4)
    u, v = _other_axes(axis)
    lower = ((r & 1) << u) | ((r >> 1) << v)
    return lower, lower | (1 << axis)


def _edge_between(a: int, b: int) -> int:
    lo, hi = min(a, b), max(a, b)
    for e in range(12):
        if edge_corners(e) == (lo, hi):
            return e
    raise ValueError((a, b))


def face_corners_ccw(f: int) -> list[int]:
    """The face's four corners, counter-clockwise seen from outside the cube."""
    axis, side = divmod(f, 2)
    u, v = (axis + 1) % 3, (axis + 2) % 3  # right-handed: e_u x e_v = e_axis
    ring = [(0, 0), (1, 0), (1, 1), (0, 1)]
    corners = [(side << axis) | (a << u) | (b << v) for a, b in ring]
    return corners if side == 1 else corners[::-1]


def _loops(case: int) -> list[list[int]]:
    inside = [(case >> c) & 1 for c in range(8)]
    nxt: dict[int, int] = {}
    for f in range(6):
        w = face_corners_ccw(f)
        ins = [inside[c] for c in w]
        if all(ins) or not any(ins):
            continue
        for k in range(4):
            # each run of inside corners w[a..b]: segment from its exit crossing to its entry
            if ins[k] and not ins[(k + 1) % 4]:
                b = k
                a = k
                while ins[(a - 1) % 4]:
                    a = (a - 1) % 4
                exit_edge = _edge_between(w[b], w[(b + 1) % 4])
                entry_edge = _edge_between(w[(a - 1) % 4], w[a])
                assert exit_edge not in nxt
                nxt[exit_edge] = entry_edge
    loops = []
    todo = dict(nxt)
    while todo:
        start, cur = next(iter(todo.items()))
        loop = [start]
        del todo[start]
        while cur != start:
            loop.append(cur)
            cur = todo.pop(cur)
        loops.append(loop)
    return loops


_FLIP = False


def _corner_pos(c: int) -> np.ndarray:
    return np.array([c & 1, (c >> 1) & 1, (c >> 2) & 1], dtype=float)


def build_tables() -> tuple[np.ndarray, np.ndarray]:
    """TRI (256, MAXT * 3) int8 edge indices of each case's triangles (-1 padded), NTRI (256,)."""
    per_case = []
    flip = None
    for case in range(256):
        tris = []
        for loop in _loops(case):
            for k in range(1, len(loop) - 1):
                tris.append((loop[0], loop[k], loop[k + 1]))
        per_case.append(tris)
    # Orientation: decide once from case 1 (corner 0 inside) that normals point away from it.
    (a, b, c), = per_case[1]

    def mid(e):
        return 0.5 * (_corner_pos(edge_corners(e)[0]) + _corner_pos(edge_corners(e)[1]))

    n = np.cross(mid(b) - mid(a), mid(c) - mid(a))
    flip = float(np.dot(n, np.ones(3))) < 0
    global _FLIP
    _FLIP = flip
    if flip:
        per_case = [[(t[0], t[2], t[1]) for t in tris] for tris in per_case]
    maxt = max(len(t) for t in per_case)
    tri = -np.ones((256, maxt * 3), np.int8)
    ntri = np.zeros(256, np.int8)
    for case, tris in enumerate(per_case):
        ntri[case] = len(tris)
        for k, t in enumerate(tris):
            tri[case, 3 * k:3 * k + 3] = t
    return tri, ntri


def build_loop_table() -> np.ndarray:
    """LOOPS (256, 17) int8 per case: number of loops, then for each loop its length and its
    edges in order (oriented like TRI_TABLE); the kernel triangulates each loop itself."""
    _, _ = build_tables()
    out = np.zeros((256, 17), np.int8)
    for case in range(256):
        loops = _loops(case)
        if _FLIP:
            loops = [[lp[0]] + lp[1:][::-1] for lp in loops]
        row = [len(loops)]
        for lp in loops:
            row += [len(lp)] + lp
        out[case, :len(row)] = row
    return out


def build_edge_table() -> np.ndarray:
    """EDGE (12, 2) int8: lower corner and axis of each edge."""
    out = np.zeros((12, 2), np.int8)
    for e in range(12):
        out[e] = (edge_corners(e)[0], e // 4)
    return out


def build_face_masks() -> np.ndarray:
    """FACE (6,) int32 bit masks of the corners on each face f = 2 * axis + side."""
    out = np.zeros(6, np.int32)
    for f in range(6):
        for c in face_corners_ccw(f):
            out[f] |= 1 << c
    return out


TRI_TABLE, NTRI_TABLE = build_tables()
LOOP_TABLE = build_loop_table()
EDGE_TABLE = build_edge_table()
FACE_MASKS = build_face_masks()
