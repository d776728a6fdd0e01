"""Ablation ``ablation-motion-2d``: one factor at a time on the quick 2D flexing motion.

Base: the shipped ``2d-flexing`` scenario with its quick settings (hrp2_2d; its
torque-limit method and order, closed-form forces with continuous
friction/unilaterality, contact on minimal coordinates as Bernstein drift
bounds; every row records the settings it used).  Each case changes one setting through
:meth:`repro.motion.scenario.Scenario.with_overrides` and runs the whole chain
(:func:`repro.motion.pipeline.run_scenario`: IPOPT solve, dense 1 kHz
verification with Pinocchio, rigorous certificate of the torque limits):

* ``method``: the continuous torque evaluator (``taylor`` = the paper, ``grid``,
  ``chebyshev``, ``taylor_model``);
* ``order``: Taylor order; ``n_ctrl``: number of B-spline control points;
  ``degree``: B-spline degree;
* ``contact``: how the contact equalities are imposed (``bernstein`` drift bounds,
  ``edges`` equalities at interval edges, ``eq6`` = the paper's Eq. 6 literally,
  which over-determines the NLP: the build raises and the row says so);
* ``forces``: ``qp_forces`` — the contact forces as decision variables (force
  polynomials per interval with exact balance equalities and the cones on their
  Bernstein coefficients, :mod:`repro.motion.qp_forces`) instead of the closed form of
  Eq. 9.  Its ``viol_*`` columns are, as for every row, the dense verification with the
  closed-form forces (here: the closed form applied to the qp motion, not the forces
  the optimiser chose); its ``qp_*`` columns verify the optimiser's forces (dense 1 kHz:
  balance residual = the Taylor remainder of D2, friction / unilaterality of the
  polynomials, torques with the exactly balanced corrected forces and their certificate);
* ``hands_ramp``: time-varying β — the hands' weight ramped over that many seconds
  around their contact switches (:mod:`repro.trajectory.ramps`) instead of the
  paper's constant β.

Measured: IPOPT status, solve time [s], iterations, cost, verified maximum
violations (torque [N·m], position [rad], velocity [rad/s], friction and
unilaterality [N]), contact drift [m], certificate verdict.  Not ablated here:
the derivative path (the planar transcription differentiates CasADi jets only;
``ablation-flexing`` ablates it on the 3D HRP-2 motion, Pinocchio versus CasADi on the
same Chebyshev rows).
Table ``paper_results/ablations/motion_2d.csv``, figure ``figures/ablations_motion_2d.png``.
"""

from __future__ import annotations

import numpy as np
import pandas as pd
from matplotlib.ticker import NullFormatter

from repro.errors import InputError, OverdeterminedError, ScenarioError
from repro.results import sweeps
from repro.results.plotting import plt, savefig
from repro.studies import RunContext
from repro.studies import _ablations_common as _ac
from repro.studies._ablations_common import figure_path, table_path

NAME = "ablation-motion-2d"
RESULTS_DIR = _ac.RESULTS_DIR
RUN_JSON = _ac.run_json("motion_2d")
DESCRIPTION = ("ablation: constraint method, Taylor order, control points, B-spline degree, "
               "contact equalities (Eq. 6) on the quick 2D flexing motion")
DEFAULT_SEED = 0

#: ablation -> (scenario table, key, values); the base value of each is the scenario's own
FACTORS = {
    "method": ("constraints", "method", ["taylor", "grid", "chebyshev", "taylor_model"]),
    "order": ("constraints", "order", [3, 5]),
    "n_ctrl": ("spline", "n_ctrl", [12, 18]),
    "degree": ("spline", "degree", [4, 5, 6]),
    "contact": ("constraints", "contact", ["edges", "eq6"]),
    "forces": ("constraints", "forces", ["qp_forces"]),
    "hands_ramp": ("contacts", "hands.ramp", [0.3, 0.6]),
}


def cases(quick: bool) -> list[dict]:
    """The base and one case per factor value that differs from the base scenario's."""
    from repro.motion import scenario

    common = {"scenario": "2d-flexing", "quick_scenario": True, "run_certificate": not quick}
    if quick:
        return [{"ablation": "base", "value": "base", **common},
                {"ablation": "contact", "value": "eq6", **common}]
    sc = scenario.shipped(common["scenario"], quick=True)
    out = [{"ablation": "base", "value": "base", **common}]
    for name, (table, key, vals) in FACTORS.items():
        own = _current(sc, table, key)
        out += [{"ablation": name, "value": v, **common} for v in vals if v != own]
    return out


def _current(sc, table: str, key: str):
    if table == "contacts":
        contact, attr = key.split(".")
        return getattr(sc.contacts[contact], attr)
    return sc.settings[table][key]


def _override(sc, table: str, key: str, value):
    """The scenario with one setting replaced (settings tables, or one contact's field)."""
    from repro.motion import scenario

    if table != "contacts":
        return sc.with_overrides(**{table: {key: value}})
    contact, attr = key.split(".")
    raw = sc.to_dict()
    raw["contacts"][contact][attr] = value
    return scenario.from_dict(raw, source=sc.source)


def measure(p: dict, seed: int) -> dict:
    """Build, solve, verify one variant (a build-time rejection is a result, not an error)."""
    from repro.motion import pipeline, scenario

    sc = scenario.shipped(p["scenario"], quick=p["quick_scenario"])
    if p["ablation"] != "base":
        table, key, _ = FACTORS[p["ablation"]]
        sc = _override(sc, table, key, p["value"])
    base = {"constraint_method": sc.constraints["method"], "order": sc.constraints["order"],
            "force_regularization_weight": (sc.constraints["force_regularization"]
                                            if sc.constraints["forces"] == "qp_forces"
                                            else 0.0),
            "n_ctrl": sc.spline["n_ctrl"], "degree": sc.spline["degree"],
            "contact": sc.constraints["contact"], "forces": sc.constraints["forces"],
            "hands_ramp_s": float(_current(sc, "contacts", "hands.ramp"))}
    try:
        res = pipeline.run_scenario(sc, out_dir=None, seed=seed, certificate=p["run_certificate"])
    except (OverdeterminedError, ScenarioError, InputError) as exc:
        # a variant refused at build time (over-determined, not implemented): a result
        return {**base, "ipopt_status": f"not built: {type(exc).__name__}", "success": False,
                "note": str(exc)}
    row = res.row()
    keep = ("solve_time_s", "iterations", "cost", "viol_torque_Nm", "viol_position_rad",
            "viol_velocity_rad_s", "viol_friction_N", "viol_unilaterality_N", "drift_m",
            "certificate", "n_variables", "n_constraints", "force_regularization",
            "qp_viol_torque_Nm", "qp_viol_friction_N", "qp_viol_unilaterality_N",
            "qp_viol_friction_corrected_N", "qp_balance_residual_N", "qp_force_correction_N",
            "qp_distance_closed_form_N", "qp_certificate")
    return {**base, "ipopt_status": row["status"], "success": bool(row["success"]),
            **{k: row[k] for k in keep}, "note": ""}


def figure(df: pd.DataFrame, path) -> None:
    """Draw the sweep's table ``df`` into ``path``."""
    ok = df[(df.status == "ok")].copy()
    for c in ("solve_time_s", "cost", "viol_torque_Nm", "drift_m"):
        if c not in ok:
            ok[c] = np.nan          # no case solved: the panels stay empty
    ok["label"] = [f"{a}={v}" if a != "base" else f"base ({m}, n={o})"
                   for a, v, m, o in zip(ok.ablation, ok.value, ok.constraint_method, ok.order,
                                         strict=True)]
    solved = ok[ok.success.astype(bool)].copy()
    # a qp_forces row: the torque violation of the forces the optimiser chose
    if "qp_viol_torque_Nm" in solved:
        qp = solved.forces.astype(str) == "qp_forces"
        solved.loc[qp, "viol_torque_Nm"] = solved.loc[qp, "qp_viol_torque_Nm"]
    fig, ax = plt.subplots(1, 4, figsize=(16, 0.32 * len(ok) + 2), sharey=True)
    y = np.arange(len(ok))
    idx = {lab: i for i, lab in enumerate(ok.label)}
    ys = [idx[lab] for lab in solved.label]
    ax[0].barh(ys, solved.solve_time_s, color="tab:blue")
    ax[0].set_xlabel("IPOPT solve time [s]")
    ax[1].barh(ys, solved.cost, color="tab:green")
    ax[1].set_xlabel("cost ∫‖Γ‖² dt")
    ax[2].barh(ys, np.maximum(solved.viol_torque_Nm.astype(float), 1e-12), color="tab:red")
    ax[2].set_xscale("log")
    ax[2].set_xlabel("verified torque violation [N·m] (1e-12 = none;\n"
                     "forces=qp_forces: with the optimiser's forces)")
    ax[3].barh(ys, np.maximum(solved.drift_m.astype(float), 1e-12), color="tab:purple")
    ax[3].set_xscale("log")
    ax[3].set_xlabel("verified contact drift [m]")
    for a in ax[2:]:
        a.xaxis.set_minor_formatter(NullFormatter())
    for lab, st in zip(ok.label, ok.ipopt_status, strict=True):
        if lab not in set(solved.label):
            ax[0].text(0, idx[lab], f"  {st}", va="center", fontsize=7, color="0.3")
    ax[0].set_yticks(y, ok.label, fontsize=8)
    fig.suptitle("Ablation on the quick 2d-flexing motion (one factor at a time; dense 1 kHz "
                 "verification)", fontsize=10)
    fig.tight_layout()
    savefig(fig, path)


#: rows recorded when a variant was refused as not implemented (re-run once it is)
STALE_REFUSAL = "is not implemented yet"


def _drop_stale_refusals(path) -> int:
    """Remove the rows of variants refused as not implemented from a resumable table.

    E.g. ``forces = qp_forces`` before repro.motion transcribed it, so that
    the sweep runs them; returns how many rows were dropped.
    """
    df = sweeps.load(path)
    if not len(df) or "note" not in df:
        return 0
    stale = df["note"].astype(str).str.contains(STALE_REFUSAL, regex=False)
    if stale.any():
        df[~stale].to_csv(path, index=False, float_format="%.6g")
    return int(stale.sum())


def run(ctx: RunContext) -> dict:
    """Run the 2D motion sweep (resumable) and write its table and figure."""
    ctx.config.update({"base": "2d-flexing (quick settings)",
                       "factors": {k: v[2] for k, v in FACTORS.items()},
                       "certificate": not ctx.quick})
    dropped = _drop_stale_refusals(table_path(ctx, "motion_2d"))
    sw = sweeps.Sweep(NAME, cases(ctx.quick), measure, table_path(ctx, "motion_2d"),
                      seed=ctx.seed,
                      title="Ablation: the quick 2D flexing motion, one factor at a time",
                      note=("Base: the shipped 2d-flexing scenario with its quick settings "
                            "(its method, order, control points, degree and contact mode are "
                            "in every row; closed-form forces).  Violations verified densely "
                            "at 1 kHz with Pinocchio; certificate: rigorous Taylor-model "
                            "check of the torque limits.  contact = eq6 is the paper's Eq. 6 "
                            "taken literally.  forces = qp_forces: contact forces as "
                            "decision variables (force polynomials per interval, exact "
                            "balance equalities, cones on their Bernstein coefficients, cost "
                            "+ force_regularization_weight × ∫Σ‖F‖² dt, whose value is "
                            "force_regularization; cost is the torque part); its viol_* are "
                            "the closed-form forces applied to its motion, its qp_* the "
                            "optimiser's forces (qp_viol_torque_Nm: torques with those forces "
                            "exactly re-balanced; qp_balance_residual_N: the Taylor remainder "
                            "of D2 they leave; qp_certificate: of those torques)."))
    df = sweeps.run_sweep(sw, show_progress=ctx.show_progress)
    figure(df, figure_path(ctx, "motion_2d"))
    ok = df[df.status == "ok"]
    out = {"sweep": sweeps.summary(df), "table": str(sw.results),
           "solved": int(ok.success.astype(bool).sum()), "stale_refusals_rerun": dropped}
    qp = ok[(ok.ablation == "forces") & (ok.value.astype(str) == "qp_forces")]
    base = ok[ok.ablation == "base"]
    if len(qp) and len(base) and bool(qp.success.iloc[0]):
        out["qp_forces"] = {k: (float(qp[k].iloc[0]) if k != "qp_certificate"
                                else str(qp[k].iloc[0]))
                            for k in ("cost", "solve_time_s", "qp_viol_torque_Nm",
                                      "qp_balance_residual_N", "qp_certificate")}
        out["qp_forces"]["cost_ratio_to_base"] = float(qp.cost.iloc[0] / base.cost.iloc[0])
    eq6 = ok[(ok.ablation == "contact") & (ok.value.astype(str) == "eq6")]
    if len(eq6):
        out["eq6_status"] = str(eq6.ipopt_status.iloc[0])
    return out
