"""Functions of time: the contract between the bounded quantities and the bounds.

Every evaluator (:mod:`repro.bounds.evaluators`, :class:`repro.bounds.TaylorModel`),
enclosure (:func:`repro.bounds.enclose`), certificate (:func:`repro.bounds.certify`)
and margin (:func:`repro.bounds.remainder_margin`) bounds a quantity ``f`` of
time t [s] given as a :class:`TimeFunction`: a callable evaluated once on a
whole batch of m times, in one of three forms,

* a float array of times, shape ``(m,)`` [s] (grid and Chebyshev samples,
  violation searches) -> an array ``(m, dim)`` (or ``(m,)`` for a scalar
  quantity) of finite floats (or an object array of CasADi scalars, for the
  symbolic constraint rows of a sampled evaluator);
* a time jet :class:`repro.scalars.jet.Jet` of shape ``(m,)`` with float (or
  CasADi) coefficients, ``Jet.variable(t0, n)``: one Taylor expansion per
  interval -> a jet of shape ``(m, dim)`` or ``(m,)`` and the same order (the
  Taylor polynomials of ``f`` at the expansion points);
* a time jet whose coefficients are :class:`repro.scalars.intervals.Interval`
  arrays (the Taylor models: point jets at the expansion points and jets over
  whole intervals) -> a jet with Interval coefficients (an *interval
  polynomial* per interval), whose coefficients enclose those of ``f``.

A function written once with :mod:`repro.scalars.taylor`'s functions (and the
generic dynamics of :mod:`repro.dynamics`) satisfies all three.  It may
return a plain array for a jet argument (a quantity constant in time; it is
lifted to a constant polynomial).  Piecewise quantities (B-spline knots,
contact switches) must be smooth inside every interval: the edges contain
every breakpoint.  The helpers below turn the three outputs into the arrays
the bounds work on and raise :class:`repro.errors.InputError` on anything
else.
"""

from __future__ import annotations

from typing import Any, Protocol, TypeAlias

import numpy as np

from repro.errors import DomainError, InputError
from repro.scalars.intervals import Interval, as_interval
from repro.scalars.jet import Jet

__all__ = [
    "TimeArgument",
    "TimeFunction",
    "TimeValue",
    "float_values",
    "interval_coefficients",
    "jet_coefficients",
    "point_enclosure",
]

#: What a :class:`TimeFunction` is called with: float times ``(m,)`` [s] or a time jet ``(m,)``.
TimeArgument: TypeAlias = np.ndarray | Jet
#: What it returns: values ``(m, dim)`` / ``(m,)``, or a jet of that shape.
TimeValue: TypeAlias = np.ndarray | Jet


class TimeFunction(Protocol):
    """A quantity ``f(t)`` bounded over time (see the module docstring).

    Called with float times ``(m,)`` [s] or a time jet of shape ``(m,)`` (float,
    CasADi or Interval coefficients); returns ``(m, dim)`` or ``(m,)`` values,
    or a jet of that shape and of the argument's order.
    """

    def __call__(self, t: TimeArgument, /) -> TimeValue:
        """Evaluate the quantity at the batch of times (or time jets) ``t``."""
        ...


def float_values(out: Any, m: int, what: str = "") -> np.ndarray:
    """``f``'s output on ``m`` float times as a finite float array ``(m, dim)``.

    A 0-d output is broadcast to ``(m,)`` (a constant), a 1-D one is a column.

    Raises:
        InputError: another shape, or non-finite values.
    """
    arr = np.asarray(out, dtype=float)
    if arr.ndim == 0:
        arr = np.full((m,), float(arr))
    if arr.ndim > 2 or arr.shape[0] != m:
        where = f" ({what})" if what else ""
        raise InputError(f"f must return shape (m, dim) or (m,) with m={m}{where}; "
                         f"got shape {arr.shape}")
    if arr.ndim == 1:
        arr = arr[:, None]
    if not np.all(np.isfinite(arr)):
        raise InputError(f"f returned non-finite values{f' ({what})' if what else ''}")
    return arr


def jet_coefficients(out: Any, m: int, order: int) -> np.ndarray:
    """``f``'s output on a (float or CasADi) time jet of shape ``(m,)`` -> ``(m, dim, order + 1)``.

    The degree is moved last (the layout of :mod:`repro.bounds.bernstein`); a
    plain array output is a constant polynomial.

    Raises:
        InputError: a jet of another order or shape, or non-finite coefficients.
    """
    if isinstance(out, Jet):
        c = out.coefficients
        if c.shape[0] != order + 1:
            raise InputError(f"f returned a jet of order {c.shape[0] - 1}, expected {order}")
        if c.ndim > 3 or c.ndim < 2 or c.shape[1] != m:
            raise InputError(f"f must return a jet of shape (m, dim) or (m,) with m={m}; "
                             f"got shape {c.shape[1:]}")
        if c.ndim == 2:
            c = c[:, :, None]
        c = np.moveaxis(c, 0, -1)
    else:
        c0 = float_values(out, m, "constant output on a jet")
        c = np.zeros(c0.shape + (order + 1,))
        c[..., 0] = c0
    if c.dtype != object and not np.all(np.isfinite(c)):
        raise InputError("f returned non-finite Taylor coefficients")
    return c


def interval_coefficients(out: Any, m: int, order: int) -> Interval:
    """``f``'s output on an interval time jet of shape ``(m,)`` -> Interval ``(m, dim, order + 1)``.

    Float coefficients (``f`` ignored the interval time, e.g. a constant jet)
    and plain outputs (a constant) are read as exact intervals.

    Raises:
        InputError: symbolic coefficients, a jet of another order or shape.
    """
    if isinstance(out, Jet):
        c = out.coefficients
        if c.shape[0] != order + 1:
            raise InputError(f"f returned a jet of order {c.shape[0] - 1}, expected {order}")
        if isinstance(c, np.ndarray):
            if c.dtype == object:
                raise InputError("TaylorModel needs numeric f (got symbolic jet coefficients)")
            c = Interval(c)
        if not isinstance(c, Interval):
            raise InputError(f"unsupported jet coefficients {type(c).__name__}")
        if len(c.shape) not in (2, 3) or c.shape[1] != m:
            raise InputError(f"f must return a jet of shape (m, dim) or (m,) with m={m}; "
                             f"got shape {tuple(c.shape[1:])}")
        if len(c.shape) == 2:
            c = c[:, :, None]
        return as_interval(np.moveaxis(c, 0, -1))  # type: ignore[type-var]
    v = out if isinstance(out, Interval) else Interval(np.asarray(out, dtype=float))
    if v.ndim == 0:
        v = as_interval(np.broadcast_to(v, (m,)))
    if v.ndim not in (1, 2) or v.shape[0] != m:
        raise InputError(f"f must return shape (m, dim) or (m,) with m={m}; got {v.shape}")
    if v.ndim == 1:
        v = v[:, None]
    zeros = Interval(np.zeros(v.shape + (order,)))
    return as_interval(np.concatenate([v[..., None], zeros], axis=-1))


def point_enclosure(f: TimeFunction, t: np.ndarray) -> Interval | None:
    """Rigorous values ``(m, dim)`` of ``f`` at the float times ``t`` (order-0 interval jets).

    Returns:
        The enclosure, or ``None`` where the interval evaluation is undefined
        (it raised :class:`repro.errors.DomainError`).
    """
    try:
        c = interval_coefficients(f(Jet.variable(Interval(t), 0)), t.size, 0)
    except DomainError:
        return None
    return c[..., 0]

