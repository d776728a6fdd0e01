"""repro.curves.evaluate against independent references: scipy's de Boor evaluation
(``scipy.interpolate.BSpline``), scipy's piecewise-polynomial conversion and its root
finder (``PPoly.from_spline(...).derivative().roots()``) for the exact ranges, dense
sampling, CasADi's own evaluation of symbolic control points, mpmath-free interval
containment by sampling."""

from __future__ import annotations

from fractions import Fraction

import casadi as ca
import numpy as np
import pytest
from scipy.interpolate import BSpline as SciBSpline
from scipy.interpolate import PPoly

from repro.curves.bspline import BSpline
from repro.curves.evaluate import PiecewisePolynomial, SplineEvaluator
from repro.errors import InputError
from repro.scalars.intervals import Interval
from repro.scalars.taylor import Jet


@pytest.fixture(scope="module")
def cubic():
    rng = np.random.default_rng(0)
    sp = BSpline(3, 12, 2.5)
    P = rng.normal(size=(12, 4))
    return sp, P, SciBSpline(sp.knots, P, 3), SplineEvaluator(sp, P)


def test_values_and_derivatives_equal_scipy_including_knots(cubic):
    sp, P, ref, ev = cubic
    t = np.union1d(np.linspace(0.0, sp.duration, 997), sp.breakpoints)
    for r in range(3):
        np.testing.assert_allclose(ev.values(t, r), ref.derivative(r)(t), rtol=0,
                                   atol=1e-12 * (1 + np.abs(ref.derivative(r)(t)).max()))


def test_span_rule_at_knots_is_the_right_span_and_the_last_at_T(cubic):
    """The third derivative of a cubic jumps at the knots: the evaluator takes the span on
    the right (scipy's convention) and the last span at T."""
    sp, P, ref, ev = cubic
    d3 = PiecewisePolynomial.from_bspline(sp, P, 3)
    kn = sp.breakpoints
    right = ref.derivative(3)(kn[1:-1] + 1e-9)
    np.testing.assert_allclose(d3(kn[1:-1]), right, rtol=1e-9)
    left = ref.derivative(3)(kn[1:-1] - 1e-9)
    assert np.abs(d3(kn[1:-1]) - left).max() > 1e-3  # it does jump
    np.testing.assert_allclose(d3(np.array([sp.duration])),
                               ref.derivative(3)(np.array([sp.duration - 1e-9])), rtol=1e-9)
    assert d3.partition.locate(kn).tolist() == [*range(sp.n_spans), sp.n_spans - 1]


def test_taylor_jets_about_float_times_are_the_scaled_derivatives(cubic):
    sp, P, ref, ev = cubic
    t0 = np.array([0.0, 0.31, 1.25, sp.duration])
    q, v, a = ev.taylor(t0, 5)
    for k in range(4):
        np.testing.assert_allclose(q.coefficients[k],
                                   ref.derivative(k)(t0) / np.prod(np.arange(1, k + 1)),
                                   rtol=1e-10, atol=1e-10)
    assert np.all(q.coefficients[4:] == 0.0)
    np.testing.assert_allclose(v.coefficients[0], ref.derivative(1)(t0), rtol=1e-12)
    np.testing.assert_allclose(a.coefficients[1], ref.derivative(3)(
        np.minimum(t0 + 1e-9, sp.duration - 1e-9)), rtol=1e-6)


def test_time_jets_compose_and_interval_jets_enclose(cubic):
    sp, P, ref, ev = cubic
    t0 = np.array([0.1, 0.9, 1.7])
    q, _, _ = ev(Jet.variable(t0, 3))
    np.testing.assert_allclose(q.coefficients[0], ref(t0), rtol=1e-13)
    np.testing.assert_allclose(q.coefficients[1], ref.derivative(1)(t0), rtol=1e-12)
    # an interval jet over [a, b] inside a span encloses q and its derivatives there
    a, b = np.array([0.05, 0.85, 1.70]), np.array([0.15, 0.95, 1.80])
    qi, vi, _ = ev(Jet.variable(Interval(a, b), 2))
    assert isinstance(qi.coefficients[0], Interval)
    for i in range(3):
        ts = np.linspace(a[i], b[i], 201)
        vals, dv = ref(ts), ref.derivative(1)(ts)
        assert np.all(vals >= qi.coefficients[0].lo[i] - 1e-15)
        assert np.all(vals <= qi.coefficients[0].hi[i] + 1e-15)
        assert np.all(dv >= vi.coefficients[0].lo[i] - 1e-14)
        assert np.all(dv <= vi.coefficients[0].hi[i] + 1e-14)


def test_an_interval_straddling_a_knot_is_refused(cubic):
    sp, _, _, ev = cubic
    k = float(sp.breakpoints[2])
    with pytest.raises(InputError, match="straddles"):
        ev(Jet.variable(Interval(np.array([k - 0.01]), np.array([k + 0.01])), 2))
    # ending exactly at the knot is inside the left span; starting at it, the right one
    ev(Jet.variable(Interval(np.array([k - 0.01]), np.array([k])), 2))
    ev(Jet.variable(Interval(np.array([k]), np.array([k + 0.01])), 2))


def test_symbolic_control_points_give_casadi_coefficients(cubic):
    sp, P, ref, _ = cubic
    X = ca.SX.sym("P", *P.shape)
    Pobj = np.array([[X[i, j] for j in range(P.shape[1])] for i in range(P.shape[0])],
                    dtype=object)
    ev = SplineEvaluator(sp, Pobj)
    t0 = np.array([0.2, 1.3])
    q, v, _ = ev.taylor(t0, 2)
    f = ca.Function("f", [X], [ca.vertcat(*q.coefficients.ravel()),
                               ca.vertcat(*v.coefficients.ravel())])
    qc, vc = (np.asarray(x).ravel() for x in f(P))
    np.testing.assert_allclose(qc.reshape(3, 2, -1)[0], ref(t0), rtol=1e-12)
    np.testing.assert_allclose(qc.reshape(3, 2, -1)[1], ref.derivative(1)(t0), rtol=1e-12)
    np.testing.assert_allclose(vc.reshape(3, 2, -1)[0], ref.derivative(1)(t0), rtol=1e-12)


@pytest.mark.parametrize("degree, derivative", [(3, 0), (3, 1), (3, 2), (5, 0), (5, 1)])
def test_exact_ranges_equal_scipy_roots_and_enclose_rigorously(degree, derivative):
    rng = np.random.default_rng(10 + degree)
    sp = BSpline(degree, 14, 3.0)
    P = rng.normal(size=(14, 5))
    ev = SplineEvaluator(sp, P, derivatives=min(2, degree))
    R = ev.ranges(derivative)
    bp = sp.breakpoints
    for j in range(5):
        ref = SciBSpline(sp.knots, P[:, j], degree).derivative(derivative)
        pp = PPoly.from_spline(ref)
        crit = pp.derivative().roots(extrapolate=False)
        for s in range(sp.n_spans):
            a, b = bp[s], bp[s + 1]
            cand = np.concatenate([[a, b], crit[(crit > a) & (crit < b)]])
            vals = ref(cand)
            assert R.hi[s, j] == pytest.approx(vals.max(), rel=1e-10, abs=1e-12)
            assert R.lo[s, j] == pytest.approx(vals.min(), rel=1e-10, abs=1e-12)
            dense = ref(np.linspace(a, b, 4001))
            # rigorous for the stored power-basis polynomial: exact rational evaluation
            C = ev.pieces[derivative].C[s, :, j]
            exact = [_exact(C, tau) for tau in np.linspace(0.0, b - a, 41)] + \
                [_exact(C, R.t_hi[s, j] - a), _exact(C, R.t_lo[s, j] - a)]
            assert Fraction(R.enclosure_hi[s, j]) >= max(exact)
            assert Fraction(R.enclosure_lo[s, j]) <= min(exact)
            assert R.enclosure_hi[s, j] >= R.hi[s, j] and R.enclosure_lo[s, j] <= R.lo[s, j]
            scale = 1.0 + np.abs(dense).max()
            assert R.enclosure_hi[s, j] - R.hi[s, j] < 1e-9 * scale
            assert R.lo[s, j] - R.enclosure_lo[s, j] < 1e-9 * scale
            assert a <= R.t_hi[s, j] <= b and ref(R.t_hi[s, j]) == pytest.approx(
                R.hi[s, j], rel=1e-12, abs=1e-14)


def _exact(C: np.ndarray, tau: float) -> Fraction:
    """Σ C_j τ^j in exact rational arithmetic (the float coefficients and time as they are)."""
    x = Fraction(float(tau))
    return sum((Fraction(float(c)) * x ** k for k, c in enumerate(C)), Fraction(0))


def test_ranges_of_a_flat_extremum_stay_bounded_in_time_and_memory():
    """A cubic whose maximum is nearly an inflection (p'' ≈ 0 there) makes the enclosure
    converge slowly: the bisection budget stops it with a rigorous, slightly looser
    bound instead of doubling the pieces without end."""
    C = np.array([[[0.11942019], [0.1053706], [-0.52685301], [0.87808835]]])
    p = PiecewisePolynomial([0.0, 0.2], C)
    R = p.ranges()
    tt = np.linspace(0.0, 0.2, 200001)
    dense = 0.11942019 + 0.1053706 * tt - 0.52685301 * tt ** 2 + 0.87808835 * tt ** 3
    assert R.enclosure_hi[0, 0] >= dense.max() and R.hi[0, 0] == pytest.approx(dense.max(),
                                                                                 abs=1e-12)
    assert R.enclosure_hi[0, 0] - R.hi[0, 0] < 1e-9


def test_bad_arguments():
    sp = BSpline(3, 8, 1.0)
    with pytest.raises(InputError, match="derivatives"):
        SplineEvaluator(sp, np.zeros((8, 2)), derivatives=4)
    with pytest.raises(InputError, match="coefficients"):
        PiecewisePolynomial([0.0, 1.0], np.zeros((2, 4)))
    with pytest.raises(InputError, match="outside"):
        SplineEvaluator(sp, np.zeros((8, 2))).values(np.array([1.5]))
    with pytest.raises(InputError, match="order"):
        SplineEvaluator(sp, np.zeros((8, 2))).pieces[0].jet(np.array([0.5]))
