"""Benchmark ``bench-dynamics``: generic and jet RNEA, and the derivative paths.

Measured in one run on the machine it runs on (medians of repeated calls):

1. Generic numeric RNEA (:func:`repro.dynamics.rnea`, Python recursion with
   numpy component operations) versus ``pin.rnea`` (C++), per state, unbatched
   and batched (the batch is a value axis of every component).
2. Numpy-jet RNEA (:func:`repro.dynamics.split` on the per-interval jets of a
   B-spline trajectory) of order 2, 4, 6 on all intervals in one batched call.
3. For each derivative path of :class:`repro.dynamics.paths.TorquePolynomials`
   (Γ_free and D2 polynomials per interval, Jacobian w.r.t. all control points):
   build time, time of values, time of values + Jacobian, peak memory; each
   path in its own subprocess (peak RSS from ``/usr/bin/time -v`` when present,
   else ``resource.getrusage``).  CasADi runs in its virtual machine; no C code
   is generated or compiled (the issue measured 10 minutes of gcc for 27 MB).
4. Accuracy: agreement of the CasADi and numpy jets, and the error of the
   order-n Taylor polynomial (the paper's) and of the Chebyshev interpolant
   against the true dynamics at dense times.
5. The jet graphs (:mod:`repro.studies.bench_jets`): the Taylor rows compiled to C
   (cold compile, warm load, values, Jacobian, ratio to today's VM path in the same run),
   the exact curvature of the torque rows (or its refusal) and the Taylor kinematic rows,
   per robot at a motion's resolution.

Targets (issue 6): values + Jacobian < 20 ms per evaluation, build < 2 min,
peak memory < 4 GB (hrp2, 50 intervals, order 4).
"""

from __future__ import annotations

import json
import os
import re
import shutil
import subprocess
import sys
import time
from typing import Any

import numpy as np
import pandas as pd
import pinocchio as pin

from repro.results.plotting import plt, savefig
from repro.results.tables import write_table

NAME = "bench-dynamics"
DESCRIPTION = "benchmark: generic/jet RNEA vs Pinocchio, derivative paths (time, build, memory)"
DEFAULT_SEED = 20100906

TARGET_EVAL_S = 0.020
TARGET_BUILD_S = 120.0
TARGET_MEM_MB = 4096.0


def _median_time(f, repeat: int, cpu: bool = False) -> float | tuple[float, float]:
    """Median wall time [s] of ``repeat`` calls (and median CPU time if ``cpu``)."""
    ts, cs = [], []
    for _ in range(repeat):
        t0, c0 = time.perf_counter(), time.process_time()
        f()
        ts.append(time.perf_counter() - t0)
        cs.append(time.process_time() - c0)
    if cpu:
        return float(np.median(ts)), float(np.median(cs))
    return float(np.median(ts))


def _phases(robot, spline, P, n_intervals: int):
    """Three flexing-like phases (feet / feet + hands / feet) with closed-form force maps.

    The maps (Eqs. 9-15, mu = 0.3) are taken at the trajectory's configuration
    at each phase start.
    """
    from repro.dynamics.paths import closed_form_phase

    a, b = n_intervals * 3 // 10, n_intervals * 7 // 10
    spans = [(0, a, ["r_sole", "l_sole"]), (a, b, ["r_sole", "l_sole", "r_hand", "l_hand"]),
             (b, n_intervals, ["r_sole", "l_sole"])]
    t0 = np.linspace(0.0, spline.duration, n_intervals + 1)
    out = []
    for lo, hi, names in spans:
        q = spline.evaluate(P, t0[lo:lo + 1])[0]
        out.append(closed_form_phase(robot, q, names, list(range(lo, hi)), mu=0.3))
    return out


def _trajectory(robot_name: str, n_ctrl: int, duration: float, n_intervals: int, amp: float,
                seed: int):
    from repro import models
    from repro.curves.bspline import BSpline

    robot = models.load(robot_name)
    spline = BSpline(3, n_ctrl, duration)
    edges = np.linspace(0.0, duration, n_intervals + 1)
    rng = np.random.default_rng(seed)
    P = robot.q0[None, :] + amp * rng.standard_normal((n_ctrl, robot.nq))
    return robot, spline, edges, P


def _rnea_timing(robot, B: int, repeat: int, rng) -> dict[str, float]:
    """Per-state times [s] of pin.rnea, generic unbatched, generic batched; max error."""
    from repro.dynamics import rnea

    m = robot.model
    d = m.createData()
    Q = robot.q0[None, :] + 0.3 * rng.standard_normal((B, m.nq))
    V = rng.standard_normal((B, m.nv))
    A = rng.standard_normal((B, m.nv))
    t_pin = _median_time(lambda: [pin.rnea(m, d, Q[i], V[i], A[i]) for i in range(B)],
                         repeat) / B
    t_one = _median_time(lambda: rnea(robot, Q[0], V[0], A[0]), repeat * 3)
    t_batch = _median_time(lambda: rnea(robot, Q, V, A), repeat) / B
    T = rnea(robot, Q[:20], V[:20], A[:20])
    err = max(float(np.max(np.abs(T[i] - pin.rnea(m, d, Q[i], V[i], A[i])))) for i in range(20))
    return {"pin": t_pin, "one": t_one, "batch": t_batch, "err": err}


def _child(spec: dict[str, Any]) -> dict[str, Any]:
    """Measure one derivative path (run in a subprocess)."""
    import resource

    from repro.dynamics.paths import TorquePolynomials

    robot, spline, edges, P = _trajectory(spec["robot"], spec["n_ctrl"], spec["duration"],
                                          spec["n_intervals"], spec["amp"], spec["seed"])
    rss0 = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0
    kw = {}
    if spec["path"] == "casadi":
        kw = {"casadi_jacobian": spec["jac"], "casadi_parallel": spec["parallel"]}
    if spec.get("phases"):
        kw["phases"] = _phases(robot, spline, P, spec["n_intervals"])
    tp = TorquePolynomials(robot, spline, edges, spec["order"], path=spec["path"], **kw)
    out: dict[str, Any] = {"build_s": tp.build_time, "rss_after_import_mb": rss0}
    if spec["path"] == "casadi":
        out.update(casadi_graph_s=tp.casadi_graph_time, casadi_function_s=tp.casadi_function_time,
                   casadi_nodes=tp.casadi_nodes, casadi_jac_nodes=tp.casadi_jac_nodes)
    r = spec["repeat"]
    t0 = time.perf_counter()
    vals = tp.values(P)
    out["values_first_s"] = time.perf_counter() - t0
    out["values_s"], out["values_cpu_s"] = _median_time(lambda: tp.values(P), r, cpu=True)
    if spec["path"] != "numpy":
        t0 = time.perf_counter()
        _, J = tp.jacobian(P)
        out["jacobian_first_s"] = time.perf_counter() - t0
        reps = r if spec["path"] != "casadi" else (2 if spec.get("jac") == "lazy" else 3)
        out["jacobian_s"], out["jacobian_cpu_s"] = _median_time(lambda: tp.jacobian(P), reps,
                                                                cpu=True)
        out["jacobian_shape"] = list(J.shape)
        out["jacobian_nnz"] = int(J.nnz)
    out["coefficients"] = vals.coefficients.tolist() if spec.get("return_values") else None
    out["maxrss_self_mb"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0
    return out


def _run_child(spec: dict[str, Any]) -> dict[str, Any]:
    code = ("import json, sys; from repro.studies.bench_dynamics import _child; "
            "print('@@' + json.dumps(_child(json.loads(sys.argv[1]))))")
    cmd = [sys.executable, "-c", code, json.dumps(spec)]
    timer = shutil.which("time") or ("/usr/bin/time" if os.path.exists("/usr/bin/time") else None)
    if timer:
        cmd = [timer, "-v", *cmd]
    t0 = time.perf_counter()
    res = subprocess.run(cmd, capture_output=True, text=True, env={**os.environ,
                         "OMP_NUM_THREADS": "1"}, check=False)
    wall = time.perf_counter() - t0
    line = [x for x in res.stdout.splitlines() if x.startswith("@@")]
    if res.returncode != 0 or not line:
        raise RuntimeError(f"bench child failed ({spec}):\n{res.stderr[-3000:]}")
    out = json.loads(line[-1][2:])
    out["subprocess_wall_s"] = wall
    m = re.search(r"Maximum resident set size \(kbytes\): (\d+)", res.stderr)
    out["peak_rss_mb"] = int(m.group(1)) / 1024.0 if m else out["maxrss_self_mb"]
    out["peak_rss_source"] = "/usr/bin/time -v" if m else "resource.getrusage"
    return out


def run(ctx) -> dict:
    """Run the benchmark; writes results.csv/md and one figure."""
    from repro import models
    from repro.dynamics import rnea, split
    from repro.dynamics.paths import spline_jets

    quick = ctx.quick
    load_start = os.getloadavg()[0]
    cfg = {
        "robot": "hrp2",
        "rnea_robots": ["hrp2_2d"] if quick else ["hrp2", "talos"],
        "n_ctrl": 8 if quick else 13,
        "duration": 2.0 if quick else 5.0,
        "n_intervals": 10 if quick else 50,
        "order": 3 if quick else 4,
        "jet_orders": [2, 4] if quick else [2, 4, 6],
        "amp_rad": 0.1,
        "batch": 200 if quick else 1000,
        "repeat": 3 if quick else 7,
        "casadi_variants": ([("symbolic", "serial")] if quick else
                            [("symbolic", "serial"), ("symbolic", "thread"), ("lazy", "serial")]),
        "casadi_compiled": ("sections rnea/jet-rnea/paths: no (VM); section jets: the jet "
                            "graphs compiled to C (gcc -O0) in a temporary cache"),
        # section jets (repro.studies.bench_jets): robot, spline (control points, spans,
        # intervals per span), order, contact phases; torques and/or kinematic rows
        "jet_cases": ([dict(robot="hrp2_2d", n_ctrl=15, per_span=3, order=4, torques=True,
                            kinematics=False, pairs=0),
                       dict(robot="hrp2", n_ctrl=6, per_span=2, order=2, torques=False,
                            kinematics=True, pairs=10)] if quick else
                      [dict(robot="hrp2_2d", n_ctrl=15, per_span=3, order=4, torques=True,
                            kinematics=False, pairs=0),
                       dict(robot="hrp2", n_ctrl=18, per_span=2, order=4, torques=True,
                            kinematics=True, pairs=0),
                       dict(robot="talos", n_ctrl=18, per_span=2, order=4, torques=True,
                            kinematics=True, pairs=0)]),
        "seed": ctx.seed,
        "threads": "OMP_NUM_THREADS=1 in the subprocesses",
    }
    ctx.config.update(cfg)
    rows: list[dict[str, Any]] = []

    def add(section, robot, path, metric, value, unit, target=None, note=""):
        ok = "" if target is None else ("yes" if value < target else "NO")
        rows.append(dict(section=section, robot=robot, path=path, metric=metric, value=value,
                         unit=unit, target="" if target is None else target, meets_target=ok,
                         note=note))

    # 1. generic numeric RNEA vs pin.rnea ------------------------------------------------
    rng = np.random.default_rng(ctx.seed)
    summary: dict[str, Any] = {}
    for name in cfg["rnea_robots"]:
        res = _rnea_timing(models.load(name), cfg["batch"], cfg["repeat"], rng)
        B = cfg["batch"]
        add("rnea", name, "pin.rnea", "time per state", res["pin"] * 1e6, "us")
        add("rnea", name, "generic (unbatched)", "time per state", res["one"] * 1e6, "us")
        add("rnea", name, f"generic (batch {B})", "time per state", res["batch"] * 1e6, "us")
        add("rnea", name, "generic (unbatched)", "ratio to pin.rnea", res["one"] / res["pin"], "x")
        add("rnea", name, f"generic (batch {B})", "ratio to pin.rnea",
            res["batch"] / res["pin"], "x")
        add("rnea", name, "generic", "max abs(tau - pin.rnea)", res["err"], "N·m")
        summary[f"rnea_ratio_unbatched_{name}"] = res["one"] / res["pin"]
        summary[f"rnea_ratio_batched_{name}"] = res["batch"] / res["pin"]

    # 2. numpy-jet RNEA on all intervals in one batched call ------------------------------
    robot, spline, edges, P = _trajectory(cfg["robot"], cfg["n_ctrl"], cfg["duration"],
                                          cfg["n_intervals"], cfg["amp_rad"], ctx.seed)
    jet_times = {}
    for order in cfg["jet_orders"]:
        qj, vj, aj = spline_jets(spline, P, edges, order)
        t, tc = _median_time(lambda qj=qj, vj=vj, aj=aj: rnea(robot, qj, vj, aj),
                             2 * cfg["repeat"], cpu=True)
        ts = _median_time(lambda qj=qj, vj=vj, aj=aj: split(robot, qj, vj, aj), cfg["repeat"])
        jet_times[order] = (t, tc)
        add("jet-rnea", cfg["robot"], "numpy jets", f"rnea order {order}, "
            f"{cfg['n_intervals']} intervals", t * 1e3, "ms")
        add("jet-rnea", cfg["robot"], "numpy jets", f"rnea order {order}, "
            f"{cfg['n_intervals']} intervals, CPU time", tc * 1e3, "ms")
        add("jet-rnea", cfg["robot"], "numpy jets", f"split order {order}, "
            f"{cfg['n_intervals']} intervals", ts * 1e3, "ms")
        summary[f"jet_rnea_order{order}_ms"] = t * 1e3
        summary[f"jet_rnea_order{order}_cpu_ms"] = tc * 1e3

    # 3. derivative paths, each in a subprocess ---------------------------------------------
    base = dict(robot=cfg["robot"], n_ctrl=cfg["n_ctrl"], duration=cfg["duration"],
                n_intervals=cfg["n_intervals"], amp=cfg["amp_rad"], seed=ctx.seed,
                order=cfg["order"], repeat=cfg["repeat"])
    specs = [("chebyshev", dict(path="chebyshev")),
             ("chebyshev + contacts", dict(path="chebyshev", phases=True)),
             ("numpy", dict(path="numpy", return_values=True))]
    for jac, par in cfg["casadi_variants"]:
        specs.append((f"casadi-{jac}-{par}", dict(path="casadi", jac=jac, parallel=par,
                                                  return_values=(jac, par) == ("symbolic",
                                                                               "serial"))))
    results = {}
    for label, extra in specs:
        res = _run_child({**base, **extra})
        results[label] = res
        R = cfg["robot"]
        add("paths", R, label, "build", res["build_s"], "s", TARGET_BUILD_S)
        add("paths", R, label, "values", res["values_s"] * 1e3, "ms")
        if "jacobian_s" in res:
            add("paths", R, label, "values + Jacobian", res["jacobian_s"] * 1e3, "ms",
                TARGET_EVAL_S * 1e3, note=f"Jacobian {res['jacobian_shape']}, "
                f"nnz {res['jacobian_nnz']}")
            add("paths", R, label, "values + Jacobian, CPU time", res["jacobian_cpu_s"] * 1e3,
                "ms", note="process CPU time (the machine is shared)")
            add("paths", R, label, "values + Jacobian, first call", res["jacobian_first_s"] * 1e3,
                "ms")
        add("paths", R, label, "peak memory", res["peak_rss_mb"], "MB", TARGET_MEM_MB,
            note=f"{res['peak_rss_source']}; after imports {res['rss_after_import_mb']:.0f} MB")
        if label.startswith("casadi"):
            add("paths", R, label, "SX instructions per interval (values)",
                res["casadi_nodes"], "count")
            if res["casadi_jac_nodes"] > 0:
                add("paths", R, label, "SX instructions per interval (values + Jacobian)",
                    res["casadi_jac_nodes"], "count")
        summary[f"{label}_values_ms"] = res["values_s"] * 1e3
        if "jacobian_s" in res:
            summary[f"{label}_values_jacobian_ms"] = res["jacobian_s"] * 1e3
        summary[f"{label}_build_s"] = res["build_s"]
        summary[f"{label}_peak_mb"] = res["peak_rss_mb"]

    # 4. accuracy ---------------------------------------------------------------------------
    from repro.dynamics.paths import TorquePolynomials

    Cn = np.asarray(results["numpy"]["coefficients"])
    cas_key = next(k for k in results if k.startswith("casadi") and
                   results[k].get("coefficients") is not None)
    Cc = np.asarray(results[cas_key]["coefficients"])
    rel = float(np.max(np.abs(Cc - Cn)) / np.max(np.abs(Cn)))
    add("accuracy", cfg["robot"], "casadi vs numpy jets", "max relative difference", rel, "1")
    summary["casadi_vs_numpy_rel"] = rel
    t = np.linspace(0.0, cfg["duration"], 2001)
    q, v, a = (spline.evaluate(P, t, r) for r in range(3))
    ref = np.concatenate(split(robot, q, v, a), axis=1)
    mag = float(np.max(np.abs(ref)))
    cheb = TorquePolynomials(robot, spline, edges, cfg["order"], path="chebyshev")
    errs = {}
    for label, vals in (("numpy (Taylor)", Cn), ("chebyshev", cheb.values(P).coefficients)):
        from repro.dynamics.paths import PolyValues

        e = float(np.max(np.abs(PolyValues(vals, cheb.n_act).evaluate(edges, t) - ref)))
        errs[label] = e
        add("accuracy", cfg["robot"], label, "max abs(poly - true) / max abs(true), 2001 times",
            e / mag, "1", note=f"order {cfg['order']}, {cfg['n_intervals']} intervals")
    summary["taylor_rel_error"] = errs["numpy (Taylor)"] / mag
    summary["chebyshev_rel_error"] = errs["chebyshev"] / mag

    # 5. jet graphs: compiled Taylor rows and curvature vs today's VM path (same run) -----
    from repro.studies import bench_jets

    for case in cfg["jet_cases"]:
        res = bench_jets.run_robot({**case, "duration": cfg["duration"], "amp": cfg["amp_rad"],
                                    "seed": ctx.seed, "repeat": cfg["repeat"]})
        summary.update(bench_jets.rows(case["robot"], res, add))

    load_end = os.getloadavg()[0]
    summary["load_average_1min_start"] = load_start
    summary["load_average_1min_end"] = load_end
    add("machine", "", "", "1-min load average at start / end", load_start, "processes",
        note=f"end {load_end:.2f}; {os.cpu_count()} CPUs; other jobs may share the machine")
    df = pd.DataFrame(rows)
    write_table(df, ctx.results_dir / "results.csv",
                title="bench-dynamics: generic/jet RNEA and derivative paths",
                note=(f"robot {cfg['robot']}, {cfg['n_intervals']} intervals, order "
                      f"{cfg['order']}, cubic B-spline with {cfg['n_ctrl']} control points "
                      f"over {cfg['duration']} s; medians of {cfg['repeat']} calls; targets: "
                      "values + Jacobian < 20 ms, build < 120 s, peak memory < 4096 MB. "
                      "Sections rnea/jet-rnea/paths: CasADi in its VM (no C compilation). "
                      "'chebyshev + contacts': three flexing-like contact phases (feet / "
                      "feet + hands / feet) with the closed-form force map; Γ includes the "
                      "contact forces. Sections jets/curvature/kinematics "
                      "(repro.studies.bench_jets): the jet graphs at each case's own "
                      "resolution (config jet_cases), with the same three phases, compiled "
                      "in a fresh temporary cache (cold process) then loaded (warm process); "
                      "times are CPU medians; ratios against today's path in the same run."))

    # figure -------------------------------------------------------------------------------
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.2))
    labels = [k for k in results]
    vals_ms = [results[k]["values_s"] * 1e3 for k in labels]
    jac_ms = [results[k].get("jacobian_s", np.nan) * 1e3 for k in labels]
    x = np.arange(len(labels))
    ax = axes[0]
    ax.bar(x - 0.2, vals_ms, 0.4, label="values")
    ax.bar(x + 0.2, jac_ms, 0.4, label="values + Jacobian")
    jac_cpu = [results[k].get("jacobian_cpu_s", np.nan) * 1e3 for k in labels]
    ax.plot(x + 0.2, jac_cpu, "k_", ms=14, mew=2, label="values + Jacobian, CPU time")
    ax.axhline(TARGET_EVAL_S * 1e3, color="k", ls="--", lw=1, label="target 20 ms")
    ax.set_yscale("log")
    ticks = [k if "jacobian_s" in results[k] else f"{k} (values only)" for k in labels]
    ax.set_xticks(x, ticks, rotation=20, ha="right", fontsize=8)
    ax.set_ylabel("time per evaluation [ms]")
    ax.set_title(f"{cfg['robot']}: {cfg['n_intervals']} intervals, order {cfg['order']}")
    ax.legend(fontsize=8)
    ax = axes[1]
    o = sorted(jet_times)
    ax.plot(o, [jet_times[k][0] * 1e3 for k in o], "o-", label="wall time (median)")
    ax.plot(o, [jet_times[k][1] * 1e3 for k in o], "s--", label="CPU time (median)")
    ax.set_xticks(o)
    ax.set_ylim(bottom=0)
    ax.legend(fontsize=8)
    ax.set_xlabel("jet order")
    ax.set_ylabel("numpy-jet RNEA, one batched call [ms]")
    ax.set_title(f"{cfg['robot']}: all {cfg['n_intervals']} intervals at once")
    ax.grid(alpha=0.3)
    fig.tight_layout()
    savefig(fig, ctx.figure("bench_dynamics_times.png"))
    return summary
