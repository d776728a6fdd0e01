"""Balance diagnostics of a motion at its dense samples.

Balance diagnostics of a motion at its dense samples (beside the families of the
verdict, which they complement).

* **SOCP balance check** (:func:`socp_check`): at each ``every``-th sample, does *any*
  force inside the exact Coulomb cones (F_n >= 0) balance D2?
  (:class:`repro.contact.ContactSOCP`, Clarabel; planar contacts as their 3D twins,
  :func:`repro.contact.planar_to_3d`).  Infeasible samples mean that no contact force
  at all could hold the motion there — the closed-form forces then necessarily violate
  friction or unilaterality, so the check explains such failures, it does not add one;
* **centre-of-pressure margin** (:func:`cop_margins`) of every flat contact under the
  motion's normal forces: signed distance of the CoP to the boundary of the support
  polygon (the convex hull of the contact's points in its plane; planar: the segment),
  positive inside, −inf when the total normal force is <= 0 [m].  With F_n >= fmin > 0
  at every point the CoP is inside, so this too is implied by unilaterality;
* the **centroidal cross-check**: D2 from the base rows of ``pin.rnea`` against D2 from
  the centroidal momentum rate (two Pinocchio routes; they must agree to rounding).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from repro.errors import InfeasibleContactError, SolverError
from repro.units import GRAVITY

__all__ = ["cop_margins", "polygon_margin", "socp_check"]


def _polygon(points2: np.ndarray) -> np.ndarray:
    """Vertices (k, 2) of the convex hull of 2D points, counter-clockwise."""
    from scipy.spatial import ConvexHull

    hull = ConvexHull(points2)
    return points2[hull.vertices]  # scipy: counter-clockwise for 2D


def polygon_margin(poly: np.ndarray, x: np.ndarray) -> np.ndarray:
    """Signed distance [m] of points to the boundary of a convex polygon.

    Signed distance [m] of points x (m, 2) to the boundary of a convex polygon
    (k, 2, counter-clockwise): positive inside, negative outside.
    """
    a = poly
    b = np.roll(poly, -1, axis=0)
    e = b - a
    L = np.linalg.norm(e, axis=1)
    nrm = np.stack([-e[:, 1], e[:, 0]], axis=1) / L[:, None]  # inward normals (CCW)
    rel = x[:, None, :] - a[None]
    sd = np.einsum("mka,ka->mk", rel, nrm)
    inside = np.all(sd >= 0, axis=1)
    s = np.clip(np.einsum("mka,ka->mk", rel, e) / L ** 2, 0.0, 1.0)
    dseg = np.linalg.norm(rel - s[..., None] * e[None], axis=2).min(axis=1)
    return np.where(inside, sd.min(axis=1), -dseg)


def cop_margins(st: Any, s: Any) -> dict[str, float]:
    """Min CoP margin [m] of every flat contact over the samples (module docstring)."""
    cop: dict[str, float] = {}
    for k, fl in enumerate(st.flat):
        rows = s.phase == k
        if not rows.any():
            continue
        for key, ids in fl:
            A = st.R[k, ids[0]]
            fn = s.local[rows][:, ids, 2]
            tot = fn.sum(axis=1)
            ok = tot > 0
            m_ = np.full(tot.shape, -np.inf)
            if st.base == "planar":
                sc = st.targets[k, ids] @ A[:, 0]  # along the tangent
                if ok.any():
                    c = (fn[ok] @ sc) / tot[ok]
                    m_[ok] = np.minimum(c - sc.min(), sc.max() - c)
            else:
                X = st.targets[k, ids] @ A[:, :2]  # (k, 2) in the contact plane (t1, t2)
                if ok.any():
                    c = (fn[ok] @ X) / tot[ok, None]
                    m_[ok] = polygon_margin(_polygon(X), c)
            cop[key] = float(min(cop.get(key, np.inf), m_.min()))
    return cop


def socp_check(st: Any, s: Any, mass: float, every: int = 1
               ) -> tuple[dict[str, int], np.ndarray, np.ndarray]:
    """SOCP feasibility (exact cones, F_n >= 0) of D2 at every ``every``-th sample.

    Returns:
        (counts {samples, feasible, infeasible, failed}, indices of the checked samples,
        their SOCP local forces (k, n_pts, 3) [N]: 0 for inactive points, NaN where
        infeasible or failed).
    """
    from repro.contact import ContactSOCP, planar_to_3d

    socps: dict[int, Any] = {}
    counts = {"samples": 0, "feasible": 0, "infeasible": 0, "failed": 0}
    idx = np.arange(0, len(s.t), every)
    out = np.zeros((len(idx), st.n_points, 3))
    if s.wrench is None:
        return counts, idx[:0], out[:0]
    for a, i in enumerate(idx):
        k = int(s.phase[i])
        if k not in socps:
            cs = [planar_to_3d(c) for c in st.contacts[k]] if st.base == "planar" else \
                st.contacts[k]
            socps[k] = ContactSOCP(cs, solver="clarabel-native", fmin=0.0,
                                   weight=mass * GRAVITY)
        counts["samples"] += 1
        try:
            sol = socps[k].solve(s.wrench[i])
        except InfeasibleContactError:
            counts["infeasible"] += 1
            out[a] = np.nan
            continue
        except SolverError:
            counts["failed"] += 1
            out[a] = np.nan
            continue
        counts["feasible"] += 1
        out[a, st.order[k]] = sol.forces
    return counts, idx, out
