"""The least-squares quintic B-spline of controller/bspline.py against scipy and closed forms."""

import math

import numpy as np
import pytest
from scipy.interpolate import make_lsq_spline

from wmr_ismc.controller import bspline


def test_fit_matches_scipys_least_squares_spline_with_its_derivatives():
    rng = np.random.default_rng(3)
    ts = np.sort(rng.uniform(0.0, 17.0, 400))
    ys = np.sin(0.7 * ts) + 0.2 * ts + rng.normal(0.0, 0.01, ts.size)
    t_start, h, (pieces,) = bspline.fit(list(ts), [list(ys)], time_scale=1.3)
    intervals = len(pieces)
    assert intervals == round((ts[-1] - ts[0]) / 1.3)
    reference = make_lsq_spline(ts, ys, np.array(bspline.clamped_knots(ts[0], ts[-1], intervals)), k=5)
    for t in np.linspace(ts[0], ts[-1], 301):
        mine = bspline.evaluate(pieces, t_start, h, t)
        assert mine == pytest.approx([float(reference(t, nu=k)) for k in range(4)], rel=1e-8, abs=1e-9)


def test_a_quintic_polynomial_is_reproduced_exactly_with_its_derivatives():
    # a quintic lies in the spline space, so least squares returns it whatever the sampling
    c = (0.3, -1.0, 0.5, 0.2, -0.03, 0.001)
    ts = [0.37 * i ** 1.1 for i in range(60)]
    ys = [sum(ck * t ** k for k, ck in enumerate(c)) for t in ts]
    t_start, h, (pieces,) = bspline.fit(ts, [ys], time_scale=2.0)
    for t in np.linspace(ts[0], ts[-1], 50):
        y = sum(ck * t ** k for k, ck in enumerate(c))
        dy = sum(k * ck * t ** (k - 1) for k, ck in enumerate(c) if k >= 1)
        ddy = sum(k * (k - 1) * ck * t ** (k - 2) for k, ck in enumerate(c) if k >= 2)
        dddy = sum(k * (k - 1) * (k - 2) * ck * t ** (k - 3) for k, ck in enumerate(c) if k >= 3)
        assert bspline.evaluate(pieces, t_start, h, t) == pytest.approx((y, dy, ddy, dddy), rel=1e-8, abs=1e-8)


def test_basis_is_a_partition_of_unity_and_its_derivatives_sum_to_zero():
    knots = bspline.clamped_knots(0.0, 10.0, 7)
    for t in np.linspace(0.0, 9.999, 37):
        j = bspline.interval_of(t, 0.0, 10.0 / 7, 7)
        ders = bspline.basis_derivatives(knots, j + bspline.DEGREE, t, bspline.DEGREE, 3)
        assert ders[0] == pytest.approx(bspline.basis_values(knots, j + bspline.DEGREE, t, bspline.DEGREE), abs=1e-15)
        assert sum(ders[0]) == pytest.approx(1.0, abs=1e-13)
        assert min(ders[0]) >= 0.0
        for k in (1, 2, 3):
            assert sum(ders[k]) == pytest.approx(0.0, abs=1e-9)


def test_banded_cholesky_solves_like_a_dense_solver():
    rng = np.random.default_rng(5)
    size, bandwidth = 12, 3
    m = rng.normal(size=(size, size))
    dense = m @ m.T + size * np.eye(size)
    dense[np.abs(np.subtract.outer(range(size), range(size))) > bandwidth] = 0.0
    dense += 2 * size * np.eye(size)  # still positive definite after cutting the band
    band = [[dense[i, i + d] if i + d < size else 0.0 for d in range(bandwidth + 1)] for i in range(size)]
    rhs = rng.normal(size=size)
    x = bspline.banded_solve(bspline.banded_cholesky(band, bandwidth), bandwidth, list(rhs))
    assert x == pytest.approx(np.linalg.solve(dense, rhs), rel=1e-12, abs=1e-12)


def test_a_singular_system_is_refused():
    with pytest.raises(ValueError, match="singular at coefficient 1"):
        bspline.banded_cholesky([[1.0, 1.0], [1.0, 0.0], [1.0, 0.0]], 1)


def test_the_ends_keep_the_paths_own_curvature():
    # a natural spline forces x'' = y'' = 0 at the ends, i.e. w_d = 0 there; the fit does not
    ts = [0.01 * i for i in range(2001)]
    xs, ys = [2 * math.cos(0.3 * t) for t in ts], [2 * math.sin(0.3 * t) for t in ts]
    t_start, h, (px, py) = bspline.fit(ts, [xs, ys], time_scale=2.0)
    for t in (0.0, 20.0):
        _, dx, ddx, dddx = bspline.evaluate(px, t_start, h, t)
        _, dy, ddy, dddy = bspline.evaluate(py, t_start, h, t)
        assert (dx * ddy - dy * ddx) / (dx * dx + dy * dy) == pytest.approx(0.3, rel=2e-3)
        assert math.hypot(dddx, dddy) == pytest.approx(2 * 0.3 ** 3, rel=2e-2)
