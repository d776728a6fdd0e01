"""Constant sparse row maps for a 3D transcription: power coefficients -> Bernstein
coefficients per interval, and the contact-force rows (unilaterality, friction
on an inner pyramid) on the Bernstein coefficients of D2.

With the derivative paths of :mod:`repro.dynamics` (values and Jacobians of
per-interval power coefficients ``C[i, k, r]``, flattened as
``(i (order + 1) + k) n_out + r``), every continuous constraint of the paper's
kind is a constant linear map of that vector followed by bounds:

* :func:`bernstein_map`: the Bernstein coefficients (Eqs. 3-4) ``b[i, m, r]``
  of the interval polynomials on [0, h_i], same flattening (``m`` for ``k``),
  so min_m b ≤ y(τ) ≤ max_m b on the interval for the polynomial (Eq. 5);
* :func:`force_rows`: for one phase's closed-form map K (local forces
  F = K D2, Eqs. 9-15) the rows A (n_points (facets + 1), 6) with
  A D2 >= lb ⇔ every point's force is in the inscribed friction pyramid and
  F_n >= fmin (the conditions of :func:`repro.contact.continuous.hull_margins`
  with ``cone="pyramid", inner=True``, in the same order);
* :func:`interval_force_rows`: those rows applied to the Bernstein coefficients
  of D2 on every interval of every phase, as one sparse map of the Bernstein
  vector of [Γ ; D2]: by the vector convex-hull property (the force curve stays
  in the hull of its Bernstein control points, the pyramid is convex) the rows
  >= lb certify Eq. 8 with the pyramid on the whole interval — for the
  polynomial; the polynomial is the Taylor / Chebyshev approximation of the
  true forces, whose remainder is the evaluator's business (:mod:`repro.bounds`).

New for the 3D transcription (issue 9); the planar NLP builds its own rows.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import scipy.sparse as sps

from repro.bounds.bernstein import conversion_matrix
from repro.contact.cones import pyramid_facets
from repro.errors import InputError


def _edges(edges) -> np.ndarray:
    e = np.asarray(edges, dtype=float)
    if e.ndim != 1 or e.size < 2 or np.any(np.diff(e) <= 0) or not np.all(np.isfinite(e)):
        raise InputError("edges: expected strictly increasing finite times (N + 1,) [s]")
    return e


def _intervals(intervals, n: int) -> np.ndarray:
    idx = np.arange(n) if intervals is None else np.asarray(intervals, dtype=int).ravel()
    if idx.size and (idx.min() < 0 or idx.max() >= n or np.unique(idx).size != idx.size):
        raise InputError(f"intervals: distinct indices in [0, {n}) expected")
    return idx


def bernstein_map(edges, order: int, n_out: int, intervals: Sequence[int] | None = None
                  ) -> sps.csr_array:
    """Power -> Bernstein coefficients on the selected intervals.

    Args:
        edges: interval edges (N + 1,) [s]; local time τ ∈ [0, h_i].
        order: polynomial degree n.
        n_out: outputs per coefficient block.
        intervals: which intervals (default all), rows in that order.

    Returns:
        (len(intervals) (n + 1) n_out, N (n + 1) n_out) sparse matrix.
    """
    e = _edges(edges)
    N = e.size - 1
    idx = _intervals(intervals, N)
    n1 = int(order) + 1
    M = conversion_matrix(order, np.diff(e))  # (N, n+1, n+1): p = a @ M
    rows, cols, vals = [], [], []
    eye_r = np.arange(n_out)
    for a, i in enumerate(idx):
        for m in range(n1):
            for k in range(n1):
                if M[i, k, m] == 0.0:
                    continue
                rows.append((a * n1 + m) * n_out + eye_r)
                cols.append((i * n1 + k) * n_out + eye_r)
                vals.append(np.full(n_out, M[i, k, m]))
    shape = (idx.size * n1 * n_out, N * n1 * n_out)
    if not rows:
        return sps.csr_array(shape)
    return sps.csr_array((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))),
                         shape=shape)


def force_rows(K_local: np.ndarray, mu: float, fmin: float = 0.0, facets: int = 4
               ) -> tuple[np.ndarray, np.ndarray]:
    """Rows on D2 for one stance: inscribed-pyramid friction and unilaterality.

    Args:
        K_local: (3 n, 6) closed-form map to the local forces (t1, t2, n) of the n
            points [N per unit of D2] (:func:`repro.contact.closed_form_map`).
        mu: friction coefficient [-]; fmin: minimum normal force [N].
        facets: pyramid facets (inscribed, sound for the exact cone).

    Returns:
        (A (n (facets + 1), 6), lb): per point, ``facets`` rows c μ F_n − ν_j·F_t
        (lb 0) then one row F_n (lb fmin) [N].
    """
    K = np.asarray(K_local, dtype=float)
    if K.ndim != 2 or K.shape[1] != 6 or K.shape[0] % 3 or not np.all(np.isfinite(K)):
        raise InputError(f"K_local: expected finite (3n, 6), got {K.shape}")
    if not (np.isfinite(mu) and mu >= 0):
        raise InputError(f"mu: must be finite and >= 0, got {mu!r}")
    nrm, c = pyramid_facets(facets, inner=True)
    n = K.shape[0] // 3
    A, lb = [], []
    for j in range(n):
        t1, t2, fn = K[3 * j], K[3 * j + 1], K[3 * j + 2]
        for f in range(len(nrm)):
            A.append(c * mu * fn - (nrm[f, 0] * t1 + nrm[f, 1] * t2))
            lb.append(0.0)
        A.append(fn)
        lb.append(float(fmin))
    return np.array(A), np.array(lb)


def interval_force_rows(phases: Sequence[tuple[np.ndarray, Sequence[int]]], n_intervals: int,
                        order: int, n_act: int, mu: float, fmin: float = 0.0,
                        facets: int = 4) -> tuple[sps.csr_array, np.ndarray]:
    """Force rows on the Bernstein vector of [Γ ; D2] (layout of :func:`bernstein_map`
    over all intervals with n_out = n_act + 6).

    Args:
        phases: (K_local, intervals) per contact phase.
        n_intervals, order, n_act: sizes of the Bernstein vector.
        mu, fmin, facets: as in :func:`force_rows`.

    Returns:
        (A, lb) with A @ b >= lb; rows ordered by phase, interval, Bernstein index m,
        then :func:`force_rows`'s order [N].
    """
    n1, n_out = int(order) + 1, int(n_act) + 6
    rows, cols, vals, lbs = [], [], [], []
    r0 = 0
    seen = np.zeros(n_intervals, dtype=bool)
    for p, (K, ivs) in enumerate(phases):
        Ar, lb = force_rows(K, mu, fmin, facets)
        idx = _intervals(ivs, n_intervals)
        if np.any(seen[idx]):
            raise InputError(f"phases[{p}]: intervals overlap another phase")
        seen[idx] = True
        nr = Ar.shape[0]
        rr, cc = np.nonzero(Ar)
        for i in idx:
            for m in range(n1):
                base = (i * n1 + m) * n_out + n_act
                rows.append(r0 + rr)
                cols.append(base + cc)
                vals.append(Ar[rr, cc])
                lbs.append(lb)
                r0 += nr
    shape = (r0, n_intervals * n1 * n_out)
    if r0 == 0:
        return sps.csr_array(shape), np.zeros(0)
    A = sps.csr_array((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))),
                      shape=shape)
    return A, np.concatenate(lbs)


__all__ = ["bernstein_map", "force_rows", "interval_force_rows"]
