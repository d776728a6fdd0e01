"""Certificates: proved, violated or undecided, per interval and dimension (beyond the paper).

:func:`certify` decides ``lower <= f(t) <= upper`` on every interval of a
time partition from the Taylor-model enclosures of
:mod:`repro.bounds.enclosure`, bisecting where an enclosure straddles a
limit, and searches the violations by sampling and a local maximisation of
the excess, proving each one in interval arithmetic at the point found.  A
``"proved"`` verdict is a guarantee (rounding included) under the conditions
of :mod:`repro.bounds.enclosure`; a ``"violated"`` verdict names a time where
f is proved outside the limits.  :func:`certificate_summary` reduces a
certificate to counts and one status.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pandas as pd

from repro.bounds.arguments import (
    check_count,
    check_edges,
    check_expansion,
    check_order,
    limits,
)
from repro.bounds.enclosure import enclose
from repro.bounds.functions import TimeFunction, float_values, point_enclosure

__all__ = ["VERDICTS", "certificate_summary", "certify"]

VERDICTS = ("proved", "violated", "undecided")
"""Possible verdicts of :func:`certify`."""


def _values(f: TimeFunction, t: np.ndarray) -> np.ndarray:
    """``f`` at the float times ``t`` as finite floats ``(t.size, dim)``."""
    return float_values(f(t), t.size)


def _excess(v: np.ndarray, lo_lim: np.ndarray, hi_lim: np.ndarray) -> np.ndarray:
    return np.maximum(v - hi_lim, lo_lim - v)


def certify(f: TimeFunction, edges: Any, lower: Any = None, upper: Any = None, *,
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
        lower: lower limit in the units of f: None, a scalar or a (dim,) array.
        upper: upper limit, the same.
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
    e = check_edges(edges)
    order = check_order(order)
    max_depth = check_order(max_depth, "max_depth")
    samples = check_count(samples, "samples", 2)
    expansion = check_expansion(expansion)
    a0, b0 = e[:-1], e[1:]
    n = a0.size
    # -- sampling for violations (float)
    ts = a0[:, None] + (b0 - a0)[:, None] * np.linspace(0.0, 1.0, samples)[None, :]
    ts[:, -1] = b0
    vals = _values(f, ts.ravel())
    dim = vals.shape[1]
    lo_opt, hi_opt = limits(lower, upper, dim)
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
        v = _values(f, t)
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
        enc = point_enclosure(f, t)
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


def _refine_worst(f: TimeFunction, still: np.ndarray, a0: np.ndarray, b0: np.ndarray,
                  half_width: np.ndarray, lo_lim: np.ndarray, hi_lim: np.ndarray,
                  worst_t: np.ndarray, worst_v: np.ndarray, worst_x: np.ndarray,
                  iterations: int = 30) -> None:
    """Local maximisation of the excess around the worst point of the pairs in ``still``.

    For every (interval, dim) pair in ``still``: golden-section search vectorised
    over the pairs (one call of f per iteration on all pairs), bracket = worst
    point ± ``half_width[interval]``; updates ``worst_t``, ``worst_v``, ``worst_x``.
    """
    pi, dj = np.nonzero(still)
    if pi.size == 0:
        return
    h = half_width[pi]
    lo = np.maximum(a0[pi], worst_t[pi, dj] - h)
    hi = np.minimum(b0[pi], worst_t[pi, dj] + h)
    rows = np.arange(pi.size)

    def excess(t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        v = _values(f, t)[rows, dj]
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


def certificate_summary(df: pd.DataFrame) -> dict[str, Any]:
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

