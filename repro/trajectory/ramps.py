"""Piecewise-constant ramps of the Eq. 9 weights β.

Piecewise-constant ramps of the Eq. 9 weights β (the rule a trajectory file's
``ramp`` fields refer to), so that a contact takes (or gives up) its load gradually
instead of jumping at its switch.

A contact with ``ramp = r > 0`` [s] has, on every interval of a phase whose midpoint
lies within ``r`` of a switch where the contact arrives or leaves, the weight
``β · 10^(decades · (1 − d / r))`` (d [s] the distance of the interval midpoint to that
switch, ``decades = 2``): near the switch its share of the load is ~100 times smaller,
growing geometrically to the nominal share at distance r.  The weights are constant on
each interval, so the closed-form map K stays constant per interval (its forces jump at
interval edges by small steps instead of one jump at the switch).  ``ramp = 0``
(default) is the paper's constant β.

This is part of the file format (the trajectory layer), so the planner and the
verification read the same rule.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

__all__ = ["DECADES", "factor", "interval_factors"]

DECADES = 2.0


def factor(d: float, ramp: float, decades: float = DECADES) -> float:
    """Weight multiplier at distance d [s] from a switch for a ramp of ``ramp`` [s]."""
    if ramp <= 0 or d >= ramp:
        return 1.0
    return float(10.0 ** (decades * (1.0 - d / ramp)))


def interval_factors(edges: np.ndarray, phases: Sequence[tuple[float, float, Sequence[str]]],
                     ramps: dict[str, float]) -> list[dict[str, float]]:
    """Per interval, contact key -> β multiplier (1 for unramped contacts).

    Args:
        edges: interval edges (N + 1,) [s]; every switch is an edge.
        phases: (start, end, contact keys) of each phase.
        ramps: contact key -> ramp length [s] (missing: 0).
    """
    e = np.asarray(edges, dtype=float)
    mids = 0.5 * (e[:-1] + e[1:])
    starts = np.array([p[0] for p in phases])
    out = []
    for m in mids:
        k = int(np.clip(np.searchsorted(starts, m, side="right") - 1, 0, len(phases) - 1))
        start, end, keys = phases[k]
        f = {}
        for c in keys:
            r = float(ramps.get(c, 0.0))
            bounds = []
            if k > 0 and c not in phases[k - 1][2]:
                bounds.append(start)
            if k < len(phases) - 1 and c not in phases[k + 1][2]:
                bounds.append(end)
            d = min((abs(m - b) for b in bounds), default=np.inf)
            f[c] = factor(d, r)
        out.append(f)
    return out
