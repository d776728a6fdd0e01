"""Taylor-model enclosures: rigorous ranges of f on time intervals (beyond the paper).

Issue 4.  The paper's bound (Eq. 5) encloses the order-n Taylor *polynomial*
of a quantity on an interval, not the quantity: the remainder is dropped.  A
Taylor model adds a guaranteed remainder.  On each interval ``I = [a, b]``
[s] with expansion point ``t0`` (``a`` or the midpoint) and local time
``τ = t - t0`` in ``T = [a - t0, b - t0]``:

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
  how they are read): a :class:`repro.bounds.functions.TimeFunction`;
* ``f`` is ``n + 1`` times continuously differentiable on every interval:
  for piecewise functions (B-spline knots, contact switches) the edges must
  contain every breakpoint (a jet cannot see a jump inside an interval).

Where the interval evaluation is undefined (e.g. a division by an enclosure
that contains 0 raises :class:`repro.errors.DomainError`) the enclosure of
that interval is the whole real line (:attr:`TaylorModelEnclosure.defined`
is False); :func:`repro.bounds.certify` then bisects.

Expected convergence as the interval length ``h -> 0``: the remainder width
is ``O(h^(n+1))`` and the polynomial part's Bernstein excess over the true
range ``O(h^2)`` (measured in ``tests/bounds/test_taylor_model.py`` and in the
``taylor-vs-grid`` experiment).

Users: :class:`repro.bounds.TaylorModel` (the evaluator interface),
:func:`repro.bounds.certify` (verdicts per interval) and the margins of
:mod:`repro.bounds.margins` (rigorous constraints inside an optimiser).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache
from math import comb
from typing import Any

import numpy as np

from repro.bounds.arguments import check_count, check_expansion, check_order
from repro.bounds.functions import TimeFunction, float_values, interval_coefficients
from repro.errors import DomainError, InputError
from repro.scalars.intervals import Interval, as_interval, matmul
from repro.scalars.jet import Jet

__all__ = ["TaylorModelEnclosure", "enclose"]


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


def _enclose_batch(f: TimeFunction, a: np.ndarray, b: np.ndarray, t0: np.ndarray,
                   order: int, pieces: int = 1) -> TaylorModelEnclosure:
    m = a.size
    t = Jet.variable(Interval(np.concatenate([t0, a]), np.concatenate([t0, b])), order + 1)
    with np.errstate(over="ignore", invalid="ignore"):  # overflow gives infinite bounds
        out = f(t)
    c = interval_coefficients(out, 2 * m, order + 1)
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
        cp = as_interval(np.broadcast_to(coef[:, None], (m, pieces) + coef.shape[1:]))
        cp = cp.reshape((m * pieces,) + coef.shape[1:])
        bp = _bernstein_intervals(cp, pl, np.nextafter(ph - pl, np.inf))
        poly_p = Interval(bp.lo.min(axis=-1), bp.hi.max(axis=-1))
        top_p = as_interval(np.broadcast_to(top[:, None], (m, pieces) + top.shape[1:]))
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


def enclose(f: TimeFunction, a: Any, b: Any, order: int, expansion: str = "start",
            pieces: int = 1) -> TaylorModelEnclosure:
    """Taylor-model enclosure of ``f`` on the intervals ``[a_i, b_i]`` [s] (one call of f).

    Args:
        f: function of time written with ``repro.scalars.taylor`` functions, returning
            shape ``(m, dim)`` or ``(m,)`` for a time batch of shape ``(m,)``.
        a: interval starts [s], float array of shape (m,).
        b: interval ends [s], float array of shape (m,), ``a < b``.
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
    order = check_order(order)
    a = np.atleast_1d(np.asarray(a, dtype=float))
    b = np.atleast_1d(np.asarray(b, dtype=float))
    if a.shape != b.shape or a.ndim != 1 or a.size == 0:
        raise InputError("a and b must be 1-D arrays of the same non-zero length")
    if not (np.all(np.isfinite(a)) and np.all(np.isfinite(b)) and np.all(a < b)):
        raise InputError("intervals must be finite with a < b")
    expansion = check_expansion(expansion)
    pieces = check_count(pieces, "pieces")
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
        dim = float_values(f(t0[:1]), 1).shape[1]
        z = Interval(np.zeros((1, dim, order + 1)))
        zr = Interval(np.zeros((1, dim)))
        ok = [TaylorModelEnclosure(a[:1], b[:1], t0[:1], z, z, zr, zr, zr, zr,
                                   np.ones(1, bool))]
    tmpl = ok[0]
    filled = [p if p is not None else tmpl for p in parts]

    def cat(name: str) -> Interval:
        return as_interval(np.concatenate([getattr(p, name) for p in filled], axis=0))

    e = TaylorModelEnclosure(a, b, t0, cat("coefficients"), cat("bernstein"), cat("polynomial"),
                             cat("top"), cat("remainder"), cat("total"), np.ones(a.size, bool))
    return _entire_rows(e, np.array([p is None for p in parts]))

