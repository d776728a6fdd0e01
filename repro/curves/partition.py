"""A partition of a time range into intervals, with the one span rule.

A partition of a time range into intervals: B-spline breakpoints, constraint intervals,
contact phases, certificate edges.

A :class:`Partition` is a strictly increasing array of edges ``e_0 < e_1 < ... < e_N``
[s] cutting ``[e_0, e_N]`` into N intervals ``[e_i, e_{i+1}]``.  Everything piecewise in
the suite (the knot spans of a spline, the intervals of the continuous constraints, the
contact phases, the β-ramp intervals) is located with ONE rule:

* **a time** t belongs to the interval i with ``e_i <= t < e_{i+1}``: at an interior edge
  the interval on the *right*; at ``t = e_N`` the last interval (scipy's convention for
  splines);
* **a time interval** ``[a, b]`` (what a certificate evaluates over) belongs to the
  interval of its start ``a`` by the rule above, and must end by that interval's end
  (``b <= e_{i+1}``); one that straddles an edge is refused (:class:`InputError`): a
  piecewise quantity has no single Taylor expansion across its breakpoint.

Times within ``8 eps (e_N − e_0)`` outside the range are clipped into it (rounding of
an end time); farther ones raise :class:`InputError`.

:meth:`Partition.merge` builds the partition of several piecewise quantities at once
(knots ∪ switches ∪ constraint edges), snapping edges that agree to within a tolerance
onto one value (the first given wins: pass the knots first so that no interval
straddles a knot by one ulp).
"""

from __future__ import annotations

from collections.abc import Iterable
from typing import Any

import numpy as np

from repro.errors import InputError

__all__ = ["Partition"]

_EPS = np.finfo(float).eps


def _as_edges(edges: Any, name: str) -> np.ndarray:
    try:
        e = np.array(edges, dtype=float)
    except (TypeError, ValueError):
        raise InputError(f"{name}: expected an increasing array of times [s], got "
                         f"{edges!r}") from None
    if e.ndim != 1 or e.size < 2:
        raise InputError(f"{name}: expected a 1-D array of at least 2 times [s], got shape "
                         f"{e.shape}")
    if not np.all(np.isfinite(e)):
        raise InputError(f"{name}: times must be finite")
    if np.any(np.diff(e) <= 0):
        i = int(np.flatnonzero(np.diff(e) <= 0)[0])
        raise InputError(f"{name}: edges must increase strictly (e[{i}] = {e[i]!r} >= "
                         f"e[{i + 1}] = {e[i + 1]!r})")
    e.flags.writeable = False
    return e


class Partition:
    """Strictly increasing edges [s] and the one span rule (module docstring).

    Args:
        edges: ``e_0 < ... < e_N`` (N >= 1) [s].
        name: what the edges are, for error messages (e.g. ``"edges"``, ``"knots"``).

    Raises:
        InputError: not 1-D, fewer than 2 edges, not finite or not strictly increasing.
    """

    def __init__(self, edges: Any, name: str = "edges"):
        if isinstance(edges, Partition):
            edges = edges.edges
        self._e = _as_edges(edges, name)
        self.name = name

    # ------------------------------------------------------------------ construction
    @classmethod
    def uniform(cls, start: float, end: float, n: int, name: str = "edges") -> Partition:
        """``n`` equal intervals of ``[start, end]`` (the end exactly ``end``)."""
        if isinstance(n, bool) or not isinstance(n, int | np.integer) or n < 1:
            raise InputError(f"n: expected an integer >= 1, got {n!r}")
        e = np.linspace(float(start), float(end), int(n) + 1)
        e[-1] = float(end)
        return cls(e, name)

    @classmethod
    def merge(cls, *edge_sets: Any, tol: float | None = None, name: str = "edges"
              ) -> Partition:
        """The common refinement of several edge sets (each a Partition or array).

        Edges closer than ``tol`` [s] (default ``1e-9`` of the total length) to an edge
        already taken are dropped, so the earlier sets win: ``merge(knots, switches,
        constraint_edges)`` keeps every knot exactly.
        """
        arrays = [np.atleast_1d(np.asarray(s.edges if isinstance(s, Partition) else s,
                                           dtype=float)) for s in edge_sets]
        arrays = [a for a in arrays if a.size]
        if not arrays:
            raise InputError(f"{name}: nothing to merge")
        allv = np.concatenate(arrays)
        if not np.all(np.isfinite(allv)):
            raise InputError(f"{name}: times must be finite")
        span = float(allv.max() - allv.min())
        tol = 1e-9 * max(span, 1.0) if tol is None else float(tol)
        kept: list[float] = []
        for a in arrays:
            for x in a:
                if not kept or np.min(np.abs(np.asarray(kept) - x)) > tol:
                    kept.append(float(x))
        return cls(np.sort(np.asarray(kept)), name)

    # ------------------------------------------------------------------ properties
    @property
    def edges(self) -> np.ndarray:
        """The edges (N + 1,) [s], read-only."""
        return self._e

    @property
    def n_intervals(self) -> int:
        """N, the number of intervals."""
        return self._e.size - 1

    @property
    def start(self) -> float:
        """The first edge e_0 [s]."""
        return float(self._e[0])

    @property
    def end(self) -> float:
        """The last edge e_N [s]."""
        return float(self._e[-1])

    @property
    def starts(self) -> np.ndarray:
        """Interval starts (N,) [s]."""
        return self._e[:-1]

    @property
    def ends(self) -> np.ndarray:
        """Interval ends (N,) [s]."""
        return self._e[1:]

    @property
    def lengths(self) -> np.ndarray:
        """Interval lengths (N,) [s]."""
        return np.diff(self._e)

    @property
    def midpoints(self) -> np.ndarray:
        """Interval midpoints (N,) [s]."""
        return 0.5 * (self._e[:-1] + self._e[1:])

    def __len__(self) -> int:
        return self.n_intervals

    def __array__(self, dtype: Any = None, copy: Any = None) -> np.ndarray:
        return np.array(self._e, dtype=dtype)

    def __eq__(self, other: object) -> bool:
        return isinstance(other, Partition) and np.array_equal(self._e, other._e)

    def __hash__(self) -> int:
        return hash(self._e.tobytes())

    def __repr__(self) -> str:
        return (f"Partition({self.n_intervals} intervals of [{self.start!r}, {self.end!r}] s, "
                f"{self.name})")

    # ------------------------------------------------------------------ the span rule
    def clip(self, t: Any, name: str = "t") -> np.ndarray:
        """Times as a 1-D float array inside ``[e_0, e_N]`` (rounding at the ends clipped).

        Raises:
            InputError: not finite, or outside the range by more than ``8 eps`` of it.
        """
        try:
            a = np.atleast_1d(np.asarray(t, dtype=float))
        except (TypeError, ValueError):
            raise InputError(f"{name}: expected times [s], got {type(t).__name__}") from None
        if a.ndim != 1:
            raise InputError(f"{name}: expected a scalar or 1-D array of times, got shape "
                             f"{a.shape}")
        if not np.all(np.isfinite(a)):
            raise InputError(f"{name}: times must be finite")
        tol = 8.0 * _EPS * max(self.end - self.start, abs(self.end), 1e-300)
        if a.size and (a.min() < self.start - tol or a.max() > self.end + tol):
            bad = float(a[(a < self.start - tol) | (a > self.end + tol)][0])
            raise InputError(f"{name}: {bad!r} s is outside [{self.start!r}, {self.end!r}] s")
        return np.clip(a, self.start, self.end)

    def locate(self, t: Any) -> np.ndarray:
        """Interval index of each time (the span rule).

        Interval index (m,) of each time: the right interval at an interior edge, the
        last one at the end.
        """
        a = self.clip(t)
        i = np.searchsorted(self._e, a, side="right") - 1
        return np.clip(i, 0, self.n_intervals - 1)

    def locate_interval(self, a: Any, b: Any) -> np.ndarray:
        """Interval index of each time interval (the interval that contains it).

        Interval index (m,) of each time interval ``[a_k, b_k]``: that of ``a_k``; the
        interval must end by ``e_{i+1}``.

        Raises:
            InputError: some ``[a_k, b_k]`` straddles an edge (or ``b_k < a_k``).
        """
        lo, hi = self.clip(a, "a"), self.clip(b, "b")
        if lo.shape != hi.shape:
            raise InputError("a, b: expected arrays of the same shape")
        if np.any(hi < lo):
            raise InputError("a, b: an interval ends before it starts")
        i = self.locate(lo)
        bad = hi > self._e[i + 1]
        if np.any(bad):
            k = int(np.flatnonzero(bad)[0])
            a_, b_, e_ = float(lo[k]), float(hi[k]), float(self._e[i[k] + 1])
            raise InputError(f"[{a_!r}, {b_!r}] s straddles the {self.name} edge {e_!r} s: a "
                             "piecewise quantity needs intervals inside one piece (refine "
                             "the edges)")
        return i

    # ------------------------------------------------------------------ derived partitions
    def refine(self, k: int) -> Partition:
        """Every interval cut into ``k`` equal ones (the edges kept exactly)."""
        if isinstance(k, bool) or not isinstance(k, int | np.integer) or k < 1:
            raise InputError(f"k: expected an integer >= 1, got {k!r}")
        frac = np.arange(int(k)) / int(k)
        e = (self.starts[:, None] + self.lengths[:, None] * frac[None, :]).ravel()
        return Partition(np.append(e, self.end), self.name)

    def within(self, a: float, b: float) -> Partition:
        """The sub-partition of ``[a, b]``; a and b must be edges (up to 1e-9 of the range).

        Raises:
            InputError: a or b is not an edge, or b <= a.
        """
        tol = 1e-9 * max(self.end - self.start, 1.0)
        ia = int(np.argmin(np.abs(self._e - a)))
        ib = int(np.argmin(np.abs(self._e - b)))
        if abs(self._e[ia] - a) > tol or abs(self._e[ib] - b) > tol or ib <= ia:
            raise InputError(f"[{a!r}, {b!r}] s: not a union of intervals of the {self.name}")
        return Partition(self._e[ia:ib + 1], self.name)

    def refines(self, other: Partition | Iterable[float], tol: float | None = None) -> bool:
        """Whether every edge of ``other`` is an edge of this partition.

        True if every edge of ``other`` is an edge of this partition (within ``tol``,
        default 1e-9 of the range).
        """
        o = np.asarray(other.edges if isinstance(other, Partition) else list(other),
                       dtype=float)
        tol = 1e-9 * max(self.end - self.start, 1.0) if tol is None else float(tol)
        if o.size == 0:
            return True
        d = np.min(np.abs(self._e[None, :] - o[:, None]), axis=1)
        return bool(np.all(d <= tol))
