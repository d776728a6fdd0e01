"""Ablation ``ablation-contact-qp``: the QP backend used to recompute the contact forces.

The QP backend (and cone linearisation), versus the exact-cone SOCP and the
paper's closed form (Eqs. 9–15).

One case = a force method: a qpsolvers backend with an inner or outer pyramid of 4
or 8 facets (Eq. 9's cost), an exact-cone SOCP backend, or the closed form.  Two
measurements per case:

* the bench-contact test set (3D stances of HRP-2 [and Talos], μ, β/α variants,
  static and dynamic wrenches), solved cold: success rate (Newton–Euler, exact
  Coulomb cone and unilaterality within 1e-6 m g) over the problems the exact-cone
  reference finds feasible, infeasible verdicts on feasible problems, worst cone
  violation [N], median distance to the SOCP forces, median solver-call time [µs];
* the force recomputation along the flexing-like HRP-2 motion (hands-on-table
  phase, D2 from the exact derivatives of the interpolation; the setting of a
  force recomputation on a final motion), warm-started from the previous sample:
  samples solved, worst cone violation [N], median solve time [µs].

Table ``paper_results/ablations/contact_qp.csv``, figure
``figures/ablations_contact_qp.png``.
"""

from __future__ import annotations

import functools
import time
import warnings

import numpy as np
import pandas as pd

from repro.contact import (
    ContactQP,
    ContactSOCP,
    available_qp_solvers,
    available_socp_solvers,
    closed_form,
    cone_violation,
    stance_arrays,
)
from repro.errors import InfeasibleContactError, SolverError
from repro.results import sweeps
from repro.results.plotting import plt, savefig
from repro.studies import RunContext
from repro.studies import _ablations_common as _ac
from repro.studies._ablations_common import contact_test_set, figure_path, table_path
from repro.units import GRAVITY

NAME = "ablation-contact-qp"
RESULTS_DIR = _ac.RESULTS_DIR
RUN_JSON = _ac.run_json("contact_qp")
DESCRIPTION = ("ablation: QP backend and cone linearisation for the contact-force recomputation "
               "(test set + along the motion) vs SOCP and closed form")
DEFAULT_SEED = 7
MU_MOTION = 0.3


def cases(quick: bool, seed: int) -> list[dict]:
    """Closed form; every QP backend × {inner, outer} × {4, 8}; every SOCP backend."""
    out = [{"family": "closed_form", "solver": "numpy", "facets": 0, "inner": True}]
    slow = {"scs", "highs"}
    for s in available_qp_solvers():
        if quick and s not in ("daqp", "quadprog", "proxqp"):
            continue
        for facets in (4, 8):
            for inner in (True, False):
                if s in slow and (facets, inner) != (4, True):
                    continue
                out.append({"family": "qp", "solver": s, "facets": facets, "inner": inner})
    for s in available_socp_solvers():
        if quick and s != "clarabel-native":
            continue
        out.append({"family": "socp", "solver": s, "facets": 0, "inner": True})
    return [{**c, "quick_set": bool(quick), "set_seed": int(seed)} for c in out]


def _make(p: dict, contacts, weight: float):
    if p["family"] == "qp":
        return ContactQP(contacts, solver=p["solver"], facets=p["facets"], inner=p["inner"],
                         weight=weight)
    return ContactSOCP(contacts, solver=p["solver"], weight=weight)


@functools.lru_cache(maxsize=2)
def _references(quick: bool, seed: int) -> dict:
    """Exact-cone reference forces (Clarabel native) of the 3D test problems, or None."""
    problems, _ = contact_test_set(quick, seed)
    ref, cache = {}, {}
    for pr in problems:
        if pr.planar:
            continue
        if pr.group not in cache:
            cache[pr.group] = ContactSOCP(pr.contacts, weight=pr.weight)
        try:
            ref[pr.name] = cache[pr.group].solve(pr.wrench).forces
        except (InfeasibleContactError, SolverError):
            ref[pr.name] = None
    return ref


@functools.lru_cache(maxsize=1)
def _motion_wrenches(quick: bool):
    """Stance (hands-on-table phase, lean posture) and D2 along the flexing-like motion."""
    import repro.models as models
    from repro.dynamics import split
    from repro.studies import _contact_common as cc

    robot = models.load("hrp2")
    post = cc.flexing_postures(robot)
    _, qs, vs, as_, hands = cc.flexing_motion(robot, post, 25 if quick else 100)
    d2 = [np.asarray(split(robot, q, v, a)[1]) for q, v, a, h in
          zip(qs, vs, as_, hands, strict=True) if h]
    return cc.robot_stance(robot, post.lean, True, MU_MOTION), d2, robot.total_mass * GRAVITY


def measure(p: dict, seed: int) -> dict:
    """One force method on the test set (cold) and along the motion (warm-started)."""
    problems, _ = contact_test_set(p["quick_set"], p["set_seed"])
    ref = _references(p["quick_set"], p["set_seed"])
    cache, rows = {}, []
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        for pr in problems:
            if pr.planar:
                continue
            t0 = time.perf_counter()
            try:
                if p["family"] == "closed_form":
                    F = closed_form(pr.contacts, pr.wrench)
                    dt = time.perf_counter() - t0
                else:
                    if pr.group not in cache:
                        cache[pr.group] = _make(p, pr.contacts, pr.weight)
                    obj = cache[pr.group]
                    sol = obj.solve(pr.wrench, warm_start=False) if p["family"] == "qp" \
                        else obj.solve(pr.wrench)
                    F, dt = sol.forces, sol.solve_time
                found = True
            except (InfeasibleContactError, SolverError):
                found, F, dt = False, None, np.nan
            feasible = ref[pr.name] is not None
            row = {"feasible": feasible, "found": found, "t": dt}
            if found:
                from repro.contact import newton_euler_residual, unilaterality_violation
                _, _, mu, _ = stance_arrays(pr.contacts)
                cv = cone_violation(F, mu)
                uv = unilaterality_violation(F)
                ne = newton_euler_residual(pr.contacts, F, pr.wrench)
                tol = 1e-6 * pr.weight
                row.update(cv=cv, ok=bool(cv <= tol and uv <= tol and ne <= tol),
                           dist=float(np.linalg.norm(F - ref[pr.name])
                                      / max(np.linalg.norm(ref[pr.name]), 1e-12))
                           if feasible else np.nan)
            else:
                row.update(cv=np.nan, ok=False, dist=np.nan)
            rows.append(row)
        d = pd.DataFrame(rows)
        feas = d[d.feasible]
        # along the motion, warm-started
        cs, d2s, weight = _motion_wrenches(p["quick_set"])
        obj = None if p["family"] == "closed_form" else _make(p, cs, weight)
        _, _, mu, _ = stance_arrays(cs)
        solved, cvs, ts = 0, [], []
        for w in d2s:
            try:
                if obj is None:
                    t0 = time.perf_counter()
                    F = closed_form(cs, w)
                    ts.append(time.perf_counter() - t0)
                else:
                    sol = obj.solve(w)
                    F = sol.forces
                    ts.append(sol.solve_time)
                solved += 1
                cvs.append(cone_violation(F, mu))
            except (InfeasibleContactError, SolverError):
                pass
    return {
        "testset_problems": int(len(d)), "testset_feasible": int(len(feas)),
        "success_rate": float(feas.ok.mean()) if len(feas) else np.nan,
        "infeasible_verdicts_on_feasible": int((~feas.found).sum()),
        "max_cone_violation_N": float(feas.cv.max()),
        "median_dist_to_socp": float(feas.dist.median()),
        "median_solve_us": float(np.nanmedian(d.t) * 1e6),
        "motion_samples": len(d2s), "motion_solved": solved,
        "motion_max_cone_violation_N": float(max(cvs)) if cvs else np.nan,
        "motion_median_solve_us": float(np.median(ts) * 1e6) if ts else np.nan,
    }


def _label(r) -> str:
    if r.family == "qp":
        return f"{r.solver} {'in' if r.inner else 'out'}{int(r.facets)}"
    if r.family == "socp":
        return f"SOCP {r.solver}"
    return "closed form"


def figure(df: pd.DataFrame, path) -> None:
    """Draw the sweep's table ``df`` (one row per force method) into ``path``."""
    ok = df[df.status == "ok"].copy()
    ok["label"] = [_label(r) for r in ok.itertuples()]
    ok = ok.sort_values(["family", "solver", "facets", "inner"])
    fig, ax = plt.subplots(1, 3, figsize=(15, 0.28 * len(ok) + 1.8), sharey=True)
    y = np.arange(len(ok))
    col = ["tab:gray" if f == "closed_form" else ("tab:blue" if f == "qp" else "tab:red")
           for f in ok.family]
    ax[0].barh(y, 100 * ok.success_rate, color=col)
    ax[0].set_xlabel("test set: success rate [%] (exact cone, NE, F_n ≥ 0)")
    ax[1].barh(y, ok.median_solve_us, color=col)
    ax[1].set_xscale("log")
    ax[1].set_xlabel("test set: median solve time [µs] (cold)")
    ax[2].barh(y, ok.motion_median_solve_us, color=col)
    ax[2].set_xscale("log")
    ax[2].set_xlabel("motion: median solve time [µs] (warm-started)")
    ax[0].set_yticks(y, ok.label, fontsize=7)
    for a in ax:
        a.grid(axis="x", alpha=0.3)
    fig.suptitle("Ablation: QP backend / cone linearisation for the force recomputation "
                 "(blue QP, red SOCP, grey closed form)", fontsize=10)
    fig.tight_layout()
    savefig(fig, path)


def run(ctx: RunContext) -> dict:
    """Run the sweep (resumable) and write its table and figure; returns the summary."""
    ctx.config.update({"quick_set": ctx.quick, "set_seed": ctx.seed, "mu_motion": MU_MOTION,
                       "success_tolerance": "1e-6 m g", "qp_solvers": available_qp_solvers(),
                       "socp_solvers": available_socp_solvers()})
    sw = sweeps.Sweep(
        NAME, cases(ctx.quick, ctx.seed), measure, table_path(ctx, "contact_qp"),
        seed=ctx.seed,
        title="Ablation: QP backend for the contact-force recomputation",
        note=("bench-contact test set (3D), cold solves; success = exact Coulomb cone, "
              "unilaterality and Newton–Euler within 1e-6 m g over the problems the exact-cone "
              "reference (Clarabel native) finds feasible.  motion_*: the hands-on-table phase "
              f"of the flexing-like HRP-2 motion (μ = {MU_MOTION}), warm-started.  Times are "
              "solver-call times [µs] on a shared 2-core machine."))
    df = sweeps.run_sweep(sw, show_progress=ctx.show_progress)
    figure(df, figure_path(ctx, "contact_qp"))
    ok = df[df.status == "ok"]
    q = ok[ok.family == "qp"]
    out = {"sweep": sweeps.summary(df), "table": str(sw.results)}
    if len(q):
        inner = q[q.inner.astype(bool)]
        out["qp_inner_min_success"] = float(inner.success_rate.min())
        out["qp_outer_max_success"] = float(q[~q.inner.astype(bool)].success_rate.max())
        best = inner.loc[inner.motion_median_solve_us.idxmin()]
        out["fastest_inner_qp_motion"] = f"{best.solver} {int(best.facets)} facets"
        out["fastest_inner_qp_motion_us"] = float(best.motion_median_solve_us)
    cf = ok[ok.family == "closed_form"]
    if len(cf):
        out["closed_form_success"] = float(cf.success_rate.iloc[0])
    return out
