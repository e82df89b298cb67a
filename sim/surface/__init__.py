"""Surface extraction of metaball fields into a `sim.mesh.Mesh`.

`extract(balls, cube_size, method="marching" | "octree", max_depth=None, transform=None,
threads=None)`:
- "marching" (alias "bricks"): surface-following marching cubes on the grid h * (i, j, k),
  flooding over bricks of 8^3 cells that hold surface, each brick's corners evaluated densely
  with only the balls that reach it (sim.surface.bricks), on one thread or two
  (sim.surface.regions);
- "octree": the thesis's octree (sim.surface.octree): a cube is split while it may hold surface,
  down to max_depth; the leaves on the surface, all at the finest depth, are triangulated by the
  cell-by-cell flood of sim.surface.cells, so there are no cracks between levels.
Both methods share vertices between triangles, place them on the true surface (Newton on the
analytic field), take normals from the analytic gradient, and give closed, outward (CCW) meshes.
"""
from __future__ import annotations

from sim.surface.api import ExtractStats, extract, extract_with_stats, warm
from sim.surface.transform import KIND_AFFINE, KIND_IDENTITY, KIND_YU, PointTransform

__all__ = ["extract", "extract_with_stats", "ExtractStats", "warm", "PointTransform",
           "KIND_IDENTITY", "KIND_AFFINE", "KIND_YU"]
