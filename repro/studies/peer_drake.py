"""Experiment ``peer-drake``: Drake's sampled effort bounds versus repro's continuous bounds.

Issue 11.  The same fixed-base problems (:mod:`repro.peers.problems`: planar
2- and 3-link arms, ``hrp2_2d`` rooted at the feet leaning forward) are solved

* by Drake's ``KinematicTrajectoryOptimization`` (same cubic B-spline, same
  control points, same position/velocity hull constraints, same exact cost
  ∫ Σ q̈² dt, duration fixed) with ``AddEffortBoundsAtNormalizedTimes`` at N
  uniform sample times, N from fewer than the control points to many more,
  with Drake's default solver (SNOPT) and with IPOPT;
* by ``repro`` (the one motion core, :mod:`repro.motion`, through
  :mod:`repro.studies._peer_core`: IPOPT through CasADi, exact Hessian) with the
  paper's Taylor-Bernstein rows (``taylor``) and their rigorous version
  (``taylor_model``: limits tightened by the Taylor-model remainder margins
  until the certificate proves them).  Main setting: order-4 Taylor polynomials
  about each interval's midpoint, 2 intervals per knot span (the remainder of
  a midpoint expansion is ~2^5 smaller); the paper's own setting (expansion at
  the interval start) is run once too, with 4 intervals per span
  (``expansion`` column "start").

Every solution is verified by the same code (:func:`repro.peers.verify.verify`):
Pinocchio's RNEA on a 10 kHz grid (max torque violation in N·m and in % of the
limit), position/velocity violations, boundary conditions, the achieved cost,
and the certificate of :func:`repro.bounds.certify`.  Solve times of both
tools are measured in the same run (same process, sequentially).
"""

from __future__ import annotations

import time
from functools import partial

import numpy as np
import pandas as pd

from repro.errors import ReproError
from repro.peers import drake as dk
from repro.peers import problems as pp
from repro.peers.verify import dense_torques, verify
from repro.results.plotting import plt, savefig
from repro.results.progress import progress
from repro.results.tables import write_table
from repro.studies import _peer_core as core

NAME = "peer-drake"
DESCRIPTION = ("Drake KinematicTrajectoryOptimization (effort bounds at N samples) vs repro "
               "taylor / taylor_model, verified by Pinocchio at 10 kHz")
DEFAULT_SEED = 11

FULL = {"problems": ["arm2", "arm3", "hrp2_lean"], "samples": [4, 8, 16, 32, 64, 128],
        "drake_solvers": ["default", "ipopt"], "order": 4, "per_span": 2,
        "expansion": "mid", "rate": 10_000.0, "certify_order": 6, "certify_max_depth": 6,
        "max_rounds": 6, "inflate": 1.25, "n_ctrl": {}, "timing_repeats": 3,
        # extra [solver] fields of the core's scenario for the repro solves (the core's
        # IPOPT already runs mu_strategy = adaptive)
        "repro_ipopt": {},
        # the paper's own expansion point (interval start), finer intervals; solved once
        "paper_variant": {"expansion": "start", "per_span": 4}}
QUICK = {**FULL, "problems": ["arm2", "hrp2_lean"], "samples": [4, 16],
         "drake_solvers": ["default"], "n_ctrl": {}, "timing_repeats": 1,
         "paper_variant": None}


def _row(prob: pp.PeerProblem, sol, ver) -> dict:
    return {
        "problem": prob.name, "tool": sol.tool, "method": sol.method, "solver": sol.solver,
        "N": sol.params.get("N", np.nan), "order": sol.params.get("order", np.nan),
        "intervals": sol.params.get("intervals", np.nan),
        "expansion": sol.params.get("expansion", ""),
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


def _summary(df: pd.DataFrame, main: str) -> pd.DataFrame:
    """Per problem: repro taylor_model against Drake (default solver) in the same run."""
    rows = []
    for name, g in df.groupby("problem", sort=False):
        tm = g[(g.tool == "repro") & (g.method == "taylor_model") & (g.expansion == main)]
        dr = g[(g.tool == "drake") & (g.solver == "SNOPT")]
        if dr.empty:
            dr = g[g.tool == "drake"]
        if tm.empty or dr.empty:
            continue
        t = tm.iloc[0]
        ok = dr[dr.max_torque_violation_pct < 1.0]
        n1 = ok.sort_values("N").iloc[0] if len(ok) else None
        med = float(np.median(dr.solve_time_s))
        di = g[(g.tool == "drake") & (g.solver == "Ipopt")]
        ip = di[di.N == n1.N] if n1 is not None and len(di) else di.iloc[:0]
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
            "ratio_repro_to_drake_ipopt_at_N_1pct": (float(t.solve_time_s
                                                           / ip.solve_time_s.iloc[0])
                                                     if len(ip) else np.nan),
            "drake_max_violation_pct_smallest_N": float(
                dr.sort_values("N").iloc[0].max_torque_violation_pct),
            "drake_max_violation_pct_largest_N": float(
                dr.sort_values("N").iloc[-1].max_torque_violation_pct),
            "drake_certified_runs": int((dr.certificate == "proved").sum()),
            "drake_runs": len(dr),
        })
    return pd.DataFrame(rows)


def _figure_torques(ctx, probs, sols, df: pd.DataFrame, path_name: str) -> None:
    """Torques against their limits, Drake (sampled) and repro (certified).

    Left: τ_j(t) of the most loaded joint against its limit; right: max_j
    |τ_j|/τ_max,j zoomed around 1.  Drake at its smallest N and at the first N
    under 1 % (SNOPT), repro taylor_model; dots: Drake's sample times.
    """
    fig, axes = plt.subplots(len(probs), 2, figsize=(13.0, 3.3 * len(probs)), squeeze=False,
                             gridspec_kw={"width_ratios": [1.25, 1.0]})
    rate = ctx.config["rate"]
    for (ax, zx), prob in zip(axes, probs, strict=True):
        mine = [s for s in sols if s.problem == prob.name]
        drake = [s for s in mine if s.tool == "drake" and s.solver == "SNOPT"] or \
            [s for s in mine if s.tool == "drake"]
        drake = sorted(drake, key=lambda s: s.params["N"])
        g = df[(df.problem == prob.name) & (df.tool == "drake") & (df.solver == drake[0].solver)]
        ok = sorted(g[g.max_torque_violation_pct < 1.0].N)
        picks = [drake[0]] + [s for s in drake[1:] if ok and s.params["N"] == ok[0]]
        tm = [s for s in mine if s.method == "taylor_model"
              and s.params["expansion"] == ctx.config["expansion"]]
        _, _, _, _, tau0 = dense_torques(prob, picks[0].P, rate)
        j = int(np.argmax(np.max(np.abs(tau0) / prob.torque_limit, axis=0)))
        lim = prob.torque_limit[j]
        curves = [(s, c, f"Drake, effort bounds at N = {s.params['N']} ({s.solver})")
                  for s, c in zip(picks, ["tab:red", "tab:orange"], strict=False)]
        curves += [(s, "tab:blue", f"repro taylor_model ({s.status.split(' ')[0]})")
                   for s in tm]
        for s, c, label in curves:
            t, _, _, _, tau = dense_torques(prob, s.P, rate)
            ratio = np.max(np.abs(tau) / prob.torque_limit[None, :], axis=1)
            ax.plot(t, tau[:, j], color=c, lw=1.4, label=label)
            zx.plot(t, ratio, color=c, lw=1.2, label=label)
            if s.sample_times is not None:
                ts = s.sample_times
                ax.plot(ts, np.interp(ts, t, tau[:, j]), "o", color=c, ms=4)
                zx.plot(ts, np.interp(ts, t, ratio), "o", color=c, ms=4)
        ax.axhline(lim, color="k", ls="--", lw=1.0)
        ax.axhline(-lim, color="k", ls="--", lw=1.0, label=f"limit ±{lim:g} N·m")
        zx.axhline(1.0, color="k", ls="--", lw=1.0, label="limit")
        zx.set_ylim(0.97, 1.03)
        ax.set_title(f"{prob.name}: joint '{prob.joint_names[j]}' (dots: Drake's sample times)",
                     fontsize=10)
        zx.set_title(f"{prob.name}: max over joints of |τ|/τ_max (zoom)", fontsize=10)
        ax.set_ylabel("τ [N·m]")
        zx.set_ylabel("|τ|/τ_max [-]")
        for a in (ax, zx):
            a.set_xlabel("t [s]")
            a.grid(alpha=0.3)
        ax.legend(fontsize=7, loc="best")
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
            bx.semilogx(d.N, d.solve_time_s, m, base=2, label=f"Drake {solver}")
            bx.set_yscale("log")
        for method, c in (("taylor", "tab:green"), ("taylor_model", "tab:blue")):
            r = g[(g.tool == "repro") & (g.method == method)
                  & (g.expansion == ctx.config["expansion"])]
            if len(r):
                bx.axhline(r.solve_time_s.iloc[0], color=c, label=f"repro {method} (solve)")
                ax.axhline(max(r.max_torque_violation_pct.iloc[0], 1e-4), color=c, ls=":",
                           label=f"repro {method} ({r.certificate.iloc[0]})")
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
        # repro: the one motion core (a fixed-base scenario of the problem), both methods;
        # Drake: one plant, every (solver, N)
        pc = dk.build_plant(prob)
        rkw = dict(max_rounds=cfg["max_rounds"], inflate=cfg["inflate"],
                   certify_order=cfg["certify_order"],
                   certify_max_depth=cfg["certify_max_depth"], solver=cfg["repro_ipopt"])
        jobs = [(partial(core.solve_peer, prob, m, cfg["order"], cfg["per_span"],
                         cfg["expansion"], **rkw), True) for m in ("taylor", "taylor_model")]
        jobs += [(partial(dk.solve, prob, int(N), sv, pc), sv == "default")
                 for sv in cfg["drake_solvers"] for N in cfg["samples"]]
        pv = cfg["paper_variant"]
        if pv:
            jobs += [(partial(core.solve_peer, prob, m, cfg["order"], pv["per_span"],
                              pv["expansion"], **rkw), False)
                     for m in ("taylor", "taylor_model")]
        times: list[list[float]] = [[] for _ in jobs]
        first: list = [None] * len(jobs)
        # timing repeats interleave the two tools (load drifts hit both alike)
        for r in range(cfg["timing_repeats"]):
            for k, (job, repeat) in enumerate(jobs):
                if r and not repeat:
                    continue
                s = job()
                times[k].append(s.solve_time)
                if first[k] is None:
                    first[k] = s
        for k, s in enumerate(first):
            s.extra["solve_times"] = times[k]
            s.solve_time = float(np.median(times[k]))
            sols.append(s)
            # every solution certified on the main repro setting's intervals (job 0)
            row = _row(prob, s, verify(prob, s.P, first[0].extra["edges"], **vkw))
            row["timing_runs"] = len(times[k])
            row["solve_time_min_s"] = float(np.min(times[k]))
            rows.append(row)
    df = pd.DataFrame(rows)
    note = ("All solutions verified by the same code: scipy B-spline + Pinocchio rnea at "
            f"{cfg['rate']:g} Hz (violation of |τ| <= τ_max in N·m and % of the limit), "
            "position/velocity violations, boundary error, cost ∫Σq̈² dt [rad²/s³] by "
            "Gauss-Legendre; certificate = repro.bounds.certify (Taylor models of order "
            f"{cfg['certify_order']}, depth {cfg['certify_max_depth']}) on the repro "
            "intervals. build_time = problem construction (repro: the motion core's problem, "
            "evaluators and transcription; "
            "URDF parse is shared and excluded for Drake), solve_time = solver call(s) "
            "(taylor_model: every round, margins and in-loop certificates), the median of "
            "timing_runs solves (repro and Drake with its default solver repeated, interleaved; "
            "Drake IPOPT once). Same process. Drake " + dk.version())
    write_table(df, ctx.results_dir / "results.csv",
                title="peer-drake: Drake sampled effort bounds vs repro continuous bounds",
                note=note)
    summ = _summary(df, cfg["expansion"])
    write_table(summ, ctx.results_dir / "summary.csv",
                title="peer-drake: repro taylor_model vs Drake (default solver), same run",
                note="ratio = repro taylor_model solve time / Drake solve time (default solver "
                     "SNOPT; the _ipopt column: Drake with IPOPT, the NLP solver repro uses; "
                     "medians of the timing runs, loaded 2-core machine); N_under_1pct "
                     "= smallest N of the sweep whose verified violation is < 1 % of the "
                     "limit (NaN: none).  Aims of issue 11: ratio to the median <= 3, "
                     "ratio at N_under_1pct < 1.")
    _figure_torques(ctx, probs, sols, df, "peer_drake_torques.png")
    _figure_sweep(ctx, df, "peer_drake_sweep.png")
    out = {"wall_time_s": time.perf_counter() - t_start, "runs": len(df)}
    for r in summ.to_dict("records"):
        p = r["problem"]
        for k in ("repro_certificate", "repro_solve_s", "ratio_repro_to_drake_median",
                  "N_under_1pct", "ratio_repro_to_drake_at_N_1pct",
                  "ratio_repro_to_drake_ipopt_at_N_1pct",
                  "drake_max_violation_pct_smallest_N", "drake_certified_runs"):
            v = r[k]
            out[f"{p}.{k}"] = v if isinstance(v, str) else float(v)
    return out
