"""Truncated arithmetic of jets: ``+ - * /`` and integer powers.

Every result is exact up to the order ``n`` of the operands (the Taylor
polynomial of the result); degree ``> n`` terms are dropped.  The product is
the truncated Cauchy product ``(a b)_k = Σ_{j<=k} a_j b_{k-j}``, the quotient
the recurrence of :func:`reciprocal_coefficients`.  A constant operand is not
lifted to a full jet: it shifts the constant term (``+ -``) or scales every
coefficient (``* /``).  These functions implement the Python operators of
:class:`repro.scalars.jet.Jet` and the numpy ufuncs ``np.add``, ...
(registered in :data:`repro.scalars.jet.JET_UFUNCS`).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from repro.errors import DomainError, InputError
from repro.scalars.arrays import lift_or_keep, lift_pair
from repro.scalars.coefficients import (
    align_pair,
    align_values,
    as_value,
    broadcast_error,
    degree_weights,
    domain_check,
    is_float_backend,
    quiet_divide,
    rowdot,
    shape_of,
)
from repro.scalars.jet import JET_UFUNCS, Jet, implements, wrap

__all__ = ["add", "divide", "integer_power", "multiply", "reciprocal_coefficients", "subtract"]


def _shift(j: Jet, v: Any, jet_sign: float, const_first: bool) -> Jet:
    """``j + v``, ``j - v`` or ``v - j`` for a constant value v.

    Only the constant term changes (no lifting of v to a full jet).
    """
    c = align_values(j.coefficients, len(shape_of(v)))
    head = c[0:1]
    try:
        if const_first:
            row0 = v - head
        else:
            row0 = head + v if jet_sign > 0 else head - v
    except ValueError as err:
        raise InputError(f"shapes {j.shape} and {shape_of(v)} do not broadcast ({err})") from err
    if c.shape[0] == 1:
        return wrap(row0)
    rest = -c[1:] if const_first else c[1:]
    shape = tuple(row0.shape[1:])
    if tuple(rest.shape[1:]) != shape:
        rest = np.broadcast_to(rest, (rest.shape[0], *shape))
    return wrap(np.concatenate([row0, rest], axis=0))


@implements(JET_UFUNCS, "add")
def add(a: Any, b: Any) -> Jet:
    """``a + b`` for jets and constants (a constant changes the constant term only)."""
    a, b = lift_or_keep(a), lift_or_keep(b)
    if not isinstance(b, Jet):
        return _shift(a, as_value(b), 1.0, False)
    if not isinstance(a, Jet):
        return _shift(b, as_value(a), 1.0, False)
    a, b = lift_pair(a, b)
    ca, cb = align_pair(a.coefficients, b.coefficients)
    try:
        return wrap(ca + cb)
    except ValueError as err:
        raise broadcast_error(ca, cb, err) from err


@implements(JET_UFUNCS, "subtract")
def subtract(a: Any, b: Any) -> Jet:
    """``a - b`` for jets and constants."""
    a, b = lift_or_keep(a), lift_or_keep(b)
    if not isinstance(b, Jet):
        return _shift(a, as_value(b), -1.0, False)
    if not isinstance(a, Jet):
        return _shift(b, as_value(a), 1.0, True)
    a, b = lift_pair(a, b)
    ca, cb = align_pair(a.coefficients, b.coefficients)
    try:
        return wrap(ca - cb)
    except ValueError as err:
        raise broadcast_error(ca, cb, err) from err


def _scale(j: Jet, v: Any) -> Jet:
    """Jet times a constant value (no lifting: one product for all degrees)."""
    c = align_values(j.coefficients, len(shape_of(v)))
    try:
        return wrap(c * v)
    except ValueError as err:
        raise InputError(f"shapes {j.shape} and {shape_of(v)} do not broadcast ({err})") from err


def _cauchy(ca: Any, cb: Any) -> Any:
    """Truncated Cauchy product of two aligned coefficient arrays."""
    n = ca.shape[0] - 1
    rows = [ca[0:1] * cb[0:1]]
    for k in range(1, n + 1):
        rows.append(rowdot(ca[: k + 1], cb[k::-1]))
    return np.concatenate(rows, axis=0)


@implements(JET_UFUNCS, "multiply")
def multiply(a: Any, b: Any) -> Jet:
    """``a * b``: the truncated Cauchy product of two jets, or a jet scaled by a constant.

    Raises:
        InputError: jets of different orders, shapes that do not broadcast.
    """
    a = lift_or_keep(a)
    b = lift_or_keep(b)
    if not isinstance(a, Jet):
        return _scale(b, as_value(a))
    if not isinstance(b, Jet):
        return _scale(a, as_value(b))
    if a.order != b.order:
        raise InputError(f"jets of different orders combined: {a.order} and {b.order}")
    ca, cb = align_pair(a.coefficients, b.coefficients)
    try:
        return wrap(_cauchy(ca, cb))
    except ValueError as err:
        raise broadcast_error(ca, cb, err) from err


def reciprocal_coefficients(cb: Any, ca: Any | None = None) -> Any:
    """Coefficients of ``ca / cb`` (``ca = 1`` if None) for aligned coefficient arrays.

    ``(a / b)_k = (a_k - Σ_{j=1..k} b_j (a / b)_{k-j}) / b_0``; ``b_0`` must be nonzero.

    Raises:
        DomainError: ``b_0`` is zero somewhere (numeric backend).
    """
    n = cb.shape[0] - 1
    b0 = cb[0:1]
    if is_float_backend(cb):
        domain_check(b0 == 0.0, "division by a jet whose constant term is zero")
    rows: list[Any] = []
    for k in range(n + 1):
        if ca is None:
            num = (b0 * 0.0 + 1.0) if k == 0 else None
        else:
            num = ca[k : k + 1]
        if k > 0:
            conv = rowdot(cb[1 : k + 1], np.concatenate(rows[::-1], axis=0))
            num = -conv if num is None else num - conv
        rows.append(quiet_divide(num, b0))
    return np.concatenate(rows, axis=0)


@implements(JET_UFUNCS, "divide", "true_divide")
def divide(a: Any, b: Any) -> Jet:
    """``a / b``: the recurrence of :func:`reciprocal_coefficients` for a jet ``b``.

    Raises:
        DomainError: division by zero, or by a jet whose constant term is zero
            (numeric backend).
        InputError: shapes that do not broadcast.
    """
    a = lift_or_keep(a)
    b = lift_or_keep(b)
    if not isinstance(b, Jet):
        v = as_value(b)
        if is_float_backend(v):
            domain_check(v == 0.0, "division by zero")
        return _divide_by_value(a, v)
    a, b = lift_pair(a, b)
    ca, cb = align_pair(a.coefficients, b.coefficients)
    try:
        return wrap(reciprocal_coefficients(cb, ca))
    except DomainError:
        raise
    except ValueError as err:
        raise broadcast_error(ca, cb, err) from err


def _divide_by_value(a: Jet, v: Any) -> Jet:
    c = align_values(a.coefficients, len(shape_of(v)))
    try:
        return wrap(quiet_divide(c, v))
    except ValueError as err:
        raise InputError(f"shapes {a.shape} and {shape_of(v)} do not broadcast ({err})") from err


def integer_power(x: Jet, p: int) -> Jet:
    """``x ** p`` for an integer ``p`` by repeated squaring (``p < 0`` divides)."""
    if p < 0:
        return divide(1.0, integer_power(x, -p))
    if p == 0:
        return wrap(x.coefficients * 0.0 + _first_row_one(x.coefficients))
    result: Jet | None = None
    base = x
    while True:
        if p & 1:
            result = base if result is None else multiply(result, base)
        p >>= 1
        if not p:
            break
        base = multiply(base, base)
    assert result is not None
    return result


def _first_row_one(c: Any) -> np.ndarray:
    """Float column [1, 0, ..., 0] broadcasting along the degree axis."""
    w = [1.0] + [0.0] * (c.shape[0] - 1)
    return degree_weights(w, len(c.shape) - 1)


JET_UFUNCS.update({"negative": lambda a: -a, "positive": lambda a: a})
