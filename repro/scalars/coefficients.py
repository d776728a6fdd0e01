"""Coefficient arrays: the contract between the jets and their coefficient backends.

A :class:`repro.scalars.jet.Jet` (and every polynomial of
:mod:`repro.scalars.polynomials`) stores its coefficients in an array whose
axis 0 is the degree.  That array can be

1. a numpy float array (the numeric backend; domain errors are checked and
   raise :class:`repro.errors.DomainError`);
2. a numpy object array of ``casadi.SX`` (or ``casadi.MX``) scalars: symbolic
   coefficients whose exact Jacobians CasADi computes;
3. a numpy object array of ``mpmath.mpf`` numbers (high-precision references
   in the tests);
4. a :class:`repro.scalars.intervals.Interval` array (rigorous enclosures).

The coefficient arrays are touched ONLY through

* numpy ufuncs (:data:`COEFFICIENT_UFUNCS`): ``+ - * /``, negation,
  ``np.sin``, ``np.cos``, ``np.exp``, ``np.log``, ``np.sqrt``, ``np.arctan2``,
  ``np.matmul``; for object arrays every transcendental function is dispatched
  per element through ``np.frompyfunc`` to CasADi's or mpmath's function for
  their scalars (:func:`elementwise`);
* the numpy functions listed in :data:`COEFFICIENT_API`;
* basic indexing (integers, slices including negative steps, ``...``,
  ``None``; and whatever index the user passes to ``jet[idx]``), ``.shape``,
  ``.ndim`` and ``.dtype`` (the dtype only to recognise the numeric backend).

Keyword arguments used with those functions: ``axis`` (stack, concatenate,
sum, expand_dims), ``keepdims=True`` (sum).  Constants combined with a jet
are numpy float arrays; they meet the coefficients only through the ufuncs
above (``Interval op ndarray`` must therefore work).

Internally every recurrence works on "rows" ``c[k:k + 1]`` (degree axis of
length one kept), never on 0-d slices, so that object arrays of CasADi
scalars never degrade into raw ``casadi.SX`` scalars (which would silently
turn ``ndarray * SX`` into a CasADi matrix).  The helpers of this module
(:func:`rowdot`, :func:`degree_weights`, :func:`align_values`, ...) are the
row-level building blocks of :mod:`repro.scalars.arithmetic`,
:mod:`repro.scalars.elementary` and :mod:`repro.scalars.linalg`.

CasADi is a core dependency and imported here (about 30 ms after numpy);
mpmath is optional (a dev dependency) and recognised only once the caller has
imported it (:func:`mpmath_types`).
"""

from __future__ import annotations

import numbers
import sys
from collections.abc import Callable, Sequence
from typing import Any

import casadi
import numpy as np

from repro.errors import DomainError, InputError

__all__ = [
    "CASADI_TYPES",
    "COEFFICIENT_API",
    "COEFFICIENT_UFUNCS",
    "align_pair",
    "align_values",
    "as_value",
    "broadcast_error",
    "degree_weights",
    "domain_check",
    "elementwise",
    "is_float_backend",
    "is_numeric_value",
    "mpmath_types",
    "object_array",
    "quiet_divide",
    "rowdot",
    "shape_of",
    "zero_rows",
]

#: numpy functions applied to coefficient arrays (the contract with the
#: coefficient backends, e.g. ``repro.scalars.intervals.Interval.__array_function__``).
COEFFICIENT_API: tuple[str, ...] = (
    "stack",
    "concatenate",
    "sum",
    "matmul",
    "moveaxis",
    "broadcast_to",
    "reshape",
    "expand_dims",
    "transpose",
)

#: numpy ufuncs applied to coefficient arrays (``ufunc.__name__``; note that
#: ``np.true_divide`` is ``np.divide`` and ``np.matmul`` is a ufunc in numpy 2).
COEFFICIENT_UFUNCS: tuple[str, ...] = (
    "add",
    "subtract",
    "multiply",
    "divide",
    "negative",
    "sin",
    "cos",
    "exp",
    "log",
    "sqrt",
    "arctan2",
    "matmul",
)

#: CasADi's matrix types (a raw CasADi value, not an object array of scalars).
CASADI_TYPES: tuple[type[casadi.SX], type[casadi.MX], type[casadi.DM]] = (
    casadi.SX, casadi.MX, casadi.DM)


def mpmath_types() -> tuple[type, ...]:
    """The number types of mpmath if the caller imported it (optional), else ``()``."""
    mp = sys.modules.get("mpmath")
    if mp is None:
        return ()
    return (mp.mpf, mp.mpc)


# numpy ufunc name -> the name of the scalar function in CasADi and in mpmath (the same)
_SCALAR_NAMES = {
    "sin": "sin",
    "cos": "cos",
    "exp": "exp",
    "log": "log",
    "sqrt": "sqrt",
    "arctan2": "atan2",
}
_NUMPY_UFUNCS: dict[str, np.ufunc] = {
    "sin": np.sin,
    "cos": np.cos,
    "exp": np.exp,
    "log": np.log,
    "sqrt": np.sqrt,
    "arctan2": np.arctan2,
}


def _scalar_function(name: str, args: tuple[Any, ...]) -> Callable[..., Any]:
    """The scalar implementation of ``name`` for these (object) elements."""
    if any(isinstance(a, CASADI_TYPES) for a in args):
        return getattr(casadi, _SCALAR_NAMES[name])
    mt = mpmath_types()
    if mt and any(isinstance(a, mt) for a in args):
        return getattr(sys.modules["mpmath"], _SCALAR_NAMES[name])
    return _NUMPY_UFUNCS[name]


def _make_object_ufunc(name: str, nin: int) -> np.ufunc:
    def scalar(*args: Any) -> Any:
        return _scalar_function(name, args)(*args)

    return np.frompyfunc(scalar, nin, 1)


_OBJECT_UFUNCS = {
    name: _make_object_ufunc(name, 2 if name == "arctan2" else 1) for name in _NUMPY_UFUNCS
}


def elementwise(name: str, *args: Any) -> Any:
    """Apply the elementwise function ``name`` to coefficient arrays or values.

    numpy float arrays and ``Interval`` arrays go through the numpy ufunc;
    object arrays through a per-element dispatch (CasADi / mpmath / numpy
    scalar function); raw CasADi matrices through CasADi.

    Args:
        name: a numpy ufunc name: ``sin``, ``cos``, ``exp``, ``log``, ``sqrt``
            or ``arctan2`` (two arguments).
        *args: the coefficient arrays or values.
    """
    if any(isinstance(a, CASADI_TYPES) for a in args):
        return getattr(casadi, _SCALAR_NAMES[name])(*args)
    if any(isinstance(a, np.ndarray) and a.dtype == object for a in args):
        return _OBJECT_UFUNCS[name](*args)
    mt = mpmath_types()
    if mt and any(isinstance(a, mt) for a in args):
        return getattr(sys.modules["mpmath"], _SCALAR_NAMES[name])(*args)
    return _NUMPY_UFUNCS[name](*args)


def is_float_backend(c: Any) -> bool:
    """True for the numeric backend (numpy float arrays): domain checks apply."""
    return isinstance(c, np.ndarray) and c.dtype.kind == "f"


def object_array(items: Sequence[Any], shape: tuple[int, ...]) -> np.ndarray:
    """An object array of ``shape`` holding ``items`` (C order), never nested arrays."""
    arr = np.empty(len(items), dtype=object)
    arr[:] = list(items)
    return arr.reshape(shape)


def as_value(x: Any) -> Any:
    """Normalise a non-jet operand into something coefficient ops accept.

    Python/numpy numbers and numeric arrays become float arrays; CasADi
    matrices become object arrays of scalars (a 1x1 matrix a 0-d array, a
    column vector a 1-d array, otherwise 2-d); object arrays and other array
    types (``Interval``) are returned unchanged.

    Raises:
        InputError: NaN or inf, a complex number, or an object that is not an
            array or a number.
    """
    if isinstance(x, CASADI_TYPES):
        if isinstance(x, casadi.DM):
            arr = np.asarray(x.full(), dtype=float)
            if arr.shape == (1, 1):
                return arr.reshape(())
            return arr.reshape(-1) if arr.shape[1] == 1 else arr
        rows, cols = x.shape
        items = [x[i, j] for i in range(rows) for j in range(cols)]
        if (rows, cols) == (1, 1):
            return object_array(items, ())
        return object_array(items, (rows,) if cols == 1 else (rows, cols))
    if isinstance(x, np.ndarray):
        if x.dtype.kind in "biu":
            return x.astype(float)
        if x.dtype.kind == "f" and not np.all(np.isfinite(x)):
            raise InputError("operand: contains NaN or inf")
        return x
    mt = mpmath_types()
    if mt and isinstance(x, mt):
        return object_array([x], ())
    if isinstance(x, numbers.Number) and not isinstance(x, (complex, np.complexfloating)):
        v = np.asarray(x, dtype=float)
        if not np.isfinite(v):
            raise InputError(f"operand: {x!r} is not finite")
        return v
    if isinstance(x, (list, tuple)):
        arr = np.asarray(x)
        if arr.dtype.kind in "biuf":
            return as_value(arr.astype(float))
        raise InputError(f"cannot use {type(x).__name__} {x!r} as a jet operand")
    if hasattr(x, "__array_function__") and hasattr(x, "shape"):
        return x  # another array type (repro.scalars.intervals.Interval)
    raise InputError(f"cannot use an object of type {type(x).__name__} as a jet operand")


def shape_of(x: Any) -> tuple[int, ...]:
    """Shape of an array-like value, ``()`` for a scalar."""
    return tuple(x.shape) if hasattr(x, "shape") else ()


def zero_rows(v: Any, n: int) -> Any:
    """``n`` zero rows shaped like the value ``v``.

    Float zeros for numeric values, ``v * 0`` otherwise so that symbolic and
    interval types stay closed.
    """
    shape = shape_of(v)
    if isinstance(v, np.ndarray) and v.dtype.kind == "f":
        return np.zeros((n, *shape))
    row = np.expand_dims(v, 0) * 0.0
    return np.concatenate([row] * n, axis=0)


def align_values(c: Any, ndim: int) -> Any:
    """Insert unit value axes after the degree axis so that ``c`` has ``ndim`` value axes.

    numpy broadcasting then aligns values, not degrees.
    """
    vshape = tuple(c.shape[1:])
    if len(vshape) >= ndim:
        return c
    return np.reshape(c, (c.shape[0],) + (1,) * (ndim - len(vshape)) + vshape)


def align_pair(a: Any, b: Any) -> tuple[Any, Any]:
    """Two coefficient arrays with the same number of value axes (:func:`align_values`)."""
    nd = max(len(a.shape), len(b.shape)) - 1
    return align_values(a, nd), align_values(b, nd)


def broadcast_error(a: Any, b: Any, err: Exception) -> InputError:
    """The error for two coefficient arrays whose value shapes do not broadcast."""
    return InputError(f"shapes {shape_of(a)[1:]} and {shape_of(b)[1:]} do not broadcast ({err})")


def rowdot(p: Any, q: Any) -> Any:
    """Σ_i p_i q_i over axis 0, keeping the axis (a row)."""
    return np.sum(p * q, axis=0, keepdims=True)


def quiet_divide(num: Any, den: Any) -> Any:
    """``num / den``, ignoring numpy's floating-point flags for object arrays.

    CasADi's MX constant folding sets them spuriously.
    """
    if isinstance(num, np.ndarray) and num.dtype == object or (
        isinstance(den, np.ndarray) and den.dtype == object
    ):
        with np.errstate(all="ignore"):
            return num / den
    return num / den


def degree_weights(values: Sequence[float], ndim: int) -> np.ndarray:
    """A float column ``(len, 1, ..., 1)`` to scale rows along the degree axis."""
    return np.asarray(values, dtype=float).reshape((len(values),) + (1,) * ndim)


def is_numeric_value(v: Any) -> bool:
    """A real number or a numeric (non-object) numpy array."""
    if isinstance(v, np.ndarray):
        return v.dtype.kind in "biuf"
    return isinstance(v, (int, float, np.integer, np.floating)) and not isinstance(v, bool)


def domain_check(bad: Any, message: str) -> None:
    """Raise :class:`repro.errors.DomainError` with ``message`` where ``bad`` is true.

    Raises:
        DomainError: any entry of ``bad`` is true.
    """
    if np.any(bad):
        raise DomainError(message)
