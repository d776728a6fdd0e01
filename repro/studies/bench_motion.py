"""Benchmark ``bench-motion`` (issue 20): where a motion solve spends its time.

For each case of :data:`CASES` (a shipped scenario, its quick or full resolution, a
constraint method) the one motion core solves it once (build → solve → file → verify,
:func:`repro.motion.pipeline.run_scenario`, certificate on) and the benchmark records:

- **the solve**: status (``Solve_Succeeded`` / ``Solved_To_Acceptable_Level`` / failed),
  IPOPT iterations summed over the outer loops (continuation stages, exchange rounds,
  margin rounds) and the number of IPOPT runs, cost, wall times [s] of problem
  construction, solve and verification;
- **per iteration** [ms]: wall, IPOPT's function-evaluation time and the rest (linear
  algebra: MUMPS factorisations and solves, IPOPT's bookkeeping), factorisations per
  iteration (where IPOPT's log states them), the callbacks' own wall times (values,
  Jacobian, Hessian) from the oracle;
- **rows**: the transcription's rows in total and imposed (the exchange method imposes a
  subset) of the last IPOPT run, per family;
- **the split of one evaluation** at the solution (``split.csv``, medians of
  :data:`REPEAT` calls [ms]): each evaluator's values and values + Jacobian (torque
  polynomials, pose / drift polynomials, edge poses, sphere distances, cost polynomial),
  the transcription's assembly (everything :meth:`Transcription.evaluate` does beyond
  the evaluators) and the constraint curvature (Hessian callback);
- **the verdict** of the independent verification of the saved file.

**Baseline in the same run.**  Issue 20 asks for the ratio to the implementation it
measured (two motion stacks, planar and 3D, before the one core).  That code is the
repository's own history: revision :data:`BASELINE_REVISION` is extracted with
``git archive`` into a temporary directory and the same cases (by scenario name,
resolution and method, each tree with its *own* shipped scenario file) run there in a
subprocess, interleaved with the core's runs (baseline, core, next case), so that both
see the same machine load.  Where the revision is not in the clone (a shallow clone),
the baseline columns are absent and the table says why.  Cases marked
``baseline = False`` (the full-resolution HRP-2 rows: the old stack took 22 min for one)
are compared with the committed ``paper_results/flexing_full`` measurement of the old
stack instead, marked as such (``baseline_source``): not the same run.

Both sides run with one BLAS thread (:func:`repro.results.threads.pin_threads`).
Times on the 2-core CI machine are noisy: the table reports one solve per case (the
iteration counts and costs are deterministic; the times are not medians of solves, a
solve of the HRP-2 full-resolution problem being minutes), the split medians of
:data:`REPEAT` evaluations.
"""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys
import tarfile
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from repro.results.plotting import plt, savefig
from repro.results.tables import write_table

NAME = "bench-motion"
DESCRIPTION = ("benchmark: per-iteration split of motion solves (2D, HRP-2 quick and full "
               "resolution, every method), rows imposed, ratio to the pre-core stacks")
DEFAULT_SEED = 0

#: The revision of the two motion stacks issue 20 measured (the relayout commit: the
#: original code moved into the package layout, nothing else changed).
BASELINE_REVISION = "e8b79ab"

#: Evaluations per split measurement (median).
REPEAT = 3

#: The cases: (case, scenario, quick, constraint method or None = the scenario's own,
#: baseline in the same run).
CASES: list[dict[str, Any]] = [
    {"case": "2d-flexing quick", "scenario": "2d-flexing", "quick": True, "method": None,
     "baseline": True},
    {"case": "2d-flexing", "scenario": "2d-flexing", "quick": False, "method": None,
     "baseline": True},
    {"case": "2d-reach-wall quick", "scenario": "2d-reach-wall", "quick": True,
     "method": None, "baseline": True},
    {"case": "2d-reach-wall", "scenario": "2d-reach-wall", "quick": False, "method": None,
     "baseline": True},
    {"case": "hrp2 quick taylor", "scenario": "flexing-hrp2", "quick": True,
     "method": "taylor", "baseline": True},
    {"case": "hrp2 quick chebyshev", "scenario": "flexing-hrp2", "quick": True,
     "method": "chebyshev", "baseline": True},
    {"case": "hrp2 quick taylor_model", "scenario": "flexing-hrp2", "quick": True,
     "method": "taylor_model", "baseline": False},
    {"case": "hrp2 taylor_model", "scenario": "flexing-hrp2", "quick": False,
     "method": "taylor_model", "baseline": False},
    {"case": "hrp2 taylor", "scenario": "flexing-hrp2", "quick": False, "method": "taylor",
     "baseline": False},
]

#: Quick configuration (the test of the study): one 2D case, with its baseline.
QUICK_CASES = ["2d-flexing quick"]

#: Issue 20's aims [s wall, build + solve]: 2D cases; HRP-2 at its own resolution.
AIM_2D_S = 5.0
AIM_HRP2_FULL_S = 60.0

#: The script each side runs for one case (stdin: the case as JSON; stdout: one JSON
#: line).  It uses only the entry points both trees have (scenario.shipped,
#: Scenario.with_overrides, pipeline.run_scenario, MotionResult.row).
_CHILD = r'''
import json, sys, time
case = json.loads(sys.stdin.read())
from repro.motion import pipeline, scenario
sc = scenario.shipped(case["scenario"], quick=case["quick"])
if case.get("method"):
    sc = sc.with_overrides(constraints={"method": case["method"]})
t0 = time.perf_counter()
r = pipeline.run_scenario(sc, certificate=False)
wall = time.perf_counter() - t0
row = r.row()
keep = ("status", "iterations", "cost", "solve_time_s", "t_function_s",
        "t_linear_algebra_s", "n_constraints", "viol_torque_Nm", "viol_friction_N",
        "drift_m")
out = {k: row.get(k) for k in keep}
out["wall_s"] = wall
out["build_time_s"] = float(getattr(r, "build_time", float("nan")))
print("BENCH " + json.dumps(out, default=float), flush=True)
'''


def _git(root: Path, *args: str) -> subprocess.CompletedProcess:
    return subprocess.run(["git", "-C", str(root), *args], capture_output=True, check=False)


def extract_baseline(root: Path, dest: Path, revision: str = BASELINE_REVISION) -> str | None:
    """Extract ``repro/`` and ``experiments/`` of ``revision`` into ``dest``.

    Returns:
        None when extracted, else the reason it could not be (shown in the table).
    """
    if _git(root, "cat-file", "-e", f"{revision}^{{commit}}").returncode != 0:
        return f"revision {revision} not in this clone (shallow clone?)"
    arc = dest / "baseline.tar"
    p = _git(root, "archive", "--format=tar", "-o", str(arc), revision, "repro", "experiments")
    if p.returncode != 0:
        return f"git archive {revision} failed: {p.stderr.decode(errors='replace')[:200]}"
    with tarfile.open(arc) as t:
        t.extractall(dest, filter="data")
    arc.unlink()
    return None


def run_baseline(tree: Path, case: dict[str, Any], timeout_s: float = 3600.0
                 ) -> dict[str, Any]:
    """One case in the baseline tree (a subprocess with ``tree`` first on the path)."""
    env = {**os.environ, "PYTHONPATH": str(tree), "OMP_NUM_THREADS": "1",
           "OPENBLAS_NUM_THREADS": "1", "MKL_NUM_THREADS": "1", "MPLBACKEND": "Agg"}
    try:
        p = subprocess.run([sys.executable, "-c", _CHILD], input=json.dumps(case).encode(),
                           capture_output=True, cwd=tree, env=env, timeout=timeout_s,
                           check=False)
    except subprocess.TimeoutExpired:
        return {"error": f"timeout after {timeout_s:.0f} s"}
    for line in p.stdout.decode(errors="replace").splitlines():
        if line.startswith("BENCH "):
            return json.loads(line[6:])
    tail = p.stderr.decode(errors="replace").strip().splitlines()[-1:] or ["no output"]
    return {"error": f"exit {p.returncode}: {tail[0][:200]}"}


def _median_ms(f, repeat: int = REPEAT) -> float:
    ts = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        f()
        ts.append(time.perf_counter() - t0)
    return 1e3 * float(np.median(ts))


def evaluation_split(result) -> list[dict[str, Any]]:
    """One evaluation at the solution, split per component (median wall time [ms]).

    Each evaluator's values and values + Jacobian, the transcription's assembly and the
    constraint curvature, on the transcription with every row (the exchange method's
    final set is a subset).
    """
    from repro.motion.transcription import Transcription

    prob = result.problem
    tr = Transcription(prob)
    P = result.solution.P
    x = tr.x_of(P)
    recs: list[dict[str, Any]] = []

    def add(component: str, values_ms: float, jacobian_ms: float) -> None:
        recs.append({"component": component, "values_ms": values_ms,
                     "values_jacobian_ms": jacobian_ms})

    evaluators = {"torque polynomials": getattr(prob, "torque", None),
                  "pose polynomials (drift)": getattr(prob, "pose", None),
                  "edge poses": getattr(prob, "edge_pose", None),
                  "sphere distances": getattr(prob, "distances", None)}
    if getattr(tr, "cost_poly", None) is not None and tr.cost_poly is not prob.torque:
        evaluators["cost polynomials"] = tr.cost_poly
    if getattr(prob, "forced", None) is not None and tr.qp:
        evaluators.pop("torque polynomials", None)
    total_ev = [0.0, 0.0]
    for name, ev in evaluators.items():
        if ev is None:
            continue
        v = _median_ms(lambda ev=ev: ev.values(P))
        j = _median_ms(lambda ev=ev: ev.jacobian_blocks(P))
        total_ev[0] += v
        total_ev[1] += j
        add(name, v, j)
    v_all = _median_ms(lambda: tr.evaluate(x, False))
    j_all = _median_ms(lambda: tr.evaluate(x, True))
    add("assembly (rows, Jacobian, cost, Gauss-Newton)", max(v_all - total_ev[0], 0.0),
        max(j_all - total_ev[1], 0.0))
    lam = np.ones(tr.ng)
    try:
        h = _median_ms(lambda: tr.constraint_hessian(x, lam))
    except Exception as exc:  # noqa: BLE001 - recorded, not hidden: a method without curvature
        h = math.nan
        recs.append({"component": "constraint curvature", "values_ms": math.nan,
                     "values_jacobian_ms": math.nan, "note": f"{type(exc).__name__}: {exc}"})
    else:
        add("constraint curvature (Hessian callback)", h, h)
    add("total evaluate()", v_all, j_all)
    return recs


def core_case(case: dict[str, Any], out: Path) -> tuple[dict[str, Any], list[dict]]:
    """One case on the motion core: the results row and the evaluation split."""
    from repro.motion import pipeline, scenario

    sc = scenario.shipped(case["scenario"], quick=case["quick"])
    if case.get("method"):
        sc = sc.with_overrides(constraints={"method": case["method"]})
    t0 = time.perf_counter()
    r = pipeline.run_scenario(sc, out_dir=out, certificate=True)
    wall = time.perf_counter() - t0
    s = r.solution
    row = r.row()
    it = max(int(s.iterations), 1)
    oracle = s.extras.get("oracle_time", {})
    timing = s.extras.get("timing", {})
    fams = s.extras.get("families")
    rows_total = int(fams["rows"].sum()) if isinstance(fams, pd.DataFrame) else -1
    rows_imp = int(fams["rows_imposed"].sum()) if isinstance(fams, pd.DataFrame) else -1
    rec = {
        "case": case["case"], "implementation": "core", "scenario": sc.name,
        "resolution": "quick" if case["quick"] else "scenario",
        "constraint_method": sc.constraints["method"], "parameters": row.get("parameters"),
        "n_variables": row.get("n_variables"), "status": s.status,
        "status_class": s.status_class, "success": bool(s.success),
        "iterations": int(s.iterations), "ipopt_runs": int(s.extras.get("solves", 1)),
        "cost": float(s.cost), "wall_s": wall, "build_s": float(r.build_time),
        "solve_s": float(s.solve_time), "verify_s": float(r.verify_time),
        "per_iter_ms": 1e3 * s.solve_time / it,
        "function_per_iter_ms": 1e3 * s.t_function / it,
        "linear_algebra_per_iter_ms": 1e3 * s.t_linear_algebra / it,
        "callback_values_per_iter_ms": 1e3 * oracle.get("values", math.nan) / it,
        "callback_jacobian_per_iter_ms": 1e3 * oracle.get("jacobian", math.nan) / it,
        "callback_hessian_per_iter_ms": 1e3 * oracle.get("hessian", math.nan) / it,
        "factorizations_per_iter": (timing["factorizations"] / it
                                    if "factorizations" in timing else math.nan),
        "rows_total": rows_total, "rows_imposed": rows_imp,
        "viol_torque_Nm": row.get("viol_torque_Nm"), "viol_friction_N":
        row.get("viol_friction_N"), "drift_m": row.get("drift_m"),
        "certificate": row.get("certificate"), "verdict": row.get("verdict", "n/a"),
    }
    split = [{"case": case["case"], **d} for d in evaluation_split(r)]
    if isinstance(fams, pd.DataFrame):
        for _, f in fams.iterrows():
            split.append({"case": case["case"], "component": f"rows: {f['family']}",
                          "rows": int(f["rows"]), "rows_imposed": int(f["rows_imposed"])})
    return rec, split


def _committed_old_full(root: Path, method: str) -> dict[str, Any] | None:
    """The old stack's committed full-resolution HRP-2 row, or None.

    From ``paper_results/flexing_full`` (measured when issue 20 was filed).
    """
    p = root / "paper_results" / "flexing_full" / "results.csv"
    if not p.is_file():
        return None
    df = pd.read_csv(p)
    sel = df[(df["robot"] == "hrp2") & (df["resolution"] == "file")
             & (df["constraint_method"] == method)]
    if sel.empty:
        return None
    r = sel.iloc[0]
    return {"status": r["status"], "iterations": int(r["iterations"]), "cost": r["cost"],
            "wall_s": float(r["solve_time_s"]) + float(r.get("build_time_s", 0.0)),
            "solve_time_s": float(r["solve_time_s"]), "drift_m": r["drift_m"]}


def _baseline_record(case: dict[str, Any], b: dict[str, Any], source: str) -> dict[str, Any]:
    it = b.get("iterations")
    ok = it is not None and not (isinstance(it, float) and math.isnan(it)) and int(it) > 0
    return {"case": case["case"], "implementation": f"baseline {BASELINE_REVISION}",
            "baseline_source": source, "status": b.get("status", b.get("error")),
            "iterations": b.get("iterations"), "cost": b.get("cost"),
            "wall_s": b.get("wall_s"), "solve_s": b.get("solve_time_s"),
            "build_s": b.get("build_time_s"),
            "per_iter_ms": 1e3 * float(b["solve_time_s"]) / int(it)
            if ok and b.get("solve_time_s") is not None else math.nan,
            "function_per_iter_ms": 1e3 * float(b["t_function_s"]) / int(it)
            if ok and b.get("t_function_s") is not None else math.nan,
            "linear_algebra_per_iter_ms": 1e3 * float(b["t_linear_algebra_s"]) / int(it)
            if ok and b.get("t_linear_algebra_s") is not None else math.nan,
            "rows_total": b.get("n_constraints"), "drift_m": b.get("drift_m"),
            "viol_torque_Nm": b.get("viol_torque_Nm"),
            "viol_friction_N": b.get("viol_friction_N")}


def ratios(df: pd.DataFrame) -> pd.DataFrame:
    """Per case: core vs baseline wall time, solve time and iterations, and the aim."""
    out = []
    for case, g in df.groupby("case", sort=False):
        c = g[g["implementation"] == "core"]
        b = g[g["implementation"] != "core"]
        if c.empty:
            continue
        c = c.iloc[0]
        rec = {"case": case, "core_wall_s": c["wall_s"], "core_status": c["status"],
               "core_verdict": c.get("verdict"), "core_iterations": c["iterations"]}
        if not b.empty and pd.notna(b.iloc[0].get("wall_s")):
            bb = b.iloc[0]
            rec.update({"baseline_wall_s": bb["wall_s"], "baseline_status": bb["status"],
                        "baseline_iterations": bb["iterations"],
                        "baseline_source": bb.get("baseline_source"),
                        "speedup_wall": float(bb["wall_s"]) / float(c["wall_s"])})
        hrp2_full = c["scenario"] == "flexing-hrp2" and c["resolution"] == "scenario"
        two_d = str(c["scenario"]).startswith("2d-")
        aim = AIM_HRP2_FULL_S if hrp2_full else AIM_2D_S if two_d else math.nan
        rec["aim_s"] = aim
        built_solved = float(c["build_s"]) + float(c["solve_s"])
        rec["core_build_solve_s"] = built_solved
        rec["aim_met"] = ("n/a" if math.isnan(aim) else
                          "yes" if built_solved <= aim and bool(c["success"]) else "no")
        out.append(rec)
    return pd.DataFrame(out)


def figure(df: pd.DataFrame, path: Path) -> None:
    """Per-iteration split per case and implementation (stacked, log scale).

    Function evaluations (IPOPT's timing statistics) and linear algebra + IPOPT.
    """
    d = df[pd.notna(df["per_iter_ms"])].copy()
    labels = [f"{c}\n{i.split()[0]}" for c, i in zip(d["case"], d["implementation"],
                                                     strict=True)]
    fig, ax = plt.subplots(figsize=(max(6.0, 0.9 * len(d)), 4.0))
    xs = np.arange(len(d))
    f = d["function_per_iter_ms"].fillna(0.0).to_numpy(float)
    la = d["linear_algebra_per_iter_ms"].fillna(0.0).to_numpy(float)
    ax.bar(xs, f, label="function evaluations (IPOPT timing)")
    ax.bar(xs, la, bottom=f, label="linear algebra + IPOPT")
    ax.set_xticks(xs, labels, rotation=60, ha="right", fontsize=7)
    ax.set_ylabel("per iteration [ms]")
    ax.set_yscale("log")
    ax.legend(fontsize=8)
    ax.set_title("bench-motion: time per IPOPT iteration (core vs pre-core baseline)")
    savefig(fig, path)


def run(ctx) -> dict:
    """Run the cases (module docstring); tables ``results``, ``split``, ``ratios``."""
    from repro.results.fingerprint import ROOT

    names = QUICK_CASES if ctx.quick else [c["case"] for c in CASES]
    cases = [c for c in CASES if c["case"] in names]
    ctx.config.update({"cases": cases, "baseline_revision": BASELINE_REVISION,
                       "repeat": REPEAT, "aim_2d_s": AIM_2D_S,
                       "aim_hrp2_full_s": AIM_HRP2_FULL_S})
    rows: list[dict[str, Any]] = []
    split: list[dict[str, Any]] = []
    with tempfile.TemporaryDirectory(prefix="repro_bench_motion_") as tmp:
        tree = Path(tmp) / "baseline"
        tree.mkdir()
        why = extract_baseline(ROOT, tree)
        for case in cases:
            if case["baseline"]:
                if why is None:
                    b = run_baseline(tree, case)
                    rows.append(_baseline_record(case, b, "same run"))
                else:
                    rows.append({"case": case["case"],
                                 "implementation": f"baseline {BASELINE_REVISION}",
                                 "baseline_source": why})
            elif not case["quick"]:
                old = _committed_old_full(ROOT, case["method"] or "taylor")
                if old is not None:
                    rows.append(_baseline_record(
                        case, old, "committed paper_results/flexing_full (not this run)"))
            rec, sp = core_case(case, ctx.results_dir / "motions" /
                                case["case"].replace(" ", "_"))
            rows.append(rec)
            split.extend(sp)
    df = pd.DataFrame(rows)
    write_table(df, ctx.results_dir / "results.csv",
                title="bench-motion: motion solves on the one core vs the pre-core stacks",
                note=("wall = build + solve + verification (core: with certificate; "
                      "baseline: without); per-iteration times are IPOPT iterations summed "
                      "over the outer loops; rows imposed = the last IPOPT run's set."))
    sp = pd.DataFrame(split)
    write_table(sp, ctx.results_dir / "split.csv",
                title="bench-motion: one evaluation at the solution, per component [ms]",
                note=f"median of {REPEAT} calls; all rows (no exchange subset)")
    rt = ratios(df)
    write_table(rt, ctx.results_dir / "ratios.csv",
                title="bench-motion: core vs baseline, and issue 20's aims",
                note=(f"aims: 2D build + solve <= {AIM_2D_S:g} s; HRP-2 at the scenario's "
                      f"resolution <= {AIM_HRP2_FULL_S:g} s, passing"))
    figure(df, ctx.figure("bench_motion.png"))
    return {"cases": {r["case"]: {k: r[k] for k in r if k != "case"}
                      for r in rt.to_dict("records")}}
