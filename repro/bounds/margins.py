"""Remainder margins: the paper's smooth constraint made rigorous inside an optimiser.

The rigorous bounds of :mod:`repro.bounds.enclosure` are not smooth in the
optimisation parameters, so an optimiser keeps the paper's constraint (the
Bernstein coefficients of the order-n Taylor polynomial P within limits,
:class:`repro.bounds.TaylorBernstein`) with the limits tightened per
interval by the margins ``f - P ∈ [margin_lo, margin_hi]``:

* :func:`remainder_margin`: rigorous margins of a given f (Lagrange remainder
  plus the rounding of P's coefficients);
* :func:`tightened_limits`: ``lower - margin_lo``, ``upper - margin_hi``;
* :func:`margin_constraint_values`: the ``g <= 0`` rows with those limits;
* :func:`certified_margin_loop`: solve, certify, re-measure the margins,
  repeat until the certificate proves every limit (:class:`MarginLoopResult`).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
import pandas as pd

from repro.bounds.arguments import check_count, check_edges, check_order, limits
from repro.bounds.certificate import VERDICTS, certificate_summary, certify
from repro.bounds.enclosure import enclose
from repro.bounds.functions import TimeFunction
from repro.errors import DomainError, InputError
from repro.scalars.intervals import Interval, interval_sum

__all__ = [
    "MarginLoopResult",
    "certified_margin_loop",
    "margin_constraint_values",
    "remainder_margin",
    "tightened_limits",
]


def remainder_margin(f: TimeFunction, edges: Any, order: int,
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
    :func:`repro.bounds.certify` covers).
    """
    e = check_edges(edges)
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
        lower: lower limit of f (None, scalar or (dim,)), units of f.
        upper: upper limit of f, the same.
        margin_lo: lower margins from :func:`remainder_margin`, (n_intervals, dim), <= 0.
        margin_hi: upper margins, (n_intervals, dim), >= 0.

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
    lo, hi = limits(lower, upper, mlo.shape[1])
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
        lower_t: tightened lower limits (n_intervals, dim) from :func:`tightened_limits`,
            or None.
        upper_t: tightened upper limits, the same.

    Returns:
        ``[(p - upper_t).ravel(), (lower_t - p).ravel()]`` (broadcast over k),
        the layout of :meth:`TaylorBernstein.constraint_values`.
    """
    if not isinstance(p, np.ndarray) or p.ndim != 3:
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

    @property
    def certified(self) -> bool:
        """True if the final certificate proves every limit."""
        return self.status == "certified"


def certified_margin_loop(solve: Callable[[Any, Any, Any], Any],
                          quantity: Callable[[Any], TimeFunction], edges: Any, lower: Any,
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
        lower: the lower limit (None, scalar or (dim,)), units of f.
        upper: the upper limit, the same.
        order: Taylor order of the optimiser's Taylor-Bernstein constraint.
        expansion: its expansion point, ``"start"`` or ``"mid"``.
        dim: number of columns of f (needed only for round 0 without
            ``initial_margin``; default 1 if limits are scalars).
        max_rounds: maximal number of solves (>= 1).
        inflate: safety factor (>= 1) on newly measured margins.
        certify_order: Taylor-model order of the certificates (default order + 2).
        certify_max_depth: their maximal number of bisections (default 6).
        initial_margin: (margin_lo, margin_hi) for round 0.

    Returns:
        :class:`MarginLoopResult`.
    """
    e = check_edges(edges)
    order = check_order(order)
    max_rounds = check_count(max_rounds, "max_rounds")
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
    c_order = order + 2 if certify_order is None else check_order(certify_order, "certify_order")
    rows: list[dict[str, Any]] = []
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

