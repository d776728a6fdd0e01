"""Ablation ``ablation-flexing``: the HRP-2 grids on the 3D flexing motion (``make paper``).

Base: the shipped ``flexing-hrp2`` scenario on its coarse ``[quick]`` spline (9 knot
spans of 1/3 s, the resolution of ``make flexing``: one solve takes 2-6 min here; the
file's own 15 spans take about 22 min).  Every case runs the whole chain
(:func:`repro.motion.pipeline.run_scenario`: the motion transcription
:mod:`repro.motion.transcription`
solved by IPOPT, the dense 1 kHz verification with Pinocchio, the rigorous certificate of
the torque limits, sphere-pair self-collision):

* ``order_x_intervals``: the paper's ``taylor`` rows with Taylor order n ∈ {2, …, 6} ×
  intervals per knot span ∈ {1, 2} (the same order for the drift and collision
  polynomials);
* ``derivative_path``: the ``chebyshev`` rows (the same interpolant) differentiated by
  Pinocchio's analytic derivatives (``pinocchio``, the default of that method) or by
  CasADi's AD of the generic RNEA at the nodes (``casadi``): same NLP, same iterates up
  to rounding, different time per iteration;
* ``expansion``: the Taylor polynomial about each interval's midpoint instead of its
  start (the paper), with 1 and 2 intervals per span (order 4); the ``expansion``
  column is empty for the other rows, which expand about the start;
* ``mu``: the friction coefficient of every contact (the scenario: 0.3);
* ``beta_hands``: β of Eq. 9 on both hands (the scenario: 1; β = 3 makes the key
  posture itself inadmissible, see the scenario file).

Measured per case: IPOPT status, solve time [s] (summed over the drift-continuation
stages), iterations, time per iteration in function evaluations and in linear algebra
[s], rows, cost, verified maximum violations (torque [N·m], position [rad], velocity
[rad/s], friction and unilaterality [N], collision [m]), contact drift [m], certificate
verdict, active torque limits.  Table ``paper_results/ablations/flexing.csv``, figure
``figures/ablations_flexing.png``.

Quick run (tests, CI): one case (chebyshev rows with the CasADi derivative path, IPOPT
limited to 3 iterations, no certificate): the plumbing, reported as a failed solve.
"""

from __future__ import annotations

import os
from typing import Any

import numpy as np
import pandas as pd
from matplotlib.ticker import NullFormatter

from repro.results import sweeps
from repro.results.plotting import plt, savefig
from repro.studies import RunContext
from repro.studies import _ablations_common as _ac
from repro.studies._ablations_common import figure_path, table_path

NAME = "ablation-flexing"
RESULTS_DIR = _ac.RESULTS_DIR
RUN_JSON = _ac.run_json("flexing")
DESCRIPTION = ("ablation (make paper): HRP-2 flexing (3D) — Taylor order x intervals, "
               "derivative path, mu, beta of the hands; every case solved and verified")
DEFAULT_SEED = 0
SCENARIO = "flexing-hrp2"
ORDERS = (2, 3, 4, 5, 6)
INTERVALS_PER_SPAN = (1, 2)
#: one-factor cases: ablation -> values (the base: taylor, order 4, 2 intervals per span)
FACTORS: dict[str, tuple[Any, ...]] = {
    "derivative_path": ("pinocchio", "casadi"),
    "expansion": ("mid",),
    "mu": (0.5,),
    "beta_hands": (0.5,),
}
HANDS = ("r_hand", "l_hand")


def _base_case() -> dict[str, Any]:
    return {"ablation": "order_x_intervals", "method": "taylor", "order": 4,
            "intervals_per_span": 2, "derivative_path": "auto", "mu": 0.3, "beta_hands": 1.0,
            "max_iter": 0, "run_certificate": True}


def cases(quick: bool) -> list[dict[str, Any]]:
    """The order × intervals grid, then the one-factor cases.

    ``max_iter`` 0 is the scenario's own limit.
    """
    base = _base_case()
    if quick:
        # a smoke run: 3 iterations, reported as failed, without the recovery stages
        # (their elastic diagnosis and re-solves took 8 of the run's 8 minutes in CI)
        return [{**base, "ablation": "derivative_path", "method": "chebyshev",
                 "derivative_path": "casadi", "max_iter": 3, "run_certificate": False,
                 "recovery": "none"}]
    out = [{**base, "order": o, "intervals_per_span": k}
           for k in INTERVALS_PER_SPAN for o in ORDERS]
    for dp in FACTORS["derivative_path"]:
        out.append({**base, "ablation": "derivative_path", "method": "chebyshev",
                    "derivative_path": dp})
    # (the expansion key is only in these cases' parameters: the others' are the paper's
    # start, and adding the key to them would change their case keys and re-run them)
    out += [{**base, "ablation": "expansion", "expansion": v, "intervals_per_span": k}
            for v in FACTORS["expansion"] for k in INTERVALS_PER_SPAN]
    out += [{**base, "ablation": "mu", "mu": float(v)} for v in FACTORS["mu"]]
    out += [{**base, "ablation": "beta_hands", "beta_hands": float(v)}
            for v in FACTORS["beta_hands"]]
    return out


def scenario_of(p: dict[str, Any]):
    """The quick flexing-hrp2 scenario with one case's settings."""
    from repro.motion import scenario

    sc = scenario.shipped(SCENARIO, quick=True)
    raw = sc.to_dict()
    raw["constraints"].update(method=p["method"], order=int(p["order"]),
                              intervals_per_span=int(p["intervals_per_span"]),
                              derivative_path=p["derivative_path"],
                              expansion=p.get("expansion", "start"))
    raw["physics"]["mu"] = float(p["mu"])
    for h in HANDS:
        raw["contacts"][h]["beta"] = float(p["beta_hands"])
    if int(p["max_iter"]) > 0:
        raw["solver"]["max_iter"] = int(p["max_iter"])
    if p.get("recovery") == "none":
        raw["solver"]["recovery"] = []
    return scenario.from_dict(raw, source=sc.source)


def measure(p: dict[str, Any], seed: int) -> dict[str, Any]:
    """Build, solve, verify one case (a failed solve is a row with success = False)."""
    from repro.motion import pipeline

    sc = scenario_of(p)
    r = pipeline.run_scenario(sc, out_dir=None, seed=seed, certificate=bool(p["run_certificate"]))
    row = r.row()
    keep = ("status", "success", "solve_time_s", "iterations", "cost", "viol_torque_Nm",
            "viol_position_rad", "viol_velocity_rad_s", "viol_friction_N",
            "viol_unilaterality_N", "drift_m", "certificate", "n_variables", "n_constraints",
            "active_torque_limits", "dynamic_ratio", "socp_infeasible_samples")
    out = {("ipopt_status" if k == "status" else k): row[k] for k in keep}
    d = r.solve_details()
    out.update({
        "torque_path": r.problem.torque.path, "torque_polynomial": r.problem.torque.polynomial,
        "n_intervals": int(r.problem.n_intervals),
        **{k: d[k] for k in ("solves", "t_function_per_iter_s", "t_linear_algebra_per_iter_s",
                             "build_time_s", "verify_time_s", "viol_collision_m",
                             "min_distance_m")},
    })
    return out


def figure(df: pd.DataFrame, path) -> None:
    """Draw the sweep's table ``df`` into ``path``."""
    ok = df[df.status == "ok"].copy()
    for c in ("solve_time_s", "cost", "viol_torque_Nm", "drift_m", "success", "ipopt_status"):
        if c not in ok:
            ok[c] = np.nan
    fig, ax = plt.subplots(2, 4, figsize=(17, 8))
    grid = ok[ok.ablation == "order_x_intervals"]
    for k, g in grid.groupby("intervals_per_span"):
        g = g.sort_values("order")
        good = g[g.success.astype(bool)]
        for a, col in zip(ax[0], ("solve_time_s", "cost", "viol_torque_Nm", "drift_m"),
                          strict=True):
            y = good[col].astype(float)
            if col in ("viol_torque_Nm", "drift_m"):
                y = np.maximum(y, 1e-9)
            a.plot(good.order, y, "o-", label=f"{k} interval(s) per span")
        bad_cert = good[good.certificate.astype(str) == "violated"]
        ax[0, 2].plot(bad_cert.order, np.maximum(bad_cert.viol_torque_Nm.astype(float), 1e-9),
                      "x", color="k", ms=10, label="certificate violated" if k == 1 else None)
        bad = g[~g.success.astype(bool)]
        for o, st in zip(bad.order, bad.ipopt_status, strict=True):
            ax[0, 0].annotate(f"n={o}, {k}/span: {st}", (o, 0), fontsize=7, color="0.3",
                              xytext=(0, 10 + 8 * k), textcoords="offset points")
    labels = {"solve_time_s": "IPOPT solve time [s]", "cost": "cost ∫‖Γ‖² dt",
              "viol_torque_Nm": "verified torque violation [N·m]\n(1e-9 = none)",
              "drift_m": "verified contact drift [m]"}
    for a, col in zip(ax[0], labels, strict=True):
        a.set_xlabel("Taylor order n")
        a.set_title(labels[col], fontsize=9)
        if col in ("viol_torque_Nm", "drift_m"):
            a.set_yscale("log")
            a.yaxis.set_minor_formatter(NullFormatter())
    if len(grid):
        ax[0, 0].legend(fontsize=8)
        ax[0, 2].legend(fontsize=8)
    one = ok[ok.ablation != "order_x_intervals"].copy()
    base = grid[(grid.order == 4) & (grid.intervals_per_span == 2)]
    one = pd.concat([base.assign(label="base (taylor, n=4, 2/span)"),
                     one.assign(label=[_label(r) for r in one.itertuples()])])
    y = np.arange(len(one))
    solved = one.success.astype(bool).to_numpy()
    for a, col, color in zip(ax[1], ("solve_time_s", "t_function_per_iter_s",
                                     "viol_torque_Nm", "viol_friction_N"),
                             ("tab:blue", "tab:orange", "tab:green", "tab:red"), strict=True):
        if col not in one:
            continue
        vals = one[col].astype(float).to_numpy()
        a.barh(y[solved], vals[solved], color=color)
        a.set_yticks(y, one.label if a is ax[1, 0] else [""] * len(one), fontsize=8)
        a.set_title({"solve_time_s": "IPOPT solve time [s]",
                     "t_function_per_iter_s": "function evaluations per iteration [s]",
                     "viol_torque_Nm": "verified torque violation [N·m]",
                     "viol_friction_N": "verified friction violation [N]"}[col], fontsize=9)
    for yi, ok_, st in zip(y, solved, one.ipopt_status, strict=True):
        if not ok_:
            ax[1, 0].text(0, yi, f"  FAILED: {st}", va="center", fontsize=7, color="0.3")
    fig.suptitle("Ablation on the HRP-2 flexing motion (3D, coarse spline; every case solved by "
                 "IPOPT and verified at 1 kHz with Pinocchio)", fontsize=10)
    fig.tight_layout()
    savefig(fig, path)


def _label(r) -> str:
    if r.ablation == "derivative_path":
        return f"chebyshev rows, derivatives: {r.derivative_path}"
    if r.ablation == "expansion":
        return f"expansion = mid, {int(r.intervals_per_span)}/span"
    return f"{r.ablation} = {getattr(r, r.ablation)}"


def run(ctx: RunContext) -> dict:
    """Run the HRP-2 grids (resumable) and write their table and figure."""
    ctx.config.update({"base": f"{SCENARIO} ([quick] coarse spline), taylor order 4, "
                               "2 intervals per span",
                       "orders": list(ORDERS), "intervals_per_span": list(INTERVALS_PER_SPAN),
                       "factors": {k: list(v) for k, v in FACTORS.items()}})
    path = table_path(ctx, "flexing")
    jobs = int(os.environ.get("REPRO_JOBS", "1") or 1)
    ctx.config["jobs"] = jobs
    sw = sweeps.Sweep(NAME, cases(ctx.quick), measure, path, seed=ctx.seed,
                      title="Ablation: the HRP-2 flexing motion (3D), order × intervals and "
                            "one factor at a time",
                      note=("Base: the shipped flexing-hrp2 scenario on its coarse [quick] "
                            "spline (9 spans of 1/3 s), taylor rows of order 4 with 2 intervals "
                            "per span, μ = 0.3, β = 1. Each row: one IPOPT solve chain (drift "
                            "continuation included) and the dense 1 kHz verification with "
                            "Pinocchio and the closed-form forces; certificate = rigorous "
                            "Taylor-model check of the torque limits. success = False rows are "
                            "FAILED solves: their verified numbers describe the last iterate. "
                            "expansion: empty = about each interval's start (the paper). "
                            "derivative_path rows: the chebyshev interpolant differentiated by "
                            "Pinocchio (analytic) or by CasADi (AD at the nodes). Times: "
                            f"this {os.cpu_count()}-core machine with {jobs} case(s) at a time "
                            "(JOBS), so a solve shares the machine with the others."))
    df = sweeps.run_sweep(sw, show_progress=ctx.show_progress)
    figure(df, figure_path(ctx, "flexing"))
    ok = df[df.status == "ok"]
    out: dict[str, Any] = {"sweep": sweeps.summary(df), "table": str(path),
                           "solved": int(ok.success.astype(bool).sum()) if len(ok) else 0}
    dp = ok[ok.ablation == "derivative_path"]
    if len(dp) == 2 and dp.success.astype(bool).all():
        a = dp.set_index("derivative_path")
        out["derivative_path"] = {
            "cost_rel_difference": float(abs(a.cost["casadi"] - a.cost["pinocchio"])
                                         / a.cost["pinocchio"]),
            "iterations": {k: int(v) for k, v in a.iterations.items()},
            "function_time_per_iter_ratio_casadi_to_pinocchio": float(
                a.t_function_per_iter_s["casadi"] / a.t_function_per_iter_s["pinocchio"])}
    grid = ok[ok.ablation == "order_x_intervals"]
    if len(grid):
        out["grid_solved"] = {f"n{int(r.order)}x{int(r.intervals_per_span)}": bool(r.success)
                              for r in grid.itertuples()}
    return out
