"""Binary little-endian PLY with per-vertex normals: writer and a strict reader (for tests)."""
from __future__ import annotations

from pathlib import Path

import numpy as np

from sim.mesh import Mesh

_VERTEX = np.dtype([("x", "<f4"), ("y", "<f4"), ("z", "<f4"), ("nx", "<f4"), ("ny", "<f4"), ("nz", "<f4")])
_FACE = np.dtype([("n", "u1"), ("v", "<u4", (3,))])


def write_ply(path, mesh: Mesh, comment: str = "droplet-rig mesh") -> Path:
    """Write the mesh as binary little-endian PLY (float xyz + normals, uchar/uint faces)."""
    path = Path(path)
    header = (
        "ply\nformat binary_little_endian 1.0\n"
        f"comment {comment}\n"
        f"element vertex {len(mesh.vertices)}\n"
        "property float x\nproperty float y\nproperty float z\n"
        "property float nx\nproperty float ny\nproperty float nz\n"
        f"element face {len(mesh.triangles)}\n"
        "property list uchar uint vertex_indices\nend_header\n"
    )
    verts = np.empty(len(mesh.vertices), _VERTEX)
    for a, name in enumerate("xyz"):
        verts[name] = mesh.vertices[:, a]
        verts["n" + name] = mesh.normals[:, a]
    faces = np.empty(len(mesh.triangles), _FACE)
    faces["n"] = 3
    faces["v"] = mesh.triangles
    with open(path, "wb") as f:
        f.write(header.encode("ascii"))
        f.write(verts.tobytes())
        f.write(faces.tobytes())
    return path


def read_ply(path) -> Mesh:
    """Read a PLY written by write_ply (exactly that layout); ValueError naming the byte offset."""
    data = Path(path).read_bytes()
    end = data.find(b"end_header\n")
    if not data.startswith(b"ply\n") or end < 0:
        raise ValueError(f"{path}: byte 0: not a PLY file")
    lines = data[:end].decode("ascii").splitlines()
    counts = {}
    for line in lines:
        parts = line.split()
        if parts[:1] == ["format"] and parts[1] != "binary_little_endian":
            raise ValueError(f"{path}: byte 4: format {parts[1]} not supported")
        if parts[:1] == ["element"]:
            counts[parts[1]] = int(parts[2])
    offset = end + len(b"end_header\n")
    nv, nf = counts.get("vertex", 0), counts.get("face", 0)
    need = offset + nv * _VERTEX.itemsize + nf * _FACE.itemsize
    if len(data) != need:
        raise ValueError(f"{path}: byte {len(data)}: expected {need} bytes for {nv} vertices, {nf} faces")
    verts = np.frombuffer(data, _VERTEX, nv, offset)
    faces = np.frombuffer(data, _FACE, nf, offset + nv * _VERTEX.itemsize)
    if nf and not np.all(faces["n"] == 3):
        bad = int(np.argmax(faces["n"] != 3))
        raise ValueError(f"{path}: byte {offset + nv * _VERTEX.itemsize + bad * _FACE.itemsize}: face is not a triangle")
    v = np.column_stack([verts["x"], verts["y"], verts["z"]]).astype(np.float32)
    n = np.column_stack([verts["nx"], verts["ny"], verts["nz"]]).astype(np.float32)
    return Mesh(v, n, np.ascontiguousarray(faces["v"], dtype=np.uint32).reshape(-1, 3))
