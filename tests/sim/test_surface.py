"""sim.surface.extract, every method (METHODS: the brick flood "marching" and the octree over the
cell flood) through the same checks: sphere accuracy, closed outward meshes, volume against an
independent fine-grid estimate, transforms, random configurations; and each flood kernel
against a NumPy full-grid marching-cubes count."""
from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st

from sim.fields import Balls
from sim.fields.reference import field_reference
from sim.surface import PointTransform, extract, extract_with_stats
from sim.surface.regions import extract_bricks
from tests.helpers.surface import (
    BENT_LOOP,
    R_SURFACE,
    WORKLOADS,
    assert_closed,
    cell_flood_mesh,
    full_grid_counts,
    inside_radius,
    one_ball,
    reference_volume,
    twenty_balls,
    two_balls,
    vertex_face_normal_agreement,
)

# "bricks" is an alias of "marching": the same code, so it is not run again
METHODS = ["marching", "octree"]


@pytest.mark.parametrize("method", METHODS)
@pytest.mark.parametrize("h, tolerance", [(0.075, 0.01), (0.02, 0.002)])
def test_sphere_area_and_volume(method, h, tolerance):
    mesh = extract(one_ball(), h, method=method)
    area, volume = 4 * math.pi * R_SURFACE**2, 4 / 3 * math.pi * R_SURFACE**3
    assert abs(mesh.area() / area - 1) < tolerance
    assert abs(mesh.volume() / volume - 1) < tolerance
    assert_closed(mesh)
    # vertices on the true surface, normals radial and outward
    r = np.linalg.norm(mesh.vertices - one_ball().centers[0], axis=1)
    assert np.abs(r - R_SURFACE).max() < 1e-4
    radial = (mesh.vertices - one_ball().centers[0]) / r[:, None]
    assert np.einsum("ij,ij->i", radial, mesh.normals).min() > 0.9999


@pytest.mark.slow
@pytest.mark.parametrize("method", METHODS)
@pytest.mark.parametrize("workload, h", [("two_balls", 0.05), ("twenty_balls", 0.05), ("twenty_balls", 0.03)])
def test_several_balls_volume_against_fine_grid_and_watertight(method, workload, h):
    mesh = extract(WORKLOADS[workload](), h, method=method)
    assert_closed(mesh)
    assert abs(mesh.volume() / reference_volume(workload) - 1) < 0.005
    assert vertex_face_normal_agreement(mesh).min() > 0.5


@pytest.mark.parametrize("method", METHODS)
def test_separate_components_are_all_found(method):
    balls = Balls(np.array([[0.0, 0, 0], [3.0, 0, 0], [0, 5.0, 1.0]]), np.array([1.0, 0.6, 1.2]), np.ones(3))
    mesh = extract(balls, 0.05, method=method)
    assert_closed(mesh)
    expected = sum(4 / 3 * math.pi * (0.5 * r) ** 3 for r in balls.radii)
    assert abs(mesh.volume() / expected - 1) < 0.01


def test_small_sphere_between_the_grid_lines_is_found():
    """A sphere of inside radius 0.123 > h sqrt(3) / 2 (h = 0.13) whose centre is 0.09 from the
    grid lines through the corner below it in y and z: the seeds scan through the nearest
    corner, which is inside (hypothesis found the lower corner's lines missing it). The brick
    flood's seeds (the octree needs none)."""
    radius, q = np.array([1.125]), np.array([0.67578125])
    balls = Balls(np.array([[1.0, 1.0, 1.0]]), radius, q, density="wyvill", threshold=0.65625)
    alone = Balls(np.zeros((1, 3)), radius, q, density="wyvill", threshold=0.65625)
    assert inside_radius(alone) > 0.13 * math.sqrt(3) / 2
    mesh = extract(balls, 0.13)
    assert_closed(mesh)
    assert len(mesh.triangles) > 0


@pytest.mark.slow
def test_octree_agrees_with_marching_and_is_closed():
    for balls in (one_ball(), two_balls(), twenty_balls()):
        march = extract(balls, 0.03)
        for depth in (6, 7):
            tree = extract(balls, None, method="octree", max_depth=depth)
            assert_closed(tree)
            assert abs(tree.volume() / march.volume() - 1) < 0.01


def test_octree_depth_from_cube_size():
    mesh, stats = extract_with_stats(one_ball(), 0.05, method="octree")
    assert abs(mesh.volume() / (4 / 3 * math.pi * R_SURFACE**3) - 1) < 0.01
    assert stats.field_evals > 0


@pytest.mark.parametrize("method", METHODS)
def test_affine_transform_gives_the_ellipsoid_with_transformed_normals(method):
    # T(p) = A p: the surface |A p| = 1/2 is an ellipsoid with semi-axes 1/4, 1/2, 2/3.
    A = np.diag([2.0, 1.0, 0.75])
    mesh = extract(Balls(np.zeros((1, 3)), np.ones(1), np.ones(1)), 0.02, method=method,
                   transform=PointTransform.affine(A))
    assert_closed(mesh)
    axes = 0.5 / np.diag(A)
    assert abs(mesh.volume() / (4 / 3 * math.pi * np.prod(axes)) - 1) < 0.003
    v = mesh.vertices.astype(np.float64)
    assert np.abs(np.linalg.norm(v @ A.T, axis=1) - 0.5).max() < 1e-4
    expected = v / axes**2
    expected /= np.linalg.norm(expected, axis=1)[:, None]
    assert np.einsum("ij,ij->i", expected, mesh.normals).min() > 0.9999


@pytest.mark.parametrize("method", METHODS)
def test_affine_offset_moves_the_surface(method):
    mesh = extract(one_ball((0.0, 0.0, 0.0)), 0.05, method=method,
                   transform=PointTransform.affine(np.eye(3), (-1.5, 0.25, 0.0)))
    centre = (mesh.vertices.max(axis=0) + mesh.vertices.min(axis=0)) / 2
    assert np.allclose(centre, [1.5, -0.25, 0.0], atol=1e-3)


@pytest.mark.parametrize("flood", ["bricks", "cells"])
def test_kernel_matches_numpy_full_grid_marching_cubes(flood):
    """Without centre vertices, the triangle count of each crossed cell is fixed by its case, and
    the vertex count is the number of crossing edges: both from a NumPy pass over a full grid,
    for the brick flood and for the cell flood (the octree's) on the same grid."""
    balls, h = two_balls(), 0.05
    if flood == "bricks":
        mesh, _ = extract_bricks(balls, h, None, balls.support_radii(), sag_tolerance=1e40)
    else:
        mesh = cell_flood_mesh(balls, h, sag_tolerance=1e40)
    crossings, triangles = full_grid_counts(balls, h, [np.arange(-25, 40), np.arange(-25, 26),
                                                       np.arange(-25, 26)])
    assert len(mesh.vertices) == crossings
    assert len(mesh.triangles) == triangles
    f = field_reference(balls, mesh.vertices.astype(np.float64))
    assert np.abs(f - balls.threshold).max() < 1e-5


@pytest.mark.parametrize("method", METHODS)
def test_empty_and_invalid_inputs(method):
    empty = Balls(np.zeros((0, 3)), np.zeros(0), np.zeros(0))
    assert len(extract(empty, 0.1, method=method).triangles) == 0
    faint = Balls(np.zeros((1, 3)), np.ones(1), np.array([0.3]))  # never reaches T0 = 0.5
    assert len(extract(faint, 0.1, method=method).triangles) == 0
    with pytest.raises(ValueError, match="cube size"):
        extract(one_ball(), 0.0, method=method)
    with pytest.raises(ValueError, match="method"):
        extract(one_ball(), 0.1, method="pages")  # the former cell-flood method is gone
    if method == "marching":
        with pytest.raises(ValueError, match="too small"):
            extract(Balls(np.array([[1e5, 0, 0]]), np.ones(1), np.ones(1)), 0.01)


def test_tables_orient_every_case_outward():
    from sim.surface import tables

    corner = lambda c: np.array([c & 1, (c >> 1) & 1, c >> 2], float)
    for case in range(1, 255):
        row = tables.LOOP_TABLE[case]
        pos = 1
        for _ in range(row[0]):
            loop = row[pos + 1:pos + 1 + row[pos]]
            pos += row[pos] + 1
            pts = []
            out = np.zeros(3)
            for e in loop:
                a, b = tables.edge_corners(int(e))
                pts.append(0.5 * (corner(a) + corner(b)))
                inner, outer = (a, b) if (case >> a) & 1 else (b, a)
                out += corner(outer) - corner(inner)
            pts = np.array(pts)
            area = sum(np.cross(pts[m] - pts[0], pts[m + 1] - pts[0]) for m in range(1, len(pts) - 1))
            assert np.dot(area, out) > 0, (case, loop)


@pytest.mark.parametrize("method", METHODS)
@pytest.mark.parametrize("transformed", [False, True])
def test_a_strongly_bent_loop_gets_its_centre_on_the_surface(method, transformed):
    """BENT_LOOP (found by hypothesis): a coarse Blinn surface where one loop's centre vertex,
    moved along the loop's mean normal, stays about h from the surface; it goes there along the
    gradient instead, in every method and through a transform (there the field is at T(p))."""
    centers, radii, q, density, threshold, h = BENT_LOOP
    balls = Balls(np.array(centers), np.array(radii), np.array(q), density=density, threshold=threshold)
    transform = PointTransform.affine(np.diag([1.05, 0.97, 1.0]), (0.01, 0.0, 0.0)) if transformed else None
    mesh = extract(balls, h, method=method, transform=transform)
    points = mesh.vertices.astype(np.float64)
    if transformed:
        points = transform.apply(points)[0]
    assert np.abs(field_reference(balls, points) - threshold).max() < 0.01


ball_sets = st.integers(1, 6).flatmap(lambda n: st.tuples(
    st.lists(st.tuples(*[st.floats(-1.2, 1.2)] * 3), min_size=n, max_size=n),
    st.lists(st.floats(0.5, 1.5), min_size=n, max_size=n),
    st.lists(st.floats(0.6, 2.0), min_size=n, max_size=n),
    st.sampled_from(["wyvill", "murakami", "nishimura", "blinn"]),
    st.floats(0.3, 0.9),
    st.sampled_from([0.05, 0.08, 0.13, 0.2]),
))


@pytest.mark.parametrize("method", METHODS)
@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(ball_sets)
# found by hypothesis: a bent loop's centre vertex that Newton along the loop's mean normal
# left 0.07 off in field value (now projected along the gradient)
@pytest.mark.slow
@example(BENT_LOOP)
def test_random_configurations_are_closed_with_outward_normals(method, config):
    centers, radii, q, density, threshold, h = config
    balls = Balls(np.array(centers), np.array(radii), np.array(q), density=density, threshold=threshold)
    mesh = extract(balls, h, method=method)
    if len(mesh.triangles) == 0:
        # Empty only when no ball's own inside region is large enough to hold a grid corner
        # (densities are non-negative, so the union's inside contains each ball's): a sphere of
        # radius above h*sqrt(3)/2 always does.
        for c, R, qi in zip(centers, radii, q):
            alone = Balls(np.zeros((1, 3)), np.array([R]), np.array([qi]), density=density, threshold=threshold)
            assert inside_radius(alone) <= h * math.sqrt(3) / 2, (c, R, qi)
        return
    assert_closed(mesh)
    assert mesh.volume() > 0
    agreement = vertex_face_normal_agreement(mesh)
    # Nishimura as printed jumps at R/3; with T0 > 2/3 that makes a shell thinner than a cube,
    # which no cube size above it resolves, so only its closedness is checked
    if density != "nishimura":
        assert np.mean(agreement > 0) > 0.99
        if method == "marching":
            # the brick corner values (dense per-brick float32 sums) decide the same signs as
            # the reference, and the vertices sit on its surface
            f = field_reference(balls, mesh.vertices.astype(np.float64))
            assert np.abs(f - threshold).max() < 0.05


def test_sub_cube_lens_vertex_normals_agree_with_faces():
    """Found by hypothesis: four Murakami balls none of which is inside alone (q < T0) overlap
    in a lens about one cube thick. On one octree edge the field rises, then falls through T0
    (f - T0 = +0.0007 at the inside corner, +0.0012 midway, -0.0019 at the outside one): plain
    Newton clamped to the edge stalled near the inside corner, close to the lens's far side,
    and took that side's normal (2 of 100 vertex normals opposed their faces). The bracketed
    step keeps a crossing of the edge's sense in reach and finds it."""
    centers = [(0.0, 0.0, 0.75), (0.0, 0.6015625, 0.0), (0.0, 0.22563808994255297, 0.0), (0.75, 0.0, 0.0)]
    balls = Balls(np.array(centers), np.full(4, 0.5), np.array([0.75, 0.609375, 0.6015625, 0.75]),
                  density="murakami", threshold=0.875)
    mesh = extract(balls, 0.05, method="octree")
    assert_closed(mesh)
    assert mesh.volume() > 0
    assert np.mean(vertex_face_normal_agreement(mesh) > 0) > 0.99


def test_bracketed_step_finds_the_crossing_of_the_edge_s_own_sense():
    """The lens edge's profile as a cubic along the edge (t in cubes, inside at t = 0): from the
    linear-interpolation start, where the field still rises, the safeguarded steps end on the
    crossing where it falls through T0, not beyond the bracket."""
    from sim.surface.cells import bracketed_step

    df = lambda t: 0.0007 + 0.003 * t - 0.0023 * t**2 - 0.0033 * t**3  # f - T0
    slope = lambda t: 0.003 - 0.0046 * t - 0.0099 * t**2
    root = 0.7911  # the one crossing on [0, 1]
    assert abs(df(root)) < 1e-6
    t = 0.0007 / (0.0007 + 0.0019)
    lo, hi = -t, 1.0 - t
    for _ in range(4):
        lo, hi, step = bracketed_step(df(t), slope(t), lo, hi, True)
        assert lo <= step <= hi
        t, lo, hi = t + step, lo - step, hi - step
    assert abs(t - root) < 0.05
    assert slope(t) < 0.0
