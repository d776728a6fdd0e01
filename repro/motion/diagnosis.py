"""Why a motion solve failed: the elastic problem and the key-posture checks.

A failed IPOPT run (``Infeasible_Problem_Detected``, ``Maximum_Iterations_Exceeded``,
...) says nothing about *which* limit cannot be met, nor whether the problem is
infeasible or the solver lost its way.  This module answers both.

**The elastic problem** (:class:`ElasticTranscription`, a variant of a
:class:`repro.motion.transcription.Transcription`, not a copy: it evaluates the same rows
and adds slack variables and rows of its own).  The rows of every family are split into
*groups* — one per (family, slot, output, kind): an interval (or a sample of ``grid``, a
control point of the velocity rows), a joint / contact point / sphere pair / pose row,
and for the force rows ``friction`` (the cone facets) or ``normal`` (F_n >= fmin) — and
each group g gets one slack s_g >= 0 (scaled row units) that relaxes all its rows:

    min_{x, s}  Σ_g s_g + w_c C(x) / c_ref
    s.t.        lb_r - s_g(r) <= g_r(x) <= ub_r + s_g(r)      (every row r)

(a two-sided row becomes two rows, one per side; ``w_c`` = :data:`COST_WEIGHT` keeps
the cost as a tie-break only).  Started at the failed run's start with each slack at its
group's violation there, the elastic problem is feasible from the first iterate, so
IPOPT cannot report it infeasible: it returns the least (ℓ1 over groups, ℓ∞ within a
group) violation it finds, locally, from that start.  Each group's violation is
converted to physical units (:meth:`repro.motion.families.RowFamily.physical_scale`):
"the problem needs 11 N more friction on hands[0] in [1.0, 1.4] s".

* every slack ~0 (<= :data:`ZERO_SLACK`, the NLP's constraint tolerance): the elastic
  iterate satisfies the original rows — the problem is feasible from there and the
  direct solve lost its way (the outer loop warm-starts it, :mod:`repro.motion.solve`);
* otherwise the problem *looks* infeasible near this start, and the groups with
  slack say by how much and where.  This is a local statement (a nonconvex problem),
  not a proof; the robustness study (:mod:`repro.studies.robustness`) establishes
  feasibility independently.

**Key postures** (:func:`check_postures`) are checked before the solve, with the rows
the NLP imposes: at every key posture, held still (q̇ = q̈ = 0) on the intervals next
to its time in each phase that contains it (at a phase switch: the phases with the most
contacts, the posture's own stance), the torque rows (static torques with the
scenario's closed-form forces), the force rows (those forces in the cones with the
scenario's μ and fmin), the drift rows (the contacts on their targets: IK residual),
the joint limits, and the static balance LP with the scenario's μ (any forces in the
cones, :func:`repro.postures.balance_lp`).  A boundary posture of a motion at rest
fixes the rows of the first (last) interval's first (last) coefficient: if it fails
there, the problem is infeasible for certain (``certain = True``).  An inadmissible
posture from :mod:`repro.postures` (its :class:`repro.postures.PostureError` names every
cause) is turned into a diagnosis by :func:`from_error`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from repro.motion import families as fam
from repro.motion.transcription import Transcription, slot_layout

#: Weight of the cost in the elastic objective (a tie-break among least violations).
COST_WEIGHT = 1e-3
#: A slack at most this large (scaled row units) counts as zero: the NLP's constraint
#: tolerance (``constr_viol_tol`` of :func:`repro.motion.ipopt.ipopt_options`).
ZERO_SLACK = 1e-3
#: The elastic solve's iteration limit is at least this (a diagnosis of a run stopped by
#: its own ``max_iter`` must be allowed to converge).
ELASTIC_MIN_ITER = 300
#: Groups violated by less than this (scaled) are not reported.
REPORT_SLACK = 1e-3


# --------------------------------------------------------------------------- groups
@dataclass
class RowGroups:
    """The row groups of a transcription (one slack each).

    Attributes:
        of_row: (ng,) group of every row of g (-1: a row with no finite bound).
        table: one line per group: family, kind, output, slot, t_start, t_end [s], unit,
            scale (physical units per scaled unit, the group's largest).
        scale: (ng,) physical units per scaled unit of every row.
    """

    of_row: np.ndarray
    table: pd.DataFrame
    scale: np.ndarray

    @property
    def n(self) -> int:
        return len(self.table)


def _row_times(tr: Transcription, f: fam.RowFamily, lab: dict[str, np.ndarray]
               ) -> tuple[np.ndarray, np.ndarray]:
    """(t_start, t_end) [s] of the rows of a family (interval, sample time, or the support
    of a velocity row's derivative control point)."""
    prob = tr.prob
    n = len(lab["slot"])
    t0, t1 = np.zeros(n), np.zeros(n)
    slot = np.asarray(lab["slot"], dtype=int)
    if isinstance(f, fam.VelocityRows):
        u, d = prob.spline.knots, prob.spline.degree
        c = np.asarray(lab["coefficient"], dtype=int)
        return u[c + 1], u[np.minimum(c + d + 1, len(u) - 1)]
    has = slot >= 0
    if isinstance(f, (fam.EdgeContactRows,)):
        t0[has] = t1[has] = prob.edges[slot[has]]
        return t0, t1
    if prob.method == "grid" and not isinstance(f, (fam.BalanceRows,)):
        ts = np.asarray(prob.torque.times)
        t0[has] = t1[has] = ts[slot[has]]
        return t0, t1
    e = prob.edges
    t0[has], t1[has] = e[slot[has]], e[slot[has] + 1]
    t0[~has], t1[~has] = 0.0, prob.scenario.duration
    return t0, t1


def row_groups(tr: Transcription) -> RowGroups:
    """Group the rows of g by (family, slot, output, kind) (module docstring)."""
    of_row = np.full(tr.ng, -1)
    scale = np.ones(tr.ng)
    recs: list[dict[str, Any]] = []
    index: dict[tuple, int] = {}
    for f in tr.families:
        sl = tr.slices[f.name]
        lab = {k: tr._sel(f, v) for k, v in f.labels().items()}
        n = sl.stop - sl.start
        if n == 0:
            continue
        sc = tr._sel(f, f.physical_scale())
        kind = lab.get("kind", np.array([f.name] * n, dtype=object))
        t0, t1 = _row_times(tr, f, lab)
        slot = np.asarray(lab["slot"], dtype=int)
        coef = np.asarray(lab["coefficient"], dtype=int)
        lbg, ubg = tr.lbg[sl], tr.ubg[sl]
        for j in range(n):
            if not (np.isfinite(lbg[j]) or np.isfinite(ubg[j])):
                continue
            where = int(slot[j]) if slot[j] >= 0 else f"c{int(coef[j])}"
            key = (f.name, str(kind[j]), str(lab["output"][j]), where)
            g = index.get(key)
            if g is None:
                g = index[key] = len(recs)
                recs.append({"family": f.name, "kind": str(kind[j]),
                             "output": str(lab["output"][j]),
                             "slot": int(slot[j]) if slot[j] >= 0 else -1,
                             "t_start": float(t0[j]), "t_end": float(t1[j]),
                             "unit": f.unit, "scale": float(sc[j])})
            else:
                recs[g]["scale"] = max(recs[g]["scale"], float(sc[j]))
            of_row[sl.start + j] = g
        scale[sl] = sc
    cols = ["family", "kind", "output", "slot", "t_start", "t_end", "unit", "scale"]
    return RowGroups(of_row, pd.DataFrame(recs, columns=cols), scale)


# --------------------------------------------------------------------------- elastic NLP
class ElasticTranscription:
    """A transcription with one ℓ1-penalised slack per row group (module docstring).

    Exposes what :func:`repro.motion.ipopt.solve` uses (``nx``, ``ng``, the CSC pattern,
    bounds, ``evaluate``, ``constraint_hessian``, ...); variables are ``[x ; s]`` with x
    the transcription's free variables and s (n_groups,) the slacks (scaled row units).

    Args:
        tr: the transcription.
        cost_ref: the cost scale of the failed run (its ``extras["cost_ref"]``).
        cost_weight: w_c.
    """

    def __init__(self, tr: Transcription, cost_ref: float, cost_weight: float = COST_WEIGHT):
        self.tr = tr
        self.prob = tr.prob
        self.groups = row_groups(tr)
        self.cost_ref = float(max(cost_ref, 1e-12))
        self.cost_weight = float(cost_weight)
        self.qp = tr.qp
        self.nx_tr, self.ns = tr.nx, self.groups.n
        self.nx = self.nx_tr + self.ns
        g = self.groups.of_row
        lo, hi = np.isfinite(tr.lbg), np.isfinite(tr.ubg)
        has = g >= 0
        both = has & lo & hi
        self.dup = np.flatnonzero(both)               # rows with a second (upper) copy
        self.n_dup = self.dup.size
        self.ng = tr.ng + self.n_dup
        # the original rows keep their lower side (or their only side), with +s (-s)
        self.coef = np.where(has & lo, 1.0, np.where(has & hi, -1.0, 0.0))
        self.lbg = np.concatenate([np.where(lo, tr.lbg, -np.inf), np.full(self.n_dup, -np.inf)])
        self.ubg = np.concatenate([np.where(lo, np.inf, tr.ubg), tr.ubg[self.dup]])
        # CSC pattern: the transcription's entries, their copies for the duplicated rows,
        # then the slack entries
        cols_tr = np.repeat(np.arange(tr.nx), np.diff(tr.indptr))
        rows_tr = tr.indices
        dpos = np.full(tr.ng, -1)
        dpos[self.dup] = np.arange(self.n_dup)
        self._dsel = np.flatnonzero(dpos[rows_tr] >= 0)
        r_s = np.concatenate([np.flatnonzero(self.coef != 0), tr.ng + np.arange(self.n_dup)])
        c_s = self.nx_tr + np.concatenate([g[self.coef != 0], g[self.dup]])
        self._vals_s = np.concatenate([self.coef[self.coef != 0], -np.ones(self.n_dup)])
        R = np.concatenate([rows_tr, tr.ng + dpos[rows_tr[self._dsel]], r_s])
        C = np.concatenate([cols_tr, cols_tr[self._dsel], c_s])
        self._perm = np.lexsort((R, C))
        self.nnz = int(R.size)
        self.indptr = np.searchsorted(C[self._perm], np.arange(self.nx + 1)).astype(np.int64)
        self.indices = R[self._perm].astype(np.int64)
        self._w = np.ones(self.ns)

    # ------------------------------------------------------------------ variables
    def split(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(x of the transcription, slacks) of elastic variables."""
        x = np.asarray(x, dtype=float).ravel()
        return x[:self.nx_tr], x[self.nx_tr:]

    def group_violation(self, g: np.ndarray) -> np.ndarray:
        """(n_groups,) the largest violation of each group's rows by the transcription's
        rows g (scaled, >= 0)."""
        tr = self.tr
        v = np.maximum(np.maximum(tr.lbg - g, g - tr.ubg), 0.0)
        v = np.where(self.groups.of_row >= 0, v, 0.0)
        out = np.zeros(self.ns)
        sel = self.groups.of_row >= 0
        np.maximum.at(out, self.groups.of_row[sel], v[sel])
        return out

    def start(self, x_tr: np.ndarray, margin: float = 1e-6) -> np.ndarray:
        """Elastic variables at x: each slack at its group's violation (+ margin), so the
        start is feasible."""
        g = self.tr.evaluate(np.asarray(x_tr, dtype=float), False)["g"]
        return np.concatenate([x_tr, self.group_violation(g) + margin])

    def bounds_x(self) -> tuple[np.ndarray, np.ndarray]:
        lb, ub = self.tr.bounds_x()
        return (np.concatenate([lb, np.zeros(self.ns)]),
                np.concatenate([ub, np.full(self.ns, np.inf)]))

    def P_of(self, x: np.ndarray) -> np.ndarray:
        return self.tr.P_of(self.split(x)[0])

    def forces_of(self, x: np.ndarray) -> np.ndarray:
        return self.tr.forces_of(self.split(x)[0])

    def forces_by_point(self, F: np.ndarray) -> np.ndarray:
        return self.tr.forces_by_point(F)

    # ------------------------------------------------------------------ evaluation
    def evaluate(self, x: np.ndarray, jacobian: bool) -> dict[str, Any]:
        """Elastic objective (already scaled: pass ``cost_ref = 1`` to IPOPT), rows and
        derivatives (see :meth:`repro.motion.transcription.Transcription.evaluate`)."""
        xt, s = self.split(x)
        v = self.tr.evaluate(xt, jacobian)
        g = v["g"]
        grp = self.groups.of_row
        sg = np.where(grp >= 0, s[np.maximum(grp, 0)], 0.0)
        out: dict[str, Any] = {"P": v["P"], "g_transcription": g}
        out["g"] = np.concatenate([g + self.coef * sg, g[self.dup] - sg[self.dup]])
        wc = self.cost_weight / self.cost_ref
        out["cost"] = float(self._w @ s) + wc * float(v["cost"])
        out["cost_transcription"] = float(v["cost"])
        if jacobian:
            vals = np.concatenate([v["jac"], v["jac"][self._dsel], self._vals_s])
            out["jac"] = vals[self._perm]
            out["grad"] = np.concatenate([wc * v["grad"], self._w])
            H = np.zeros((self.nx, self.nx))
            H[:self.nx_tr, :self.nx_tr] = wc * v["hess"]
            out["hess"] = H
        return out

    def constraint_hessian(self, x: np.ndarray, lam: np.ndarray) -> np.ndarray:
        """The transcription's row curvature with the multipliers of a row and its copy
        summed (the slacks enter linearly)."""
        lam = np.asarray(lam, dtype=float).ravel()
        lt = lam[:self.tr.ng].copy()
        lt[self.dup] += lam[self.tr.ng:]
        H = np.zeros((self.nx, self.nx))
        H[:self.nx_tr, :self.nx_tr] = self.tr.constraint_hessian(self.split(x)[0], lt)
        return H

    def lagrangian_hessian(self, x: np.ndarray, lam_f: float, lam: np.ndarray) -> np.ndarray:
        """The exact Hessian of the elastic Lagrangian (``solver.hessian = "exact"``): the
        transcription's with the cost weighted by w_c / c_ref and the multipliers of a
        row and its copy summed (the slacks enter linearly: no curvature)."""
        lam = np.asarray(lam, dtype=float).ravel()
        lt = lam[:self.tr.ng].copy()
        lt[self.dup] += lam[self.tr.ng:]
        H = np.zeros((self.nx, self.nx))
        H[:self.nx_tr, :self.nx_tr] = self.tr.lagrangian_hessian(
            self.split(x)[0], lam_f * self.cost_weight / self.cost_ref, lt)
        return H

    def check_exact_hessian(self) -> None:
        """As the transcription's (the slacks add no curvature)."""
        self.tr.check_exact_hessian()

    # ------------------------------------------------------------------ reporting
    def violations(self, g: np.ndarray) -> dict[str, float]:
        v = np.maximum(np.asarray(g) - self.ubg, self.lbg - np.asarray(g))
        return {"elastic": float(max(0.0, v.max())) if v.size else 0.0}

    def summary(self) -> pd.DataFrame:
        t = self.tr.summary()
        extra = pd.DataFrame([{"family": "elastic slacks", "kind": "variables",
                               "rows": self.n_dup, "rows_imposed": self.n_dup, "unit": "-",
                               "description": f"{self.ns} slacks (one per row group); "
                                              f"{self.n_dup} rows duplicated (two-sided)"}])
        return pd.concat([t, extra], ignore_index=True)


# --------------------------------------------------------------------------- key postures
def _phase_label(prob, p: int) -> str:
    ph = prob.phases[p]
    return f"{p} [{ph.start:g}, {ph.end:g}] s: {'+'.join(ph.contacts) or 'no contact'}"


def check_postures(prob) -> pd.DataFrame:
    """Every key posture held still against the NLP's own rows (module docstring).

    Returns:
        One row per (posture, phase containing its time, check): posture, time [s],
        phase, check (``torque``, ``friction``, ``normal``, ``drift``, ``limits``,
        ``balance_lp``), worst (the worst value: excess over the limit [N·m, N, m, rad]
        or the LP margin [N]), where (joint / contact), ok, certain (a boundary posture
        of a motion at rest: the failing row is fixed by it), message.
    """
    from repro import postures as _postures

    tr = Transcription(prob, check=False)
    sc = prob.scenario
    robot = prob.robot
    _, _, iv = slot_layout(prob)
    rest = sc.boundary["rest"]
    bnd = {sc.boundary["start"]: "start", sc.boundary["end"]: "end"}
    recs: list[dict[str, Any]] = []
    for key, kp in sc.postures.items():
        q = np.asarray(prob.postures[key].q, dtype=float)
        P = np.tile(q, (prob.spline.n_ctrl, 1))
        ev = fam.Evaluation(P, False)
        if any(n in tr.by_name for n in ("torque", "force")) and not tr.qp:
            ev.torque = prob.torque.values(P).coefficients
        if "drift" in tr.by_name:
            ev.pose = prob.pose.values(P)
        t = float(kp.time)
        tol = 1e-9 * sc.duration
        # the phases at t; at a phase switch, those with the most contacts (the posture's
        # own stance: held still on one contact fewer is not what the motion does there)
        at = [p for p, ph in enumerate(prob.phases) if ph.start - tol <= t <= ph.end + tol]
        most = max((len(prob.phases[p].contacts) for p in at), default=0)
        for p in at:
            ph = prob.phases[p]
            if len(ph.contacts) < most:
                continue
            # the interval(s) of the phase touching t: rows there are the posture's values
            near = [i for i in ph.intervals
                    if prob.edges[i] - tol <= t <= prob.edges[i + 1] + tol]
            slots = np.flatnonzero(np.isin(iv, near))
            side = bnd.get(key)
            certain = bool(rest and side is not None
                           and ((side == "start" and t <= tol) or
                                (side == "end" and t >= sc.duration - tol)))
            base = {"posture": key, "time": t, "phase": _phase_label(prob, p),
                    "certain": certain}
            for f in tr.families:
                if f.name not in ("torque", "force", "drift") or tr.qp:
                    continue
                vals = f.values(ev)
                lab = f.labels()
                sel = np.isin(np.asarray(lab["slot"]), slots)
                if not sel.any():
                    continue
                exc = np.maximum(np.maximum(f.lb - vals, vals - f.ub), 0.0)
                exc = exc * f.physical_scale()
                kinds = lab.get("kind", np.array([f.name] * f.n_rows, dtype=object))
                for kd in sorted(set(kinds[sel])):
                    m = sel & (kinds == kd)
                    j = np.flatnonzero(m)[int(np.argmax(exc[m]))]
                    name = "torque" if f.name == "torque" else \
                        ("drift" if f.name == "drift" else str(kd))
                    ok = exc[j] <= 1e-9 * max(float(f.physical_scale()[j]), 1.0)
                    recs.append({**base, "check": name, "worst": float(exc[j]),
                                 "unit": f.unit, "where": str(lab["output"][j]), "ok": ok,
                                 "message": "" if ok else _posture_message(
                                     name, float(exc[j]), str(lab["output"][j]), key, sc)})
            a = robot.actuated(q)
            over = np.maximum(robot.lower - a, a - robot.upper)
            j = int(np.argmax(over))
            ok = over[j] <= 1e-9
            recs.append({**base, "check": "limits", "worst": float(max(over[j], 0.0)),
                         "unit": "rad", "where": robot.joint_names[j], "ok": bool(ok),
                         "message": "" if ok else f"posture {key}: joint {robot.joint_names[j]} "
                         f"outside its limits by {over[j]:.3g} rad"})
            if ph.contacts:
                pts, nrm = [], []
                for k in ph.contacts:
                    c = prob.contacts[k]
                    pts.append(c.targets)
                    nrm.append(np.repeat(c.normal[None], len(c.targets), 0))
                s, _ = _postures.balance_lp(np.vstack(pts), np.vstack(nrm), robot.com(q),
                                            robot.total_mass, sc.physics["mu"],
                                            planar=robot.base == "planar")
                ok = bool(s > 0)
                recs.append({**base, "check": "balance_lp", "worst": float(s), "unit": "N",
                             "where": "+".join(ph.contacts), "ok": ok,
                             "message": "" if ok else
                             f"posture {key}: no forces in the μ = {sc.physics['mu']:g} "
                             f"cones of {'+'.join(ph.contacts)} hold it still (static "
                             f"balance LP margin {s:.3g} N)"})
    cols = ["posture", "time", "phase", "check", "worst", "unit", "where", "ok", "certain",
            "message"]
    return pd.DataFrame(recs, columns=cols)


def _posture_message(check: str, v: float, where: str, key: str, sc) -> str:
    mu = sc.physics["mu"]
    if check == "torque":
        return f"posture {key} held still needs {v:.3g} N·m more torque on {where}"
    if check == "friction":
        return (f"posture {key} held still: the closed-form force on {where} leaves the "
                f"μ = {mu:g} cone by {v:.3g} N")
    if check == "normal":
        return (f"posture {key} held still: the closed-form normal force on {where} is "
                f"{v:.3g} N below fmin = {sc.physics['fmin']:g} N")
    return f"posture {key}: contact {where} is {v:.3g} off its target (IK residual)"


# --------------------------------------------------------------------------- diagnosis
@dataclass
class Diagnosis:
    """Why a solve failed.

    Attributes:
        status: ``"feasible"`` (the elastic problem reached zero slack: the problem is
            feasible from there, the solver lost its way), ``"infeasible"`` (the least
            violation found is > 0: the problem looks infeasible near this start; local,
            not a proof), ``"posture"`` (a key posture is inadmissible: certain when a
            boundary posture at rest fails), or ``"undetermined"`` (the elastic solve
            failed before it could tell).
        spans: one row per violated (family, kind, output) and contiguous time span: the
            least violation in physical units (max over the span), the slack, the phase.
        postures: :func:`check_postures` (or empty).
        elastic: the elastic IPOPT run (:class:`repro.motion.ipopt.Solution`) or None.
        x: the elastic iterate's transcription variables (the warm start), or None.
        messages: the sentences of the report, worst first.
    """

    status: str
    spans: pd.DataFrame
    postures: pd.DataFrame
    elastic: Any = None
    x: np.ndarray | None = None
    messages: list[str] = field(default_factory=list)
    slack_total: float = math.nan
    slack_max: float = math.nan

    @property
    def feasible(self) -> bool:
        """The elastic problem reached zero slack (the original is feasible from there)."""
        return self.status == "feasible"

    def worst(self) -> dict[str, Any] | None:
        """The worst span (largest scaled slack), or None."""
        if not len(self.spans):
            return None
        return self.spans.iloc[0].to_dict()

    def columns(self) -> dict[str, Any]:
        """The diagnosis columns of a results row (family, phase, least violation)."""
        w = self.worst()
        bad = self.postures[~self.postures["ok"].astype(bool)] if len(self.postures) \
            else self.postures
        if self.status == "posture" and len(bad):
            b = bad.iloc[0]
            return {"diagnosis": self.status, "diagnosis_family": f"posture:{b['check']}",
                    "diagnosis_phase": str(b["phase"]),
                    "diagnosis_violation": float(b["worst"]),
                    "diagnosis_unit": str(b["unit"]),
                    "diagnosis_message": "; ".join(self.messages[:3])}
        if w is None:
            return {"diagnosis": self.status, "diagnosis_family": "none",
                    "diagnosis_phase": "", "diagnosis_violation": 0.0, "diagnosis_unit": "",
                    "diagnosis_message": "; ".join(self.messages[:3])}
        return {"diagnosis": self.status,
                "diagnosis_family": f"{w['family']}:{w['kind']}" if w["kind"] != w["family"]
                else w["family"],
                "diagnosis_phase": str(w["phase"]),
                "diagnosis_violation": float(w["violation"]),
                "diagnosis_unit": str(w["unit"]),
                "diagnosis_message": "; ".join(self.messages[:3])}

    def to_dict(self) -> dict[str, Any]:
        """Plain data (for run.json and the trajectory record)."""
        return {"status": self.status, "messages": list(self.messages),
                "slack_total": self.slack_total, "slack_max": self.slack_max,
                "spans": self.spans.to_dict("records"),
                "postures_failing": self.postures[~self.postures["ok"].astype(bool)]
                .to_dict("records") if len(self.postures) else [],
                "elastic_status": None if self.elastic is None else self.elastic.status,
                "elastic_iterations": None if self.elastic is None else
                int(self.elastic.iterations)}

    def format(self) -> str:
        """The human-readable report."""
        head = {"feasible": "the elastic problem reaches zero slack: the problem is feasible "
                            "from its solution (the solver lost its way)",
                "infeasible": "the problem looks infeasible near this start (least violation "
                              "> 0; local, not a proof)",
                "posture": "a key posture is inadmissible",
                "undetermined": "the elastic solve failed: undetermined"}[self.status]
        lines = [f"diagnosis: {head}"]
        lines += [f"  - {m}" for m in self.messages]
        return "\n".join(lines)


def _span_message(r: dict[str, Any], mu: float, eps: float) -> str:
    fam_, kind, out = r["family"], r["kind"], r["output"]
    v, t = r["violation"], f"[{r['t_start']:.3g}, {r['t_end']:.3g}] s"
    if fam_ == "torque":
        return f"the problem needs {v:.3g} N·m more torque on {out} in {t}"
    if fam_ == "force" and kind == "friction":
        extra = f" (μ >= {r['mu_needed']:.3g} needed, μ = {mu:g})" \
            if np.isfinite(r.get("mu_needed", np.nan)) else ""
        return f"the problem needs {v:.3g} N more friction on {out} in {t}{extra}"
    if fam_ == "force" and kind == "normal":
        return f"the normal force on {out} must drop {v:.3g} N below fmin in {t} (a pull)"
    if fam_ in ("drift", "contact_edges", "contact_eq6"):
        return f"contact {out} must drift {v:.3g} {r['unit']} beyond its ε band in {t}"
    if fam_ == "velocity":
        return f"the problem needs {v:.3g} rad/s more velocity on {out} in {t}"
    if fam_ == "collision":
        return f"spheres {out} must come {v:.3g} m closer than allowed in {t}"
    if fam_ == "balance":
        return f"the base wrench row {out} is unbalanced by {v:.3g} in {t}"
    return f"{fam_} {kind} {out}: {v:.3g} {r['unit']} in {t}"


def _mu_needed(tr: Transcription, g: np.ndarray, rows: pd.DataFrame, mu: float
               ) -> dict[tuple, float]:
    """μ that the closed-form forces of the elastic iterate need per (slot, point):
    μ − min_f r_f / (c F_n) over its coefficients (r_f the cone facet rows, c the
    inscribed pyramid's factor, 1 for the planar cone)."""
    f = tr.by_name.get("force")
    if f is None:
        return {}
    from repro.contact.cones import pyramid_facets

    cm = tr.prob.contact_model
    c = 1.0 if cm.name == "planar" else pyramid_facets(getattr(cm, "facets", 4), True)[1]
    sl = tr.slices["force"]
    lab = {k: tr._sel(f, v) for k, v in f.labels().items()}
    vals = g[sl] * tr._sel(f, f.physical_scale())
    key = list(zip(lab["slot"], lab["output"], lab["coefficient"], strict=True))
    kinds = lab["kind"]
    fac: dict[tuple, float] = {}
    fn: dict[tuple, float] = {}
    for j, k in enumerate(key):
        if kinds[j] == "normal":
            fn[k] = vals[j]
        else:
            fac[k] = min(fac.get(k, np.inf), vals[j])
    out: dict[tuple, float] = {}
    for k, r in fac.items():
        n = fn.get(k, np.nan)
        if n > 1e-9:
            m = mu - r / (c * n)
            kk = (int(k[0]), str(k[1]))
            out[kk] = max(out.get(kk, -np.inf), m)
    return out


def spans(tr: Transcription, groups: RowGroups, violation: np.ndarray,
          slack: np.ndarray | None = None, g: np.ndarray | None = None) -> pd.DataFrame:
    """Merge the violated groups into contiguous time spans per (family, kind, output),
    worst (largest scaled violation) first.

    Args:
        tr: the transcription; groups: its row groups.
        violation: (n_groups,) scaled violation of each group.
        slack: (n_groups,) the elastic slacks (reported beside), or None.
        g: the transcription's rows at the iterate (for the μ needed by the friction rows).
    """
    prob = tr.prob
    t = groups.table.assign(violation_scaled=violation,
                            slack=slack if slack is not None else violation)
    t = t[t["violation_scaled"] > REPORT_SLACK]
    mu = prob.scenario.physics["mu"]
    mun = _mu_needed(tr, g, t, mu) if g is not None and len(t) else {}
    recs = []
    for (fa, kd, out), d in t.groupby(["family", "kind", "output"], sort=False):
        d = d.sort_values(["t_start", "t_end"])
        run: list[dict] = []
        for r in d.to_dict("records") + [None]:
            if r is not None and run and r["t_start"] <= run[-1]["t_end"] + 1e-9:
                run.append(r)
                continue
            if run:
                i_ph = sorted({int(p) for x in run for p in prob.phase_at(
                    [0.5 * (x["t_start"] + x["t_end"])])})
                worst = max(run, key=lambda x: x["violation_scaled"])
                rec = {"family": fa, "kind": kd, "output": out,
                       "t_start": run[0]["t_start"], "t_end": run[-1]["t_end"],
                       "violation": max(x["violation_scaled"] * x["scale"] for x in run),
                       "unit": worst["unit"], "violation_scaled": worst["violation_scaled"],
                       "slack": max(x["slack"] for x in run),
                       "phase": "; ".join(_phase_label(prob, p) for p in i_ph),
                       "groups": len(run)}
                if fa == "force" and kd == "friction":
                    ms = [mun.get((x["slot"], out), np.nan) for x in run]
                    rec["mu_needed"] = float(np.nanmax(ms)) if np.isfinite(ms).any() \
                        else np.nan
                recs.append(rec)
            run = [r] if r is not None else []
    cols = ["family", "kind", "output", "t_start", "t_end", "violation", "unit",
            "violation_scaled", "slack", "phase", "groups", "mu_needed"]
    df = pd.DataFrame(recs, columns=cols)
    return df.sort_values("violation_scaled", ascending=False, kind="stable") \
        .reset_index(drop=True)


def elastic_solve(tr: Transcription, x0: np.ndarray, opts: dict[str, Any],
                  cost_ref: float, log: Path | None = None):
    """Solve the elastic problem of ``tr`` from x0 (transcription variables).

    Returns:
        (ElasticTranscription, Solution of the elastic run, transcription variables of its
        last iterate, per-group slacks).
    """
    from repro.motion import ipopt

    el = ElasticTranscription(tr, cost_ref)
    z0 = el.start(np.asarray(x0, dtype=float))
    o = {**opts, "tol": min(float(opts["tol"]), 1e-6),
         "max_iter": max(int(opts["max_iter"]), ELASTIC_MIN_ITER)}
    sol = ipopt.solve(el, z0, o, log, False, cost_ref=1.0)
    xt, s = el.split(sol.extras["x"])
    return el, sol, xt, s


def diagnose(tr: Transcription, x0: np.ndarray, opts: dict[str, Any], cost_ref: float,
             log: Path | None = None, postures: pd.DataFrame | None = None) -> Diagnosis:
    """The diagnosis of a failed run of ``tr`` started at x0 (module docstring).

    Args:
        tr: the transcription of the failed run (its exchange sets, drift stage and
            margins included).
        x0: the failed run's start (transcription variables).
        opts: the solver options of the run.
        cost_ref: the run's cost scale.
        log: IPOPT log of the elastic run.
        postures: :func:`check_postures` of the problem (computed when None).
    """
    prob = tr.prob
    post = check_postures(prob) if postures is None else postures
    el, sol, xt, s = elastic_solve(tr, x0, opts, cost_ref, log)
    g = tr.evaluate(xt, False)["g"]
    viol = el.group_violation(g)
    sp = spans(tr, el.groups, viol, s, g)
    eps = tr.drift_tolerance
    mu = prob.scenario.physics["mu"]
    msgs = [_span_message(r, mu, eps) for r in sp.to_dict("records")[:8]]
    vmax = float(viol.max()) if viol.size else 0.0
    if vmax <= ZERO_SLACK:
        status = "feasible"
        msgs.insert(0, f"the elastic problem reaches zero slack (largest row violation "
                       f"{vmax:.2g}, scaled, after {sol.iterations} iterations, "
                       f"{sol.status}): the problem is feasible from there")
    elif sol.status_class == "failed" and sol.status not in (
            "Maximum_Iterations_Exceeded", "Restoration_Failed",
            "Search_Direction_Becomes_Too_Small"):
        status = "undetermined"
    else:
        status = "infeasible"
    bad = post[~post["ok"].astype(bool)] if len(post) else post
    certain = bad[bad["certain"].astype(bool)] if len(bad) else bad
    if len(certain):
        status = "posture"
        msgs = [f"{m} (a boundary posture at rest: the problem is infeasible for certain)"
                for m in certain["message"]] + msgs
    elif len(bad):
        msgs += [f"{m} (a key posture of the guess, not imposed)" for m in bad["message"]]
    return Diagnosis(status, sp, post, sol, xt, msgs, float(viol.sum()), vmax)


#: The diagnosis columns of a results row (:func:`columns_of`).
COLUMNS = ("diagnosis", "diagnosis_family", "diagnosis_phase", "diagnosis_violation",
           "diagnosis_unit", "diagnosis_message", "recovered_by")


def columns_of(sol) -> dict[str, Any]:
    """The diagnosis columns of a results row for a solution of
    :func:`repro.motion.solve.solve`: the failed direct solve's diagnosis (family, phase,
    least violation in physical units, message) and the recovery stage that solved it;
    ``"none"`` / NaN for a direct success."""
    d = sol.extras.get("diagnosis")
    out: dict[str, Any] = {"diagnosis": "none", "diagnosis_family": "",
                           "diagnosis_phase": "", "diagnosis_violation": math.nan,
                           "diagnosis_unit": "", "diagnosis_message": ""}
    if d is not None:
        out.update(d.columns())
    elif not sol.success:
        out["diagnosis"] = "not run"
    out["recovered_by"] = sol.extras.get("recovered_by") or ""
    return out


#: Causes of :class:`repro.postures.PostureError` -> (check, unit) (its messages).
_CAUSES = (("IK residual", "ik", "m"), ("static balance margin", "com_margin", "m"),
           ("friction cones by", "friction", "N"), ("collision spheres", "clearance", "m"),
           ("max_tilt", "tilt", "-"), ("joint limits", "limits", "rad"),
           ("static torque", "torque", "ratio"), ("static balance:", "balance_lp", "N"),
           ("SLSQP", "ik_solver", ""))


def _cause(c: str) -> tuple[str, float, str]:
    """(check, the cause's number, unit) of one cause sentence."""
    import re

    for key, check, unit in _CAUSES:
        if key in c:
            m = re.search(r"(-?\d+(?:\.\d+)?(?:e-?\d+)?)", c.split(key, 1)[1])
            return check, float(m.group(1)) if m else math.nan, unit
    return "posture", math.nan, ""


def from_error(exc: Exception, where: str = "") -> Diagnosis:
    """A diagnosis of a problem that could not be built: an inadmissible key posture
    (:class:`repro.postures.PostureError`: each of its causes a check with its number,
    the IK solver's own status last) or another error (one cause, its message)."""
    causes = list(getattr(exc, "causes", [])) or [str(exc)]
    name = getattr(exc, "posture", "") or where
    recs = []
    for c in causes:
        check, v, unit = _cause(c)
        recs.append({"posture": name, "time": math.nan, "phase": where, "check": check,
                     "worst": v, "unit": unit, "where": c, "ok": False, "certain": True,
                     "message": f"key posture {name!r} inadmissible: {c}"})
    post = pd.DataFrame(recs, columns=["posture", "time", "phase", "check", "worst", "unit",
                                       "where", "ok", "certain", "message"])
    post = post.sort_values("check", key=lambda k: k == "ik_solver", kind="stable")
    return Diagnosis("posture", pd.DataFrame(columns=["family"]), post,
                     messages=list(post["message"]))


__all__ = ["COLUMNS", "COST_WEIGHT", "REPORT_SLACK", "ZERO_SLACK", "Diagnosis",
           "ElasticTranscription", "RowGroups", "check_postures", "columns_of", "diagnose",
           "elastic_solve", "from_error", "row_groups", "spans"]
