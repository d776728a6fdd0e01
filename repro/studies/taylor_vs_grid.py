"""Experiment ``taylor-vs-grid``: the paper's Taylor-Bernstein bounds versus the others.

The paper's Taylor-Bernstein bounds (Eqs. 2-5) versus time-grid sampling,
Chebyshev-Bernstein and rigorous Taylor models.

Measured on the same test functions (a polynomial, a sum of sines, a
Runge-like function, the joint torques of planar 2- and 3-link arms along
seeded random cubic B-spline trajectories): under-estimation of the extrema
(a missed violation), over-estimation (conservativeness) and time per
evaluation for every method and parameter; the miss rate over many random
trajectories whose limit is set just below their true peak; and the
convergence of the enclosure excess and of the polynomial approximation error
with the interval length.  Ground truth comes from dense sampling refined by
``scipy.optimize.minimize_scalar``, never from a method under test.

Outputs (``paper_results/taylor_vs_grid/``): ``results.csv`` (sweep),
``missrate.csv``, ``convergence.csv`` (slopes), their markdown twins,
``results.md`` with the generated findings; figures
``figures/taylor_vs_grid_{interval,pareto,missrate,convergence}.png``.
"""

from __future__ import annotations

import math

import numpy as np
import pandas as pd

import repro.bounds as rc
from repro.bounds import bernstein
from repro.errors import DomainError
from repro.results.plotting import figsize, method_color, plt, savefig
from repro.results.progress import progress
from repro.results.tables import to_markdown, write_table
from repro.studies import RunContext
from repro.studies._bounds_common import (
    TestFunction,
    analytic_functions,
    arm_function,
    loglog_slope,
    median_time,
    true_extrema,
)

NAME = "taylor-vs-grid"
DESCRIPTION = ("Taylor-Bernstein bounds (paper Eqs. 2-5) vs grid sampling, Chebyshev-Bernstein "
               "and Taylor models: error, cost, miss rate, convergence")
DEFAULT_SEED = 20100907

FAMILIES = ("grid", "taylor", "chebyshev", "taylor_model")
UNDER_TOL = 1e-9      # relative under-estimation counted as a miss in the findings


def taylor_model_available() -> bool:
    """Whether the rigorous evaluator of issue 4 is importable and registered."""
    if "taylor_model" in rc.EVALUATORS:
        return True
    cls = getattr(rc, "TaylorModel", None)
    if cls is None:
        try:
            from repro.bounds import TaylorModel as cls
        except ImportError:
            return False
    rc.register("taylor_model", cls)
    return True


def config(quick: bool) -> dict:
    """Every setting that changes the results."""
    if quick:
        return {
            "grid_N": [2, 5, 20, 100, 1000],
            "orders": [1, 2, 4, 6],
            "intervals": [1, 4, 16],
            "expansions": ["start", "mid"],
            "tm_orders": [2, 4],
            "repeats": 1,
            "n_dense": 1001,
            "miss_n_traj": 50,
            "miss_grid_N": [10, 50, 200],
            "miss_orders": [2, 4],
            "miss_intervals": [4, 16],
            "miss_delta": 1e-3,
            "conv_orders": [2, 4],
            "conv_levels": 8,
            "duration": 2.0, "n_ctrl": 7, "degree": 3,
        }
    return {
        "grid_N": sorted({int(round(x)) for x in np.geomspace(2, 1000, 18)}),
        "orders": list(range(1, 11)),
        "intervals": [1, 2, 4, 8, 16, 32, 64],
        "expansions": ["start", "mid"],
        "tm_orders": [1, 2, 3, 4, 6, 8],
        "repeats": 3,
        "n_dense": 4001,
        "miss_n_traj": 1000,
        "miss_grid_N": [5, 10, 20, 50, 100, 200, 500, 1000],
        "miss_orders": [1, 2, 3, 4, 6],
        "miss_intervals": [4, 8, 16, 32],
        "miss_delta": 1e-3,
        "conv_orders": [1, 2, 3, 4, 6],
        "conv_levels": 8,
        "duration": 2.0, "n_ctrl": 7, "degree": 3,
    }


# ----------------------------------------------------------------- method sweep

def method_configs(cfg: dict, multiple: int, orders, intervals, grid_n, tm_orders,
                   expansions=("start", "mid")) -> list[tuple[str, dict]]:
    """(method, params) pairs; intervals restricted to multiples of ``multiple``."""
    ivs = [k for k in intervals if k % multiple == 0]
    out: list[tuple[str, dict]] = [("grid", {"n_samples": n}) for n in grid_n]
    for n in orders:
        for k in ivs:
            for e in expansions:
                out.append(("taylor", {"order": n, "intervals": k, "expansion": e}))
            out.append(("chebyshev", {"order": n, "intervals": k}))
    if taylor_model_available():
        for n in tm_orders:
            for k in ivs:
                out.append(("taylor_model", {"order": n, "intervals": k}))
    return out


def global_errors(lo: np.ndarray, hi: np.ndarray, tmin: np.ndarray, tmax: np.ndarray) -> dict:
    """Under-/over-estimation of the extrema over the whole span, worst over components.

    under: how much the method's bound misses the true extremum (positive =
    a violation of a limit placed at the bound would be missed); over: how
    much it exceeds it.  Relative values are divided by the true range.
    """
    rng = np.maximum(tmax - tmin, 1e-300)
    hi_g, lo_g = hi.max(axis=0), lo.min(axis=0)
    under = np.maximum(tmax - hi_g, lo_g - tmin)
    over = np.maximum(hi_g - tmax, tmin - lo_g)
    return {
        "under_abs": float(max(under.max(), 0.0)),
        "under_rel": float(max((under / rng).max(), 0.0)),
        "over_abs": float(max(over.max(), 0.0)),
        "over_rel": float(max((over / rng).max(), 0.0)),
    }


def _row_params(method: str, params: dict) -> dict:
    return {
        "method": method,
        "order": params.get("order", pd.NA),
        "intervals": params.get("intervals", pd.NA),
        "expansion": params.get("expansion", "start" if method == "taylor_model" else "")
        if method in ("taylor", "taylor_model") else "",
        "n_samples": params.get("n_samples", pd.NA),
    }


def sweep(functions: list[TestFunction], cfg: dict, ctx: RunContext) -> pd.DataFrame:
    """Error and cost of every method configuration on every test function."""
    rows = []
    for fn in functions:
        tmin, _, tmax, _ = true_extrema(fn, 0.0, fn.duration, n_dense=cfg["n_dense"])
        confs = method_configs(cfg, fn.interval_multiple, cfg["orders"], cfg["intervals"],
                               cfg["grid_N"], cfg["tm_orders"], cfg["expansions"])
        for method, params in progress(confs, desc=f"sweep {fn.name}", total=len(confs),
                                       enabled=ctx.show_progress):
            ev = rc.make_evaluator(method, **params)
            status = "ok"
            try:
                lo, hi = ev.bounds(fn.f, fn.duration)
            except DomainError as exc:
                if method != "taylor_model":
                    raise
                # a rigorous method that cannot enclose f says nothing: infinite bounds
                status = f"DomainError: {exc}"
                lo = np.full((1, fn.dim), -np.inf)
                hi = np.full((1, fn.dim), np.inf)
            if status == "ok" and not (np.all(np.isfinite(lo)) and np.all(np.isfinite(hi))):
                status = "unbounded: infinite enclosure on some interval"
            t = (median_time(lambda ev=ev, fn=fn: ev.bounds(fn.f, fn.duration), cfg["repeats"])
                 if not status.startswith("DomainError") else float("nan"))
            rows.append({
                "function": fn.name, "unit": fn.unit, **_row_params(method, params),
                "status": status,
                "point_evals": ev.function_evaluations, "jet_evals": ev.jet_evaluations,
                "time_s": t, **global_errors(lo, hi, tmin, tmax),
                "true_min": float(tmin.min()), "true_max": float(tmax.max()),
            })
    df = pd.DataFrame(rows)
    for c in ("order", "intervals", "n_samples"):
        df[c] = df[c].astype("Int64")
    return df


# ----------------------------------------------------------------- miss rate

def miss_rate(cfg: dict, ctx: RunContext, rng: np.random.Generator) -> pd.DataFrame:
    """Fraction of trajectories declared feasible although their limit is violated."""
    rows = []
    for name in ("arm2", "arm3"):
        fn = arm_function(name, rng, n_traj=cfg["miss_n_traj"], duration=cfg["duration"],
                          n_ctrl=cfg["n_ctrl"], degree=cfg["degree"])
        n_j = fn.dim // cfg["miss_n_traj"]
        dense_t = np.linspace(0.0, fn.duration, cfg["n_dense"])
        dense = fn.values(dense_t)
        vmin = dense.min(axis=0)
        _, _, tmax, _ = true_extrema(fn, 0.0, fn.duration, n_dense=cfg["n_dense"])
        tmax = np.maximum(tmax, dense.max(axis=0))
        limit = tmax - cfg["miss_delta"] * (tmax - vmin)
        confs = method_configs(cfg, fn.interval_multiple, cfg["miss_orders"],
                               cfg["miss_intervals"], cfg["miss_grid_N"], cfg["miss_orders"])
        for method, params in progress(confs, desc=f"miss rate {name}", total=len(confs),
                                       enabled=ctx.show_progress):
            ev = rc.make_evaluator(method, **params)
            lo, hi = ev.bounds(fn.f, fn.duration)
            t = median_time(lambda ev=ev, fn=fn: ev.bounds(fn.f, fn.duration),
                            max(1, cfg["repeats"] // 2))
            feasible = np.all((hi.max(axis=0) <= limit).reshape(-1, n_j), axis=1)
            under = ((tmax - hi.max(axis=0)) / np.maximum(tmax - vmin, 1e-300)).max()
            rows.append({
                "function": name, **_row_params(method, params),
                "n_traj": cfg["miss_n_traj"], "miss_rate": float(feasible.mean()),
                "n_missed": int(feasible.sum()), "worst_under_rel": float(max(under, 0.0)),
                "point_evals": ev.function_evaluations, "jet_evals": ev.jet_evaluations,
                "time_per_traj_s": t / cfg["miss_n_traj"],
            })
    df = pd.DataFrame(rows)
    for c in ("order", "intervals", "n_samples"):
        df[c] = df[c].astype("Int64")
    return df


# ----------------------------------------------------------------- convergence

def _poly_max(a: np.ndarray, h: float) -> float:
    """Exact max of Σ a_k τ^k on [0, h]: endpoints and real roots of the derivative."""
    p = np.polynomial.Polynomial(a)
    cand = [0.0, h]
    if a.size > 2:
        r = p.deriv().roots()
        r = r[np.abs(r.imag) < 1e-12 * max(h, 1.0)].real
        cand += list(r[(r > 0) & (r < h)])
    return float(np.max(p(np.array(cand))))


def _convergence_site(fn: TestFunction, n_dense: int) -> tuple[float, float, int, float]:
    """An interior extremum and the longest interval around it inside one analytic piece.

    Returns (c, h_max, component d, sign): an interior local maximum c of
    sign * f_d and the longest interval [c - 0.4 h, c + 0.6 h] inside one
    analytic piece (between knots).  Minima are used through sign = -1 when
    they are farther from the knots.
    """
    t = np.linspace(0.0, fn.duration, n_dense)
    vals = fn.values(t)
    bps = fn.breakpoints if fn.breakpoints is not None else np.array([0.0, fn.duration])
    best = None
    for d in range(vals.shape[1]):
        for sign in (1.0, -1.0):
            v = sign * vals[:, d]
            for i in np.flatnonzero((v[1:-1] > v[:-2]) & (v[1:-1] >= v[2:])) + 1:
                room = float(np.abs(bps - t[i]).min())
                if best is None or room > best[1] + 1e-9:
                    best = (float(t[i]), room, d, sign)
    if best is None or best[1] <= 4 * fn.duration / n_dense:
        raise RuntimeError(f"no interior extremum of {fn.name} away from its breakpoints")
    c, room, d, sign = best
    tmin, amin, tmax, amax = true_extrema(fn, c - 0.5 * room, c + 0.5 * room, n_dense=401,
                                          dims=[d])
    c = float(amax[d] if sign > 0 else amin[d])
    h_max = min(0.5, 0.95 * float(np.abs(bps - c).min()) / 0.6)
    return c, h_max, d, sign


def convergence(functions: list[TestFunction], cfg: dict) -> tuple[pd.DataFrame, pd.DataFrame]:
    """Errors versus interval length h and their log-log slopes.

    Two families of intervals of length h = h_max 2^-k inside one analytic
    piece of f, both near an interior extremum c (used through sign * f so it
    is a maximum):

    * approximation errors: the maximum over three intervals [a_j, a_j + h],
      a_j = a0 + s_j (h_max - h), a0 = c - 0.4 h_max, s_j in (0, 0.37, 0.71)
      (several generic expansion points: at one point a derivative of f may
      vanish by accident, e.g. at a symmetric extremum, which raises the rate):
      ``taylor_truncation`` max |f - P_n| (P_n the order-n Taylor polynomial at
      the interval start; expected slope n + 1), ``chebyshev_interpolation``
      max |f - I_n| (n + 1), ``taylor_model_remainder`` max |remainder
      enclosure| when the evaluator has ``remainder`` (n + 1);
    * enclosure excesses on [c - 0.4 h, c + 0.6 h] (the extremum stays inside):
      ``bernstein_excess`` max_i p_i - max P_n, the excess of the Bernstein
      enclosure of the Taylor polynomial itself (2), ``taylor_bernstein_excess``
      |max_i p_i - max f| (2: the Bernstein part dominates for n >= 2),
      ``taylor_model_excess`` hi - max f of the rigorous enclosure (2).
    """
    rows = []
    tm_ok = taylor_model_available()
    for fn in functions:
        c, h_max, d, sign = _convergence_site(fn, cfg["n_dense"])
        scale = float(np.abs(fn.values(np.linspace(0, fn.duration, 201))[:, d]).max())
        a0 = c - 0.4 * h_max
        for k in range(cfg["conv_levels"]):
            h = h_max * 2.0 ** (-k)
            a = c - 0.4 * h

            def g_ex(t, a=a, fn=fn, d=d, sign=sign):
                return sign * fn.f(t + a)[:, d: d + 1]

            starts = [a0 + sj * (h_max - h) for sj in (0.0, 0.37, 0.71)]

            def g_at(start, fn=fn, d=d, sign=sign):
                return lambda t: sign * fn.f(t + start)[:, d: d + 1]

            tau = np.linspace(0.0, h, 257)
            tmin, _, tmax, _ = true_extrema(fn, a, a + h, n_dense=257, dims=[d])
            fmax = tmax if sign > 0 else -tmin
            for n in cfg["conv_orders"]:
                tb = rc.TaylorBernstein(n, 1)
                coef_ex = tb.taylor_coefficients(g_ex, h)[0, 0]
                p_t = bernstein.power_to_bernstein(coef_ex, h)
                vals = {"taylor_truncation": 0.0, "chebyshev_interpolation": 0.0}
                tm = rc.make_evaluator("taylor_model", order=n, intervals=1) if tm_ok else None
                for start in starts:
                    g_tr = g_at(start)
                    fv_tr = sign * fn.values(start + tau)[:, d]
                    coef_tr = tb.taylor_coefficients(g_tr, h)[0, 0]
                    p_c = rc.ChebyshevBernstein(n, 1).bernstein_coefficients(g_tr, h)[0, 0]
                    vals["taylor_truncation"] = max(vals["taylor_truncation"], float(
                        np.abs(fv_tr - np.polynomial.Polynomial(coef_tr)(tau)).max()))
                    vals["chebyshev_interpolation"] = max(vals["chebyshev_interpolation"], float(
                        np.abs(fv_tr - bernstein.evaluate_bernstein(p_c, tau, h)).max()))
                    if tm is not None and hasattr(tm, "remainder"):
                        # an enclosure that fails (DomainError) leaves the point out; an
                        # infinite one is kept as inf (the slope uses finite values only)
                        try:
                            r = float(np.max(np.abs(np.asarray(tm.remainder(g_tr, h),
                                                               dtype=float))))
                            vals["taylor_model_remainder"] = max(
                                vals.get("taylor_model_remainder", 0.0), r)
                        except DomainError:
                            pass
                vals["bernstein_excess"] = float(p_t.max() - _poly_max(coef_ex, h))
                vals["taylor_bernstein_excess"] = float(abs(p_t.max() - fmax[d]))
                if tm is not None:
                    try:
                        _, hi_m = tm.bounds(g_ex, h)
                        vals["taylor_model_excess"] = float(hi_m.max() - fmax[d])
                    except DomainError:
                        pass
                for q, e in vals.items():
                    rows.append({"function": fn.name, "quantity": q, "order": n, "h_s": h,
                                 "error": e, "scale": scale, "center_s": c,
                                 "component": d, "extremum": "max" if sign > 0 else "min"})
    df = pd.DataFrame(rows)
    expected = {"taylor_truncation": lambda n: n + 1, "chebyshev_interpolation": lambda n: n + 1,
                "bernstein_excess": lambda n: 2, "taylor_bernstein_excess": lambda n: 2,
                "taylor_model_remainder": lambda n: n + 1, "taylor_model_excess": lambda n: 2}
    slopes = []
    for (fname, q, n), grp in df.groupby(["function", "quantity", "order"], sort=False):
        floor = 1e-9 * float(grp["scale"].iloc[0])
        s, used = loglog_slope(grp["h_s"].to_numpy(), grp["error"].to_numpy(), floor)
        slopes.append({"function": fname, "quantity": q, "order": int(n),
                       "expected_slope": expected[q](int(n)), "measured_slope": s,
                       "points_used": used, "points": len(grp),
                       "h_max_s": float(grp["h_s"].max()), "h_min_s": float(grp["h_s"].min())})
    return df, pd.DataFrame(slopes)


# ----------------------------------------------------------------- figures

_COLORS = {m: method_color(m) for m in ("grid", "taylor", "chebyshev", "taylor_model")}


def figure_interval(fn: TestFunction, ctx: RunContext, order: int = 3, grid_n: int = 21) -> dict:
    """One knot span: f, Taylor polynomial, Bernstein control polygon and bounds, grid samples.

    The span shown is the knot span where the Eq. 5 bound of the order-n
    Taylor polynomial of joint 1's torque (one interval per span, expansion at
    the start) falls furthest below the true maximum (if it never does, the
    span where the polynomial deviates least).
    """
    bps = fn.breakpoints
    d = 0
    worst = None
    for sp in range(bps.size - 1):
        a, b = float(bps[sp]), float(bps[sp + 1])

        def g(x, a=a):
            return fn.f(x + a)[:, d: d + 1]

        coef = rc.TaylorBernstein(order, 1).taylor_coefficients(g, b - a)[0, 0]
        tau = np.linspace(0, b - a, 200)
        fvals = fn.values(a + tau)[:, d]
        err = float(np.abs(fvals - np.polynomial.Polynomial(coef)(tau)).max())
        miss = float(fvals.max() - bernstein.power_to_bernstein(coef, b - a).max())
        key = (miss > 0, miss if miss > 0 else -err)
        if worst is None or key > worst[0]:
            worst = (key, a, b, coef)
    _, a, b, coef = worst
    h = b - a
    p = bernstein.power_to_bernstein(coef, h)
    tau = np.linspace(0, h, 400)
    fv = fn.values(a + tau)[:, d]
    _, _, tmax, _ = true_extrema(fn, a, b, n_dense=801, dims=[d])
    poly = np.polynomial.Polynomial(coef)(tau)
    ctrl_t, _ = bernstein.control_points(p, h)
    gt = np.linspace(0, fn.duration, grid_n)
    gt = gt[(gt >= a) & (gt <= b)]
    gv = fn.values(gt)[:, d] if gt.size else np.zeros(0)
    fig, ax = plt.subplots(figsize=(6.4, 3.8))
    ax.plot(a + tau, fv, "k-", lw=2, label=f"f: torque of joint {d + 1}")
    ax.plot(a + tau, poly, "b--", lw=1.5, label=f"Taylor polynomial, order {order} (at start)")
    ax.plot(a + ctrl_t, p, "o-", color="tab:orange", ms=5, lw=1,
            label="Bernstein control polygon (Eq. 4)")
    ax.axhline(p.max(), color="tab:orange", ls=":", lw=1.2, label="Eq. 5 bounds: min/max p_i")
    ax.axhline(p.min(), color="tab:orange", ls=":", lw=1.2)
    ax.axhline(tmax[d], color="k", ls="-.", lw=0.8, label="true max on the span")
    if gt.size:
        ax.plot(gt, gv, "s", color="tab:gray", ms=7, label=f"grid samples (N={grid_n} on [0, T])")
        ax.axhline(gv.max(), color="tab:gray", ls="--", lw=0.8, label="grid max")
    ax.set_xlabel("time t [s]")
    ax.set_ylabel(f"torque [{fn.unit}]")
    ax.set_title(f"{fn.name}: one knot span [{a:.2f}, {b:.2f}] s, 1 interval, order {order}")
    ax.legend(loc="best", fontsize=7)
    savefig(fig, ctx.figure("taylor_vs_grid_interval.png"))
    return {"interval_s": [a, b], "joint": d + 1, "order": order,
            "taylor_poly_max": float(poly.max()), "bernstein_max": float(p.max()),
            "true_max": float(tmax[d]), "grid_max": float(gv.max()) if gt.size else None}


def _front(x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    o = np.argsort(x)
    return x[o], np.minimum.accumulate(y[o])


def figure_pareto(df: pd.DataFrame, ctx: RunContext, functions: list[str]) -> None:
    """Error versus time per evaluation for all methods (Pareto fronts)."""
    floor = 1e-14
    fig, axes = plt.subplots(len(functions), 2, figsize=(9, 2.6 * len(functions)), squeeze=False)
    for r, fname in enumerate(functions):
        sub = df[(df["function"] == fname) & np.isfinite(df["time_s"])]
        for c, (col, lab) in enumerate((("under_rel", "under-estimation (missed)"),
                                        ("over_rel", "over-estimation (conservative)"))):
            ax = axes[r, c]
            for fam in FAMILIES:
                s = sub[sub["method"] == fam]
                if s.empty:
                    continue
                x = s["time_s"].to_numpy()
                y = np.maximum(s[col].to_numpy(), floor)
                ax.scatter(x, y, s=8, alpha=0.35, color=_COLORS[fam])
                fx, fy = _front(x, y)
                ax.step(fx, fy, where="post", color=_COLORS[fam], lw=1.5, label=fam)
            ax.set_xscale("log")
            ax.set_yscale("log")
            ax.set_title(f"{fname}: {lab}", fontsize=8)
            ax.set_xlabel("time per evaluation [s]")
            ax.set_ylabel(f"relative to range (0 plotted at {floor:g})", fontsize=7)
            if r == 0 and c == 0:
                ax.legend(fontsize=7)
    fig.tight_layout()
    savefig(fig, ctx.figure("taylor_vs_grid_pareto.png"))


def figure_missrate(df: pd.DataFrame, ctx: RunContext) -> None:
    """Miss rate versus time per trajectory."""
    names = list(dict.fromkeys(df["function"]))
    fig, axes = plt.subplots(1, len(names), figsize=(5.2 * len(names), 3.8), squeeze=False)
    for ax, name in zip(axes[0], names, strict=True):
        sub = df[df["function"] == name]
        g = sub[sub["method"] == "grid"].sort_values("time_per_traj_s")
        ax.plot(g["time_per_traj_s"], g["miss_rate"], "s-", color=_COLORS["grid"], label="grid (N)")
        for _, r in g.iterrows():
            ax.annotate(str(r["n_samples"]), (r["time_per_traj_s"], r["miss_rate"]), fontsize=6)
        for fam, ls in (("taylor", "-"), ("chebyshev", "--"), ("taylor_model", ":")):
            s = sub[sub["method"] == fam]
            if fam == "taylor":
                s = s[s["expansion"] == "start"]
            orders = sorted(s["order"].dropna().unique())
            for i, n in enumerate(orders):
                so = s[s["order"] == n].sort_values("time_per_traj_s")
                ax.plot(so["time_per_traj_s"], so["miss_rate"], ls, marker="o", ms=3,
                        color=_COLORS[fam], alpha=0.4 + 0.6 * (i + 1) / len(orders),
                        label=f"{fam} n={n}")
        ax.set_xscale("log")
        ax.set_ylim(-0.03, 1.03)
        ax.set_xlabel("time per trajectory [s]")
        ax.set_ylabel("miss rate (declared feasible, true peak above limit)")
        ax.set_title(f"{name}: limit {ctx.config['miss_delta']:g}·range below the true peak",
                     fontsize=8)
    axes[0, -1].legend(fontsize=6, loc="center left", bbox_to_anchor=(1.01, 0.5))
    fig.tight_layout()
    savefig(fig, ctx.figure("taylor_vs_grid_missrate.png"))


_QUANTITY_TITLES = {
    "taylor_truncation": "Taylor truncation error (Eq. 2)",
    "chebyshev_interpolation": "Chebyshev interpolation error",
    "taylor_model_remainder": "Taylor-model remainder width",
    "bernstein_excess": "Bernstein bound excess over\nthe polynomial's max (Eq. 5)",
    "taylor_bernstein_excess": "Taylor-Bernstein bound excess\nover the function's max",
    "taylor_model_excess": "Taylor-model bound excess\nover the function's max",
}
_FUNCTION_MARKERS = {"sines": "o", "runge": "s", "arm2": "^"}


def figure_convergence(df: pd.DataFrame, slopes: pd.DataFrame, ctx: RunContext) -> None:
    """Measured convergence orders against the expected ones, one panel per quantity.

    The measured order is the log-log slope of the error versus the interval
    length h; all test functions and orders n in each panel.

    A slope that cannot be measured because fewer than three h give an error above the
    floor (1e-9 × the function's scale; the quantity is exact, e.g. the Bernstein bound
    of a degree-1 polynomial, or the error reaches rounding level at the larger h) is
    drawn as a hollow marker near the bottom axis and explained under
    the figure, never as "nan".  The slopes are ``convergence.csv``; the errors at every
    h they are fitted to, ``convergence_points.csv``.
    """
    quants = list(dict.fromkeys(df["quantity"]))
    funcs = list(dict.fromkeys(df["function"]))
    cols = 3
    rows = -(-len(quants) // cols)
    fig, axes = plt.subplots(rows, cols, figsize=figsize(rows, cols, aspect=0.75),
                             squeeze=False, sharex=True)
    orders = sorted(int(n) for n in slopes["order"].unique())
    top = float(np.nanmax(np.r_[slopes["measured_slope"].to_numpy(dtype=float),
                                slopes["expected_slope"].to_numpy(dtype=float)])) + 1.0
    for k, q in enumerate(quants):
        ax = axes[k // cols, k % cols]
        sq = slopes[slopes["quantity"] == q]
        exp = sq.groupby("order")["expected_slope"].first()
        ax.plot(exp.index, exp.to_numpy(), "--", color="k", lw=1, label="expected")
        for i, fname in enumerate(funcs):
            sf = sq[sq["function"] == fname].sort_values("order")
            m = _FUNCTION_MARKERS.get(fname, "D")
            x = sf["order"].to_numpy(dtype=float) + (i - 1) * 0.12
            v = sf["measured_slope"].to_numpy(dtype=float)
            ok = np.isfinite(v)
            ax.plot(x[ok], v[ok], m, ms=4, color=f"C{i}", label=fname)
            if (~ok).any():
                ax.plot(x[~ok], np.full((~ok).sum(), 0.4), m, ms=4, mfc="none",
                        color=f"C{i}")
        ax.set_title(_QUANTITY_TITLES.get(q, q))
        ax.set_ylim(0, top)
        ax.set_xticks(orders)
        if k % cols == 0:
            ax.set_ylabel("convergence order (slope)")
        if k // cols == rows - 1:
            ax.set_xlabel("Taylor / interpolation order n")
    for k in range(len(quants), rows * cols):
        axes[k // cols, k % cols].set_visible(False)
    axes[0, 0].legend(loc="upper left")
    fig.suptitle("taylor-vs-grid: error ~ h^slope, measured on three test functions")
    fig.tight_layout(rect=(0, 0.04, 1, 1))
    if slopes["measured_slope"].isna().any():
        fig.text(0.01, 0.005, "hollow markers at the bottom: no slope to measure — fewer than "
                 "three interval lengths give an error above 1e-9 × the function's scale (the "
                 "quantity is exact up to rounding there)", fontsize=6.5, va="bottom")
    savefig(fig, ctx.figure("taylor_vs_grid_convergence.png"))


# ----------------------------------------------------------------- findings

def _fmt(x: float) -> str:
    return f"{x:.3g}"


def findings(df: pd.DataFrame, miss: pd.DataFrame, slopes: pd.DataFrame) -> tuple[str, dict]:
    """Generated text of what the measurements show, and the numbers behind it."""
    lines, summ = [], {}
    tay = df[df["method"] == "taylor"]
    bad = tay[tay["under_rel"] > UNDER_TOL]
    summ["taylor_configs"] = len(tay)
    summ["taylor_configs_missing"] = len(bad)
    lines.append(f"- The paper's Taylor–Bernstein bound (Eq. 5 applied to the Taylor polynomial "
                 f"of Eq. 2) under-estimated the true extremum (by more than {UNDER_TOL:g} of the "
                 f"range) in {len(bad)} of {len(tay)} configurations.")
    if len(bad):
        w = bad.loc[bad["under_rel"].idxmax()]
        summ["taylor_worst_under_rel"] = float(w["under_rel"])
        lines.append(f"  Worst: `{w['function']}`, order {w['order']}, {w['intervals']} "
                     f"interval(s), expansion {w['expansion']}: the bound is "
                     f"{_fmt(100 * w['under_rel'])} % of the range below the true extremum "
                     f"({_fmt(w['under_abs'])} {w['unit']}).")
        for fname, g in bad.groupby("function", sort=False):
            lines.append(f"  `{fname}`: misses at orders {sorted(set(g['order'].astype(int)))} "
                         f"with intervals {sorted(set(g['intervals'].astype(int)))} "
                         f"(max {_fmt(100 * g['under_rel'].max())} % of range).")
    ok = tay[(tay["order"] >= 4) & (tay["intervals"] >= 16)]
    if len(ok):
        summ["taylor_n4_k16_worst_under_rel"] = float(ok["under_rel"].max())
        lines.append(f"- With order >= 4 and >= 16 intervals its worst under-estimation is "
                     f"{_fmt(100 * ok['under_rel'].max())} % of the range (over-estimation up to "
                     f"{_fmt(100 * ok['over_rel'].max())} %).")
    poly = tay[(tay["function"] == "polynomial") & (tay["order"] >= 6)]
    if len(poly):
        summ["polynomial_exact_worst_under_rel"] = float(poly["under_rel"].max())
        lines.append(f"- On the degree-6 polynomial, order >= 6 makes the Taylor polynomial exact: "
                     f"worst under-estimation {_fmt(poly['under_rel'].max())} (relative), i.e. the "
                     f"enclosure contains the range as Eq. 5 says.")
    grid = df[df["method"] == "grid"]
    for fname, g in grid.groupby("function", sort=False):
        g2 = g[g["under_rel"] <= 1e-3]
        nmin = int(g2["n_samples"].min()) if len(g2) else None
        summ[f"grid_N_under_1e-3_{fname}"] = nmin
        lines.append(f"- Grid on `{fname}`: under-estimation {_fmt(100 * g['under_rel'].max())} % "
                     f"at N={int(g['n_samples'].min())}; first N with <= 0.1 %: {nmin}; at "
                     f"N={int(g['n_samples'].max())}: {_fmt(100 * g['under_rel'].iloc[-1])} %. "
                     f"The grid never over-estimates (over = {_fmt(g['over_rel'].max())}).")
    for fam in FAMILIES:
        s = df[(df["method"] == fam) & (df["status"] == "ok")]
        if fam == "grid" or s.empty:
            continue
        summ[f"{fam}_worst_under_rel"] = float(s["under_rel"].max())
    if "taylor_model" in set(df["method"]):
        s = df[df["method"] == "taylor_model"]
        okm = s[s["status"] == "ok"]
        good = okm[(okm["order"] >= 4) & (okm["intervals"] >= 16)]
        lines.append(f"- Taylor models (rigorous): worst under-estimation over {len(okm)} "
                     f"configurations with finite enclosures: {_fmt(okm['under_rel'].max())} "
                     f"(must be 0); worst over-estimation with order >= 4 and >= 16 intervals: "
                     f"{_fmt(100 * good['over_rel'].max())} % of the range.")
        summ["taylor_model_worst_under_rel"] = float(okm["under_rel"].max())
        failed = s[s["status"] != "ok"]
        summ["taylor_model_failed_configs"] = len(failed)
        if len(failed):
            lines.append(f"  {len(failed)} configuration(s) gave no finite enclosure (infinite "
                         f"bounds, counted as infinite over-estimation): " + "; ".join(
                             f"`{r['function']}` n={r['order']} k={r['intervals']}"
                             for _, r in failed.iterrows())
                         + f" ({failed['status'].iloc[0]}). On `runge` the cause is the "
                         "dependency problem of interval arithmetic: x·x over an interval "
                         "containing 0 is [-w², w²], so 1 + 25 x² straddles 0 on wide intervals.")
    rep = []
    grid_ns = df.loc[df["method"] == "grid", "n_samples"].dropna().astype(int)
    n_rep = int(grid_ns.iloc[np.argmin(np.abs(grid_ns.to_numpy() - 100))]) if len(grid_ns) else 0
    for fname in dict.fromkeys(df["function"]):
        for fam, cond in (("grid", df["n_samples"] == n_rep),
                          ("taylor", (df["order"] == 4) & (df["intervals"] == 16)
                           & (df["expansion"] == "start")),
                          ("taylor", (df["order"] == 4) & (df["intervals"] == 16)
                           & (df["expansion"] == "mid")),
                          ("chebyshev", (df["order"] == 4) & (df["intervals"] == 16)),
                          ("taylor_model", (df["order"] == 4) & (df["intervals"] == 16))):
            r = df[(df["function"] == fname) & (df["method"] == fam) & cond.fillna(False)]
            if len(r):
                r = r.iloc[0]
                par = (f"N={r['n_samples']}" if fam == "grid" else
                       f"n=4, k=16{', ' + r['expansion'] if fam == 'taylor' else ''}")
                rep.append({"function": fname, "method": fam, "parameters": par,
                            "under [% of range]": 100 * r["under_rel"],
                            "over [% of range]": 100 * r["over_rel"],
                            "time [ms]": 1e3 * r["time_s"]})
    if rep:
        lines.append("")
        lines.append(f"Representative settings (order 4 on 16 intervals; grid N = {n_rep}):")
        lines.append("")
        lines.append(to_markdown(pd.DataFrame(rep)))
    lines.append("")
    lines.append("Miss rate (limit just below the true peak of every joint; percentage of "
                 "trajectories declared feasible although they violate it):")
    lines.append("")
    for fname, g in miss.groupby("function", sort=False):
        gr = g[g["method"] == "grid"]
        lines.append(f"`{fname}` ({int(g['n_traj'].iloc[0])} trajectories). Grid: " + ", ".join(
            f"N={r['n_samples']}: {_fmt(100 * r['miss_rate'])} %" for _, r in gr.iterrows()))
        lines.append("")
        rest = g[(g["method"] != "grid") & ~((g["method"] == "taylor")
                                              & (g["expansion"] != "start"))].copy()
        rest["k"] = rest["intervals"].astype(int)
        rest["row"] = rest["method"] + " n=" + rest["order"].astype(int).astype(str)
        piv = rest.pivot_table(index="row", columns="k", values="miss_rate", sort=False)
        piv = (100 * piv).reset_index()
        piv.columns = ["method (Taylor: expansion at start)"] + [f"k={c} [%]" for c in
                                                                 piv.columns[1:]]
        lines.append(to_markdown(piv))
        for fam in FAMILIES:
            s_ = g[g["method"] == fam]
            if len(s_):
                summ[f"miss_{fname}_{fam}_max"] = float(s_["miss_rate"].max())
                summ[f"miss_{fname}_{fam}_min"] = float(s_["miss_rate"].min())
    if len(miss):
        lines.append("A grid whose samples fall on the knots (N = 5 here: t = 0, 0.5, ..., 2 s) "
                     "samples the torque where it has kinks (the third derivative of a cubic "
                     "B-spline jumps) and often its peak, which is why N = 5 misses less than "
                     "N = 10 ... 200.")
    lines.append("")
    lines.append("Convergence (log–log slopes of error vs interval length; expected in brackets):")
    for fname, g in slopes.groupby("function", sort=False):
        parts = [f"{r['quantity']} n={r['order']}: " + (
            _fmt(r["measured_slope"]) if np.isfinite(r["measured_slope"])
            else f"n/a ({r['points_used']} usable points: exact or no finite value)")
            + f" [{r['expected_slope']}]" for _, r in g.iterrows()]
        lines.append(f"- `{fname}`: " + "; ".join(parts))
    be = slopes[slopes["quantity"] == "bernstein_excess"]["measured_slope"].dropna()
    tt = slopes[slopes["quantity"] == "taylor_truncation"]
    if len(be):
        summ["bernstein_excess_slope_median"] = float(be.median())
    if len(tt):
        summ["taylor_truncation_slope_minus_expected_max_abs"] = float(
            (tt["measured_slope"] - tt["expected_slope"]).abs().max())
    return "\n".join(lines), summ


# ----------------------------------------------------------------- run

def run(ctx: RunContext) -> dict:
    """Run every measurement and write the tables and figures; returns the summary."""
    cfg = config(ctx.quick)
    cfg["taylor_model"] = taylor_model_available()
    cfg["under_tol_findings"] = UNDER_TOL
    ctx.config.update(cfg)
    rng = np.random.default_rng(ctx.seed)
    fns = analytic_functions() + [
        arm_function("arm2", rng, duration=cfg["duration"], n_ctrl=cfg["n_ctrl"],
                     degree=cfg["degree"], interior=True),
        arm_function("arm3", rng, duration=cfg["duration"], n_ctrl=cfg["n_ctrl"],
                     degree=cfg["degree"], interior=True),
    ]
    df = sweep(fns, cfg, ctx)
    miss = miss_rate(cfg, ctx, rng)
    conv_fns = [f for f in fns if f.name in ("sines", "runge", "arm2")]
    conv, slopes = convergence(conv_fns, cfg)

    interval_info = figure_interval(fns[3], ctx)
    figure_pareto(df, ctx, ["sines", "runge", "arm3"])
    figure_missrate(miss, ctx)
    figure_convergence(conv, slopes, ctx)

    text, summ = findings(df, miss, slopes)
    note = ("Sweep of every method and parameter on every test function: under-/over-estimation "
            "of the extrema over the whole span (relative to the true range; absolute in the "
            "function's unit) and the median wall time of one `bounds` call. Ground truth: dense "
            "sampling + scipy.optimize.minimize_scalar refinement. Arm functions use interval "
            "counts that are multiples of the knot spans (a spline's jet is exact inside one "
            "span only).\n\n## Findings (generated)\n\n" + text)
    write_table(df, ctx.results_dir / "results.csv", title="taylor-vs-grid: sweep", note=note)
    write_table(miss, ctx.results_dir / "missrate.csv", title="taylor-vs-grid: miss rate",
                note=f"{cfg['miss_n_traj']} seeded random cubic B-spline trajectories per arm; "
                     f"limit = true peak - {cfg['miss_delta']:g} x range for every joint; "
                     "miss_rate = fraction the method declares feasible.")
    write_table(slopes, ctx.results_dir / "convergence.csv",
                title="taylor-vs-grid: convergence slopes",
                note="Least-squares log-log slopes of the error versus the interval length over "
                     "the (up to 5) smallest lengths whose error is finite and above "
                     "1e-9 x max|f| (points_used). NaN: fewer than 3 such points (e.g. the "
                     "Bernstein excess of a linear polynomial is exactly 0).")
    conv.to_csv(ctx.results_dir / "convergence_points.csv", index=False, float_format="%.6g")
    (ctx.results_dir / "findings.md").write_text(
        "# taylor-vs-grid: findings (generated)\n\n" + text + "\n\n## Convergence slopes\n\n"
        + to_markdown(slopes))
    summary = {
        "n_sweep_rows": len(df), "n_miss_rows": len(miss), "interval_figure": interval_info,
        **{k: (None if isinstance(v, float) and math.isnan(v) else v) for k, v in summ.items()},
    }
    return summary
