"""The Mesh contract between surface extraction, the viewer and the exporters."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

_F32, _U32 = np.dtype(np.float32), np.dtype(np.uint32)


@dataclass(frozen=True)
class Mesh:
    """Indexed triangle mesh: vertices shared between triangles, counter-clockwise from outside.

    vertices: float32 (N, 3) positions in scene units; normals: float32 (N, 3) unit outward
    normals; triangles: uint32 (M, 3) vertex indices.
    """

    vertices: np.ndarray
    normals: np.ndarray
    triangles: np.ndarray

    def __post_init__(self) -> None:
        for name, a, dtype in (("vertices", self.vertices, _F32), ("normals", self.normals, _F32),
                               ("triangles", self.triangles, _U32)):
            # dtype objects compare faster than a dtype against a scalar type (every frame)
            if a.dtype != dtype or a.ndim != 2 or a.shape[1] != 3:
                raise ValueError(f"Mesh.{name} must be {dtype.name} (n, 3), got {a.dtype} {a.shape}")
        if len(self.normals) != len(self.vertices):
            raise ValueError("Mesh.normals must have one row per vertex")

    @classmethod
    def of_checked(cls, vertices: np.ndarray, normals: np.ndarray, triangles: np.ndarray) -> Mesh:
        """A Mesh of arrays whose types are known to meet the contract (a numba kernel's typed
        float32 / uint32 (n, 3) output), without __post_init__'s checks (~3 us, every frame)."""
        mesh = object.__new__(cls)
        object.__setattr__(mesh, "vertices", vertices)
        object.__setattr__(mesh, "normals", normals)
        object.__setattr__(mesh, "triangles", triangles)
        return mesh

    @staticmethod
    def empty() -> Mesh:
        """A mesh with no vertices and no triangles."""
        return Mesh(np.zeros((0, 3), np.float32), np.zeros((0, 3), np.float32), np.zeros((0, 3), np.uint32))

    def area(self) -> float:
        """Total surface area (scene units squared), computed in float64."""
        v = self.vertices.astype(np.float64)[self.triangles]
        return float(0.5 * np.linalg.norm(np.cross(v[:, 1] - v[:, 0], v[:, 2] - v[:, 0]), axis=1).sum())

    def volume(self) -> float:
        """Enclosed signed volume (scene units cubed) by the divergence theorem; positive if outward."""
        v = self.vertices.astype(np.float64)[self.triangles]
        return float(np.einsum("ij,ij->i", v[:, 0], np.cross(v[:, 1], v[:, 2])).sum() / 6.0)
