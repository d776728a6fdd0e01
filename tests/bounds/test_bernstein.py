"""Bernstein conversion and enclosures (repro.bounds.bernstein) against independent references."""

from __future__ import annotations

from math import comb

import mpmath
import numpy as np
import pytest

from repro.bounds import bernstein as bn
from repro.errors import InputError

INTERVALS = [(0.0, 0.3), (-0.15, 0.15), (0.0, 2.0), (-1.0, 1.0), (0.2, 0.9)]


def _range_exact(a: np.ndarray, lo: float, hi: float) -> tuple[float, float]:
    """True range of Σ a_k τ^k on [lo, hi]: endpoints and real roots of the derivative."""
    p = np.polynomial.Polynomial(a)
    cand = [lo, hi]
    r = p.deriv().roots()
    cand += [x.real for x in r if abs(x.imag) < 1e-10 and lo < x.real < hi]
    v = p(np.array(cand))
    return float(v.min()), float(v.max())


def _mp_bernstein(a, lo, hi):
    """Reference p by mpmath (50 digits): Bernstein coefficients via the blossom-free
    formula p_i = Σ_j C(i, j)/C(n, j) b_j, b = coefficients in u of f(lo + w u)."""
    mpmath.mp.dps = 50
    n = len(a) - 1
    lo, w = mpmath.mpf(lo), mpmath.mpf(hi) - mpmath.mpf(lo)
    b = [mpmath.fsum(mpmath.mpf(a[k]) * comb(k, j) * lo ** (k - j) * w ** j
                     for k in range(j, n + 1)) for j in range(n + 1)]
    return np.array([float(mpmath.fsum(mpmath.mpf(comb(i, j)) / comb(n, j) * b[j]
                                       for j in range(i + 1))) for i in range(n + 1)])


@pytest.mark.parametrize("order", [1, 3, 6, 9, 12])
@pytest.mark.parametrize("interval", INTERVALS)
def test_round_trip_and_mpmath(order, interval):
    rng = np.random.default_rng(order)
    lo, hi = interval
    s = max(abs(lo), abs(hi))
    # coefficients of comparable contribution on the interval: a_k = c_k / s^k
    a = rng.normal(size=(4, order + 1)) / s ** np.arange(order + 1)
    p = bn.power_to_bernstein(a, interval=interval)
    ref = np.stack([_mp_bernstein(row, lo, hi) for row in a])
    # backward-stable: error within a few ulps of the magnitude of the summed terms
    mag = np.abs(a) @ np.abs(bn.conversion_matrix(order, interval=interval))
    assert np.all(np.abs(p - ref) <= 1e-14 * (order + 1) * mag + 1e-300)
    # and small in absolute terms for orders up to 12 (values of f are O(1) here)
    assert np.abs(p - ref).max() <= 1e-10
    back = bn.bernstein_to_power(p, interval=interval)
    mag_back = np.abs(p) @ np.abs(bn.bernstein_matrix(order, interval=interval))
    assert np.all(np.abs(back - a) <= 1e-13 * (order + 1) * (mag_back + np.abs(a)))
    # round trip in function values on the interval
    tau = np.linspace(lo, hi, 17)
    fa = np.polynomial.polynomial.polyval(tau, a.T)
    fb = np.polynomial.polynomial.polyval(tau, back.T)
    assert np.abs(fa - fb).max() <= 1e-10 * max(1.0, np.abs(fa).max())


@pytest.mark.parametrize("order", [2, 5, 12])
def test_matrix_B_is_the_basis(order):
    dt = 0.37
    B = bn.bernstein_matrix(order, dt)
    tau = np.linspace(0, dt, 9)
    V = tau[:, None] ** np.arange(order + 1)
    u = tau / dt
    ref = np.array([[comb(order, i) * x ** i * (1 - x) ** (order - i) for i in range(order + 1)]
                    for x in u])
    mag = np.abs(V) @ np.abs(B.T)      # power-basis evaluation cancels: scale the tolerance
    assert np.all(np.abs(V @ B.T - ref) <= 1e-13 * (order + 1) * mag)
    # B^-1 from the closed form is the inverse of B
    M = bn.conversion_matrix(order, dt)
    mag = np.abs(M) @ np.abs(B)
    assert np.all(np.abs(M @ B - np.eye(order + 1)) <= 1e-13 * (order + 1) * mag)


def test_dt_and_interval_agree_and_batching():
    rng = np.random.default_rng(3)
    a = rng.normal(size=(5, 2, 6))
    dt = np.array([0.1, 0.2, 0.3, 0.4, 0.5])[:, None]
    p = bn.power_to_bernstein(a, dt)
    for i in range(5):
        for j in range(2):
            assert np.allclose(p[i, j], bn.power_to_bernstein(a[i, j], interval=(0.0, dt[i, 0])))


@pytest.mark.parametrize("interval", INTERVALS)
def test_enclosure_contains_and_touches_endpoints(interval):
    rng = np.random.default_rng(7)
    lo, hi = interval
    s = max(abs(lo), abs(hi))
    for _ in range(40):
        n = int(rng.integers(1, 9))
        a = rng.normal(size=n + 1) / s ** np.arange(n + 1)
        elo, ehi = bn.enclosure(a, interval=interval)
        rmin, rmax = _range_exact(a, lo, hi)
        tol = 1e-12 * (1 + abs(rmin) + abs(rmax))
        assert elo <= rmin + tol and ehi >= rmax - tol
        p = bn.power_to_bernstein(a, interval=interval)
        poly = np.polynomial.Polynomial(a)
        assert p[0] == pytest.approx(poly(lo), abs=tol)
        assert p[-1] == pytest.approx(poly(hi), abs=tol)


def test_enclosure_exact_for_monotone():
    # f = τ³ on [0, 1]: increasing; Bernstein coefficients [0, 0, 0, 1] -> range exactly [0, 1]
    lo, hi = bn.enclosure(np.array([0.0, 0.0, 0.0, 1.0]), 1.0)
    assert lo == 0.0 and hi == pytest.approx(1.0, abs=1e-15)


def test_subdivision_and_elevation_tighten_and_contain():
    rng = np.random.default_rng(11)
    for _ in range(30):
        n = int(rng.integers(2, 8))
        a = rng.normal(size=n + 1)
        rmin, rmax = _range_exact(a, 0.0, 1.0)
        base = bn.enclosure(a, 1.0)
        prev = base
        for k in (2, 4, 8):
            e = bn.enclosure(a, 1.0, subdivisions=k)
            assert e[0] <= rmin + 1e-12 and e[1] >= rmax - 1e-12
            assert e[0] >= prev[0] - 1e-12 and e[1] <= prev[1] + 1e-12
            prev = e
        # excess of an interior extremum shrinks ~ 1/k^2
        el = bn.enclosure(a, 1.0, elevate=3)
        assert el[0] <= rmin + 1e-12 and el[1] >= rmax - 1e-12
        assert el[0] >= base[0] - 1e-12 and el[1] <= base[1] + 1e-12
    # quadratic convergence of subdivision on one polynomial with an interior max
    a = np.array([0.0, 1.0, -1.0])          # max 0.25 at τ = 0.5
    ex = [bn.enclosure(a, 1.0, subdivisions=k)[1] - 0.25 for k in (3, 9, 27)]
    rates = np.log(np.array(ex[:-1]) / np.array(ex[1:])) / np.log(3.0)
    assert np.all(np.abs(rates - 2.0) < 0.2)


def test_de_casteljau_split_matches_conversion():
    rng = np.random.default_rng(5)
    a = rng.normal(size=7)
    p = bn.power_to_bernstein(a, 1.0)
    left, right = bn.de_casteljau_split(p, 0.3)
    assert np.allclose(left, bn.power_to_bernstein(a, interval=(0.0, 0.3)), atol=1e-12)
    assert np.allclose(right, bn.power_to_bernstein(a, interval=(0.3, 1.0)), atol=1e-12)
    tau = np.linspace(0, 1, 11)
    assert np.allclose(bn.evaluate_bernstein(p, tau, 1.0), np.polynomial.Polynomial(a)(tau))


def test_from_jet_glue():
    c = np.arange(24.0).reshape(4, 3, 2)      # (order + 1, *shape)
    out = bn.from_jet(c)
    assert out.shape == (3, 2, 4) and out[1, 0, 2] == c[2, 1, 0]


def test_eq6_residuals():
    a = np.array([[2.0, 0.0, 0.0], [2.0, 0.5, -1.0]])
    r = bn.eq6_residuals(a, 2.0)
    assert np.array_equal(r[0], [0.0, 0.0, 0.0]) and np.array_equal(r[1], [0.0, 0.5, -1.0])
    r = bn.eq6_residuals(a, 1.0, n_e=1, dt=0.1)
    assert np.allclose(r[1], [1.0, 0.05])


def test_object_coefficients_go_through():
    import casadi as ca
    x = ca.SX.sym("x", 3)
    a = np.array([x[0], x[1], x[2]], dtype=object)
    p = bn.power_to_bernstein(a, 0.5)
    f = ca.Function("f", [x], [ca.vertcat(*p)])
    num = np.array(f([1.0, -2.0, 3.0])).ravel()
    assert np.allclose(num, bn.power_to_bernstein(np.array([1.0, -2.0, 3.0]), 0.5))


@pytest.mark.parametrize("bad", [
    lambda: bn.power_to_bernstein(np.ones(3), 0.0),
    lambda: bn.power_to_bernstein(np.ones(3), interval=(1.0, 0.5)),
    lambda: bn.power_to_bernstein(np.ones(3)),
    lambda: bn.power_to_bernstein(np.array([1.0, np.nan]), 1.0),
    lambda: bn.power_to_bernstein(3.0, 1.0),
    lambda: bn.bernstein_matrix(-1, 1.0),
    lambda: bn.enclosure(np.ones(3), 1.0, subdivisions=0),
    lambda: bn.de_casteljau_split(np.ones(3), 1.0),
    lambda: bn.eq6_residuals(np.ones(3), 0.0, n_e=5),
])
def test_bad_input_raises(bad):
    with pytest.raises(InputError):
        bad()
