"""sim.fields: each numba kernel against its plain NumPy reference (thesis equations 1.1-1.5)."""
from __future__ import annotations

import math

import numpy as np
import pytest

from sim.fields import DENSITY_CODES, Balls, field, field_and_gradient, gradient
from sim.fields.cull import BallIndex
from sim.fields.density import density, density_bounds, density_ds, support_factor
from sim.fields.reference import density_derivative_reference, density_reference, field_reference, gradient_reference

KINDS = sorted(DENSITY_CODES)


def random_balls(rng, n, kind, spread=2.0):
    return Balls(rng.uniform(-spread, spread, (n, 3)), rng.uniform(0.4, 1.6, n), rng.uniform(0.3, 2.0, n),
                 density=kind, threshold=0.5)


@pytest.mark.parametrize("kind", KINDS)
def test_density_kernel_matches_reference_in_r(kind):
    R = 1.3
    r = np.linspace(0.0, 3.0 * R, 2001)
    r = r[np.abs(r - R / 3) > 1e-9]  # Nishimura's jump: compare off the discontinuity
    code = DENSITY_CODES[kind]
    f = np.array([density(code, (x / R) ** 2) for x in r])
    fd = np.array([density_ds(code, (x / R) ** 2) for x in r])
    assert np.allclose(f, density_reference(kind, r, R), atol=1e-12)
    assert np.allclose(fd[:, 0], f, atol=0)
    # chain rule: df/dr = df/ds * 2 r / R^2
    assert np.allclose(fd[:, 1] * 2 * r / R**2, density_derivative_reference(kind, r, R), atol=1e-12)


def test_thesis_values():
    # Wyvill and Murakami give 1 at the centre, 0 at R; Wyvill is exactly 1/2 at R/2.
    w, m, n = DENSITY_CODES["wyvill"], DENSITY_CODES["murakami"], DENSITY_CODES["nishimura"]
    assert density(w, 0.0) == 1.0 and density(w, 1.0) == 0.0
    assert density(w, 0.25) == pytest.approx(0.5, abs=1e-15)
    assert density(m, 0.0) == 1.0 and density(m, 1.0) == 0.0
    # Nishimura (1985): 1 - 3 s inside R/3, 3/2 (1 - r/R)^2 outside: 2/3 on both sides of R/3
    assert density(n, 1 / 9) == pytest.approx(2 / 3)
    assert density(n, 1 / 9 + 1e-12) == pytest.approx(2 / 3)
    # as the thesis prints it (kept under its own name): 3/2 (1 - s) outside, a jump 2/3 -> 4/3
    p = DENSITY_CODES["nishimura_printed"]
    assert density(p, 1 / 9) == pytest.approx(2 / 3)
    assert density(p, 1 / 9 + 1e-12) == pytest.approx(4 / 3)
    assert support_factor(DENSITY_CODES["blinn"]) == pytest.approx(math.sqrt(math.log(1e6) / (4 * math.log(2))))


@pytest.mark.parametrize("kind", KINDS)
def test_density_bounds_contain_sampled_values(kind):
    code = DENSITY_CODES[kind]
    rng = np.random.default_rng(3)
    for _ in range(200):
        a, b = np.sort(rng.uniform(0, 1.3, 2))
        lo, hi = density_bounds(code, a, b)
        samples = [density(code, s) for s in np.linspace(a, b, 50)]
        assert lo <= min(samples) + 1e-12 and max(samples) <= hi + 1e-12


@pytest.mark.parametrize("kind", KINDS)
def test_field_and_gradient_kernels_match_reference(kind):
    rng = np.random.default_rng(DENSITY_CODES[kind])
    balls = random_balls(rng, 25, kind)
    pts = rng.uniform(-4.5, 4.5, (4000, 3))
    f, g = field_and_gradient(balls, pts)
    assert np.allclose(f, field_reference(balls, pts), atol=1e-12)
    assert np.allclose(g, gradient_reference(balls, pts), atol=1e-11)
    assert np.array_equal(field(balls, pts), f)
    assert np.array_equal(gradient(balls, pts), g)
    assert (f > 0).mean() > 0.05  # the sample reaches into the balls


def test_gradient_matches_finite_differences():
    rng = np.random.default_rng(11)
    balls = random_balls(rng, 6, "wyvill", spread=0.7)
    pts = rng.uniform(-1, 1, (300, 3))
    g = gradient(balls, pts)
    eps = 1e-6
    for a in range(3):
        d = np.zeros(3)
        d[a] = eps
        fd = (field(balls, pts + d) - field(balls, pts - d)) / (2 * eps)
        assert np.allclose(g[:, a], fd, atol=1e-6)


def test_ball_index_lists_every_ball_reaching_each_cell():
    rng = np.random.default_rng(5)
    balls = random_balls(rng, 30, "wyvill", spread=3.0)
    idx = BallIndex.build(balls)
    ox, oy, oz, inv, cell, margin = idx.meta
    nx, ny, nz = idx.dims
    support = balls.support_radii()
    for c in rng.choice(nx * ny * nz, 300, replace=False):
        ix, iy, iz = c // (ny * nz), (c // nz) % ny, c % nz
        lo = np.array([ox + ix * cell, oy + iy * cell, oz + iz * cell])
        nearest = np.clip(balls.centers, lo, lo + cell)
        dist = np.linalg.norm(balls.centers - nearest, axis=1)
        expected = set(np.nonzero(dist <= support + margin)[0])
        got = set(idx.items[idx.starts[c]:idx.starts[c + 1]].tolist())
        assert got == expected


@pytest.mark.parametrize("kind", KINDS)
@pytest.mark.parametrize("n", [1, 3, 30])
def test_one_cell_index_gives_the_grid_field_bit_for_bit(kind, n):
    """BallIndex.whole (every ball in one cell) and build's grid sum the same balls in the same
    order wherever a ball reaches; outside both, the field is 0."""
    from sim.fields.kernels import field_gradient_points

    rng = np.random.default_rng(11 + n)
    balls = random_balls(rng, n, kind, spread=2.0)
    pts = rng.uniform(-5.0, 5.0, (4000, 3))
    grid, one = BallIndex.build(balls), BallIndex.whole(balls)
    assert one.starts.tolist() == [0, n] and one.items.tolist() == list(range(n))
    got = [field_gradient_points(balls.kind, balls.packed(), i.meta, i.dims, i.starts, i.items, pts)
           for i in (grid, one)]
    np.testing.assert_array_equal(got[0][0], got[1][0])
    np.testing.assert_array_equal(got[0][1], got[1][1])
    assert 0 < np.count_nonzero(got[0][0]) < len(pts)
    # a few balls get the one-cell index, many the grid
    assert balls.index().starts.shape[0] == (2 if n <= 8 else grid.starts.shape[0])


def test_points_outside_every_support_give_zero():
    balls = Balls(np.zeros((1, 3)), np.ones(1), np.ones(1))
    f, g = field_and_gradient(balls, np.array([[5.0, 0, 0], [0, -1.0001, 0], [0, 0, 100.0]]))
    assert np.all(f == 0) and np.all(g == 0)


@pytest.mark.parametrize("bad, message", [
    (dict(radii=[0.0]), "radii must be positive"),
    (dict(q=[-1.0]), "q must not be negative"),
    (dict(density="gauss"), "density must be one of"),
    (dict(threshold=0.0), "threshold must be positive"),
    (dict(centers=[[np.nan, 0, 0]]), "finite"),
])
def test_balls_reject_bad_parameters(bad, message):
    kw = dict(centers=[[0.0, 0, 0]], radii=[1.0], q=[1.0], density="wyvill", threshold=0.5)
    kw.update(bad)
    with pytest.raises(ValueError, match=message):
        Balls(**kw)


def test_kernel_cache_stamp_is_recorded_and_stable():
    from sim.fields.kernel_cache import drop_stale_kernel_caches, sources_stamp

    drop_stale_kernel_caches()
    assert drop_stale_kernel_caches() is False  # nothing changed since: caches kept
    stamp = sources_stamp()
    for source in ("cells.py", "density.py", "yu_transform.py", "kernel.py", "physics_kernel.py"):
        assert source in stamp, source


# --- issue 16: the four densities are continuous, monotone and vanish at their support --------
SMOOTH_KINDS = ["blinn", "murakami", "nishimura", "wyvill"]


@pytest.mark.slow
@pytest.mark.parametrize("kind", SMOOTH_KINDS)
def test_density_continuous_in_value_and_slope(kind):
    """No jump in f or df/dr anywhere in [0, support]: differences over a fine grid in r stay
    within what the largest slope and curvature allow (fails on the printed Nishimura's jump)."""
    code = DENSITY_CODES[kind]
    r = np.linspace(0.0, support_factor(code), 200_001)
    dr = r[1] - r[0]
    f = np.array([density(code, x * x) for x in r])
    d = np.array([density_ds(code, x * x)[1] * 2.0 * x for x in r])  # df/dr, R = 1
    assert np.max(np.abs(np.diff(f))) < 3.0 * dr * np.max(np.abs(d)) + 1e-12
    assert np.max(np.abs(np.diff(d))) < 1e-3  # slope continuous (curvature bounded by 12 for all four)


@pytest.mark.parametrize("kind", SMOOTH_KINDS)
def test_density_monotone_and_supported(kind):
    """f falls from f(0) = 1 monotonically to 0 at the support radius and is 0 beyond it."""
    code = DENSITY_CODES[kind]
    sup = support_factor(code)
    r = np.linspace(0.0, sup, 20_001)
    f = np.array([density(code, x * x) for x in r])
    assert f[0] == pytest.approx(1.0)
    assert np.all(np.diff(f) <= 1e-15)
    assert f[-1] <= 1e-6 + 1e-12
    beyond = np.linspace(sup * (1 + 1e-9), 3.0 * sup, 100)
    assert all(density(code, x * x) == 0.0 and density_ds(code, x * x) == (0.0, 0.0) for x in beyond)


def test_nishimura_original_branch_meets_inner_with_slope():
    n = DENSITY_CODES["nishimura"]
    s0 = 1.0 / 9.0
    f_in, d_in = density_ds(n, s0)
    f_out, d_out = density_ds(n, s0 + 1e-12)
    assert f_out == pytest.approx(f_in, abs=1e-10) and d_out == pytest.approx(d_in, abs=1e-8)
    assert density_ds(n, 1.0 - 1e-12)[1] == pytest.approx(0.0, abs=1e-5)  # flat where it ends


def test_printed_nishimura_is_not_monotone():
    p = DENSITY_CODES["nishimura_printed"]
    assert density(p, 1 / 9 + 1e-9) > density(p, 1 / 9)
