"""Exact polynomial helpers in the power basis, over generic coefficients.

A polynomial p(τ) = Σ_k a_k τ^k is stored as a coefficient array whose axis
``axis`` (default 0, the convention of :attr:`repro.scalars.jet.Jet.coefficients`)
is the degree; every other axis is a batch axis (broadcast like numpy).  Use
``axis=-1`` for the degree-last layout (``numpy.polynomial.polynomial``
order, batch on the leading axes).

Unlike the truncated arithmetic of :class:`repro.scalars.jet.Jet`, these are exact:
the product of degrees n and m has degree n + m (needed for exact quantities
such as ∫Γ(τ)² dτ over an interval, or μ²F_n² − ‖F_t‖² from force jets), and
the integral over ``[lo, hi]`` of local time [s] is exact.

The coefficients may be numpy floats, numpy object arrays of CasADi SX
scalars (or mpmath numbers), or ``repro.scalars.intervals.Interval`` arrays: only
``+ - * /``, basic indexing and the numpy functions of
:data:`repro.scalars.coefficients.COEFFICIENT_API` are used (here: concatenate, sum,
moveaxis, reshape, expand_dims).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from repro.errors import InputError
from repro.scalars.coefficients import as_value

__all__ = ["poly_antiderivative", "poly_derivative", "poly_eval", "poly_integral", "poly_mul"]


def _as_coeffs(a: Any, name: str) -> Any:
    if isinstance(a, (list, tuple)):
        a = np.asarray(a, dtype=float)
    v = as_value(a)
    if len(getattr(v, "shape", ())) < 1 or v.shape[0] < 1:
        raise InputError(f"{name}: expected a coefficient array with a degree axis")
    if isinstance(v, np.ndarray) and v.dtype.kind == "f" and not np.all(np.isfinite(v)):
        raise InputError(f"{name}: coefficients must be finite")
    return v


def _to_front(a: Any, axis: int, name: str) -> Any:
    nd = len(a.shape)
    if not -nd <= axis < nd:
        raise InputError(f"axis: {axis} out of range for {name} with {nd} dimensions")
    return a if axis % nd == 0 else np.moveaxis(a, axis, 0)


def _from_front(a: Any, axis: int, ndim: int) -> Any:
    ax = axis if axis >= 0 else axis + ndim
    return a if ax == 0 else np.moveaxis(a, 0, ax)


def _align(a: Any, nd: int) -> Any:
    vs = tuple(a.shape[1:])
    if len(vs) >= nd:
        return a
    return np.reshape(a, (a.shape[0],) + (1,) * (nd - len(vs)) + vs)


def _row_value(x: Any, nd: int) -> Any:
    """A numeric/symbolic scalar or array as a row (1, ...) aligned to nd axes."""
    v = as_value(x)
    v = np.expand_dims(v, 0)
    return _align(v, nd)


def poly_mul(a: Any, b: Any, axis: int = 0) -> Any:
    """Exact product: coefficients of degree ``n + m`` (n + m + 1 entries).

    Args:
        a: coefficients, degree on ``axis`` (a jet's are ``jet.coefficients``;
            :meth:`repro.scalars.jet.Jet.full_product` multiplies jets).
        b: coefficients, degree on ``axis``; other axes broadcast.
        axis: the degree axis of both inputs and of the result.
    """
    a, b = _as_coeffs(a, "a"), _as_coeffs(b, "b")
    A, B = _to_front(a, axis, "a"), _to_front(b, axis, "b")
    nd = max(len(A.shape), len(B.shape)) - 1
    A, B = _align(A, nd), _align(B, nd)
    n, m = A.shape[0] - 1, B.shape[0] - 1
    rows = []
    try:
        for k in range(n + m + 1):
            lo, hi = max(0, k - m), min(k, n)
            stop = k - hi - 1
            Bs = B[k - lo : (stop if stop >= 0 else None) : -1]
            rows.append(np.sum(A[lo : hi + 1] * Bs, axis=0, keepdims=True))
    except ValueError as err:
        raise InputError(f"a, b: batch shapes do not broadcast ({err})") from err
    C = np.concatenate(rows, axis=0)
    return _from_front(C, axis, len(C.shape))


def poly_eval(a: Any, tau: Any, axis: int = 0) -> Any:
    """Value of the polynomial(s) at local time(s) ``tau`` (Horner).

    ``tau`` broadcasts with the batch shape.
    """
    a = _as_coeffs(a, "a")
    A = _to_front(a, axis, "a")
    t = as_value(tau)
    nd = max(len(A.shape) - 1, len(getattr(t, "shape", ())))
    A = _align(A, nd)
    n = A.shape[0] - 1
    v = A[n : n + 1]
    for k in range(n - 1, -1, -1):
        v = v * t + A[k : k + 1]
    return v[0]


def poly_derivative(a: Any, axis: int = 0) -> Any:
    """Coefficients of dp/dτ (degree n - 1; a constant gives one zero)."""
    a = _as_coeffs(a, "a")
    A = _to_front(a, axis, "a")
    n = A.shape[0] - 1
    if n == 0:
        D = A[0:1] * 0.0
    else:
        w = np.arange(1, n + 1, dtype=float).reshape((n,) + (1,) * (len(A.shape) - 1))
        D = A[1:] * w
    return _from_front(D, axis, len(D.shape))


def poly_antiderivative(a: Any, constant: Any = 0.0, axis: int = 0) -> Any:
    """Coefficients of P with P' = p and P(0) = ``constant`` (degree n + 1)."""
    a = _as_coeffs(a, "a")
    A = _to_front(a, axis, "a")
    nd = len(A.shape) - 1
    n = A.shape[0] - 1
    w = np.arange(1, n + 2, dtype=float).reshape((n + 1,) + (1,) * nd)
    body = A / w
    c0 = _row_value(constant, nd)
    P = np.concatenate([A[0:1] * 0.0 + c0, body], axis=0)
    return _from_front(P, axis, len(P.shape))


def poly_integral(a: Any, lo: Any, hi: Any, axis: int = 0) -> Any:
    """Exact ``∫_lo^hi p(τ) dτ`` (τ: local time [s]; result in units of p·s).

    ``lo`` and ``hi`` are scalars or arrays broadcasting with the batch shape
    (numeric or symbolic).  Returns an array of the batch shape.
    """
    a = _as_coeffs(a, "a")
    A = _to_front(a, axis, "a")
    lo, hi = as_value(lo), as_value(hi)
    nd = max(len(A.shape) - 1, len(getattr(lo, "shape", ())), len(getattr(hi, "shape", ())))
    A = _align(A, nd)
    n = A.shape[0] - 1
    lo_r, hi_r = _row_value(lo, nd), _row_value(hi, nd)
    lp, hp = lo_r, hi_r
    rows = []
    for k in range(n + 1):
        rows.append((hp - lp) / float(k + 1))
        if k < n:
            lp, hp = lp * lo_r, hp * hi_r
    W = np.concatenate(rows, axis=0)
    try:
        return np.sum(A * W, axis=0)
    except ValueError as err:
        raise InputError(f"lo, hi: do not broadcast with the batch shape ({err})") from err
