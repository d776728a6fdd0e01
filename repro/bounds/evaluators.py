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

from functools import lru_cache

import numpy as np
from numpy.polynomial import chebyshev as npcheb

from repro.bounds import bernstein
from repro.errors import InputError

__all__ = [
    "Evaluator",
    "GridSampling",
    "TaylorBernstein",
    "ChebyshevBernstein",
    "make_edges",
    "check_duration",
]


# --------------------------------------------------------------------------- shared helpers

def check_duration(duration) -> float:
    """Validate a time span [s]: a positive finite float."""
    try:
        d = float(duration)
    except (TypeError, ValueError) as exc:
        raise InputError(f"duration must be a positive time [s], got {duration!r}") from exc
    if not np.isfinite(d) or d <= 0:
        raise InputError(f"duration must be a positive finite time [s], got {duration!r}")
    return d


def _check_intervals(intervals):
    if isinstance(intervals, bool):
        raise InputError(f"intervals must be an int or an array of edges, got {intervals!r}")
    if isinstance(intervals, (int, np.integer)):
        if intervals < 1:
            raise InputError(f"intervals must be >= 1, got {intervals!r}")
        return int(intervals)
    try:
        e = np.asarray(intervals, dtype=float)
    except (TypeError, ValueError) as exc:
        raise InputError(f"intervals must be an int or an array of edges [s], "
                         f"got {intervals!r}") from exc
    if e.ndim != 1 or e.size < 2:
        raise InputError("intervals (edges) must be a 1-D array of at least 2 edges [s]")
    if not np.all(np.isfinite(e)):
        raise InputError("intervals (edges) must be finite")
    if np.any(np.diff(e) <= 0):
        raise InputError("intervals (edges) must be strictly increasing")
    if e[0] != 0.0:
        raise InputError(f"intervals (edges) must start at 0, got {e[0]!r}")
    return e


def make_edges(intervals, duration: float) -> np.ndarray:
    """Interval edges [s] from an int (uniform) or explicit edges.

    Raises:
        InputError: explicit edges not starting at 0, not ending at ``duration``
            (relative tolerance 1e-12), not strictly increasing, or a bad count.
    """
    d = check_duration(duration)
    iv = _check_intervals(intervals)
    if isinstance(iv, int):
        return np.linspace(0.0, d, iv + 1)
    if abs(iv[-1] - d) > 1e-12 * d:
        raise InputError(f"intervals (edges) must end at duration={d!r}, got {iv[-1]!r}")
    e = iv.copy()
    e[-1] = d
    return e


def _check_order(order, name: str = "order") -> int:
    if isinstance(order, bool) or not isinstance(order, (int, np.integer)) or order < 0:
        raise InputError(f"{name} must be a non-negative integer, got {order!r}")
    return int(order)


def _as_values(v, m: int, what: str) -> np.ndarray:
    """f's output on m sample times -> float array (m, dim)."""
    arr = np.asarray(v, dtype=float)
    if arr.ndim == 0:
        arr = np.full((m,), float(arr))
    if arr.ndim > 2 or arr.shape[0] != m:
        raise InputError(f"f must return shape (m, dim) or (m,) with m={m} ({what}); "
                         f"got shape {arr.shape}")
    if arr.ndim == 1:
        arr = arr[:, None]
    if not np.all(np.isfinite(arr)):
        raise InputError(f"f returned non-finite values ({what})")
    return arr


def _jet_class():
    from repro.scalars.taylor import (
        Jet,  # imported lazily: repro.scalars.taylor is a sibling component
    )
    return Jet


def _jet_coefficients(out, m: int, order: int) -> np.ndarray:
    """f's output on a time jet of shape (m,) -> coefficients (m, dim, order + 1)."""
    Jet = _jet_class()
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
        c0 = _as_values(out, m, "constant output on a jet")
        c = np.zeros(c0.shape + (order + 1,))
        c[..., 0] = c0
    if c.dtype != object and not np.all(np.isfinite(c)):
        raise InputError("f returned non-finite Taylor coefficients")
    return c


def _limits(lower, upper, dim: int):
    def one(x, name):
        if x is None:
            return None
        arr = np.asarray(x, dtype=float)
        if arr.ndim > 1 or (arr.ndim == 1 and arr.shape[0] not in (1, dim)):
            raise InputError(f"{name} must be a scalar or a ({dim},) array, got shape {arr.shape}")
        if not np.all(np.isfinite(arr)):
            raise InputError(f"{name} must be finite (use None to leave a side unconstrained)")
        return np.broadcast_to(arr, (dim,))
    lo, hi = one(lower, "lower"), one(upper, "upper")
    if lo is None and hi is None:
        raise InputError("give at least one of lower, upper")
    if lo is not None and hi is not None and np.any(lo > hi):
        raise InputError("lower must not exceed upper")
    return lo, hi


def _stack_constraints(p, lo, hi) -> np.ndarray:
    """[(p - upper).ravel(), (lower - p).ravel()] with p (n, dim, k) or (n, dim)."""
    ex = (slice(None),) + (None,) * (p.ndim - 2) if p.ndim > 2 else (slice(None),)
    parts = []
    if hi is not None:
        parts.append((p - hi[ex]).reshape(-1))
    if lo is not None:
        parts.append((lo[ex] - p).reshape(-1))
    return np.concatenate(parts)


# --------------------------------------------------------------------------- base class

class Evaluator:
    """Common interface (see the module docstring).  Subclasses define
    :meth:`bounds` and :meth:`constraint_values`."""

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

    def params(self) -> dict:
        """Parameters of the evaluator (for tables)."""
        return {}

    def bounds(self, f, duration: float) -> tuple[np.ndarray, np.ndarray]:  # pragma: no cover
        raise NotImplementedError

    def constraint_values(self, f, duration: float, lower=None, upper=None) -> np.ndarray:
        raise NotImplementedError  # pragma: no cover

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

    def __init__(self, n_samples: int):
        if isinstance(n_samples, bool) or not isinstance(n_samples, (int, np.integer)) \
                or n_samples < 2:
            raise InputError(f"n_samples must be an integer >= 2, got {n_samples!r}")
        self.n_samples = int(n_samples)

    @property
    def function_evaluations(self) -> int:
        return self.n_samples

    def params(self) -> dict:
        return {"n_samples": self.n_samples}

    def times(self, duration: float) -> np.ndarray:
        """The sample times [s], shape ``(n_samples,)``."""
        return np.linspace(0.0, check_duration(duration), self.n_samples)

    def samples(self, f, duration: float) -> tuple[np.ndarray, np.ndarray]:
        """(times [s] ``(n_samples,)``, values ``(n_samples, dim)``)."""
        t = self.times(duration)
        self.last_calls = 1
        return t, _as_values(f(t), t.size, "grid samples")

    def bounds(self, f, duration: float) -> tuple[np.ndarray, np.ndarray]:
        _, v = self.samples(f, duration)
        return np.minimum(v[:-1], v[1:]), np.maximum(v[:-1], v[1:])

    def constraint_values(self, f, duration: float, lower=None, upper=None) -> np.ndarray:
        t = self.times(duration)
        self.last_calls = 1
        out = f(t)
        if isinstance(out, np.ndarray) and out.dtype == object:
            v = out if out.ndim == 2 else out[:, None]
        else:
            v = _as_values(out, t.size, "grid samples")
        lo, hi = _limits(lower, upper, v.shape[1])
        return _stack_constraints(v, lo, hi)


# --------------------------------------------------------------------------- Bernstein methods

class _BernsteinEvaluator(Evaluator):
    """Shared part: per-interval Bernstein coefficients -> bounds / constraints."""

    def __init__(self, order: int, intervals, subdivisions: int = 1, elevate: int = 0):
        self.order = _check_order(order)
        self.intervals = _check_intervals(intervals)
        if isinstance(subdivisions, bool) or not isinstance(subdivisions, (int, np.integer)) \
                or subdivisions < 1:
            raise InputError(f"subdivisions must be an integer >= 1, got {subdivisions!r}")
        self.subdivisions = int(subdivisions)
        self.elevate = _check_order(elevate, "elevate")

    def n_intervals(self) -> int:
        """Number of intervals."""
        if isinstance(self.intervals, int):
            return self.intervals
        return self.intervals.size - 1

    def edges(self, duration: float) -> np.ndarray:
        """Interval edges [s], shape ``(n_intervals + 1,)``."""
        return make_edges(self.intervals, duration)

    def bernstein_coefficients(self, f, duration: float) -> np.ndarray:  # pragma: no cover
        """Bernstein coefficients per interval, ``(n_intervals, dim, order + 1)``."""
        raise NotImplementedError

    def _bounds_from_p(self, p: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        if p.dtype == object:
            raise InputError("bounds needs numeric values; symbolic coefficients only "
                             "support constraint_values / bernstein_coefficients")
        p = bernstein.elevate_degree(p, self.elevate)
        if self.subdivisions > 1:
            p = bernstein.subdivide(p, self.subdivisions)
            return p.min(axis=(0, -1)), p.max(axis=(0, -1))
        return p.min(axis=-1), p.max(axis=-1)

    def bounds(self, f, duration: float) -> tuple[np.ndarray, np.ndarray]:
        return self._bounds_from_p(self.bernstein_coefficients(f, duration))

    def constraint_values(self, f, duration: float, lower=None, upper=None) -> np.ndarray:
        return self._constraints_from_p(self.bernstein_coefficients(f, duration), lower, upper)

    def _constraints_from_p(self, p, lower, upper) -> np.ndarray:
        p = bernstein.elevate_degree(p, self.elevate) if self.elevate else p
        if self.subdivisions > 1:
            # (pieces, n, dim, k) -> (n * pieces, dim, k): pieces of interval i are consecutive
            p = np.moveaxis(bernstein.subdivide(p, self.subdivisions), 0, 1)
            p = p.reshape(p.shape[0] * p.shape[1], *p.shape[2:])
        lo, hi = _limits(lower, upper, p.shape[1])
        return _stack_constraints(p, lo, hi)

    def params(self) -> dict:
        iv = self.intervals if isinstance(self.intervals, int) else f"edges[{self.n_intervals()}]"
        d = {"order": self.order, "intervals": iv}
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

    def __init__(self, order: int, intervals, expansion: str = "start",
                 subdivisions: int = 1, elevate: int = 0):
        super().__init__(order, intervals, subdivisions, elevate)
        if expansion not in ("start", "mid"):
            raise InputError(f"expansion must be 'start' or 'mid', got {expansion!r}")
        self.expansion = expansion
        self._cache: tuple | None = None

    @property
    def jet_evaluations(self) -> int:
        return self.n_intervals()

    @property
    def jet_order(self) -> int:  # type: ignore[override]
        return self.order

    def params(self) -> dict:
        return {**super().params(), "expansion": self.expansion}

    def expansion_points(self, duration: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(t0 [s], local lo [s], local hi [s]) per interval."""
        e = self.edges(duration)
        dt = np.diff(e)
        if self.expansion == "start":
            return e[:-1], np.zeros_like(dt), dt
        return 0.5 * (e[:-1] + e[1:]), -0.5 * dt, 0.5 * dt

    def _matrix(self, duration: float):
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

    def taylor_coefficients(self, f, duration: float) -> np.ndarray:
        """Taylor coefficients in local time τ [s], ``(n_intervals, dim, order + 1)``."""
        t0, _ = self._matrix(check_duration(duration))
        Jet = _jet_class()
        t = Jet.variable(t0, self.order)
        self.last_calls = 1
        return _jet_coefficients(f(t), t0.size, self.order)

    def bernstein_coefficients(self, f, duration: float) -> np.ndarray:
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
        return self.n_intervals() * (self.order + 1)

    def nodes(self, duration: float) -> np.ndarray:
        """Sample times [s], shape ``(n_intervals, order + 1)`` (increasing in each row)."""
        e = self.edges(duration)
        u, _ = _chebyshev_unit(self.order)
        mid = 0.5 * (e[:-1] + e[1:])
        half = 0.5 * np.diff(e)
        return mid[:, None] + half[:, None] * u[None, :]

    def from_values(self, values) -> np.ndarray:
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

    def bernstein_coefficients(self, f, duration: float) -> np.ndarray:
        t = self.nodes(duration)
        self.last_calls = 1
        out = f(t.reshape(-1))
        if isinstance(out, np.ndarray) and out.dtype == object:
            return self.from_values(out)
        return self.from_values(_as_values(out, t.size, "Chebyshev nodes"))

    def bounds_from_values(self, values) -> tuple[np.ndarray, np.ndarray]:
        """Bounds ``(n_intervals, dim)`` from values at :meth:`nodes`."""
        return self._bounds_from_p(self.from_values(values))

    def constraint_values_from_values(self, values, lower=None, upper=None) -> np.ndarray:
        """Constraint vector (g <= 0) from values at :meth:`nodes`."""
        return self._constraints_from_p(self.from_values(values), lower, upper)
