"""Taylor models: rigorous enclosures of f on time intervals, certificates, margins.

Beyond the paper (issue 4).  The paper's bound (Eq. 5) encloses the order-n
Taylor *polynomial* of a quantity on an interval, not the quantity: the
remainder is dropped.  A Taylor model adds a guaranteed remainder.  On each
interval ``I = [a, b]`` [s] with expansion point ``t0`` (``a`` or the
midpoint) and local time ``τ = t - t0`` in ``T = [a - t0, b - t0]``:

    f(t0 + τ) = Σ_{k<=n} c_k τ^k  +  c_{n+1}(ξ) τ^{n+1},   ξ ∈ I    (Lagrange)

where ``c_k = f^(k)(t0) / k!`` and ``c_{n+1}(ξ) = f^(n+1)(ξ) / (n+1)!``.  Both
come from ONE batched call of ``f`` on a time jet of order ``n + 1`` whose
coefficients are :class:`repro.scalars.intervals.Interval` arrays (outward rounded):

* on the degenerate interval ``[t0, t0]`` it gives enclosures ``C_k ∋ c_k``
  (the numpy jet of the paper, made rigorous: float rounding included);
* on the whole interval ``[a, b]`` its top coefficient encloses
  ``c_{n+1}(ξ)`` for every ``ξ ∈ I``: ``R = C_{n+1}([I])``.

The polynomial part is enclosed by its Bernstein coefficients (Eq. 5),
computed in interval arithmetic from the interval coefficients ``C_k`` (shift
to ``T`` and the power-to-Bernstein formula ``p_i = Σ_{j<=i} C(i,j)/C(n,j)
d_j``, every weight an interval), so the conversion loses nothing; the
remainder is ``R · T^(n+1)`` (even powers of a symmetric ``T`` are tight).
The sum contains the true range of ``f`` on ``I``: always, provided that

* ``f`` is written with ``repro.scalars.taylor``'s functions (it then runs on interval
  jets unchanged; float constants are fine, see :mod:`repro.scalars.intervals` for
  how they are read);
* ``f`` is ``n + 1`` times continuously differentiable on every interval:
  for piecewise functions (B-spline knots, contact switches) the edges must
  contain every breakpoint (a jet cannot see a jump inside an interval).

Where the interval evaluation is undefined (e.g. a division by an enclosure
that contains 0 raises :class:`repro.errors.DomainError`) the enclosure of
that interval is the whole real line (``bounds`` returns ±inf there and
:attr:`TaylorModelEnclosure.defined` is False); :func:`certify` then bisects.

Expected convergence as the interval length ``h -> 0``: the remainder width
is ``O(h^(n+1))`` and the polynomial part's Bernstein excess over the true
range ``O(h^2)`` (measured in ``tests/bounds/test_taylor_model.py`` and in the
``taylor-vs-grid`` experiment).

Public API: :class:`TaylorModel` (the evaluator interface of
:mod:`repro.bounds.evaluators`, registered as ``"taylor_model"``),
:func:`certify`, :func:`certificate_summary`, and for optimisers
:func:`remainder_margin`, :func:`tightened_limits`,
:func:`margin_constraint_values`, :func:`certified_margin_loop`; and
:func:`spline_of_time`, a B-spline trajectory as a function of a time jet (the
piece a certificate of a motion needs: ``f`` must accept interval time jets).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from functools import lru_cache
from math import comb
from typing import Any

import numpy as np
import pandas as pd

from repro.bounds.evaluators import (
    Evaluator,
    _check_intervals,
    _check_order,
    _limits,
    check_duration,
    make_edges,
)
from repro.errors import DomainError, InputError
from repro.scalars.intervals import Interval, interval_sum, matmul

__all__ = [
    "TaylorModel",
    "TaylorModelEnclosure",
    "enclose",
    "certify",
    "certificate_summary",
    "remainder_margin",
    "tightened_limits",
    "margin_constraint_values",
    "certified_margin_loop",
    "MarginLoopResult",
    "spline_of_time",
    "VERDICTS",
]

VERDICTS = ("proved", "violated", "undecided")
"""Possible verdicts of :func:`certify`."""


# --------------------------------------------------------------------------- core enclosure
def _jet_class():
    from repro.scalars.taylor import Jet  # sibling component, imported lazily

    return Jet


@lru_cache(maxsize=32)
def _unit_bernstein_matrix(order: int) -> Interval:
    """Interval matrix M with Bernstein p = d @ M on [0, 1]: M[j, i] = C(i, j) / C(n, j)."""
    n = order
    num = np.array([[comb(i, j) if j <= i else 0 for i in range(n + 1)] for j in range(n + 1)],
                   dtype=float)
    den = np.array([comb(n, j) for j in range(n + 1)], dtype=float)[:, None]
    return Interval(num) / Interval(den)  # integers < 2^53: exact inputs, outward quotient


@lru_cache(maxsize=32)
def _binomials(order: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    n = order
    k, j = np.meshgrid(np.arange(n + 1), np.arange(n + 1), indexing="ij")
    binom = np.array([[comb(kk, jj) if jj <= kk else 0 for jj in range(n + 1)]
                      for kk in range(n + 1)], dtype=float)
    return binom, np.where(j <= k, k - j, 0).astype(float), j.astype(float)


def _bernstein_intervals(c: Interval, l: np.ndarray, w: np.ndarray) -> Interval:
    """Bernstein coefficients (m, dim, n+1) of Σ_k c_k τ^k on τ ∈ [l, l + w], rigorously.

    ``c``: Interval (m, dim, n+1) (degree last); ``l``, ``w`` float (m,), w > 0.
    Step 1: d_j = Σ_k c_k C(k, j) l^(k-j) w^j (coefficients in u, τ = l + w u);
    step 2: p = d @ M (power -> Bernstein on [0, 1]).
    """
    n = c.shape[-1] - 1
    binom, e_l, e_w = _binomials(n)
    lp = Interval(l)[:, None, None] ** e_l[None]
    wp = Interval(w)[:, None, None] ** e_w[None]
    s = (lp * wp) * binom[None]  # (m, k, j); zero where j > k
    d = matmul(c, s)  # (m, dim, n+1): batch (m,), (dim, k) @ (k, j)
    return matmul(d, _unit_bernstein_matrix(n))


def _as_interval_coefficients(out: Any, m: int, order: int) -> Interval:
    """f's output on an interval time jet of shape (m,) -> Interval (m, dim, order + 1)."""
    Jet = _jet_class()
    if isinstance(out, Jet):
        c = out.coefficients
        if c.shape[0] != order + 1:
            raise InputError(f"f returned a jet of order {c.shape[0] - 1}, expected {order}")
        if isinstance(c, np.ndarray):
            if c.dtype == object:
                raise InputError("TaylorModel needs numeric f (got symbolic jet coefficients)")
            c = Interval(c)  # f ignored the interval time (e.g. a constant jet)
        if not isinstance(c, Interval):
            raise InputError(f"unsupported jet coefficients {type(c).__name__}")
        if len(c.shape) not in (2, 3) or c.shape[1] != m:
            raise InputError(f"f must return a jet of shape (m, dim) or (m,) with m={m}; "
                             f"got shape {tuple(c.shape[1:])}")
        if len(c.shape) == 2:
            c = c[:, :, None]
        return np.moveaxis(c, 0, -1)
    v = out if isinstance(out, Interval) else Interval(np.asarray(out, dtype=float))
    if v.ndim == 0:
        v = np.broadcast_to(v, (m,))
    if v.ndim not in (1, 2) or v.shape[0] != m:
        raise InputError(f"f must return shape (m, dim) or (m,) with m={m}; got {v.shape}")
    if v.ndim == 1:
        v = v[:, None]
    zeros = Interval(np.zeros(v.shape + (order,)))
    return np.concatenate([v[..., None], zeros], axis=-1)


@dataclass
class TaylorModelEnclosure:
    """Result of :func:`enclose` on m intervals (all arrays indexed by interval first).

    Attributes:
        a, b: interval ends [s], shape (m,).
        t0: expansion points [s], shape (m,).
        coefficients: Interval (m, dim, order + 1): enclosures of the Taylor
            coefficients c_k at t0 (units of f per s^k).
        bernstein: Interval (m, dim, order + 1): enclosures of the Bernstein
            coefficients of the Taylor polynomial on the interval.
        polynomial: Interval (m, dim): range enclosure of the Taylor polynomial.
        top: Interval (m, dim): enclosure of c_{n+1}(ξ) over the interval.
        remainder: Interval (m, dim): ``top · T^(n+1)``, the Lagrange remainder.
        total: Interval (m, dim): ``polynomial + remainder`` ⊇ range of f.
        defined: bool (m,): False where the interval evaluation raised DomainError
            (those rows are the whole real line).
    """

    a: np.ndarray
    b: np.ndarray
    t0: np.ndarray
    coefficients: Interval
    bernstein: Interval
    polynomial: Interval
    top: Interval
    remainder: Interval
    total: Interval
    defined: np.ndarray


def _enclose_batch(f: Callable, a: np.ndarray, b: np.ndarray, t0: np.ndarray,
                   order: int, pieces: int = 1) -> TaylorModelEnclosure:
    m = a.size
    Jet = _jet_class()
    t = Jet.variable(Interval(np.concatenate([t0, a]), np.concatenate([t0, b])), order + 1)
    with np.errstate(over="ignore", invalid="ignore"):  # overflow gives infinite bounds
        out = f(t)
    c = _as_interval_coefficients(out, 2 * m, order + 1)
    coef = c[:m, :, : order + 1]
    top = c[m:, :, order + 1]
    lo_tau = (Interval(a) - Interval(t0)).lo  # outward: [lo_tau, hi_tau] ⊇ exact local range
    hi_tau = (Interval(b) - Interval(t0)).hi
    w = np.nextafter(hi_tau - lo_tau, np.inf)
    bern = _bernstein_intervals(coef, lo_tau, w)
    poly = Interval(bern.lo.min(axis=-1), bern.hi.max(axis=-1))
    tau_pow = Interval(lo_tau, hi_tau) ** (order + 1)
    rem = top * tau_pow[:, None]
    total = poly + rem
    if pieces > 1:
        # the same Taylor model bounded on `pieces` sub-ranges of local time (no new
        # evaluation of f): hull over the pieces of (polynomial + R T_piece^(n+1))
        frac = np.arange(pieces + 1) / pieces
        e = lo_tau[:, None] + (hi_tau - lo_tau)[:, None] * frac[None, :]
        e[:, 0], e[:, -1] = lo_tau, hi_tau  # the pieces cover [lo_tau, hi_tau] exactly
        pl, ph = e[:, :-1].ravel(), e[:, 1:].ravel()
        cp = np.broadcast_to(coef[:, None], (m, pieces) + coef.shape[1:])
        cp = cp.reshape((m * pieces,) + coef.shape[1:])
        bp = _bernstein_intervals(cp, pl, np.nextafter(ph - pl, np.inf))
        poly_p = Interval(bp.lo.min(axis=-1), bp.hi.max(axis=-1))
        top_p = np.broadcast_to(top[:, None], (m, pieces) + top.shape[1:])
        rem_p = top_p.reshape((m * pieces,) + top.shape[1:]) * (Interval(pl, ph) ** (order + 1))[
            :, None]
        tot_p = (poly_p + rem_p).reshape((m, pieces) + top.shape[1:])
        poly_p = poly_p.reshape((m, pieces) + top.shape[1:])
        rem_p = rem_p.reshape((m, pieces) + top.shape[1:])
        total = Interval(tot_p.lo.min(axis=1), tot_p.hi.max(axis=1))
        poly = Interval(poly_p.lo.min(axis=1), poly_p.hi.max(axis=1))
        rem = Interval(rem_p.lo.min(axis=1), rem_p.hi.max(axis=1))
    return TaylorModelEnclosure(a, b, t0, coef, bern, poly, top, rem, total,
                                np.ones(m, dtype=bool))


def _entire_rows(e: TaylorModelEnclosure, undefined: np.ndarray) -> TaylorModelEnclosure:
    def blank(x: Interval) -> Interval:
        x = x.copy()
        x[np.flatnonzero(undefined)] = Interval.entire()
        return x

    return TaylorModelEnclosure(
        e.a, e.b, e.t0, blank(e.coefficients), blank(e.bernstein), blank(e.polynomial),
        blank(e.top), blank(e.remainder), blank(e.total), ~undefined,
    )


def enclose(f: Callable, a: Any, b: Any, order: int, expansion: str = "start",
            pieces: int = 1) -> TaylorModelEnclosure:
    """Taylor-model enclosure of ``f`` on the intervals ``[a_i, b_i]`` [s] (one call of f).

    Args:
        f: function of time written with ``repro.scalars.taylor`` functions, returning
            shape ``(m, dim)`` or ``(m,)`` for a time batch of shape ``(m,)``.
        a, b: interval ends [s], float arrays of shape (m,), ``a < b``.
        order: Taylor order n of the polynomial part (the remainder uses n + 1).
        expansion: ``"start"`` (t0 = a) or ``"mid"`` (t0 = (a + b) / 2).
        pieces: bound the Taylor model on that many equal sub-ranges of each
            interval and take the hull (tighter; f is still evaluated once).
            ``polynomial``/``remainder`` are then the hulls over the pieces and
            ``total`` the hull of their sums (tighter than their sum).

    Returns:
        A :class:`TaylorModelEnclosure`.  If the batched evaluation raises
        DomainError, the intervals are evaluated one by one and those that
        still raise are the whole real line (``defined`` False).

    Raises:
        DomainError: f is undefined at the expansion points (float evaluation).
    """
    order = _check_order(order)
    a = np.atleast_1d(np.asarray(a, dtype=float))
    b = np.atleast_1d(np.asarray(b, dtype=float))
    if a.shape != b.shape or a.ndim != 1 or a.size == 0:
        raise InputError("a and b must be 1-D arrays of the same non-zero length")
    if not (np.all(np.isfinite(a)) and np.all(np.isfinite(b)) and np.all(a < b)):
        raise InputError("intervals must be finite with a < b")
    if expansion not in ("start", "mid"):
        raise InputError(f"expansion must be 'start' or 'mid', got {expansion!r}")
    if isinstance(pieces, bool) or not isinstance(pieces, int | np.integer) or pieces < 1:
        raise InputError(f"pieces must be an integer >= 1, got {pieces!r}")
    pieces = int(pieces)
    t0 = a.copy() if expansion == "start" else 0.5 * a + 0.5 * b
    try:
        return _enclose_batch(f, a, b, t0, order, pieces)
    except DomainError:
        pass
    parts: list[TaylorModelEnclosure | None] = []
    for i in range(a.size):  # fallback only: isolate the intervals where f is undefined
        try:
            parts.append(_enclose_batch(f, a[i:i + 1], b[i:i + 1], t0[i:i + 1], order, pieces))
        except DomainError:
            parts.append(None)
    ok = [p for p in parts if p is not None]
    if not ok:
        # undefined in interval arithmetic everywhere; the float values give the shape
        # (and raise DomainError themselves if f is undefined at the expansion points)
        dim = _float_values(f, t0[:1]).shape[1]
        z = Interval(np.zeros((1, dim, order + 1)))
        zr = Interval(np.zeros((1, dim)))
        ok = [TaylorModelEnclosure(a[:1], b[:1], t0[:1], z, z, zr, zr, zr, zr,
                                   np.ones(1, bool))]
    tmpl = ok[0]
    filled = [p if p is not None else tmpl for p in parts]

    def cat(name: str) -> Interval:
        return np.concatenate([getattr(p, name) for p in filled], axis=0)

    e = TaylorModelEnclosure(a, b, t0, cat("coefficients"), cat("bernstein"), cat("polynomial"),
                             cat("top"), cat("remainder"), cat("total"), np.ones(a.size, bool))
    return _entire_rows(e, np.array([p is None for p in parts]))


# --------------------------------------------------------------------------- evaluator
class TaylorModel(Evaluator):
    """Rigorous evaluator: Taylor polynomial + Lagrange remainder (see the module docstring).

    Same interface as :class:`repro.bounds.TaylorBernstein`; ``bounds``
    **contains the true range of f on every interval** (rounding included),
    under the conditions stated in the module docstring.

    Cost: one call of ``f`` on an interval time jet of order ``order + 1`` and
    shape ``(2 * n_intervals,)`` (the point jets at the expansion points and
    the jets over the intervals, batched), plus an interval Bernstein
    conversion.

    Args:
        order: Taylor order n of the polynomial part (>= 0).
        intervals: number of uniform intervals, or increasing edges [s] from 0
            to the duration.
        expansion: ``"start"`` or ``"mid"`` (mid gives a remainder smaller by
            about 2^(n+1)).
        subdivisions: bound the model on that many equal pieces of each
            interval (hull; no extra evaluation of f), as the ``subdivisions``
            of :class:`TaylorBernstein`.
    """

    name = "taylor_model"

    def __init__(self, order: int, intervals: Any, expansion: str = "start",
                 subdivisions: int = 1):
        self.order = _check_order(order)
        self.intervals = _check_intervals(intervals)
        if expansion not in ("start", "mid"):
            raise InputError(f"expansion must be 'start' or 'mid', got {expansion!r}")
        self.expansion = expansion
        if isinstance(subdivisions, bool) or not isinstance(subdivisions, int | np.integer) \
                or subdivisions < 1:
            raise InputError(f"subdivisions must be an integer >= 1, got {subdivisions!r}")
        self.subdivisions = int(subdivisions)

    def n_intervals(self) -> int:
        """Number of intervals."""
        return self.intervals if isinstance(self.intervals, int) else self.intervals.size - 1

    def edges(self, duration: float) -> np.ndarray:
        """Interval edges [s], shape ``(n_intervals + 1,)``."""
        return make_edges(self.intervals, duration)

    @property
    def jet_evaluations(self) -> int:
        return 2 * self.n_intervals()

    @property
    def jet_order(self) -> int:  # type: ignore[override]
        return self.order + 1

    def params(self) -> dict:
        iv = self.intervals if isinstance(self.intervals, int) else f"edges[{self.n_intervals()}]"
        d = {"order": self.order, "intervals": iv, "expansion": self.expansion}
        if self.subdivisions > 1:
            d["subdivisions"] = self.subdivisions
        return d

    def enclose(self, f: Callable, duration: float) -> TaylorModelEnclosure:
        """Full enclosure data on every interval (see :class:`TaylorModelEnclosure`)."""
        e = self.edges(check_duration(duration))
        self.last_calls = 1
        return enclose(f, e[:-1], e[1:], self.order, self.expansion, self.subdivisions)

    def bounds(self, f: Callable, duration: float) -> tuple[np.ndarray, np.ndarray]:
        """(lo, hi) of shape (n_intervals, dim): contains the range of f on each interval."""
        tot = self.enclose(f, duration).total
        return tot.lo, tot.hi

    def remainder(self, f: Callable, duration: float) -> tuple[np.ndarray, np.ndarray]:
        """(lo, hi) of shape (n_intervals, dim): enclosure of the Lagrange remainder
        ``c_{n+1}(ξ) τ^(n+1)`` on each interval (units of f)."""
        r = self.enclose(f, duration).remainder
        return r.lo, r.hi

    def taylor_coefficients(self, f: Callable, duration: float) -> np.ndarray:
        """Midpoints of the Taylor coefficient enclosures, (n_intervals, dim, order + 1)."""
        return self.enclose(f, duration).coefficients.mid()

    def constraint_values(self, f: Callable, duration: float, lower: Any = None,
                          upper: Any = None) -> np.ndarray:
        """Rigorous g (g <= 0 on every entry proves the limits on that interval).

        Layout as the Bernstein evaluators: ``[(P_hi + R_hi - upper).ravel(),
        (lower - P_lo - R_lo).ravel()]`` with ``P`` the interval Bernstein
        coefficients (n_intervals, dim, order + 1) and ``R`` the remainder
        (n_intervals, dim); rounded up.  Numeric only (not differentiable
        through CasADi; inside an optimiser use :func:`remainder_margin` with
        the Taylor-Bernstein constraint, see :func:`certified_margin_loop`).
        """
        enc = self.enclose(f, duration)
        lo_lim, hi_lim = _limits(lower, upper, enc.total.shape[1])
        parts = []
        up = np.nextafter
        if hi_lim is not None:
            top = up(enc.bernstein.hi + enc.remainder.hi[..., None], np.inf)
            parts.append(up(top - hi_lim[None, :, None], np.inf).reshape(-1))
        if lo_lim is not None:
            bot = np.nextafter(enc.bernstein.lo + enc.remainder.lo[..., None], -np.inf)
            parts.append(up(lo_lim[None, :, None] - bot, np.inf).reshape(-1))
        return np.concatenate(parts)


# --------------------------------------------------------------------------- certify
def _check_edges(edges: Any) -> np.ndarray:
    try:
        e = np.asarray(edges, dtype=float)
    except (TypeError, ValueError) as exc:
        raise InputError(f"edges must be an increasing array of times [s], got {edges!r}") from exc
    if e.ndim != 1 or e.size < 2:
        raise InputError("edges must be a 1-D array of at least 2 times [s]")
    if not np.all(np.isfinite(e)) or np.any(np.diff(e) <= 0):
        raise InputError("edges must be finite and strictly increasing")
    return e


def _float_values(f: Callable, t: np.ndarray) -> np.ndarray:
    v = np.asarray(f(t), dtype=float)
    if v.ndim == 0:
        v = np.full(t.shape, float(v))
    if v.ndim == 1:
        v = v[:, None]
    if v.ndim != 2 or v.shape[0] != t.size:
        raise InputError(f"f must return shape (m, dim) or (m,) for m={t.size} times; "
                         f"got {v.shape}")
    if not np.all(np.isfinite(v)):
        raise InputError("f returned non-finite values")
    return v


def _point_enclosure(f: Callable, t: np.ndarray) -> Interval | None:
    """Rigorous values of f at the float times t (order-0 interval jets), or None."""
    Jet = _jet_class()
    try:
        c = _as_interval_coefficients(f(Jet.variable(Interval(t), 0)), t.size, 0)
    except DomainError:
        return None
    return c[..., 0]


def _excess(v: np.ndarray, lo_lim: np.ndarray, hi_lim: np.ndarray) -> np.ndarray:
    return np.maximum(v - hi_lim, lo_lim - v)


def certify(f: Callable, edges: Any, lower: Any = None, upper: Any = None, *,
            order: int = 4, max_depth: int = 8, expansion: str = "mid", samples: int = 17,
            refine: bool = True, pieces: int = 1, max_leaves: int = 100_000) -> pd.DataFrame:
    """Certify ``lower <= f(t) <= upper`` on every interval of ``edges``, per dimension.

    For each interval and dimension the verdict is

    * ``"proved"``: the Taylor-model enclosure (bisected as needed, down to
      ``max_depth`` halvings) lies within the limits: a guarantee;
    * ``"violated"``: a point ``worst_time`` where f is *proved* outside the
      limits (its value enclosed in interval arithmetic); the point is found
      by sampling ``samples`` times per interval, at the midpoints of the
      bisected sub-intervals, and (``refine``) by a local maximisation of the
      excess (golden-section search around the worst point, vectorised over
      the pairs) for the pairs still open after bisection and to polish the
      violating points;
    * ``"undecided"``: neither after ``max_depth`` bisections (the limit lies
      within the enclosure excess at that depth, or is touched exactly).

    Args:
        f: function of time [s] written with ``repro.scalars.taylor`` functions
            (floats and jets), returning (m, dim) or (m,) for m times.
        edges: increasing interval edges [s] (the enclosure needs f smooth
            inside each interval: put every breakpoint on an edge).
        lower, upper: limits in the units of f: None, a scalar or a (dim,) array.
        order: Taylor-model order (remainder of order + 1).
        max_depth: maximal number of bisections of an interval.
        expansion: ``"mid"`` (default) or ``"start"``.
        samples: sample times per interval for the violation search (>= 2).
        refine: run the local maximisation of the excess.
        pieces: sub-ranges on which each Taylor model is bounded before
            bisecting (see :func:`enclose`; cheap, f is not re-evaluated).
        max_leaves: cap on the sub-intervals evaluated in one bisection level.

    Returns:
        pandas DataFrame, one row per (interval, dim), columns ``interval``,
        ``t_start``, ``t_end`` [s], ``dim``, ``verdict``, ``lower_bound``,
        ``upper_bound`` (the rigorous enclosure: hull of the final
        sub-interval enclosures), ``lower``, ``upper`` (limits, NaN if absent),
        ``margin`` (min distance of the enclosure inside the limits; > 0 when
        proved), ``worst_time`` [s], ``worst_value`` (the sampled/optimised
        point closest to, or furthest beyond, a limit), ``worst_excess``
        (value beyond the limit there; > 0 iff violated), ``depth`` (bisections
        used), ``leaves`` (sub-intervals evaluated).  ``df.attrs`` holds the
        settings.  Summarise with :func:`certificate_summary`.

    Raises:
        InputError: bad edges, limits, parameters or output of f.
    """
    e = _check_edges(edges)
    order = _check_order(order)
    max_depth = _check_order(max_depth, "max_depth")
    if isinstance(samples, bool) or not isinstance(samples, int | np.integer) or samples < 2:
        raise InputError(f"samples must be an integer >= 2, got {samples!r}")
    if expansion not in ("start", "mid"):
        raise InputError(f"expansion must be 'start' or 'mid', got {expansion!r}")
    a0, b0 = e[:-1], e[1:]
    n = a0.size
    # -- sampling for violations (float)
    ts = a0[:, None] + (b0 - a0)[:, None] * np.linspace(0.0, 1.0, samples)[None, :]
    ts[:, -1] = b0
    vals = _float_values(f, ts.ravel())
    dim = vals.shape[1]
    lo_opt, hi_opt = _limits(lower, upper, dim)
    lo_lim = np.full(dim, -np.inf) if lo_opt is None else np.asarray(lo_opt, dtype=float)
    hi_lim = np.full(dim, np.inf) if hi_opt is None else np.asarray(hi_opt, dtype=float)
    vals = vals.reshape(n, samples, dim)
    ex = _excess(vals, lo_lim, hi_lim)
    k = np.argmax(ex, axis=1)  # (n, dim)
    ii, dd = np.meshgrid(np.arange(n), np.arange(dim), indexing="ij")
    worst_t = ts[ii, k]
    worst_v = vals[ii, k, dd]
    worst_x = ex[ii, k, dd]
    violated = np.zeros((n, dim), dtype=bool)
    has_undecided = np.zeros((n, dim), dtype=bool)
    acc_lo = np.full((n, dim), np.inf)
    acc_hi = np.full((n, dim), -np.inf)
    depth_used = np.zeros((n, dim), dtype=int)
    leaves_count = np.zeros(n, dtype=int)

    def update_worst(t: np.ndarray, parent: np.ndarray) -> None:
        v = _float_values(f, t)
        x = _excess(v, lo_lim, hi_lim)
        for d in range(dim):  # loop over dimensions only (vectorised over points)
            better = x[:, d] > worst_x[parent, d]
            if better.any():
                order_idx = np.argsort(x[better, d])  # larger last: wins in fancy assignment
                p = parent[better][order_idx]
                worst_x[p, d] = x[better, d][order_idx]
                worst_t[p, d] = t[better][order_idx]
                worst_v[p, d] = v[better, d][order_idx]

    def confirm(cand: np.ndarray) -> None:
        """Prove violations at the worst points of candidate (interval, dim) pairs."""
        idx = np.argwhere(cand & ~violated)
        if idx.size == 0:
            return
        t = worst_t[idx[:, 0], idx[:, 1]]
        enc = _point_enclosure(f, t)
        if enc is None:
            return
        lo_e = enc.lo[np.arange(t.size), idx[:, 1]]
        hi_e = enc.hi[np.arange(t.size), idx[:, 1]]
        proved = (lo_e > hi_lim[idx[:, 1]]) | (hi_e < lo_lim[idx[:, 1]])
        violated[idx[proved, 0], idx[proved, 1]] = True

    la, lb, parent = a0.copy(), b0.copy(), np.arange(n)
    active = np.ones((n, dim), dtype=bool)
    depth = 0
    while la.size:
        leaves_count += np.bincount(parent, minlength=n)
        enc = enclose(f, la, lb, order, expansion, pieces)
        tot = enc.total
        ok = enc.defined[:, None] & (tot.hi <= hi_lim) & (tot.lo >= lo_lim)
        pi, dj = np.nonzero(active)
        np.maximum.at(depth_used, (parent[pi], dj), depth)
        proved_now = active & ok
        pi, dj = np.nonzero(proved_now)
        np.minimum.at(acc_lo, (parent[pi], dj), tot.lo[pi, dj])
        np.maximum.at(acc_hi, (parent[pi], dj), tot.hi[pi, dj])
        still = active & ~ok
        if still.any():
            pi, dj = np.nonzero(still)
            # violation search: the samples (depth 0), the midpoints of the sub-intervals
            # still open (below); local maximisation at the end for what stays open
            if depth > 0:
                mids = 0.5 * (la + lb)
                rows = np.any(still, axis=1)
                update_worst(mids[rows], parent[rows])
            cand = np.zeros((n, dim), dtype=bool)
            cand[parent[pi], dj] = True
            confirm(cand & (worst_x > 0))
        # leaves of violated (interval, dim) are done: their enclosure joins the bound
        pi, dj = np.nonzero(still & violated[parent])
        np.minimum.at(acc_lo, (parent[pi], dj), tot.lo[pi, dj])
        np.maximum.at(acc_hi, (parent[pi], dj), tot.hi[pi, dj])
        still = still & ~violated[parent]
        split = np.any(still, axis=1)
        if not split.any():
            break
        if depth >= max_depth or 2 * int(split.sum()) > max_leaves:
            pi, dj = np.nonzero(still)
            np.minimum.at(acc_lo, (parent[pi], dj), tot.lo[pi, dj])
            np.maximum.at(acc_hi, (parent[pi], dj), tot.hi[pi, dj])
            has_undecided[parent[pi], dj] = True
            break
        mid = 0.5 * (la[split] + lb[split])
        la = np.concatenate([la[split], mid])
        lb = np.concatenate([mid, lb[split]])
        parent = np.concatenate([parent[split], parent[split]])
        active = np.concatenate([still[split], still[split]])
        depth += 1

    open_pairs = has_undecided & ~violated
    if refine and open_pairs.any():
        _refine_worst(f, open_pairs, a0, b0, (b0 - a0) / (samples - 1), lo_lim, hi_lim,
                      worst_t, worst_v, worst_x)
        confirm(open_pairs & (worst_x > 0))
    if refine and violated.any():
        # polish the violating points inside the sub-interval where they were found,
        # keeping a polished point only if its violation is proved again
        old = (worst_t.copy(), worst_v.copy(), worst_x.copy())
        _refine_worst(f, violated, a0, b0, (b0 - a0) / 2.0 ** np.maximum(depth_used.max(1), 1),
                      lo_lim, hi_lim, worst_t, worst_v, worst_x)
        moved = violated & (worst_t != old[0])
        if moved.any():
            keep = violated.copy()
            violated[moved] = False
            confirm(moved)
            lost = keep & ~violated
            worst_t[lost], worst_v[lost], worst_x[lost] = old[0][lost], old[1][lost], old[2][lost]
            violated |= keep
    verdict = np.where(violated, "violated", np.where(has_undecided, "undecided", "proved"))
    margin = np.minimum(hi_lim - acc_hi, acc_lo - lo_lim)
    df = pd.DataFrame({
        "interval": ii.ravel(),
        "t_start": a0[ii].ravel(),
        "t_end": b0[ii].ravel(),
        "dim": dd.ravel(),
        "verdict": verdict.ravel(),
        "lower_bound": acc_lo.ravel(),
        "upper_bound": acc_hi.ravel(),
        "lower": np.where(np.isfinite(lo_lim), lo_lim, np.nan)[dd].ravel(),
        "upper": np.where(np.isfinite(hi_lim), hi_lim, np.nan)[dd].ravel(),
        "margin": margin.ravel(),
        "worst_time": worst_t.ravel(),
        "worst_value": worst_v.ravel(),
        "worst_excess": worst_x.ravel(),
        "depth": depth_used.ravel(),
        "leaves": leaves_count[ii].ravel(),
    })
    df.attrs.update({"order": order, "max_depth": max_depth, "expansion": expansion,
                     "samples": int(samples), "refine": bool(refine), "pieces": int(pieces),
                     "method": "taylor_model"})
    return df


def _refine_worst(f: Callable, still: np.ndarray, a0: np.ndarray, b0: np.ndarray,
                  half_width: np.ndarray, lo_lim: np.ndarray, hi_lim: np.ndarray,
                  worst_t: np.ndarray, worst_v: np.ndarray, worst_x: np.ndarray,
                  iterations: int = 30) -> None:
    """Local maximisation of the excess around the worst point of every (interval, dim)
    pair in ``still``: golden-section search vectorised over the pairs (one call of f
    per iteration on all pairs), bracket = worst point ± ``half_width[interval]``."""
    pi, dj = np.nonzero(still)
    if pi.size == 0:
        return
    h = half_width[pi]
    lo = np.maximum(a0[pi], worst_t[pi, dj] - h)
    hi = np.minimum(b0[pi], worst_t[pi, dj] + h)
    rows = np.arange(pi.size)

    def excess(t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        v = _float_values(f, t)[rows, dj]
        return np.maximum(v - hi_lim[dj], lo_lim[dj] - v), v

    g = 0.5 * (np.sqrt(5.0) - 1.0)
    c = hi - g * (hi - lo)
    d = lo + g * (hi - lo)
    fc, vc = excess(c)
    fd, vd = excess(d)
    best_t, best_x, best_v = worst_t[pi, dj].copy(), worst_x[pi, dj].copy(), worst_v[pi, dj].copy()
    for _ in range(iterations):
        for t, x, v in ((c, fc, vc), (d, fd, vd)):
            better = x > best_x
            best_t, best_x, best_v = (np.where(better, t, best_t), np.where(better, x, best_x),
                                      np.where(better, v, best_v))
        right = fc < fd  # the maximum is in [c, hi]
        lo = np.where(right, c, lo)
        hi = np.where(right, hi, d)
        new_t = np.where(right, lo + g * (hi - lo), hi - g * (hi - lo))
        new_x, new_v = excess(new_t)
        # right: (c, d) <- (d, new); left: (c, d) <- (new, c)
        c, fc, vc, d, fd, vd = (
            np.where(right, d, new_t), np.where(right, fd, new_x), np.where(right, vd, new_v),
            np.where(right, new_t, c), np.where(right, new_x, fc), np.where(right, new_v, vc))
    worst_t[pi, dj], worst_x[pi, dj], worst_v[pi, dj] = best_t, best_x, best_v


def certificate_summary(df: pd.DataFrame) -> dict:
    """Counts of verdicts and the overall status of a :func:`certify` table.

    Returns:
        dict with ``proved``, ``violated``, ``undecided`` (counts of rows),
        ``status`` ("proved" if every row is proved, else "violated" if any
        row is, else "undecided"), ``max_excess`` (largest proved violation,
        0 if none), ``min_margin`` (smallest certified margin over proved rows).
    """
    counts = {v: int((df["verdict"] == v).sum()) for v in VERDICTS}
    status = "proved" if counts["proved"] == len(df) else (
        "violated" if counts["violated"] else "undecided")
    viol = df.loc[df["verdict"] == "violated", "worst_excess"]
    prov = df.loc[df["verdict"] == "proved", "margin"]
    return {**counts, "status": status,
            "max_excess": float(viol.max()) if len(viol) else 0.0,
            "min_margin": float(prov.min()) if len(prov) else float("nan")}


# --------------------------------------------------------------------------- margins
def remainder_margin(f: Callable, edges: Any, order: int,
                     expansion: str = "start") -> tuple[np.ndarray, np.ndarray]:
    """Rigorous bounds of ``f - P`` per interval, P the float order-n Taylor polynomial.

    ``P`` is the polynomial the paper's constraint (TaylorBernstein with the
    same ``order``, ``expansion`` and ``edges``) bounds.  Returns
    ``(margin_lo, margin_hi)``, each (n_intervals, dim), with ``margin_lo <= 0
    <= margin_hi`` and ``P(τ) + margin_lo <= f(t0 + τ) <= P(τ) + margin_hi``
    on each interval (units of f): the Lagrange remainder plus the enclosure
    of the float rounding of P's coefficients (taken as the midpoints of
    their interval enclosures; the optimiser's own float evaluation of P
    differs from those by rounding only, ~1e-15 relative, which the final
    :func:`certify` covers).
    """
    e = _check_edges(edges)
    enc = enclose(f, e[:-1], e[1:], order, expansion)
    c = enc.coefficients
    dev = c - c.mid()  # (m, dim, n+1), tiny intervals around 0
    lo_tau = (Interval(e[:-1]) - Interval(enc.t0)).lo
    hi_tau = (Interval(e[1:]) - Interval(enc.t0)).hi
    tau = Interval(lo_tau, hi_tau)[:, None, None]
    powers = tau ** np.arange(order + 1, dtype=float)[None, None, :]
    err = interval_sum(dev * powers, axis=-1) + enc.remainder
    return np.minimum(err.lo, 0.0), np.maximum(err.hi, 0.0)


def tightened_limits(lower: Any, upper: Any, margin_lo: np.ndarray,
                     margin_hi: np.ndarray) -> tuple[np.ndarray | None, np.ndarray | None]:
    """Per-interval limits for the Taylor polynomial: ``upper - margin_hi``, ``lower - margin_lo``.

    Args:
        lower, upper: limits of f (None, scalar or (dim,)), units of f.
        margin_lo, margin_hi: from :func:`remainder_margin`, (n_intervals, dim).

    Returns:
        ``(lower_t, upper_t)``, each (n_intervals, dim) or None for an absent side.

    Raises:
        DomainError: the margins leave no room (``lower_t > upper_t`` somewhere):
            refine the intervals or raise the order.
    """
    mlo = np.asarray(margin_lo, dtype=float)
    mhi = np.asarray(margin_hi, dtype=float)
    if mlo.ndim != 2 or mlo.shape != mhi.shape:
        raise InputError("margin_lo and margin_hi must both have shape (n_intervals, dim)")
    if np.any(mlo > 0) or np.any(mhi < 0) or not (np.all(np.isfinite(mlo))
                                                  and np.all(np.isfinite(mhi))):
        raise InputError("margins must be finite with margin_lo <= 0 <= margin_hi")
    lo, hi = _limits(lower, upper, mlo.shape[1])
    lower_t = None if lo is None else lo[None, :] - mlo
    upper_t = None if hi is None else hi[None, :] - mhi
    if lower_t is not None and upper_t is not None and np.any(lower_t > upper_t):
        bad = np.argwhere(lower_t > upper_t)[:5].tolist()
        raise DomainError(f"remainder margins exceed the band between the limits at "
                          f"(interval, dim) {bad}: refine the intervals or raise the order")
    return lower_t, upper_t


def margin_constraint_values(p: Any, lower_t: Any, upper_t: Any) -> np.ndarray:
    """The smooth g <= 0 of the paper's constraint with per-interval tightened limits.

    Args:
        p: Bernstein coefficients of the Taylor polynomial, (n_intervals, dim, k)
            (e.g. ``TaylorBernstein.bernstein_coefficients``; float or object/SX).
        lower_t, upper_t: (n_intervals, dim) from :func:`tightened_limits` (or None).

    Returns:
        ``[(p - upper_t).ravel(), (lower_t - p).ravel()]`` (broadcast over k),
        the layout of :meth:`TaylorBernstein.constraint_values`.
    """
    if not hasattr(p, "ndim") or p.ndim != 3:
        raise InputError("p must have shape (n_intervals, dim, k)")
    parts = []
    if upper_t is not None:
        u = np.asarray(upper_t, dtype=float)
        if u.shape != p.shape[:2]:
            raise InputError(f"upper_t must have shape {p.shape[:2]}, got {u.shape}")
        parts.append((p - u[..., None]).reshape(-1))
    if lower_t is not None:
        lo = np.asarray(lower_t, dtype=float)
        if lo.shape != p.shape[:2]:
            raise InputError(f"lower_t must have shape {p.shape[:2]}, got {lo.shape}")
        parts.append((lo[..., None] - p).reshape(-1))
    if not parts:
        raise InputError("give at least one of lower_t, upper_t")
    return np.concatenate(parts)


@dataclass
class MarginLoopResult:
    """Outcome of :func:`certified_margin_loop`.

    Attributes:
        status: ``"certified"`` (the final solution's certificate proves every
            limit), ``"not_certified"`` (max_rounds reached), or
            ``"margin_infeasible"`` (the margins leave no room between the limits).
        solution: the last solution returned by ``solve`` (None if none).
        certificate: :func:`certify` table of the last solution (None if none).
        rounds: one row per round: round, max_margin_hi, max_margin_lo,
            proved/violated/undecided counts, max_excess.
        margin_lo, margin_hi: margins used for the last solve, (n_intervals, dim).
    """

    status: str
    solution: Any
    certificate: pd.DataFrame | None
    rounds: pd.DataFrame
    margin_lo: np.ndarray
    margin_hi: np.ndarray
    history: list = field(default_factory=list)

    @property
    def certified(self) -> bool:
        return self.status == "certified"


def certified_margin_loop(solve: Callable, quantity: Callable, edges: Any, lower: Any,
                          upper: Any, *, order: int, dim: int | None = None,
                          expansion: str = "start", max_rounds: int = 5, inflate: float = 1.25,
                          certify_order: int | None = None, certify_max_depth: int = 6,
                          initial_margin: tuple[np.ndarray, np.ndarray] | None = None
                          ) -> MarginLoopResult:
    """Outer loop making a Taylor-Bernstein-constrained optimum rigorous (issue 8).

    The rigorous bounds are not smooth in the optimisation parameters, so the
    optimiser keeps the paper's smooth constraint (Bernstein coefficients of
    the order-n Taylor polynomial P within limits) with the limits tightened
    per interval by the remainder margins ``f - P ∈ [margin_lo, margin_hi]``
    (:func:`remainder_margin`): ``lower - margin_lo <= p_j <= upper -
    margin_hi`` implies ``lower <= f <= upper`` when the margins are those of
    the solution.  They are computed at the previous solution, so the loop is:

    1. margins := ``initial_margin`` or 0 (round 0 is the paper's constraint);
    2. ``sol = solve(lower_t, upper_t, previous)`` with the tightened limits
       (:func:`tightened_limits`, arrays (n_intervals, dim) or None);
    3. ``f = quantity(sol)``; ``certify(f, edges, lower, upper)``; stop if
       every row is proved;
    4. margins := max(margins, ``inflate`` × remainder margins of ``sol``)
       (monotone, elementwise), go to 2 (at most ``max_rounds`` solves).

    Usage from the motion code (one call per constrained quantity family;
    stack families into one ``f`` with ``dim`` columns)::

        def solve(lower_t, upper_t, previous):
            # build g = margin_constraint_values(p(P), lower_t, upper_t) with
            # p(P) the TaylorBernstein Bernstein coefficients (CasADi), warm
            # start from previous, run IPOPT; raise SolverError on failure
            return P_opt
        res = certified_margin_loop(solve, lambda P: torque_function(P), edges,
                                    -tau_max, tau_max, order=4)
        if not res.certified: report res.status and res.certificate

    ``solve`` failures (exceptions) propagate: the caller reports them.

    Args:
        solve: ``solve(lower_t, upper_t, previous) -> solution``.
        quantity: ``quantity(solution) -> f``, f a function of time as for
            :func:`certify` (written with ``repro.scalars.taylor``).
        edges: the interval edges [s] of the constraint (same as the solver's).
        lower, upper: the limits (None, scalar or (dim,)).
        order, expansion: of the optimiser's Taylor-Bernstein constraint.
        dim: number of columns of f (needed only for round 0 without
            ``initial_margin``; default 1 if limits are scalars).
        max_rounds: maximal number of solves (>= 1).
        inflate: safety factor (>= 1) on newly measured margins.
        certify_order, certify_max_depth: settings of the final certificate
            (default order + 2 and 6).
        initial_margin: (margin_lo, margin_hi) for round 0.

    Returns:
        :class:`MarginLoopResult`.
    """
    e = _check_edges(edges)
    order = _check_order(order)
    if isinstance(max_rounds, bool) or not isinstance(max_rounds, int) or max_rounds < 1:
        raise InputError(f"max_rounds must be an integer >= 1, got {max_rounds!r}")
    if not np.isfinite(inflate) or inflate < 1.0:
        raise InputError(f"inflate must be >= 1, got {inflate!r}")
    n = e.size - 1
    if initial_margin is not None:
        m_lo = np.asarray(initial_margin[0], dtype=float).copy()
        m_hi = np.asarray(initial_margin[1], dtype=float).copy()
    else:
        if dim is None:
            sizes = [np.size(x) for x in (lower, upper) if x is not None]
            dim = max(sizes) if sizes else 1
        m_lo = np.zeros((n, int(dim)))
        m_hi = np.zeros((n, int(dim)))
    c_order = order + 2 if certify_order is None else _check_order(certify_order)
    rows: list[dict] = []
    sol: Any = None
    cert: pd.DataFrame | None = None
    status = "not_certified"
    for r in range(max_rounds):
        try:
            lower_t, upper_t = tightened_limits(lower, upper, m_lo, m_hi)
        except DomainError:
            status = "margin_infeasible"
            break
        sol = solve(lower_t, upper_t, sol)
        f = quantity(sol)
        cert = certify(f, e, lower, upper, order=c_order, max_depth=certify_max_depth)
        summ = certificate_summary(cert)
        new_lo, new_hi = remainder_margin(f, e, order, expansion)
        rows.append({"round": r, "max_margin_hi": float(m_hi.max()),
                     "max_margin_lo": float(m_lo.min()), **{k: summ[k] for k in VERDICTS},
                     "max_excess": summ["max_excess"],
                     "max_remainder_hi": float(new_hi.max()),
                     "max_remainder_lo": float(new_lo.min())})
        if summ["status"] == "proved":
            status = "certified"
            break
        if new_lo.shape != m_lo.shape:
            raise InputError(f"quantity has shape (n_intervals, dim) = {new_lo.shape}, "
                             f"margins {m_lo.shape}: pass dim=")
        m_lo = np.minimum(m_lo, inflate * new_lo)
        m_hi = np.maximum(m_hi, inflate * new_hi)
    return MarginLoopResult(status, sol, cert, pd.DataFrame(rows), m_lo, m_hi)


# --------------------------------------------------------------------------- trajectories
def spline_of_time(spline: Any, P: Any, derivatives: int = 2) -> Callable:
    """A B-spline trajectory as a function of time for floats, float jets and interval jets.

    Builds ``q_of_t(t) -> (q, q̇, ...)`` (``derivatives + 1`` arrays or jets of
    shape ``(m, dim)`` for a time batch of shape ``(m,)``, units of P per
    s^r) from the span polynomials of the spline (power basis in the local
    time of each knot span, ``BSpline.span_polynomials``), evaluated by
    Horner on ``t - x_span``.  The span of each time is chosen from the
    constant term of the jet (its interval, for interval jets); an interval
    that straddles a knot raises InputError, because the jet of a piecewise
    polynomial is only valid inside one span (the third derivative of a cubic
    jumps at knots): use edges that refine the spans (``spline.breakpoints``
    exactly, e.g. ``np.linspace(bp[i], bp[i + 1], k + 1)`` per span).

    This is what a certificate of a motion needs: write the constrained
    quantity as ``f(t) = torque(*q_of_t(t))`` with ``repro.scalars.taylor`` /
    ``repro.dynamics`` functions and pass ``f`` to :func:`certify`,
    :class:`TaylorModel` or :func:`remainder_margin`.  The certified
    trajectory is the piecewise polynomial with these float power-basis
    coefficients; it differs from the exact B-spline of ``P`` by the rounding
    of the basis conversion (~1e-15 relative).

    Args:
        spline: a :class:`repro.curves.bspline.BSpline`.
        P: control points, (n_ctrl,) or (n_ctrl, dim) [rad, m].
        derivatives: highest derivative returned (0 .. degree).

    Returns:
        ``q_of_t``; for a scalar spline (P of shape (n_ctrl,)) the outputs have
        shape (m,).
    """
    from repro.scalars.intervals import Interval as _Interval

    Jet = _jet_class()
    if isinstance(derivatives, bool) or not isinstance(derivatives, int | np.integer) \
            or not 0 <= derivatives <= spline.degree:
        raise InputError(f"derivatives must be an integer in [0, {spline.degree}], "
                         f"got {derivatives!r}")
    P = np.asarray(P, dtype=float)
    scalar = P.ndim == 1
    coeffs = [spline.span_polynomials(P[:, None] if scalar else P, r)
              for r in range(int(derivatives) + 1)]
    bp = np.asarray(spline.breakpoints, dtype=float)
    n_spans = bp.size - 1

    def q_of_t(t: Any) -> tuple:
        if isinstance(t, Jet):
            c0 = t.coefficients[0]
            lo, hi = (c0.lo, c0.hi) if isinstance(c0, _Interval) else (c0, c0)
            lo, hi = np.asarray(lo, dtype=float), np.asarray(hi, dtype=float)
            if lo.ndim != 1:
                raise InputError(f"t must be a time jet of shape (m,), got {t.shape}")
            x = t[:, None]
        else:
            lo = hi = np.atleast_1d(np.asarray(t, dtype=float))
            if lo.ndim != 1:
                raise InputError("t must be a 1-D array of times [s]")
            x = lo[:, None]
        if np.any(lo < bp[0]) or np.any(hi > bp[-1]):
            raise InputError(f"times must lie in [{bp[0]}, {bp[-1]}] s")
        span = np.clip(np.searchsorted(bp, lo, side="right") - 1, 0, n_spans - 1)
        bad = hi > bp[span + 1]
        if np.any(bad):
            i = int(np.flatnonzero(bad)[0])
            raise InputError(f"time interval [{lo[i]!r}, {hi[i]!r}] s straddles the knot "
                             f"{bp[span[i] + 1]!r}: use edges that refine the knot spans")
        tau = x - bp[span][:, None]
        out = []
        for c in coeffs:
            cs = c[span]  # (m, deg - r + 1, dim)
            v = cs[:, -1]
            for j in range(cs.shape[1] - 2, -1, -1):
                v = v * tau + cs[:, j]
            if not isinstance(v, Jet) and isinstance(t, Jet):
                v = Jet.constant(v, t.order)
            out.append(v[:, 0] if scalar else v)
        return tuple(out)

    return q_of_t
