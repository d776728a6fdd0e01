"""A B-spline trajectory as a function of time for floats, float jets and interval jets.

The piece a certificate of a motion needs: the constrained quantity
``f(t) = torque(*q_of_t(t))`` must accept interval time jets
(:class:`repro.bounds.functions.TimeFunction`), so the spline must too.
:func:`spline_of_time` evaluates the span polynomials of a
:class:`repro.curves.bspline.BSpline` by Horner's scheme in the local time of
each knot span and refuses an interval that straddles a knot.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

from repro.bounds.functions import TimeArgument
from repro.curves.bspline import BSpline
from repro.errors import InputError
from repro.scalars.intervals import Interval
from repro.scalars.jet import Jet

__all__ = ["spline_of_time"]


def spline_of_time(spline: BSpline, P: Any,
                   derivatives: int = 2) -> Callable[[TimeArgument], tuple[Any, ...]]:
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
    ``repro.dynamics`` functions and pass ``f`` to :func:`repro.bounds.certify`,
    :class:`repro.bounds.TaylorModel` or :func:`repro.bounds.remainder_margin`.  The certified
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

    def q_of_t(t: TimeArgument) -> tuple[Any, ...]:
        x: Any  # local times: a jet (m, 1) or floats (m, 1)
        if isinstance(t, Jet):
            c0 = t.coefficients[0]
            lo, hi = (c0.lo, c0.hi) if isinstance(c0, Interval) else (c0, c0)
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
            v: Any = cs[:, -1]
            for j in range(cs.shape[1] - 2, -1, -1):
                v = v * tau + cs[:, j]
            if not isinstance(v, Jet) and isinstance(t, Jet):
                v = Jet.constant(v, t.order)
            out.append(v[:, 0] if scalar else v)
        return tuple(out)

    return q_of_t
