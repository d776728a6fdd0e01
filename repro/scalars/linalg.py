"""Linear algebra of jets: matrix products, cross and dot products, norms.

Each function accepts jets, constants and (nested) lists, batched over the
leading value axes like numpy.  The product of two jets is the truncated
Cauchy product of their coefficient matrices, ``(A B)_k = Σ_{j<=k} A_j
B_{k-j}``, computed with one batched ``np.matmul`` per degree; a constant
operand multiplies every coefficient at once.  :func:`matmul` implements the
``@`` operator of :class:`repro.scalars.jet.Jet` and ``np.matmul``,
:func:`cross` ``np.cross``.
"""

from __future__ import annotations

from typing import Any

import casadi
import numpy as np

from repro.errors import InputError
from repro.scalars.arithmetic import multiply
from repro.scalars.arrays import asjet, lift, stack, value_level
from repro.scalars.coefficients import CASADI_TYPES, align_values, as_value, shape_of
from repro.scalars.elementary import sqrt
from repro.scalars.jet import JET_FUNCTIONS, JET_UFUNCS, Jet, implements, order_of, wrap

__all__ = ["cross", "dot", "matmul", "matvec", "norm", "skew"]


def _matmul_coeffs(ca: Any, cb: Any, a_jet: bool, b_jet: bool) -> Any:
    if a_jet and b_jet:
        n = ca.shape[0] - 1
        rows = [np.matmul(ca[0:1], cb[0:1])]
        for k in range(1, n + 1):
            rows.append(np.sum(np.matmul(ca[: k + 1], cb[k::-1]), axis=0, keepdims=True))
        return np.concatenate(rows, axis=0)
    return np.matmul(ca, cb)


@implements(JET_UFUNCS, "matmul")
def matmul(a: Any, b: Any) -> Any:
    """Matrix product of jets and/or constants (like ``np.matmul``).

    Batched over leading value axes, 1-d operands promoted and the promoted
    axis removed; the product of two jets is truncated at their order.

    Raises:
        InputError: 0-d operand, inner dimensions differ, batch shapes do not
            broadcast, mixed orders.
    """
    order = order_of([a, b])
    if order is None:
        if isinstance(a, CASADI_TYPES) or isinstance(b, CASADI_TYPES):
            return casadi.mtimes(a, b)
        return np.matmul(value_level(a), value_level(b))
    aj = isinstance(a, Jet) or isinstance(a, (list, tuple)) and order_of(a) is not None
    bj = isinstance(b, Jet) or isinstance(b, (list, tuple)) and order_of(b) is not None
    A = asjet(a, order).coefficients if aj else as_value(a)
    B = asjet(b, order).coefficients if bj else as_value(b)
    va = tuple(A.shape[1:]) if aj else shape_of(A)
    vb = tuple(B.shape[1:]) if bj else shape_of(B)
    if len(va) == 0 or len(vb) == 0:
        raise InputError("matmul: operands must have at least one value dimension")
    if va[-1] != (vb[0] if len(vb) == 1 else vb[-2]):
        raise InputError(f"matmul: inner dimensions differ, shapes {va} and {vb}")
    squeeze_a, squeeze_b = len(va) == 1, len(vb) == 1
    if squeeze_a:
        A = np.expand_dims(A, -2)
    if squeeze_b:
        B = np.expand_dims(B, -1)
    nd = max(len(va) + squeeze_a, len(vb) + squeeze_b)
    if aj:
        A = align_values(A, nd)
    if bj:
        B = align_values(B, nd)
    try:
        C = _matmul_coeffs(A, B, aj, bj)
    except ValueError as err:
        raise InputError(f"matmul: batch shapes of {va} and {vb} do not broadcast ({err})") from err
    shape = tuple(C.shape)
    if squeeze_b:
        shape = shape[:-1]
        if squeeze_a:
            shape = shape[:-1]
    elif squeeze_a:
        shape = shape[:-2] + shape[-1:]
    if shape != tuple(C.shape):
        C = np.reshape(C, shape)
    return wrap(C)


def matvec(a: Any, v: Any) -> Any:
    """Batched matrix-vector product ``a[..., i, j] v[..., j]``.

    ``np.matvec`` semantics: batch axes of ``a`` and ``v`` broadcast.
    """
    order = order_of([a, v])
    if order is None:
        av, vv = value_level(a), value_level(v)
        return np.matmul(av, np.expand_dims(vv, -1))[..., 0]
    vj = asjet(v, order)
    return matmul(a, vj[..., None])[..., 0]


@implements(JET_FUNCTIONS, "cross")
def cross(a: Any, b: Any) -> Any:
    """Cross product of 3-vectors on the last axis (broadcast like ``np.cross``)."""
    order = order_of([a, b])
    if order is None:
        av, bv = value_level(a), value_level(b)
        if isinstance(av, np.ndarray) and isinstance(bv, np.ndarray) and av.dtype != object \
                and bv.dtype != object:
            return np.cross(av, bv)
    else:
        av, bv = asjet(a, order), asjet(b, order)
    if shape_of(av)[-1:] != (3,) or shape_of(bv)[-1:] != (3,):
        raise InputError(
            f"cross: last axis must have length 3, got {shape_of(av)} and {shape_of(bv)}"
        )
    a0, a1, a2 = av[..., 0], av[..., 1], av[..., 2]
    b0, b1, b2 = bv[..., 0], bv[..., 1], bv[..., 2]
    return stack([a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0], axis=-1)


def skew(p: Any) -> Any:
    """Cross-product matrix ``P̂`` of 3-vectors: ``skew(p) @ x == cross(p, x)``.

    ``P̂ = [[0, -p_z, p_y], [p_z, 0, -p_x], [-p_y, p_x, 0]]``, batched over the
    leading axes: ``p`` of shape ``(..., 3)`` gives ``(..., 3, 3)`` (units of p).
    Floats and numpy arrays give a float array (object arrays of CasADi
    scalars an object array), jets a jet.

    Raises:
        InputError: the last axis does not have length 3.
    """
    order = order_of(p)
    v = as_value(p) if order is None else asjet(p, order)
    if shape_of(v)[-1:] != (3,):
        raise InputError(f"skew: last axis must have length 3, got shape {shape_of(v)}")
    if order is None:
        # slices of length 1 keep object arrays of CasADi scalars arrays (v[..., 0] would
        # be a raw SX scalar for a 1-D v)
        x, y, w = v[..., 0:1], v[..., 1:2], v[..., 2:3]
        z = np.zeros(shape_of(x))
        return np.stack([np.concatenate([z, -w, y], -1), np.concatenate([w, z, -x], -1),
                         np.concatenate([-y, x, z], -1)], -2)
    x, y, w = v[..., 0], v[..., 1], v[..., 2]
    return stack([stack([0.0, -w, y], axis=-1), stack([w, 0.0, -x], axis=-1),
                  stack([-y, x, 0.0], axis=-1)], axis=-2)


def dot(a: Any, b: Any) -> Any:
    """Contraction over the last axis with broadcasting: ``sum(a * b, axis=-1)``.

    The semantics of ``np.vecdot`` for real arrays, not of ``np.dot``.
    """
    if order_of([a, b]) is None:
        return np.sum(value_level(a) * value_level(b), axis=-1)
    prod = multiply(a, b)
    if prod.ndim == 0:
        raise InputError("dot: operands must have at least one value dimension")
    return prod.sum(-1)


def norm(x: Any, axis: int = -1) -> Any:
    """Euclidean norm over ``axis``; DomainError for a jet of a zero vector."""
    j = lift(x)
    if j is None:
        v = value_level(x)
        return sqrt(np.sum(v * v, axis=axis))
    return sqrt(multiply(j, j).sum(axis))
