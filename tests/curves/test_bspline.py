"""repro.curves.bspline against independent references: scipy's de Boor evaluation,
scipy's PPoly conversion, mpmath Cox-de Boor, quadrature, dense sampling."""

import math

import mpmath
import numpy as np
import pytest
import scipy.integrate as si
import scipy.sparse as sp
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.interpolate import BSpline as SciBSpline
from scipy.interpolate import PPoly

from repro.curves.bspline import BSpline, clamped_uniform_knots
from repro.errors import InputError

HYP = settings(max_examples=40, derandomize=True, deadline=None)


def random_case(seed, degree, n_ctrl, duration=2.5, dim=3):
    rng = np.random.default_rng(seed)
    return BSpline(degree, n_ctrl, duration), rng.normal(size=(n_ctrl, dim)) * 3.0


def times_with_knots(b, n=501):
    return np.union1d(np.linspace(0.0, b.duration, n), b.breakpoints)


# ---------------------------------------------------------------- knots, basis
def test_knots_are_clamped_uniform():
    b = BSpline(3, 9, 2.0)
    assert b.knots.shape == (13,)
    np.testing.assert_array_equal(b.knots[:4], 0.0)
    np.testing.assert_array_equal(b.knots[-4:], 2.0)
    np.testing.assert_allclose(np.diff(b.breakpoints), 2.0 / 6, rtol=1e-14)
    assert b.n_spans == 6 and b.span_length == pytest.approx(2.0 / 6)
    assert not b.knots.flags.writeable
    np.testing.assert_array_equal(clamped_uniform_knots(3, 9, 2.0), b.knots)


@pytest.mark.parametrize("degree", range(1, 7))
@pytest.mark.parametrize("extra", [0, 1, 11])
def test_values_and_derivatives_match_scipy(degree, extra):
    n = degree + 1 + extra
    b, P = random_case(100 * degree + extra, degree, n)
    ref = SciBSpline(b.knots.copy(), P, degree)
    t = times_with_knots(b)
    for r in range(degree + 2):
        want = ref(t, nu=r)
        got = b.evaluate(P, t, r)
        scale = max(np.abs(want).max(), 1e-300)
        assert np.abs(got - want).max() <= 1e-12 * scale, (degree, n, r)
        # one joint at a time, 1-D control points
        np.testing.assert_allclose(b.evaluate(P[:, 1], t, r), want[:, 1], rtol=0,
                                   atol=1e-12 * scale)


def test_basis_against_mpmath_cox_de_boor():
    """Independent high-precision Cox-de Boor recursion (values) and its derivative."""
    mpmath.mp.dps = 40
    b = BSpline(4, 9, 1.7)
    knots = [mpmath.mpf(x) for x in b.knots]

    def cox(i, k, x):
        if k == 0:
            lo, hi = knots[i], knots[i + 1]
            last = hi == knots[-1] and lo < hi
            return mpmath.mpf(1) if (lo <= x < hi or (last and x == hi)) else mpmath.mpf(0)
        out = mpmath.mpf(0)
        if knots[i + k] != knots[i]:
            out += (x - knots[i]) / (knots[i + k] - knots[i]) * cox(i, k - 1, x)
        if knots[i + k + 1] != knots[i + 1]:
            out += (knots[i + k + 1] - x) / (knots[i + k + 1] - knots[i + 1]) * cox(i + 1, k - 1, x)
        return out

    ts = [0.0, 0.123, 0.5, 0.9001, 1.33, 1.7]
    B = b.basis(ts)
    B1 = b.basis(ts, 1)
    for row, x in enumerate(ts):
        xm = mpmath.mpf(x)
        for i in range(b.n_ctrl):
            assert abs(B[row, i] - float(cox(i, 4, xm))) < 1e-15
        if 0.0 < x < 1.7:   # one-sided difference quotient inside the span (mpmath, exact-ish)
            for i in range(b.n_ctrl):
                d = mpmath.diff(lambda y, i=i: cox(i, 4, y), xm, h=mpmath.mpf("1e-15"),
                                direction=1)
                assert abs(B1[row, i] - float(d)) < 1e-9


@given(degree=st.integers(1, 6), extra=st.integers(0, 10), seed=st.integers(0, 10**6),
       duration=st.floats(0.05, 50.0))
@HYP
def test_basis_partition_of_unity_nonneg_and_sparse_twin(degree, extra, seed, duration):
    b = BSpline(degree, degree + 1 + extra, duration)
    t = np.random.default_rng(seed).uniform(0, duration, 50)
    B = b.basis(t)
    assert (B >= -1e-15).all()
    np.testing.assert_allclose(B.sum(axis=1), 1.0, atol=1e-13)
    assert (np.count_nonzero(B, axis=1) <= degree + 1).all()
    for r in range(degree + 1):
        Bs = b.basis_sparse(t, r)
        assert sp.issparse(Bs)
        np.testing.assert_array_equal(Bs.toarray(), b.basis(t, r))


def test_basis_cache_is_read_only_and_consistent():
    b = BSpline(3, 10, 1.0)
    t = np.linspace(0, 1, 33)
    B1 = b.basis(t, 1)
    assert b.basis(t.copy(), 1) is B1
    assert not B1.flags.writeable
    with pytest.raises(ValueError):
        B1[0, 0] = 1.0
    assert b.basis(t, 2) is not B1


def test_derivative_beyond_degree_is_zero():
    b, P = random_case(1, 3, 8)
    np.testing.assert_array_equal(b.evaluate(P, [0.3, 1.0], 4), 0.0)


# ---------------------------------------------------------- derivative splines
@pytest.mark.parametrize("degree", range(1, 7))
def test_derivative_control_points_match_scipy(degree):
    b, P = random_case(7 + degree, degree, degree + 6)
    ref = SciBSpline(b.knots.copy(), P, degree)
    for order in range(1, degree + 1):
        dref = ref.derivative(order)
        Q = b.derivative_control_points(P, order)
        ds = b.derivative_spline(order)
        assert ds.degree == degree - order and ds.n_ctrl == b.n_ctrl - order
        # scipy pads coefficients of the derivative; its knots are t[order:-order]
        np.testing.assert_allclose(dref.t, ds.knots, rtol=0, atol=1e-14)
        np.testing.assert_allclose(Q, dref.c[:ds.n_ctrl], rtol=1e-12,
                                   atol=1e-12 * np.abs(Q).max())
        t = times_with_knots(b)
        np.testing.assert_allclose(ds.evaluate(Q, t), ref(t, nu=order), rtol=0,
                                   atol=1e-12 * np.abs(Q).max())


def test_taylor_map_reproduces_curve_in_span_right_span_at_knots():
    b, P = random_case(3, 5, 12, duration=3.0)
    ref = SciBSpline(b.knots.copy(), P, 5)
    h = b.span_length
    # expansion points: random, an interior knot (right span), the end (last span)
    t0 = np.array([0.37, b.breakpoints[3], b.duration, 0.0])
    M = b.taylor_map(t0, 7)
    assert M.shape == (4, 8, b.n_ctrl)
    np.testing.assert_array_equal(M[:, 6:, :], 0.0)
    C = np.einsum("ljn,nd->ljd", M, P)
    for i, x in enumerate(t0):
        if x < b.duration:
            start = b.breakpoints[b.span_index(x)[0]]
            tau = np.linspace(0, start + h - x, 9)
        else:
            tau = np.linspace(-h, 0, 9)
        poly = sum(C[i, j][None, :] * tau[:, None] ** j for j in range(8))
        want = ref(x + tau)
        assert np.abs(poly - want).max() <= 1e-11 * np.abs(want).max()
    assert b.span_index(b.breakpoints[3])[0] == 3
    assert b.span_index(b.duration)[0] == b.n_spans - 1


@pytest.mark.parametrize("n_ctrl", [4, 7, 13, 50, 101])
def test_span_index_takes_the_right_span_at_every_knot(n_ctrl):
    b = BSpline(3, n_ctrl, 0.7)
    x = b.breakpoints
    np.testing.assert_array_equal(b.span_index(x[:-1]), np.arange(b.n_spans))
    assert b.span_index(x[-1])[0] == b.n_spans - 1
    mid = 0.5 * (x[:-1] + x[1:])
    np.testing.assert_array_equal(b.span_index(mid), np.arange(b.n_spans))
    # consistent with the basis: the non-zero columns at a knot are those of the right span
    B = b.basis(x[:-1], 3)               # third derivative: piecewise constant, jumps at knots
    for s_i in range(b.n_spans):
        assert set(np.flatnonzero(B[s_i])) <= set(range(s_i, s_i + 4))


@pytest.mark.parametrize("degree", [1, 3, 6])
def test_span_polynomials_match_scipy_ppoly(degree):
    b, P = random_case(11, degree, degree + 5)
    pp = PPoly.from_spline(SciBSpline(b.knots.copy(), P[:, 0], degree))
    keep = np.diff(pp.x) > 0
    want = pp.c[::-1, keep].T                                  # (S, k+1), ascending powers
    got = b.span_polynomials(P, 0)[:, :, 0]
    np.testing.assert_allclose(got, want, rtol=1e-11, atol=1e-11 * np.abs(want).max())


# ------------------------------------------------------------------- objective
@pytest.mark.parametrize(("degree", "r"), [(3, 2), (5, 3), (4, 0), (2, 1), (3, 4)])
def test_gram_is_the_exact_integral(degree, r):
    b, P = random_case(5, degree, degree + 7, duration=1.3, dim=1)
    p = P[:, 0]
    ref = SciBSpline(b.knots.copy(), p, degree)
    val, _ = si.quad(lambda x: ref(x, nu=r) ** 2, 0, b.duration, points=b.breakpoints[1:-1],
                     limit=200, epsabs=0, epsrel=1e-13)
    G = b.gram(r)
    assert p @ G @ p == pytest.approx(val, rel=1e-10, abs=1e-12)
    np.testing.assert_array_equal(G, G.T)


# ---------------------------------------------------------------------- bounds
def dense_range(b, P, r, n=4001):
    t = times_with_knots(b, n)
    v = b.evaluate(P, t, r)
    return v.min(axis=0), v.max(axis=0), (t[1:] - t[:-1]).max()


@given(degree=st.integers(1, 6), extra=st.integers(0, 9), seed=st.integers(0, 10**6),
       duration=st.floats(0.1, 20.0))
@HYP
def test_hull_contains_exact_and_exact_matches_dense_sampling(degree, extra, seed, duration):
    b, P = random_case(seed, degree, degree + 1 + extra, duration)
    for r in range(degree + 1):
        hlo, hhi = b.hull_bounds(P, r)
        elo, ehi = b.exact_bounds(P, r)
        slo, shi, delta = dense_range(b, P, r)
        scale = max(np.abs(hlo).max(), np.abs(hhi).max(), 1e-300)
        tol = 1e-12 * scale
        assert (hlo <= elo + tol).all() and (ehi <= hhi + tol).all()
        # the sampled range lies inside the exact range ...
        assert (elo <= slo + tol).all() and (shi <= ehi + tol).all()
        # ... and the exact range is attained: it exceeds the samples by at most
        # (Lipschitz bound of the r-th derivative) x (grid spacing)
        if r < degree:
            lip = np.abs(b.derivative_control_points(P, r + 1)).max(axis=0)
        else:
            lip = np.zeros(P.shape[1])                    # piecewise constant: knots sampled
        assert (ehi - shi <= lip * delta + tol).all()
        assert (slo - elo <= lip * delta + tol).all()


def test_exact_bounds_find_an_interior_extremum_between_samples():
    # q(t) = 1 - (t - 0.31)^2 on [0, 1] as a cubic B-spline (exact: polynomial).
    b = BSpline(3, 7, 1.0)
    g = b.greville
    # interpolate the quadratic exactly at the Greville points (spline space contains it)
    B = b.basis(g)
    P = np.linalg.solve(B, 1 - (g - 0.31) ** 2)
    lo, hi = b.exact_bounds(P)
    assert hi == pytest.approx(1.0, abs=1e-13)
    assert lo == pytest.approx(1 - 0.69 ** 2, abs=1e-13)
    hlo, hhi = b.hull_bounds(P)
    assert hhi > 1.0 + 1e-3                     # the hull is strictly conservative here


def test_edge_cases_degree1_constant_touching():
    # degree 1: the curve interpolates its control points, hull == exact
    b1, P1 = random_case(2, 1, 7)
    np.testing.assert_allclose(np.array(b1.exact_bounds(P1)), np.array(b1.hull_bounds(P1)),
                               atol=1e-14)
    np.testing.assert_allclose(b1.evaluate(P1, b1.breakpoints), P1, atol=1e-14)
    # constant control points: constant curve, zero derivatives
    b = BSpline(4, 9, 1.0)
    C = np.tile([0.7, -2.0], (9, 1))
    for r, want in [(0, [0.7, -2.0]), (1, [0.0, 0.0]), (4, [0.0, 0.0])]:
        for got in (*b.exact_bounds(C, r), *b.hull_bounds(C, r)):
            np.testing.assert_allclose(got, want, atol=1e-12)
    # a spline touching its upper limit exactly (at the clamped end q(T) = P[-1])
    P = np.linspace(0.0, 1.0, 9)[:, None] ** 2
    assert b.exact_bounds(P)[1][0] == 1.0 == b.hull_bounds(P)[1][0]
    A, rhs = b.limit_constraints(0.0, 1.0)
    assert (A @ P.reshape(-1) <= rhs).all()
    assert (A @ P.reshape(-1) == rhs).any()     # touching: one row active with equality
    P2 = P.copy()
    P2[-1] += 1e-12
    assert (A @ P2.reshape(-1) > rhs).sum() == 1


# ------------------------------------------------------------ limit constraints
@given(degree=st.integers(1, 6), extra=st.integers(0, 8), seed=st.integers(0, 10**6),
       r=st.integers(0, 2))
@HYP
def test_limit_constraints_hold_iff_hull_holds_and_guarantee_limits(degree, extra, seed, r):
    r = min(r, degree)
    b, P = random_case(seed, degree, degree + 1 + extra)
    rng = np.random.default_rng(seed + 1)
    hlo, hhi = b.hull_bounds(P, r)
    lower = hlo - rng.uniform(0, 1, 3)
    upper = hhi + rng.uniform(0, 1, 3)
    A, rhs = b.limit_constraints(lower, upper, r)
    assert sp.issparse(A) and A.shape == (2 * 3 * (b.n_ctrl - r), 3 * b.n_ctrl)
    x = P.reshape(-1)
    assert (A @ x <= rhs).all()
    elo, ehi = b.exact_bounds(P, r)
    assert (lower <= elo).all() and (ehi <= upper).all()
    # rows are exactly the derivative control points (C order), upper rows first
    Q = b.derivative_control_points(P, r)
    m = Q.size
    np.testing.assert_allclose((A @ x)[:m], Q.reshape(-1), rtol=1e-13, atol=1e-12)
    np.testing.assert_allclose(-(A @ x)[m:], Q.reshape(-1), rtol=1e-13, atol=1e-12)
    # tight limits = the hull: holds (with equality somewhere); push one point out: fails
    A2, rhs2 = b.limit_constraints(hlo, hhi, r)
    assert (A2 @ x <= rhs2 + 1e-12 * np.abs(rhs2).max()).all()
    if r == 0:       # one control point out of its limit violates exactly one row
        i, j = rng.integers(b.n_ctrl), rng.integers(3)
        Pbad = P.copy()
        Pbad[i, j] = hhi[j] + 0.1
        viol = A2 @ Pbad.reshape(-1) > rhs2
        assert viol.sum() == 1 and np.flatnonzero(viol)[0] == i * 3 + j


def test_limit_constraints_velocity_row_violation_detects_single_point():
    b, P = random_case(9, 3, 10)
    A, rhs = b.limit_constraints(-50.0, 50.0, 1, dim=3)
    x = P.reshape(-1)
    assert (A @ x <= rhs).all()
    # move one control point far: the two adjacent velocity control points exceed
    Pb = P.copy()
    Pb[5, 2] += 1000.0
    viol = A @ Pb.reshape(-1) > rhs
    assert viol.sum() == 2
    lo, hi = b.exact_bounds(Pb, 1)
    assert hi[2] > 50.0 or lo[2] < -50.0


def test_limit_constraints_infinite_bounds_drop_rows_and_scalar_dim():
    b = BSpline(3, 8, 1.0)
    A, rhs = b.limit_constraints([-np.inf, -1.0], [1.0, np.inf])
    assert A.shape == (16, 16) and np.isfinite(rhs).all()
    A1, _ = b.limit_constraints(-1.0, 1.0)
    assert A1.shape == (16, 8)
    A3, _ = b.limit_constraints(-1.0, 1.0, dim=3)
    assert A3.shape == (48, 24)


# ----------------------------------------------------------------- refinement
@pytest.mark.parametrize("degree", [1, 2, 3, 5])
def test_refine_same_curve_nested_hulls(degree):
    b, P = random_case(21 + degree, degree, degree + 5)
    ref = SciBSpline(b.knots.copy(), P, degree)
    t = times_with_knots(b, 777)
    prev_lo, prev_hi = b.hull_bounds(P)
    prev_vlo, prev_vhi = b.hull_bounds(P, 1)
    for L in range(1, 5):
        fine, Pf = b.refine(P, L)
        assert fine.degree == degree and fine.n_spans == b.n_spans * 2 ** L
        # same curve, evaluated independently by scipy on the refined knots
        got = SciBSpline(fine.knots.copy(), Pf, degree)(t)
        assert np.abs(got - ref(t)).max() <= 1e-12 * np.abs(ref(t)).max()
        lo, hi = fine.hull_bounds(Pf)
        vlo, vhi = fine.hull_bounds(Pf, 1)
        tol = 1e-12 * np.abs(P).max()
        assert (lo >= prev_lo - tol).all() and (hi <= prev_hi + tol).all()
        assert (vlo >= prev_vlo - 1e-9).all() and (vhi <= prev_vhi + 1e-9).all()
        elo, ehi = b.exact_bounds(P)
        assert (lo <= elo + tol).all() and (ehi <= hi + tol).all()
        prev_lo, prev_hi, prev_vlo, prev_vhi = lo, hi, vlo, vhi
    _, R = b.refinement_matrix(3)
    R = R.toarray()
    assert (R >= 0).all()
    np.testing.assert_allclose(R.sum(axis=1), 1.0, atol=1e-13)


def test_refined_hull_gap_shrinks_quadratically():
    rng = np.random.default_rng(5)
    b = BSpline(3, 8, 1.0)
    gaps = []
    Ps = rng.normal(size=(30, 8, 1))
    for L in (3, 4, 5):
        fine, R = b.refinement_matrix(L)
        g = 0.0
        for P in Ps:
            lo, hi = b.exact_bounds(P)
            hlo, hhi = fine.hull_bounds(R @ P)
            g += float(hhi[0] - hi[0] + lo[0] - hlo[0])
        gaps.append(g)
    ratios = np.array(gaps[:-1]) / np.array(gaps[1:])
    assert ((ratios > 3.2) & (ratios < 4.8)).all(), ratios     # halving h: gap / 4


# ------------------------------------------------------------------ bad input
@pytest.mark.parametrize(("args", "word"), [
    ((0, 5, 1.0), "degree"), ((-1, 5, 1.0), "degree"), ((1.5, 5, 1.0), "degree"),
    ((True, 5, 1.0), "degree"), ((3, 3, 1.0), "n_ctrl"), ((3, 4.0, 1.0), "n_ctrl"),
    ((3, 5, 0.0), "duration"), ((3, 5, -1.0), "duration"), ((3, 5, math.nan), "duration"),
    ((3, 5, math.inf), "duration"), ((3, 5, "x"), "duration"),
])
def test_constructor_rejects_bad_arguments(args, word):
    with pytest.raises(InputError, match=word):
        BSpline(*args)
    assert issubclass(InputError, ValueError)


def test_methods_reject_bad_arguments():
    b, P = random_case(0, 3, 8, duration=2.0)
    eps = np.finfo(float).eps
    bad_P = [P[:-1], P[None], np.full_like(P, np.nan), np.where(P > 1, np.inf, P),
             np.array([["a"] * 3] * 8)]
    for Pb in bad_P:
        for call in (lambda Q: b.evaluate(Q, [0.1]), b.hull_bounds, b.exact_bounds,
                     b.derivative_control_points, lambda Q: b.refine(Q, 1)):
            with pytest.raises(InputError, match="P"):
                call(Pb)
    for t in ([-1e-6], [2.0 + 1e-6], [0.5, 3.0], [[0.1, 0.2]], [np.nan]):
        with pytest.raises(InputError, match="t"):
            b.basis(t)
        with pytest.raises(InputError, match="t"):
            b.evaluate(P, t)
    with pytest.raises(InputError, match="outside"):
        b.evaluate(P, [2.5])
    # a few ulps past the ends are accepted and clipped
    np.testing.assert_allclose(b.evaluate(P, [-2 * eps, 2.0 * (1 + 2 * eps)]),
                               P[[0, -1]], atol=1e-12)
    with pytest.raises(InputError, match="lower > upper"):
        b.limit_constraints([0.0, 1.0], [1.0, 0.5])
    with pytest.raises(InputError, match="lengths"):
        b.limit_constraints([0.0, 0.0], [1.0, 1.0, 1.0])
    with pytest.raises(InputError, match="NaN"):
        b.limit_constraints(np.nan, 1.0)
    with pytest.raises(InputError, match="dim"):
        b.limit_constraints([0.0, 0.0], [1.0, 1.0], dim=3)
    for r in (-1, 1.0, 4):
        with pytest.raises(InputError, match="derivative"):
            b.limit_constraints(0.0, 1.0, r)
        with pytest.raises(InputError, match="derivative"):
            b.exact_bounds(P, r)
        with pytest.raises(InputError, match="derivative"):
            b.hull_bounds(P, r)
    with pytest.raises(InputError, match="derivative"):
        b.basis([0.1], -1)
    with pytest.raises(InputError, match="order"):
        b.derivative_control_points(P, 4)
    with pytest.raises(InputError, match="order"):
        b.taylor_map([0.1], -1)
    with pytest.raises(InputError, match="levels"):
        b.refine(P, -1)
