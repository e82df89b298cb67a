"""The brick flood of sim.surface.bricks and its regions (sim.surface.regions) beyond the checks
that test_surface.py runs for every method: agreement with the cell flood (same grid, same case
table: same vertices and triangles), two threads against one, the split, the hand-over and the
join, the seeds, buffer growth, the surface estimate, and the vertex batch against the NumPy
reference."""
from __future__ import annotations

import math

import numpy as np
import pytest

from sim.fields import Balls
from sim.fields.reference import field_reference
from sim.surface import KIND_YU, PointTransform, extract, extract_with_stats, regions, tables
from tests.helpers.surface import (
    R_SURFACE,
    assert_closed,
    cell_flood_mesh,
    one_ball,
    triangle_keys,
    twenty_balls,
    two_balls,
    vertex_face_normal_agreement,
)


@pytest.mark.parametrize("make, h", [(one_ball, 0.1), (one_ball, 0.03), (two_balls, 0.05),
                                     (twenty_balls, 0.1), (twenty_balls, 0.05)])
def test_same_mesh_as_the_cell_flood(make, h):
    """Same grid, case table and vertex rules: the same crossings and triangles, up to order."""
    balls = make()
    a, b = extract(balls, h), cell_flood_mesh(balls, h)
    assert len(a.vertices) == len(b.vertices) and len(a.triangles) == len(b.triangles)
    key = lambda v: np.round(v.astype(np.float64) / 1e-6).astype(np.int64)
    ka, kb = key(a.vertices), key(b.vertices)
    order_a, order_b = np.lexsort(ka.T), np.lexsort(kb.T)
    assert np.abs(a.vertices[order_a] - b.vertices[order_b]).max() < 1e-5
    assert np.abs(a.normals[order_a] - b.normals[order_b]).max() < 1e-4
    assert a.volume() == pytest.approx(b.volume(), rel=1e-9)


def test_no_culling_grid_is_built_without_a_transform():
    """The brick flood culls by its own candidate lists: for 20 balls it takes the one-cell
    index (sim.fields.cull.BallIndex.whole), which costs no grid, and counts it in its memory."""
    balls = twenty_balls()
    mesh, stats = extract_with_stats(balls, 0.1)
    assert "index" not in balls._cache and len(mesh.triangles) > 0
    idx = balls.whole_index()
    assert idx.starts.shape[0] == 2 and stats.work_bytes > idx.starts.nbytes + idx.items.nbytes


def test_yu_transform_matches_the_cell_flood():
    from sim.shape import surface_frame, yu_params

    balls = Balls(np.array([[0.2, 0.0, 0.1], [0.5, 0.1, 0.1]]), np.array([1.0, 0.8]), np.ones(2))
    params = yu_params(np.array([0.3, 0.05, 0.1]), surface_frame([0, 0, 1], [1, 0.5, 0]), 0.6, math.radians(40))
    t = PointTransform(KIND_YU, params)
    a = extract(balls, 0.04, transform=t)
    b = cell_flood_mesh(balls, 0.04, transform=t)
    assert_closed(a)
    assert len(a.triangles) == len(b.triangles) and len(a.vertices) == len(b.vertices)
    assert a.volume() == pytest.approx(b.volume(), rel=1e-9)
    assert np.mean(vertex_face_normal_agreement(a) > 0) > 0.99
    # the normals are J^T grad f of the deformed field: the same as the cell flood's
    key = lambda v: np.round(v.astype(np.float64) / 1e-6).astype(np.int64)
    order_a, order_b = np.lexsort(key(a.vertices).T), np.lexsort(key(b.vertices).T)
    assert np.abs(a.normals[order_a] - b.normals[order_b]).max() < 1e-4


@pytest.mark.slow
@pytest.mark.parametrize("make, h, transform", [
    (one_ball, 0.03, None), (two_balls, 0.05, None), (twenty_balls, 0.05, None),
    (twenty_balls, 0.1, PointTransform.affine(np.diag([1.3, 0.8, 1.1]), (0.2, -0.1, 0.0)))])
def test_two_threads_give_the_same_mesh_as_one(make, h, transform):
    """Two regions flooded by two threads and joined at the plane between them: the same
    vertices (bit for bit), normals and triangles as one thread, and closed across the join."""
    balls = make()
    one = extract(balls, h, transform=transform, threads=1)
    two = extract(balls, h, transform=transform, threads=2)
    assert_closed(two)
    assert len(two.vertices) == len(one.vertices) and len(two.triangles) == len(one.triangles)
    assert triangle_keys(two) == triangle_keys(one)
    order_one = np.lexsort(one.vertices.T)
    order_two = np.lexsort(two.vertices.T)
    assert np.array_equal(one.normals[order_one], two.normals[order_two])
    with pytest.raises(ValueError, match="threads"):
        extract(balls, h, threads=3)


@pytest.mark.slow
def test_regions_hand_over_bricks_the_other_region_has_no_seed_for():
    """With seeds on one side only (the bricks of a one-thread flood on that side), the other
    region is reached through the bricks handed over at the plane between them (rounds until
    neither has one left), and the mesh is complete."""
    from sim.surface import api, bricks

    balls, h, B = twenty_balls(), 0.05, bricks.BRICK
    reach = balls.support_radii()
    reference = extract(balls, h, threads=1)
    fa = api.field_args(balls, None, (0.0, 0.0, 0.0), h)
    est = regions.surface_cells(fa)
    seeds, _ = bricks.seed_keys(fa, reach, 0)
    one = regions.flood_region(fa, tables.LOOP_TABLE, tables.EDGE_TABLE,
                               regions.new_region(fa, est, *regions.mesh_buffers(fa, est), 0, 0, 0),
                               seeds, 0, -regions.FAR, regions.FAR)
    found = one[regions.ST_BRKEY][:one[regions.ST_CNT][regions.N_RECORDS]]  # every brick crossed
    split = int(np.floor(np.median(balls.centers[:, 0]) / (B * h) + 0.5))
    brick_i = (found >> 42) - (1 << 20)
    for kept in (found[brick_i < split], found[brick_i >= split]):
        assert len(kept) > 0
        mesh = _two_regions(fa, reach, est, seeds=kept, split=split, check_regions=True)
        assert_closed(mesh)
        assert triangle_keys(mesh) == triangle_keys(reference)


def _two_regions(fa, reach, est, rows=None, check_regions=False, **kw):
    """The two-thread extraction step by step (brick_extract_kernel's plan, _flood_two), with
    the shared buffers' vertex rows split at `rows` (vertices, triangles) instead of the plan's
    when given."""
    from sim.mesh import Mesh
    _, verts, norms, tris, plan = regions.brick_extract_kernel(
        fa, reach, tables.LOOP_TABLE, tables.EDGE_TABLE, est, 0)
    if rows is not None:
        plan = plan.copy()
        plan[regions.PLAN_V_SPLIT], plan[regions.PLAN_T_SPLIT] = rows
    v, n, t, _, bricks = regions._flood_two(fa, reach, est, plan, verts, norms, tris, **kw)
    if check_regions:
        assert min(bricks) > 0  # both regions found bricks
    return Mesh(v, n, t)


@pytest.mark.slow
def test_two_regions_join_in_their_shared_buffers_or_in_their_own():
    """Region 1 writes into the shared buffers' top rows and its part moves down at the join;
    a region whose rows run short grows buffers of its own and the join copies from or into
    them: the same triangles every way, and the plan splits the buffers near the surface's
    own split (each region gets its share within 15%)."""
    from sim.surface import api

    balls, h = twenty_balls(), 0.05
    reach = balls.support_radii()
    fa = api.field_args(balls, None, (0.0, 0.0, 0.0), h)
    est = regions.surface_cells(fa)
    reference = triangle_keys(extract(balls, h, threads=1))
    _, verts, _, tris, plan = regions.brick_extract_kernel(fa, reach, tables.LOOP_TABLE,
                                                           tables.EDGE_TABLE, est, 0)
    nv, nt = len(verts), len(tris)
    for rows in (None, (1, 2), (nv - 1, nt - 2), (0, 0), (nv, nt)):
        mesh = _two_regions(fa, reach, est, rows=rows)
        assert_closed(mesh)
        assert triangle_keys(mesh) == reference, rows
    ones = extract(balls, h, threads=1)
    axis, split, share = regions.split_plane(fa)
    below = (ones.vertices[:, axis] < split * regions.BRICK * h).mean()
    assert abs(share - below) < 0.15 and abs(plan[regions.PLAN_V_SPLIT] / nv - share) < 1e-3 and plan[regions.PLAN_AXIS] == axis


@pytest.mark.slow
@pytest.mark.parametrize("make, h", [(twenty_balls, 0.05), (two_balls, 0.03)])
def test_regions_split_along_each_axis_give_the_one_thread_mesh(make, h):
    """Two regions cut across x, y or z (at the brick plane nearest the balls' median): the
    same triangles as one thread, closed across the plane."""
    from sim.surface import api

    balls = make()
    reach = balls.support_radii()
    fa = api.field_args(balls, None, (0.0, 0.0, 0.0), h)
    est = regions.surface_cells(fa)
    reference = triangle_keys(extract(balls, h, threads=1))
    for axis in range(3):
        split = int(np.floor(np.median(balls.centers[:, axis]) / (regions.BRICK * h) + 0.5))
        mesh = _two_regions(fa, reach, est, split=split, axis=axis)
        assert_closed(mesh)
        assert triangle_keys(mesh) == reference, axis


@pytest.mark.parametrize("centres", [
    [[-3, 0, 0], [-1, 0, 0], [1, 0, 0], [3, 0, 0]],
    [[-3, 0, 0], [-1, 0, 0], [1, 0, 0]],
    [[0.0, 1.0, 0.5]],
    None,
])
def test_split_plane_halves_the_estimated_surface(centres):
    """The split (axis, brick plane) puts about half of the estimated surface below it, and
    about that share of the mesh's vertices; four balls in a row along x split between the
    middle two, on x (one half exactly; x first on a tie)."""
    from sim.surface import api

    h = 0.05
    balls = twenty_balls() if centres is None else Balls(
        np.array(centres, float), np.ones(len(centres)), np.ones(len(centres)))
    axis, split, share = regions.split_plane(api.field_args(balls, None, (0.0, 0.0, 0.0), h))
    below = (extract(balls, h, threads=1).vertices[:, axis] < split * regions.BRICK * h).mean()
    assert 0.35 < share < 0.65 and abs(below - share) < 0.1
    if centres is not None and len(centres) == 4:  # a plane in the gap between the middle two
        assert (axis, share) == (0, 0.5) and abs(split * regions.BRICK * h) < 0.5


def _two_thread_triangles(balls, h, queue):
    queue.put(len(extract(balls, h, threads=2).triangles))


def test_a_forked_child_makes_its_own_worker():
    """After the parent has used its worker thread, a forked child (which has no such thread)
    extracts with two threads all the same."""
    import multiprocessing

    balls = twenty_balls()
    expected = len(extract(balls, 0.1, threads=2).triangles)
    ctx = multiprocessing.get_context("fork")
    queue = ctx.Queue()
    child = ctx.Process(target=_two_thread_triangles, args=(balls, 0.1, queue))
    child.start()
    got = queue.get(timeout=120)
    child.join(timeout=60)
    assert child.exitcode == 0 and got == expected


def test_the_worker_hands_back_errors_and_serves_one_caller_at_a_time():
    """An exception in the worker's job (or in the job taken back from it) is raised in the
    caller, and the worker serves the next; a second caller while it is busy runs both jobs
    itself; two Python threads
    extracting with two threads at once get the meshes one thread gives."""
    import threading

    from sim.surface import threads

    def fail():
        raise RuntimeError("worker job failed")

    with pytest.raises(RuntimeError, match="worker job failed"):
        threads.both((int, ("1",)), (fail, ()))
    assert threads.both((int, ("1",)), (int, ("2",))) == (1, 2)
    worker = threads._worker()
    release = threading.Lock()
    release.acquire()
    while not worker.start(release.acquire, ()):  # a job taken back above frees it once it wakes
        threading.Event().wait(0.001)
    try:
        assert threads.both((int, ("3",)), (int, ("4",))) == (3, 4)  # ran here, worker busy
    finally:
        release.release()
        worker.wait()
    balls = twenty_balls()
    reference = triangle_keys(extract(balls, 0.05, threads=1))
    got = [None, None]

    def run(slot):
        got[slot] = triangle_keys(extract(balls, 0.05, threads=2))

    callers = [threading.Thread(target=run, args=(slot,)) for slot in (0, 1)]
    for caller in callers:
        caller.start()
    for caller in callers:
        caller.join()
    assert got == [reference, reference]


@pytest.mark.parametrize("kind", ["wyvill", "blinn", "murakami", "nishimura"])
def test_field_batch_matches_the_numpy_reference(kind):
    """The vertex batch's field and gradient (summed over the candidate columns) against
    sim.fields.reference at random points, some outside every support."""
    from sim.fields.reference import gradient_reference
    from sim.surface.bricks import _field_batch

    rng = np.random.default_rng(3)
    balls = Balls(rng.uniform(-0.5, 0.5, (5, 3)), rng.uniform(0.5, 1.0, 5), rng.uniform(0.5, 1.5, 5),
                  density=kind)
    pts = rng.uniform(-2.0, 2.0, (300, 3))
    ccx = np.ascontiguousarray(balls.packed().T)
    f, gx, gy, gz = (np.empty(len(pts)) for _ in range(4))
    x, y, z = (np.ascontiguousarray(pts[:, a]) for a in range(3))
    _field_batch(int(balls.kind), ccx, len(balls), x, y, z, f, gx, gy, gz, len(pts))
    np.testing.assert_allclose(f, field_reference(balls, pts), rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(np.column_stack([gx, gy, gz]), gradient_reference(balls, pts),
                               rtol=1e-10, atol=1e-10)


@pytest.mark.parametrize("h, most", [(0.2, 1.3), (0.1, 1.15)])
def test_centre_vertices_reach_the_surface_by_their_own_newton_steps(h, most):
    """At coarse cube sizes many loops get a centre vertex; Newton along the loop's mean normal
    puts it on the surface, and a last step that lands there (not one cut short) counts as
    reached, without the gradient projection's further evaluations: 1.22 and 1.09 field
    evaluations per vertex beyond the corners at h = 0.2 and 0.1 (a check on the field before
    the last step sent most centres to the projection: 1.61 and 1.31). The vertices are on
    the sphere all the same."""
    from sim.surface import extract_with_stats

    balls = one_ball()
    mesh, stats = extract_with_stats(balls, h, threads=1)
    assert (stats.field_evals - stats.corners) / len(mesh.vertices) <= most
    r = np.linalg.norm(mesh.vertices - balls.centers[0], axis=1)
    assert np.abs(r - R_SURFACE).max() < 1e-4


def test_mesh_buffers_grown_mid_flood_give_the_same_mesh():
    """Started with the smallest buffers (an estimate of 1 cell), the flood stops whenever a
    brick lacks room, grows them and goes on: the same mesh as with the usual estimate."""
    from sim.surface import api

    balls, h = twenty_balls(), 0.05
    reach = balls.support_radii()
    fa = api.field_args(balls, None, (0.0, 0.0, 0.0), h)
    est = regions.surface_cells(fa)
    a = regions.brick_extract_kernel(fa, reach, tables.LOOP_TABLE, tables.EDGE_TABLE, est, regions.FAR)
    b = regions.brick_extract_kernel(fa, reach, tables.LOOP_TABLE, tables.EDGE_TABLE, 1, regions.FAR)
    for x, y in zip(a[1:4], b[1:4]):
        np.testing.assert_array_equal(x, y)
    assert b[4][regions.N_TRIS] == a[4][regions.N_TRIS] > 0


def test_surface_cells_estimates_the_union_of_the_iso_spheres():
    """The buffer-sizing estimate: one Wyvill ball (q = 1, T0 = 1/2, iso radius R / 2 exactly)
    gives 4 pi (R / 2)^2 / h^2; a ball wholly inside another adds nothing; two balls 0.8 apart give
    the union of their spheres (two spheres less two caps of height 0.1) within the sampling
    error."""
    from sim.surface import api

    h = 0.05
    def cells(centres, radii):
        balls = Balls(np.array(centres, float), np.array(radii, float), np.ones(len(radii)))
        return regions.surface_cells(api.field_args(balls, None, (0.0, 0.0, 0.0), h))

    assert abs(cells([[0, 0, 0]], [1.0]) - 4 * math.pi * 0.5**2 / h**2) <= 1
    assert abs(cells([[0, 0, 0], [0.1, 0, 0]], [2.0, 0.5]) - 4 * math.pi * 1.0**2 / h**2) <= 1
    union = 2 * (math.pi - 2 * math.pi * 0.5 * 0.1) / h**2
    assert abs(cells([[0, 0, 0], [0.8, 0, 0]], [1.0, 1.0]) - union) < 0.05 * union


@pytest.mark.parametrize("axis", [0, 1, 2])
def test_inside_balls_seed_along_the_requested_axis_after_an_outside_one(axis):
    """seed_keys(fa, reach, axis) without a transform: a ball whose nearest grid corner is
    inside seeds from the first crossings on the rays along +axis and -axis from it, so that
    both halves of a two-thread split across that axis get seeds. A ball before it whose
    nearest corner is outside (here one too faint to reach T0) scans its three whole lines; that
    scan once reused the `axis` parameter as its loop variable, and every later ball seeded
    along z whatever axis was asked."""
    from sim.surface import api, bricks

    h = 0.05
    balls = Balls(np.array([[5.0, 0.0, 0.0], [0.013, -0.021, 0.034]]), np.ones(2), np.array([0.3, 1.0]))
    fa = api.field_args(balls, None, (0.0, 0.0, 0.0), h)
    keys, _ = bricks.seed_keys(fa, balls.support_radii(), axis)
    got = np.column_stack([((keys >> s) & 0x1FFFFF) - (1 << 20) for s in (42, 21, 0)])
    # the sphere of radius 0.5 about the second ball crosses the rays at +-10 corners: bricks 1, -2
    assert sorted(got[:, axis].tolist()) == [-2, 1]
    assert not np.delete(got, axis, axis=1).any()


def test_a_job_the_worker_has_not_begun_is_taken_back():
    """A worker that has not begun its job (here held before its loop) gives it back to the
    caller, which runs it itself; the worker, once it wakes, frees itself for the next job."""
    import threading

    from sim.surface import threads

    gate = threading.Event()

    class Held(threads._Worker):
        def _loop(self):
            gate.wait()
            super()._loop()

    worker = Held()
    assert worker.start(int, ("5",))
    assert worker.take_back()
    assert not worker.start(int, ("6",))  # busy until it has seen the job taken back
    gate.set()
    for _ in range(10_000):
        if worker.start(int, ("7",)):
            break
        threading.Event().wait(0.001)
    else:
        raise AssertionError("the worker never freed itself")
    if not worker.take_back():  # else not begun yet: the caller's, as above
        assert worker.wait() == 7
