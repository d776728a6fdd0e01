"""Continuous-constraint evaluators (repro.bounds) against independent references."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.optimize import minimize_scalar

import repro.bounds as rc
from repro.errors import InputError, NotFoundError
from repro.scalars import taylor as tl


def sines(t):
    return tl.stack([0.8 * tl.sin(2.1 * t + 0.3) + 0.5 * tl.sin(5.3 * t + 1.1),
                     tl.cos(3.0 * t) * tl.exp(-0.2 * t)], axis=-1)


def sines_np(t):
    t = np.asarray(t, dtype=float)
    return np.stack([0.8 * np.sin(2.1 * t + 0.3) + 0.5 * np.sin(5.3 * t + 1.1),
                     np.cos(3.0 * t) * np.exp(-0.2 * t)], axis=-1)


def _true_range(fnp, a, b, d):
    """min, max of component d on [a, b]: dense sampling + bounded refinement (scipy)."""
    t = np.linspace(a, b, 2001)
    v = fnp(t)[:, d]
    out = []
    for sign in (1.0, -1.0):
        i = int(np.argmin(sign * v))
        lo, hi = t[max(i - 1, 0)], t[min(i + 1, t.size - 1)]
        r = minimize_scalar(lambda s, sign=sign: sign * fnp(np.array([s]))[0, d], bounds=(lo, hi),
                            method="bounded", options={"xatol": 1e-12})
        out.append(sign * min(sign * v[i], r.fun))
    return out[0], out[1]


def test_grid_never_outside_range():
    duration = 2.0
    for n in (2, 3, 17, 101):
        g = rc.GridSampling(n)
        lo, hi = g.bounds(sines, duration)
        assert lo.shape == (n - 1, 2) and hi.shape == (n - 1, 2)
        t = np.linspace(0, duration, n)
        for d in range(2):
            for i in range(n - 1):
                tmin, tmax = _true_range(sines_np, t[i], t[i + 1], d)
                assert lo[i, d] >= tmin - 1e-12 and hi[i, d] <= tmax + 1e-12
        # the samples are the function's values
        ts, vs = g.samples(sines, duration)
        assert np.allclose(vs, sines_np(ts), rtol=0, atol=1e-15)
    assert g.function_evaluations == 101 and g.jet_evaluations == 0


@pytest.mark.parametrize("expansion", ["start", "mid"])
@pytest.mark.parametrize("order", [3, 5, 8])
def test_taylor_bernstein_exact_for_polynomials(order, expansion):
    rng = np.random.default_rng(order)
    for deg in range(order + 1):
        c = rng.normal(size=deg + 1)

        def f(t, c=c):
            out = 0.0 * t + c[-1]
            for a in c[-2::-1]:
                out = out * t + a
            return out

        def fnp(t, c=c):
            return np.polynomial.polynomial.polyval(np.asarray(t), c)[:, None]

        edges = np.array([0.0, 0.3, 0.45, 1.2, 1.5])
        tb = rc.TaylorBernstein(order, edges, expansion=expansion)
        lo, hi = tb.bounds(f, 1.5)
        assert lo.shape == (4, 1)
        for i in range(4):
            tmin, tmax = _true_range(fnp, edges[i], edges[i + 1], 0)
            scale = 1e-11 * (1 + abs(tmin) + abs(tmax))
            assert lo[i, 0] <= tmin + scale and hi[i, 0] >= tmax - scale
            # the bounds are attained at the interval ends when the extremum is there
            if deg <= 1:
                assert lo[i, 0] == pytest.approx(tmin, abs=scale)
                assert hi[i, 0] == pytest.approx(tmax, abs=scale)


def test_taylor_bernstein_is_not_a_guarantee():
    # cos(3t) on [0, 1] at order 1, expansion at 0: the polynomial is the constant 1,
    # the true minimum is cos(3) = -0.99: the paper's bound misses it entirely
    def f(t):
        return tl.cos(3.0 * t)

    lo, hi = rc.TaylorBernstein(1, 1).bounds(f, 1.0)
    assert lo[0, 0] == pytest.approx(1.0, abs=1e-15) and hi[0, 0] == pytest.approx(1.0, abs=1e-15)
    assert lo[0, 0] > np.cos(3.0) + 1.9
    # order 8 on 8 intervals is close (but still no guarantee: the remainder is ignored)
    lo, hi = rc.TaylorBernstein(8, 8).bounds(f, 1.0)
    assert abs(lo.min() - np.cos(3.0)) < 1e-6


def test_taylor_coefficients_match_derivatives():
    tb = rc.TaylorBernstein(4, 5, expansion="mid")
    a = tb.taylor_coefficients(sines, 1.0)
    t0, _, _ = tb.expansion_points(1.0)
    # finite-difference first derivative of component 0
    h = 1e-5
    fd = (sines_np(t0 + h) - sines_np(t0 - h)) / (2 * h)
    assert np.allclose(a[:, :, 0], sines_np(t0), atol=1e-14)
    assert np.allclose(a[:, :, 1], fd, atol=1e-8)


def test_chebyshev_interpolation_error_small():
    order, k = 8, 4
    cb = rc.ChebyshevBernstein(order, k)
    p = cb.bernstein_coefficients(sines, 2.0)
    edges = cb.edges(2.0)
    from repro.bounds import bernstein as bn
    worst = 0.0
    for i in range(k):
        tau = np.linspace(0, edges[i + 1] - edges[i], 101)
        interp = bn.evaluate_bernstein(p[i], tau[:, None], edges[i + 1] - edges[i])
        worst = max(worst, np.abs(interp - sines_np(edges[i] + tau)).max())
    # interpolation error bound 2 (h/4)^(n+1) max|f^(n+1)| / (n+1)! ~ 1e-6 here
    assert worst < 1e-5
    # Taylor polynomial of the same order on the same intervals is much worse
    tb = rc.TaylorBernstein(order, k)
    pt = tb.bernstein_coefficients(sines, 2.0)
    worst_t = 0.0
    for i in range(k):
        tau = np.linspace(0, edges[i + 1] - edges[i], 101)
        interp = bn.evaluate_bernstein(pt[i], tau[:, None], edges[i + 1] - edges[i])
        worst_t = max(worst_t, np.abs(interp - sines_np(edges[i] + tau)).max())
    assert worst_t > 20 * worst


def test_chebyshev_from_values_and_nodes():
    cb = rc.ChebyshevBernstein(5, 3)
    nodes = cb.nodes(1.5)
    assert nodes.shape == (3, 6) and np.all(np.diff(nodes, axis=1) > 0)
    vals = sines_np(nodes.reshape(-1))
    p1 = cb.from_values(vals)
    p2 = cb.from_values(vals.reshape(3, 6, 2))
    p3 = cb.bernstein_coefficients(sines, 1.5)
    assert np.allclose(p1, p2) and np.allclose(p1, p3)
    # a polynomial of degree <= order is reproduced exactly (same p as the Taylor route)
    c = np.array([0.2, -1.0, 0.5, 0.3])

    def poly(t):
        return ((c[3] * t + c[2]) * t + c[1]) * t + c[0]

    pc = cb.bernstein_coefficients(poly, 1.5)
    pt = rc.TaylorBernstein(5, 3).bernstein_coefficients(poly, 1.5)
    assert np.allclose(pc, pt, atol=1e-13)
    g = cb.constraint_values_from_values(vals, lower=-1.0, upper=1.0)
    assert g.shape == (2 * 3 * 2 * 6,)
    assert np.allclose(g, cb.constraint_values(sines, 1.5, -1.0, 1.0))


def test_constraint_values_layout():
    tb = rc.TaylorBernstein(3, 4)
    p = tb.bernstein_coefficients(sines, 1.0)
    g = tb.constraint_values(sines, 1.0, lower=[-1.0, -2.0], upper=[1.0, 2.0])
    up = (p - np.array([1.0, 2.0])[None, :, None]).ravel()
    lo = (np.array([-1.0, -2.0])[None, :, None] - p).ravel()
    assert np.array_equal(g, np.concatenate([up, lo]))
    assert tb.constraint_values(sines, 1.0, upper=1.0).shape == (4 * 2 * 4,)
    # feasibility of g <= 0 is exactly the Eq. 5 bound within the limits
    lo_b, hi_b = tb.bounds(sines, 1.0)
    assert (g.max() <= 0) == bool(np.all(hi_b <= [1.0, 2.0]) and np.all(lo_b >= [-1.0, -2.0]))
    gg = rc.GridSampling(5).constraint_values(sines, 1.0, None, 0.5)
    assert np.allclose(gg, (sines_np(np.linspace(0, 1, 5)) - 0.5).ravel())


def test_constraint_values_symbolic():
    import casadi as ca
    x = ca.SX.sym("x")
    tb = rc.TaylorBernstein(3, 2)

    def f(t):
        return x * t * t

    g = tb.constraint_values(f, 1.0, upper=1.0)
    fun = ca.Function("g", [x], [ca.vertcat(*g.tolist())])
    num = np.array(fun(2.0)).ravel()

    def fnum(t):
        return 2.0 * t * t

    assert np.allclose(num, tb.constraint_values(fnum, 1.0, upper=1.0))


def test_subdivision_and_elevation_in_evaluators():
    base = rc.TaylorBernstein(4, 4)
    fine = rc.TaylorBernstein(4, 4, subdivisions=4, elevate=2)
    lo0, hi0 = base.bounds(sines, 2.0)
    lo1, hi1 = fine.bounds(sines, 2.0)
    assert np.all(hi1 <= hi0 + 1e-14) and np.all(lo1 >= lo0 - 1e-14)
    assert fine.constraint_values(sines, 2.0, -2, 2).shape == (2 * 4 * 4 * 2 * 7,)


def test_registry_and_costs():
    ev = rc.make_evaluator("chebyshev", order=4, intervals=8)
    assert isinstance(ev, rc.ChebyshevBernstein) and ev.function_evaluations == 40
    tb = rc.make_evaluator("taylor", order=4, intervals=8, expansion="mid")
    assert tb.jet_evaluations == 8 and tb.jet_order == 4 and tb.function_evaluations == 0
    with pytest.raises(NotFoundError, match="grid"):
        rc.make_evaluator("nope")
    with pytest.raises(InputError):
        rc.make_evaluator("grid", n_samples=10, order=3)


def test_method_registry_names_and_guarantees():
    """METHODS holds the motion's method names with their evaluators and descriptions, and
    its ``rigorous`` flag is what the bounds do: each non-rigorous method misses the dense
    range of one function (grid: an interior maximum between two samples; taylor and
    chebyshev at order 1: the convex exp(t) above their line at t = 1), the rigorous one
    contains all of them."""
    from repro.motion.scenario import METHODS as SCENARIO_METHODS

    assert tuple(rc.METHODS) == SCENARIO_METHODS
    assert all(m.description and m.name == k for k, m in rc.METHODS.items())
    assert dict(rc.EVALUATORS) == {k: m.evaluator for k, m in rc.METHODS.items()}
    assert {k for k, m in rc.METHODS.items() if m.rigorous} == {"taylor_model"}
    params = {"grid": {"n_samples": 2}}
    counterexample = {"grid": lambda t: tl.sin(3.0 * t), "taylor": tl.exp, "chebyshev": tl.exp}
    t = np.linspace(0.0, 1.0, 20001)
    for name, f in counterexample.items():
        v = np.asarray(f(t), dtype=float)
        for method in rc.METHODS.values():
            ev = rc.make_evaluator(method.name, **params.get(method.name,
                                                             {"order": 1, "intervals": 1}))
            lo, hi = ev.bounds(f, 1.0)
            contains = lo.min() <= v.min() and hi.max() >= v.max()
            if method.rigorous:
                assert contains, (name, method.name)
            elif method.name == name:
                assert not contains, name


def test_register_adds_a_method_and_refuses_non_evaluators():
    class Doubled(rc.GridSampling):
        name = "doubled"

    try:
        m = rc.register("doubled", Doubled, "grid with twice the samples", rigorous=False)
        assert rc.METHODS["doubled"] is m and rc.EVALUATORS["doubled"] is Doubled
        assert isinstance(rc.make_evaluator("doubled", n_samples=4), Doubled)
    finally:
        rc.METHODS.pop("doubled", None)
    assert "doubled" not in rc.EVALUATORS
    with pytest.raises(InputError, match="Evaluator"):
        rc.register("bad", dict)
    with pytest.raises(InputError, match="non-empty"):
        rc.register("", Doubled)


@pytest.mark.parametrize("bad", [
    lambda: rc.GridSampling(1),
    lambda: rc.GridSampling(2.5),
    lambda: rc.TaylorBernstein(-1, 4),
    lambda: rc.TaylorBernstein(3, 0),
    lambda: rc.TaylorBernstein(3, 4, expansion="end"),
    lambda: rc.TaylorBernstein(3, [0.0, 0.5, 0.4, 1.0]),
    lambda: rc.TaylorBernstein(3, [0.1, 0.5, 1.0]),
    lambda: rc.TaylorBernstein(3, [0.0, 0.5, 0.9]).bounds(sines, 1.0),
    lambda: rc.TaylorBernstein(3, 4).bounds(sines, -1.0),
    lambda: rc.TaylorBernstein(3, 4).constraint_values(sines, 1.0),
    lambda: rc.TaylorBernstein(3, 4).constraint_values(sines, 1.0, 1.0, 0.0),
    lambda: rc.TaylorBernstein(3, 4).constraint_values(sines, 1.0, upper=np.inf),
    lambda: rc.GridSampling(4).bounds(lambda t: np.ones((3, 2)), 1.0),
    lambda: rc.ChebyshevBernstein(3, 2).from_values(np.ones((3, 4))),
])
def test_bad_input_raises(bad):
    with pytest.raises(InputError):
        bad()
