"""Vertex data for the GPU: boxes of the level, merged water meshes, bounding spheres, icospheres."""
from __future__ import annotations

import numpy as np
import pytest

from viewer.geometry import bounding_spheres, box_vertices, icosphere, level_vertices, water_vertices
from viewer.sample_level import resting_drop, sample_level


def test_box_faces_point_outwards_and_cover_the_box():
    scene = sample_level()
    ramp = scene.solid("ramp")
    v = box_vertices(ramp)
    assert v.shape == (36, 10)
    pos, normal = v[:, :3].reshape(12, 3, 3), v[:, 3:6].reshape(12, 3, 3)[:, 0]
    cross = np.cross(pos[:, 1] - pos[:, 0], pos[:, 2] - pos[:, 0])
    assert np.all(np.einsum("ij,ij->i", cross, normal) > 0)  # counter-clockwise seen from outside
    centre_to_face = pos.mean(axis=1) - ramp.center
    assert np.all(np.einsum("ij,ij->i", centre_to_face, normal) > 0)
    tops = v[v[:, 9] == 1.0]
    np.testing.assert_allclose(tops[:, 3:6], np.tile(ramp.top_normal(), (6, 1)), atol=1e-6)
    assert level_vertices(scene).shape == (36 * len(scene.solids), 10)


def test_icosphere_is_closed_with_the_expected_volume():
    m = icosphere(3, radius=2.0, center=(1.0, 0.0, 0.0))
    assert len(m.triangles) == 20 * 4**3
    assert m.volume() == pytest.approx(4 / 3 * np.pi * 8, rel=0.02)
    np.testing.assert_allclose(np.linalg.norm(m.vertices - [1, 0, 0], axis=1), 2.0, rtol=1e-5)


def test_water_vertices_merge_meshes_with_offset_indices_and_spheres_match_a_reference():
    a, b = icosphere(1, 0.5), resting_drop(np.array([3.0, 1.0, 0.0]), 0.2, subdivisions=2)
    empty = type(a)(np.zeros((0, 3), np.float32), np.zeros((0, 3), np.float32), np.zeros((0, 3), np.uint32))
    verts, tris = water_vertices([("a", a), ("none", empty), ("b", b)])
    assert verts.shape == (len(a.vertices) + len(b.vertices), 6)
    np.testing.assert_array_equal(verts[tris[len(a.triangles):]][..., :3], b.vertices[b.triangles])
    np.testing.assert_array_equal(verts[tris[: len(a.triangles)]][..., 3:], a.normals[a.triangles])
    spheres = bounding_spheres([a, empty, b])
    for row, m in zip(spheres, (a, b)):
        lo, hi = m.vertices.min(axis=0), m.vertices.max(axis=0)
        np.testing.assert_allclose(row[:3], (lo + hi) / 2, atol=1e-6)
        assert row[3] == pytest.approx((hi - lo).max() / 2, abs=1e-6)
