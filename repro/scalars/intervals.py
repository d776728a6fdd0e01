"""Interval arithmetic on numpy arrays, with outward rounding.

An :class:`Interval` is an array of closed real intervals ``[lo, hi]``: two
float64 numpy arrays of the same shape (a scalar interval has shape ``()``).
Every operation returns an interval that contains every value the exact real
operation takes when its operands range over their intervals
(*containment*); the units are those of the operands (an interval of torques
is in [N·m], of times in [s], ...).

Rounding
--------
numpy has no directed rounding modes, so results are widened after the fact:

* ``+ - * /``, ``sqrt`` and ``square`` are correctly rounded in IEEE 754
  (round to nearest: the computed endpoint is within half an ulp of the exact
  one), so each computed endpoint is moved **one ulp outward** with
  ``np.nextafter`` (towards -inf for ``lo``, +inf for ``hi``).
* ``exp``, ``log``, ``sin``, ``cos``, ``arctan``, ``arctan2`` and ``power``
  are not correctly rounded in numpy (it calls the platform libm or its own
  SIMD kernels: glibc documents errors of at most 1-2 ulp for these double
  functions on x86_64, numpy's SIMD kernels target <= 4 ulp), so their
  endpoints are moved **``TRANSCENDENTAL_ULPS`` = 4 ulps** of the result
  outward, then one more ``nextafter``.  ``tests/scalars/test_intervals.py`` checks
  the results against ``mpmath.iv`` at 80-bit precision on about 2,400
  random boxes (containment, and at most 1e-12·(1 + |x|) wider).
* Sums over an axis (``np.sum``, ``matmul``) are computed with numpy's
  (pairwise) float summation and widened by the a-priori bound of any
  floating-point summation order: ``|fl(Σx) - Σx| <= γ_{n-1} Σ|x|`` with
  ``γ_k = k u / (1 - k u)``, ``u = 2^-53`` (Higham, *Accuracy and Stability
  of Numerical Algorithms*, 2nd ed., §4.2); we use the slightly larger
  ``2 n u · fl(Σ max(|lo|, |hi|))``, rounded up, for both endpoints.
* Float operands of ``+`` and ``-`` (Python floats, numpy arrays) and
  ``Interval(x)`` are taken as the exact binary numbers they hold.  Float
  *factors and divisors* that are neither integers nor powers of two are
  taken as ``[x - ulp, x + ulp]``: such a float is usually the correctly
  rounded (error <= ½ ulp) value of a real constant (``0.1`` in user code, a
  reciprocal ``1.0 / v`` in generic code), and reading it so keeps the
  enclosure valid for the real constant.  Integer weights (all that
  ``repro.scalars.taylor``'s recurrences use) are exact.  Pass ``Interval(x)`` to use
  a factor exactly.

Domains
-------
Division by an interval that contains 0, ``log`` of an interval that reaches
0 or below, ``sqrt`` of one that reaches below 0, a negative base with a
non-integer exponent and ``arctan2`` of a box containing the origin raise
:class:`repro.errors.DomainError` (we do not return the entire real line:
infinite endpoints then turn into NaN in further arithmetic, and generic code
such as ``repro.scalars.taylor`` raises the same error on the numeric backend).
Callers that can refine (``repro.bounds.taylor_model.certify``) catch it
and bisect.

Generic code
------------
:class:`Interval` implements ``__array_ufunc__`` (``add``, ``subtract``,
``multiply``, ``true_divide``, ``negative``, ``positive``, ``reciprocal``,
``sin``, ``cos``, ``exp``, ``log``, ``sqrt``, ``arctan``, ``arctan2``,
``square``, ``absolute``, ``power``, ``matmul``, ``minimum``, ``maximum``;
``np.add.reduce``) and ``__array_function__`` (``np.stack``,
``np.concatenate``, ``np.sum``, ``np.moveaxis``, ``np.broadcast_to``,
``np.reshape``, ``np.expand_dims``, ``np.transpose``, ... see
:data:`ARRAY_FUNCTIONS`), so ``ndarray (op) Interval`` dispatches here and
``repro.scalars.taylor.Jet`` runs with interval coefficients.  Comparisons (``<``,
``==``) are deliberately not defined (use :meth:`Interval.contains`,
:meth:`Interval.subset`, ``certainly_*`` helpers): a silent boolean of an
interval is a bug.
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Callable, Iterator, Sequence
from typing import Any

import numpy as np

from repro.errors import DomainError, InputError

__all__ = [
    "Interval",
    "TRANSCENDENTAL_ULPS",
    "ARRAY_FUNCTIONS",
    "as_interval",
    "isinterval",
    "hull",
    "intersection",
    "width",
    "mid",
    "contains",
    "subset",
    "minimum",
    "maximum",
    "sqrt",
    "exp",
    "log",
    "sin",
    "cos",
    "arctan",
    "atan2",
    "square",
    "absolute",
    "power",
    "matmul",
    "interval_sum",
    "stack",
    "concatenate",
]

TRANSCENDENTAL_ULPS = 4
"""Outward widening, in ulps of the result, of numpy's transcendental functions."""

_U = 2.0**-53  # unit roundoff of float64
_PI_HI = np.nextafter(np.pi, 4.0)  # np.pi < true π < _PI_HI: [np.pi, _PI_HI] ∋ π
_TWO_PI = 2.0 * np.pi
_INF = np.inf


# --------------------------------------------------------------------- rounding
def _down(x: np.ndarray) -> np.ndarray:
    return np.nextafter(x, -_INF)


def _up(x: np.ndarray) -> np.ndarray:
    return np.nextafter(x, _INF)


def _down_k(x: np.ndarray, k: int = TRANSCENDENTAL_ULPS) -> np.ndarray:
    with np.errstate(over="ignore", invalid="ignore"):
        return _down(x - k * np.abs(np.spacing(x)))


def _up_k(x: np.ndarray, k: int = TRANSCENDENTAL_ULPS) -> np.ndarray:
    with np.errstate(over="ignore", invalid="ignore"):
        return _up(x + k * np.abs(np.spacing(x)))


def _f64(x: Any, name: str) -> np.ndarray:
    try:
        a = np.asarray(x, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise InputError(f"{name} must be real numbers, got {type(x).__name__}") from exc
    return a


class Interval:
    """An array of closed intervals ``[lo, hi]`` with outward-rounded arithmetic.

    Args:
        lo: lower endpoints (array-like of reals, any unit).
        hi: upper endpoints, same shape as ``lo`` after broadcasting; ``None``
            makes point intervals ``[lo, lo]``.

    Raises:
        InputError: if an endpoint is NaN or ``lo > hi`` somewhere.
    """

    __slots__ = ("lo", "hi")
    lo: np.ndarray
    hi: np.ndarray
    __array_priority__ = 1000.0  # win over ndarray in binary operators
    __hash__ = None  # type: ignore[assignment]

    def __init__(self, lo: Any, hi: Any = None):
        if isinstance(lo, Interval):
            if hi is not None:
                raise InputError("Interval(lo, hi): lo is an Interval, hi must be None")
            self.lo, self.hi = lo.lo, lo.hi
            return
        lo_a = _f64(lo, "lo")
        hi_a = lo_a if hi is None else _f64(hi, "hi")
        if lo_a.shape != hi_a.shape:
            try:
                lo_a, hi_a = np.broadcast_arrays(lo_a, hi_a)
            except ValueError as exc:
                raise InputError(
                    f"Interval: lo shape {lo_a.shape} and hi shape {hi_a.shape} differ"
                ) from exc
        if np.isnan(lo_a).any() or np.isnan(hi_a).any():
            raise InputError("Interval: an endpoint is NaN")
        if (lo_a > hi_a).any():
            bad = np.argwhere(np.atleast_1d(lo_a > hi_a))[0]
            raise InputError(f"Interval: lo > hi at index {tuple(bad)}")
        # +0.0 for -0.0 so that arctan2's branch cut sees y = 0 as +0.
        self.lo = np.array(lo_a, dtype=np.float64) + 0.0
        self.hi = np.array(hi_a, dtype=np.float64) + 0.0

    @classmethod
    def _raw(cls, lo: np.ndarray, hi: np.ndarray) -> Interval:
        """Construct without validation (internal: endpoints known to be ordered)."""
        obj = object.__new__(cls)
        f8 = np.float64
        obj.lo = lo if type(lo) is np.ndarray and lo.dtype == f8 else np.asarray(lo, dtype=f8)
        obj.hi = hi if type(hi) is np.ndarray and hi.dtype == f8 else np.asarray(hi, dtype=f8)
        return obj

    # ---------------------------------------------------------------- builders
    @classmethod
    def point(cls, x: Any) -> Interval:
        """Degenerate intervals ``[x, x]`` (exact: ``x`` is a binary float)."""
        return cls(x)

    @classmethod
    def entire(cls, shape: tuple[int, ...] = ()) -> Interval:
        """The whole real line ``[-inf, inf]`` of the given shape."""
        return cls._raw(np.full(shape, -_INF), np.full(shape, _INF))

    @classmethod
    def from_mid_rad(cls, mid: Any, rad: Any) -> Interval:
        """``[mid - rad, mid + rad]``, rounded outward; ``rad`` must be >= 0."""
        m = _f64(mid, "mid")
        r = _f64(rad, "rad")
        if (r < 0).any() or np.isnan(r).any():
            raise InputError("from_mid_rad: rad must be >= 0")
        return cls(_down(m - r), _up(m + r))

    # ------------------------------------------------------------- array shape
    @property
    def shape(self) -> tuple[int, ...]:
        """Shape of the array of intervals (that of ``lo`` and ``hi``)."""
        return self.lo.shape

    @property
    def ndim(self) -> int:
        """Number of dimensions."""
        return self.lo.ndim

    @property
    def size(self) -> int:
        """Number of intervals."""
        return self.lo.size

    @property
    def dtype(self) -> np.dtype:
        """The dtype of the endpoints (always float64)."""
        return self.lo.dtype

    def __len__(self) -> int:
        if self.ndim == 0:
            raise TypeError("len() of a scalar Interval")
        return self.shape[0]

    def __iter__(self) -> Iterator[Interval]:
        if self.ndim == 0:
            raise TypeError("iteration over a scalar Interval")
        for i in range(self.shape[0]):
            yield self[i]

    def __getitem__(self, key: Any) -> Interval:
        return Interval._raw(self.lo[key], self.hi[key])

    def __setitem__(self, key: Any, value: Any) -> None:
        v = as_interval(value)
        self.lo[key] = v.lo
        self.hi[key] = v.hi

    def reshape(self, *shape: Any) -> Interval:
        """The same intervals in another shape (like ``ndarray.reshape``)."""
        if len(shape) == 1 and isinstance(shape[0], tuple | list):
            shape = tuple(shape[0])
        return Interval._raw(self.lo.reshape(shape), self.hi.reshape(shape))

    def transpose(self, *axes: Any) -> Interval:
        """Permuted axes (like ``ndarray.transpose``)."""
        if len(axes) == 1 and (axes[0] is None or isinstance(axes[0], tuple | list)):
            axes = () if axes[0] is None else tuple(axes[0])
        return Interval._raw(self.lo.transpose(*axes), self.hi.transpose(*axes))

    @property
    def T(self) -> Interval:  # noqa: N802 (numpy name)
        """Axes reversed (like ``ndarray.T``)."""
        return self.transpose()

    def ravel(self) -> Interval:
        """Flattened (C order)."""
        return Interval._raw(self.lo.ravel(), self.hi.ravel())

    def flatten(self) -> Interval:
        """A flattened copy (C order)."""
        return Interval._raw(self.lo.flatten(), self.hi.flatten())

    def squeeze(self, axis: Any = None) -> Interval:
        """Length-one axes removed (like ``ndarray.squeeze``)."""
        return Interval._raw(self.lo.squeeze(axis), self.hi.squeeze(axis))

    def swapaxes(self, a: int, b: int) -> Interval:
        """Axes ``a`` and ``b`` interchanged."""
        return Interval._raw(self.lo.swapaxes(a, b), self.hi.swapaxes(a, b))

    def copy(self) -> Interval:
        """A copy (new endpoint arrays)."""
        return Interval._raw(self.lo.copy(), self.hi.copy())

    def astype(self, dtype: Any, copy: bool = True) -> Interval:
        """Itself (or a copy) for ``float64``, the only supported dtype.

        Raises:
            InputError: another dtype.
        """
        if np.dtype(dtype) != np.float64:
            raise InputError("Interval.astype: only float64 is supported")
        return self.copy() if copy else self

    def sum(self, axis: Any = None, keepdims: bool = False) -> Interval:
        """Rigorous sum over ``axis`` (see the module docstring)."""
        return interval_sum(self, axis=axis, keepdims=keepdims)

    # -------------------------------------------------------------- queries
    def width(self) -> np.ndarray:
        """``hi - lo`` rounded up (float array)."""
        with np.errstate(invalid="ignore"):
            return _up(self.hi - self.lo)

    def mid(self) -> np.ndarray:
        """Midpoints (float array; finite for finite intervals, no overflow)."""
        m = 0.5 * self.lo + 0.5 * self.hi
        return np.where(np.isfinite(m), m, np.where(np.isfinite(self.lo), self.lo, self.hi))

    def rad(self) -> np.ndarray:
        """An upper bound of the radius: ``max(mid - lo, hi - mid)``."""
        m = self.mid()
        return np.maximum(_up(m - self.lo), _up(self.hi - m))

    def mag(self) -> np.ndarray:
        """Magnitude ``max |x|`` over the interval."""
        return np.maximum(np.abs(self.lo), np.abs(self.hi))

    def mig(self) -> np.ndarray:
        """Mignitude ``min |x|`` over the interval (0 if it contains 0)."""
        return np.where(
            (self.lo <= 0) & (self.hi >= 0), 0.0, np.minimum(np.abs(self.lo), np.abs(self.hi))
        )

    def contains(self, x: Any) -> np.ndarray:
        """Elementwise ``lo <= x <= hi`` (``x`` a float array or an Interval: subset test)."""
        if isinstance(x, Interval):
            return x.subset(self)
        xa = _f64(x, "x")
        return (self.lo <= xa) & (xa <= self.hi)

    def subset(self, other: Any) -> np.ndarray:
        """Elementwise: is this interval contained in ``other``?"""
        o = as_interval(other)
        return (o.lo <= self.lo) & (self.hi <= o.hi)

    def contains_zero(self) -> np.ndarray:
        """Elementwise: does the interval contain 0?"""
        return (self.lo <= 0) & (self.hi >= 0)

    def is_point(self) -> np.ndarray:
        """Elementwise: is the interval a single number (``lo == hi``)?"""
        return self.lo == self.hi

    def certainly_le(self, bound: Any) -> np.ndarray:
        """Elementwise: every value of the interval is ``<= bound``."""
        return self.hi <= _f64(bound, "bound")

    def certainly_ge(self, bound: Any) -> np.ndarray:
        """Elementwise: every value of the interval is ``>= bound``."""
        return self.lo >= _f64(bound, "bound")

    def __repr__(self) -> str:
        if self.ndim == 0:
            return f"Interval([{float(self.lo)!r}, {float(self.hi)!r}])"
        return f"Interval(shape={self.shape},\n lo={self.lo!r},\n hi={self.hi!r})"

    # ----------------------------------------------------------- no comparison
    def __eq__(self, other: object) -> Any:
        raise TypeError(
            "Interval has no == (an interval comparison is not a boolean); use "
            ".contains(), .subset(), .is_point() or np.array_equal on .lo/.hi"
        )

    def __ne__(self, other: object) -> Any:
        raise TypeError("Interval has no !=; compare .lo and .hi explicitly")

    def __bool__(self) -> bool:
        raise TypeError("the truth value of an Interval is undefined")

    # ------------------------------------------------------------- arithmetic
    def __neg__(self) -> Interval:
        return Interval._raw(-self.hi, -self.lo)

    def __pos__(self) -> Interval:
        return self

    def __abs__(self) -> Interval:
        return absolute(self)

    def __add__(self, o: Any) -> Interval:
        if not _operand_ok(o):
            return NotImplemented
        return _add(self, o)

    def __radd__(self, o: Any) -> Interval:
        if not _operand_ok(o):
            return NotImplemented
        return _add(o, self)

    def __sub__(self, o: Any) -> Interval:
        if not _operand_ok(o):
            return NotImplemented
        return _sub(self, o)

    def __rsub__(self, o: Any) -> Interval:
        if not _operand_ok(o):
            return NotImplemented
        return _sub(o, self)

    def __mul__(self, o: Any) -> Interval:
        if not _operand_ok(o):
            return NotImplemented
        return _mul(self, o)

    def __rmul__(self, o: Any) -> Interval:
        if not _operand_ok(o):
            return NotImplemented
        return _mul(o, self)

    def __truediv__(self, o: Any) -> Interval:
        if not _operand_ok(o):
            return NotImplemented
        return _div(self, o)

    def __rtruediv__(self, o: Any) -> Interval:
        if not _operand_ok(o):
            return NotImplemented
        return _div(o, self)

    def __pow__(self, o: Any) -> Interval:
        if not _operand_ok(o):
            return NotImplemented
        return power(self, o)

    def __rpow__(self, o: Any) -> Interval:
        if not _operand_ok(o):
            return NotImplemented
        return power(o, self)

    def __matmul__(self, o: Any) -> Interval:
        if not _operand_ok(o):
            return NotImplemented
        return matmul(self, o)

    def __rmatmul__(self, o: Any) -> Interval:
        if not _operand_ok(o):
            return NotImplemented
        return matmul(o, self)

    # ----------------------------------------------------------- numpy protocol
    def __array__(self, dtype: Any = None, copy: Any = None) -> np.ndarray:
        raise TypeError(
            "an Interval cannot be converted to a float array (that would drop one "
            "endpoint); use .lo, .hi or .mid()"
        )

    def __array_ufunc__(self, ufunc: np.ufunc, method: str, *inputs: Any, **kwargs: Any) -> Any:
        if kwargs.get("out") is not None or kwargs.get("where", True) is not True:
            return NotImplemented
        if not all(_operand_ok(x) for x in inputs):
            return NotImplemented
        if method == "reduce" and ufunc is np.add:
            axis = kwargs.get("axis", 0)
            return interval_sum(inputs[0], axis=axis, keepdims=kwargs.get("keepdims", False))
        if method != "__call__":
            return NotImplemented
        impl = _UFUNCS.get(ufunc)
        if impl is None:
            return NotImplemented
        return impl(*inputs)

    def __array_function__(self, func: Callable, types: Any, args: Any, kwargs: Any) -> Any:
        impl = ARRAY_FUNCTIONS.get(func)
        if impl is None or not all(issubclass(t, Interval | np.ndarray) for t in types):
            return NotImplemented
        return impl(*args, **kwargs)


# ------------------------------------------------------------------ conversion
def _operand_ok(x: Any) -> bool:
    """Operands Interval arithmetic handles itself (others, e.g. a Jet, get NotImplemented)."""
    if isinstance(x, Interval | numbers.Real | np.generic | list | tuple):
        return True
    return isinstance(x, np.ndarray) and x.dtype != object


def isinterval(x: Any) -> bool:
    """True if ``x`` is an :class:`Interval`."""
    return isinstance(x, Interval)


def as_interval(x: Any) -> Interval:
    """``x`` as an :class:`Interval` (floats and float arrays become point intervals)."""
    if isinstance(x, Interval):
        return x
    if isinstance(x, np.ndarray) and x.dtype == object:
        raise InputError("as_interval: object arrays are not supported (mixed backends?)")
    return Interval(x)


# ----------------------------------------------------------- basic arithmetic
def _exact_float(x: Any, name: str) -> np.ndarray:
    v = _f64(x, name)
    if np.isnan(v).any():
        raise InputError(f"{name} is NaN")
    return v


def _add(a: Any, b: Any) -> Interval:
    if not isinstance(a, Interval):
        a, b = b, a
    if not isinstance(b, Interval):
        x = _exact_float(b, "addend")
        return Interval._raw(_down(a.lo + x), _up(a.hi + x))
    return Interval._raw(_down(a.lo + b.lo), _up(a.hi + b.hi))


def _sub(a: Any, b: Any) -> Interval:
    if not isinstance(a, Interval):
        x = _exact_float(a, "minuend")
        return Interval._raw(_down(x - b.hi), _up(x - b.lo))
    if not isinstance(b, Interval):
        x = _exact_float(b, "subtrahend")
        return Interval._raw(_down(a.lo - x), _up(a.hi - x))
    return Interval._raw(_down(a.lo - b.hi), _up(a.hi - b.lo))


def _nan0(x: np.ndarray) -> np.ndarray:
    # 0 * inf: the endpoint product of [0, 0] with [1, inf] is 0 (interval convention).
    return np.where(np.isnan(x), 0.0, x)


def _mul(a: Any, b: Any) -> Interval:
    if not isinstance(a, Interval):
        return _mul_scalar(b, _f64(a, "multiplicand"))
    if not isinstance(b, Interval):
        return _mul_scalar(a, _f64(b, "multiplicand"))
    p1 = a.lo * b.lo
    p2 = a.lo * b.hi
    p3 = a.hi * b.lo
    p4 = a.hi * b.hi
    lo = np.minimum(np.minimum(p1, p2), np.minimum(p3, p4))
    hi = np.maximum(np.maximum(p1, p2), np.maximum(p3, p4))
    if np.isnan(lo).any():  # 0 * inf (np.minimum and np.maximum propagate NaN: lo suffices)
        p1, p2, p3, p4 = _nan0(p1), _nan0(p2), _nan0(p3), _nan0(p4)
        lo = np.minimum(np.minimum(p1, p2), np.minimum(p3, p4))
        hi = np.maximum(np.maximum(p1, p2), np.maximum(p3, p4))
    return Interval._raw(_down(lo), _up(hi))


def _rounded_constant(x: np.ndarray) -> tuple[np.ndarray, np.ndarray] | None:
    """Bounds of the real constant a float factor stands for, or None if it is exact.

    Integers and powers of two are taken as exact.  Any other float factor or
    divisor is taken as the correctly rounded value of a real constant (e.g.
    the ``1.0 / k`` weights of ``repro.scalars.taylor``'s recurrences), i.e. the
    interval ``[x - ulp, x + ulp]``.
    """
    if x.ndim == 0:
        v = float(x)
        if v != v:
            raise InputError("cannot combine an Interval with NaN")
        if v.is_integer() or abs(math.frexp(v)[0]) == 0.5 or not math.isfinite(v):
            return None
        return _down(x), _up(x)
    if np.isnan(x).any():
        raise InputError("cannot combine an Interval with NaN")
    if (np.round(x) == x).all():
        return None
    mant, _ = np.frexp(x)
    exact = (np.abs(mant) == 0.5) | (x == np.round(x)) | ~np.isfinite(x)
    if exact.all():
        return None
    return np.where(exact, x, _down(x)), np.where(exact, x, _up(x))


def _mul_scalar(a: Interval, x: np.ndarray) -> Interval:
    """Interval times a float array (two products instead of four if it is exact)."""
    rc = _rounded_constant(x)
    if rc is not None:
        return _mul(a, Interval._raw(*np.broadcast_arrays(*rc)))
    p1 = a.lo * x
    p2 = a.hi * x
    if not (np.isfinite(x).all() and np.isfinite(a.lo).all() and np.isfinite(a.hi).all()):
        p1, p2 = _nan0(p1), _nan0(p2)
    return Interval._raw(_down(np.minimum(p1, p2)), _up(np.maximum(p1, p2)))


def _check_nonzero(b: Interval, what: str) -> None:
    if ((b.lo <= 0) & (b.hi >= 0)).any():
        raise DomainError(f"{what}: the divisor interval contains 0")


def _div(a: Any, b: Any) -> Interval:
    if not isinstance(b, Interval):
        x = _f64(b, "divisor")
        if (x == 0).any() or np.isnan(x).any():
            raise DomainError("Interval division by zero")
        rc = _rounded_constant(x)
        if rc is not None:
            return _div(a, Interval._raw(*np.broadcast_arrays(*rc)))
        a = as_interval(a)
        q1 = a.lo / x
        q2 = a.hi / x
        return Interval._raw(_down(np.minimum(q1, q2)), _up(np.maximum(q1, q2)))
    a = as_interval(a)
    _check_nonzero(b, "Interval division")
    q1 = a.lo / b.lo
    q2 = a.lo / b.hi
    q3 = a.hi / b.lo
    q4 = a.hi / b.hi
    lo = np.minimum(np.minimum(q1, q2), np.minimum(q3, q4))
    hi = np.maximum(np.maximum(q1, q2), np.maximum(q3, q4))
    return Interval._raw(_down(lo), _up(hi))


def _reciprocal(a: Any) -> Interval:
    return _div(1.0, as_interval(a))


def _negative(a: Any) -> Interval:
    return -as_interval(a)


def _positive(a: Any) -> Interval:
    return as_interval(a)


# ------------------------------------------------------------ elementary functions
def square(x: Any) -> Interval:
    """``x²``, tight: ``[0, max(lo², hi²)]`` when ``x`` contains 0."""
    x = as_interval(x)
    with np.errstate(over="ignore"):
        l2 = x.lo * x.lo
        h2 = x.hi * x.hi
    hi = np.maximum(l2, h2)
    lo = np.where(x.contains_zero(), 0.0, _down(np.minimum(l2, h2)))
    return Interval._raw(np.maximum(lo, 0.0), _up(hi))


def absolute(x: Any) -> Interval:
    """``|x|``, exact (no rounding)."""
    x = as_interval(x)
    return Interval._raw(x.mig(), x.mag())


def sqrt(x: Any) -> Interval:
    """``√x``; raises DomainError if ``x`` reaches below 0."""
    x = as_interval(x)
    if (x.lo < 0).any():
        raise DomainError("sqrt of an interval reaching below 0")
    return Interval._raw(np.maximum(_down(np.sqrt(x.lo)), 0.0), _up(np.sqrt(x.hi)))


def exp(x: Any) -> Interval:
    """``exp(x)`` (monotone, endpoints widened by TRANSCENDENTAL_ULPS)."""
    x = as_interval(x)
    with np.errstate(over="ignore"):
        return Interval._raw(np.maximum(_down_k(np.exp(x.lo)), 0.0), _up_k(np.exp(x.hi)))


def log(x: Any) -> Interval:
    """Natural logarithm; raises DomainError if ``x`` reaches 0 or below."""
    x = as_interval(x)
    if (x.lo <= 0).any():
        raise DomainError("log of an interval reaching 0 or below")
    return Interval._raw(_down_k(np.log(x.lo)), _up_k(np.log(x.hi)))


def arctan(x: Any) -> Interval:
    """``arctan(x)`` [rad] (monotone)."""
    x = as_interval(x)
    return Interval._raw(
        np.maximum(_down_k(np.arctan(x.lo)), -_PI_HI / 2),
        np.minimum(_up_k(np.arctan(x.hi)), _PI_HI / 2),
    )


def _contains_phase(lo: np.ndarray, hi: np.ndarray, phase: float) -> np.ndarray:
    """Does ``[lo, hi]`` possibly contain a point ``phase·π + 2πk`` (k integer)?

    Conservative: answers True when float rounding cannot decide, which only
    costs tightness (the extremum ±1 is then included), never containment.
    """
    with np.errstate(invalid="ignore", over="ignore"):
        u_lo = lo / _TWO_PI - 0.5 * phase
        u_hi = hi / _TWO_PI - 0.5 * phase
        fuzz_lo = 8.0 * _U * (np.abs(u_lo) + 1.0)
        fuzz_hi = 8.0 * _U * (np.abs(u_hi) + 1.0)
        k_min = np.ceil(u_lo - fuzz_lo)
        return k_min <= u_hi + fuzz_hi


def _trig(x: Interval, fn: Callable, max_phase: float, min_phase: float) -> Interval:
    with np.errstate(invalid="ignore"):
        f_lo = fn(x.lo)
        f_hi = fn(x.hi)
    wide = ~(x.hi - x.lo < _TWO_PI) | ~np.isfinite(x.lo) | ~np.isfinite(x.hi)
    has_max = wide | _contains_phase(x.lo, x.hi, max_phase)
    has_min = wide | _contains_phase(x.lo, x.hi, min_phase)
    lo = np.where(has_min, -1.0, np.maximum(_down_k(np.minimum(f_lo, f_hi)), -1.0))
    hi = np.where(has_max, 1.0, np.minimum(_up_k(np.maximum(f_lo, f_hi)), 1.0))
    lo = np.where(np.isnan(lo), -1.0, lo)
    hi = np.where(np.isnan(hi), 1.0, hi)
    return Interval._raw(lo, hi)


def sin(x: Any) -> Interval:
    """``sin(x)`` [x in rad], tight over any width: includes ±1 when ``x`` contains π/2 + kπ."""
    return _trig(as_interval(x), np.sin, 0.5, 1.5)


def cos(x: Any) -> Interval:
    """``cos(x)`` [x in rad], tight over any width: includes ±1 when ``x`` contains kπ."""
    return _trig(as_interval(x), np.cos, 0.0, 1.0)


def atan2(y: Any, x: Any) -> Interval:
    """``arctan2(y, x)`` [rad] over the box ``y × x``, values in ``[-π, π]``.

    The branch cut is the negative x axis (``arctan2(0, x<0) = π``, the
    limit from above; ``y`` endpoints ``-0.0`` are read as ``+0.0``).  A box
    that crosses the cut (``x.lo < 0`` and ``y.lo < 0 <= y.hi``) has the
    range ``[-π, π]`` (the true range is two arcs, whose hull that is).  A box
    containing the origin raises DomainError.  Otherwise the range of the
    angle of a box not containing the origin is spanned by its corners.
    """
    y, x = as_interval(y), as_interval(x)
    y, x = _broadcast(y, x)
    origin = x.contains_zero() & y.contains_zero()
    if origin.any():
        raise DomainError("arctan2 of a box containing the origin")
    cut = (x.lo < 0) & (y.lo < 0) & (y.hi >= 0)
    corners = np.stack([
        np.arctan2(y.lo, x.lo), np.arctan2(y.lo, x.hi),
        np.arctan2(y.hi, x.lo), np.arctan2(y.hi, x.hi),
    ])
    lo = np.maximum(_down_k(corners.min(axis=0)), -_PI_HI)
    hi = np.minimum(_up_k(corners.max(axis=0)), _PI_HI)
    return Interval._raw(np.where(cut, -_PI_HI, lo), np.where(cut, _PI_HI, hi))


def _is_integer_valued(n: np.ndarray) -> np.ndarray:
    return np.isfinite(n) & (np.floor(n) == n)


def _ipow(x: Interval, n: np.ndarray) -> Interval:
    """``x ** n`` for integer-valued float exponents ``n`` (broadcast), tight for even n."""
    x, _ = _broadcast(x, as_interval(n))
    n = np.broadcast_to(n, x.shape)
    absn = np.abs(n)
    even = np.fmod(absn, 2.0) == 0
    zero_in = x.contains_zero()
    with np.errstate(over="ignore", invalid="ignore"):
        p_lo = np.power(x.lo, absn)
        p_hi = np.power(x.hi, absn)
        a_lo = np.power(x.mig(), absn)
        a_hi = np.power(x.mag(), absn)
    # even: range of |x|^n; odd: monotone increasing
    lo = np.where(even, np.where(zero_in & (absn > 0), 0.0, a_lo), p_lo)
    hi = np.where(even, a_hi, p_hi)
    exact = absn <= 1  # x**0 = 1 and x**1 = x are exact
    lo = np.where(exact, lo, _down_k(lo))
    hi = np.where(exact, hi, _up_k(hi))
    lo = np.where(even & (absn > 0), np.maximum(lo, 0.0), lo)
    res = Interval._raw(lo, hi)
    neg = n < 0
    if neg.any():
        if (zero_in & neg).any():
            raise DomainError("negative integer power of an interval containing 0")
        inv = _div(1.0, Interval._raw(np.where(neg, lo, 1.0), np.where(neg, hi, 1.0)))
        res = Interval._raw(np.where(neg, inv.lo, lo), np.where(neg, inv.hi, hi))
    return res


def _rpow(x: Interval, p: np.ndarray) -> Interval:
    """``x ** p`` for non-integer real exponents: needs ``x >= 0`` (``> 0`` if p < 0)."""
    x, _ = _broadcast(x, as_interval(p))
    p = np.broadcast_to(p, x.shape)
    if (x.lo < 0).any():
        raise DomainError("non-integer power of an interval reaching below 0")
    if ((p < 0) & (x.lo <= 0)).any():
        raise DomainError("negative non-integer power of an interval reaching 0")
    with np.errstate(over="ignore", divide="ignore"):
        a = np.power(x.lo, p)
        b = np.power(x.hi, p)
    lo = np.maximum(_down_k(np.minimum(a, b)), 0.0)
    hi = _up_k(np.maximum(a, b))
    return Interval._raw(lo, hi)


def power(x: Any, p: Any) -> Interval:
    """``x ** p`` of intervals.

    Integer exponents (tight even powers), real exponents (x >= 0), or
    interval exponents (``exp(p · log x)``, x > 0).
    """
    if isinstance(p, Interval):
        if p.is_point().all():
            p = p.lo
        else:
            return exp(_mul(p, log(as_interval(x))))
    x = as_interval(x)
    pa = _f64(p, "exponent")
    if np.isnan(pa).any():
        raise InputError("power: exponent is NaN")
    integer = _is_integer_valued(pa)
    if integer.all():
        return _ipow(x, pa)
    if not integer.any():
        return _rpow(x, pa)
    xb, _ = _broadcast(x, as_interval(pa))
    pb = np.broadcast_to(pa, xb.shape)
    ib = np.broadcast_to(integer, xb.shape)
    ri = _ipow(xb, np.where(ib, pb, 2.0))
    safe_x = Interval._raw(np.where(ib, 1.0, xb.lo), np.where(ib, 1.0, xb.hi))
    rr = _rpow(safe_x, np.where(ib, 0.5, pb))
    return Interval._raw(np.where(ib, ri.lo, rr.lo), np.where(ib, ri.hi, rr.hi))


def minimum(a: Any, b: Any) -> Interval:
    """Elementwise ``min(a, b)`` over the boxes (exact)."""
    a, b = as_interval(a), as_interval(b)
    return Interval._raw(np.minimum(a.lo, b.lo), np.minimum(a.hi, b.hi))


def maximum(a: Any, b: Any) -> Interval:
    """Elementwise ``max(a, b)`` over the boxes (exact)."""
    a, b = as_interval(a), as_interval(b)
    return Interval._raw(np.maximum(a.lo, b.lo), np.maximum(a.hi, b.hi))


# ----------------------------------------------------------------- set helpers
def hull(*xs: Any) -> Interval:
    """Smallest interval containing all arguments (elementwise, broadcast)."""
    if not xs:
        raise InputError("hull needs at least one argument")
    ivs = [as_interval(x) for x in xs]
    lo = ivs[0].lo
    hi = ivs[0].hi
    for v in ivs[1:]:
        lo = np.minimum(lo, v.lo)
        hi = np.maximum(hi, v.hi)
    return Interval._raw(lo, hi)


def intersection(a: Any, b: Any) -> Interval:
    """Elementwise intersection; raises DomainError if it is empty somewhere."""
    a, b = as_interval(a), as_interval(b)
    lo = np.maximum(a.lo, b.lo)
    hi = np.minimum(a.hi, b.hi)
    if (lo > hi).any():
        raise DomainError("intersection of disjoint intervals is empty")
    return Interval._raw(lo, hi)


def width(x: Any) -> np.ndarray:
    """``hi - lo`` rounded up."""
    return as_interval(x).width()


def mid(x: Any) -> np.ndarray:
    """Midpoints."""
    return as_interval(x).mid()


def contains(x: Any, value: Any) -> np.ndarray:
    """Elementwise ``value ∈ x``."""
    return as_interval(x).contains(value)


def subset(a: Any, b: Any) -> np.ndarray:
    """Elementwise ``a ⊆ b``."""
    return as_interval(a).subset(b)


# ------------------------------------------------------------- sums and products
def _normalize_axes(axis: Any, ndim: int) -> tuple[int, ...]:
    if axis is None:
        return tuple(range(ndim))
    if isinstance(axis, (int, np.integer)):
        if not -ndim <= axis < ndim:
            raise InputError(f"axis {axis} out of range for ndim {ndim}")
        return (int(axis) % ndim,)
    out = []
    for a in axis:
        if not -ndim <= a < ndim:
            raise InputError(f"axis {a} out of range for ndim {ndim}")
        out.append(a % ndim)
    return tuple(out)


def interval_sum(x: Any, axis: Any = None, keepdims: bool = False, **kwargs: Any) -> Interval:
    """Rigorous sum over ``axis`` (int, tuple or None), any summation order.

    ``fl(Σ lo) - 2 n u fl(Σ max(|lo|, |hi|))`` rounded down (and symmetric
    for ``hi``) contains the exact sum of the ``n`` lower endpoints (module
    docstring).
    """
    if kwargs.get("dtype") not in (None, float, np.float64) or kwargs.get("out") is not None:
        raise InputError("interval_sum: dtype/out are not supported")
    if kwargs.get("initial") is not None or kwargs.get("where", True) is not True:
        raise InputError("interval_sum: initial/where are not supported")
    x = as_interval(x)
    axes = _normalize_axes(axis, x.ndim)
    n = math.prod(x.shape[a] for a in axes)
    lo, hi = x.lo, x.hi
    s_lo = lo.sum(axis=axes, keepdims=keepdims)
    s_hi = hi.sum(axis=axes, keepdims=keepdims)
    if n <= 1:
        return Interval._raw(np.asarray(s_lo), np.asarray(s_hi))
    mag = np.maximum(np.abs(lo), np.abs(hi)).sum(axis=axes, keepdims=keepdims)
    err = _up((2.0 * n * _U) * mag)  # bounds the error of both sums
    return Interval._raw(np.asarray(_down(s_lo - err)), np.asarray(_up(s_hi + err)))


def matmul(a: Any, b: Any) -> Interval:
    """``a @ b`` with numpy's matmul semantics (broadcast stacks, 1-D promotion).

    Every product ``a_ik b_kj`` is enclosed exactly (interval product) and the
    sum over k is rigorous (:func:`interval_sum`): no midpoint-radius shortcut.
    """
    a, b = as_interval(a), as_interval(b)
    if a.ndim == 0 or b.ndim == 0:
        raise InputError("matmul: scalar operands are not allowed (use *)")
    a1, b1 = a.ndim == 1, b.ndim == 1
    if a1:
        a = a[None, :]
    if b1:
        b = b[:, None]
    if a.shape[-1] != b.shape[-2]:
        raise InputError(f"matmul: shapes {a.shape} and {b.shape} do not align")
    prod = _mul(a[..., :, :, None], b[..., None, :, :])
    res = interval_sum(prod, axis=-2)
    if a1:
        res = res[..., 0, :]
    if b1:
        res = res[..., 0]
    return res


def _dot(a: Any, b: Any, out: Any = None) -> Interval:
    if out is not None:
        raise InputError("dot: out is not supported")
    a, b = as_interval(a), as_interval(b)
    if a.ndim == 0 or b.ndim == 0:
        return _mul(a, b)
    if a.ndim <= 2 and b.ndim <= 2:
        return matmul(a, b)
    raise InputError("dot: only ndim <= 2 operands are supported (use matmul)")


def _cross(a: Any, b: Any, axisa: int = -1, axisb: int = -1, axisc: int = -1,
           axis: Any = None) -> Interval:
    if axis is not None:
        axisa = axisb = axisc = axis
    a = _moveaxis(as_interval(a), axisa, -1)
    b = _moveaxis(as_interval(b), axisb, -1)
    if a.shape[-1] != 3 or b.shape[-1] != 3:
        raise InputError("cross: only 3-vectors are supported")
    c0 = _sub(_mul(a[..., 1], b[..., 2]), _mul(a[..., 2], b[..., 1]))
    c1 = _sub(_mul(a[..., 2], b[..., 0]), _mul(a[..., 0], b[..., 2]))
    c2 = _sub(_mul(a[..., 0], b[..., 1]), _mul(a[..., 1], b[..., 0]))
    return _moveaxis(stack([c0, c1, c2], axis=-1), -1, axisc)


def _prod(x: Any, axis: Any = None, keepdims: bool = False, **kwargs: Any) -> Interval:
    x = as_interval(x)
    axes = _normalize_axes(axis, x.ndim)
    x = _moveaxis(x, axes, tuple(range(-len(axes), 0))) if axes else x
    lead = x.shape[: x.ndim - len(axes)]
    x = x.reshape((*lead, -1))
    res = Interval._raw(np.ones(lead), np.ones(lead))
    for k in range(x.shape[-1]):  # loop over the reduced length, vectorised over the rest
        res = _mul(res, x[..., k])
    if keepdims:
        shape = [1 if i in axes else s for i, s in enumerate(x.shape)]
        res = res.reshape(shape)
    return res


# -------------------------------------------------------- structural functions
def _broadcast(*xs: Interval) -> list[Interval]:
    shape = np.broadcast_shapes(*(x.shape for x in xs))
    return [_broadcast_to(x, shape) for x in xs]


def _structural(fn: Callable) -> Callable:
    """Apply a shape-only numpy function to ``lo`` and ``hi`` separately."""

    def impl(x: Any, *args: Any, **kwargs: Any) -> Interval:
        x = as_interval(x)
        return Interval._raw(fn(x.lo, *args, **kwargs), fn(x.hi, *args, **kwargs))

    impl.__name__ = getattr(fn, "__name__", "structural")
    return impl


_moveaxis = _structural(np.moveaxis)
_broadcast_to = _structural(np.broadcast_to)


def stack(arrays: Sequence[Any], axis: int = 0, **kwargs: Any) -> Interval:
    """``np.stack`` of Intervals and float arrays."""
    ivs = [as_interval(a) for a in arrays]
    return Interval._raw(
        np.stack([v.lo for v in ivs], axis=axis, **kwargs),
        np.stack([v.hi for v in ivs], axis=axis, **kwargs),
    )


def concatenate(arrays: Sequence[Any], axis: int | None = 0, **kwargs: Any) -> Interval:
    """``np.concatenate`` of Intervals and float arrays."""
    ivs = [as_interval(a) for a in arrays]
    return Interval._raw(
        np.concatenate([v.lo for v in ivs], axis=axis, **kwargs),
        np.concatenate([v.hi for v in ivs], axis=axis, **kwargs),
    )


def _seq_structural(fn: Callable) -> Callable:
    def impl(arrays: Sequence[Any], *args: Any, **kwargs: Any) -> Interval:
        ivs = [as_interval(a) for a in arrays]
        return Interval._raw(fn([v.lo for v in ivs], *args, **kwargs),
                             fn([v.hi for v in ivs], *args, **kwargs))

    return impl


def _where(cond: Any, a: Any, b: Any) -> Interval:
    c = np.asarray(cond, dtype=bool)
    a, b = as_interval(a), as_interval(b)
    return Interval._raw(np.where(c, a.lo, b.lo), np.where(c, a.hi, b.hi))


def _like(value: float) -> Callable:
    def impl(x: Any, dtype: Any = None, order: Any = "K", subok: bool = True,
             shape: Any = None, **kw: Any) -> Interval:
        shp = np.shape(x.lo) if shape is None else shape
        return Interval._raw(np.full(shp, value), np.full(shp, value))

    return impl


def _full_like(x: Any, fill_value: Any, dtype: Any = None, order: Any = "K",
               subok: bool = True, shape: Any = None, **kw: Any) -> Interval:
    shp = np.shape(x.lo) if shape is None else shape
    v = as_interval(fill_value)
    return Interval._raw(np.broadcast_to(v.lo, shp).copy(), np.broadcast_to(v.hi, shp).copy())


def _broadcast_arrays(*xs: Any, **kwargs: Any) -> list[Interval]:
    return _broadcast(*(as_interval(x) for x in xs))


def _array_equal(a: Any, b: Any, equal_nan: bool = False) -> bool:
    if not (isinstance(a, Interval) and isinstance(b, Interval)):
        return False
    return bool(np.array_equal(a.lo, b.lo) and np.array_equal(a.hi, b.hi))


def _unsupported_equal(*args: Any, **kwargs: Any) -> Any:
    raise TypeError("Interval: np.allclose/isclose are not defined; compare .lo and .hi")


ARRAY_FUNCTIONS: dict[Callable, Callable] = {
    np.stack: stack,
    np.concatenate: concatenate,
    np.hstack: _seq_structural(np.hstack),
    np.vstack: _seq_structural(np.vstack),
    np.sum: interval_sum,
    np.prod: _prod,
    np.matmul: matmul,
    np.dot: _dot,
    np.cross: _cross,
    np.moveaxis: _moveaxis,
    np.broadcast_to: _broadcast_to,
    np.broadcast_arrays: _broadcast_arrays,
    np.reshape: _structural(np.reshape),
    np.expand_dims: _structural(np.expand_dims),
    np.transpose: _structural(np.transpose),
    np.squeeze: _structural(np.squeeze),
    np.swapaxes: _structural(np.swapaxes),
    np.ravel: _structural(np.ravel),
    np.atleast_1d: _structural(np.atleast_1d),
    np.atleast_2d: _structural(np.atleast_2d),
    np.flip: _structural(np.flip),
    np.take: _structural(np.take),
    np.diagonal: _structural(np.diagonal),
    np.repeat: _structural(np.repeat),
    np.tile: _structural(np.tile),
    np.roll: _structural(np.roll),
    np.copy: _structural(np.copy),
    np.where: _where,
    np.zeros_like: _like(0.0),
    np.ones_like: _like(1.0),
    np.full_like: _full_like,
    np.shape: lambda x: x.shape,
    np.ndim: lambda x: x.ndim,
    np.size: lambda x, axis=None: x.size if axis is None else x.shape[axis],
    np.array_equal: _array_equal,
    np.allclose: _unsupported_equal,
    np.isclose: _unsupported_equal,
}
"""numpy functions implemented for Interval arguments (through ``__array_function__``)."""


def _arctan2_ufunc(y: Any, x: Any) -> Interval:
    return atan2(y, x)


_UFUNCS: dict[np.ufunc, Callable] = {
    np.add: _add,
    np.subtract: _sub,
    np.multiply: _mul,
    np.true_divide: _div,
    np.negative: _negative,
    np.positive: _positive,
    np.reciprocal: _reciprocal,
    np.sin: sin,
    np.cos: cos,
    np.exp: exp,
    np.log: log,
    np.sqrt: sqrt,
    np.arctan: arctan,
    np.arctan2: _arctan2_ufunc,
    np.square: square,
    np.absolute: absolute,
    np.power: power,
    np.float_power: power,
    np.matmul: matmul,
    np.minimum: minimum,
    np.maximum: maximum,
}
