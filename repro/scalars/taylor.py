"""Truncated Taylor arithmetic (``Jet``) over generic coefficients.

A :class:`Jet` is the truncated Taylor series of an array-valued quantity
about a time ``t0``::

    f(t0 + τ) = Σ_{k=0..n} c_k τ^k        (τ: local time [s], n: the order)

stored as ``jet.coefficients`` of shape ``(n + 1, *jet.shape)`` (axis 0 is the
degree; ``c_k`` has the units of ``f`` divided by ``s^k``).  Arithmetic is the
truncated arithmetic of power series: every result is exact up to degree ``n``
(the Taylor polynomial of the result), degree ``> n`` terms are dropped.  For
exact polynomial products (degree ``n + m``) and integrals see
:mod:`repro.scalars.polynomials` and :meth:`Jet.full_product` / :meth:`Jet.integral`.

This is the Python counterpart of the paper's "C++-template model function"
(Lengagne et al. 2010, Sec. 1, Eq. 2): code written once with this module's
functions (:func:`sin`, :func:`cos`, :func:`sincos`, :func:`exp`, :func:`log`,
:func:`sqrt`, :func:`atan2`, :func:`power`, :func:`stack`, :func:`matmul`,
:func:`cross`, :func:`sum`, ...) runs unchanged on plain floats / numpy arrays
and on jets, and the jets themselves run on every coefficient backend.

Coefficient backends (see CONTRIBUTING.md, "Generic scalars")
--------------------------------------------------------------
1. numpy float arrays (the numeric backend; domain errors are checked and
   raise :class:`repro.errors.DomainError`);
2. numpy object arrays of ``casadi.SX`` scalars (symbolic coefficients whose
   exact Jacobians CasADi computes; see :func:`sx_jet`, :func:`to_casadi`).
   ``casadi.MX`` scalars work too for every operation of this module (tested),
   but MX graphs of scalar operations are slower to build and evaluate than
   SX on large graphs (about 12x on a 36-body tree per issue 3; on the small
   chain below the difference is within the noise); use SX.  Object arrays
   of ``mpmath.mpf`` also work (all transcendental functions are dispatched
   per element), which the tests use for high-precision references;
3. ``repro.scalars.intervals.Interval`` arrays (rigorous enclosures).

The coefficient arrays are touched ONLY through

* numpy ufuncs (:data:`COEFFICIENT_UFUNCS`): ``+ - * /``, negation,
  ``np.sin``, ``np.cos``, ``np.exp``, ``np.log``, ``np.sqrt``, ``np.arctan2``,
  ``np.matmul`` (for object arrays every
  transcendental ufunc is dispatched by hand per element through
  ``np.frompyfunc``: CasADi's or mpmath's function for their scalars);
* the numpy functions listed in :data:`COEFFICIENT_API`;
* basic indexing (integers, slices including negative steps, ``...``,
  ``None``; and whatever index the user passes to ``jet[idx]``), ``.shape``,
  ``.ndim`` and ``.dtype`` (the dtype only to recognise the numeric backend).

Keyword arguments used with those functions: ``axis`` (stack, concatenate,
sum, expand_dims), ``keepdims=True`` (sum).  Constants combined with a jet
are numpy float arrays; they meet the coefficients only through the ufuncs
above (``Interval op ndarray`` must therefore work).  Domain checks (division
by a zero constant term, log / sqrt / real powers of a non-positive constant
term, ...) are done only for the numeric float backend; the symbolic and
interval backends are trusted (or check for themselves).  Every constant
inside the recurrences is an exact small integer (multiplications by j,
divisions by k, factorials), so interval coefficients stay rigorous; the
only other constants are the caller's (a real exponent p, multiplied once).

Internally every recurrence works on "rows" ``c[k:k + 1]`` (degree axis of
length one kept), never on 0-d slices, so that object arrays of CasADi
scalars never degrade into raw ``casadi.SX`` scalars (which would silently
turn ``ndarray * SX`` into a CasADi matrix).

Vectorisation
-------------
The batch lives in the value shape: ``Jet.variable(t0, n)`` with ``t0`` of
shape ``(n_intervals,)`` expands the time on every interval at once, and every
operation acts on the whole batch with one numpy operation per degree (or per
pair of degrees for the Cauchy products); there is no Python loop over batch
elements.

Performance (measured on the development machine, 2 cores shared with other
jobs, numpy 2.4, casadi 3.8, with ``python -m repro.scalars.taylor``, i.e.
:func:`measure_costs`; means over 200 calls, ranges over three runs):

* batched numeric composite: the product ``Rz(q1) @ Ry(q2) @ Rz(q3)`` of three
  3×3 rotation-matrix jets with ``q_i(t)`` cubic polynomials of time, on 50
  intervals at once, order 4 (jets of shape (50, 3, 3)), including building
  the rotation matrices: 0.66–0.76 ms per call (≈14 µs per interval); of
  which the two batched jet matmuls take 0.10 ms, one elementwise
  (50, 3, 3) jet product 25 µs, one batched ``sincos`` 45–65 µs, adding a
  constant 4 µs.  The cost is dominated by numpy call overhead (one call per
  degree or pair of degrees), so it grows slowly with the batch: batch the
  intervals.
* CasADi: the positions of the 5 joints of a planar 5-link chain
  (``x_i = Σ_{j<=i} l_j cos(θ_1 + ... + θ_j)``, same for y), every joint angle a
  jet of order 4 whose 5 coefficients are symbols (25 inputs, 50 output
  coefficients): 366 SX nodes (416 instructions), 7–20 ms to build the jets
  and the ``casadi.Function``, 18–47 µs per numeric evaluation from Python
  (call overhead dominates at this size); its full Jacobian function has
  2268 nodes.  With MX symbols the same graph has 472 nodes and builds in
  10–18 ms; at this size MX and SX evaluations cost the same within the
  noise (issue 3 measured MX about 12× slower than SX for a 36-body tree:
  prefer SX, build one interval and ``map`` it).

MX: every function of this module works on object arrays of MX scalars
(tested on the whole workload of ``tests/scalars/test_taylor.py``); numpy's
floating-point warnings from CasADi's MX constant folding are silenced in
the divisions.

Errors
------
* :class:`repro.errors.InputError` (a ``ValueError``): bad construction
  arguments, mismatched orders of two jets, incompatible shapes, unsupported
  arguments;
* :class:`repro.errors.DomainError`: a function evaluated outside the domain
  where its Taylor series exists (numeric backend).
"""

from __future__ import annotations

import math
import numbers
import sys
from collections.abc import Sequence
from typing import Any

import numpy as np

from repro.errors import DomainError, InputError

__all__ = [
    "COEFFICIENT_API",
    "COEFFICIENT_UFUNCS",
    "Jet",
    "acos",
    "asin",
    "asjet",
    "atan",
    "atan2",
    "concatenate",
    "cos",
    "cosh",
    "cross",
    "dot",
    "exp",
    "is_jet",
    "log",
    "matmul",
    "matvec",
    "norm",
    "ones_like",
    "order_of",
    "power",
    "sin",
    "sincos",
    "sinh",
    "sqrt",
    "square",
    "stack",
    "sum",
    "tan",
    "tanh",
    "to_casadi",
    "sx_jet",
    "zeros_like",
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

# --------------------------------------------------------------------------
# backend helpers (coefficient level)
# --------------------------------------------------------------------------


def _casadi_types() -> tuple[type, ...]:
    ca = sys.modules.get("casadi")
    if ca is None:
        return ()
    return (ca.SX, ca.MX, ca.DM)


def _mpmath_types() -> tuple[type, ...]:
    mp = sys.modules.get("mpmath")
    if mp is None:
        return ()
    return (mp.mpf, mp.mpc)


_CASADI_NAMES = {
    "sin": "sin",
    "cos": "cos",
    "exp": "exp",
    "log": "log",
    "sqrt": "sqrt",
    "arctan2": "atan2",
}
_MPMATH_NAMES = {
    "sin": "sin",
    "cos": "cos",
    "exp": "exp",
    "log": "log",
    "sqrt": "sqrt",
    "arctan2": "atan2",
}
_NUMPY_UFUNCS = {
    "sin": np.sin,
    "cos": np.cos,
    "exp": np.exp,
    "log": np.log,
    "sqrt": np.sqrt,
    "arctan2": np.arctan2,
}


def _scalar_function(name: str, args: tuple[Any, ...]):
    """The scalar implementation of ``name`` for these (object) elements."""
    ct = _casadi_types()
    if ct and any(isinstance(a, ct) for a in args):
        return getattr(sys.modules["casadi"], _CASADI_NAMES[name])
    mt = _mpmath_types()
    if mt and any(isinstance(a, mt) for a in args):
        return getattr(sys.modules["mpmath"], _MPMATH_NAMES[name])
    return _NUMPY_UFUNCS[name]


def _make_object_ufunc(name: str, nin: int) -> np.ufunc:
    def scalar(*args):
        return _scalar_function(name, args)(*args)

    return np.frompyfunc(scalar, nin, 1)


_OBJECT_UFUNCS = {
    name: _make_object_ufunc(name, 2 if name == "arctan2" else 1) for name in _NUMPY_UFUNCS
}


def _elementwise(name: str, *args: Any) -> Any:
    """Apply the elementwise function ``name`` to coefficient arrays or values.

    numpy float arrays and ``Interval`` arrays go through the numpy ufunc;
    object arrays through a per-element dispatch (CasADi / mpmath / numpy
    scalar function); raw CasADi matrices through CasADi.
    """
    ct = _casadi_types()
    if ct and any(isinstance(a, ct) for a in args):
        return getattr(sys.modules["casadi"], _CASADI_NAMES[name])(*args)
    if any(isinstance(a, np.ndarray) and a.dtype == object for a in args):
        return _OBJECT_UFUNCS[name](*args)
    mt = _mpmath_types()
    if mt and any(isinstance(a, mt) for a in args):
        return getattr(sys.modules["mpmath"], _MPMATH_NAMES[name])(*args)
    return _NUMPY_UFUNCS[name](*args)


def _is_float_backend(c: Any) -> bool:
    """True for the numeric backend (numpy float arrays): domain checks apply."""
    return isinstance(c, np.ndarray) and c.dtype.kind == "f"


def _object_array(items: Sequence[Any], shape: tuple[int, ...]) -> np.ndarray:
    arr = np.empty(len(items), dtype=object)
    arr[:] = list(items)
    return arr.reshape(shape)


def _as_value(x: Any) -> Any:
    """Normalise a non-jet operand into something coefficient ops accept.

    Python/numpy numbers and numeric arrays become float arrays; CasADi
    matrices become object arrays of scalars (a 1x1 matrix a 0-d array, a
    column vector a 1-d array, otherwise 2-d); object arrays and other array
    types (``Interval``) are returned unchanged.
    """
    ct = _casadi_types()
    if ct and isinstance(x, ct):
        ca = sys.modules["casadi"]
        if isinstance(x, ca.DM):
            arr = np.asarray(x.full(), dtype=float)
            if arr.shape == (1, 1):
                return arr.reshape(())
            return arr.reshape(-1) if arr.shape[1] == 1 else arr
        rows, cols = x.shape
        items = [x[i, j] for i in range(rows) for j in range(cols)]
        if (rows, cols) == (1, 1):
            return _object_array(items, ())
        return _object_array(items, (rows,) if cols == 1 else (rows, cols))
    if isinstance(x, np.ndarray):
        if x.dtype.kind in "biu":
            return x.astype(float)
        if x.dtype.kind == "f" and not np.all(np.isfinite(x)):
            raise InputError("operand: contains NaN or inf")
        return x
    if isinstance(x, numbers.Number) and not isinstance(x, (complex, np.complexfloating)):
        if _mpmath_types() and isinstance(x, _mpmath_types()):
            return _object_array([x], ())
        v = np.asarray(x, dtype=float)
        if not np.isfinite(v):
            raise InputError(f"operand: {x!r} is not finite")
        return v
    mt = _mpmath_types()
    if mt and isinstance(x, mt):
        return _object_array([x], ())
    if isinstance(x, (list, tuple)):
        arr = np.asarray(x)
        if arr.dtype.kind in "biuf":
            return _as_value(arr.astype(float))
        raise InputError(f"cannot use {type(x).__name__} {x!r} as a jet operand")
    if hasattr(x, "__array_function__") and hasattr(x, "shape"):
        return x  # another array type (repro.scalars.intervals.Interval)
    raise InputError(f"cannot use an object of type {type(x).__name__} as a jet operand")


def _shape(x: Any) -> tuple[int, ...]:
    return tuple(x.shape) if hasattr(x, "shape") else ()


def _zeros_like_value(v: Any, n: int) -> Any:
    """``n`` zero rows shaped like the value ``v`` (float zeros for numeric
    values, ``v * 0`` otherwise so that symbolic/interval types stay closed)."""
    shape = _shape(v)
    if isinstance(v, np.ndarray) and v.dtype.kind == "f":
        return np.zeros((n, *shape))
    row = np.expand_dims(v, 0) * 0.0
    return np.concatenate([row] * n, axis=0)


def _expand(c: Any, ndim: int) -> Any:
    """Insert unit value axes after the degree axis so that ``c`` has value
    ndim ``ndim`` (numpy broadcasting then aligns values, not degrees)."""
    vshape = tuple(c.shape[1:])
    if len(vshape) >= ndim:
        return c
    return np.reshape(c, (c.shape[0],) + (1,) * (ndim - len(vshape)) + vshape)


def _rowdot(p: Any, q: Any) -> Any:
    """Σ_i p_i q_i over axis 0, keeping the axis (a row)."""
    return np.sum(p * q, axis=0, keepdims=True)


def _divide(num: Any, den: Any) -> Any:
    """num / den; for object arrays numpy's floating-point error flags are
    ignored (CasADi's MX constant folding sets them spuriously)."""
    if isinstance(num, np.ndarray) and num.dtype == object or (
        isinstance(den, np.ndarray) and den.dtype == object
    ):
        with np.errstate(all="ignore"):
            return num / den
    return num / den


def _weights(values: Sequence[float], ndim: int) -> np.ndarray:
    """A float column (len, 1, ..., 1) to scale rows along the degree axis."""
    return np.asarray(values, dtype=float).reshape((len(values),) + (1,) * ndim)


def _is_numeric_value(v: Any) -> bool:
    """A real number or a numeric (non-object) numpy array."""
    if isinstance(v, np.ndarray):
        return v.dtype.kind in "biuf"
    return isinstance(v, (int, float, np.integer, np.floating)) and not isinstance(v, bool)


def _domain_check(bad: Any, message: str) -> None:
    if np.any(bad):
        raise DomainError(message)


# --------------------------------------------------------------------------
# the Jet type
# --------------------------------------------------------------------------


class Jet:
    """Truncated Taylor series ``f(t0 + τ) = Σ_{k=0..n} c_k τ^k`` of an array.

    Args:
        coefficients: array of shape ``(n + 1, *shape)``: axis 0 is the degree
            ``k`` (units of ``f`` per ``s^k`` when τ is a time [s]).  Numeric
            input (lists, int or float arrays) is converted to a float array
            and must be finite; object arrays (CasADi SX/MX, mpmath) and
            ``repro.scalars.intervals.Interval`` arrays are kept as they are.

    Raises:
        InputError: not at least 1-D, empty degree axis, or non-finite numbers.
    """

    __slots__ = ("_c",)
    __array_priority__ = 10000.0

    def __init__(self, coefficients: Any):
        c = coefficients
        if isinstance(c, Jet):
            c = c.coefficients
        if isinstance(c, (list, tuple)) or (isinstance(c, np.ndarray) and c.dtype.kind in "biuf"):
            try:
                c = np.asarray(c, dtype=float)
            except (TypeError, ValueError) as err:
                raise InputError(f"coefficients: not a numeric array ({err})") from err
            if not np.all(np.isfinite(c)):
                raise InputError("coefficients: must be finite (found NaN or inf)")
        elif not hasattr(c, "shape"):
            raise InputError(
                f"coefficients: expected an array of shape (order + 1, *shape), "
                f"got {type(c).__name__}"
            )
        if len(c.shape) < 1 or c.shape[0] < 1:
            raise InputError(
                f"coefficients: expected shape (order + 1, *shape) with order >= 0, "
                f"got shape {tuple(c.shape)}"
            )
        self._c = c

    @classmethod
    def _wrap(cls, c: Any) -> Jet:
        obj = cls.__new__(cls)
        obj._c = c
        return obj

    # -- construction -------------------------------------------------------

    @classmethod
    def variable(cls, t0: Any, order: int) -> Jet:
        """Jet of the identity ``t`` at ``t0``: coefficients ``[t0, 1, 0, ...]``.

        Args:
            t0: expansion time(s) [s]; a scalar or an array (one jet per entry,
                e.g. the start or midpoint of every interval), or a symbolic /
                interval value.
            order: truncation order n >= 0.
        """
        order = _check_order(order)
        v = _as_value(t0)
        if _is_float_backend(v) and not np.all(np.isfinite(v)):
            raise InputError("t0: must be finite")
        zeros = _zeros_like_value(v, order + 1)
        rows = [np.expand_dims(v, 0)]
        if order >= 1:
            rows.append(zeros[0:1] + 1.0)
        if order >= 2:
            rows.append(zeros[2:])
        return cls._wrap(np.concatenate(rows, axis=0))

    @classmethod
    def constant(cls, value: Any, order: int) -> Jet:
        """Jet of a constant: coefficients ``[value, 0, ..., 0]``.

        Args:
            value: the constant (any unit); scalar, array, or symbolic value.
            order: truncation order n >= 0.
        """
        order = _check_order(order)
        v = _as_value(value)
        if _is_float_backend(v) and not np.all(np.isfinite(v)):
            raise InputError("value: must be finite")
        rows = [np.expand_dims(v, 0)]
        if order >= 1:
            rows.append(_zeros_like_value(v, order))
        return cls._wrap(np.concatenate(rows, axis=0))

    @classmethod
    def from_casadi(
        cls, sx: Any, order: int, shape: tuple[int, ...] | int = (), symbol_type: str = "SX"
    ) -> Jet:
        """Same as :func:`sx_jet`."""
        return sx_jet(sx, order, shape, symbol_type=symbol_type)

    # -- array protocol ------------------------------------------------------

    @property
    def coefficients(self) -> Any:
        """Coefficient array, shape ``(order + 1, *shape)``, axis 0 = degree."""
        return self._c

    @property
    def order(self) -> int:
        """Truncation order n (the number of coefficients minus one)."""
        return int(self._c.shape[0]) - 1

    @property
    def shape(self) -> tuple[int, ...]:
        """Shape of the value (without the degree axis)."""
        return tuple(self._c.shape[1:])

    @property
    def ndim(self) -> int:
        """Number of value dimensions."""
        return len(self._c.shape) - 1

    @property
    def size(self) -> int:
        """Number of value entries."""
        return int(math.prod(self.shape))

    @property
    def value(self) -> Any:
        """The constant term ``c_0`` = f(t0) (array of shape ``shape``)."""
        return self._c[0]

    @property
    def dtype(self) -> Any:
        """dtype of the coefficient array (float, object, ...)."""
        return getattr(self._c, "dtype", None)

    def __len__(self) -> int:
        if self.ndim == 0:
            raise TypeError("len() of a scalar (0-d) Jet")
        return int(self._c.shape[1])

    def __iter__(self):
        for i in range(len(self)):
            yield self[i]

    def __getitem__(self, idx: Any) -> Jet:
        if not isinstance(idx, tuple):
            idx = (idx,)
        if isinstance(idx, tuple) and any(isinstance(i, Jet) for i in idx):
            raise InputError("a Jet cannot be used as an index")
        return Jet._wrap(self._c[(slice(None), *idx)])

    @property
    def T(self) -> Jet:
        """Value axes reversed (like ``ndarray.T``)."""
        return self.transpose()

    def transpose(self, *axes: int) -> Jet:
        """Permute the value axes (like ``ndarray.transpose``)."""
        nd = self.ndim
        if len(axes) == 1 and isinstance(axes[0], (tuple, list)):
            axes = tuple(axes[0])
        if not axes:
            axes = tuple(range(nd - 1, -1, -1))
        if sorted(_norm_axis(a, nd, "axes") for a in axes) != list(range(nd)):
            raise InputError(f"axes: {axes} is not a permutation of the {nd} value axes")
        perm = (0, *(_norm_axis(a, nd, "axes") + 1 for a in axes))
        return Jet._wrap(np.transpose(self._c, perm))

    @property
    def mT(self) -> Jet:  # noqa: N802 (numpy name)
        """Matrix transpose: the last two value axes swapped (like ``ndarray.mT``)."""
        if self.ndim < 2:
            raise InputError("mT: needs at least two value dimensions")
        return self.swapaxes(-1, -2)

    def swapaxes(self, axis1: int, axis2: int) -> Jet:
        """Interchange two value axes."""
        nd = self.ndim
        perm = list(range(nd))
        i, j = _norm_axis(axis1, nd, "axis1"), _norm_axis(axis2, nd, "axis2")
        perm[i], perm[j] = perm[j], perm[i]
        return self.transpose(*perm)

    def reshape(self, *shape: Any) -> Jet:
        """Reshape the value (the degree axis is kept; ``-1`` allowed)."""
        if len(shape) == 1 and isinstance(shape[0], (tuple, list)):
            shape = tuple(shape[0])
        try:
            return Jet._wrap(np.reshape(self._c, (self._c.shape[0], *shape)))
        except ValueError as err:
            raise InputError(f"shape: cannot reshape {self.shape} into {shape}") from err

    def ravel(self) -> Jet:
        """Flatten the value (C order)."""
        return self.reshape(-1)

    def sum(self, axis: int | tuple[int, ...] | None = None) -> Jet:
        """Sum over value axes (all of them by default)."""
        nd = self.ndim
        if axis is None:
            axes = tuple(range(1, nd + 1))
        elif isinstance(axis, tuple):
            axes = tuple(_norm_axis(a, nd, "axis") + 1 for a in axis)
        else:
            axes = (_norm_axis(axis, nd, "axis") + 1,)
        if not axes:
            return self
        return Jet._wrap(np.sum(self._c, axis=axes))

    def truncate(self, order: int) -> Jet:
        """The same series truncated to a lower ``order``."""
        order = _check_order(order)
        if order > self.order:
            raise InputError(f"order: cannot truncate order {self.order} to {order}")
        return Jet._wrap(self._c[: order + 1])

    # -- evaluation and derivatives ----------------------------------------

    def evaluate(self, tau: Any) -> Any:
        """Value of the polynomial at local time(s) ``tau`` [s] (Horner).

        ``tau`` broadcasts with the value shape, e.g. ``tau`` of shape
        ``shape`` (one local time per entry) or a scalar.
        """
        t = _as_value(tau)
        nd = max(self.ndim, len(_shape(t)))
        c = _expand(self._c, nd)
        n = self.order
        v = c[n : n + 1]
        for k in range(n - 1, -1, -1):
            v = v * t + c[k : k + 1]
        return v[0]

    def __call__(self, tau: Any) -> Any:
        return self.evaluate(tau)

    def derivatives(self) -> Any:
        """Time derivatives ``f^(k)(t0) = k! c_k`` for k = 0..n (shape of
        ``coefficients``; units of ``f`` per ``s^k``)."""
        fact = _weights([math.factorial(k) for k in range(self.order + 1)], self.ndim)
        return self._c * fact

    def taylor_derivative(self, k: int) -> Any:
        """The k-th time derivative at t0: ``k! c_k`` (shape ``shape``)."""
        if not isinstance(k, numbers.Integral) or k < 0 or k > self.order:
            raise InputError(f"k: must be an integer in [0, {self.order}], got {k!r}")
        return self._c[k] * float(math.factorial(int(k)))

    def differentiate(self) -> Jet:
        """Jet of the time derivative f' (order n - 1)."""
        n = self.order
        if n < 1:
            raise InputError("cannot differentiate an order-0 jet (its derivative is unknown)")
        return Jet._wrap(self._c[1:] * _weights(range(1, n + 1), self.ndim))

    def integrate(self, constant: Any = 0.0) -> Jet:
        """Jet (order n + 1) of the antiderivative F with F(t0) = ``constant``."""
        n = self.order
        c0 = _as_value(constant)
        nd = max(self.ndim, len(_shape(c0)))
        body = _expand(self._c, nd) / _weights([k + 1 for k in range(n + 1)], nd)
        first = _expand(self._c, nd)[0:1] * 0.0 + c0
        return Jet._wrap(np.concatenate([first, body], axis=0))

    def full_product(self, other: Any) -> Any:
        """Exact (untruncated) product coefficients, shape ``(n + m + 1, ...)``."""
        from repro.scalars.polynomials import poly_mul

        other = asjet(other, self.order) if not isinstance(other, Jet) else other
        a, b = _align_pair(self._c, other._c)
        return poly_mul(a, b)

    def integral(self, lo: Any, hi: Any) -> Any:
        """Exact ``∫_lo^hi Σ c_k τ^k dτ`` of the polynomial (local time [s])."""
        from repro.scalars.polynomials import poly_integral

        return poly_integral(self._c, lo, hi)

    # -- arithmetic -----------------------------------------------------------

    def __neg__(self) -> Jet:
        return Jet._wrap(-self._c)

    def __pos__(self) -> Jet:
        return self

    def __add__(self, other: Any) -> Jet:
        return _add(self, other)

    def __radd__(self, other: Any) -> Jet:
        return _add(other, self)

    def __sub__(self, other: Any) -> Jet:
        return _sub(self, other)

    def __rsub__(self, other: Any) -> Jet:
        return _sub(other, self)

    def __mul__(self, other: Any) -> Jet:
        return _mul(self, other)

    def __rmul__(self, other: Any) -> Jet:
        return _mul(other, self)

    def __truediv__(self, other: Any) -> Jet:
        return _div(self, other)

    def __rtruediv__(self, other: Any) -> Jet:
        return _div(other, self)

    def __pow__(self, p: Any) -> Jet:
        return power(self, p)

    def __rpow__(self, base: Any) -> Jet:
        return power(base, self)

    def __matmul__(self, other: Any) -> Jet:
        return matmul(self, other)

    def __rmatmul__(self, other: Any) -> Jet:
        return matmul(other, self)

    def __bool__(self) -> bool:
        raise TypeError("the truth value of a Jet is undefined (compare its coefficients)")

    def __array__(self, *args: Any, **kwargs: Any):
        raise TypeError(
            "a Jet is not convertible to a numpy array: use jet.coefficients, "
            "jet.evaluate(tau) or repro.scalars.taylor.stack/concatenate"
        )

    def __array_ufunc__(self, ufunc: np.ufunc, method: str, *inputs: Any, **kwargs: Any):
        if method != "__call__" or kwargs:
            return NotImplemented
        fn = _UFUNC_DISPATCH.get(ufunc.__name__)
        if fn is None:
            return NotImplemented
        return fn(*inputs)

    def __array_function__(self, func: Any, types: Any, args: Any, kwargs: Any):
        fn = _FUNCTION_DISPATCH.get(getattr(func, "__name__", ""))
        if fn is None:
            return NotImplemented
        return fn(*args, **kwargs)

    def __repr__(self) -> str:
        return f"Jet(order={self.order}, shape={self.shape}, coefficients={self._c!r})"


# --------------------------------------------------------------------------
# lifting and alignment
# --------------------------------------------------------------------------


def _check_order(order: Any) -> int:
    if isinstance(order, bool) or not isinstance(order, numbers.Integral) or order < 0:
        raise InputError(f"order: must be an integer >= 0, got {order!r}")
    return int(order)


def _norm_axis(axis: Any, ndim: int, name: str) -> int:
    if not isinstance(axis, numbers.Integral) or not -ndim <= axis < max(ndim, 1):
        raise InputError(f"{name}: axis {axis!r} out of range for {ndim} value dimensions")
    if ndim == 0:
        raise InputError(f"{name}: a 0-d jet has no axis {axis!r}")
    return int(axis) % ndim


def is_jet(x: Any) -> bool:
    """True if ``x`` is a :class:`Jet`."""
    return isinstance(x, Jet)


def order_of(x: Any) -> int | None:
    """Order of a jet, or the common order of the jets in a (nested) list or
    tuple; ``None`` if there is no jet.

    Raises:
        InputError: the sequence mixes jets of different orders.
    """
    if isinstance(x, Jet):
        return x.order
    if isinstance(x, (list, tuple)):
        orders = {o for o in (order_of(e) for e in x) if o is not None}
        if len(orders) > 1:
            raise InputError(f"jets of different orders mixed: {sorted(orders)}")
        return orders.pop() if orders else None
    return None


def asjet(x: Any, order: int) -> Jet:
    """``x`` as a jet of ``order``: jets are checked, (nested) lists stacked,
    constants lifted.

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


def _pair(a: Any, b: Any) -> tuple[Jet, Jet]:
    """Both operands as jets of the same order (constants lifted)."""
    order = order_of([a, b])
    if order is None:
        raise InputError("at least one operand must be a Jet")
    return asjet(a, order), asjet(b, order)


def _align_pair(a: Any, b: Any) -> tuple[Any, Any]:
    nd = max(len(a.shape), len(b.shape)) - 1
    return _expand(a, nd), _expand(b, nd)


def _broadcast_error(a: Any, b: Any, err: Exception) -> InputError:
    return InputError(f"shapes {_shape(a)[1:]} and {_shape(b)[1:]} do not broadcast ({err})")


# --------------------------------------------------------------------------
# arithmetic kernels
# --------------------------------------------------------------------------


def _shift(j: Jet, v: Any, jet_sign: float, const_first: bool) -> Jet:
    """``j + v``, ``j - v`` or ``v - j`` for a constant value v: only the
    constant term changes (no lifting of v to a full jet)."""
    c = _expand(j._c, len(_shape(v)))
    head = c[0:1]
    try:
        if const_first:
            row0 = v - head
        else:
            row0 = head + v if jet_sign > 0 else head - v
    except ValueError as err:
        raise InputError(f"shapes {j.shape} and {_shape(v)} do not broadcast ({err})") from err
    if c.shape[0] == 1:
        return Jet._wrap(row0)
    rest = -c[1:] if const_first else c[1:]
    shape = tuple(row0.shape[1:])
    if tuple(rest.shape[1:]) != shape:
        rest = np.broadcast_to(rest, (rest.shape[0], *shape))
    return Jet._wrap(np.concatenate([row0, rest], axis=0))


def _add(a: Any, b: Any) -> Jet:
    a, b = _lift_or_keep(a), _lift_or_keep(b)
    if not isinstance(b, Jet):
        return _shift(a, _as_value(b), 1.0, False)
    if not isinstance(a, Jet):
        return _shift(b, _as_value(a), 1.0, False)
    a, b = _pair(a, b)
    ca, cb = _align_pair(a._c, b._c)
    try:
        return Jet._wrap(ca + cb)
    except ValueError as err:
        raise _broadcast_error(ca, cb, err) from err


def _sub(a: Any, b: Any) -> Jet:
    a, b = _lift_or_keep(a), _lift_or_keep(b)
    if not isinstance(b, Jet):
        return _shift(a, _as_value(b), -1.0, False)
    if not isinstance(a, Jet):
        return _shift(b, _as_value(a), 1.0, True)
    a, b = _pair(a, b)
    ca, cb = _align_pair(a._c, b._c)
    try:
        return Jet._wrap(ca - cb)
    except ValueError as err:
        raise _broadcast_error(ca, cb, err) from err


def _scale(j: Jet, v: Any) -> Jet:
    """Jet times a constant value (no lifting: one product for all degrees)."""
    c = _expand(j._c, len(_shape(v)))
    try:
        return Jet._wrap(c * v)
    except ValueError as err:
        raise InputError(f"shapes {j.shape} and {_shape(v)} do not broadcast ({err})") from err


def _cauchy(ca: Any, cb: Any) -> Any:
    """Truncated Cauchy product of two aligned coefficient arrays."""
    n = ca.shape[0] - 1
    rows = [ca[0:1] * cb[0:1]]
    for k in range(1, n + 1):
        rows.append(_rowdot(ca[: k + 1], cb[k::-1]))
    return np.concatenate(rows, axis=0)


def _mul(a: Any, b: Any) -> Jet:
    a = _lift_or_keep(a)
    b = _lift_or_keep(b)
    if not isinstance(a, Jet):
        return _scale(b, _as_value(a))
    if not isinstance(b, Jet):
        return _scale(a, _as_value(b))
    if a.order != b.order:
        raise InputError(f"jets of different orders combined: {a.order} and {b.order}")
    ca, cb = _align_pair(a._c, b._c)
    try:
        return Jet._wrap(_cauchy(ca, cb))
    except ValueError as err:
        raise _broadcast_error(ca, cb, err) from err


def _reciprocal_coeffs(cb: Any, ca: Any | None = None) -> Any:
    """Coefficients of ca / cb (ca = 1 if None); cb[0] must be nonzero."""
    n = cb.shape[0] - 1
    b0 = cb[0:1]
    if _is_float_backend(cb):
        _domain_check(b0 == 0.0, "division by a jet whose constant term is zero")
    rows: list[Any] = []
    for k in range(n + 1):
        if ca is None:
            num = (b0 * 0.0 + 1.0) if k == 0 else None
        else:
            num = ca[k : k + 1]
        if k > 0:
            conv = _rowdot(cb[1 : k + 1], np.concatenate(rows[::-1], axis=0))
            num = -conv if num is None else num - conv
        rows.append(_divide(num, b0))
    return np.concatenate(rows, axis=0)


def _div(a: Any, b: Any) -> Jet:
    a = _lift_or_keep(a)
    b = _lift_or_keep(b)
    if not isinstance(b, Jet):
        v = _as_value(b)
        if _is_float_backend(v):
            _domain_check(v == 0.0, "division by zero")
        return _divide_by_value(a, v)
    a, b = _pair(a, b)
    ca, cb = _align_pair(a._c, b._c)
    try:
        return Jet._wrap(_reciprocal_coeffs(cb, ca))
    except DomainError:
        raise
    except ValueError as err:
        raise _broadcast_error(ca, cb, err) from err


def _divide_by_value(a: Jet, v: Any) -> Jet:
    c = _expand(a._c, len(_shape(v)))
    try:
        return Jet._wrap(_divide(c, v))
    except ValueError as err:
        raise InputError(f"shapes {a.shape} and {_shape(v)} do not broadcast ({err})") from err


def _ipow(x: Jet, p: int) -> Jet:
    if p < 0:
        return _div(1.0, _ipow(x, -p))
    if p == 0:
        return Jet._wrap(x._c * 0.0 + _first_row_one(x._c))
    result: Jet | None = None
    base = x
    while True:
        if p & 1:
            result = base if result is None else _mul(result, base)
        p >>= 1
        if not p:
            break
        base = _mul(base, base)
    assert result is not None
    return result


def _first_row_one(c: Any) -> np.ndarray:
    """Float column [1, 0, ..., 0] broadcasting along the degree axis."""
    w = [1.0] + [0.0] * (c.shape[0] - 1)
    return _weights(w, len(c.shape) - 1)


def _integrate_rows(c0: Any, d: Any) -> Jet:
    """Jet with constant row ``c0`` and derivative coefficients ``d`` (order n-1)."""
    m = d.shape[0]
    if m == 0:
        return Jet._wrap(c0)
    body = d / _weights([k + 1 for k in range(m)], len(d.shape) - 1)
    return Jet._wrap(np.concatenate([c0 + body[0:1] * 0.0, body], axis=0))


# --------------------------------------------------------------------------
# elementary functions
# --------------------------------------------------------------------------


def _jet_exp(x: Jet) -> Jet:
    c = x._c
    n = x.order
    da = c * _weights(range(n + 1), x.ndim)  # j a_j
    rows = [_elementwise("exp", c[0:1])]
    for k in range(1, n + 1):
        rows.append(_rowdot(da[1 : k + 1], np.concatenate(rows[::-1], axis=0)) / float(k))
    return Jet._wrap(np.concatenate(rows, axis=0))


def _jet_log(x: Jet) -> Jet:
    c = x._c
    n = x.order
    a0 = c[0:1]
    if _is_float_backend(c):
        _domain_check(a0 <= 0.0, "log of a jet whose constant term is <= 0")
    rows = [_elementwise("log", a0)]
    dl: list[Any] = []  # j l_j
    for k in range(1, n + 1):
        num = c[k : k + 1] * float(k)
        if k > 1:
            num = num - _rowdot(np.concatenate(dl, axis=0), c[k - 1 : 0 : -1])
        lk = _divide(num, a0 * float(k))
        rows.append(lk)
        dl.append(lk * float(k))
    return Jet._wrap(np.concatenate(rows, axis=0))


def _jet_sqrt(x: Jet) -> Jet:
    c = x._c
    n = x.order
    a0 = c[0:1]
    if _is_float_backend(c):
        if n >= 1:
            _domain_check(a0 <= 0.0, "sqrt of a jet whose constant term is <= 0")
        else:
            _domain_check(a0 < 0.0, "sqrt of a negative number")
    s0 = _elementwise("sqrt", a0)
    rows = [s0]
    if n >= 1:
        two_s0 = s0 * 2.0
        for k in range(1, n + 1):
            num = c[k : k + 1]
            if k > 1:
                s = np.concatenate(rows[1:k], axis=0)
                num = num - _rowdot(s, s[::-1])
            rows.append(_divide(num, two_s0))
    return Jet._wrap(np.concatenate(rows, axis=0))


def _jet_rpow(x: Jet, p: Any) -> Jet:
    """x ** p for a real (non-integer or array) exponent p: requires c0 > 0."""
    c = x._c
    n = x.order
    a0 = c[0:1]
    pv = np.asarray(p, dtype=float)
    if not np.all(np.isfinite(pv)):
        raise InputError(f"p: exponent must be finite, got {p!r}")
    nd = max(x.ndim, pv.ndim)
    c = _expand(c, nd)
    a0 = c[0:1]
    if _is_float_backend(c):
        _domain_check(a0 <= 0.0, "real power of a jet whose constant term is <= 0")
        y0 = np.power(a0, pv)
    else:
        y0 = _elementwise("exp", _elementwise("log", a0) * pv)
    rows = [y0]
    ja = c * _weights(range(n + 1), nd)  # j a_j (exact integer weights)
    for k in range(1, n + 1):
        # k a0 y_k = p Σ_j j a_j y_{k-j} + Σ_j (j - k) a_j y_{k-j}, j = 1..k: only
        # exact integer weights and one product with p (rigorous for intervals)
        ys = np.concatenate(rows[::-1], axis=0)  # y_{k-1}, ..., y_0
        s1 = _rowdot(ja[1 : k + 1], ys)
        s2 = _rowdot(c[1 : k + 1] * _weights([j - k for j in range(1, k + 1)], nd), ys)
        rows.append(_divide(s1 * pv + s2, a0 * float(k)))
    return Jet._wrap(np.concatenate(rows, axis=0))


def _jet_sincos(x: Jet) -> tuple[Jet, Jet]:
    c = x._c
    n = x.order
    da = c * _weights(range(n + 1), x.ndim)
    s_rows = [_elementwise("sin", c[0:1])]
    c_rows = [_elementwise("cos", c[0:1])]
    for k in range(1, n + 1):
        d = da[1 : k + 1]
        sk = _rowdot(d, np.concatenate(c_rows[::-1], axis=0)) / float(k)
        ck = _rowdot(d, np.concatenate(s_rows[::-1], axis=0)) / float(-k)
        s_rows.append(sk)
        c_rows.append(ck)
    return (
        Jet._wrap(np.concatenate(s_rows, axis=0)),
        Jet._wrap(np.concatenate(c_rows, axis=0)),
    )


def _jet_atan2(y: Jet, x: Jet) -> Jet:
    cy, cx = _align_pair(y._c, x._c)
    try:
        cy, cx = cy + cx * 0.0, cx + cy * 0.0
    except ValueError as err:
        raise _broadcast_error(cy, cx, err) from err
    if _is_float_backend(cy) and _is_float_backend(cx):
        _domain_check(
            (cy[0] == 0.0) & (cx[0] == 0.0), "atan2 of jets whose constant terms are both zero"
        )
    theta0 = _elementwise("arctan2", cy[0:1], cx[0:1])
    n = cy.shape[0] - 1
    if n == 0:
        return Jet._wrap(theta0)
    yj, xj = Jet._wrap(cy), Jet._wrap(cx)
    dy, dx = yj.differentiate(), xj.differentiate()
    ym, xm = yj.truncate(n - 1), xj.truncate(n - 1)
    num = _mul(xm, dy) - _mul(ym, dx)
    den = _mul(xm, xm) + _mul(ym, ym)
    d = _reciprocal_coeffs(den._c, num._c)
    return _integrate_rows(theta0, d)


def _lift1(x: Any) -> Jet | None:
    if isinstance(x, Jet):
        return x
    if isinstance(x, (list, tuple)) and order_of(x) is not None:
        return stack(x)
    return None


def _lift_or_keep(x: Any) -> Any:
    j = _lift1(x)
    return x if j is None else j


def _value_level(x: Any) -> Any:
    """A non-jet argument of a module function, ready for numpy/CasADi."""
    if isinstance(x, (list, tuple)):
        return _as_value(x)
    return x


def sin(x: Any) -> Any:
    """Sine (x in [rad]); floats, arrays, CasADi values and jets."""
    j = _lift1(x)
    if j is None:
        return _elementwise("sin", _value_level(x))
    return _jet_sincos(j)[0]


def cos(x: Any) -> Any:
    """Cosine (x in [rad]); floats, arrays, CasADi values and jets."""
    j = _lift1(x)
    if j is None:
        return _elementwise("cos", _value_level(x))
    return _jet_sincos(j)[1]


def sincos(x: Any) -> tuple[Any, Any]:
    """``(sin x, cos x)`` computed together (one coupled recurrence for jets)."""
    j = _lift1(x)
    if j is None:
        v = _value_level(x)
        return _elementwise("sin", v), _elementwise("cos", v)
    return _jet_sincos(j)


def tan(x: Any) -> Any:
    """Tangent (x in [rad]); DomainError where cos of the constant term is 0."""
    s, c = sincos(x)
    if isinstance(s, Jet):
        return _div(s, c)
    return s / c


def exp(x: Any) -> Any:
    """Exponential; floats, arrays, CasADi values and jets."""
    j = _lift1(x)
    if j is None:
        return _elementwise("exp", _value_level(x))
    return _jet_exp(j)


def log(x: Any) -> Any:
    """Natural logarithm; DomainError for a jet with constant term <= 0."""
    j = _lift1(x)
    if j is None:
        v = _value_level(x)
        if _is_numeric_value(v):
            _domain_check(np.asarray(v) <= 0.0, "log of a number <= 0")
        return _elementwise("log", v)
    return _jet_log(j)


def sqrt(x: Any) -> Any:
    """Square root; DomainError for a jet with constant term <= 0 (order >= 1)."""
    j = _lift1(x)
    if j is None:
        v = _value_level(x)
        if _is_numeric_value(v):
            _domain_check(np.asarray(v) < 0.0, "sqrt of a negative number")
        return _elementwise("sqrt", v)
    return _jet_sqrt(j)


def square(x: Any) -> Any:
    """x * x."""
    j = _lift1(x)
    if j is None:
        v = _value_level(x)
        return v * v
    return _mul(j, j)


def atan2(y: Any, x: Any) -> Any:
    """Four-quadrant arctangent [rad] of ``y / x``; jets, floats, arrays, CasADi.

    Raises:
        DomainError: both constant terms zero (numeric backend, jets).
    """
    order = order_of([y, x])
    if order is None:
        return _elementwise("arctan2", _value_level(y), _value_level(x))
    return _jet_atan2(asjet(y, order), asjet(x, order))


def atan(x: Any) -> Any:
    """Arctangent [rad]."""
    return atan2(x, 1.0)


def _asin_acos(x: Any, which: str) -> Any:
    j = _lift1(x)
    if j is None:
        v = _value_level(x)
        r = sqrt(1.0 - v * v)
        return atan2(v, r) if which == "asin" else atan2(r, v)
    c0 = j._c[0:1]
    if _is_float_backend(j._c) and j.order >= 1:
        _domain_check(np.abs(c0) >= 1.0, f"{which} of a jet whose |constant term| >= 1")
    r0 = _elementwise("sqrt", 1.0 - c0 * c0)
    theta0 = _elementwise("arctan2", c0, r0) if which == "asin" else _elementwise(
        "arctan2", r0, c0
    )
    if j.order == 0:
        return Jet._wrap(theta0)
    jm = j.truncate(j.order - 1)
    r = _jet_sqrt(1.0 - _mul(jm, jm))
    d = _reciprocal_coeffs(r._c, j.differentiate()._c)
    if which == "acos":
        d = -d
    return _integrate_rows(theta0, d)


def asin(x: Any) -> Any:
    """Arcsine [rad]; DomainError for a jet with |constant term| >= 1."""
    return _asin_acos(x, "asin")


def acos(x: Any) -> Any:
    """Arccosine [rad]; DomainError for a jet with |constant term| >= 1."""
    return _asin_acos(x, "acos")


def sinh(x: Any) -> Any:
    """Hyperbolic sine."""
    return (exp(x) - exp(-x)) * 0.5 if _lift1(x) is not None else _hyper(x, "sinh")


def cosh(x: Any) -> Any:
    """Hyperbolic cosine."""
    return (exp(x) + exp(-x)) * 0.5 if _lift1(x) is not None else _hyper(x, "cosh")


def tanh(x: Any) -> Any:
    """Hyperbolic tangent."""
    if _lift1(x) is not None:
        e = exp(-2.0 * _lift1(x))
        return (1.0 - e) / (1.0 + e)
    return _hyper(x, "tanh")


def _hyper(x: Any, name: str) -> Any:
    v = _value_level(x)
    ep, em = _elementwise("exp", v), _elementwise("exp", -v)
    if name == "sinh":
        return (ep - em) * 0.5
    if name == "cosh":
        return (ep + em) * 0.5
    return (ep - em) / (ep + em)


def power(x: Any, p: Any) -> Any:
    """``x ** p``.

    * integer ``p`` (or an integer-valued float): repeated squaring of the
      truncated series (any sign of the constant term; ``p < 0`` divides);
    * real ``p`` (scalar or array broadcasting with the value): the
      recurrence ``k a0 y_k = Σ_{j=1..k} (p j - (k - j)) a_j y_{k-j}``, which
      requires a constant term > 0 (DomainError otherwise, numeric backend);
    * jet ``p``: ``exp(p log x)`` (constant term of ``x`` > 0).
    """
    xj, pj = _lift1(x), _lift1(p)
    if xj is None and pj is None:
        xv, pv = _value_level(x), _value_level(p)
        if _is_numeric_value(xv) and _is_numeric_value(pv):
            pa = np.asarray(pv, dtype=float)
            _domain_check(
                (np.asarray(xv) < 0.0) & (pa != np.round(pa)),
                "non-integer power of a negative number",
            )
            return np.power(np.asarray(xv, dtype=float), pa)
        return xv**pv
    if pj is not None:
        order = order_of([x, p])
        return _jet_exp(_mul(asjet(p, order), _jet_log(asjet(x, order))))
    assert xj is not None
    if isinstance(p, np.ndarray) and p.ndim == 0 and p.dtype.kind in "biuf":
        p = float(p)
    if isinstance(p, numbers.Integral) and not isinstance(p, bool):
        return _ipow(xj, int(p))
    if isinstance(p, numbers.Real) and float(p).is_integer() and abs(p) < 2**31:
        return _ipow(xj, int(p))
    if isinstance(p, numbers.Real) and float(p) == 0.5:
        return _jet_sqrt(xj)
    pv = _as_value(p)
    if not _is_float_backend(pv):
        return _jet_exp(_jet_log(xj) * pv)
    return _jet_rpow(xj, pv)


# --------------------------------------------------------------------------
# array functions
# --------------------------------------------------------------------------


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
        values = [_as_value(s) for s in seq]
        shapes = [_shape(v) for v in values]
        if len(set(shapes)) > 1:
            try:
                common = np.broadcast_shapes(*shapes)
            except ValueError as err:
                raise InputError(f"seq: entry shapes {shapes} do not broadcast") from err
            values = [np.broadcast_to(v, common) for v in values]
        return np.stack(values, axis=axis)
    coeffs = _broadcast_coeffs([asjet(s, order)._c for s in seq])
    nd = len(coeffs[0].shape) - 1
    if not isinstance(axis, numbers.Integral) or not -(nd + 1) <= axis <= nd:
        raise InputError(f"axis: {axis!r} out of range for stacking {nd}-d values")
    cax = axis + 1 if axis >= 0 else axis
    return Jet._wrap(np.stack(coeffs, axis=cax))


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
        else np.broadcast_to(_expand(c, nd), (c.shape[0], *common))
        for c in coeffs
    ]


def concatenate(seq: Sequence[Any], axis: int = 0) -> Any:
    """Join jets and constants along an existing value axis (like
    ``np.concatenate``); non-jets are lifted.

    Raises:
        InputError: empty sequence, mixed orders, 0-d entries, shape mismatch.
    """
    seq = list(seq)
    if not seq:
        raise InputError("seq: need at least one array to concatenate")
    order = order_of(seq)
    if order is None:
        return np.concatenate([_as_value(s) for s in seq], axis=axis)
    coeffs = [asjet(s, order)._c for s in seq]
    nds = {len(c.shape) - 1 for c in coeffs}
    if len(nds) > 1 or 0 in nds:
        raise InputError("seq: entries must have the same number (>= 1) of value dimensions")
    nd = nds.pop()
    cax = _norm_axis(axis, nd, "axis") + 1
    try:
        return Jet._wrap(np.concatenate(coeffs, axis=cax))
    except ValueError as err:
        raise InputError(f"seq: shapes do not match for concatenation ({err})") from err


def sum(x: Any, axis: int | tuple[int, ...] | None = None) -> Any:  # noqa: A001
    """Sum over value axes (all by default); ``np.sum`` for non-jets."""
    j = _lift1(x)
    if j is None:
        return np.sum(_value_level(x), axis=axis)
    return j.sum(axis)


def _matmul_coeffs(ca: Any, cb: Any, a_jet: bool, b_jet: bool) -> Any:
    if a_jet and b_jet:
        n = ca.shape[0] - 1
        rows = [np.matmul(ca[0:1], cb[0:1])]
        for k in range(1, n + 1):
            rows.append(np.sum(np.matmul(ca[: k + 1], cb[k::-1]), axis=0, keepdims=True))
        return np.concatenate(rows, axis=0)
    return np.matmul(ca, cb)


def matmul(a: Any, b: Any) -> Any:
    """Matrix product (like ``np.matmul``: batched over leading value axes,
    1-d operands promoted and the promoted axis removed) of jets and/or
    constants.

    Raises:
        InputError: 0-d operand, inner dimensions differ, batch shapes do not
            broadcast, mixed orders.
    """
    order = order_of([a, b])
    if order is None:
        ct = _casadi_types()
        if ct and (isinstance(a, ct) or isinstance(b, ct)):
            return sys.modules["casadi"].mtimes(a, b)
        return np.matmul(_value_level(a), _value_level(b))
    aj = isinstance(a, Jet) or isinstance(a, (list, tuple)) and order_of(a) is not None
    bj = isinstance(b, Jet) or isinstance(b, (list, tuple)) and order_of(b) is not None
    A = asjet(a, order)._c if aj else _as_value(a)
    B = asjet(b, order)._c if bj else _as_value(b)
    va = tuple(A.shape[1:]) if aj else _shape(A)
    vb = tuple(B.shape[1:]) if bj else _shape(B)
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
        A = _expand(A, nd)
    if bj:
        B = _expand(B, nd)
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
    return Jet._wrap(C)


def matvec(a: Any, v: Any) -> Any:
    """Batched matrix-vector product ``a[..., i, j] v[..., j]`` (``np.matvec``
    semantics: batch axes of ``a`` and ``v`` broadcast)."""
    order = order_of([a, v])
    if order is None:
        av, vv = _value_level(a), _value_level(v)
        return np.matmul(av, np.expand_dims(vv, -1))[..., 0]
    vj = asjet(v, order)
    return matmul(a, vj[..., None])[..., 0]


def cross(a: Any, b: Any) -> Any:
    """Cross product of 3-vectors on the last axis (broadcast like ``np.cross``)."""
    order = order_of([a, b])
    if order is None:
        av, bv = _value_level(a), _value_level(b)
        if isinstance(av, np.ndarray) and isinstance(bv, np.ndarray) and av.dtype != object \
                and bv.dtype != object:
            return np.cross(av, bv)
    else:
        av, bv = asjet(a, order), asjet(b, order)
    if _shape(av)[-1:] != (3,) or _shape(bv)[-1:] != (3,):
        raise InputError(f"cross: last axis must have length 3, got {_shape(av)} and {_shape(bv)}")
    a0, a1, a2 = av[..., 0], av[..., 1], av[..., 2]
    b0, b1, b2 = bv[..., 0], bv[..., 1], bv[..., 2]
    return stack([a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0], axis=-1)


def dot(a: Any, b: Any) -> Any:
    """Contraction over the last axis with broadcasting: ``sum(a * b, axis=-1)``
    (the semantics of ``np.vecdot`` for real arrays, not of ``np.dot``)."""
    if order_of([a, b]) is None:
        return np.sum(_value_level(a) * _value_level(b), axis=-1)
    prod = _mul(a, b)
    if prod.ndim == 0:
        raise InputError("dot: operands must have at least one value dimension")
    return prod.sum(-1)


def norm(x: Any, axis: int = -1) -> Any:
    """Euclidean norm over ``axis``; DomainError for a jet of a zero vector."""
    j = _lift1(x)
    if j is None:
        v = _value_level(x)
        return sqrt(np.sum(v * v, axis=axis))
    return _jet_sqrt(_mul(j, j).sum(axis))


def zeros_like(x: Any) -> Any:
    """Zeros shaped like ``x``: a constant jet (float coefficients) for a jet."""
    if isinstance(x, Jet):
        return Jet._wrap(np.zeros((x.order + 1, *x.shape)))
    return np.zeros(_shape(_value_level(x)))


def ones_like(x: Any) -> Any:
    """Ones shaped like ``x``: a constant jet (float coefficients) for a jet."""
    if isinstance(x, Jet):
        return Jet.constant(np.ones(x.shape), x.order)
    return np.ones(_shape(_value_level(x)))


# --------------------------------------------------------------------------
# CasADi helpers
# --------------------------------------------------------------------------


def sx_jet(
    name_or_sx: Any, order: int, shape: tuple[int, ...] | int = (), symbol_type: str = "SX"
) -> Jet:
    """A jet whose coefficients are CasADi symbols or expressions.

    Args:
        name_or_sx: a name (new symbols ``casadi.SX.sym(name, (order+1)*size)``
            are created), or a CasADi SX/MX/DM holding the coefficients either
            as a vector of length ``(order + 1) * size`` in degree-major order
            (entry ``k * size + i`` is coefficient k of value entry i, value
            entries in C order — the layout :func:`to_casadi` produces) or as a
            matrix of shape ``(order + 1, size)`` (row = degree).  A DM gives
            a numeric (float) jet.
        order: truncation order n >= 0.
        shape: value shape of the jet.
        symbol_type: ``"SX"`` (default) or ``"MX"`` for new symbols.

    Raises:
        InputError: wrong number of entries, bad order, unknown symbol type.
    """
    import casadi as ca

    order = _check_order(order)
    shape = (int(shape),) if isinstance(shape, numbers.Integral) else tuple(int(s) for s in shape)
    size = int(math.prod(shape))
    total = (order + 1) * size
    if isinstance(name_or_sx, str):
        if symbol_type not in ("SX", "MX"):
            raise InputError(f"symbol_type: must be 'SX' or 'MX', got {symbol_type!r}")
        sym = getattr(ca, symbol_type).sym(name_or_sx, total)
    elif isinstance(name_or_sx, (ca.SX, ca.MX, ca.DM)):
        sym = name_or_sx
    else:
        raise InputError(
            f"name_or_sx: expected a name or a CasADi SX/MX/DM, got {type(name_or_sx).__name__}"
        )
    rows, cols = sym.shape
    if rows * cols != total:
        raise InputError(
            f"name_or_sx: has {rows * cols} entries, a jet of order {order} and shape "
            f"{shape} needs {total}"
        )
    if isinstance(sym, ca.DM):
        full = np.asarray(sym.full(), dtype=float)
        if (rows, cols) == (order + 1, size) and cols > 1:
            flat = full.reshape(-1)
        else:
            flat = full.reshape(-1, order="F")
        return Jet(flat.reshape((order + 1, *shape)))
    if (rows, cols) == (order + 1, size) and cols > 1 and rows > 1:
        items = [sym[k, i] for k in range(rows) for i in range(cols)]
    else:
        v = ca.vec(sym)  # column-major vec: identical to the entries of a vector
        items = ca.vertsplit(v, 1) if total > 1 else [v]
    return Jet._wrap(_object_array(items, (order + 1, *shape)))


def to_casadi(jet: Jet) -> Any:
    """All coefficients of a jet as one CasADi column vector, degree-major.

    Entry ``k * jet.size + i`` is coefficient ``k`` of value entry ``i``
    (value entries in C order), i.e. ``jet.coefficients.reshape(-1)``.  Returns
    ``casadi.SX`` (``casadi.MX`` if the coefficients are MX).  This is the
    inverse of :func:`sx_jet` on vectors.
    """
    import casadi as ca

    if not isinstance(jet, Jet):
        raise InputError(f"jet: expected a Jet, got {type(jet).__name__}")
    c = jet.coefficients
    if isinstance(c, np.ndarray) and c.dtype.kind == "f":
        return ca.SX(ca.DM(np.asarray(c).reshape(-1, 1)))
    if not (isinstance(c, np.ndarray) and c.dtype == object):
        raise InputError("jet: coefficients must be floats or CasADi scalars")
    items = list(c.reshape(-1))
    if any(isinstance(e, ca.MX) for e in items):
        return ca.vertcat(*[e if isinstance(e, ca.MX) else ca.MX(float(e)) for e in items])
    return ca.vertcat(*[e if isinstance(e, ca.SX) else ca.SX(float(e)) for e in items])


# --------------------------------------------------------------------------
# numpy protocol dispatch
# --------------------------------------------------------------------------

_UFUNC_DISPATCH = {
    "add": lambda a, b: _add(a, b),
    "subtract": lambda a, b: _sub(a, b),
    "multiply": lambda a, b: _mul(a, b),
    "divide": lambda a, b: _div(a, b),
    "true_divide": lambda a, b: _div(a, b),
    "negative": lambda a: -a,
    "positive": lambda a: a,
    "power": power,
    "square": square,
    "sin": sin,
    "cos": cos,
    "tan": tan,
    "exp": exp,
    "log": log,
    "sqrt": sqrt,
    "arctan2": atan2,
    "arctan": atan,
    "arcsin": asin,
    "arccos": acos,
    "sinh": sinh,
    "cosh": cosh,
    "tanh": tanh,
    "matmul": matmul,
}

_FUNCTION_DISPATCH = {
    "stack": stack,
    "concatenate": concatenate,
    "sum": lambda a, axis=None: sum(a, axis),
    "cross": cross,
    "transpose": lambda a, axes=None: a.transpose(*(axes or ())),
    "reshape": lambda a, shape=None, **kw: a.reshape(
        kw.get("newshape") if shape is None else shape
    ),
    "shape": lambda a: a.shape,
    "ndim": lambda a: a.ndim,
    "size": lambda a: a.size,
    "zeros_like": lambda a, *args, **kw: zeros_like(a),
    "ones_like": lambda a, *args, **kw: ones_like(a),
}


# --------------------------------------------------------------------------
# representative costs (``python -m repro.scalars.taylor`` prints them)
# --------------------------------------------------------------------------


def _rotation(axis: str, q: Any) -> Any:
    """Elementary rotation matrix about x, y or z by angle q [rad] (generic)."""
    s, c = sincos(q)
    one, zero = ones_like(q), zeros_like(q)
    rows = {
        "x": [[one, zero, zero], [zero, c, -s], [zero, s, c]],
        "y": [[c, zero, s], [zero, one, zero], [-s, zero, c]],
        "z": [[c, -s, zero], [s, c, zero], [zero, zero, one]],
    }[axis]
    return stack([stack(r, axis=-1) for r in rows], axis=-2)


def _planar_chain(theta: Any, lengths: Sequence[float]) -> Any:
    """Joint positions [m] (shape (n_links, 2)) of a planar chain from the
    relative joint angles theta [rad] (generic)."""
    x = y = phi = 0.0
    points = []
    for i, length in enumerate(lengths):
        phi = phi + theta[i]
        s, c = sincos(phi)
        x = x + length * c
        y = y + length * s
        points.append(stack([x, y]))
    return stack(points)


def measure_costs(repeats: int = 200) -> dict[str, float]:
    """Measure the representative costs quoted in the module docstring.

    Returns:
        dict with the median-free mean times [s] of the batched numeric
        rotation composite (batch 50, order 4) and of its parts, and the SX
        node count, instruction count and build time [s] of the planar 5-link
        chain at order 4 (plus the MX build time and per-call evaluation
        times [s] of both).
    """
    import time

    import casadi as ca

    rng = np.random.default_rng(0)
    t = Jet.variable(np.linspace(0.0, 1.0, 50, endpoint=False), 4)
    a = rng.normal(size=(3, 4))

    def composite() -> Jet:
        q = [a[i, 0] + a[i, 1] * t + a[i, 2] * t * t + a[i, 3] * t * t * t for i in range(3)]
        return _rotation("z", q[0]) @ _rotation("y", q[1]) @ _rotation("z", q[2])

    def timed(fn: Any) -> float:
        fn()
        start = time.perf_counter()
        for _ in range(repeats):
            fn()
        return (time.perf_counter() - start) / repeats

    q = [a[i, 0] + a[i, 1] * t for i in range(3)]
    Rs = [_rotation("z", q[0]), _rotation("y", q[1]), _rotation("z", q[2])]
    out: dict[str, float] = {
        "rotation_composite_s": timed(composite),
        "two_matmuls_s": timed(lambda: Rs[0] @ Rs[1] @ Rs[2]),
        "elementwise_product_s": timed(lambda: Rs[0] * Rs[1]),
        "sincos_s": timed(lambda: sincos(q[0])),
    }
    lengths = (0.3, 0.25, 0.2, 0.15, 0.1)
    xv = rng.normal(size=25)
    for kind in ("SX", "MX"):
        start = time.perf_counter()
        th = sx_jet("th", 4, (5,), symbol_type=kind)
        f = ca.Function("chain", [to_casadi(th)], [to_casadi(_planar_chain(th, lengths))])
        out[f"chain_{kind}_build_s"] = time.perf_counter() - start
        out[f"chain_{kind}_nodes"] = float(f.n_nodes())
        out[f"chain_{kind}_instructions"] = float(f.n_instructions())
        out[f"chain_{kind}_eval_s"] = timed(lambda f=f: f(xv))
    return out


if __name__ == "__main__":  # pragma: no cover
    for key, val in measure_costs().items():
        print(f"{key:32s} {val:.6g}")
