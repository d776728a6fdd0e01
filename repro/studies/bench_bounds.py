"""Benchmark ``bench-bounds``: cost of continuous-constraint bounds at matched accuracy.

On the joint torques of planar 2- and 3-link arms along seeded random cubic
B-spline trajectories (one trajectory per evaluation, as an optimiser sees
them):

1. the worst-case under-estimation of the extrema (over trajectories, joints
   and both sides, relative to each torque's range) of order-4
   Taylor–Bernstein (the paper) and Chebyshev–Bernstein on ``intervals``
   intervals aligned with the knot spans;
2. the smallest uniform grid from which every denser grid of the scan has a
   worst-case under-estimation at most that (N up to the largest of
   ``grid_N``), and the ratios of evaluation
   counts and wall time at matched accuracy; the same match for the total
   error max(under, over) (the Bernstein methods over-estimate, the grid never);
3. when ``repro.bounds.TaylorModel`` / ``certify`` exist: the wall time
   of one Taylor-model enclosure of one interval relative to one
   Taylor–Bernstein evaluation of that interval, and of certifying a whole
   trajectory's torques (limits 5 % of the range above the true peak) relative
   to the Taylor–Bernstein bounds of the same trajectory.

Ground truth: dense sampling + ``scipy.optimize.minimize_scalar``.  Times are
medians of repeats in one run on the same machine (``run.json`` records the CPU).
"""

from __future__ import annotations

import time

import numpy as np
import pandas as pd

import repro.bounds as rc
from repro.results.tables import write_table
from repro.studies import RunContext
from repro.studies._bounds_common import arm_function, median_time, true_extrema

NAME = "bench-bounds"
DESCRIPTION = ("Benchmark: grid density and cost needed to match the worst-case error of "
               "order-4 Taylor-/Chebyshev-Bernstein bounds on arm torques; Taylor-model cost")
DEFAULT_SEED = 20100908


def config(quick: bool) -> dict:
    """Every setting that changes the results."""
    return {
        "n_traj": 4 if quick else 20,
        "order": 4,
        "intervals": [8, 16] if quick else [8, 16, 32],
        "grid_N": sorted({int(round(x)) for x in np.geomspace(2, 20000, 12 if quick else 40)}),
        "repeats": 2 if quick else 7,
        "n_dense": 2001 if quick else 8001,
        "duration": 2.0, "n_ctrl": 7, "degree": 3,
        "certify_margin": 0.05,
    }


def _errors(lo, hi, tmin, tmax) -> tuple[float, float]:
    """(under, over) relative to the range, worst over components and both sides."""
    rng = np.maximum(tmax - tmin, 1e-300)
    hi_g, lo_g = hi.max(axis=0), lo.min(axis=0)
    under = np.maximum(tmax - hi_g, lo_g - tmin) / rng
    over = np.maximum(hi_g - tmax, tmin - lo_g) / rng
    return float(max(under.max(), 0.0)), float(max(over.max(), 0.0))


def _measure(ev, fns, truths, repeats: int) -> dict:
    under, over = 0.0, 0.0
    for fn, (tmin, tmax) in zip(fns, truths, strict=True):
        lo, hi = ev.bounds(fn.f, fn.duration)
        u, o = _errors(lo, hi, tmin, tmax)
        under, over = max(under, u), max(over, o)

    def all_traj():
        for fn in fns:
            ev.bounds(fn.f, fn.duration)

    t = median_time(all_traj, repeats) / len(fns)
    return {"worst_under_rel": under, "worst_over_rel": over, "time_per_traj_s": t,
            "point_evals": ev.function_evaluations, "jet_evals": ev.jet_evaluations,
            "jet_order": ev.jet_order}


def _taylor_model_parts(fns, cfg, repeats) -> list[dict]:
    """Cost of Taylor-model enclosures and certificates relative to Taylor-Bernstein."""
    try:
        from repro.bounds import TaylorModel, certify
    except ImportError:
        return []
    rows = []
    n = cfg["order"]
    k = 16 if 16 in cfg["intervals"] else cfg["intervals"][0]
    for fn in fns[:max(1, min(len(fns), 5))]:
        e = np.linspace(0.0, fn.duration, k + 1)
        a, b = e[k // 2], e[k // 2 + 1]

        def g(t, a=a, fn=fn):
            return fn.f(t + a)

        tb1, tm1 = rc.TaylorBernstein(n, 1), TaylorModel(n, 1)
        t_tb1 = median_time(lambda g=g, tb1=tb1, h=b - a: tb1.bounds(g, h), repeats)
        t_tm1 = median_time(lambda g=g, tm1=tm1, h=b - a: tm1.bounds(g, h), repeats)
        tmin, _, tmax, _ = true_extrema(fn, 0.0, fn.duration, n_dense=cfg["n_dense"])
        upper = tmax + cfg["certify_margin"] * (tmax - tmin)
        lower = tmin - cfg["certify_margin"] * (tmax - tmin)
        tb = rc.TaylorBernstein(n, e)
        t_tb = median_time(lambda fn=fn, tb=tb: tb.bounds(fn.f, fn.duration), repeats)
        t0 = time.perf_counter()
        table = certify(fn.f, e, lower, upper, order=n)
        t_cert = time.perf_counter() - t0
        verdicts = table["verdict"].value_counts().to_dict() if "verdict" in table else {}
        rows.append({
            "function": fn.name, "order": n, "intervals": k,
            "tb_one_interval_s": t_tb1, "tm_one_interval_s": t_tm1,
            "tm_over_tb_one_interval": t_tm1 / t_tb1,
            "tb_trajectory_s": t_tb, "certify_trajectory_s": t_cert,
            "certify_over_tb_trajectory": t_cert / t_tb,
            "proved": int(verdicts.get("proved", 0)),
            "violated": int(verdicts.get("violated", 0)),
            "undecided": int(verdicts.get("undecided", 0)),
        })
    return rows


def run(ctx: RunContext) -> dict:
    """Run the benchmark and write its tables and figure; returns the summary."""
    cfg = config(ctx.quick)
    ctx.config.update(cfg)
    rng = np.random.default_rng(ctx.seed)
    rows, matched, tm_rows = [], [], []
    for name in ("arm2", "arm3"):
        fns = [arm_function(name, rng, duration=cfg["duration"], n_ctrl=cfg["n_ctrl"],
                            degree=cfg["degree"]) for _ in range(cfg["n_traj"])]
        truths = []
        for fn in fns:
            tmin, _, tmax, _ = true_extrema(fn, 0.0, fn.duration, n_dense=cfg["n_dense"])
            truths.append((tmin, tmax))
        grid = []
        for n_s in cfg["grid_N"]:
            r = _measure(rc.GridSampling(n_s), fns, truths, cfg["repeats"])
            grid.append(r)
            rows.append({"function": name, "method": "grid", "n_samples": n_s, "order": pd.NA,
                         "intervals": pd.NA, **r})
        for k in cfg["intervals"]:
            for method in ("taylor", "chebyshev"):
                ev = rc.make_evaluator(method, order=cfg["order"], intervals=k)
                r = _measure(ev, fns, truths, cfg["repeats"])
                rows.append({"function": name, "method": method, "n_samples": pd.NA,
                             "order": cfg["order"], "intervals": k, **r})
                for target_name, target, key in (
                        ("under", r["worst_under_rel"], "worst_under_rel"),
                        ("total", max(r["worst_under_rel"], r["worst_over_rel"]),
                         "worst_under_rel")):
                    # smallest N from which every denser grid of the scan reaches the target
                    # (the grid's error is not monotone in N: peaks at knots are kinks)
                    hit = []
                    for n_s, g in reversed(list(zip(cfg["grid_N"], grid, strict=True))):
                        if g[key] > target:
                            break
                        hit.insert(0, (n_s, g))
                    row = {"function": name, "method": method, "order": cfg["order"],
                           "intervals": k, "match": target_name, "target_rel": target,
                           "method_time_s": r["time_per_traj_s"],
                           "method_point_evals": r["point_evals"],
                           "method_jet_evals": r["jet_evals"]}
                    if hit:
                        n_s, g = hit[0]
                        row.update({"grid_N": n_s, "grid_reached": True,
                                    "grid_under_rel": g["worst_under_rel"],
                                    "grid_time_s": g["time_per_traj_s"],
                                    "eval_ratio_grid_over_method":
                                        n_s / (r["point_evals"] or r["jet_evals"]),
                                    "time_ratio_grid_over_method":
                                        g["time_per_traj_s"] / r["time_per_traj_s"]})
                    else:
                        g = grid[-1]
                        row.update({"grid_N": cfg["grid_N"][-1], "grid_reached": False,
                                    "grid_under_rel": g["worst_under_rel"],
                                    "grid_time_s": g["time_per_traj_s"],
                                    "eval_ratio_grid_over_method":
                                        cfg["grid_N"][-1] / (r["point_evals"] or r["jet_evals"]),
                                    "time_ratio_grid_over_method":
                                        g["time_per_traj_s"] / r["time_per_traj_s"]})
                    matched.append(row)
        tm_rows += _taylor_model_parts(fns, cfg, cfg["repeats"])
    df = pd.DataFrame(rows)
    for c in ("order", "intervals", "n_samples"):
        df[c] = df[c].astype("Int64")
    mt = pd.DataFrame(matched)
    note = ("Worst-case under-estimation of the extrema over the trajectories (relative to each "
            "torque's range) and median wall time per trajectory of one `bounds` call. "
            "`matched.csv`: smallest grid N reaching the Bernstein method's worst-case "
            "under-estimation (match=under) or its total error max(under, over) "
            "(match=total); grid_reached=False means even the largest N did not reach it "
            "(the ratio is then a lower bound).")
    write_table(df, ctx.results_dir / "results.csv", title="bench-bounds: cost vs accuracy",
                note=note)
    lines = []
    for _, r in mt.iterrows():
        reach = "" if r["grid_reached"] else " (not reached: lower bound)"
        lines.append(f"- {r['function']}, {r['method']} n={r['order']} k={r['intervals']}, "
                     f"match {r['match']} (target {r['target_rel']:.3g}): grid N={r['grid_N']}"
                     f"{reach}; evaluations grid/method = {r['eval_ratio_grid_over_method']:.3g}, "
                     f"wall time grid/method = {r['time_ratio_grid_over_method']:.3g}")
    summary_text = "\n".join(lines)
    write_table(mt, ctx.results_dir / "matched.csv", title="bench-bounds: matched accuracy",
                note="## Findings (generated)\n\n" + summary_text)
    summary: dict = {}
    for _, r in mt.iterrows():
        key = f"{r['function']}_{r['method']}_k{r['intervals']}_{r['match']}"
        summary[key + "_grid_N"] = int(r["grid_N"])
        summary[key + "_grid_reached"] = bool(r["grid_reached"])
        summary[key + "_time_ratio"] = float(r["time_ratio_grid_over_method"])
        summary[key + "_eval_ratio"] = float(r["eval_ratio_grid_over_method"])
    if tm_rows:
        tm = pd.DataFrame(tm_rows)
        write_table(tm, ctx.results_dir / "taylor_model.csv",
                    title="bench-bounds: Taylor-model certificates vs Taylor-Bernstein",
                    note="tm_over_tb_one_interval: one Taylor-model enclosure of one interval / "
                         "one Taylor-Bernstein evaluation of the same interval (medians). "
                         "certify_over_tb_trajectory: `certify` of the whole trajectory's "
                         "torques (limits 5 % of the range outside the true extrema) / "
                         "Taylor-Bernstein bounds of the same trajectory (certify timed once).")
        summary["tm_over_tb_one_interval_median"] = float(tm["tm_over_tb_one_interval"].median())
        summary["certify_over_tb_trajectory_median"] = float(
            tm["certify_over_tb_trajectory"].median())
        summary["certify_all_proved"] = bool((tm["violated"] + tm["undecided"]).sum() == 0)
    summary["taylor_model_measured"] = bool(tm_rows)
    return summary
