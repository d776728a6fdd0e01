"""Elementary functions of jets: sin, cos, tan, exp, log, sqrt, atan2, asin, acos, powers, ...

Each function accepts floats, numpy arrays, CasADi values and jets (of every
coefficient backend, :mod:`repro.scalars.coefficients`).  On a jet it is the
Taylor series of the composition, computed by the classical recurrences of
automatic differentiation (one pass per degree, batched over the value
shape): for ``y = exp(x)``, ``k y_k = Σ_{j=1..k} j x_j y_{k-j}``; for sin and
cos one coupled recurrence; log, sqrt and real powers by the recurrence of
their differential equation; atan2, asin and acos by integrating the jet of
their derivative.  Every constant inside a recurrence is an exact small
integer, so interval coefficients stay rigorous; the only other constant is
the caller's (a real exponent p, multiplied once).

Domain checks (log / sqrt / real powers of a non-positive constant term,
atan2 of two zero constant terms, |asin argument| >= 1, ...) are done only
for the numeric float backend and raise :class:`repro.errors.DomainError`;
the symbolic and interval backends are trusted (or check for themselves).
The functions implement ``np.sin(jet)`` and the like (registered in
:data:`repro.scalars.jet.JET_UFUNCS`).
"""

from __future__ import annotations

import numbers
from typing import Any

import numpy as np

from repro.errors import InputError
from repro.scalars.arithmetic import divide, integer_power, multiply, reciprocal_coefficients
from repro.scalars.arrays import asjet, lift, value_level
from repro.scalars.coefficients import (
    align_pair,
    align_values,
    as_value,
    broadcast_error,
    degree_weights,
    domain_check,
    elementwise,
    is_float_backend,
    is_numeric_value,
    quiet_divide,
    rowdot,
)
from repro.scalars.jet import JET_UFUNCS, Jet, implements, order_of, wrap

__all__ = [
    "acos",
    "asin",
    "atan",
    "atan2",
    "cos",
    "cosh",
    "exp",
    "log",
    "power",
    "sin",
    "sincos",
    "sinh",
    "sqrt",
    "square",
    "tan",
    "tanh",
]


def _integrate_rows(c0: Any, d: Any) -> Jet:
    """Jet with constant row ``c0`` and derivative coefficients ``d`` (order n - 1)."""
    m = d.shape[0]
    if m == 0:
        return wrap(c0)
    body = d / degree_weights([k + 1 for k in range(m)], len(d.shape) - 1)
    return wrap(np.concatenate([c0 + body[0:1] * 0.0, body], axis=0))


def _jet_exp(x: Jet) -> Jet:
    c = x.coefficients
    n = x.order
    da = c * degree_weights(range(n + 1), x.ndim)  # j a_j
    rows = [elementwise("exp", c[0:1])]
    for k in range(1, n + 1):
        rows.append(rowdot(da[1 : k + 1], np.concatenate(rows[::-1], axis=0)) / float(k))
    return wrap(np.concatenate(rows, axis=0))


def _jet_log(x: Jet) -> Jet:
    c = x.coefficients
    n = x.order
    a0 = c[0:1]
    if is_float_backend(c):
        domain_check(a0 <= 0.0, "log of a jet whose constant term is <= 0")
    rows = [elementwise("log", a0)]
    dl: list[Any] = []  # j l_j
    for k in range(1, n + 1):
        num = c[k : k + 1] * float(k)
        if k > 1:
            num = num - rowdot(np.concatenate(dl, axis=0), c[k - 1 : 0 : -1])
        lk = quiet_divide(num, a0 * float(k))
        rows.append(lk)
        dl.append(lk * float(k))
    return wrap(np.concatenate(rows, axis=0))


def _jet_sqrt(x: Jet) -> Jet:
    c = x.coefficients
    n = x.order
    a0 = c[0:1]
    if is_float_backend(c):
        if n >= 1:
            domain_check(a0 <= 0.0, "sqrt of a jet whose constant term is <= 0")
        else:
            domain_check(a0 < 0.0, "sqrt of a negative number")
    s0 = elementwise("sqrt", a0)
    rows = [s0]
    if n >= 1:
        two_s0 = s0 * 2.0
        for k in range(1, n + 1):
            num = c[k : k + 1]
            if k > 1:
                s = np.concatenate(rows[1:k], axis=0)
                num = num - rowdot(s, s[::-1])
            rows.append(quiet_divide(num, two_s0))
    return wrap(np.concatenate(rows, axis=0))


def _jet_rpow(x: Jet, p: Any) -> Jet:
    """``x ** p`` for a real (non-integer or array) exponent p: requires c0 > 0."""
    c = x.coefficients
    n = x.order
    a0 = c[0:1]
    pv = np.asarray(p, dtype=float)
    if not np.all(np.isfinite(pv)):
        raise InputError(f"p: exponent must be finite, got {p!r}")
    nd = max(x.ndim, pv.ndim)
    c = align_values(c, nd)
    a0 = c[0:1]
    if is_float_backend(c):
        domain_check(a0 <= 0.0, "real power of a jet whose constant term is <= 0")
        y0 = np.power(a0, pv)
    else:
        y0 = elementwise("exp", elementwise("log", a0) * pv)
    rows = [y0]
    ja = c * degree_weights(range(n + 1), nd)  # j a_j (exact integer weights)
    for k in range(1, n + 1):
        # k a0 y_k = p Σ_j j a_j y_{k-j} + Σ_j (j - k) a_j y_{k-j}, j = 1..k: only
        # exact integer weights and one product with p (rigorous for intervals)
        ys = np.concatenate(rows[::-1], axis=0)  # y_{k-1}, ..., y_0
        s1 = rowdot(ja[1 : k + 1], ys)
        s2 = rowdot(c[1 : k + 1] * degree_weights([j - k for j in range(1, k + 1)], nd), ys)
        rows.append(quiet_divide(s1 * pv + s2, a0 * float(k)))
    return wrap(np.concatenate(rows, axis=0))


def _jet_sincos(x: Jet) -> tuple[Jet, Jet]:
    c = x.coefficients
    n = x.order
    da = c * degree_weights(range(n + 1), x.ndim)
    s_rows = [elementwise("sin", c[0:1])]
    c_rows = [elementwise("cos", c[0:1])]
    for k in range(1, n + 1):
        d = da[1 : k + 1]
        sk = rowdot(d, np.concatenate(c_rows[::-1], axis=0)) / float(k)
        ck = rowdot(d, np.concatenate(s_rows[::-1], axis=0)) / float(-k)
        s_rows.append(sk)
        c_rows.append(ck)
    return (
        wrap(np.concatenate(s_rows, axis=0)),
        wrap(np.concatenate(c_rows, axis=0)),
    )


def _jet_atan2(y: Jet, x: Jet) -> Jet:
    cy, cx = align_pair(y.coefficients, x.coefficients)
    try:
        cy, cx = cy + cx * 0.0, cx + cy * 0.0
    except ValueError as err:
        raise broadcast_error(cy, cx, err) from err
    if is_float_backend(cy) and is_float_backend(cx):
        domain_check(
            (cy[0] == 0.0) & (cx[0] == 0.0), "atan2 of jets whose constant terms are both zero"
        )
    theta0 = elementwise("arctan2", cy[0:1], cx[0:1])
    n = cy.shape[0] - 1
    if n == 0:
        return wrap(theta0)
    yj, xj = wrap(cy), wrap(cx)
    dy, dx = yj.differentiate(), xj.differentiate()
    ym, xm = yj.truncate(n - 1), xj.truncate(n - 1)
    num = multiply(xm, dy) - multiply(ym, dx)
    den = multiply(xm, xm) + multiply(ym, ym)
    d = reciprocal_coefficients(den.coefficients, num.coefficients)
    return _integrate_rows(theta0, d)


@implements(JET_UFUNCS, "sin")
def sin(x: Any) -> Any:
    """Sine (x in [rad]); floats, arrays, CasADi values and jets."""
    j = lift(x)
    if j is None:
        return elementwise("sin", value_level(x))
    return _jet_sincos(j)[0]


@implements(JET_UFUNCS, "cos")
def cos(x: Any) -> Any:
    """Cosine (x in [rad]); floats, arrays, CasADi values and jets."""
    j = lift(x)
    if j is None:
        return elementwise("cos", value_level(x))
    return _jet_sincos(j)[1]


def sincos(x: Any) -> tuple[Any, Any]:
    """``(sin x, cos x)`` computed together (one coupled recurrence for jets)."""
    j = lift(x)
    if j is None:
        v = value_level(x)
        return elementwise("sin", v), elementwise("cos", v)
    return _jet_sincos(j)


@implements(JET_UFUNCS, "tan")
def tan(x: Any) -> Any:
    """Tangent (x in [rad]); DomainError where cos of the constant term is 0."""
    s, c = sincos(x)
    if isinstance(s, Jet):
        return divide(s, c)
    return s / c


@implements(JET_UFUNCS, "exp")
def exp(x: Any) -> Any:
    """Exponential; floats, arrays, CasADi values and jets."""
    j = lift(x)
    if j is None:
        return elementwise("exp", value_level(x))
    return _jet_exp(j)


@implements(JET_UFUNCS, "log")
def log(x: Any) -> Any:
    """Natural logarithm; DomainError for a jet with constant term <= 0."""
    j = lift(x)
    if j is None:
        v = value_level(x)
        if is_numeric_value(v):
            domain_check(np.asarray(v) <= 0.0, "log of a number <= 0")
        return elementwise("log", v)
    return _jet_log(j)


@implements(JET_UFUNCS, "sqrt")
def sqrt(x: Any) -> Any:
    """Square root; DomainError for a jet with constant term <= 0 (order >= 1)."""
    j = lift(x)
    if j is None:
        v = value_level(x)
        if is_numeric_value(v):
            domain_check(np.asarray(v) < 0.0, "sqrt of a negative number")
        return elementwise("sqrt", v)
    return _jet_sqrt(j)


@implements(JET_UFUNCS, "square")
def square(x: Any) -> Any:
    """``x * x``."""
    j = lift(x)
    if j is None:
        v = value_level(x)
        return v * v
    return multiply(j, j)


@implements(JET_UFUNCS, "arctan2")
def atan2(y: Any, x: Any) -> Any:
    """Four-quadrant arctangent [rad] of ``y / x``; jets, floats, arrays, CasADi.

    Raises:
        DomainError: both constant terms zero (numeric backend, jets).
    """
    order = order_of([y, x])
    if order is None:
        return elementwise("arctan2", value_level(y), value_level(x))
    return _jet_atan2(asjet(y, order), asjet(x, order))


@implements(JET_UFUNCS, "arctan")
def atan(x: Any) -> Any:
    """Arctangent [rad]."""
    return atan2(x, 1.0)


def _asin_acos(x: Any, which: str) -> Any:
    j = lift(x)
    if j is None:
        v = value_level(x)
        r = sqrt(1.0 - v * v)
        return atan2(v, r) if which == "asin" else atan2(r, v)
    c0 = j.coefficients[0:1]
    if is_float_backend(j.coefficients) and j.order >= 1:
        domain_check(np.abs(c0) >= 1.0, f"{which} of a jet whose |constant term| >= 1")
    r0 = elementwise("sqrt", 1.0 - c0 * c0)
    theta0 = elementwise("arctan2", c0, r0) if which == "asin" else elementwise(
        "arctan2", r0, c0
    )
    if j.order == 0:
        return wrap(theta0)
    jm = j.truncate(j.order - 1)
    r = _jet_sqrt(1.0 - multiply(jm, jm))
    d = reciprocal_coefficients(r.coefficients, j.differentiate().coefficients)
    if which == "acos":
        d = -d
    return _integrate_rows(theta0, d)


@implements(JET_UFUNCS, "arcsin")
def asin(x: Any) -> Any:
    """Arcsine [rad]; DomainError for a jet with |constant term| >= 1."""
    return _asin_acos(x, "asin")


@implements(JET_UFUNCS, "arccos")
def acos(x: Any) -> Any:
    """Arccosine [rad]; DomainError for a jet with |constant term| >= 1."""
    return _asin_acos(x, "acos")


@implements(JET_UFUNCS, "sinh")
def sinh(x: Any) -> Any:
    """Hyperbolic sine."""
    return (exp(x) - exp(-x)) * 0.5 if lift(x) is not None else _hyper(x, "sinh")


@implements(JET_UFUNCS, "cosh")
def cosh(x: Any) -> Any:
    """Hyperbolic cosine."""
    return (exp(x) + exp(-x)) * 0.5 if lift(x) is not None else _hyper(x, "cosh")


@implements(JET_UFUNCS, "tanh")
def tanh(x: Any) -> Any:
    """Hyperbolic tangent."""
    j = lift(x)
    if j is not None:
        e = exp(-2.0 * j)
        return (1.0 - e) / (1.0 + e)
    return _hyper(x, "tanh")


def _hyper(x: Any, name: str) -> Any:
    v = value_level(x)
    ep, em = elementwise("exp", v), elementwise("exp", -v)
    if name == "sinh":
        return (ep - em) * 0.5
    if name == "cosh":
        return (ep + em) * 0.5
    return (ep - em) / (ep + em)


@implements(JET_UFUNCS, "power")
def power(x: Any, p: Any) -> Any:
    """``x ** p``.

    * integer ``p`` (or an integer-valued float): repeated squaring of the
      truncated series (any sign of the constant term; ``p < 0`` divides);
    * real ``p`` (scalar or array broadcasting with the value): the
      recurrence ``k a0 y_k = Σ_{j=1..k} (p j - (k - j)) a_j y_{k-j}``, which
      requires a constant term > 0 (DomainError otherwise, numeric backend);
    * jet ``p``: ``exp(p log x)`` (constant term of ``x`` > 0).
    """
    xj, pj = lift(x), lift(p)
    if xj is None and pj is None:
        xv, pv = value_level(x), value_level(p)
        if is_numeric_value(xv) and is_numeric_value(pv):
            pa = np.asarray(pv, dtype=float)
            domain_check(
                (np.asarray(xv) < 0.0) & (pa != np.round(pa)),
                "non-integer power of a negative number",
            )
            return np.power(np.asarray(xv, dtype=float), pa)
        return xv**pv
    if pj is not None:
        order = pj.order if xj is None else xj.order  # asjet checks that they agree
        return _jet_exp(multiply(asjet(p, order), _jet_log(asjet(x, order))))
    assert xj is not None
    if isinstance(p, np.ndarray) and p.ndim == 0 and p.dtype.kind in "biuf":
        p = float(p)
    if isinstance(p, numbers.Integral) and not isinstance(p, bool):
        return integer_power(xj, int(p))
    if isinstance(p, numbers.Real) and float(p).is_integer() and abs(float(p)) < 2**31:
        return integer_power(xj, int(float(p)))
    if isinstance(p, numbers.Real) and float(p) == 0.5:
        return _jet_sqrt(xj)
    pv = as_value(p)
    if not is_float_backend(pv):
        return _jet_exp(_jet_log(xj) * pv)
    return _jet_rpow(xj, pv)
