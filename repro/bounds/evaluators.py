"""Continuous-constraint evaluators: one interface, several methods.

Every evaluator bounds a function ``f`` of time t [s] over ``[0, duration]``:

* ``bounds(f, duration) -> (lo, hi)``, each of shape ``(n_intervals, dim)``
  (``dim = 1`` for a scalar function): lower and upper bound of ``f`` on each
  interval, in the units of ``f``;
* ``constraint_values(f, duration, lower, upper) -> g``: the 1-D vector an
  optimiser receives with the convention ``g <= 0``.  For the Bernstein
  methods it is every Bernstein coefficient minus its limit (smooth in the
  parameters of ``f``, no ``max()``), upper side first then lower side:
  ``[(p - upper).ravel(), (lower - p).ravel()]`` with ``p`` of shape
  ``(n_intervals, dim, order + 1)``; for the grid it is the sample values
  minus the limits, same layout with ``p`` replaced by the samples
  ``(n_samples, dim)``.  ``lower`` or ``upper`` may be ``None`` (that side is
  left out); otherwise a finite scalar or a ``(dim,)`` array;
* cost attributes: ``function_evaluations`` (point evaluations of ``f`` per
  call), ``jet_evaluations`` (Taylor-jet evaluations per call, each of
  ``jet_order``), and ``last_calls`` (how many times ``f`` was called by the
  last ``bounds``/``constraint_values``: always 1, all times are batched).

Calling convention of ``f`` (time batch first): the evaluator calls ``f``
once, either with a float array of sample times of shape ``(m,)`` [s], or with
a :class:`repro.scalars.taylor.Jet` of shape ``(m,)`` (one time jet per interval,
``Jet.variable(t0, order)``).  ``f`` must return an array (or a ``Jet``) of
shape ``(m, dim)``, or ``(m,)`` for a scalar function.  ``f`` is written with
``repro.scalars.taylor``'s functions (``sin``, ``cos``, ``exp``, ...) so that the same
code serves floats and jets.  A jet-valued ``f`` may return a plain array (a
quantity constant in time); it is lifted to a constant polynomial.

Intervals: an ``int`` k gives k uniform intervals of ``[0, duration]``; an
increasing array of edges [s] must start at 0 and end at ``duration`` (the
motion code passes edges that refine B-spline knot spans and contain every
contact switch: a jet of a B-spline is exact only inside one knot span).
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from functools import lru_cache
from typing import Any

import numpy as np
from numpy.polynomial import chebyshev as npcheb

from repro.bounds import bernstein
from repro.bounds.arguments import (
    check_count,
    check_duration,
    check_expansion,
    check_intervals,
    check_order,
    limits,
    make_edges,
)
from repro.bounds.functions import TimeFunction, float_values, jet_coefficients
from repro.errors import InputError
from repro.scalars.jet import Jet

__all__ = [
    "ChebyshevBernstein",
    "Evaluator",
    "GridSampling",
    "TaylorBernstein",
]


# --------------------------------------------------------------------------- shared helpers

def _stack_constraints(p: np.ndarray, lo: np.ndarray | None,
                       hi: np.ndarray | None) -> np.ndarray:
    """[(p - upper).ravel(), (lower - p).ravel()] with p (n, dim, k) or (n, dim)."""
    ex = (slice(None),) + (None,) * (p.ndim - 2) if p.ndim > 2 else (slice(None),)
    parts = []
    if hi is not None:
        parts.append((p - hi[ex]).reshape(-1))
    if lo is not None:
        parts.append((lo[ex] - p).reshape(-1))
    return np.concatenate(parts)


# --------------------------------------------------------------------------- base class

class Evaluator(ABC):
    """Common interface of the continuous-constraint evaluators (see the module docstring).

    Subclasses define :meth:`bounds` and :meth:`constraint_values`.
    """

    name: str = "evaluator"
    last_calls: int = 0

    @property
    def function_evaluations(self) -> int:
        """Point evaluations of f per call."""
        return 0

    @property
    def jet_evaluations(self) -> int:
        """Evaluations of f on a time jet per call (jets of order ``jet_order``)."""
        return 0

    jet_order: int = 0

    def params(self) -> dict[str, Any]:
        """Parameters of the evaluator (for tables)."""
        return {}

    @abstractmethod
    def bounds(self, f: TimeFunction, duration: float) -> tuple[np.ndarray, np.ndarray]:
        """``(lo, hi)`` of f on each interval of ``[0, duration]``, each ``(n_intervals, dim)``."""

    @abstractmethod
    def constraint_values(self, f: TimeFunction, duration: float, lower: Any = None,
                          upper: Any = None) -> np.ndarray:
        """The 1-D constraint vector ``g <= 0`` of ``lower <= f <= upper`` (module docstring)."""

    def __repr__(self) -> str:
        args = ", ".join(f"{k}={v!r}" for k, v in self.params().items())
        return f"{type(self).__name__}({args})"


# --------------------------------------------------------------------------- grid

class GridSampling(Evaluator):
    """Baseline: values of f at ``n_samples`` uniform times, endpoints included.

    ``bounds`` returns one row per interval *between consecutive samples*
    (shape ``(n_samples - 1, dim)``): lo/hi are the min/max of the two samples
    bounding it.  This is what a grid-constrained optimiser knows; it is not a
    bound of f (an extremum between samples is missed), and every reported
    value is an actual value of f.  :meth:`samples` gives the raw samples.

    Args:
        n_samples: number of sample times (>= 2).
    """

    name = "grid"

    def __init__(self, n_samples: int) -> None:
        self.n_samples = check_count(n_samples, "n_samples", 2)

    @property
    def function_evaluations(self) -> int:
        """Point evaluations of f per call: ``n_samples``."""
        return self.n_samples

    def params(self) -> dict[str, Any]:
        """``{"n_samples": ...}``."""
        return {"n_samples": self.n_samples}

    def times(self, duration: float) -> np.ndarray:
        """The sample times [s], shape ``(n_samples,)``."""
        return np.linspace(0.0, check_duration(duration), self.n_samples)

    def samples(self, f: TimeFunction, duration: float) -> tuple[np.ndarray, np.ndarray]:
        """(times [s] ``(n_samples,)``, values ``(n_samples, dim)``)."""
        t = self.times(duration)
        self.last_calls = 1
        return t, float_values(f(t), t.size, "grid samples")

    def bounds(self, f: TimeFunction, duration: float) -> tuple[np.ndarray, np.ndarray]:
        """Min and max of consecutive samples, each ``(n_samples - 1, dim)`` (not a bound of f)."""
        _, v = self.samples(f, duration)
        return np.minimum(v[:-1], v[1:]), np.maximum(v[:-1], v[1:])

    def constraint_values(self, f: TimeFunction, duration: float, lower: Any = None,
                          upper: Any = None) -> np.ndarray:
        """Sample values minus the limits, ``[(v - upper).ravel(), (lower - v).ravel()]``.

        Symbolic (object array) samples go through unchanged.
        """
        t = self.times(duration)
        self.last_calls = 1
        out = f(t)
        if isinstance(out, np.ndarray) and out.dtype == object:
            v = out if out.ndim == 2 else out[:, None]
        else:
            v = float_values(out, t.size, "grid samples")
        lo, hi = limits(lower, upper, v.shape[1])
        return _stack_constraints(v, lo, hi)


# --------------------------------------------------------------------------- Bernstein methods

class _BernsteinEvaluator(Evaluator):
    """Shared part: per-interval Bernstein coefficients -> bounds / constraints."""

    def __init__(self, order: int, intervals: Any, subdivisions: int = 1,
                 elevate: int = 0) -> None:
        self.order = check_order(order)
        self.intervals = check_intervals(intervals)
        self.subdivisions = check_count(subdivisions, "subdivisions")
        self.elevate = check_order(elevate, "elevate")

    def n_intervals(self) -> int:
        """Number of intervals."""
        if isinstance(self.intervals, int):
            return self.intervals
        return self.intervals.size - 1

    def edges(self, duration: float) -> np.ndarray:
        """Interval edges [s], shape ``(n_intervals + 1,)``."""
        return make_edges(self.intervals, duration)

    @abstractmethod
    def bernstein_coefficients(self, f: TimeFunction, duration: float) -> np.ndarray:
        """Bernstein coefficients per interval, ``(n_intervals, dim, order + 1)``."""

    def _bounds_from_p(self, p: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        if p.dtype == object:
            raise InputError("bounds needs numeric values; symbolic coefficients only "
                             "support constraint_values / bernstein_coefficients")
        p = bernstein.elevate_degree(p, self.elevate)
        if self.subdivisions > 1:
            p = bernstein.subdivide(p, self.subdivisions)
            return p.min(axis=(0, -1)), p.max(axis=(0, -1))
        return p.min(axis=-1), p.max(axis=-1)

    def bounds(self, f: TimeFunction, duration: float) -> tuple[np.ndarray, np.ndarray]:
        """Min and max of the Bernstein coefficients per interval, each ``(n_intervals, dim)``."""
        return self._bounds_from_p(self.bernstein_coefficients(f, duration))

    def constraint_values(self, f: TimeFunction, duration: float, lower: Any = None,
                          upper: Any = None) -> np.ndarray:
        """Every Bernstein coefficient minus its limit (module docstring; smooth in f)."""
        return self._constraints_from_p(self.bernstein_coefficients(f, duration), lower, upper)

    def _constraints_from_p(self, p: np.ndarray, lower: Any, upper: Any) -> np.ndarray:
        p = bernstein.elevate_degree(p, self.elevate) if self.elevate else p
        if self.subdivisions > 1:
            # (pieces, n, dim, k) -> (n * pieces, dim, k): pieces of interval i are consecutive
            p = np.moveaxis(bernstein.subdivide(p, self.subdivisions), 0, 1)
            p = p.reshape(p.shape[0] * p.shape[1], *p.shape[2:])
        lo, hi = limits(lower, upper, p.shape[1])
        return _stack_constraints(p, lo, hi)

    def params(self) -> dict[str, Any]:
        """Order, intervals (a count or ``edges[n]``), and subdivisions / elevation if used."""
        iv = self.intervals if isinstance(self.intervals, int) else f"edges[{self.n_intervals()}]"
        d: dict[str, Any] = {"order": self.order, "intervals": iv}
        if self.subdivisions > 1:
            d["subdivisions"] = self.subdivisions
        if self.elevate:
            d["elevate"] = self.elevate
        return d


class TaylorBernstein(_BernsteinEvaluator):
    """The paper's method (Eqs. 2-5): Taylor polynomial per interval, Bernstein enclosure.

    On each interval f is replaced by its order-n Taylor polynomial (computed
    by evaluating f on a time jet: at the interval start, local time τ in
    [0, dt], or at its midpoint, τ in [-dt/2, dt/2]), and the min/max of that
    polynomial's Bernstein coefficients are returned.

    **This bounds the Taylor polynomial, not the function.**  The Taylor
    remainder is ignored, so the bounds are *not a guarantee*: f may exceed
    ``hi`` (or go below ``lo``) by up to the truncation error, which grows like
    dt^(n+1) and is large for long intervals and low orders.  For a polynomial
    f of degree <= n the bound is exact (it contains the range).  The rigorous
    variant is :class:`repro.bounds.TaylorModel`.

    Args:
        order: Taylor order n (>= 0).
        intervals: number of uniform intervals, or increasing edges [s] from 0
            to the duration.
        expansion: ``"start"`` or ``"mid"`` (expansion point of each interval).
        subdivisions: beyond the paper, bound each interval's polynomial on
            that many equal pieces (de Casteljau) — tighter, still the polynomial.
        elevate: beyond the paper, degree elevation before bounding.
    """

    name = "taylor"

    def __init__(self, order: int, intervals: Any, expansion: str = "start",
                 subdivisions: int = 1, elevate: int = 0) -> None:
        super().__init__(order, intervals, subdivisions, elevate)
        self.expansion = check_expansion(expansion)
        self._cache: tuple[tuple[float, int], np.ndarray, np.ndarray] | None = None

    @property
    def jet_evaluations(self) -> int:
        """Jet evaluations of f per call: one time jet per interval."""
        return self.n_intervals()

    @property
    def jet_order(self) -> int:  # type: ignore[override]
        """Order of the time jets: ``order``."""
        return self.order

    def params(self) -> dict[str, Any]:
        """As the Bernstein evaluators, plus ``expansion``."""
        return {**super().params(), "expansion": self.expansion}

    def expansion_points(self, duration: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(t0 [s], local lo [s], local hi [s]) per interval."""
        e = self.edges(duration)
        dt = np.diff(e)
        if self.expansion == "start":
            return e[:-1], np.zeros_like(dt), dt
        return 0.5 * (e[:-1] + e[1:]), -0.5 * dt, 0.5 * dt

    def _matrix(self, duration: float) -> tuple[np.ndarray, np.ndarray]:
        key = (float(duration), self.order)
        if self._cache is None or self._cache[0] != key:
            t0, lo, hi = self.expansion_points(duration)
            w = hi - lo
            if np.allclose(w, w[0], rtol=1e-13, atol=0.0):
                m = bernstein.conversion_matrix(self.order, interval=(lo[0], hi[0]))
            else:
                m = bernstein.conversion_matrix(self.order, interval=(lo, hi))[:, None]
            self._cache = (key, t0, m)
        return self._cache[1], self._cache[2]

    def taylor_coefficients(self, f: TimeFunction, duration: float) -> np.ndarray:
        """Taylor coefficients in local time τ [s], ``(n_intervals, dim, order + 1)``."""
        t0, _ = self._matrix(check_duration(duration))
        t = Jet.variable(t0, self.order)
        self.last_calls = 1
        return jet_coefficients(f(t), t0.size, self.order)

    def bernstein_coefficients(self, f: TimeFunction, duration: float) -> np.ndarray:
        """Bernstein coefficients of the Taylor polynomials, ``(n_intervals, dim, order + 1)``."""
        a = self.taylor_coefficients(f, duration)
        _, m = self._matrix(float(duration))
        if m.ndim == 2:
            return a @ m
        return (a[..., None, :] @ m)[..., 0, :]


@lru_cache(maxsize=64)
def _chebyshev_unit(order: int) -> tuple[np.ndarray, np.ndarray]:
    """(nodes u in [-1, 1] increasing, matrix V: Bernstein p = values @ V)."""
    n = order
    k = np.arange(n + 1)
    u = np.sort(np.cos((2 * k + 1) * np.pi / (2 * (n + 1))))   # Chebyshev points, first kind
    # Chebyshev coefficients from values by discrete orthogonality: c = values @ C
    tv = npcheb.chebvander(u, n)                               # (nodes, degree)
    c_of_v = tv * (2.0 / (n + 1))
    c_of_v[:, 0] *= 0.5
    # Chebyshev -> power basis in u (numpy), then power -> Bernstein on [-1, 1] (closed form)
    cheb_to_pow = np.zeros((n + 1, n + 1))
    for j in range(n + 1):
        row = npcheb.cheb2poly(np.eye(n + 1)[j])
        cheb_to_pow[j, : row.size] = row
    pow_to_b = bernstein.conversion_matrix(n, interval=(-1.0, 1.0))
    v = c_of_v @ cheb_to_pow @ pow_to_b
    u.setflags(write=False)
    v.setflags(write=False)
    return u, v


class ChebyshevBernstein(_BernsteinEvaluator):
    """Beyond the paper: interpolation at Chebyshev nodes per interval, Bernstein enclosure.

    On each interval, f is sampled at the ``order + 1`` Chebyshev points (first
    kind) mapped to the interval, the interpolating polynomial of degree
    ``order`` is formed (Chebyshev coefficients by discrete orthogonality,
    converted to the power basis of the mapped variable u in [-1, 1] with
    ``numpy.polynomial.chebyshev.cheb2poly``, then to Bernstein in closed form)
    and bounded by the min/max of its Bernstein coefficients.  The value ->
    Bernstein map is one constant matrix (independent of the interval length),
    so symbolic values go through it unchanged.

    Only function values are needed (no jets): :meth:`nodes` gives the times,
    :meth:`from_values` the Bernstein coefficients from values computed
    elsewhere (e.g. Pinocchio).  Like the Taylor method this bounds the
    *interpolant*: the interpolation error (much smaller than a Taylor
    expansion's at the same order, ~ (dt/2)^(n+1) / (2^n (n+1)!) |f^(n+1)|) is
    not included; not a guarantee.

    Args:
        order: polynomial degree n (n + 1 nodes per interval).
        intervals: number of uniform intervals or increasing edges [s].
        subdivisions, elevate: as for :class:`TaylorBernstein`.
    """

    name = "chebyshev"

    @property
    def function_evaluations(self) -> int:
        """Point evaluations of f per call: ``order + 1`` nodes per interval."""
        return self.n_intervals() * (self.order + 1)

    def nodes(self, duration: float) -> np.ndarray:
        """Sample times [s], shape ``(n_intervals, order + 1)`` (increasing in each row)."""
        e = self.edges(duration)
        u, _ = _chebyshev_unit(self.order)
        mid = 0.5 * (e[:-1] + e[1:])
        half = 0.5 * np.diff(e)
        return mid[:, None] + half[:, None] * u[None, :]

    def from_values(self, values: Any) -> np.ndarray:
        """Bernstein coefficients ``(n_intervals, dim, order + 1)`` from values at :meth:`nodes`.

        Args:
            values: f at ``nodes(duration)``: shape ``(n_intervals, order + 1, dim)``,
                ``(n_intervals, order + 1)``, or flattened row-major
                ``(n_intervals * (order + 1), dim)`` / ``(n_intervals * (order + 1),)``.
                Object arrays (symbols) are accepted.
        """
        n_int, k = self.n_intervals(), self.order + 1
        v = values if isinstance(values, np.ndarray) and values.dtype == object \
            else np.asarray(values, dtype=float)
        structured = v.ndim >= 2 and v.shape[:2] == (n_int, k)
        if v.ndim >= 1 and v.shape[0] == n_int * k and not structured:
            v = v.reshape((n_int, k) + v.shape[1:])
        if v.ndim not in (2, 3) or v.shape[:2] != (n_int, k):
            raise InputError(f"values must have shape ({n_int}, {k}[, dim]) or "
                             f"({n_int * k}[, dim]); got {v.shape}")
        if v.dtype != object and not np.all(np.isfinite(v)):
            raise InputError("values must be finite")
        if v.ndim == 2:
            v = v[:, :, None]
        _, m = _chebyshev_unit(self.order)
        return np.swapaxes(v, 1, 2) @ m

    def bernstein_coefficients(self, f: TimeFunction, duration: float) -> np.ndarray:
        """Bernstein coefficients of the interpolants, ``(n_intervals, dim, order + 1)``."""
        t = self.nodes(duration)
        self.last_calls = 1
        out = f(t.reshape(-1))
        if isinstance(out, np.ndarray) and out.dtype == object:
            return self.from_values(out)
        return self.from_values(float_values(out, t.size, "Chebyshev nodes"))

    def bounds_from_values(self, values: Any) -> tuple[np.ndarray, np.ndarray]:
        """Bounds ``(n_intervals, dim)`` from values at :meth:`nodes`."""
        return self._bounds_from_p(self.from_values(values))

    def constraint_values_from_values(self, values: Any, lower: Any = None,
                                      upper: Any = None) -> np.ndarray:
        """Constraint vector (g <= 0) from values at :meth:`nodes`."""
        return self._constraints_from_p(self.from_values(values), lower, upper)
