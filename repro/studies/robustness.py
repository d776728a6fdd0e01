"""Experiment ``robustness``: the shipped motions under the changes a user makes (issue 17).

For each case (the three 2D cases; the 3D flexing on hrp2 and talos with
``--cases``), a grid of scenario perturbations, one factor at a time around the shipped
scenario:

* ``height`` / ``distance``: the obstacle (table, wall, seat) moved by ±5, ±10, ±15 cm
  (the ``params`` of the key postures that carry it, :data:`CASES`);
* ``duration``: every time (duration, key postures, phases, β ramps) scaled by
  0.7, 0.85, 1.15, 1.3, 1.5 (:func:`repro.motion.solve.slowed`);
* ``mu``: the friction coefficient 0.2, 0.4, 0.6, 0.8.

Contact-sequence variants (one hand, the other hand) exist only on the 3D robots and
are not in this grid (not reached, see the report).

Every variant is built, solved with the paper's method (``method = "taylor"``,
closed-form forces, the scenario's quick spline) and the solver's recovery stages
(:mod:`repro.motion.solve`: elastic diagnosis → warm start, contact guess, slow →
requested duration), then verified (:mod:`repro.verification`, 1 kHz, without the
rigorous certificate); a variant *passes* when the solve succeeded and every verified
violation is within :data:`repro.verification.verify.TOLERANCES`.

**Feasibility is established independently of the NLP**: the key postures are solved
by :mod:`repro.postures` (IK with static balance: an inadmissible posture, with its
cause, makes the variant infeasible as declared), and every key posture must be
statically balanceable on its own stance with the variant's μ (the static balance LP,
:func:`repro.postures.balance_lp`, margin > 0).  This is a necessary condition only (a
motion between balanceable postures may still be infeasible at the requested speed);
the table says which variants the slow stage (1.5× the duration) solved.  The success
rate is reported on the variants feasible by this test; every failure carries its
diagnosis (family, phase, least violation in physical units).

Table ``paper_results/robustness/robustness.csv`` (resumable sweep,
:mod:`repro.results.sweeps`), figure ``figures/robustness.png``.
"""

from __future__ import annotations

import math
import time
from typing import Any

import numpy as np
import pandas as pd

from repro.results import sweeps
from repro.results.plotting import plt, savefig
from repro.studies import RunContext

NAME = "robustness"
DESCRIPTION = ("robustness: obstacle height/distance, duration and mu perturbations of the "
               "2D (and 3D flexing) cases, solved with recovery, verified, diagnosed")
DEFAULT_SEED = 0

#: case -> (key postures carrying the obstacle, height parameter, distance parameter)
CASES: dict[str, tuple[tuple[str, ...], str, str]] = {
    "2d-flexing": (("lean_in", "lean_out"), "height", "distance"),
    "2d-reach-wall": (("lean_in", "lean_out"), "height", "distance"),
    "2d-sit-to-stand": (("start",), "seat_height", "seat_x"),
    "flexing-hrp2": (("lean_in", "lean_out"), "height", "distance"),
    "flexing-talos": (("lean_in", "lean_out"), "height", "distance"),
}
CASES_2D = ("2d-flexing", "2d-reach-wall", "2d-sit-to-stand")
#: factor -> its values (offsets [m] for height/distance, ratios for duration)
FACTORS: dict[str, list[float]] = {
    "height": [-0.15, -0.10, -0.05, 0.05, 0.10, 0.15],
    "distance": [-0.15, -0.10, -0.05, 0.05, 0.10, 0.15],
    "duration": [0.7, 0.85, 1.15, 1.3, 1.5],
    "mu": [0.2, 0.4, 0.6, 0.8],
}
#: the quick grid (make check): one case, the base and the two ends of one factor
QUICK = {"cases": ("2d-flexing",), "factors": {"mu": [0.2, 0.8]}}


def cases(quick: bool, names: tuple[str, ...] = CASES_2D) -> list[dict[str, Any]]:
    """The sweep's cases: per case the base and one variant per factor value."""
    names = QUICK["cases"] if quick else names
    factors = QUICK["factors"] if quick else FACTORS
    out = []
    for c in names:
        out.append({"case": c, "factor": "base", "value": 0.0})
        out += [{"case": c, "factor": f, "value": float(v)} for f, vs in factors.items()
                for v in vs]
    return out


def variant(case: str, factor: str, value: float):
    """The perturbed scenario (module docstring)."""
    from repro.motion import scenario, solve

    sc = scenario.shipped(case, quick=True).with_overrides(constraints={"method": "taylor"})
    if factor == "base":
        return sc
    if factor == "mu":
        return sc.with_overrides(physics={"mu": value})
    if factor == "duration":
        return solve.slowed(sc, value)
    keys, hname, dname = CASES[case]
    raw = sc.to_dict()
    par = hname if factor == "height" else dname
    for k in keys:
        p = raw["postures"][k]["params"]
        base = sc.postures[k].params.get(par) if par not in p else p[par]
        if base is None:
            from repro.errors import ScenarioError

            raise ScenarioError(f"robustness: posture {k!r} of {case} has no parameter {par!r}")
        p[par] = float(base) + value
    return scenario.from_dict(raw, source=sc.source)


def _passes(row: dict[str, Any]) -> bool:
    """The verification's one verdict: a solved motion whose ``verdict`` is ``pass``.

    A row without a verdict (a failed build, an error) does not pass.
    """
    return bool(row.get("success")) and str(row.get("verdict", "")).strip().lower() == "pass"


def _feasibility(pb) -> dict[str, Any]:
    """The independent test: static balance LP at every key posture on its own stance."""
    from repro.motion import diagnosis

    post = diagnosis.check_postures(pb)
    lp = post[post["check"] == "balance_lp"]
    m = float(lp["worst"].min()) if len(lp) else math.nan
    worst = lp.iloc[int(np.argmin(lp["worst"].to_numpy()))] if len(lp) else None
    return {"feasible_lp": bool(len(lp)) and bool((lp["worst"] > 0).all()),
            "lp_margin_N": m, "lp_worst_posture": "" if worst is None else
            f"{worst['posture']} ({worst['where']})"}


def measure(p: dict[str, Any], seed: int) -> dict[str, Any]:
    """Build, check, solve (with recovery), verify one variant."""
    from repro.errors import ReproError
    from repro.motion import diagnosis, pipeline, problem

    t0 = time.perf_counter()
    base = {"feasible_lp": False, "lp_margin_N": math.nan, "lp_worst_posture": "",
            "success": False, "passed": False, "ipopt_status": "", "recovered_by": "",
            "slow_stage": ""}
    try:
        sc = variant(p["case"], p["factor"], p["value"])
        pb = problem.build(sc)
    except ReproError as exc:
        d = diagnosis.from_error(exc, "build")
        return {**base, "ipopt_status": f"not built: {type(exc).__name__}",
                "feasibility": "infeasible (key posture)", **d.columns(),
                "total_time_s": time.perf_counter() - t0}
    fe = _feasibility(pb)
    res = pipeline.run_scenario(sc, out_dir=None, seed=seed, certificate=False)
    row = res.row()
    slow = [s for s in res.solution.extras.get("recovery", []) if s.get("stage") == "slow"]
    keep = ("status", "status_class", "success", "solve_time_s", "iterations", "cost",
            "viol_torque_Nm", "viol_position_rad", "viol_velocity_rad_s", "viol_friction_N",
            "viol_unilaterality_N", "drift_m", *diagnosis.COLUMNS)
    out = {**base, **fe, **{k: row[k] for k in keep if k in row}}
    out["ipopt_status"] = out.pop("status")
    out["passed"] = _passes(row)
    out["slow_stage"] = ("solved" if slow[0].get("success") else "failed") if slow else ""
    out["feasibility"] = "feasible (static LP)" if fe["feasible_lp"] else \
        "infeasible (static LP)"
    out["total_time_s"] = time.perf_counter() - t0
    return out


def figure(df: pd.DataFrame, path) -> None:
    """One panel per case: a cell per (factor, value), coloured by outcome."""
    ok = df[df["status"] == "ok"]
    cases_ = list(dict.fromkeys(ok["case"]))
    fig, axes = plt.subplots(len(cases_), 1, figsize=(12, 1.6 * len(cases_) + 1), squeeze=False)
    colours = {"passed": "tab:green", "solved, not verified": "tab:olive",
               "failed (feasible)": "tab:red", "failed (infeasible)": "0.7"}
    for ax, c in zip(axes[:, 0], cases_, strict=True):
        d = ok[ok["case"] == c].reset_index(drop=True)
        for i, r in d.iterrows():
            if r["passed"]:
                k = "passed"
            elif r["success"]:
                k = "solved, not verified"
            else:
                k = "failed (feasible)" if r["feasible_lp"] else "failed (infeasible)"
            ax.bar(i, 1, color=colours[k], edgecolor="k", width=0.9)
            lab = r["diagnosis_family"] if not r["success"] else ""
            ax.text(i, 0.5, str(lab).replace(":", "\n"), ha="center", va="center",
                    fontsize=6, rotation=90)
        ax.set_xticks(range(len(d)), [f"{f}\n{v:+g}" if f in ("height", "distance") else
                                      (f"{f}\n×{v:g}" if f == "duration" else
                                       (f"{f}\n{v:g}" if f == "mu" else "base"))
                                      for f, v in zip(d["factor"], d["value"], strict=True)],
                      fontsize=7)
        ax.set_yticks([])
        ax.set_title(c, fontsize=9, loc="left")
    handles = [plt.Rectangle((0, 0), 1, 1, color=v) for v in colours.values()]
    fig.legend(handles, list(colours), loc="lower center", ncol=4, fontsize=8)
    fig.suptitle("Robustness: perturbed scenarios solved (paper's method + recovery) and "
                 "verified; failures labelled with the diagnosed family", fontsize=10)
    fig.tight_layout(rect=(0, 0.05, 1, 0.95))
    savefig(fig, path)


def summarise(df: pd.DataFrame) -> dict[str, Any]:
    """Success rate on the independently feasible variants, and every failure."""
    d = df[df["status"] == "ok"]
    feas = d[d["feasible_lp"].astype(bool)]
    n, k = len(feas), int(feas["passed"].astype(bool).sum())
    fails = d[~d["passed"].astype(bool)]
    return {"variants": int(len(d)), "feasible": n, "passed_feasible": k,
            "success_rate_feasible": (k / n) if n else math.nan,
            "passed_all": int(d["passed"].astype(bool).sum()),
            "recovered": int((d["recovered_by"].fillna("").astype(str) != "").sum()),
            "passed_by_variant": {f"{r['case']}/{r['factor']}={r['value']:g}":
                                  bool(r["passed"]) for r in d.to_dict("records")},
            "failures_diagnosed": bool(all(str(r.get("diagnosis", "")) not in
                                           ("", "none", "not run", "nan")
                                           for r in fails[~fails["success"].astype(bool)]
                                           .to_dict("records"))) if len(fails) else True,
            "failures": [{c: r.get(c) for c in ("case", "factor", "value", "feasible_lp",
                                                 "ipopt_status", "diagnosis", "diagnosis_family",
                                                 "diagnosis_phase", "diagnosis_violation",
                                                 "diagnosis_unit", "diagnosis_message")}
                         for r in fails.to_dict("records")]}


def run(ctx: RunContext, names: tuple[str, ...] = CASES_2D) -> dict[str, Any]:
    """Run the sweep (resumable) and write its table and figure."""
    ctx.config.update({"cases": list(QUICK["cases"] if ctx.quick else names),
                       "factors": QUICK["factors"] if ctx.quick else FACTORS,
                       "method": "taylor (quick spline of each scenario)",
                       "recovery": "scenario default (elastic, contacts, slow)"})
    path = ctx.results_dir / "robustness.csv"
    sw = sweeps.Sweep(NAME, cases(ctx.quick, names), measure, path, seed=ctx.seed,
                      title="Robustness of the shipped motions to a user's changes",
                      note=("One factor at a time around each shipped scenario (quick spline, "
                            "method taylor, closed-form forces, recovery stages on). "
                            "feasible_lp: every key posture statically balanceable (LP) with "
                            "the variant's mu, an independent necessary condition; passed: "
                            "solved and every verified violation within the suite's "
                            "tolerances; diagnosis_*: the elastic diagnosis of a failed "
                            "direct solve."))
    t0 = time.perf_counter()
    df = sweeps.run_sweep(sw, show_progress=ctx.show_progress)
    wall = time.perf_counter() - t0
    figure(df, ctx.figure("robustness.png"))
    out = summarise(df)
    out["sweep"] = sweeps.summary(df)
    out["sweep_wall_s"] = wall
    out["table"] = str(path)
    return out
