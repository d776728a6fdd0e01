"""Tests of repro.scalars.taylor (truncated Taylor arithmetic) and repro.scalars.polynomials.

References: mpmath.taylor (high-precision numerical differentiation, 30
digits), closed-form series, numpy.polynomial.polynomial, CasADi's own
evaluation and differentiation, finite differences.
"""

from __future__ import annotations

import math

import casadi as ca
import mpmath
import numpy as np
import numpy.polynomial.polynomial as P
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from repro.errors import DomainError, InputError
from repro.scalars import taylor as T
from repro.scalars.coefficients import as_value
from repro.scalars.polynomials import (
    poly_antiderivative,
    poly_derivative,
    poly_eval,
    poly_integral,
    poly_mul,
)
from repro.scalars.taylor import Jet
from tests.helpers import finite_differences as fdiff

mpmath.mp.dps = 30


class MP:
    """mpmath namespace with the function names of repro.scalars.taylor."""

    sin = staticmethod(mpmath.sin)
    cos = staticmethod(mpmath.cos)
    tan = staticmethod(mpmath.tan)
    exp = staticmethod(mpmath.exp)
    log = staticmethod(mpmath.log)
    sqrt = staticmethod(mpmath.sqrt)
    atan2 = staticmethod(mpmath.atan2)
    atan = staticmethod(mpmath.atan)
    asin = staticmethod(mpmath.asin)
    acos = staticmethod(mpmath.acos)
    sinh = staticmethod(mpmath.sinh)
    cosh = staticmethod(mpmath.cosh)
    tanh = staticmethod(mpmath.tanh)

    @staticmethod
    def power(x, p):
        return mpmath.power(x, p)


# (name, f(t, ops), expansion points); every f is written once for both namespaces
FUNCTIONS = [
    ("exp", lambda t, m: m.exp(t), [-0.7, 0.0, 1.3]),
    ("sin", lambda t, m: m.sin(t), [-2.0, 0.0, 0.4]),
    ("cos", lambda t, m: m.cos(t), [-2.0, 0.0, 0.4]),
    ("tan", lambda t, m: m.tan(t), [-1.0, 0.0, 0.7]),
    ("log", lambda t, m: m.log(t), [0.3, 1.0, 4.0]),
    ("sqrt", lambda t, m: m.sqrt(t), [0.2, 1.0, 9.0]),
    ("recip", lambda t, m: 1 / (1 + t), [-0.5, 0.0, 2.0]),
    ("atan2", lambda t, m: m.atan2(m.sin(t) + 0.3, t * t - 1.0), [-0.8, 0.1, 2.0]),
    ("atan", lambda t, m: m.atan(t), [-1.5, 0.0, 0.5]),
    ("asin", lambda t, m: m.asin(t), [-0.6, 0.0, 0.3]),
    ("acos", lambda t, m: m.acos(t), [-0.6, 0.0, 0.3]),
    ("sinh_cosh_tanh", lambda t, m: m.sinh(t) * m.cosh(t) + m.tanh(t), [-0.5, 0.2]),
    ("ipow3", lambda t, m: (t - 0.5) ** 3, [-1.0, 0.5, 2.0]),
    ("ipow_neg", lambda t, m: (t + 2.0) ** -3, [-1.0, 0.5]),
    ("rpow", lambda t, m: m.power(t, 2.5), [0.3, 1.7]),
    ("rpow_neg", lambda t, m: m.power(t, -0.7), [0.3, 1.7]),
    ("jet_exponent", lambda t, m: m.power(t, m.sin(t) + 2.0), [0.5, 1.5]),
    ("const_base", lambda t, m: 2.0**t, [-1.0, 0.5]),
    ("sin_exp", lambda t, m: m.sin(m.exp(t)), [-1.0, 0.3, 1.1]),
    ("product", lambda t, m: m.exp(t) * m.log(1 + t * t) * m.cos(3 * t), [-0.4, 0.9]),
    ("quotient", lambda t, m: (m.sin(t) - 2.0) / (m.cos(t) + 3.0 * t * t + 1.0), [-0.4, 0.9]),
]


def _reference(f, t0: float, order: int) -> np.ndarray:
    return np.array(
        [float(c) for c in mpmath.taylor(lambda x: f(x, MP), mpmath.mpf(t0), order)]
    )


@pytest.mark.parametrize("name,f,points", FUNCTIONS, ids=[x[0] for x in FUNCTIONS])
def test_series_against_mpmath(name, f, points):
    order = 6
    t0 = np.array(points)
    jet = f(Jet.variable(t0, order), T)
    assert isinstance(jet, Jet) and jet.shape == t0.shape and jet.order == order
    for i, p in enumerate(points):
        ref = _reference(f, p, order)
        np.testing.assert_allclose(
            jet.coefficients[:, i], ref, rtol=1e-11, atol=1e-12 * np.abs(ref).max(), err_msg=name
        )


def test_closed_form_series():
    n = 10
    k = np.arange(n + 1)
    fact = np.array([math.factorial(i) for i in k], dtype=float)
    t = Jet.variable(0.0, n)
    np.testing.assert_allclose(T.exp(t).coefficients, 1 / fact, rtol=1e-15)
    s, c = T.sincos(t)
    sin_ref = np.where(k % 2 == 1, (-1.0) ** ((k - 1) // 2) / fact, 0.0)
    cos_ref = np.where(k % 2 == 0, (-1.0) ** (k // 2) / fact, 0.0)
    np.testing.assert_allclose(s.coefficients, sin_ref, atol=1e-16)
    np.testing.assert_allclose(c.coefficients, cos_ref, atol=1e-16)
    np.testing.assert_allclose((1 / (1 + t)).coefficients, (-1.0) ** k, rtol=1e-14)
    log_ref = np.concatenate([[0.0], (-1.0) ** (k[1:] + 1) / k[1:]])
    np.testing.assert_allclose(T.log(1 + t).coefficients, log_ref, rtol=1e-14)
    # (1 + t)^p: generalised binomial coefficients
    for p in (0.5, 2.5, -1.5):
        ref = np.array([float(mpmath.binomial(p, int(i))) for i in k])
        np.testing.assert_allclose(T.power(1 + t, p).coefficients, ref, rtol=1e-13, atol=1e-15)
    np.testing.assert_allclose(T.sqrt(1 + t).coefficients, (1 + t).__pow__(0.5).coefficients)


@settings(max_examples=25, derandomize=True, deadline=None)
@given(
    seed=st.integers(0, 10_000),
    t0=st.floats(-1.0, 1.0),
    order=st.integers(0, 7),
)
def test_random_compositions_against_mpmath(seed, t0, order):
    rng = np.random.default_rng(seed)
    # safe unary maps (no domain issue for any real argument)
    unary = [
        lambda x, m: m.sin(x),
        lambda x, m: m.cos(x),
        lambda x, m: m.exp(0.5 * x),
        lambda x, m: m.atan(x),
        lambda x, m: m.sqrt(1.0 + x * x),
        lambda x, m: m.log(2.0 + m.sin(x)),
        lambda x, m: 1.0 / (1.5 + m.cos(x)),
        lambda x, m: m.atan2(x, 2.0 + x * x),
        lambda x, m: (x - 0.2) ** 3,
    ]
    picks = rng.integers(0, len(unary), size=3)
    coef = rng.uniform(-1.5, 1.5, size=3)

    def f(t, m):
        x = t
        for p, a in zip(picks, coef, strict=True):
            x = unary[p](a * x + 0.1, m) * (1.0 + 0.5 * t)
        return x

    jet = f(Jet.variable(t0, order), T)
    ref = _reference(f, t0, order)
    scale = max(1.0, np.abs(ref).max())
    np.testing.assert_allclose(jet.coefficients, ref, rtol=1e-9, atol=1e-11 * scale)


def test_derivatives_and_evaluate():
    t0 = np.array([0.2, -0.3])
    order = 5
    jet = T.exp(T.sin(Jet.variable(t0, order)))
    for i, p in enumerate(t0):
        ref = [
            float(mpmath.diff(lambda x: mpmath.exp(mpmath.sin(x)), p, k)) for k in range(order + 1)
        ]
        np.testing.assert_allclose(jet.derivatives()[:, i], ref, rtol=1e-11)
        np.testing.assert_allclose(jet.taylor_derivative(3)[i], ref[3], rtol=1e-11)
    d = jet.differentiate()
    assert d.order == order - 1
    np.testing.assert_allclose(d.coefficients[0], jet.coefficients[1])
    tau = np.array([0.01, -0.02])
    np.testing.assert_allclose(jet.evaluate(tau), P.polyval(tau, jet.coefficients, tensor=False))
    # evaluation approximates the function with error O(tau^(n+1))
    err = np.abs(jet.evaluate(tau) - np.exp(np.sin(t0 + tau)))
    assert np.all(err < 1e-10)
    integ = jet.integrate(1.5)
    assert integ.order == order + 1
    np.testing.assert_allclose(integ.differentiate().coefficients, jet.coefficients)
    np.testing.assert_allclose(integ.coefficients[0], 1.5)


def test_batch_equals_loop_and_broadcasting():
    rng = np.random.default_rng(1)
    t0 = rng.uniform(-1, 1, size=(4, 3))
    a = rng.uniform(0.5, 2.0, size=3)

    def f(t):
        return T.atan2(T.sin(a * t), T.exp(t) + 1.0) * T.sqrt(t * t + a) / (2.0 + T.cos(t))

    batch = f(Jet.variable(t0, 4))
    assert batch.shape == (4, 3)
    for i in range(4):
        for j in range(3):
            def g(t, j=j):
                return T.atan2(T.sin(a[j] * t), T.exp(t) + 1.0) * T.sqrt(t * t + a[j]) / (
                    2.0 + T.cos(t)
                )

            single = g(Jet.variable(t0[i, j], 4))
            np.testing.assert_allclose(batch.coefficients[:, i, j], single.coefficients, rtol=1e-14)
    # broadcasting of jets of different value ndim (values aligned, not degrees)
    x = Jet.variable(np.array([0.1, 0.2, 0.3]), 3)
    y = Jet.variable(np.array([[1.0], [2.0]]), 3)
    z = x * y + x / y - y
    assert z.shape == (2, 3)
    np.testing.assert_allclose(
        z.coefficients[:, 1, 2], (x[2] * y[1, 0] + x[2] / y[1, 0] - y[1, 0]).coefficients
    )
    # numpy arrays on the left are deferred to the jet (not made object arrays)
    w = np.array([1.0, 2.0, 3.0]) * x + np.ones(3)
    assert isinstance(w, Jet)
    np.testing.assert_allclose(w.coefficients, (x * [1.0, 2.0, 3.0] + 1.0).coefficients)
    assert isinstance(np.sin(x), Jet)
    np.testing.assert_allclose(np.sin(x).coefficients, T.sin(x).coefficients)


def _rot(axis, q):
    c, s = T.cos(q), T.sin(q)
    one, zero = T.ones_like(q), T.zeros_like(q)
    if axis == "z":
        rows = [[c, -s, zero], [s, c, zero], [zero, zero, one]]
    else:
        rows = [[c, zero, s], [zero, one, zero], [-s, zero, c]]
    return T.stack([T.stack(r, axis=-1) for r in rows], axis=-2)


def test_matmul_stack_cross_against_full_products():
    rng = np.random.default_rng(2)
    order = 4
    t = Jet.variable(rng.uniform(0, 1, size=7), order)
    R1, R2 = _rot("z", 1.3 * t), _rot("y", T.sin(t))
    assert R1.shape == (7, 3, 3)
    R = R1 @ R2
    # reference: exact polynomial matrix products per entry (numpy), truncated
    ref = np.zeros((order + 1, 7, 3, 3))
    for b in range(7):
        for i in range(3):
            for k in range(3):
                acc = np.zeros(2 * order + 1)
                for j in range(3):
                    prod = P.polymul(R1.coefficients[:, b, i, j], R2.coefficients[:, b, j, k])
                    acc[: prod.size] += prod
                ref[:, b, i, k] = acc[: order + 1]
    np.testing.assert_allclose(R.coefficients, ref, atol=1e-14)
    # rotation matrices stay orthogonal up to order n
    eye = R @ R.transpose(0, 2, 1)
    np.testing.assert_allclose(eye.coefficients[0], np.broadcast_to(np.eye(3), (7, 3, 3)),
                               atol=1e-14)
    np.testing.assert_allclose(eye.coefficients[1:], 0.0, atol=1e-13)
    # matrix @ vector, vector @ matrix, constants on either side
    v = T.stack([t, T.cos(t), 1.0], axis=-1)
    Rv = T.matvec(R, v)
    assert Rv.shape == (7, 3)
    np.testing.assert_allclose((R @ v[..., None])[..., 0].coefficients, Rv.coefficients)
    np.testing.assert_allclose(Rv.coefficients, T.sum(R * v[:, None, :], axis=-1).coefficients,
                               atol=1e-14)
    vR = (v[:, None, :] @ R)[:, 0]
    np.testing.assert_allclose(vR.coefficients, T.sum(v[:, :, None] * R, axis=1).coefficients,
                               atol=1e-14)
    M = rng.normal(size=(3, 3))
    np.testing.assert_allclose(T.matvec(M, v).coefficients,
                               np.einsum("ij,kbj->kbi", M, v.coefficients))
    np.testing.assert_allclose((v @ M).coefficients, np.einsum("kbj,ji->kbi", v.coefficients, M))
    np.testing.assert_allclose((M @ v[0]).coefficients,
                               np.einsum("ij,kj->ki", M, v[0].coefficients))
    np.testing.assert_allclose((v[0] @ R[0]).coefficients, vR[0].coefficients)
    # cross product: coefficient 0 is the cross product of values; derivative rule
    w = T.stack([T.sin(t), t * t, T.exp(-t)], axis=-1)
    c = T.cross(v, w)
    np.testing.assert_allclose(c.coefficients[0], np.cross(v.coefficients[0], w.coefficients[0]))
    np.testing.assert_allclose(
        c.coefficients[1],
        np.cross(v.coefficients[1], w.coefficients[0])
        + np.cross(v.coefficients[0], w.coefficients[1]),
    )
    np.testing.assert_allclose(T.dot(v, w).coefficients, T.sum(v * w, axis=-1).coefficients)
    np.testing.assert_allclose(T.cross(np.eye(3)[0], np.eye(3)[1]), [0, 0, 1])
    # concatenate and stack shapes, indexing
    cc = T.concatenate([v, w], axis=-1)
    assert cc.shape == (7, 6)
    np.testing.assert_allclose(cc[:, 3:].coefficients, w.coefficients)
    assert T.stack([v, w], axis=1).shape == (7, 2, 3)
    assert R.reshape(7, 9).shape == (7, 9) and R.T.shape == (3, 3, 7)
    assert len(R) == 7 and R.size == 63 and R.ndim == 3
    np.testing.assert_allclose(R.mT.coefficients, np.swapaxes(R.coefficients, -1, -2))
    np.testing.assert_allclose(R.swapaxes(0, 1).coefficients, np.swapaxes(R.coefficients, 1, 2))
    np.testing.assert_allclose(R.transpose(2, 0, 1).coefficients,
                               np.transpose(R.coefficients, (0, 3, 1, 2)))


def test_value_level_functions_accept_floats_and_arrays():
    x = np.array([0.3, 1.2])
    np.testing.assert_allclose(T.sin(x), np.sin(x))
    np.testing.assert_allclose(T.atan2(x, 1.0 - x), np.arctan2(x, 1.0 - x))
    np.testing.assert_allclose(T.power(x, 1.5), x**1.5)
    np.testing.assert_allclose(T.matmul(np.eye(2), x), x)
    assert T.order_of(x) is None and T.order_of([x, Jet.variable(0.0, 3)]) == 3
    # stack broadcasts on every backend (a scalar beside a batch)
    np.testing.assert_allclose(T.stack([x, 1.0], axis=-1), [[0.3, 1.0], [1.2, 1.0]])
    with pytest.raises(InputError):
        T.stack([x, np.zeros(3)])
    # a list mixing jets and floats is stacked
    t = Jet.variable(0.5, 2)
    s = T.sin([t, 0.3])
    assert isinstance(s, Jet) and s.shape == (2,)
    np.testing.assert_allclose(s.coefficients[:, 1], [np.sin(0.3), 0, 0])


def test_domain_errors():
    t = Jet.variable(np.array([0.0, 1.0]), 3)
    with pytest.raises(DomainError):
        1.0 / t
    with pytest.raises(DomainError):
        T.log(t)
    with pytest.raises(DomainError):
        T.log(t - 2.0)
    with pytest.raises(DomainError):
        T.sqrt(t)
    with pytest.raises(DomainError):
        t**0.5
    with pytest.raises(DomainError):
        (t - 0.5) ** 1.5
    with pytest.raises(DomainError):
        T.atan2(t, t)
    with pytest.raises(DomainError):
        T.asin(t)
    with pytest.raises(DomainError):
        t / 0.0
    with pytest.raises(DomainError):
        t ** Jet.variable(1.0, 3)
    with pytest.raises(DomainError):
        T.log(np.array([1.0, -1.0]))
    with pytest.raises(DomainError):
        T.power(-1.0, 0.5)
    # integer powers of non-positive constant terms are fine
    np.testing.assert_allclose(((t - 1.0) ** 3).coefficients[:, 0], [-1.0, 3.0, -3.0, 1.0])
    np.testing.assert_allclose((t ** 2.0).coefficients[:, 0], [0.0, 0.0, 1.0, 0.0])


def test_bad_input():
    a, b = Jet.variable(0.1, 3), Jet.variable(0.1, 4)
    for op in (lambda: a + b, lambda: a * b, lambda: a / b, lambda: T.atan2(a, b),
               lambda: T.stack([a, b]), lambda: a @ b, lambda: T.order_of([a, [b]])):
        with pytest.raises(InputError, match="orders"):
            op()
    with pytest.raises(InputError):
        Jet([[1.0, np.nan]])
    with pytest.raises(InputError):
        Jet(np.zeros((0, 3)))
    with pytest.raises(InputError):
        Jet(3.0)
    with pytest.raises(InputError):
        Jet.variable(0.0, -1)
    with pytest.raises(InputError):
        Jet.variable(0.0, 2.5)
    x = Jet.variable(np.zeros(3), 2)
    with pytest.raises(InputError):
        x + np.zeros(4)
    with pytest.raises(InputError):
        x * Jet.variable(np.zeros(2), 2)
    with pytest.raises(InputError):
        T.matmul(x, np.zeros((2, 2)))
    with pytest.raises(InputError):
        T.matmul(Jet.variable(0.0, 2), np.zeros((2, 2)))
    with pytest.raises(InputError):
        T.cross(x[:2], x[:2])
    with pytest.raises(InputError):
        T.stack([x, x[:2]])
    with pytest.raises(InputError):
        x.reshape(4)
    with pytest.raises(InputError):
        x.sum(axis=1)
    with pytest.raises(InputError):
        x.taylor_derivative(3)
    with pytest.raises(InputError):
        Jet.constant(1.0, 0).differentiate()
    with pytest.raises(InputError, match="NaN"):
        x + np.array([1.0, np.nan, 0.0])
    with pytest.raises(InputError):
        x * float("inf")
    with pytest.raises(InputError):
        x.evaluate(np.nan)
    with pytest.raises(InputError):
        x + "a"
    with pytest.raises(InputError):
        T.power(Jet.variable(1.0, 2), np.array([np.nan]))
    with pytest.raises(InputError):
        Jet.variable(np.zeros((2, 2)), 2).mT.swapaxes(0, 2)
    with pytest.raises(InputError):
        _ = x.mT
    with pytest.raises(TypeError):
        np.asarray(x)
    with pytest.raises(TypeError):
        bool(x)
    with pytest.raises(TypeError):
        len(Jet.variable(0.0, 1))


# --------------------------------------------------------------------------
# CasADi backend
# --------------------------------------------------------------------------


def _chain_fn(q):
    """A composite used for backend comparisons: q has shape (3,)."""
    s, c = T.sincos(q[0])
    r = T.sqrt(1.0 + q[1] * q[1])
    return T.stack([
        s * r + T.atan2(q[2], 2.0 + c),
        T.exp(0.3 * q[0]) * T.log(2.0 + q[1] * q[1]) / (1.5 + c),
        q[2] ** 3 + q[1] ** 2 * s + (2.0 + q[0]) ** 1.5,
    ])


def test_casadi_backend_matches_numpy_and_jacobian():
    order = 4
    rng = np.random.default_rng(3)
    x = ca.SX.sym("x", (order + 1) * 3)
    q = T.sx_jet(x, order, (3,))
    assert q.coefficients.dtype == object and q.shape == (3,)
    out = _chain_fn(q)
    flat = T.to_casadi(out)
    assert flat.shape == ((order + 1) * 3, 1)
    f = ca.Function("f", [x], [flat])
    J = ca.Function("J", [x], [ca.jacobian(flat, x)])
    for _ in range(3):
        xv = rng.uniform(-0.8, 0.8, size=(order + 1) * 3)
        qn = Jet(xv.reshape(order + 1, 3))
        ref = _chain_fn(qn)
        got = np.asarray(f(xv)).reshape(order + 1, 3)
        np.testing.assert_allclose(got, ref.coefficients, rtol=1e-13, atol=1e-14)
        # exact CasADi Jacobian vs central finite differences of the numpy backend
        Jn = np.asarray(J(xv))
        Jfd = fdiff.jacobian(
            lambda z: _chain_fn(Jet(z.reshape(order + 1, 3))).coefficients, xv)
        np.testing.assert_allclose(Jn, Jfd, rtol=1e-6, atol=1e-7)


def test_casadi_variable_time_and_matrix_layouts():
    order = 3
    t0 = ca.SX.sym("t0")
    t = Jet.variable(t0, order)
    y = T.atan2(T.sin(t), T.cos(2.0 * t) + 2.0) * T.exp(t)
    f = ca.Function("f", [t0], [T.to_casadi(y)])
    for v in (-0.4, 0.7):
        ref = (lambda tt: T.atan2(T.sin(tt), T.cos(2.0 * tt) + 2.0) * T.exp(tt))(
            Jet.variable(v, order)
        )
        np.testing.assert_allclose(np.asarray(f(v)).ravel(), ref.coefficients, rtol=1e-13)
    # matrix layout (order + 1, size): row = degree; round trip through to_casadi
    M = ca.SX.sym("M", order + 1, 2)
    j = T.sx_jet(M, order, (2,))
    assert str(j.coefficients[1, 0]) == str(M[1, 0])
    back = T.to_casadi(j)
    assert str(back[2 * 2 + 1]) == str(M[2, 1])
    # DM gives a numeric jet
    d = T.sx_jet(ca.DM(np.arange(8.0)), order, (2,))
    assert d.coefficients.dtype == float
    np.testing.assert_allclose(d.coefficients, np.arange(8.0).reshape(4, 2))
    with pytest.raises(InputError):
        T.sx_jet(ca.SX.sym("z", 5), order, (2,))
    with pytest.raises(InputError):
        T.sx_jet("z", order, (2,), symbol_type="XX")


def test_casadi_mx_backend():
    order = 3
    x = ca.MX.sym("x", (order + 1) * 3)
    q = T.sx_jet(x, order, (3,))
    out = _chain_fn(q)
    R = _rot("z", q[0]) @ _rot("y", q[1])
    f = ca.Function("f", [x], [T.to_casadi(out), T.to_casadi(R)])
    xv = np.linspace(-0.5, 0.6, (order + 1) * 3)
    qn = Jet(xv.reshape(order + 1, 3))
    got, gotR = f(xv)
    np.testing.assert_allclose(
        np.asarray(got).reshape(order + 1, 3), _chain_fn(qn).coefficients, rtol=1e-13
    )
    Rn = _rot("z", qn[0]) @ _rot("y", qn[1])
    np.testing.assert_allclose(np.asarray(gotR).reshape(order + 1, 3, 3), Rn.coefficients,
                               atol=1e-14)


def test_mpmath_object_backend():
    # object arrays of mpmath numbers: a 30-digit backend through the same code
    order = 6
    t = Jet(np.array([mpmath.mpf("0.3"), mpmath.mpf(1)] + [mpmath.mpf(0)] * (order - 1),
                     dtype=object))
    y = T.sin(T.exp(t)) / T.sqrt(1 + t * t) + T.atan2(t, 2.0)
    ref = mpmath.taylor(
        lambda s: mpmath.sin(mpmath.exp(s)) / mpmath.sqrt(1 + s * s) + mpmath.atan2(s, 2),
        mpmath.mpf("0.3"), order,
    )
    for a, b in zip(y.coefficients, ref, strict=True):
        assert abs(a - b) < mpmath.mpf(10) ** -25 * max(1, abs(b))


# --------------------------------------------------------------------------
# exact polynomial helpers
# --------------------------------------------------------------------------


@settings(max_examples=20, derandomize=True, deadline=None)
@given(n=st.integers(0, 8), m=st.integers(0, 8), seed=st.integers(0, 1000))
def test_poly_mul_integral_against_numpy(n, m, seed):
    rng = np.random.default_rng(seed)
    a = rng.normal(size=(n + 1, 4))
    b = rng.normal(size=(m + 1, 4))
    c = poly_mul(a, b)
    assert c.shape == (n + m + 1, 4)
    lo, hi = -0.3, rng.uniform(0.1, 2.0)
    for i in range(4):
        np.testing.assert_allclose(c[:, i], P.polymul(a[:, i], b[:, i]), atol=1e-13)
        anti = P.polyint(a[:, i])
        ref = P.polyval(hi, anti) - P.polyval(lo, anti)
        np.testing.assert_allclose(poly_integral(a, lo, hi)[i], ref, rtol=1e-12, atol=1e-13)
        np.testing.assert_allclose(poly_derivative(a)[:, i], P.polyder(a[:, i]) if n else [0.0])
        np.testing.assert_allclose(poly_antiderivative(a, 2.0)[:, i], P.polyint(a[:, i], k=2.0))
        np.testing.assert_allclose(poly_eval(a, 0.7)[i], P.polyval(0.7, a[:, i]))
    # degree-last layout
    np.testing.assert_allclose(poly_mul(a.T, b.T, axis=-1), c.T)
    np.testing.assert_allclose(poly_integral(a.T, lo, hi, axis=-1), poly_integral(a, lo, hi))


def test_full_product_and_integral_of_jets():
    order = 3
    t = Jet.variable(np.array([0.0, 0.5]), order)
    g = T.sin(t) + t * t
    sq = g.full_product(g)
    assert sq.shape == (2 * order + 1, 2)
    for i in range(2):
        np.testing.assert_allclose(sq[:, i], P.polymul(g.coefficients[:, i], g.coefficients[:, i]))
    # ∫ g(τ)² dτ over [0, dt] exactly vs. fine quadrature of the polynomial
    dt = np.array([0.2, 0.4])
    exact = poly_integral(sq, 0.0, dt)
    from scipy.integrate import quad

    for i in range(2):
        ref = quad(lambda s, i=i: P.polyval(s, g.coefficients[:, i]) ** 2, 0.0, dt[i])[0]
        np.testing.assert_allclose(exact[i], ref, rtol=1e-12)
    np.testing.assert_allclose(g.integral(0.0, dt), [
        quad(lambda s, i=i: P.polyval(s, g.coefficients[:, i]), 0.0, dt[i])[0] for i in range(2)
    ], rtol=1e-12)
    # symbolic coefficients and symbolic interval length
    x = ca.SX.sym("x", order + 1)
    h = ca.SX.sym("h")
    js = T.sx_jet(x, order)
    val = poly_integral(js.full_product(js), 0.0, h)
    f = ca.Function("f", [x, h], [val])
    xv = np.array([0.3, -1.0, 0.5, 2.0])
    ref = quad(lambda s: P.polyval(s, xv) ** 2, 0.0, 0.7)[0]
    np.testing.assert_allclose(float(f(xv, 0.7)), ref, rtol=1e-12)
    with pytest.raises(InputError):
        poly_mul(np.zeros((2, 3)), np.zeros((2, 4)))
    with pytest.raises(InputError):
        poly_integral(np.zeros((2, 3)), 0.0, np.ones(4))


# --------------------------------------------------------------------------
# the coefficient protocol: a strict array type that allows only the declared API
# --------------------------------------------------------------------------


class StrictArray(np.lib.mixins.NDArrayOperatorsMixin):
    """Float array that fails on any numpy ufunc/function outside the
    declared coefficient protocol (stands in for repro.scalars.intervals.Interval)."""

    def __init__(self, a):
        self.a = np.asarray(a, dtype=float)

    shape = property(lambda self: self.a.shape)
    ndim = property(lambda self: self.a.ndim)

    def __getitem__(self, idx):
        return StrictArray(self.a[idx])

    def __array__(self, *args, **kwargs):
        raise AssertionError("implicit conversion of a coefficient array")

    @staticmethod
    def _unwrap(x):
        if isinstance(x, StrictArray):
            return x.a
        if isinstance(x, (list, tuple)):
            return type(x)(StrictArray._unwrap(e) for e in x)
        return x

    def __array_ufunc__(self, ufunc, method, *inputs, **kwargs):
        if method != "__call__" or ufunc.__name__ not in T.COEFFICIENT_UFUNCS or kwargs:
            raise AssertionError(f"undeclared ufunc use: {ufunc.__name__}.{method} {kwargs}")
        return StrictArray(ufunc(*self._unwrap(inputs)))

    def __array_function__(self, func, types, args, kwargs):
        if func.__name__ not in T.COEFFICIENT_API:
            raise AssertionError(f"undeclared numpy function: {func.__name__}")
        allowed = {"axis", "keepdims"}
        if set(kwargs) - allowed:
            raise AssertionError(f"undeclared keyword of {func.__name__}: {set(kwargs)}")
        out = func(*self._unwrap(args), **kwargs)
        return StrictArray(out)


def _protocol_workload(t):
    R = _rot("z", t) @ _rot("y", 0.5 * t)
    v = T.stack([t, T.cos(t), 1.0], axis=-1)
    w = T.matvec(R, v)
    return T.concatenate([
        T.stack([
            T.exp(t) / (2.0 + T.sin(t)),
            T.log(1.5 + t) * T.sqrt(2.0 + t * t),
            T.atan2(t + 0.2, 1.0 - t) + T.atan(t) + T.asin(0.3 * t) + T.tanh(t),
            (1.2 + t) ** 2.5 + (1.0 + t) ** -2 + 2.0 ** t + (1.5 + t) ** (t + 1.0),
            T.dot(v, T.cross(v, w + 1.0)) + T.sum(R.reshape(2, 9), axis=-1) + T.norm(v),
        ], axis=-1),
        w,
        (R * 2.0 - 1.0).T.transpose()[..., 0, :],
    ], axis=-1)


def test_coefficient_protocol_strict_backend():
    order = 4
    t0 = np.array([0.1, 0.4])
    ref = _protocol_workload(Jet.variable(t0, order))
    strict = _protocol_workload(Jet.variable(StrictArray(t0), order))
    assert isinstance(strict.coefficients, StrictArray)
    np.testing.assert_allclose(strict.coefficients.a, ref.coefficients, rtol=1e-14, atol=1e-15)
    assert isinstance(strict.evaluate(0.1), StrictArray)
    np.testing.assert_allclose(strict.evaluate(0.1).a, ref.evaluate(0.1), rtol=1e-14)
    np.testing.assert_allclose(strict.derivatives().a, ref.derivatives())
    np.testing.assert_allclose(strict.differentiate().coefficients.a,
                               ref.differentiate().coefficients)
    np.testing.assert_allclose(poly_integral(strict.coefficients, 0.0, 0.3).a,
                               poly_integral(ref.coefficients, 0.0, 0.3))
    np.testing.assert_allclose(strict.full_product(strict).a, ref.full_product(ref))


def test_symbolic_backend_skips_numeric_domain_checks():
    # log/sqrt/division of symbols: no numeric test is possible, none is made
    x = T.sx_jet("x", 2)
    y = T.log(x) + T.sqrt(x) + 1.0 / x + x**0.3
    f = ca.Function("f", [T.to_casadi(x)], [T.to_casadi(y)])
    xv = np.array([2.0, 0.5, -0.25])
    ref = (lambda j: T.log(j) + T.sqrt(j) + 1.0 / j + j**0.3)(Jet(xv))
    np.testing.assert_allclose(np.asarray(f(xv)).ravel(), ref.coefficients, rtol=1e-13)


def test_powers_special_cases():
    t = Jet.variable(np.array([-0.5, 0.7]), 5)
    np.testing.assert_allclose((t**0).coefficients, Jet.constant(np.ones(2), 5).coefficients)
    np.testing.assert_allclose((t**1).coefficients, t.coefficients)
    np.testing.assert_allclose((t**7).coefficients, (t * t * t * t * t * t * t).coefficients,
                               rtol=1e-13)
    np.testing.assert_allclose((t**-2).coefficients, (1.0 / (t * t)).coefficients, rtol=1e-13)
    # a 0-d integer-valued array exponent is an integer power (negative base allowed)
    np.testing.assert_allclose((t ** np.array(3.0)).coefficients, (t**3).coefficients)
    u = 1.0 + t * t
    p = np.array([0.5, -1.3])
    got = T.power(u, p)
    for i in range(2):
        ref = _reference(lambda s, m, i=i: m.power(1 + s * s, float(p[i])), float(t.value[i]), 5)
        np.testing.assert_allclose(got.coefficients[:, i], ref, rtol=1e-12, atol=1e-15)


@settings(max_examples=15, derandomize=True, deadline=None)
@given(
    shape_a=st.sampled_from([(), (3,), (2, 1), (2, 3)]),
    shape_b=st.sampled_from([(), (3,), (1, 3), (2, 3)]),
    jet_b=st.booleans(),
)
def test_binary_broadcasting_matches_loop(shape_a, shape_b, jet_b):
    rng = np.random.default_rng(7)
    order = 3
    a = T.exp(Jet.variable(rng.uniform(-1, 1, size=shape_a), order))
    bv = rng.uniform(1, 2, size=shape_b)
    b = T.sin(Jet.variable(bv, order)) + 2.0 if jet_b else bv
    out_shape = np.broadcast_shapes(shape_a, shape_b)
    for op in (lambda x, y: x + y, lambda x, y: x - y, lambda x, y: x * y,
               lambda x, y: x / y, lambda x, y: T.atan2(x, y)):
        r = op(a, b)
        assert r.shape == out_shape
        for idx in np.ndindex(*out_shape):
            ia = idx[len(idx) - len(shape_a):]
            ia = tuple(0 if s == 1 else i for i, s in zip(ia, shape_a, strict=True))
            ib = idx[len(idx) - len(shape_b):]
            ib = tuple(0 if s == 1 else i for i, s in zip(ib, shape_b, strict=True))
            single = op(a[ia], b[ib] if jet_b else float(bv[ib]))
            np.testing.assert_allclose(r[idx].coefficients, single.coefficients, rtol=1e-14)


def _chain_positions(th, lengths):
    """Planar chain: joint positions [m] from relative joint angles [rad]."""
    x = y = phi = 0.0
    pts = []
    for i, length in enumerate(lengths):
        phi = phi + th[i]
        s, c = T.sincos(phi)
        x = x + length * c
        y = y + length * s
        pts.append(T.stack([x, y]))
    return T.stack(pts)


def test_planar_chain_casadi_against_mpmath(capsys):
    """The representative composite of the module docstring: a planar 5-link
    chain at order 4 with SX coefficients; values vs mpmath derivatives of the
    closed form, exact Jacobian vs finite differences; prints graph size/time."""
    import time

    order, lengths = 4, (0.3, 0.25, 0.2, 0.15, 0.1)
    t_build = time.perf_counter()
    th = T.sx_jet("th", order, (5,))
    pos = _chain_positions(th, lengths)
    x = T.to_casadi(th)
    f = ca.Function("chain", [x], [T.to_casadi(pos)])
    t_build = time.perf_counter() - t_build
    assert pos.shape == (5, 2)
    rng = np.random.default_rng(11)
    xv = rng.uniform(-1, 1, size=(order + 1) * 5)
    got = np.asarray(f(xv)).reshape(order + 1, 5, 2)
    # reference: joint angles are the polynomials θ_i(τ) = Σ_k x[k, i] τ^k
    X = xv.reshape(order + 1, 5)

    def pos_ref(tau, joint, coord):
        phi = mpmath.mpf(0)
        acc = mpmath.mpf(0)
        for i in range(joint + 1):
            phi += mpmath.polyval(list(X[:, i]), tau, asc=True)
            acc += lengths[i] * (mpmath.cos(phi) if coord == 0 else mpmath.sin(phi))
        return acc

    for joint in (0, 2, 4):
        for coord in (0, 1):
            series = mpmath.taylor(lambda s, j=joint, c=coord: pos_ref(s, j, c), 0, order)
            ref = [float(c) for c in series]
            np.testing.assert_allclose(got[:, joint, coord], ref, rtol=1e-11, atol=1e-13)
    J = np.asarray(ca.Function("J", [x], [ca.jacobian(T.to_casadi(pos), x)])(xv))
    for i in (0, 7, 24):
        fd = fdiff.jacobian(f, xv, columns=[i])[:, 0]
        np.testing.assert_allclose(J[:, i], fd, rtol=1e-6, atol=1e-8)
    with capsys.disabled():
        print(f"\n[taylor] planar 5-link chain, order {order}: {f.n_nodes()} SX nodes, "
              f"{f.n_instructions()} instructions, build {t_build * 1e3:.1f} ms")


def test_interval_backend_encloses_exact_coefficients():
    from repro.scalars.intervals import Interval

    order = 5

    def f(t, m):
        return (m.sin(m.exp(t)) / (2.0 + m.cos(t)) + m.atan2(t, 1.5) + m.sqrt(1.0 + t * t)
                + m.power(1.5 + t * t, 0.3) + m.log(2.0 + t) * t**3)

    t0 = np.array([0.25, -0.5])
    # point intervals: the enclosure contains the exact (30-digit) coefficients
    jet = f(Jet.variable(Interval.point(t0), order), T)
    assert isinstance(jet.coefficients, Interval)
    lo, hi = jet.coefficients.lo, jet.coefficients.hi
    for i, p in enumerate(t0):
        ref = mpmath.taylor(lambda s: f(s, MP), mpmath.mpf(float(p)), order)
        for k in range(order + 1):
            assert mpmath.mpf(lo[k, i]) <= ref[k] <= mpmath.mpf(hi[k, i])
    assert np.max(hi - lo) < 1e-12
    # a wide constant term: coefficients over [t0, t0 + h] enclose every point's coefficients
    h = 0.1
    wide = _protocol_workload(Jet.variable(Interval(t0, t0 + h), order))
    for s in np.linspace(0.0, h, 9):
        point = _protocol_workload(Jet.variable(t0 + s, order))
        assert np.all(wide.coefficients.contains(point.coefficients))


@pytest.mark.parametrize("kind", ["SX", "MX"])
def test_casadi_backends_on_the_full_workload(kind):
    """Every function of the protocol workload runs on SX and on MX
    coefficients and agrees with the numpy backend."""
    order = 3
    t0 = getattr(ca, kind).sym("t0", 2)
    jet = _protocol_workload(Jet.variable(as_value(t0), order))
    f = ca.Function("w", [t0], [T.to_casadi(jet)])
    for tv in ([0.1, 0.4], [-0.3, 0.2]):
        ref = _protocol_workload(Jet.variable(np.array(tv), order))
        got = np.asarray(f(tv)).reshape(ref.coefficients.shape)
        np.testing.assert_allclose(got, ref.coefficients, rtol=1e-12, atol=1e-13)


def test_order_zero_and_value_level_agree_with_numpy():
    x = np.array([0.3, 0.8])
    j = Jet.variable(x, 0)
    cases = [
        (T.sin, np.sin), (T.cos, np.cos), (T.tan, np.tan), (T.exp, np.exp), (T.log, np.log),
        (T.sqrt, np.sqrt), (T.atan, np.arctan), (T.asin, np.arcsin), (T.acos, np.arccos),
        (T.sinh, np.sinh), (T.cosh, np.cosh), (T.tanh, np.tanh), (T.square, np.square),
        (lambda v: T.power(v, 2.5), lambda v: v**2.5), (lambda v: 1.0 / v, lambda v: 1.0 / v),
        (lambda v: T.atan2(v, v - 0.5), lambda v: np.arctan2(v, v - 0.5)),
    ]
    for fj, fn in cases:
        out = fj(j)
        assert isinstance(out, Jet) and out.order == 0
        np.testing.assert_allclose(out.coefficients[0], fn(x), rtol=1e-15)
        np.testing.assert_allclose(fj(x), fn(x), rtol=1e-15)  # the same code on arrays


def test_to_casadi_numeric_and_from_casadi_alias():
    j = T.exp(Jet.variable(np.array([0.0, 1.0]), 2))
    v = T.to_casadi(j)
    assert isinstance(v, ca.SX) and v.shape == (6, 1)
    np.testing.assert_allclose(np.asarray(ca.DM(v)).ravel(), j.coefficients.reshape(-1))
    back = Jet.from_casadi(ca.DM(v), 2, (2,))
    np.testing.assert_allclose(back.coefficients, j.coefficients)
    with pytest.raises(InputError):
        T.to_casadi(np.zeros(3))
    with pytest.raises(InputError):
        T.sx_jet(3.0, 2)


def test_skew_is_the_cross_product_matrix_on_floats_casadi_and_jets():
    """skew(p) @ x equals np.cross(p, x) batched, on CasADi scalars, and on jets (whose
    coefficients are compared with T.cross of the same jets)."""
    rng = np.random.default_rng(7)
    p, x = rng.normal(size=(4, 5, 3)), rng.normal(size=(4, 5, 3))
    S = T.skew(p)
    assert S.shape == (4, 5, 3, 3)
    np.testing.assert_allclose(np.einsum("...ij,...j->...i", S, x), np.cross(p, x), atol=1e-15)
    np.testing.assert_array_equal(S, -np.swapaxes(S, -1, -2))
    sym = ca.SX.sym("p", 3)
    Ssx = T.skew(np.array([sym[i] for i in range(3)], dtype=object))
    f = ca.Function("S", [sym], [ca.vertcat(*[Ssx[i, j] for i in range(3) for j in range(3)])])
    np.testing.assert_allclose(np.asarray(f(p[0, 0])).reshape(3, 3), S[0, 0], atol=0.0)
    jp = Jet(rng.normal(size=(3, 5, 3)))
    jx = Jet(rng.normal(size=(3, 5, 3)))
    via_skew = T.matvec(T.skew(jp), jx)
    np.testing.assert_allclose(via_skew.coefficients, T.cross(jp, jx).coefficients, atol=1e-14)
    with pytest.raises(InputError, match="length 3"):
        T.skew(np.zeros(4))
