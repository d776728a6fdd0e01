"""Tests of repro.bounds.taylor_model: containment, convergence, certify, margins.

References are independent of the method: dense sampling of f (the true
range contains the samples, so an enclosure must contain them), numpy jets,
scipy's B-spline / PPoly evaluation of the trajectories.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.interpolate import BSpline as ScipyBSpline
from scipy.interpolate import PPoly

from repro.bounds import (
    TaylorBernstein,
    TaylorModel,
    certificate_summary,
    certified_margin_loop,
    certify,
    enclose,
    make_evaluator,
    margin_constraint_values,
    remainder_margin,
    tightened_limits,
)
from repro.errors import DomainError, InputError
from repro.scalars import taylor as T
from repro.scalars.intervals import Interval

DENSE = 801  # samples per interval for the reference ranges


def _sampled_ranges(f, edges, n=DENSE):
    a, b = edges[:-1], edges[1:]
    t = a[:, None] + (b - a)[:, None] * np.linspace(0, 1, n)[None, :]
    v = np.asarray(f(t.ravel()), dtype=float)
    v = v.reshape(a.size, n, -1)
    return v.min(axis=1), v.max(axis=1)


# --------------------------------------------------------------------------- random functions
def _random_function(rng):
    """A seeded random composition of sin/cos/exp/polynomials, 2 outputs."""
    c = rng.normal(size=6)
    w = rng.uniform(0.5, 6.0, 3)
    p = rng.normal(size=4)
    kind = int(rng.integers(0, 4))

    def f(t):
        poly = p[0] + p[1] * t + p[2] * t * t + p[3] * t * t * t
        if kind == 0:
            y0 = c[0] * T.sin(w[0] * t + c[1]) * T.exp(0.3 * c[2] * t) + poly
        elif kind == 1:
            y0 = T.exp(T.sin(w[1] * t)) * c[3] + T.cos(w[2] * t * t)
        elif kind == 2:
            y0 = poly / (2.0 + T.sin(w[0] * t)) + c[4] * T.sqrt(1.0 + t * t)
        else:
            y0 = T.atan2(T.sin(w[0] * t), 2.0 + T.cos(w[1] * t)) + T.log(3.0 + T.cos(w[2] * t))
        y1 = T.cos(w[0] * T.sin(w[1] * t) + c[5]) * poly
        return T.stack([y0, y1], axis=-1)

    return f


def test_containment_on_random_functions_never_misses_while_taylor_bernstein_does():
    rng = np.random.default_rng(10)
    tm_miss = tb_miss = cases = 0
    for _ in range(60):
        f = _random_function(rng)
        order = int(rng.integers(1, 8))
        n_int = int(rng.integers(1, 12))
        expansion = str(rng.choice(["start", "mid"]))
        duration = float(rng.uniform(0.5, 2.5))
        edges = np.linspace(0, duration, n_int + 1)
        lo_s, hi_s = _sampled_ranges(f, edges)
        lo, hi = TaylorModel(order, n_int, expansion).bounds(f, duration)
        assert lo.shape == hi.shape == (n_int, 2)
        tm_miss += int(np.sum((lo > lo_s) | (hi < hi_s)))
        slo, shi = TaylorModel(order, n_int, expansion, subdivisions=3).bounds(f, duration)
        tm_miss += int(np.sum((slo > lo_s) | (shi < hi_s)))
        tol = 1e-9 * (1.0 + np.abs(lo) + np.abs(hi))  # pieces only tighten (up to rounding)
        assert np.all(slo >= lo - tol) and np.all(shi <= hi + tol)
        blo, bhi = TaylorBernstein(order, n_int, expansion).bounds(f, duration)
        tb_miss += int(np.sum((blo > lo_s + 1e-12) | (bhi < hi_s - 1e-12)))
        cases += lo.size
    assert tm_miss == 0
    assert tb_miss > 0.05 * cases  # the paper's bound misses: the test has teeth


def _two_link_arm_torques(n_ctrl=8, duration=2.0, seed=0):
    """Planar 2-link arm (full inverse dynamics, gravity along -y) along a seeded random
    cubic B-spline, written once with repro.scalars.taylor functions (floats, float jets and
    interval jets).  Returns (f, breakpoints [s])."""
    rng = np.random.default_rng(seed)
    k = 3
    knots = np.concatenate([np.zeros(k), np.linspace(0, duration, n_ctrl - k + 1),
                            np.full(k, duration)])
    ctrl = rng.uniform(-0.8, 0.8, (n_ctrl, 2))
    spl = ScipyBSpline(knots, ctrl, k)
    per_dim = [PPoly.from_spline(ScipyBSpline(knots, ctrl[:, d], k)) for d in range(2)]
    # coefficient arrays (deg + 1, n_knot_intervals, 2) of q, q', q'' (highest power first)
    pp = [np.stack([p.derivative(r).c if r else p.c for p in per_dim], axis=-1)
          for r in range(3)]
    breaks = per_dim[0].x[k: k + n_ctrl - k + 1]
    m1, m2, l1, lc1, lc2, i1, i2, g = 2.0, 1.5, 0.4, 0.2, 0.18, 0.03, 0.02, 9.81

    def poly_eval(p, t, span, start):
        c = p[:, span + k, :]  # (deg + 1, m, 2), highest power first
        x = (t - start)[..., None] if not isinstance(t, T.Jet) else (t - start)[:, None]
        v = c[0] + 0.0 * x
        for j in range(1, c.shape[0]):
            v = v * x + c[j]
        return v

    def f(t):
        if isinstance(t, T.Jet):
            c0 = t.coefficients[0]
            lo, hi = (c0.lo, c0.hi) if isinstance(c0, Interval) else (c0, c0)
        else:
            lo = hi = np.asarray(t, dtype=float)
        span = np.clip(np.searchsorted(breaks, lo, side="right") - 1, 0, breaks.size - 2)
        if np.any(hi > breaks[span + 1] * (1 + 1e-15)):
            raise InputError("an interval straddles a knot: put knots on the edges")
        start = breaks[span]
        q, qd, qdd = (poly_eval(p, t, span, start) for p in pp)
        q1, q2 = q[:, 0], q[:, 1]
        qd1, qd2 = qd[:, 0], qd[:, 1]
        qdd1, qdd2 = qdd[:, 0], qdd[:, 1]
        c2 = T.cos(q2)
        m11 = i1 + i2 + m1 * lc1**2 + m2 * (l1**2 + lc2**2 + 2 * l1 * lc2 * c2)
        m12 = i2 + m2 * (lc2**2 + l1 * lc2 * c2)
        m22 = i2 + m2 * lc2**2
        h = -m2 * l1 * lc2 * T.sin(q2)
        g12 = m2 * lc2 * g * T.cos(q1 + q2)
        g1 = (m1 * lc1 + m2 * l1) * g * T.cos(q1) + g12
        tau1 = m11 * qdd1 + m12 * qdd2 + h * qd2 * qd2 + 2.0 * h * qd1 * qd2 + g1
        tau2 = m12 * qdd1 + m22 * qdd2 - h * qd1 * qd1 + g12
        return T.stack([tau1, tau2], axis=-1)

    return f, breaks, spl


def test_two_link_arm_matches_scipy_and_is_contained():
    f, breaks, spl = _two_link_arm_torques(seed=3)
    # the float path reproduces scipy's spline values (sanity of the test function)
    t = np.linspace(0, 2.0, 57)
    q = spl(t)
    g12 = 1.5 * 0.18 * 9.81 * np.cos(q[:, 0] + q[:, 1])
    tau = f(t)
    assert np.all(np.isfinite(tau))
    qd, qdd = spl.derivative(1)(t), spl.derivative(2)(t)
    m12 = 0.02 + 1.5 * (0.18**2 + 0.4 * 0.18 * np.cos(q[:, 1]))
    h = -1.5 * 0.4 * 0.18 * np.sin(q[:, 1])
    ref2 = m12 * qdd[:, 0] + (0.02 + 1.5 * 0.18**2) * qdd[:, 1] - h * qd[:, 0] ** 2 + g12
    np.testing.assert_allclose(tau[:, 1], ref2, rtol=1e-12, atol=1e-12)
    misses = 0
    for seed in range(8):
        f, breaks, _ = _two_link_arm_torques(seed=seed)
        for refine, order in ((1, 2), (2, 4), (4, 3)):
            edges = np.unique(np.concatenate([np.linspace(breaks[i], breaks[i + 1], refine + 1)
                                              for i in range(breaks.size - 1)]))
            lo_s, hi_s = _sampled_ranges(f, edges, 401)
            for expansion in ("start", "mid"):
                lo, hi = TaylorModel(order, edges, expansion).bounds(f, 2.0)
                misses += int(np.sum((lo > lo_s) | (hi < hi_s)))
                assert np.all(np.isfinite(lo) & np.isfinite(hi))
                if refine == 4 and expansion == "mid":  # informative on short intervals
                    assert np.all(hi - lo < 2.0 * (hi_s - lo_s) + 1.0)
    assert misses == 0
    # an interval across a knot is refused by this f (the jet would be wrong there)
    with pytest.raises(InputError):
        TaylorModel(3, 1).bounds(f, 2.0)


# --------------------------------------------------------------------------- jets and intervals
def test_interval_jets_agree_with_numpy_jets_at_point_intervals():
    rng = np.random.default_rng(11)
    for _ in range(5):
        f = _random_function(rng)
        t0 = rng.uniform(0, 2, 7)
        jf = f(T.Jet.variable(t0, 6)).coefficients
        ji = f(T.Jet.variable(Interval(t0), 6)).coefficients
        assert isinstance(ji, Interval) and ji.shape == jf.shape
        assert np.all(ji.contains(jf))
        scale = 1.0 + np.abs(jf)
        assert np.max(ji.width() / scale) < 1e-9  # rounding slack only
        np.testing.assert_allclose(ji.mid(), jf, rtol=1e-12, atol=1e-12 * np.max(scale))


def test_enclosure_parts_and_polynomial_exactness():
    # a cubic: with order >= 3 the remainder is exactly 0 (top coefficient is 0)
    def f(t):
        return 1.0 - 2.0 * t + 0.5 * t * t * t

    e = enclose(f, np.array([0.0, 1.0]), np.array([1.0, 3.0]), 3, "mid")
    assert np.all(np.abs(e.remainder.lo) < 1e-300) and np.all(np.abs(e.remainder.hi) < 1e-300)
    tt = [np.linspace(0, 1, 20001), np.linspace(1, 3, 20001)]
    true_lo = np.array([f(t).min() for t in tt])
    true_hi = np.array([f(t).max() for t in tt])
    assert np.all(e.total.lo[:, 0] <= true_lo) and np.all(e.total.hi[:, 0] >= true_hi)
    # Bernstein enclosure of the polynomial equals the float conversion (repro.bounds.bernstein)
    from repro.bounds import bernstein

    a = e.coefficients.mid()
    for i, (lo, hi) in enumerate(((-0.5, 0.5), (-1.0, 1.0))):
        p = bernstein.power_to_bernstein(a[i, 0], interval=(lo, hi))
        assert np.all(e.bernstein[i, 0].contains(p) | (np.abs(e.bernstein[i, 0].mid() - p) < 1e-13))
    # registry and evaluator metadata
    ev = make_evaluator("taylor_model", order=3, intervals=4)
    assert isinstance(ev, TaylorModel) and ev.jet_evaluations == 8 and ev.jet_order == 4


def _slope(h, y):
    return float(np.polyfit(np.log(h), np.log(y), 1)[0])


def test_measured_convergence_orders():
    def f(t):
        return T.sin(3.0 * t) * T.exp(0.5 * t) + T.cos(2.0 * t)

    from scipy.optimize import minimize_scalar

    t_ext = minimize_scalar(lambda t: -f(t), bounds=(0.0, 1.0), method="bounded").x
    h = 0.4 / 2.0 ** np.arange(6)
    a = t_ext - 0.37 * h  # an interior maximum: the Bernstein excess is not zero
    for order in (2, 3, 4):
        e = enclose(f, a, a + h, order, "start")
        rem = e.remainder.width()[:, 0]
        s = _slope(h, rem)
        assert order + 0.7 < s < order + 1.3, (order, s)
        # excess of the polynomial enclosure over the true polynomial range: ~h^2
        poly_ex = []
        for i in range(h.size):
            tau = np.linspace(0, h[i], 4001)
            c = e.coefficients.mid()[i, 0]
            pv = np.polyval(c[::-1], tau)
            poly_ex.append((e.polynomial.hi[i, 0] - pv.max()) + (pv.min() - e.polynomial.lo[i, 0]))
        s2 = _slope(h[:4], np.array(poly_ex[:4]))
        assert 1.6 < s2 < 2.4, (order, s2)


# --------------------------------------------------------------------------- certify
def test_certify_finds_violation_between_grid_points():
    t_star, amp, sigma = 0.3711, 1.0, 0.002

    def f(t):
        return amp * T.exp(-((t - t_star) / sigma) ** 2) + 0.2 * T.sin(2.0 * t)

    edges = np.linspace(0, 1, 5)
    df = certify(f, edges, -0.5, 0.9, order=4, max_depth=8, samples=9)
    assert list(df.columns[:5]) == ["interval", "t_start", "t_end", "dim", "verdict"]
    # sample grid of the interval [0.25, 0.5] at spacing 1/32: all samples are far below 0.9
    grid = np.linspace(0.25, 0.5, 9)
    assert np.max(f(grid)) < 0.3
    row = df[df["interval"] == 1].iloc[0]
    assert row["verdict"] == "violated"
    assert abs(row["worst_time"] - t_star) < 2e-5  # the peak is within 1e-6 of t_star
    assert row["worst_value"] > 0.9 and row["worst_excess"] > 0.2
    assert row["lower_bound"] <= row["worst_value"] <= row["upper_bound"]
    others = df[df["interval"] != 1]
    assert set(others["verdict"]) == {"proved"}
    assert certificate_summary(df)["status"] == "violated"


def test_certify_proved_and_undecided_at_the_excess_of_max_depth():
    def f(t):
        return T.sin(2.0 * np.pi * t)

    edges = np.linspace(0, 1, 4)
    df = certify(f, edges, -1.2, 1.2, max_depth=3)
    assert set(df["verdict"]) == {"proved"} and np.all(df["margin"] > 0)
    assert np.all(df["lower_bound"] <= -0.999) or df["lower_bound"].min() <= -1.0
    # excess of the enclosure at max_depth around the maximum t = 0.25
    depth = 4
    order = 4
    h = (edges[1] - edges[0]) / 2**depth
    a = edges[0] + h * np.arange(2**depth)
    e = enclose(f, a, a + h, order, "mid", pieces=2)
    eps = float(np.max(e.total.hi[:, 0]) - 1.0)
    assert eps > 0
    within = certify(f, edges, -2.0, 1.0 + 0.5 * eps, order=order, max_depth=depth, pieces=2)
    assert within.loc[within["interval"] == 0, "verdict"].item() == "undecided"
    assert within.loc[within["interval"] == 0, "depth"].item() == depth
    beyond = certify(f, edges, -2.0, 1.0 + 1.5 * eps, order=order, max_depth=depth, pieces=2)
    assert beyond.loc[beyond["interval"] == 0, "verdict"].item() == "proved"
    assert beyond.loc[beyond["interval"] == 0, "depth"].item() > 0  # needed bisection
    touching = certify(f, edges, None, 1.0, order=order, max_depth=2)
    assert touching.loc[0, "verdict"] == "undecided"  # limit touched: never "violated"


def test_certify_bisects_through_domain_errors():
    # 1 / (1.05 + 2 sin(20 t) - sin(20 t)) is defined everywhere (denominator >= 0.05),
    # but the naive enclosure of the denominator over a long interval contains 0
    # (dependency): the interval evaluation raises DomainError there
    def f(t):
        s = T.sin(20.0 * t)
        return 1.0 / (1.05 + 2.0 * s - s)

    lo, hi = TaylorModel(3, 2).bounds(f, 1.0)
    assert np.all(np.isinf(lo)) and np.all(np.isinf(hi))
    df = certify(f, np.linspace(0, 1, 3), 0.0, 25.0, order=3, max_depth=10)
    assert set(df["verdict"]) == {"proved"}
    assert df["upper_bound"].max() >= 20.0  # true max 1 / 0.05 = 20


def test_bad_input_raises():
    def f(t):
        return T.sin(t)

    with pytest.raises(InputError):
        TaylorModel(-1, 4)
    with pytest.raises(InputError):
        TaylorModel(3, 4, expansion="end")
    with pytest.raises(InputError):
        TaylorModel(3, [0.0, 0.5, 0.4])
    with pytest.raises(InputError):
        certify(f, [0.0, 1.0, 1.0], -1, 1)
    with pytest.raises(InputError):
        certify(f, [0.0, 1.0], 1.0, -1.0)
    with pytest.raises(InputError):
        certify(f, [0.0, 1.0], [-1.0, -1.0, -1.0], 1.0)
    with pytest.raises(InputError):
        certify(f, [0.0, 1.0], None, None)
    with pytest.raises(InputError):
        certify(lambda t: np.ones((3, 3, 3)), [0.0, 1.0], -1, 1)
    with pytest.raises(InputError):
        enclose(f, np.array([1.0]), np.array([0.5]), 3)
    with pytest.raises(DomainError):
        TaylorModel(2, 1).bounds(lambda t: T.log(t - 0.5), 1.0)
    with pytest.raises(InputError):
        tightened_limits(-1.0, 1.0, np.ones((2, 1)), np.ones((2, 1)))


# --------------------------------------------------------------------------- margins
def test_remainder_margin_bounds_f_minus_float_taylor_polynomial():
    f, breaks, _ = _two_link_arm_torques(seed=5)
    edges = np.unique(np.concatenate([np.linspace(breaks[i], breaks[i + 1], 3)
                                      for i in range(breaks.size - 1)]))
    order = 3
    m_lo, m_hi = remainder_margin(f, edges, order, "start")
    a = TaylorBernstein(order, edges).taylor_coefficients(f, 2.0)  # float jets (the paper)
    worst = 0.0
    for i in range(edges.size - 1):
        t = np.linspace(edges[i], edges[i + 1], 301)
        tau = t - edges[i]
        p = np.stack([np.polyval(a[i, d, ::-1], tau) for d in range(2)], axis=-1)
        diff = f(t) - p
        assert np.all(diff <= m_hi[i] + 1e-12) and np.all(diff >= m_lo[i] - 1e-12)
        worst = max(worst, float(np.max(np.abs(diff))))
    assert worst > 1e-3 and np.max(m_hi) < 100 * worst  # the margin is real and informative
    lo_t, up_t = tightened_limits(-50.0, 50.0, m_lo, m_hi)
    assert lo_t.shape == up_t.shape == m_lo.shape and np.all(up_t <= 50.0)
    pb = TaylorBernstein(order, edges).bernstein_coefficients(f, 2.0)
    g0 = margin_constraint_values(pb, np.full(m_lo.shape, -50.0), np.full(m_lo.shape, 50.0))
    np.testing.assert_array_equal(g0, TaylorBernstein(order, edges).constraint_values(
        f, 2.0, -50.0, 50.0))


def test_certified_margin_loop_on_a_scaled_trajectory():
    """Toy optimiser: maximise the scale s of a torque profile s·τ(t) subject to the
    paper's constraint with tightened limits; round 0 (plain Taylor-Bernstein, coarse)
    violates the limit, the loop ends with a certified solution."""
    f0, breaks, _ = _two_link_arm_torques(seed=1)
    edges = np.unique(np.concatenate([np.linspace(breaks[i], breaks[i + 1], 3)
                                      for i in range(breaks.size - 1)]))
    order = 1  # two intervals per knot span, order 1, mid expansion: a large remainder
    limit = np.array([20.0, 8.0])
    tb = TaylorBernstein(order, edges, "mid")
    p_unit = tb.bernstein_coefficients(f0, 2.0)  # linear in s

    def quantity(s):
        return lambda t: s * f0(t)

    def solve(lower_t, upper_t, previous):
        # largest s >= 0 with lower_t <= s p <= upper_t for every Bernstein coefficient
        pos = p_unit > 0
        up = np.where(pos, upper_t[..., None] / np.where(pos, p_unit, 1), np.inf)
        lo = np.where(p_unit < 0, lower_t[..., None] / np.where(p_unit < 0, p_unit, 1), np.inf)
        return float(min(up.min(), lo.min()))

    res = certified_margin_loop(solve, quantity, edges, -limit, limit, order=order, dim=2,
                                max_rounds=6, expansion="mid")
    assert res.certified, res.rounds
    assert res.rounds.loc[0, "violated"] > 0  # the paper's constraint alone is violated
    assert len(res.rounds) >= 2
    s_final = res.solution
    s_paper = solve(-np.broadcast_to(limit, p_unit.shape[:2]),
                    np.broadcast_to(limit, p_unit.shape[:2]), None)
    assert s_final < s_paper
    # dense check of the certified solution
    lo_s, hi_s = _sampled_ranges(quantity(s_final), edges, 2001)
    assert np.all(hi_s <= limit) and np.all(lo_s >= -limit)
    assert certificate_summary(res.certificate)["status"] == "proved"


def test_spline_of_time_matches_bspline_and_certifies_a_pendulum():
    from repro.bounds import spline_of_time
    from repro.curves.bspline import BSpline

    spline = BSpline(3, 9, 3.0)
    P = np.random.default_rng(21).uniform(-1.0, 1.0, (9, 2))
    q_of_t = spline_of_time(spline, P)
    t = np.linspace(0, 3.0, 97)
    for r, v in enumerate(q_of_t(t)):
        np.testing.assert_allclose(v, spline.evaluate(P, t, r), rtol=1e-12, atol=1e-12)
    jet = q_of_t(T.Jet.variable(t[:-1], 3))[0].coefficients
    np.testing.assert_allclose(jet[0], spline.evaluate(P, t[:-1]), atol=1e-12)
    np.testing.assert_allclose(jet[1], spline.evaluate(P, t[:-1], 1), atol=1e-12)

    def torque(tt):  # two independent pendulums: I q'' + m g l cos q  [N·m]
        q, _, qdd = q_of_t(tt)
        return 0.05 * qdd + 2.0 * 9.81 * 0.3 * T.cos(q)

    bp = spline.breakpoints
    edges = np.unique(np.concatenate([np.linspace(bp[i], bp[i + 1], 3)
                                      for i in range(bp.size - 1)]))
    dense = torque(np.linspace(0, 3.0, 30001))
    peak = np.abs(dense).max(axis=0)
    ok = certify(torque, edges, -1.05 * peak, 1.05 * peak, max_depth=6)
    assert set(ok["verdict"]) == {"proved"}
    bad = certify(torque, edges, -0.97 * peak, 0.97 * peak, max_depth=6)
    viol = bad[bad["verdict"] == "violated"]
    assert len(viol) >= 2 and set(viol["dim"]) == {0, 1}
    v_true = torque(viol["worst_time"].to_numpy())[np.arange(len(viol)), viol["dim"].to_numpy()]
    np.testing.assert_allclose(v_true, viol["worst_value"], rtol=1e-12)
    assert np.all(np.abs(viol["worst_value"]) > 0.97 * peak[viol["dim"]])
    with pytest.raises(InputError):
        q_of_t(T.Jet.variable(Interval(np.array([0.2]), np.array([bp[1] + 0.1])), 2))
