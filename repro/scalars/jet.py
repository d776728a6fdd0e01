"""The ``Jet`` type: a truncated Taylor series of an array-valued quantity.

A :class:`Jet` is the truncated Taylor series of an array-valued quantity
about a time ``t0``::

    f(t0 + τ) = Σ_{k=0..n} c_k τ^k        (τ: local time [s], n: the order)

stored as ``jet.coefficients`` of shape ``(n + 1, *jet.shape)`` (axis 0 is the
degree; ``c_k`` has the units of ``f`` divided by ``s^k``).  The coefficients
are any backend of :mod:`repro.scalars.coefficients` (numpy floats, CasADi
SX/MX scalars, mpmath numbers, :class:`repro.scalars.intervals.Interval`).

This module holds the type itself: construction (:meth:`Jet.variable`,
:meth:`Jet.constant`, :func:`sx_jet` from CasADi symbols and its inverse
:func:`to_casadi`), the array protocol (shape, indexing, transposes,
reshapes, sums over value axes), evaluation and time derivatives, and the
numpy protocol hooks.  The arithmetic lives in the modules above it:

* :mod:`repro.scalars.arrays`: lifting constants and lists, stacking,
  concatenation, sums, zeros/ones;
* :mod:`repro.scalars.arithmetic`: ``+ - * /`` and integer powers;
* :mod:`repro.scalars.elementary`: sin, cos, exp, log, sqrt, atan2, real
  powers, ...;
* :mod:`repro.scalars.linalg`: matmul, matvec, cross, dot, norm.

They register their implementations in :data:`JET_UFUNCS` (numpy ufunc name
-> function; the Python operators of :class:`Jet` and ``np.sin(jet)`` go
through it) and :data:`JET_FUNCTIONS` (numpy function name -> function;
``np.stack([jet, ...])`` and the like), numpy's own recipe for array types
(NEP 18).  Importing any module of :mod:`repro.scalars` imports the package,
whose ``__init__`` imports every part, so the tables are always complete.
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Callable, Iterator
from typing import Any

import casadi
import numpy as np

from repro.errors import InputError
from repro.scalars.coefficients import (
    align_pair,
    align_values,
    as_value,
    degree_weights,
    is_float_backend,
    object_array,
    shape_of,
    zero_rows,
)
from repro.scalars.polynomials import poly_integral, poly_mul

__all__ = [
    "JET_FUNCTIONS",
    "JET_UFUNCS",
    "Jet",
    "check_order",
    "implements",
    "is_jet",
    "norm_axis",
    "order_of",
    "sx_jet",
    "to_casadi",
    "wrap",
]

#: numpy ufunc name -> implementation on jets (``ufunc.__name__``; the Python operators
#: ``+ - * / ** @`` of :class:`Jet` use ``add``, ``subtract``, ``multiply``, ``divide``,
#: ``power`` and ``matmul``).  Filled by :func:`implements`.
JET_UFUNCS: dict[str, Callable[..., Any]] = {}

#: numpy function name -> implementation on jets (``np.stack``, ``np.sum``, ...).
#: Filled by :func:`implements`.
JET_FUNCTIONS: dict[str, Callable[..., Any]] = {}


def implements(
    table: dict[str, Callable[..., Any]], *names: str
) -> Callable[[Callable[..., Any]], Callable[..., Any]]:
    """Decorator registering a function in :data:`JET_UFUNCS` or :data:`JET_FUNCTIONS`.

    Args:
        table: :data:`JET_UFUNCS` or :data:`JET_FUNCTIONS`.
        *names: the numpy names the function implements for jets.
    """

    def register(fn: Callable[..., Any]) -> Callable[..., Any]:
        for name in names:
            table[name] = fn
        return fn

    return register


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
        order = check_order(order)
        v = as_value(t0)
        if is_float_backend(v) and not np.all(np.isfinite(v)):
            raise InputError("t0: must be finite")
        zeros = zero_rows(v, order + 1)
        rows = [np.expand_dims(v, 0)]
        if order >= 1:
            rows.append(zeros[0:1] + 1.0)
        if order >= 2:
            rows.append(zeros[2:])
        return wrap(np.concatenate(rows, axis=0))

    @classmethod
    def constant(cls, value: Any, order: int) -> Jet:
        """Jet of a constant: coefficients ``[value, 0, ..., 0]``.

        Args:
            value: the constant (any unit); scalar, array, or symbolic value.
            order: truncation order n >= 0.
        """
        order = check_order(order)
        v = as_value(value)
        if is_float_backend(v) and not np.all(np.isfinite(v)):
            raise InputError("value: must be finite")
        rows = [np.expand_dims(v, 0)]
        if order >= 1:
            rows.append(zero_rows(v, order))
        return wrap(np.concatenate(rows, axis=0))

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
        """The dtype of the coefficient array (float, object, ...)."""
        return getattr(self._c, "dtype", None)

    def __len__(self) -> int:
        if self.ndim == 0:
            raise TypeError("len() of a scalar (0-d) Jet")
        return int(self._c.shape[1])

    def __iter__(self) -> Iterator[Jet]:
        for i in range(len(self)):
            yield self[i]

    def __getitem__(self, idx: Any) -> Jet:
        if not isinstance(idx, tuple):
            idx = (idx,)
        if isinstance(idx, tuple) and any(isinstance(i, Jet) for i in idx):
            raise InputError("a Jet cannot be used as an index")
        return wrap(self._c[(slice(None), *idx)])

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
        if sorted(norm_axis(a, nd, "axes") for a in axes) != list(range(nd)):
            raise InputError(f"axes: {axes} is not a permutation of the {nd} value axes")
        perm = (0, *(norm_axis(a, nd, "axes") + 1 for a in axes))
        return wrap(np.transpose(self._c, perm))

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
        i, j = norm_axis(axis1, nd, "axis1"), norm_axis(axis2, nd, "axis2")
        perm[i], perm[j] = perm[j], perm[i]
        return self.transpose(*perm)

    def reshape(self, *shape: Any) -> Jet:
        """Reshape the value (the degree axis is kept; ``-1`` allowed)."""
        if len(shape) == 1 and isinstance(shape[0], (tuple, list)):
            shape = tuple(shape[0])
        try:
            return wrap(np.reshape(self._c, (self._c.shape[0], *shape)))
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
            axes = tuple(norm_axis(a, nd, "axis") + 1 for a in axis)
        else:
            axes = (norm_axis(axis, nd, "axis") + 1,)
        if not axes:
            return self
        return wrap(np.sum(self._c, axis=axes))

    def truncate(self, order: int) -> Jet:
        """The same series truncated to a lower ``order``."""
        order = check_order(order)
        if order > self.order:
            raise InputError(f"order: cannot truncate order {self.order} to {order}")
        return wrap(self._c[: order + 1])

    # -- evaluation and derivatives ----------------------------------------

    def evaluate(self, tau: Any) -> Any:
        """Value of the polynomial at local time(s) ``tau`` [s] (Horner).

        ``tau`` broadcasts with the value shape, e.g. ``tau`` of shape
        ``shape`` (one local time per entry) or a scalar.
        """
        t = as_value(tau)
        nd = max(self.ndim, len(shape_of(t)))
        c = align_values(self._c, nd)
        n = self.order
        v = c[n : n + 1]
        for k in range(n - 1, -1, -1):
            v = v * t + c[k : k + 1]
        return v[0]

    def __call__(self, tau: Any) -> Any:
        """Same as :meth:`evaluate`."""
        return self.evaluate(tau)

    def derivatives(self) -> Any:
        """Time derivatives ``f^(k)(t0) = k! c_k`` for k = 0..n.

        Shape of ``coefficients``; units of ``f`` per ``s^k``.
        """
        fact = degree_weights([math.factorial(k) for k in range(self.order + 1)], self.ndim)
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
        return wrap(self._c[1:] * degree_weights(range(1, n + 1), self.ndim))

    def integrate(self, constant: Any = 0.0) -> Jet:
        """Jet (order n + 1) of the antiderivative F with F(t0) = ``constant``."""
        n = self.order
        c0 = as_value(constant)
        nd = max(self.ndim, len(shape_of(c0)))
        body = align_values(self._c, nd) / degree_weights([k + 1 for k in range(n + 1)], nd)
        first = align_values(self._c, nd)[0:1] * 0.0 + c0
        return wrap(np.concatenate([first, body], axis=0))

    def full_product(self, other: Any) -> Any:
        """Exact (untruncated) product coefficients, shape ``(n + m + 1, ...)``.

        ``other`` is a jet of any order m, or a constant (m = n, lifted).
        """
        if isinstance(other, (list, tuple)) and order_of(other) is not None:
            other = JET_FUNCTIONS["stack"](other)
        elif not isinstance(other, Jet):
            other = Jet.constant(other, self.order)
        a, b = align_pair(self._c, other._c)
        return poly_mul(a, b)

    def integral(self, lo: Any, hi: Any) -> Any:
        """Exact ``∫_lo^hi Σ c_k τ^k dτ`` of the polynomial (local time [s])."""
        return poly_integral(self._c, lo, hi)

    # -- arithmetic -----------------------------------------------------------

    def __neg__(self) -> Jet:
        return wrap(-self._c)

    def __pos__(self) -> Jet:
        return self

    def __add__(self, other: Any) -> Jet:
        return JET_UFUNCS["add"](self, other)

    def __radd__(self, other: Any) -> Jet:
        return JET_UFUNCS["add"](other, self)

    def __sub__(self, other: Any) -> Jet:
        return JET_UFUNCS["subtract"](self, other)

    def __rsub__(self, other: Any) -> Jet:
        return JET_UFUNCS["subtract"](other, self)

    def __mul__(self, other: Any) -> Jet:
        return JET_UFUNCS["multiply"](self, other)

    def __rmul__(self, other: Any) -> Jet:
        return JET_UFUNCS["multiply"](other, self)

    def __truediv__(self, other: Any) -> Jet:
        return JET_UFUNCS["divide"](self, other)

    def __rtruediv__(self, other: Any) -> Jet:
        return JET_UFUNCS["divide"](other, self)

    def __pow__(self, p: Any) -> Jet:
        return JET_UFUNCS["power"](self, p)

    def __rpow__(self, base: Any) -> Jet:
        return JET_UFUNCS["power"](base, self)

    def __matmul__(self, other: Any) -> Jet:
        return JET_UFUNCS["matmul"](self, other)

    def __rmatmul__(self, other: Any) -> Jet:
        return JET_UFUNCS["matmul"](other, self)

    def __bool__(self) -> bool:
        raise TypeError("the truth value of a Jet is undefined (compare its coefficients)")

    def __array__(self, *args: Any, **kwargs: Any) -> np.ndarray:
        raise TypeError(
            "a Jet is not convertible to a numpy array: use jet.coefficients, "
            "jet.evaluate(tau) or repro.scalars.taylor.stack/concatenate"
        )

    def __array_ufunc__(self, ufunc: np.ufunc, method: str, *inputs: Any, **kwargs: Any) -> Any:
        if method != "__call__" or kwargs:
            return NotImplemented
        fn = JET_UFUNCS.get(ufunc.__name__)
        if fn is None:
            return NotImplemented
        return fn(*inputs)

    def __array_function__(self, func: Any, types: Any, args: Any, kwargs: Any) -> Any:
        fn = JET_FUNCTIONS.get(getattr(func, "__name__", ""))
        if fn is None:
            return NotImplemented
        return fn(*args, **kwargs)

    def __repr__(self) -> str:
        return f"Jet(order={self.order}, shape={self.shape}, coefficients={self._c!r})"


def wrap(c: Any) -> Jet:
    """A :class:`Jet` around trusted coefficients ``c`` (no validation, no copy).

    For the arithmetic modules, whose results are coefficient arrays of a
    valid shape by construction.
    """
    obj = Jet.__new__(Jet)
    obj._c = c
    return obj


def check_order(order: Any) -> int:
    """``order`` as an int.

    Raises:
        InputError: not an integer >= 0.
    """
    if isinstance(order, bool) or not isinstance(order, numbers.Integral) or order < 0:
        raise InputError(f"order: must be an integer >= 0, got {order!r}")
    return int(order)


def norm_axis(axis: Any, ndim: int, name: str) -> int:
    """A value axis of a jet with ``ndim`` value dimensions, made non-negative.

    Raises:
        InputError: not an integer in ``[-ndim, ndim)``, or a 0-d jet.
    """
    if not isinstance(axis, (int, np.integer)) or not -ndim <= axis < max(ndim, 1):
        raise InputError(f"{name}: axis {axis!r} out of range for {ndim} value dimensions")
    if ndim == 0:
        raise InputError(f"{name}: a 0-d jet has no axis {axis!r}")
    return int(axis) % ndim


def is_jet(x: Any) -> bool:
    """True if ``x`` is a :class:`Jet`."""
    return isinstance(x, Jet)


def order_of(x: Any) -> int | None:
    """Order of a jet, or the common order of the jets in a (nested) list or tuple.

    Returns:
        The order, or ``None`` if there is no jet.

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


# --------------------------------------------------------------------------
# CasADi coefficients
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
    order = check_order(order)
    shape = (int(shape),) if isinstance(shape, (int, np.integer)) else tuple(int(s) for s in shape)
    size = int(math.prod(shape))
    total = (order + 1) * size
    if isinstance(name_or_sx, str):
        if symbol_type not in ("SX", "MX"):
            raise InputError(f"symbol_type: must be 'SX' or 'MX', got {symbol_type!r}")
        sym = getattr(casadi, symbol_type).sym(name_or_sx, total)
    elif isinstance(name_or_sx, (casadi.SX, casadi.MX, casadi.DM)):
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
    if isinstance(sym, casadi.DM):
        full = np.asarray(sym.full(), dtype=float)
        if (rows, cols) == (order + 1, size) and cols > 1:
            flat = full.reshape(-1)
        else:
            flat = full.reshape(-1, order="F")
        return Jet(flat.reshape((order + 1, *shape)))
    if (rows, cols) == (order + 1, size) and cols > 1 and rows > 1:
        items = [sym[k, i] for k in range(rows) for i in range(cols)]
    else:
        v = casadi.vec(sym)  # column-major vec: identical to the entries of a vector
        items = casadi.vertsplit(v, 1) if total > 1 else [v]
    return wrap(object_array(items, (order + 1, *shape)))


def to_casadi(jet: Jet) -> Any:
    """All coefficients of a jet as one CasADi column vector, degree-major.

    Entry ``k * jet.size + i`` is coefficient ``k`` of value entry ``i``
    (value entries in C order), i.e. ``jet.coefficients.reshape(-1)``.  Returns
    ``casadi.SX`` (``casadi.MX`` if the coefficients are MX).  This is the
    inverse of :func:`sx_jet` on vectors.
    """
    if not isinstance(jet, Jet):
        raise InputError(f"jet: expected a Jet, got {type(jet).__name__}")
    c = jet.coefficients
    if isinstance(c, np.ndarray) and c.dtype.kind == "f":
        return casadi.SX(casadi.DM(np.asarray(c).reshape(-1, 1)))
    if not (isinstance(c, np.ndarray) and c.dtype == object):
        raise InputError("jet: coefficients must be floats or CasADi scalars")
    items = list(c.reshape(-1))
    kind = casadi.MX if any(isinstance(e, casadi.MX) for e in items) else casadi.SX
    entries: list[Any] = [e if isinstance(e, kind) else kind(float(e)) for e in items]
    return casadi.vertcat(*entries)


# numpy functions that are methods of the type (the arithmetic modules add the others)
JET_FUNCTIONS.update({
    "transpose": lambda a, axes=None: a.transpose(*(axes or ())),
    "reshape": lambda a, shape=None, **kw: a.reshape(
        kw.get("newshape") if shape is None else shape
    ),
    "shape": lambda a: a.shape,
    "ndim": lambda a: a.ndim,
    "size": lambda a: a.size,
})
