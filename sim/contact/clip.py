"""Cut a droplet mesh at its contact plane and close it with the flat contact disc.

After sinking in, the droplet's metaball sphere reaches below the surface; what is seen (and
what holds the volume of eq. 2.17) is the cap above the plane. `clip_to_cap` keeps the part on
the plane's positive side, cuts the triangles that cross it at their edges, and closes the hole
with a fan of triangles around the centroid of the cut (the contact line is star-shaped about it
for caps and for the deformed droplet footprints), so the mesh stays closed and `Mesh.volume()`
is the cap's volume.
"""
from __future__ import annotations

import numpy as np

from sim.mesh import Mesh


def clip_to_cap(mesh: Mesh, point, normal) -> Mesh:
    """The part of a closed mesh above the plane (point (3,) m, normal (3,) pointing to the kept
    side), closed by a flat disc whose normals face -normal."""
    n = np.asarray(normal, dtype=np.float64)
    n = n / np.linalg.norm(n)
    v = mesh.vertices.astype(np.float64)
    tri = mesh.triangles.astype(np.int64)
    if len(tri) == 0:
        return mesh
    s = (v - np.asarray(point, dtype=np.float64)) @ n
    scale = float(np.abs(v).max()) + 1.0
    s = np.where(np.abs(s) < 1e-9 * scale, 1e-9 * scale, s)  # on the plane counts as above
    above = s > 0.0
    k = above[tri].sum(axis=1)
    if np.all(k == 3):
        return mesh
    if np.all(k == 0):
        return Mesh.empty()
    keep = tri[k == 3]
    crossing = tri[(k == 1) | (k == 2)]
    ck = above[crossing].sum(axis=1)
    # rotate each crossing triangle so that its odd vertex (alone on its side) comes first
    odd_above = ck == 1
    flags = above[crossing]
    odd_pos = np.where(odd_above, np.argmax(flags, axis=1), np.argmin(flags, axis=1))
    order = (odd_pos[:, None] + np.arange(3)[None, :]) % 3
    rot = np.take_along_axis(crossing, order, axis=1)
    a, b, c = rot[:, 0], rot[:, 1], rot[:, 2]
    # unique cut vertices per crossing edge
    edges = np.concatenate([np.stack([a, b], 1), np.stack([c, a], 1)])
    keys = np.sort(edges, axis=1)
    uniq, inverse = np.unique(keys, axis=0, return_inverse=True)
    inverse = inverse.reshape(-1)
    e0, e1 = uniq[:, 0], uniq[:, 1]
    t = (s[e0] / (s[e0] - s[e1]))[:, None]
    cut_v = v[e0] + t * (v[e1] - v[e0])
    nrm = mesh.normals.astype(np.float64)
    cut_n = nrm[e0] + t * (nrm[e1] - nrm[e0])
    cut_n /= np.maximum(np.linalg.norm(cut_n, axis=1, keepdims=True), 1e-30)
    base = len(v)
    m = len(rot)
    ab = base + inverse[:m]
    ca = base + inverse[m:]
    one = odd_above
    two = ~odd_above
    new_tris = [keep,
                np.stack([a[one], ab[one], ca[one]], 1),
                np.stack([ab[two], b[two], c[two]], 1),
                np.stack([ab[two], c[two], ca[two]], 1)]
    # the wall's boundary runs ab -> ca (one above) or ca -> ab (two above); the disc runs back
    seg_from = np.where(one, ca, ab) - base
    seg_to = np.where(one, ab, ca) - base
    cap_base = base + len(uniq)
    center_index = cap_base + len(uniq)
    centroid = cut_v.mean(axis=0)
    centroid -= (centroid - np.asarray(point, dtype=np.float64)) @ n * n
    cap_tris = np.stack([np.full(m, center_index), cap_base + seg_from, cap_base + seg_to], 1)
    all_v = np.concatenate([v, cut_v, cut_v, centroid[None, :]])
    all_n = np.concatenate([nrm, cut_n, np.tile(-n, (len(uniq) + 1, 1))])
    all_t = np.concatenate(new_tris + [cap_tris])
    used = np.zeros(len(all_v), dtype=bool)
    used[all_t.reshape(-1)] = True
    remap = np.cumsum(used) - 1
    return Mesh(all_v[used].astype(np.float32), all_n[used].astype(np.float32), remap[all_t].astype(np.uint32))
