"""Ablation ``ablation-bounds``: order × intervals × expansion, and the bound methods.

Taylor order × number of intervals × expansion point, and Taylor–Bernstein
(the paper, Eqs. 2–5) versus Chebyshev–Bernstein versus Taylor models, on the
joint torques [N·m] of planar 2- and 3-link arms along seeded random cubic
B-spline trajectories (the test functions of ``taylor-vs-grid``).

One case = (arm, method, order, intervals, expansion) evaluated on the same
``n_traj`` trajectories: worst under-estimation of the torque extrema over
trajectories, joints and both sides (relative to each torque's range; > 0 is a
missed violation), mean and worst over-estimation (conservativeness), miss
rate (limit set 1e-3 × range below the true peak: fraction of trajectories the
bound declares feasible), evaluations and median wall time per trajectory.
Ground truth: dense sampling + ``scipy.optimize.minimize_scalar``
(:func:`repro.studies._bounds_common.true_extrema`), never a method under test.
Table ``paper_results/ablations/bounds.csv``, figure ``figures/ablations_bounds.png``.
"""

from __future__ import annotations

import functools

import numpy as np
import pandas as pd
from matplotlib.ticker import NullFormatter

import repro.bounds as rc
from repro.results import sweeps
from repro.results.plotting import plt, savefig
from repro.studies import RunContext
from repro.studies import _ablations_common as _ac
from repro.studies._ablations_common import figure_path, table_path
from repro.studies._bounds_common import arm_function, median_time, true_extrema
from repro.studies.taylor_vs_grid import taylor_model_available

NAME = "ablation-bounds"
RESULTS_DIR = _ac.RESULTS_DIR
RUN_JSON = _ac.run_json("bounds")
DESCRIPTION = ("ablation: Taylor order x intervals x expansion point; Taylor vs Chebyshev vs "
               "Taylor model on arm torques")
DEFAULT_SEED = 20101001
MISS_DELTA = 1e-3


def config(quick: bool) -> dict:
    """Every setting that changes the results."""
    if quick:
        return {"arms": ["arm2"], "orders": [2, 4], "intervals": [4, 16], "n_traj": 4,
                "repeats": 1, "n_dense": 1001, "duration": 2.0, "n_ctrl": 7, "degree": 3}
    return {"arms": ["arm2", "arm3"], "orders": [2, 3, 4, 5, 6], "intervals": [4, 8, 16, 32],
            "n_traj": 20, "repeats": 3, "n_dense": 2001, "duration": 2.0, "n_ctrl": 7,
            "degree": 3}


def cases(cfg: dict, seed: int) -> list[dict]:
    """The grid: Taylor (start, mid), Chebyshev, Taylor model (start, mid)."""
    common = {"n_traj": cfg["n_traj"], "traj_seed": seed, "n_dense": cfg["n_dense"],
              "repeats": cfg["repeats"], "duration": cfg["duration"], "n_ctrl": cfg["n_ctrl"],
              "degree": cfg["degree"]}
    out = []
    methods = [("taylor", "start"), ("taylor", "mid"), ("chebyshev", "none")]
    if taylor_model_available():
        methods += [("taylor_model", "start"), ("taylor_model", "mid")]
    for arm in cfg["arms"]:
        for method, exp in methods:
            for n in cfg["orders"]:
                for k in cfg["intervals"]:
                    out.append({"arm": arm, "method": method, "expansion": exp, "order": n,
                                "intervals": k, **common})
    return out


@functools.lru_cache(maxsize=8)
def _function_and_truth(arm: str, n_traj: int, traj_seed: int, n_dense: int, duration: float,
                        n_ctrl: int, degree: int):
    """The arm's torque function on its seeded trajectories and the true extrema.

    Cached per worker process.
    """
    rng = np.random.default_rng([traj_seed, {"arm2": 2, "arm3": 3}[arm]])
    fn = arm_function(arm, rng, n_traj=n_traj, duration=duration, n_ctrl=n_ctrl, degree=degree)
    tmin, _, tmax, _ = true_extrema(fn, 0.0, duration, n_dense=n_dense)
    dense = fn.values(np.linspace(0.0, duration, n_dense))
    return fn, np.minimum(tmin, dense.min(0)), np.maximum(tmax, dense.max(0))


def measure(p: dict, seed: int) -> dict:
    """One case (module level: runs in a worker process)."""
    taylor_model_available()
    fn, tmin, tmax = _function_and_truth(p["arm"], p["n_traj"], p["traj_seed"], p["n_dense"],
                                         p["duration"], p["n_ctrl"], p["degree"])
    kw = {"order": p["order"], "intervals": p["intervals"]}
    if p["expansion"] != "none":
        kw["expansion"] = p["expansion"]
    ev = rc.make_evaluator(p["method"], **kw)
    lo, hi = ev.bounds(fn.f, fn.duration)
    lo_g, hi_g = lo.min(axis=0), hi.max(axis=0)
    if not (np.all(np.isfinite(lo_g)) and np.all(np.isfinite(hi_g))):
        status = "unbounded enclosure"
    else:
        status = "finite"
    rng_ = np.maximum(tmax - tmin, 1e-300)
    under = np.maximum(tmax - hi_g, lo_g - tmin) / rng_
    over = np.maximum(hi_g - tmax, tmin - lo_g) / rng_
    n_j = fn.dim // p["n_traj"]
    limit = tmax - MISS_DELTA * rng_
    feasible = np.all((hi_g <= limit).reshape(-1, n_j), axis=1)
    t = median_time(lambda: ev.bounds(fn.f, fn.duration), p["repeats"])
    return {"enclosure": status, "worst_under_rel": float(max(under.max(), 0.0)),
            "mean_over_rel": float(np.mean(np.maximum(over, 0.0))),
            "worst_over_rel": float(max(over.max(), 0.0)), "miss_rate": float(feasible.mean()),
            "point_evals": int(ev.function_evaluations), "jet_evals": int(ev.jet_evaluations),
            "time_per_traj_s": t / p["n_traj"]}


_STYLE = {("taylor", "start"): ("tab:blue", "-", "Taylor–Bernstein, start (paper)"),
          ("taylor", "mid"): ("tab:cyan", "--", "Taylor–Bernstein, mid"),
          ("chebyshev", "none"): ("tab:green", "-", "Chebyshev–Bernstein"),
          ("taylor_model", "start"): ("tab:red", "-", "Taylor model, start"),
          ("taylor_model", "mid"): ("tab:orange", "--", "Taylor model, mid")}


def figure(df: pd.DataFrame, path) -> None:
    """Worst under-estimation, mean over-estimation and cost versus intervals, per order."""
    ok = df[df["status"] == "ok"]
    orders = sorted(ok["order"].unique())
    fig, axes = plt.subplots(3, len(orders), figsize=(3.1 * len(orders), 8.2), sharex=True,
                             squeeze=False)
    floor = 1e-12
    for j, n in enumerate(orders):
        for (m, e), (col, ls, lab) in _STYLE.items():
            d = ok[(ok.method == m) & (ok.expansion == e) & (ok.order == n)]
            if d.empty:
                continue
            d = d.groupby("intervals").agg(under=("worst_under_rel", "max"),
                                           over=("mean_over_rel", "mean"),
                                           t=("time_per_traj_s", "mean")).reset_index()
            axes[0, j].loglog(d.intervals, np.maximum(d.under, floor), ls, color=col, marker="o",
                              ms=3, label=lab)
            axes[1, j].loglog(d.intervals, np.maximum(d.over, floor), ls, color=col, marker="o",
                              ms=3)
            axes[2, j].loglog(d.intervals, d.t, ls, color=col, marker="o", ms=3)
        axes[0, j].set_title(f"order {n}")
        axes[2, j].set_xlabel("intervals on [0, 2] s")
        ks = sorted(ok["intervals"].unique())
        for a in axes[:, j]:
            a.set_xticks(ks, [str(k) for k in ks])
            a.xaxis.set_minor_formatter(NullFormatter())
    axes[0, 0].set_ylabel(f"worst under-estimation\n(missed; 0 drawn at {floor:g})")
    axes[1, 0].set_ylabel("mean over-estimation\n(conservativeness)")
    axes[2, 0].set_ylabel("time per trajectory [s]")
    axes[0, 0].legend(fontsize=6.5, loc="lower left")
    fig.suptitle("Ablation of the continuous torque bounds on planar-arm torques (max over "
                 "arms, relative to each torque's range)", fontsize=10)
    fig.tight_layout()
    savefig(fig, path)


def run(ctx: RunContext) -> dict:
    """Run the sweep (resumable) and write its table and figure; returns the summary."""
    cfg = config(ctx.quick)
    cfg["taylor_model"] = taylor_model_available()
    cfg["miss_delta"] = MISS_DELTA
    ctx.config.update(cfg)
    sw = sweeps.Sweep(
        NAME, cases(cfg, ctx.seed), measure, table_path(ctx, "bounds"), seed=ctx.seed,
        title="Ablation: Taylor order × intervals × expansion; Taylor vs Chebyshev vs Taylor model",
        note=(f"Planar-arm torques [N·m] on {cfg['n_traj']} seeded random cubic B-spline "
              f"trajectories per arm (seed {ctx.seed}); worst_under_rel > 0 = a missed "
              "violation (relative to each torque's range); miss_rate: limit "
              f"{MISS_DELTA:g} × range below the true peak; time: median of {cfg['repeats']} "
              "calls per trajectory.  Ground truth: dense sampling + scipy refinement."))
    df = sweeps.run_sweep(sw, show_progress=ctx.show_progress)
    figure(df, figure_path(ctx, "bounds"))
    ok = df[df.status == "ok"]
    out = {"sweep": sweeps.summary(df), "table": str(sw.results)}
    for (m, e), d in ok.groupby(["method", "expansion"]):
        out[f"{m}_{e}_worst_under_rel"] = float(d.worst_under_rel.max())
        out[f"{m}_{e}_max_miss_rate"] = float(d.miss_rate.max())
    if "taylor" in set(ok.method):
        t = ok[ok.method == "taylor"].pivot_table(index=["arm", "order", "intervals"],
                                                  columns="expansion",
                                                  values="worst_under_rel").dropna()
        if {"start", "mid"} <= set(t.columns):
            out["taylor_mid_beats_start_fraction"] = float((t["mid"] <= t["start"]).mean())
    return out
