"""Experiment ``peer-drake``: Drake's sampled effort bounds versus repro's continuous bounds.

Issue 11.  The same fixed-base problems (:mod:`repro.peers.problems`: planar
2- and 3-link arms, ``hrp2_2d`` rooted at the feet leaning forward) are solved

* by Drake's ``KinematicTrajectoryOptimization`` (same cubic B-spline, same
  control points, same position/velocity hull constraints, same exact cost
  ∫ Σ q̈² dt, duration fixed) with ``AddEffortBoundsAtNormalizedTimes`` at N
  uniform sample times, N from fewer than the control points to many more,
  with Drake's default solver (SNOPT) and with IPOPT;
* by ``repro`` (:mod:`repro.peers.fixed_base`, IPOPT through CasADi) with the
  paper's Taylor-Bernstein rows (``taylor``) and their rigorous version
  (``taylor_model``: limits tightened by the Taylor-model remainder margins
  until the certificate proves them).

Every solution is verified by the same code (:func:`repro.peers.verify.verify`):
Pinocchio's RNEA on a 10 kHz grid (max torque violation in N·m and in % of the
limit), position/velocity violations, boundary conditions, the achieved cost,
and the certificate of :func:`repro.continuous.certify`.  Solve times of both
tools are measured in the same run (same process, sequentially).
"""

from __future__ import annotations

import time

import numpy as np
import pandas as pd

from repro.errors import ReproError
from repro.peers import drake as dk
from repro.peers import fixed_base as fb
from repro.peers import problems as pp
from repro.peers.verify import dense_torques, verify
from repro.plotting import plt, savefig
from repro.progress import progress
from repro.tables import write_table

NAME = "peer-drake"
DESCRIPTION = ("Drake KinematicTrajectoryOptimization (effort bounds at N samples) vs repro "
               "taylor / taylor_model, verified by Pinocchio at 10 kHz")
DEFAULT_SEED = 11

FULL = {"problems": ["arm2", "arm3", "hrp2_lean"], "samples": [4, 8, 16, 32, 64, 128],
        "drake_solvers": ["default", "ipopt"], "order": 4, "per_span": 2,
        "expansion": "mid", "rate": 10_000.0, "certify_order": 6, "certify_max_depth": 6,
        "max_rounds": 6, "inflate": 1.25, "n_ctrl": {}}
QUICK = {**FULL, "problems": ["arm2", "hrp2_lean"], "samples": [4, 16],
         "drake_solvers": ["default"], "n_ctrl": {}}


def _row(prob: pp.PeerProblem, sol, ver) -> dict:
    return {
        "problem": prob.name, "tool": sol.tool, "method": sol.method, "solver": sol.solver,
        "N": sol.params.get("N", np.nan), "order": sol.params.get("order", np.nan),
        "intervals": sol.params.get("intervals", np.nan),
        "rounds": sol.params.get("rounds", np.nan), "n_ctrl": prob.n_ctrl,
        "success": sol.success, "status": sol.status,
        "build_time_s": sol.build_time, "solve_time_s": sol.solve_time,
        "total_time_s": sol.build_time + sol.solve_time,
        "cost": ver.cost, "tool_objective": sol.objective, "duration_s": sol.duration,
        "max_torque_violation_Nm": ver.max_torque_violation,
        "max_torque_violation_pct": ver.max_torque_violation_pct,
        "max_torque_ratio": ver.max_torque_ratio,
        "max_position_violation_rad": ver.max_position_violation,
        "max_velocity_violation_rad_s": ver.max_velocity_violation,
        "boundary_error": ver.boundary_error,
        "certificate": ver.certificate,
        "cert_proved": ver.certificate_counts.get("proved", 0),
        "cert_violated": ver.certificate_counts.get("violated", 0),
        "cert_undecided": ver.certificate_counts.get("undecided", 0),
        "certified_excess_Nm": ver.certificate_excess,
    }


def _summary(df: pd.DataFrame) -> pd.DataFrame:
    """Per problem: repro taylor_model against Drake (default solver) in the same run."""
    rows = []
    for name, g in df.groupby("problem", sort=False):
        tm = g[(g.tool == "repro") & (g.method == "taylor_model")]
        dr = g[(g.tool == "drake") & (g.solver == "SNOPT")]
        if dr.empty:
            dr = g[g.tool == "drake"]
        if tm.empty or dr.empty:
            continue
        t = tm.iloc[0]
        ok = dr[dr.max_torque_violation_pct < 1.0]
        n1 = ok.sort_values("N").iloc[0] if len(ok) else None
        med = float(np.median(dr.solve_time_s))
        rows.append({
            "problem": name, "drake_solver": dr.solver.iloc[0],
            "repro_certificate": t.certificate, "repro_solve_s": t.solve_time_s,
            "repro_build_s": t.build_time_s, "repro_cost": t.cost,
            "drake_median_solve_s": med, "ratio_repro_to_drake_median": t.solve_time_s / med,
            "N_under_1pct": np.nan if n1 is None else n1.N,
            "drake_solve_at_N_1pct_s": np.nan if n1 is None else n1.solve_time_s,
            "ratio_repro_to_drake_at_N_1pct": (np.nan if n1 is None
                                               else t.solve_time_s / n1.solve_time_s),
            "ratio_total_time_at_N_1pct": (np.nan if n1 is None else
                                           t.total_time_s / n1.total_time_s),
            "drake_cost_at_N_1pct": np.nan if n1 is None else n1.cost,
            "drake_max_violation_pct_smallest_N": float(
                dr.sort_values("N").iloc[0].max_torque_violation_pct),
            "drake_max_violation_pct_largest_N": float(
                dr.sort_values("N").iloc[-1].max_torque_violation_pct),
            "drake_certified_runs": int((dr.certificate == "proved").sum()),
            "drake_runs": len(dr),
        })
    return pd.DataFrame(rows)


def _figure_torques(ctx, probs, sols, path_name: str) -> None:
    fig, axes = plt.subplots(len(probs), 1, figsize=(9.0, 3.2 * len(probs)), squeeze=False)
    for ax, prob in zip(axes[:, 0], probs, strict=True):
        mine = [s for s in sols if s.problem == prob.name]
        drake = [s for s in mine if s.tool == "drake" and s.solver == "SNOPT"] or \
            [s for s in mine if s.tool == "drake"]
        drake = sorted(drake, key=lambda s: s.params["N"])
        picks = [drake[0]] + ([drake[len(drake) // 2]] if len(drake) > 2 else [])
        tm = [s for s in mine if s.method == "taylor_model"]
        # the joint with the largest relative torque in the coarsest Drake solution
        _, _, _, _, tau0 = dense_torques(prob, picks[0].P, ctx.config["rate"])
        j = int(np.argmax(np.max(np.abs(tau0) / prob.torque_limit, axis=0)))
        lim = prob.torque_limit[j]
        colors = ["tab:red", "tab:orange"]
        for s, c in zip(picks, colors, strict=False):
            t, _, _, _, tau = dense_torques(prob, s.P, ctx.config["rate"])
            ax.plot(t, tau[:, j], color=c, lw=1.3,
                    label=f"Drake, effort bounds at N = {s.params['N']} ({s.solver})")
            ts = s.sample_times
            ax.plot(ts, np.interp(ts, t, tau[:, j]), "o", color=c, ms=4)
        for s in tm:
            t, _, _, _, tau = dense_torques(prob, s.P, ctx.config["rate"])
            ax.plot(t, tau[:, j], color="tab:blue", lw=1.6,
                    label=f"repro taylor_model ({s.status.split(' ')[0]})")
        ax.axhline(lim, color="k", ls="--", lw=1.0)
        ax.axhline(-lim, color="k", ls="--", lw=1.0, label=f"limit ±{lim:g} N·m")
        ax.set_title(f"{prob.name}: joint '{prob.joint_names[j]}' (dots: Drake's sample times)")
        ax.set_xlabel("t [s]")
        ax.set_ylabel("τ [N·m]")
        ax.legend(fontsize=7, loc="best")
        ax.grid(alpha=0.3)
    fig.tight_layout()
    savefig(fig, ctx.figure(path_name))


def _figure_sweep(ctx, df: pd.DataFrame, path_name: str) -> None:
    probs = list(dict.fromkeys(df.problem))
    fig, axes = plt.subplots(2, len(probs), figsize=(4.2 * len(probs), 6.4), squeeze=False)
    for k, name in enumerate(probs):
        g = df[df.problem == name]
        ax, bx = axes[0, k], axes[1, k]
        for solver, m in (("SNOPT", "o-"), ("Ipopt", "s--")):
            d = g[(g.tool == "drake") & (g.solver == solver)].sort_values("N")
            if d.empty:
                continue
            ax.semilogx(d.N, np.maximum(d.max_torque_violation_pct, 1e-4), m, base=2,
                        label=f"Drake {solver}")
            bx.loglog(d.N, d.solve_time_s, m, base=2, label=f"Drake {solver}")
        for method, c in (("taylor", "tab:green"), ("taylor_model", "tab:blue")):
            r = g[(g.tool == "repro") & (g.method == method)]
            if len(r):
                bx.axhline(r.solve_time_s.iloc[0], color=c, label=f"repro {method}")
                ax.axhline(max(r.max_torque_violation_pct.iloc[0], 1e-4), color=c, ls=":",
                           label=f"repro {method}")
        ax.axhline(1.0, color="k", lw=0.8, ls="--")
        ax.set_yscale("log")
        ax.set_title(f"{name}: verified violation (10 kHz)")
        ax.set_xlabel("Drake sample count N")
        ax.set_ylabel("max |τ| excess [% of limit] (floor 1e-4)")
        bx.set_title(f"{name}: solve time")
        bx.set_xlabel("Drake sample count N")
        bx.set_ylabel("solve time [s]")
        for a in (ax, bx):
            a.grid(alpha=0.3, which="both")
            a.legend(fontsize=7)
    fig.tight_layout()
    savefig(fig, ctx.figure(path_name))


def run(ctx) -> dict:
    """Run the comparison (see the module docstring); returns the summary numbers."""
    cfg = QUICK if ctx.quick else FULL
    ctx.config.update({k: v for k, v in cfg.items()})
    if not dk.available():
        raise ReproError("peer-drake needs Drake: pip install -e '.[peers]'")
    ctx.config["drake_version"] = dk.version()
    rows, sols, probs = [], [], []
    vkw = dict(rate=cfg["rate"], certify_order=cfg["certify_order"],
               certify_max_depth=cfg["certify_max_depth"])
    t_start = time.perf_counter()
    for name in progress(cfg["problems"], desc="problems", enabled=ctx.show_progress):
        prob = pp.get(name)
        if name in cfg["n_ctrl"]:
            prob = prob.with_settings(n_ctrl=cfg["n_ctrl"][name])
        probs.append(prob)
        # repro: one NLP, both methods
        nlp = fb.FixedBaseNLP(prob, cfg["order"], cfg["per_span"], cfg["expansion"])
        for method in ("taylor", "taylor_model"):
            s = fb.solve(prob, method, cfg["order"], cfg["per_span"], cfg["expansion"],
                         max_rounds=cfg["max_rounds"], inflate=cfg["inflate"],
                         certify_order=cfg["certify_order"],
                         certify_max_depth=cfg["certify_max_depth"], nlp=nlp)
            sols.append(s)
            rows.append(_row(prob, s, verify(prob, s.P, nlp.edges, **vkw)))
        pc = dk.build_plant(prob)
        for solver in cfg["drake_solvers"]:
            for N in cfg["samples"]:
                s = dk.solve(prob, int(N), solver, pc)
                sols.append(s)
                rows.append(_row(prob, s, verify(prob, s.P, nlp.edges, **vkw)))
    df = pd.DataFrame(rows)
    note = ("All solutions verified by the same code: scipy B-spline + Pinocchio rnea at "
            f"{cfg['rate']:g} Hz (violation of |τ| <= τ_max in N·m and % of the limit), "
            "position/velocity violations, boundary error, cost ∫Σq̈² dt [rad²/s³] by "
            "Gauss-Legendre; certificate = repro.continuous.certify (Taylor models of order "
            f"{cfg['certify_order']}, depth {cfg['certify_max_depth']}) on the repro "
            "intervals. build_time = problem construction (CasADi graph + IPOPT for repro; "
            "URDF parse is shared and excluded for Drake), solve_time = solver call(s) "
            "(taylor_model: every round, margins and in-loop certificates). Same process, "
            "sequential runs. Drake " + dk.version())
    write_table(df, ctx.results_dir / "results.csv",
                title="peer-drake: Drake sampled effort bounds vs repro continuous bounds",
                note=note)
    summ = _summary(df)
    write_table(summ, ctx.results_dir / "summary.csv",
                title="peer-drake: repro taylor_model vs Drake (default solver), same run",
                note="ratio = repro taylor_model solve time / Drake solve time; N_under_1pct "
                     "= smallest N of the sweep whose verified violation is < 1 % of the "
                     "limit (NaN: none).  Aims of issue 11: ratio to the median <= 3, "
                     "ratio at N_under_1pct < 1.")
    _figure_torques(ctx, probs, sols, "peer_drake_torques.png")
    _figure_sweep(ctx, df, "peer_drake_sweep.png")
    out = {"wall_time_s": time.perf_counter() - t_start, "runs": len(df)}
    for r in summ.to_dict("records"):
        p = r["problem"]
        for k in ("repro_certificate", "repro_solve_s", "ratio_repro_to_drake_median",
                  "N_under_1pct", "ratio_repro_to_drake_at_N_1pct",
                  "drake_max_violation_pct_smallest_N", "drake_certified_runs"):
            v = r[k]
            out[f"{p}.{k}"] = v if isinstance(v, str) else float(v)
    return out
