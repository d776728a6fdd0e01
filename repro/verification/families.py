"""The verified families: one dense check and one certificate each.

Every family has an excess e(t) (e <= 0 inside the limit, units of
:data:`repro.trajectory.tolerances.UNITS`) and a tolerance; it passes when e <= tolerance
on the dense samples and its certificate is not ``violated``.  The certificate decides,
for every t of [0, T], ``e(t) <= tolerance``:

=============== ======================================= =====================================
family          excess e(t)                             certificate
=============== ======================================= =====================================
position        max(q − q_max, q_min − q) per joint     exact range of the cubic per knot
                                                        span (:meth:`PiecewisePolynomial
                                                        .ranges`: attained extrema, rigorous
                                                        enclosure within ulps)
velocity        |q̇| − q̇_max                            the same on the derivative spline
torque          |Γ| − Γ_max                             :func:`repro.bounds.certify` on Γ(t)
unilaterality   fmin − F_n per active point             certify of the rows of
friction        |F_t| − μ F_n (exact cone)              :meth:`MotionFunctions.contact_rows`
                                                        per phase (smooth cone form)
drift           |r| per minimal coordinate [m]          certify of the drift rows per phase
collision       −d per sphere pair                      certify of the sphere distances
environment     margin − d per sphere × obstacle        planes, spheres: certify of the
                (box: d the exact Euclidean signed      distances; boxes: the best of the
                distance of the centre, minus r)        supporting-plane lower bounds per
                                                        bisected interval (below)
=============== ======================================= =====================================

Boxes.  The dense check uses the exact Euclidean signed distance of the sphere centre
c(t) (Pinocchio frame placements) to the box, minus the radius
(:func:`repro.dynamics.obstacles.signed_distance`; negative inside).  This distance is
continuous, not smooth, so it is never enclosed itself: for every unit direction n the
box lies in the half-space {x : n·x <= h_B(n)} (h_B its support function), so

    d_B(c) − r >= g_n(c) = n·c − h_B(n) − r        for every n,

and on an interval J, ``inf_J (d_B − r) >= max_n lo(g_n, J)`` with lo the Taylor-model
lower bound of the (linear in c, hence smooth) row g_n over J.  The 26 directions of
:meth:`repro.dynamics.obstacles.Box.halfspaces` (6 faces, 12 edge bisectors, 8 corner
diagonals; 8 for a planar robot) are tried; a row is proved on J when the best reaches
margin − tol, else J is halved (each half picks its own plane) up to the bisection
depth.  A row still open is ``violated`` when a dense sample or the float exact distance
at an open final sub-interval's midpoint is beyond the tolerance (a float evaluation,
not an interval one), ``undecided`` otherwise.  The directions n and offsets h_B(n)
are floats (unit length and support value within a few ulps, ~1e-16 m at these sizes,
far below the 1e-6 m tolerance; not enclosed).  The plane rows are tight for the best
face where the nearest box point lies inside a face (and inside the box), within a
factor cos 22.5° near an edge: a sphere grazing an edge or a corner within a few
percent of its clearance stays undecided rather than being proved.

Certificate verdicts: ``proved`` (e <= tolerance for every t: a guarantee, rounding
included, for the piecewise-polynomial trajectory), ``violated`` (a time where
e > tolerance is proved, reported with its value), ``undecided`` (neither after the
bisection budget), ``not run``.  ``margin`` is the certified worst margin
``tolerance − sup e`` (>= 0 when proved; a rigorous lower bound; NaN when unknown).
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import pandas as pd

from repro.trajectory.tolerances import UNITS

__all__ = ["Certificate", "FAMILY_CHECKS", "FamilyResult", "applicable", "run_family"]


@dataclass
class Certificate:
    """The certificate of one family over [0, T].

    Attributes:
        status: ``proved`` / ``violated`` / ``undecided`` / ``not run``.
        margin: certified worst margin tolerance − sup e (family units; NaN if unknown).
        worst_time: [s] where a violation is proved (or the worst point), NaN if none.
        worst_value: the excess e there (family units).
        where: the output there (joint, contact point, row, pair).
        counts: rows per verdict (certify rows or spline spans × outputs).
        table: the certify rows (None for the exact-range families).
        time_s: seconds spent.
        note: how it was obtained.
    """

    status: str = "not run"
    margin: float = float("nan")
    worst_time: float = float("nan")
    worst_value: float = float("nan")
    where: str = ""
    counts: dict[str, int] = field(default_factory=dict)
    table: pd.DataFrame | None = None
    time_s: float = 0.0
    note: str = ""

    def text(self, unit: str) -> str:
        """``proved`` | ``violated at t = … s (…): +… unit`` | ``undecided`` | ``not run``."""
        if self.status == "violated":
            return (f"violated at t = {self.worst_time:.4f} s ({self.where}): excess "
                    f"{self.worst_value:+.3g} {unit}")
        return self.status


@dataclass
class FamilyResult:
    """One row of the verification table.

    Attributes:
        family, unit, tolerance: the family, its unit and tolerance.
        limit: what the limit is (text).
        rows: number of outputs checked (joints, points, rows, pairs).
        dense_max: max excess over the dense samples (−inf: nothing to check).
        dense_time, dense_where: where it is reached.
        certificate: :class:`Certificate`.
        time_dense: seconds for the dense check.
    """

    family: str
    unit: str
    tolerance: float
    limit: str
    rows: int
    dense_max: float
    dense_time: float
    dense_where: str
    certificate: Certificate
    time_dense: float = 0.0

    @property
    def dense_ok(self) -> bool:
        """Within tolerance on the dense samples."""
        return bool(self.dense_max <= self.tolerance)

    @property
    def passed(self) -> bool:
        """Within tolerance on the samples and certificate not violated."""
        return self.dense_ok and self.certificate.status != "violated"

    @property
    def reason(self) -> str:
        """Why it fails ('' if it passes)."""
        out = []
        if not self.dense_ok:
            out.append(f"dense max excess {self.dense_max:.3g} {self.unit} at t = "
                       f"{self.dense_time:.4f} s ({self.dense_where}) > tolerance "
                       f"{self.tolerance:.3g}")
        if self.certificate.status == "violated":
            out.append("certificate " + self.certificate.text(self.unit))
        return "; ".join(out)

    def to_dict(self) -> dict[str, Any]:
        """The row as plain numbers (None for NaN)."""
        c = self.certificate
        return {"family": self.family, "unit": self.unit, "tolerance": self.tolerance,
                "limit": self.limit, "rows": self.rows,
                "verdict": "pass" if self.passed else "fail",
                "dense_max_excess": _f(self.dense_max), "dense_time_s": _f(self.dense_time),
                "dense_where": self.dense_where, "certificate": c.status,
                "certified_margin": _f(c.margin), "violation_time_s": _f(c.worst_time),
                "violation_value": _f(c.worst_value), "violation_where": c.where,
                "certificate_counts": dict(c.counts), "certificate_note": c.note,
                "time_dense_s": self.time_dense, "time_certificate_s": c.time_s}


def _f(x: float) -> float | None:
    x = float(x)
    return x if np.isfinite(x) else (None if np.isnan(x) else x)


# --------------------------------------------------------------------------- helpers
def _argmax(E: np.ndarray, t: np.ndarray, labels: list[str]) -> tuple[float, float, str]:
    if E.size == 0:
        return -np.inf, float("nan"), ""
    i, j = np.unravel_index(int(np.nanargmax(E)), E.shape)
    return float(E[i, j]), float(t[i]), labels[j]


def _summarise(df: pd.DataFrame, label: Callable[[Any], str], excess: Callable[[Any], float]
               ) -> Certificate:
    """A family certificate from certify rows.

    A family certificate from certify rows (one or several tables concatenated):
    counts, status, and for a violated family the proved violation with the largest
    excess (``excess(row)`` at the row's worst point, ``label(row)`` its output).
    """
    counts = {v: int((df["verdict"] == v).sum()) for v in ("proved", "violated", "undecided")}
    status = "proved" if counts["proved"] == len(df) else (
        "violated" if counts["violated"] else "undecided")
    c = Certificate(status=status, counts=counts, table=df)
    if status == "violated":
        bad = list(df[df["verdict"] == "violated"].itertuples())
        vals = np.array([excess(r) for r in bad])
        k = int(np.argmax(vals))
        c.worst_time, c.worst_value, c.where = float(bad[k].worst_time), float(vals[k]), \
            label(bad[k])
    return c


# --------------------------------------------------------------------------- positions
def _spline_family(mf: Any, s: Any, derivative: int, tol: float, lim: Any,
                   certify: bool) -> FamilyResult:
    robot = mf.robot
    nb = mf.n_base
    names = list(robot.joint_names)
    fam = "position" if derivative == 0 else "velocity"
    t0 = time.perf_counter()
    if derivative == 0:
        lo, hi = np.asarray(lim["lower"], float), np.asarray(lim["upper"], float)
        X = s.q[:, nb:]
        E = np.maximum(X - hi, lo - X)
        limit = "q_min <= q <= q_max"
    else:
        vmax = np.asarray(lim["velocity"], float)
        lo, hi = -vmax, vmax
        X = s.v[:, nb:]
        E = np.abs(X) - vmax
        limit = "|q̇| <= q̇_max"
    dmax, dt, dw = _argmax(E, s.t, names)
    td = time.perf_counter() - t0
    cert = Certificate(note="not run")
    if certify:
        t1 = time.perf_counter()
        R = mf.spline.ranges(derivative)
        elo, ehi = R.enclosure_lo[:, nb:], R.enclosure_hi[:, nb:]
        sup = np.maximum(ehi - hi, lo - elo)  # rigorous sup e per (span, joint)
        att_hi, att_lo = R.hi[:, nb:] - hi, lo - R.lo[:, nb:]
        att = np.maximum(att_hi, att_lo)
        proved = sup <= tol
        violated = np.zeros_like(proved)
        if np.any(att > tol):
            # prove the violation at the attained point by interval evaluation there
            piece = mf.spline.pieces[derivative]
            for i, j in np.argwhere(att > tol):
                tt = R.t_hi[i, nb + j] if att_hi[i, j] >= att_lo[i, j] else R.t_lo[i, nb + j]
                violated[i, j] = _proved_outside(piece, float(tt), i, nb + j, lo[j] - tol,
                                                 hi[j] + tol)
        counts = {"proved": int(proved.sum()), "violated": int(violated.sum()),
                  "undecided": int((~proved & ~violated).sum())}
        status = "proved" if proved.all() else ("violated" if violated.any() else "undecided")
        cert = Certificate(status=status, margin=float(tol - sup.max()), counts=counts,
                           note=f"exact range of the degree-"
                           f"{mf.spline.spline.degree - derivative} polynomial per knot span "
                           "(roots of its derivative; interval mean-value enclosure)")
        if status == "violated":
            a = np.where(violated, att, -np.inf)
            i, j = np.unravel_index(int(np.argmax(a)), a.shape)
            tt = R.t_hi[i, nb + j] if att_hi[i, j] >= att_lo[i, j] else R.t_lo[i, nb + j]
            cert.worst_time, cert.worst_value, cert.where = float(tt), float(a[i, j]), names[j]
        cert.time_s = time.perf_counter() - t1
    return FamilyResult(fam, UNITS[fam], tol, limit, len(names), dmax, dt, dw, cert, td)


def _proved_outside(piece: Any, t: float, span: int, col: int, lo: float, hi: float) -> bool:
    """p(t) proved outside [lo, hi] (interval Horner at the float time t on its span)."""
    from repro.scalars.intervals import Interval

    C = piece.C[span][:, col]
    tau = Interval(np.array([t])) - Interval(np.array([piece.partition.edges[span]]))
    v = Interval(np.array([C[-1]]))
    for j in range(C.size - 2, -1, -1):
        v = v * tau + Interval(np.array([C[j]]))
    return bool(v.lo[0] > hi or v.hi[0] < lo)


# --------------------------------------------------------------------------- torques
def _torque(mf: Any, s: Any, tol: float, lim: Any, certify: bool, order: int,
            depth: int) -> FamilyResult:
    from repro.bounds import certify as run

    names = list(mf.robot.joint_names)
    tau = np.asarray(lim["torque"], float)
    t0 = time.perf_counter()
    E = np.abs(s.gamma) - tau
    dmax, dt, dw = _argmax(E, s.t, names)
    td = time.perf_counter() - t0
    cert = Certificate(note="not run")
    if certify:
        t1 = time.perf_counter()
        df = run(mf.torques, mf.partition.edges, -(tau + tol), tau + tol, order=order,
                 max_depth=depth)
        cert = _summarise(df, lambda r: names[int(r.dim)],
                          lambda r: abs(r.worst_value) - tau[int(r.dim)])
        cert.margin = float(df["margin"].min())
        cert.note = (f"repro.bounds.certify (Taylor models order {order}, <= {depth} "
                     f"bisections) on {len(mf.partition)} intervals")
        cert.time_s = time.perf_counter() - t1
    return FamilyResult("torque", UNITS["torque"], tol, "|Γ| <= Γ_max", len(names), dmax, dt,
                        dw, cert, td)


# --------------------------------------------------------------------------- contacts
def _contact_samples(mf: Any, s: Any) -> tuple[np.ndarray, np.ndarray]:
    """(fmin − F_n, |F_t| − μ F_n) per sample and point (−inf where inactive) [N]."""
    st = mf.stance
    fn = s.local[..., 2]
    ft = np.linalg.norm(s.local[..., :2], axis=-1)
    act = s.active
    uni = np.where(act, st.fmin - fn, -np.inf)
    fri = np.where(act, ft - st.mu * fn, -np.inf)
    return uni, fri


def _contacts(mf: Any, s: Any, tols: Any, certify: bool, order: int, depth: int
              ) -> tuple[FamilyResult, FamilyResult]:
    from repro.bounds import certify as run

    st = mf.stance
    t0 = time.perf_counter()
    uni, fri = _contact_samples(mf, s)
    names = list(st.point_names)
    du = _argmax(uni, s.t, names)
    dfr = _argmax(fri, s.t, names)
    td = time.perf_counter() - t0
    n_rows = int(st.active.any(axis=0).sum())
    cu, cf = Certificate(note="not run"), Certificate(note="not run")
    if certify and st.n_points:
        t1 = time.perf_counter()
        tu, tf = tols.unilaterality, tols.friction
        # one certificate call over the whole motion (rows of points out of contact at a
        # time are 1 there); the rows of (interval, point) pairs without contact dropped
        ids = mf.contact_points()
        df = run(mf.contact_rows(None, tu, tf), mf.partition.edges, 0.0, None, order=order,
                 max_depth=depth)
        df["phase"] = st.phase_at(df["t_start"].to_numpy())
        df["point"] = [ids[int(d) // 3] for d in df["dim"]]
        df["row"] = [("unilaterality", "friction_sign", "friction")[int(d) % 3]
                     for d in df["dim"]]
        df = df[st.active[df["phase"].to_numpy(), df["point"].to_numpy()]].reset_index(
            drop=True)
        elapsed = time.perf_counter() - t1

        def excess(r: Any) -> float:
            F = mf.forces(np.array([r.worst_time]), int(r.phase))[0, int(r.point)]
            if r.row == "unilaterality":
                return float(st.fmin - F[2])
            return float(np.linalg.norm(F[:2]) - st.mu * F[2])

        du_tab = df[df["row"] == "unilaterality"].copy()
        df_tab = df[df["row"] != "unilaterality"].copy()
        cu = _summarise(du_tab, lambda r: names[int(r.point)], excess)
        cu.margin = float(du_tab["lower_bound"].min())
        # friction: (μF_n + tol)² − |F_t|² >= g_lo >= 0 and a = μF_n + tol <= a_hi give
        # (μF_n + tol) − |F_t| >= g_lo / (2 a_hi) [N] (a rigorous margin in newtons)
        g = df_tab[df_tab["row"] == "friction"].reset_index(drop=True)
        a = df_tab[df_tab["row"] == "friction_sign"].reset_index(drop=True)
        cf = _summarise(df_tab, lambda r: names[int(r.point)], excess)
        with np.errstate(divide="ignore", invalid="ignore"):
            mN = np.where((g["lower_bound"] >= 0) & (a["lower_bound"] > 0),
                          g["lower_bound"] / (2.0 * a["upper_bound"]), np.nan)
        cf.margin = float(np.nanmin(mN)) if np.all(np.isfinite(mN)) else float("nan")
        note = (f"repro.bounds.certify (order {order}, <= {depth} bisections) of F_n − fmin + "
                "tol and the smooth exact cone (μF_n + tol)² − |F_t|² >= 0 at every point in "
                "contact")
        cu.note = cf.note = note
        cu.time_s = cf.time_s = 0.5 * elapsed
    limit_u = f"F_n >= fmin = {st.fmin:g} N"
    limit_f = f"|F_t| <= μ F_n, μ = {st.mu:g} (exact cone)"
    return (FamilyResult("unilaterality", "N", tols.unilaterality, limit_u, n_rows, *du, cu,
                         0.5 * td),
            FamilyResult("friction", "N", tols.friction, limit_f, n_rows, *dfr, cf, 0.5 * td))


# --------------------------------------------------------------------------- drift
def _drift(mf: Any, s: Any, tol: float, certify: bool, order: int, depth: int
           ) -> FamilyResult:
    from repro.bounds import certify as run

    st = mf.stance
    t0 = time.perf_counter()
    best = (-np.inf, float("nan"), "")
    n_rows = 0
    for d in s.drift_rows:
        b = _argmax(np.abs(d.values), s.t[d.index], d.labels)
        n_rows = max(n_rows, len(d.labels))
        if b[0] > best[0]:
            best = b
    td = time.perf_counter() - t0
    cert = Certificate(note="not run")
    if certify and any(st.poses):
        t1 = time.perf_counter()
        tabs, labels_all = [], []
        for k in range(st.n_phases):
            if not st.poses[k]:
                continue
            labels = [r for cp in st.poses[k] for r in cp.rows]
            part = mf.partition.within(st.starts[k], st.ends[k])
            df = run(lambda t, k=k: mf.drift(t, k), part.edges, -tol, tol, order=order,
                     max_depth=depth)
            df["phase"] = k
            df["label"] = [labels[int(d)] for d in df["dim"]]
            tabs.append(df)
            labels_all += labels
        df = pd.concat(tabs, ignore_index=True)
        cert = _summarise(df, lambda r: str(r.label), lambda r: abs(float(r.worst_value)))
        cert.margin = float(df["margin"].min())
        cert.note = (f"repro.bounds.certify (order {order}, <= {depth} bisections) per phase "
                     "of the minimal contact coordinates")
        cert.time_s = time.perf_counter() - t1
    return FamilyResult("drift", "m", tol, "|r| <= ε (contact held; minimal coordinates)",
                        n_rows, best[0], best[1], best[2], cert, td)


# --------------------------------------------------------------------------- distances
def _staged(make_f: Callable[[list[int] | None], Callable], n: int, edges: np.ndarray,
            lower: Any, upper: Any, order: int, depth: int) -> pd.DataFrame:
    """Certify n rows in two stages (screen, then bisect the open rows).

    :func:`repro.bounds.certify` of n rows in two stages: every row without bisection,
    then only the rows still open with ``depth`` bisections (``make_f(rows)`` evaluates
    those rows only; ``make_f(None)`` all).  Same verdicts as one call, far fewer row
    evaluations when few rows are close to their limits.
    """
    from repro.bounds import certify as run

    def pick(x: Any, rows: list[int]) -> Any:
        return None if x is None else np.broadcast_to(np.asarray(x, dtype=float), (n,))[rows]

    df = run(make_f(None), edges, lower, upper, order=order, max_depth=0)
    open_dims = sorted({int(d) for d in df.loc[df["verdict"] != "proved", "dim"]})
    if not open_dims or depth == 0:
        return df
    sub = run(make_f(open_dims), edges, pick(lower, open_dims), pick(upper, open_dims),
              order=order, max_depth=depth)
    sub["dim"] = [open_dims[int(d)] for d in sub["dim"]]
    keep = df[~df["dim"].isin(open_dims)]
    out = pd.concat([keep, sub], ignore_index=True).sort_values(["interval", "dim"])
    return out.reset_index(drop=True)


def _distance_family(mf: Any, s: Any, name: str, tol: float, certify: bool, order: int,
                     depth: int) -> FamilyResult:
    from repro.bounds import certify as run

    t0 = time.perf_counter()
    if name == "collision":
        D, labels, margins = s.distances, s.pair_labels, np.zeros(len(s.pair_labels))
        limit = "sphere pairs apart (d >= 0)"
    else:
        D, labels = s.environment, s.environment_labels
        margins = np.array([m for _, _, _, m in mf.environment_rows()])
        limit = "spheres clear of the obstacles (d >= margin)"
    E = margins[None, :] - D
    dmax, dt, dw = _argmax(E, s.t, labels)
    td = time.perf_counter() - t0
    cert = Certificate(note="not run")
    if certify:
        t1 = time.perf_counter()
        if name == "collision":
            # squared form ‖Δc‖² − (R − tol)² >= 0 (no square root), staged bisection
            R = np.array([p.radius_a + p.radius_b for p in mf.pairs]) - tol
            df = _staged(lambda rows: mf.distance_rows(tol, rows), len(R),
                         mf.partition.edges, 0.0, None, order, depth)

            def excess(r: Any) -> float:
                return float(-mf.distances(np.array([r.worst_time]))[0, int(r.dim)])

            cert = _summarise(df, lambda r: labels[int(r.dim)], excess)
            g_lo, g_hi = df["lower_bound"].to_numpy(), df["upper_bound"].to_numpy()
            Rr = R[df["dim"].to_numpy().astype(int)]
            with np.errstate(invalid="ignore"):
                mm = np.where(g_lo >= 0, g_lo / (np.sqrt(np.maximum(g_hi, 0) + Rr ** 2) + Rr),
                              np.nan)
            cert.margin = float(np.min(mm)) if np.all(np.isfinite(mm)) else float("nan")
            cert.note = (f"repro.bounds.certify (order {order}, <= {depth} bisections) of "
                         "‖c_a − c_b‖² − (r_a + r_b − tol)² >= 0, margin converted to m")
        else:
            boxes = mf.environment_box_rows()
            smooth = [i for i in range(len(labels)) if i not in set(boxes)]
            tabs = []
            if smooth:
                df = run(lambda t: mf.environment_distances(t, smooth), mf.partition.edges,
                         margins[smooth] - tol, None, order=order, max_depth=depth)
                df["dim"] = [smooth[int(d)] for d in df["dim"]]
                tabs.append(df)
            if boxes:
                tabs.append(_box_certificate(mf, s, boxes, margins, tol, order, depth))
            df = pd.concat(tabs, ignore_index=True)
            cert = _summarise(df, lambda r: labels[int(r.dim)],
                              lambda r: float(margins[int(r.dim)] - r.worst_value))
            cert.margin = float(df["margin"].min())
            cert.note = f"repro.bounds.certify (order {order}, <= {depth} bisections)"
            if boxes:
                cert.note += (f"; boxes: best of {mf.environment_plane_rows(boxes[:1])[1]} "
                              "supporting planes per (sub-)interval, Taylor-model "
                              "enclosures, bisected where undecided")
        cert.time_s = time.perf_counter() - t1
    return FamilyResult(name, "m", tol, limit, len(labels), dmax, dt, dw, cert, td)


def _box_certificate(mf: Any, s: Any, rows: list[int], margins: np.ndarray, tol: float,
                     order: int, depth: int) -> pd.DataFrame:
    """Certificate of sphere–box rows: d_B(c(t)) − r >= margin − tol on every interval.

    On each sub-interval J the Taylor-model enclosure (:func:`repro.bounds.enclosure.
    enclose`, order ``order``) of every supporting-plane row g_n(t) = n·c(t) − h_B(n) − r
    (:meth:`MotionFunctions.environment_plane_rows`) gives lo_n(J) <= inf_J g_n, and as
    d_B(c) − r >= g_n(c) for every n (the box lies in n·x <= h_B(n)),

        inf_J (d_B(c) − r) >= max_n lo_n(J).

    A row is proved on J when max_n lo_n(J) >= margin − tol; otherwise J is halved (up to
    ``depth`` times; each half picks its own best plane).  A row still open is
    ``violated`` when a dense sample (Pinocchio placements, exact distance) or the float
    exact distance at the midpoint of an open final sub-interval exceeds the tolerance
    (margin − d > tol, a float evaluation, not an interval one), ``undecided`` otherwise.

    Returns:
        certify-like rows (interval, t_start, t_end, dim = environment row, verdict,
        lower_bound = min over the final sub-intervals of max_n lo_n (a rigorous lower
        bound of the distance), upper_bound NaN, margin = lower_bound − (margin − tol),
        worst_time, worst_value = the distance there [m], depth).
    """
    from repro.bounds.enclosure import enclose

    edges = mf.partition.edges
    n_int, nb = len(edges) - 1, len(rows)
    L = margins[rows] - tol
    lb = np.full((n_int, nb), np.inf)
    used = np.zeros((n_int, nb), dtype=int)
    a, b, par = edges[:-1].copy(), edges[1:].copy(), np.arange(n_int)
    open_ = np.ones((n_int, nb), dtype=bool)
    final_mid: list[tuple[int, int, float]] = []  # (interval, row, t) of open final leaves
    for level in range(depth + 1):
        keep = open_.any(axis=1)
        a, b, par, open_ = a[keep], b[keep], par[keep], open_[keep]
        if not a.size:
            break
        cols = np.flatnonzero(open_.any(axis=0))
        f, K = mf.environment_plane_rows([rows[j] for j in cols])
        enc = enclose(f, a, b, order, "mid")
        lo = np.where(enc.defined[:, None], enc.total.lo, -np.inf).reshape(
            a.size, cols.size, K)
        best = np.full(open_.shape, -np.inf)
        best[:, cols] = np.nan_to_num(lo, nan=-np.inf).max(axis=2)
        proved = open_ & (best >= L[None, :])
        last = level == depth or 2 * a.size > 100_000  # (a leaf cap, as certify's)
        rec = proved | (open_ & last)
        i, j = np.nonzero(rec)
        np.minimum.at(lb, (par[i], j), best[i, j])
        np.maximum.at(used, (par[i], j), level)
        open_ = open_ & ~proved
        if last:
            final_mid += [(int(par[i]), int(j), 0.5 * (a[i] + b[i])) for i, j in
                          np.argwhere(open_)]
            break
        m = 0.5 * (a + b)
        a, b = np.concatenate([a, m]), np.concatenate([m, b])
        par, open_ = np.concatenate([par, par]), np.concatenate([open_, open_])
    undecided = ~(lb >= L[None, :])
    # violations: dense samples, then the exact float distance at the open leaves' midpoints
    wt = np.full((n_int, nb), np.nan)
    wv = np.full((n_int, nb), np.nan)
    ex = np.full((n_int, nb), -np.inf)
    k = np.clip(np.searchsorted(edges, s.t, side="right") - 1, 0, n_int - 1)
    D = s.environment[:, rows]
    for j in range(nb):
        e = margins[rows[j]] - D[:, j]
        for i in np.unique(k[undecided[k, j]]):
            sel = np.flatnonzero(k == i)
            q = sel[int(np.argmax(e[sel]))]
            if e[q] > ex[i, j]:
                ex[i, j], wt[i, j], wv[i, j] = e[q], s.t[q], D[q, j]
    if final_mid:
        ti = np.array([t for _, _, t in final_mid])
        dd = mf.environment_distances(ti, rows)
        for n_, (i, j, t) in enumerate(final_mid):
            e = margins[rows[j]] - dd[n_, j]
            if e > ex[i, j]:
                ex[i, j], wt[i, j], wv[i, j] = e, t, dd[n_, j]
    viol = undecided & (ex > tol)
    verdict = np.where(viol, "violated", np.where(undecided, "undecided", "proved"))
    ii, jj = np.meshgrid(np.arange(n_int), np.arange(nb), indexing="ij")
    return pd.DataFrame({
        "interval": ii.ravel(), "t_start": edges[:-1][ii.ravel()],
        "t_end": edges[1:][ii.ravel()], "dim": np.asarray(rows)[jj.ravel()],
        "verdict": verdict.ravel(), "lower_bound": lb.ravel(), "upper_bound": np.nan,
        "lower": L[jj.ravel()], "upper": np.nan, "margin": (lb - L[None, :]).ravel(),
        "worst_time": wt.ravel(), "worst_value": wv.ravel(),
        "worst_excess": (ex - tol).ravel(), "depth": used.ravel()})


# --------------------------------------------------------------------------- registry
def applicable(mf: Any) -> list[str]:
    """The families that apply to a motion.

    The families of a motion (contact families only with contacts, collision only
    with sphere pairs, environment only with obstacles: planes, spheres, boxes).
    """
    fams = ["position", "velocity", "torque"]
    if mf.stance.n_points and mf.base != "fixed":
        fams += ["unilaterality", "friction", "drift"]
    if mf.pairs:
        fams.append("collision")
    if mf.environment_rows():
        fams.append("environment")
    return fams


#: family -> how it is checked (one line each; the code is :func:`run_family`).
FAMILY_CHECKS = {
    "position": "exact per-span range of q (B-spline), Pinocchio-free",
    "velocity": "exact per-span range of q̇",
    "torque": "dense Pinocchio Γ; certify of the generic Γ(t)",
    "unilaterality": "dense F_n; certify per phase",
    "friction": "dense |F_t| − μF_n; certify per phase (smooth exact cone)",
    "drift": "dense minimal coordinates (Pinocchio placements); certify per phase",
    "collision": "dense sphere distances (Pinocchio placements); certify",
    "environment": "dense exact obstacle distances; certify (boxes: supporting planes)",
}


def run_family(name: str, mf: Any, s: Any, tols: Any, limits: dict[str, Any],
               certify: bool, order: int, depth: int,
               cache: dict[str, Any]) -> FamilyResult:
    """Dense check and certificate of one family (``cache`` shares the contact pair)."""
    if name in ("position", "velocity"):
        return _spline_family(mf, s, 0 if name == "position" else 1, tols[name], limits,
                              certify)
    if name == "torque":
        return _torque(mf, s, tols.torque, limits, certify, order, depth)
    if name in ("unilaterality", "friction"):
        if "contacts" not in cache:
            cache["contacts"] = _contacts(mf, s, tols, certify, order, depth)
        return cache["contacts"][0 if name == "unilaterality" else 1]
    if name == "drift":
        return _drift(mf, s, tols.drift, certify, order, depth)
    return _distance_family(mf, s, name, tols[name], certify, order, depth)
