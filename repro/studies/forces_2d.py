"""Closed-form contact forces versus forces as decision variables on the 2D cases.

The paper's closed form (Eqs. 9-15) versus ``constraints.forces =
"qp_forces"`` (issue 8 §1) on the 2D case studies, every solution verified.

For each 2D case (experiments/scenarios/2d-*.toml, the paper's method: Taylor order 4,
two intervals per knot span) the scenario is solved twice, identical but for the force
model:

* ``closed_form``: one constant map K per phase, F = K·D2 (Eq. 9; β, α of the
  scenario); friction, unilaterality on the Bernstein coefficients of K·D2;
* ``qp_forces``: force polynomials per interval as NLP variables with exact balance
  equalities, the planar cones and unilaterality on their Bernstein coefficients and
  the cost + w_F ∫Σ‖F‖² dt (:mod:`repro.motion.qp_forces`).

Each solve is verified twice: by :mod:`repro.verification.verify` (1 kHz Pinocchio,
certificates, SOCP balance; the verdict of a ``qp_forces`` motion uses its optimiser's
forces corrected to balance the motion exactly, while its legacy ``viol_*`` columns are
the closed-form forces applied to it) and, for
``qp_forces``, by :func:`repro.verification.forces.verify_forces` (the optimiser's forces:
their balance residual = Taylor remainder of D2, their cones, the torques with the
exactly re-balanced forces and the certificate of those).  A failed solve is a row with
``success = False`` and its status (2d-sit-to-stand fails with the closed form:
reported, not tuned).  Every physical parameter comes from the scenario files.
"""

from __future__ import annotations

import time
from typing import Any

import numpy as np
import pandas as pd

from repro.motion import pipeline
from repro.results.plotting import plt, savefig
from repro.results.progress import progress
from repro.results.tables import write_table
from repro.studies._motion_cases import case_scenario

NAME = "forces-2d"
DESCRIPTION = ("closed-form forces (Eq. 9) vs forces as decision variables on the 2D cases, "
               "verified")
DEFAULT_SEED = 0

CASES = ("2d-flexing", "2d-reach-wall", "2d-sit-to-stand")
FORCES = ("closed_form", "qp_forces")
#: quick runs: the quick flexing scenario with the paper's method on one interval per span
QUICK_CONSTRAINTS = {"method": "taylor", "intervals_per_span": 1}

COLUMNS = (
    "scenario", "forces", "constraint_method", "parameters", "status", "success",
    "solve_time_s", "t_construct_s", "iterations", "n_variables", "n_constraints", "cost",
    "force_regularization", "cost_vs_closed_form", "viol_torque_Nm", "viol_friction_N",
    "viol_unilaterality_N", "drift_m", "certificate", "socp_infeasible_samples",
    "qp_viol_torque_Nm", "qp_viol_friction_N", "qp_viol_unilaterality_N",
    "qp_viol_friction_corrected_N", "qp_balance_residual_N", "qp_balance_residual_Nm",
    "qp_force_correction_N", "qp_distance_closed_form_N", "qp_certificate",
    "active_torque_limits", "qp_active_torque_limits", "verify_time_s", "wall_time_s")


def scenarios(ctx) -> list[tuple[str, str, Any]]:
    """(case, force model, scenario) of the run."""
    cases = ("2d-flexing",) if ctx.quick else CASES
    out = []
    for case in cases:
        sc = case_scenario(case, ctx.quick)
        if ctx.quick:
            sc = sc.with_overrides(constraints=QUICK_CONSTRAINTS)
        # both force models on the same Hessian: the scenarios' exact Lagrangian Hessian
        # is not offered with forces as variables (the forced torque polynomials have no
        # curvature graph), so both rows use the Gauss-Newton one (a change of the
        # solver's path, not of the problem: the 2d-* case studies keep "exact")
        if sc.solver["hessian"] == "exact":
            sc = sc.with_overrides(solver={"hessian": "gauss-newton"})
        for f in FORCES:
            out.append((case, f, sc.with_overrides(constraints={"forces": f})))
    return out


def run(ctx) -> dict:
    """Solve every case with both force models, verify, write the table and figures."""
    jobs = scenarios(ctx)
    ctx.config.update({"cases": list(dict.fromkeys(c for c, _, _ in jobs)),
                       "forces": list(FORCES),
                       "constraints": {c: {k: sc.constraints[k] for k in
                                           ("method", "order", "intervals_per_span",
                                            "force_regularization")}
                                       for c, f, sc in jobs if f == "qp_forces"},
                       "solver": {c: dict(sc.solver) for c, f, sc in jobs
                                  if f == "closed_form"}})
    rows, results = [], {}
    for case, f, sc in progress(jobs, desc=NAME, enabled=ctx.show_progress):
        t0 = time.perf_counter()
        r = pipeline.run_scenario(sc, out_dir=ctx.results_dir / "trajectories" / f"{case}_{f}",
                                  seed=ctx.seed)
        row = r.row()
        row["verify_time_s"] = r.verify_time
        row["wall_time_s"] = time.perf_counter() - t0
        rows.append(row)
        results[(case, f)] = r
    df = pd.DataFrame(rows)
    ref = df[df.forces == "closed_form"].set_index("scenario").cost
    df["cost_vs_closed_form"] = df.cost / df.scenario.map(ref)
    df = df[[c for c in COLUMNS if c in df.columns]]
    note = ("One row per (2D case, force model); both solves identical but for the force model "
            "(the paper's Taylor order 4 method; full scenario settings but the Hessian: "
            "Gauss-Newton for both, as the exact one is not offered with forces as "
            "variables). cost = ∫ΣΓ² dt of "
            "the optimiser's torques [N²·m²·s]; force_regularization = the added w_F ∫Σ‖F‖² "
            "dt (qp_forces only); cost_vs_closed_form = cost / the closed-form row's cost. "
            "viol_* / certificate / socp_*: repro.verification.verify, i.e. the CLOSED-FORM forces "
            "of the motion (for a qp_forces row: the closed form applied to its motion, not "
            "the optimised forces). qp_*: the optimiser's forces, densely at 1 kHz: "
            "balance residual (the Taylor remainder of D2 the force polynomials leave) [N, "
            "N·m]; friction/unilaterality of the polynomials; torques and their certificate "
            "with the exactly re-balanced forces F* = F + K(D2 + WF), whose friction is "
            "qp_viol_friction_corrected_N; qp_force_correction_N = max |F* − F|; "
            "qp_distance_closed_form_N = max |F − K·D2|; active_torque_limits: peak |Γ| >= 98 % of "
            "the limit with the closed-form forces, qp_active_torque_limits: with F*. Rows "
            "with success = False are "
            "FAILED solves (status given): not results. Times on this machine (2 cores "
            "shared); t_construct_s: building the IPOPT solver (once per solve here).")
    write_table(df, ctx.results_dir / "results.csv",
                "forces-2d: closed-form contact forces vs forces as decision variables", note)
    _figure_summary(df, ctx)
    if ("2d-flexing", "qp_forces") in results:
        _figure_forces(results[("2d-flexing", "closed_form")],
                       results[("2d-flexing", "qp_forces")], ctx)
    summ: dict[str, Any] = {}
    for case in dict.fromkeys(df.scenario):
        d = df[df.scenario == case].set_index("forces")
        summ[case] = {f: {"status": str(d.status[f]), "success": bool(d.success[f]),
                          "cost": float(d.cost[f]), "solve_time_s": float(d.solve_time_s[f]),
                          "iterations": int(d.iterations[f])} for f in d.index}
        if bool(d.success["qp_forces"]):
            summ[case]["qp_forces"].update({
                "cost_vs_closed_form": float(d.cost_vs_closed_form["qp_forces"]),
                "qp_viol_torque_Nm": float(d.qp_viol_torque_Nm["qp_forces"]),
                "qp_balance_residual_N": float(d.qp_balance_residual_N["qp_forces"]),
                "qp_certificate": str(d.qp_certificate["qp_forces"])})
    return summ


def _figure_summary(df: pd.DataFrame, ctx) -> None:
    cases = list(dict.fromkeys(df.scenario))
    fig, axes = plt.subplots(1, 3, figsize=(12, 3.8))
    x = np.arange(len(cases))
    w = 0.38
    colors = {"closed_form": "tab:blue", "qp_forces": "tab:orange"}
    panels = (("cost", "cost ∫ΣΓ² dt [N²·m²·s]", False),
              ("solve_time_s", "IPOPT solve time [s] (construction excluded)", False),
              ("torque", "verified torque violation [N·m]\n(with the optimised forces)", True))
    for ax, (col, lab, log) in zip(axes, panels, strict=True):
        for k, f in enumerate(FORCES):
            d = df[df.forces == f].set_index("scenario").reindex(cases)
            if col == "torque":
                v = (d.viol_torque_Nm if f == "closed_form" else d.qp_viol_torque_Nm)
            else:
                v = d[col]
            vals = v.to_numpy(dtype=float)
            bars = ax.bar(x + (k - 0.5) * w, vals if not log else np.maximum(vals, 1e-6), w,
                          color=colors[f], label=f,
                          edgecolor=["k" if s else "r" for s in d.success.astype(bool)])
            for b, s in zip(bars, d.success.astype(bool), strict=True):
                if not s:
                    ax.text(b.get_x() + b.get_width() / 2, b.get_height(), "FAILED",
                            rotation=90, fontsize=7, color="r", ha="center", va="bottom")
        ax.set_xticks(x, [c.replace("2d-", "") for c in cases], fontsize=8)
        ax.set_title(lab, fontsize=8)
        if log:
            ax.set_yscale("log")
            ax.set_ylim(5e-7, None)
            ax.text(0.02, 0.02, "1e-6 = none", transform=ax.transAxes, fontsize=7)
    axes[0].legend(fontsize=8)
    fig.suptitle("forces-2d: closed-form forces (Eq. 9) vs forces as decision variables "
                 "(hrp2_2d, Taylor order 4; red edge = failed solve)", fontsize=9)
    fig.tight_layout()
    savefig(fig, ctx.figure("forces_2d_comparison.png"))


def _figure_forces(cf: pipeline.MotionResult, qp: pipeline.MotionResult, ctx) -> None:
    """Normal forces of every contact point on 2d-flexing, for both force models.

    The closed form of the closed-form solve, and the optimiser's forces of
    the qp_forces solve.
    """
    from repro.motion import qp_forces

    s_cf = cf.verification.samples
    fp = qp_forces.from_solution(qp.problem, qp.solution)
    s_qp = qp.verification.samples
    edges = fp.edges
    first = np.array([ph.intervals.min() for ph in qp.problem.phases])
    last = np.array([ph.intervals.max() for ph in qp.problem.phases])
    i = np.clip(np.clip(np.searchsorted(edges, s_qp.t, side="right") - 1, 0,
                        len(edges) - 2), first[s_qp.phase], last[s_qp.phase])
    F = fp(s_qp.t, i)
    used = np.flatnonzero(s_cf.active.any(axis=0) | s_qp.active.any(axis=0))
    mu = cf.scenario.physics["mu"]
    fig, axes = plt.subplots(1, len(used), figsize=(3.4 * len(used), 3.1), squeeze=False)
    for ax, p in zip(axes[0], used, strict=True):
        a, b = s_cf.active[:, p], s_qp.active[:, p]
        ax.plot(s_cf.t, np.where(a, s_cf.forces[:, p, 1], np.nan), color="tab:blue",
                label="F_n closed form")
        ax.plot(s_qp.t, np.where(b, F[:, p, 1], np.nan), color="tab:orange",
                label="F_n qp_forces")
        ax.plot(s_qp.t, np.where(b, np.abs(F[:, p, 0]) / mu, np.nan), ":", color="tab:orange",
                lw=1, label="|F_t|/μ qp_forces")
        pt = qp.problem.points[p]
        ax.set_title(f"{pt.contact_frame} point {pt.local[[0, 2]].round(3).tolist()}",
                     fontsize=8)
        ax.set_xlabel("t [s]")
        for ph in cf.problem.phases[1:]:
            ax.axvline(ph.start, color="0.7", lw=0.8)
    axes[0, 0].set_ylabel("force [N]")
    axes[0, 0].legend(fontsize=7, loc="best")
    fig.suptitle("2d-flexing: normal forces, closed-form solve vs forces-as-variables solve "
                 "(each its own motion; 1 kHz; cone: |F_t|/μ <= F_n)", fontsize=9)
    fig.tight_layout()
    savefig(fig, ctx.figure("forces_2d_flexing_forces.png"))
