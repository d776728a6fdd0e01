"""Tests of repro.scalars.intervals: containment against exact rationals and mpmath.iv.

Reference: ``mpmath.iv`` at 80-bit precision evaluates the *same* expression
on the *same* (exactly converted) input boxes; its interval must be contained
in ours, and ours may be wider only by rounding slack:
``width_ours <= width_mp + WIDTH_TOL * (1 + magnitude)`` with
``WIDTH_TOL = 1e-12`` (the operations are the same, so a looser result would
be a tightness bug, e.g. a missed extremum test in sin/cos).
"""

from __future__ import annotations

from fractions import Fraction

import numpy as np
import pytest
from mpmath import iv, mpf

from repro.errors import DomainError, InputError
from repro.scalars.intervals import (
    ARRAY_FUNCTIONS,
    Interval,
    atan2,
    cos,
    hull,
    intersection,
    sin,
)

iv.prec = 80
WIDTH_TOL = 1e-12


def _mp(lo: float, hi: float):
    return iv.mpf([mpf(float(lo)), mpf(float(hi))])


def _assert_encloses(ours: Interval, ref_lo: np.ndarray, ref_hi: np.ndarray, what: str) -> None:
    """ours ⊇ [ref_lo, ref_hi] and not much wider."""
    lo, hi = np.broadcast_to(ours.lo, ref_lo.shape), np.broadcast_to(ours.hi, ref_hi.shape)
    miss = (lo > ref_lo) | (hi < ref_hi)
    assert not miss.any(), f"{what}: containment lost at {np.argwhere(miss)[:5].ravel()}"
    mag = np.maximum(np.abs(ref_lo), np.abs(ref_hi))
    slack = (hi - lo) - (ref_hi - ref_lo)
    assert (slack <= WIDTH_TOL * (1 + mag)).all(), f"{what}: too wide by {slack.max():.3g}"


def _mp_endpoints(vals) -> tuple[np.ndarray, np.ndarray]:
    """mpmath intervals -> the float interval [floor(a), ceil(b)]: a float ``lo`` satisfies
    ``lo <= a`` exactly iff ``lo <= floor(a)`` (largest float <= a)."""
    lo = np.array([float(v.a) for v in vals])
    hi = np.array([float(v.b) for v in vals])
    lo_ok = np.array([mpf(float(v.a)) <= v.a for v in vals])
    hi_ok = np.array([mpf(float(v.b)) >= v.b for v in vals])
    lo = np.where(lo_ok, lo, np.nextafter(lo, -np.inf))
    hi = np.where(hi_ok, hi, np.nextafter(hi, np.inf))
    return lo, hi


# --------------------------------------------------------------------------- exact rationals
def test_outward_rounding_widens_where_float_excludes_the_truth():
    exact = Fraction(0.1) + Fraction(0.2)
    assert Fraction(0.1 + 0.2) != exact  # float addition rounds (up, here)
    assert Fraction(0.1 + 0.2) > exact  # a non-widened [0.1+0.2, 0.1+0.2] would exclude it
    s = Interval(0.1) + Interval(0.2)
    assert Fraction(float(s.lo)) <= exact <= Fraction(float(s.hi))
    assert float(s.hi) - float(s.lo) <= 4 * np.spacing(0.3)


def test_basic_operations_contain_exact_rational_results():
    rng = np.random.default_rng(1)
    a = rng.normal(size=300) * 10.0 ** rng.integers(-5, 5, 300)
    b = rng.normal(size=300) * 10.0 ** rng.integers(-5, 5, 300)
    w = rng.uniform(0, 1, 300) * np.abs(a)
    A = Interval(a - w, a + w)
    B = Interval(b, b)
    ops = {
        "+": (A + B, lambda x, y: x + y),
        "-": (A - B, lambda x, y: x - y),
        "*": (A * B, lambda x, y: x * y),
        "/": (A / B, lambda x, y: x / y),
    }
    for name, (res, op) in ops.items():
        for i in range(a.size):
            corners = [op(Fraction(float(x)), Fraction(float(b[i])))
                       for x in (A.lo[i], A.hi[i])]
            assert Fraction(float(res.lo[i])) <= min(corners), (name, i)
            assert Fraction(float(res.hi[i])) >= max(corners), (name, i)


def test_sum_and_matmul_contain_exact_rational_results():
    rng = np.random.default_rng(2)
    x = rng.normal(size=(4, 50)) * 10.0 ** rng.integers(-8, 8, (4, 50))
    s = Interval(x).sum(axis=1)
    for i in range(4):
        exact = sum(Fraction(float(v)) for v in x[i])
        assert Fraction(float(s.lo[i])) <= exact <= Fraction(float(s.hi[i]))
    a = rng.normal(size=(3, 6)) * 1e3
    b = rng.normal(size=(6, 2)) * 1e-3
    m = np.matmul(a, Interval(b))  # ndarray first: must dispatch to Interval
    assert isinstance(m, Interval) and m.shape == (3, 2)
    for i in range(3):
        for j in range(2):
            exact = sum(Fraction(float(a[i, k])) * Fraction(float(b[k, j])) for k in range(6))
            assert Fraction(float(m.lo[i, j])) <= exact <= Fraction(float(m.hi[i, j]))
    np.testing.assert_allclose(m.mid(), a @ b, rtol=1e-12)


def test_matmul_with_wide_intervals_matches_elementwise_products():
    rng = np.random.default_rng(3)
    c = rng.normal(size=(2, 3, 4))
    A = Interval(c - 0.5, c + 0.5)
    B = Interval(rng.normal(size=(4, 5)))
    M = A @ B
    ref = (A[..., :, :, None] * B[None, None, :, :]).sum(axis=-2)
    np.testing.assert_allclose(M.lo, ref.lo, rtol=1e-13)
    np.testing.assert_allclose(M.hi, ref.hi, rtol=1e-13)
    v = Interval(rng.normal(size=4))
    assert (A @ v).shape == (2, 3) and (v @ B).shape == (5,)


# --------------------------------------------------------------------------- mpmath reference
UNARY = ["sin", "cos", "exp_sin", "log1p2", "sqrt1p2", "sq", "cube", "inv2", "pow15", "neg",
         "abs", "atan"]
BINARY = ["add", "sub", "mul", "div", "atan2_up", "atan2_down", "atan2_right"]


def _random_expr(rng, depth):
    if depth == 0 or rng.random() < 0.2:
        return ("x",) if rng.random() < 0.7 else ("c", float(rng.uniform(-3, 3)))
    if rng.random() < 0.5:
        return (str(rng.choice(UNARY)), _random_expr(rng, depth - 1))
    return (str(rng.choice(BINARY)), _random_expr(rng, depth - 1), _random_expr(rng, depth - 1))


def _eval(e, x, lib):
    op = e[0]
    if op == "x":
        return x
    if op == "c":
        return lib["const"](e[1])
    args = [_eval(a, x, lib) for a in e[1:]]
    return lib[op](*args)


def _lib_ours():
    one = 1.0
    return {
        "const": lambda c: c,
        "sin": np.sin, "cos": np.cos, "exp_sin": lambda a: np.exp(np.sin(a)),
        "log1p2": lambda a: np.log(one + np.square(a)),
        "sqrt1p2": lambda a: np.sqrt(one + a**2),
        "sq": lambda a: a**2, "cube": lambda a: a**3,
        "inv2": lambda a: (one + np.square(a)) ** -2,
        "pow15": lambda a: (one + np.square(a)) ** 1.5,
        "neg": lambda a: -a, "abs": np.abs, "atan": np.arctan,
        "add": lambda a, b: a + b, "sub": lambda a, b: a - b, "mul": lambda a, b: a * b,
        "div": lambda a, b: a / (2.0 + np.cos(b)),
        "atan2_up": lambda a, b: np.arctan2(one + np.square(a), b),
        "atan2_down": lambda a, b: np.arctan2(-(one + np.square(a)), b),
        "atan2_right": lambda a, b: np.arctan2(a, one + np.square(b)),
    }


def _lib_mp():
    one = iv.mpf(1)
    return {
        "const": lambda c: iv.mpf(c),
        "sin": iv.sin, "cos": iv.cos, "exp_sin": lambda a: iv.exp(iv.sin(a)),
        "log1p2": lambda a: iv.log(one + a**2),
        "sqrt1p2": lambda a: iv.sqrt(one + a**2),
        "sq": lambda a: a**2, "cube": lambda a: a**3,
        "inv2": lambda a: (one + a**2) ** -2,
        "pow15": lambda a: iv.exp(iv.mpf(1.5) * iv.log(one + a**2)),
        "neg": lambda a: -a, "abs": abs, "atan": lambda a: iv.atan2(a, one),
        "add": lambda a, b: a + b, "sub": lambda a, b: a - b, "mul": lambda a, b: a * b,
        "div": lambda a, b: a / (iv.mpf(2) + iv.cos(b)),
        "atan2_up": lambda a, b: iv.atan2(one + a**2, b),
        "atan2_down": lambda a, b: iv.atan2(-(one + a**2), b),
        "atan2_right": lambda a, b: iv.atan2(a, one + b**2),
    }


def test_random_expressions_against_mpmath_iv():
    rng = np.random.default_rng(4)
    ours_lib, mp_lib = _lib_ours(), _lib_mp()
    n_boxes = 40
    checked = 0
    for _ in range(40):
        e = _random_expr(rng, 3)
        c = rng.uniform(-4, 4, n_boxes)
        r = 10.0 ** rng.uniform(-10, 0.5, n_boxes)
        x = Interval(c - r, c + r)
        ours = _eval(e, x, ours_lib)
        if not isinstance(ours, Interval):
            continue
        ours = Interval(np.broadcast_to(ours.lo, (n_boxes,)), np.broadcast_to(ours.hi, (n_boxes,)))
        ref = [_eval(e, _mp(x.lo[i], x.hi[i]), mp_lib) for i in range(n_boxes)]
        lo, hi = _mp_endpoints(ref)
        _assert_encloses(ours, lo, hi, repr(e))
        checked += 1
    assert checked >= 30


@pytest.mark.parametrize("fn, mpfn", [(sin, iv.sin), (cos, iv.cos)])
def test_sin_cos_wide_and_extremal_arguments(fn, mpfn):
    rng = np.random.default_rng(5)
    c = np.concatenate([rng.uniform(-20, 20, 200), rng.uniform(-1e6, 1e6, 50),
                        np.pi / 2 * np.arange(-8, 9)])
    r = np.concatenate([10.0 ** rng.uniform(-12, 1.2, 250), np.full(17, 1e-9)])
    x = Interval(c - r, c + r)
    ours = fn(x)
    ref = [mpfn(_mp(x.lo[i], x.hi[i])) for i in range(c.size)]
    lo, hi = _mp_endpoints(ref)
    _assert_encloses(ours, lo, hi, fn.__name__)
    # wider than 2π: exactly [-1, 1]; a narrow interval around a maximum reaches 1
    full = fn(Interval(0.3, 0.3 + 6.3))
    assert float(full.lo) == -1.0 and float(full.hi) == 1.0
    peak = np.pi / 2 if fn is sin else 2 * np.pi
    top = fn(Interval(peak - 1e-3, peak + 1e-3))
    assert float(top.hi) == 1.0 and float(top.lo) < 1.0 - 4e-7


def test_atan2_quadrants_and_branch_cut():
    rng = np.random.default_rng(6)
    n = 300
    cy, cx = rng.uniform(-3, 3, n), rng.uniform(-3, 3, n)
    cy[:20] = rng.uniform(-1e-3, 1e-3, 20)  # straddling the negative x axis (branch cut)
    cx[:20] = -rng.uniform(0.5, 3, 20)
    r = 10.0 ** rng.uniform(-8, -0.5, n)
    r[:20] = 1e-2
    y, x = Interval(cy - r, cy + r), Interval(cx - r, cx + r)
    keep = ~(x.contains_zero() & y.contains_zero())
    cut = (x.lo < 0) & (y.lo < 0) & (y.hi >= 0)
    ours = atan2(y[keep], x[keep])
    ref = [iv.atan2(_mp(y.lo[i], y.hi[i]), _mp(x.lo[i], x.hi[i]))
           for i in np.flatnonzero(keep & ~cut)]
    lo, hi = _mp_endpoints(ref)
    _assert_encloses(ours[~cut[keep]], lo, hi, "atan2")
    assert cut.any()
    # across the cut: the hull [-π, π]; check true samples are inside
    c_idx = np.flatnonzero(cut)
    wrap = atan2(y[c_idx], x[c_idx])
    assert np.all(wrap.lo <= -np.pi) and np.all(wrap.hi >= np.pi)
    # y = 0 on the negative x axis is π (not -π), also for a -0.0 endpoint
    on_cut = atan2(Interval(-0.0, 0.0), Interval(-2.0, -1.0))
    assert float(on_cut.lo) > 3.14 and float(on_cut.hi) >= np.pi
    with pytest.raises(DomainError):
        atan2(Interval(-1.0, 1.0), Interval(-1.0, 1.0))


# --------------------------------------------------------------------------- tight powers, domains
def test_powers_tight_and_domains():
    x = Interval(-2.0, 1.0)
    sq = x**2
    assert float(sq.lo) == 0.0 and 4.0 <= float(sq.hi) <= np.nextafter(4.0, 5) * (1 + 1e-15)
    assert float((x * x).lo) < 0  # the naive product is not tight; the power is
    cube = x**3
    assert float(cube.lo) <= -8.0 and float(cube.hi) >= 1.0 and float(cube.hi) < 1.0 + 1e-14
    neg_sq = Interval(-3.0, -2.0) ** 2
    assert float(neg_sq.lo) <= 4.0 < float(neg_sq.lo) + 1e-14 and float(neg_sq.hi) >= 9.0
    with pytest.raises(DomainError):
        Interval(-1.0, 1.0) ** -1
    with pytest.raises(DomainError):
        Interval(-1.0, 1.0) ** 0.5
    with pytest.raises(DomainError):
        np.log(Interval(0.0, 1.0))
    with pytest.raises(DomainError):
        np.sqrt(Interval(-1e-300, 1.0))
    with pytest.raises(DomainError):
        1.0 / Interval(-1.0, 2.0)
    with pytest.raises(DomainError):
        Interval(1.0, 2.0) / 0.0
    # Interval exponent: [2, 3] ** [1, 2] = [2, 9]
    p = Interval(2.0, 3.0) ** Interval(1.0, 2.0)
    assert float(p.lo) <= 2.0 < float(p.lo) + 1e-13 and float(p.hi) >= 9.0
    # mixed integer / real exponent arrays
    m = Interval(np.array([-2.0, 4.0])) ** np.array([3.0, 0.5])
    assert m.contains(np.array([-8.0, 2.0])).all()


def test_bad_input_raises():
    with pytest.raises(InputError):
        Interval(2.0, 1.0)
    with pytest.raises(InputError):
        Interval(np.nan, 1.0)
    with pytest.raises(InputError):
        Interval(np.zeros(3), np.ones(2))
    with pytest.raises(InputError):
        Interval("a")
    with pytest.raises(TypeError):
        bool(Interval(1.0, 2.0) == 1.0)
    with pytest.raises(TypeError):
        np.asarray(Interval(1.0, 2.0), dtype=float)
    with pytest.raises(DomainError):
        intersection(Interval(0.0, 1.0), Interval(2.0, 3.0))


# --------------------------------------------------------------------------- array behaviour
def test_array_behaviour_and_numpy_functions():
    rng = np.random.default_rng(7)
    lo = rng.normal(size=(2, 3, 4))
    x = Interval(lo, lo + 1.0)
    assert x.shape == (2, 3, 4) and x.ndim == 3 and x.size == 24 and len(x) == 2
    np.testing.assert_array_equal(x[1, :, 2].lo, lo[1, :, 2])
    np.testing.assert_array_equal(x.T.lo, lo.T)
    np.testing.assert_array_equal(x.transpose(1, 0, 2).hi, lo.transpose(1, 0, 2) + 1)
    np.testing.assert_array_equal(x.reshape(6, 4).lo, lo.reshape(6, 4))
    np.testing.assert_array_equal(np.moveaxis(x, 0, -1).lo, np.moveaxis(lo, 0, -1))
    np.testing.assert_array_equal(np.expand_dims(x, 1).lo, np.expand_dims(lo, 1))
    np.testing.assert_array_equal(np.broadcast_to(x[0], (5, 3, 4)).lo,
                                  np.broadcast_to(lo[0], (5, 3, 4)))
    np.testing.assert_array_equal(np.reshape(x, (4, 6)).hi, np.reshape(lo + 1, (4, 6)))
    np.testing.assert_array_equal(np.transpose(x).lo, lo.T)
    st = np.stack([x[0], lo[1]], axis=1)  # Interval and float array mixed
    assert isinstance(st, Interval) and st.shape == (3, 2, 4)
    cc = np.concatenate([x, lo], axis=0)
    assert cc.shape == (4, 3, 4) and np.array_equal(cc.hi[2:], lo)
    s = np.sum(x, axis=(0, 2))
    np.testing.assert_allclose(s.lo, lo.sum(axis=(0, 2)), rtol=1e-12)
    assert (s.hi - s.lo >= 8.0).all()
    assert np.sum(x).shape == () and x.sum(axis=1, keepdims=True).shape == (2, 1, 4)
    # broadcasting with floats, arrays and intervals; ndarray on the left dispatches here
    y = np.arange(4.0) * x + 1.0 - x[0, 0]
    assert isinstance(y, Interval) and y.shape == (2, 3, 4)
    z = np.arange(4.0) - x
    assert isinstance(z, Interval) and np.allclose(z.hi, np.arange(4.0) - lo, rtol=1e-15)
    w = np.arange(1.0, 5.0) / Interval(1.0, 2.0)
    assert isinstance(w, Interval) and w.contains(np.arange(1.0, 5.0) / 1.5).all()
    # setitem, where, zeros_like, cross
    x2 = x.copy()
    x2[0] = 0.0
    assert np.all(x2.lo[0] == 0) and np.all(x2.hi[0] == 0) and np.all(x.hi[0] != 0)
    wh = np.where(lo > 0, x, Interval(-1.0, 1.0))
    assert np.all(wh.lo[lo <= 0] == -1.0)
    assert isinstance(np.zeros_like(x), Interval)
    a, b = rng.normal(size=(5, 3)), rng.normal(size=(5, 3))
    cr = np.cross(Interval(a), b)
    assert cr.contains(np.cross(a, b)).all() and (cr.width() < 1e-14).all()
    h = hull(Interval(0.0, 1.0), Interval(3.0, 4.0), 5.0)
    assert float(h.lo) == 0.0 and float(h.hi) == 5.0
    for f in (np.stack, np.concatenate, np.sum, np.matmul, np.moveaxis, np.broadcast_to,
              np.reshape, np.expand_dims, np.transpose):
        assert f in ARRAY_FUNCTIONS or f is np.matmul


def test_min_max_width_mid_contains_subset():
    a = Interval(np.array([0.0, -2.0]), np.array([1.0, 3.0]))
    b = Interval(np.array([0.5, -1.0]), np.array([0.7, 4.0]))
    assert np.array_equal(np.minimum(a, b).lo, [0.0, -2.0])
    assert np.array_equal(np.maximum(a, b).hi, [1.0, 4.0])
    assert np.all(a.width() >= [1.0, 5.0]) and np.array_equal(a.mid(), [0.5, 0.5])
    assert np.array_equal(b.subset(a), [True, False])
    assert np.array_equal(a.contains([1.0, 3.5]), [True, False])
    assert np.array_equal(np.abs(Interval(-3.0, 1.0)).lo, 0.0)
