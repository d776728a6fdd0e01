"""Jets as arrays: lifting constants and lists, stacking, joining, sums, zeros and ones.

Every function accepts jets, constants (numbers, numpy arrays, CasADi values,
:class:`repro.scalars.intervals.Interval` arrays) and (nested) lists of them;
with no jet among the arguments it is the numpy function on the values.
Constants combined with jets are lifted to constant jets of the common order
(:func:`asjet`); lists are stacked (:func:`stack`) and broadcast to a common
value shape.
"""

from __future__ import annotations

import numbers
from collections.abc import Sequence
from typing import Any

import numpy as np

from repro.errors import InputError
from repro.scalars.coefficients import align_values, as_value, shape_of
from repro.scalars.jet import JET_FUNCTIONS, Jet, implements, norm_axis, order_of, wrap

__all__ = [
    "asjet",
    "concatenate",
    "lift",
    "lift_or_keep",
    "lift_pair",
    "ones_like",
    "stack",
    "sum",
    "value_level",
    "zeros_like",
]


def asjet(x: Any, order: int) -> Jet:
    """``x`` as a jet of ``order``: jets are checked, (nested) lists stacked, constants lifted.

    Raises:
        InputError: a jet of another order.
    """
    if isinstance(x, Jet):
        if x.order != order:
            raise InputError(f"jets of different orders combined: {x.order} and {order}")
        return x
    if isinstance(x, (list, tuple)) and order_of(x) is not None:
        return asjet(stack(x), order)
    return Jet.constant(x, order)


def lift_pair(a: Any, b: Any) -> tuple[Jet, Jet]:
    """Both operands as jets of the same order (constants lifted).

    Raises:
        InputError: neither operand is a jet, or their orders differ.
    """
    order = order_of([a, b])
    if order is None:
        raise InputError("at least one operand must be a Jet")
    return asjet(a, order), asjet(b, order)


def lift(x: Any) -> Jet | None:
    """``x`` as a jet if it is one or a (nested) list holding jets, else ``None``."""
    if isinstance(x, Jet):
        return x
    if isinstance(x, (list, tuple)) and order_of(x) is not None:
        return stack(x)
    return None


def lift_or_keep(x: Any) -> Any:
    """:func:`lift` of ``x``, or ``x`` itself when it holds no jet."""
    j = lift(x)
    return x if j is None else j


def value_level(x: Any) -> Any:
    """A non-jet argument of a module function, ready for numpy/CasADi."""
    if isinstance(x, (list, tuple)):
        return as_value(x)
    return x


@implements(JET_FUNCTIONS, "stack")
def stack(seq: Sequence[Any], axis: int = 0) -> Any:
    """Stack jets and constants along a new value axis (like ``np.stack``).

    Non-jet entries are lifted to the common order, and all entries are
    broadcast to a common value shape (unlike ``np.stack``: so that
    ``stack([x, y, 1.0])`` works for batched jets ``x``, ``y``); if there is
    no jet the result is ``np.stack`` of the values (CasADi scalars become an
    object array).  Entries may themselves be nested lists.

    Raises:
        InputError: empty sequence, jets of different orders, shapes that do
            not broadcast.
    """
    seq = list(seq)
    if not seq:
        raise InputError("seq: need at least one array to stack")
    order = order_of(seq)
    if order is None:
        values = [as_value(s) for s in seq]
        shapes = [shape_of(v) for v in values]
        if len(set(shapes)) > 1:
            try:
                common = np.broadcast_shapes(*shapes)
            except ValueError as err:
                raise InputError(f"seq: entry shapes {shapes} do not broadcast") from err
            values = [np.broadcast_to(v, common) for v in values]
        return np.stack(values, axis=axis)
    coeffs = _broadcast_coeffs([asjet(s, order).coefficients for s in seq])
    nd = len(coeffs[0].shape) - 1
    if not isinstance(axis, numbers.Integral) or not -(nd + 1) <= axis <= nd:
        raise InputError(f"axis: {axis!r} out of range for stacking {nd}-d values")
    cax = axis + 1 if axis >= 0 else axis
    return wrap(np.stack(coeffs, axis=cax))


def _broadcast_coeffs(coeffs: list[Any]) -> list[Any]:
    shapes = [tuple(c.shape[1:]) for c in coeffs]
    if len(set(shapes)) == 1:
        return coeffs
    try:
        common = np.broadcast_shapes(*shapes)
    except ValueError as err:
        raise InputError(f"seq: entry shapes {shapes} do not broadcast") from err
    nd = len(common)
    return [
        c if tuple(c.shape[1:]) == common
        else np.broadcast_to(align_values(c, nd), (c.shape[0], *common))
        for c in coeffs
    ]


@implements(JET_FUNCTIONS, "concatenate")
def concatenate(seq: Sequence[Any], axis: int = 0) -> Any:
    """Join jets and constants along an existing value axis (like ``np.concatenate``).

    Non-jets are lifted to the common order.

    Raises:
        InputError: empty sequence, mixed orders, 0-d entries, shape mismatch.
    """
    seq = list(seq)
    if not seq:
        raise InputError("seq: need at least one array to concatenate")
    order = order_of(seq)
    if order is None:
        return np.concatenate([as_value(s) for s in seq], axis=axis)
    coeffs = [asjet(s, order).coefficients for s in seq]
    nds = {len(c.shape) - 1 for c in coeffs}
    if len(nds) > 1 or 0 in nds:
        raise InputError("seq: entries must have the same number (>= 1) of value dimensions")
    nd = nds.pop()
    cax = norm_axis(axis, nd, "axis") + 1
    try:
        return wrap(np.concatenate(coeffs, axis=cax))
    except ValueError as err:
        raise InputError(f"seq: shapes do not match for concatenation ({err})") from err


def sum(x: Any, axis: int | tuple[int, ...] | None = None) -> Any:  # noqa: A001
    """Sum over value axes (all by default); ``np.sum`` for non-jets."""
    j = lift(x)
    if j is None:
        return np.sum(value_level(x), axis=axis)
    return j.sum(axis)


def zeros_like(x: Any) -> Any:
    """Zeros shaped like ``x``: a constant jet (float coefficients) for a jet."""
    if isinstance(x, Jet):
        return wrap(np.zeros((x.order + 1, *x.shape)))
    return np.zeros(shape_of(value_level(x)))


def ones_like(x: Any) -> Any:
    """Ones shaped like ``x``: a constant jet (float coefficients) for a jet."""
    if isinstance(x, Jet):
        return Jet.constant(np.ones(x.shape), x.order)
    return np.ones(shape_of(value_level(x)))


# np.sum(jet, axis) and np.zeros_like / np.ones_like(jet) (numpy passes extra keywords)
JET_FUNCTIONS.update({
    "sum": lambda a, axis=None: sum(a, axis),
    "zeros_like": lambda a, *args, **kw: zeros_like(a),
    "ones_like": lambda a, *args, **kw: ones_like(a),
})
