"""The Taylor-model evaluator: rigorous bounds with the interface of the paper's evaluators.

:class:`TaylorModel` (method ``"taylor_model"`` of :mod:`repro.bounds.registry`)
has the interface of :mod:`repro.bounds.evaluators` (``bounds``,
``constraint_values``, cost attributes) and returns the Taylor-model
enclosures of :mod:`repro.bounds.enclosure`: Taylor polynomial plus Lagrange
remainder, which contain the true range of f on every interval.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from repro.bounds.arguments import (
    check_count,
    check_duration,
    check_expansion,
    check_intervals,
    check_order,
    limits,
    make_edges,
)
from repro.bounds.enclosure import TaylorModelEnclosure, enclose
from repro.bounds.evaluators import Evaluator
from repro.bounds.functions import TimeFunction

__all__ = ["TaylorModel"]


class TaylorModel(Evaluator):
    """Rigorous evaluator: Taylor polynomial + Lagrange remainder (:mod:`repro.bounds.enclosure`).

    Same interface as :class:`repro.bounds.TaylorBernstein`; ``bounds``
    **contains the true range of f on every interval** (rounding included),
    under the conditions stated in :mod:`repro.bounds.enclosure`.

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
                 subdivisions: int = 1) -> None:
        self.order = check_order(order)
        self.intervals = check_intervals(intervals)
        self.expansion = check_expansion(expansion)
        self.subdivisions = check_count(subdivisions, "subdivisions")

    def n_intervals(self) -> int:
        """Number of intervals."""
        return self.intervals if isinstance(self.intervals, int) else self.intervals.size - 1

    def edges(self, duration: float) -> np.ndarray:
        """Interval edges [s], shape ``(n_intervals + 1,)``."""
        return make_edges(self.intervals, duration)

    @property
    def jet_evaluations(self) -> int:
        """Jet evaluations of f per call: a point jet and an interval jet per interval."""
        return 2 * self.n_intervals()

    @property
    def jet_order(self) -> int:  # type: ignore[override]
        """Order of the time jets: ``order + 1`` (the remainder term)."""
        return self.order + 1

    def params(self) -> dict[str, Any]:
        """Order, intervals (a count or ``edges[n]``), expansion, subdivisions if used."""
        iv = self.intervals if isinstance(self.intervals, int) else f"edges[{self.n_intervals()}]"
        d: dict[str, Any] = {"order": self.order, "intervals": iv, "expansion": self.expansion}
        if self.subdivisions > 1:
            d["subdivisions"] = self.subdivisions
        return d

    def enclose(self, f: TimeFunction, duration: float) -> TaylorModelEnclosure:
        """Full enclosure data on every interval (see :class:`TaylorModelEnclosure`)."""
        e = self.edges(check_duration(duration))
        self.last_calls = 1
        return enclose(f, e[:-1], e[1:], self.order, self.expansion, self.subdivisions)

    def bounds(self, f: TimeFunction, duration: float) -> tuple[np.ndarray, np.ndarray]:
        """(lo, hi) of shape (n_intervals, dim): contains the range of f on each interval."""
        tot = self.enclose(f, duration).total
        return tot.lo, tot.hi

    def remainder(self, f: TimeFunction, duration: float) -> tuple[np.ndarray, np.ndarray]:
        """(lo, hi) of shape (n_intervals, dim): enclosure of the Lagrange remainder.

        The remainder is ``c_{n+1}(ξ) τ^(n+1)`` on each interval (units of f).
        """
        r = self.enclose(f, duration).remainder
        return r.lo, r.hi

    def taylor_coefficients(self, f: TimeFunction, duration: float) -> np.ndarray:
        """Midpoints of the Taylor coefficient enclosures, (n_intervals, dim, order + 1)."""
        return self.enclose(f, duration).coefficients.mid()

    def constraint_values(self, f: TimeFunction, duration: float, lower: Any = None,
                          upper: Any = None) -> np.ndarray:
        """Rigorous g (g <= 0 on every entry proves the limits on that interval).

        Layout as the Bernstein evaluators: ``[(P_hi + R_hi - upper).ravel(),
        (lower - P_lo - R_lo).ravel()]`` with ``P`` the interval Bernstein
        coefficients (n_intervals, dim, order + 1) and ``R`` the remainder
        (n_intervals, dim); rounded up.  Numeric only (not differentiable
        through CasADi; inside an optimiser use :func:`repro.bounds.remainder_margin` with
        the Taylor-Bernstein constraint, see :func:`repro.bounds.certified_margin_loop`).
        """
        enc = self.enclose(f, duration)
        lo_lim, hi_lim = limits(lower, upper, enc.total.shape[1])
        parts = []
        up = np.nextafter
        if hi_lim is not None:
            top = up(enc.bernstein.hi + enc.remainder.hi[..., None], np.inf)
            parts.append(up(top - hi_lim[None, :, None], np.inf).reshape(-1))
        if lo_lim is not None:
            bot = np.nextafter(enc.bernstein.lo + enc.remainder.lo[..., None], -np.inf)
            parts.append(up(lo_lim[None, :, None] - bot, np.inf).reshape(-1))
        return np.concatenate(parts)

