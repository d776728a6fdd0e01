"""Issue 19 items 3-4: the committed motions executed in a physics simulator (MuJoCo).

For every committed trajectory file (``paper_results/flexing/*/``,
``paper_results/flexing_full/*/``, ``paper_results/motion_2d/trajectories/*/``; the
files found at run time are listed, with their SHA-256, in the tables and run.json):

1. the simulator model of each robot is checked against Pinocchio (mass matrix,
   gravity and bias forces at 10 seeded random states, relative 1e-9,
   :func:`repro.replay.sim.check_against_pinocchio`) -- a robot that fails is not
   replayed (``check.csv``);
2. each motion is executed by (a) its feed-forward torques, (b) feed-forward + joint
   PD, (c) the whole-body tracking QP (:mod:`repro.replay.executors`,
   :mod:`repro.replay.wbqp`), with the table / wall either always solid or solid
   only during the planned contact phases (``surfaces``: the plans have no
   obstacle rows, and several approach the table from below);
3. the sweeps (``make replay``): the simulated friction coefficient, the robot's mass
   and inertias ±5 % (the controllers keep the nominal model) and a control delay,
   with the PD and QP executors on phase-gated surfaces.

Metrics (:mod:`repro.replay.metrics`): tracking errors, CoM drift, slip and friction
use per contact, simulated normal forces against the plan's closed-form forces and
the exact-cone (SOCP) optimum, torque saturation time, unplanned contacts, falls.
The question of item 4: do the grid-constrained motions, which violate friction and
unilaterality between their samples, slip or fall where the certified motions
(``taylor_model``, ``chebyshev``) do not?  ``results.md`` answers from the numbers.

Two experiments share this code: ``replay`` (``make replay``: everything) and
``replay-nominal`` (in ``make all``: no sweeps), each with its own results directory.
"""

from __future__ import annotations

import glob
from dataclasses import replace
from pathlib import Path

import numpy as np
import pandas as pd

from repro.errors import InputError
from repro.replay import executors as ex
from repro.replay import metrics as mt
from repro.replay import rollout as ro
from repro.replay import scene, sim
from repro.replay.plan import load_plan
from repro.replay.wbqp import WholeBodyQP
from repro.results.plotting import plt, savefig
from repro.results.progress import progress
from repro.results.tables import to_markdown, write_table

NAME = "replay"
DESCRIPTION = ("issue 19: the committed motions in MuJoCo (FF / FF+PD / whole-body QP): "
               "tracking, slip, falls, forces vs plan; sweeps of mu, mass, delay")
DEFAULT_SEED = 19

ROOT = Path(__file__).resolve().parents[2]
SOURCES = {"flexing": "paper_results/flexing/*/trajectory.json",
           "flexing_full": "paper_results/flexing_full/*/trajectory.json",
           "motion_2d": "paper_results/motion_2d/trajectories/*/trajectory.json"}
EXECUTORS = {"ff": ex.FeedForward, "ff_pd": ex.FeedForwardPD, "wbqp": WholeBodyQP}
FULL = {"sources": SOURCES, "executors": ["ff", "ff_pd", "wbqp"],
        "surfaces": ["phase-gated", "solid"],
        "sweeps": {"mu": [0.2, 0.45], "mass_scale": [0.95, 1.05], "delay_ms": [5, 10]},
        "sweep_executors": ["ff_pd", "wbqp"],
        # motions swept (fnmatch on "<source>/<directory>"): the HRP-2 flexing motion of
        # the paper's method and the 2D item-4 pair (grid 13 samples, taylor_model)
        "sweep_motions": ["flexing/hrp2_taylor", "motion_2d/*grid_samples13",
                          "motion_2d/*taylor_model*"],
        "check_states": 10, "max_motions": None}
NOMINAL = {**FULL, "sweeps": {}}
QUICK = {**FULL, "sources": {"motion_2d": SOURCES["motion_2d"]},
         "executors": ["ff_pd", "wbqp"], "surfaces": ["phase-gated"],
         "sweeps": {"delay_ms": [5]}, "sweep_executors": ["wbqp"],
         "sweep_motions": ["*"], "check_states": 3,
         "max_motions": 2, "quick_duration": 0.6}
#: The certified methods and the grid, for the item-4 comparison.
CERTIFIED = ("taylor_model", "chebyshev")


def motion_files(sources: dict[str, str], root: Path = ROOT) -> list[tuple[str, Path]]:
    """(source, trajectory.json) of every committed motion, sorted.

    Raises:
        InputError: no file matches.
    """
    out = []
    for src, pattern in sources.items():
        for f in sorted(glob.glob(str(root / pattern))):
            out.append((src, Path(f)))
    if not out:
        raise InputError(f"sources: no trajectory file matches {list(sources.values())} "
                         f"under {root.name}/")
    return out


def _label(path: Path) -> str:
    return path.parent.name


def _swept(src: str, path: Path, patterns: list[str]) -> bool:
    from fnmatch import fnmatch

    return any(fnmatch(f"{src}/{_label(path)}", p) for p in patterns)


def _plan_row(src: str, path: Path, plan) -> dict:
    rel = path.relative_to(ROOT) if path.is_relative_to(ROOT) else path
    row = {"source": src, "motion": _label(path), "robot": plan.robot.name,
           "scenario": plan.scenario, "method": plan.method,
           "solve_status": plan.solve.get("status", ""), "file": str(rel),
           "sha256": plan.sha256[:16], "duration_s": plan.duration}
    row.update(mt.plan_metrics(plan))
    return row


def _executor(name: str, plan):
    if name not in EXECUTORS:
        raise InputError(f"executor: unknown {name!r}; available: {', '.join(EXECUTORS)}")
    return EXECUTORS[name](plan)


def _conditions(sweeps: dict) -> list[dict]:
    """The nominal condition and one condition per swept value (one factor at a time)."""
    out = [{"condition": "nominal", "mu_sim": None, "mass_scale": 1.0, "delay_ms": 0}]
    for key, values in sweeps.items():
        for v in values:
            c = {"condition": f"{key}={v}", "mu_sim": None, "mass_scale": 1.0, "delay_ms": 0}
            c["mu_sim" if key == "mu" else key] = v
            out.append(c)
    return out


def replay_one(plan, sm_cache: dict, executor: str, surfaces: str, cond: dict
               ) -> tuple[dict, list[dict], ro.Rollout]:
    """One run: (metrics row, contact rows, rollout)."""
    mu = plan.mu if cond["mu_sim"] is None else float(cond["mu_sim"])
    key = (id(plan), mu, cond["mass_scale"])
    if key not in sm_cache:
        sm_cache.clear()
        sm_cache[key] = scene.build(plan, sim.SimSettings(mass_scale=cond["mass_scale"]), mu)
    sm = sm_cache[key]
    delay = int(round(cond["delay_ms"] * 1e-3 / plan.dt))
    e = _executor(executor, plan)
    r = ro.rollout(plan, sm, e, ro.RolloutSettings(delay_steps=delay, surfaces=surfaces))
    row = {"executor": executor, "surfaces": surfaces, "condition": cond["condition"],
           "mu_sim": mu, "mass_scale": cond["mass_scale"], "delay_ms": cond["delay_ms"]}
    row.update(mt.run_metrics(plan, r))
    crow = mt.contact_metrics(plan, r, mu)
    return row, crow, r


def _group(plan) -> dict[str, str]:
    """Contact key -> ``feet`` (active in every phase) or ``hands``."""
    perm = set(ex.permanent_contacts(plan))
    return {k: ("feet" if k in perm else "hands") for k in plan.keys}


def _summarise_contacts(row: dict, crows: list[dict], groups: dict[str, str]) -> None:
    for g in ("feet", "hands"):
        sel = [c for c in crows if groups[c["contact"]] == g and "slip_m" in c]
        if not sel:
            continue
        for col, agg in (("slip_m", max), ("displacement_m", max), ("ratio_max", max),
                         ("cone_time_s", max), ("fn_err_cf_rms_N", max),
                         ("fn_err_socp_rms_N", max), ("lost_time_s", max)):
            vals = [c[col] for c in sel if np.isfinite(c.get(col, np.nan))]
            row[f"{g}_{col}"] = agg(vals) if vals else float("nan")


def run_config(ctx, config: dict) -> dict:
    """Run a configuration (FULL, NOMINAL or QUICK) into ``ctx``."""
    files = motion_files(config["sources"])
    if config.get("max_motions"):
        # quick: the first grid and the first certified 2D motion
        pick = [f for f in files if "grid_grid_samples13" in str(f[1])][:1] + \
               [f for f in files if "taylor_model" in str(f[1])][:1]
        files = pick[: config["max_motions"]] or files[: config["max_motions"]]
    ctx.config.update({"configuration": {k: v for k, v in config.items()},
                       "motions": [str(p.relative_to(ROOT)) for _, p in files],
                       "sim_settings": sim.SimSettings().to_dict(),
                       "rollout_settings": {k: getattr(ro.RolloutSettings(), k) for k in
                                            ("fall_drop", "fall_tilt")},
                       "pd": {"saturation_error_rad": ex.PD_SATURATION_ERROR,
                              "damping_ratio": ex.PD_DAMPING},
                       "qp": {"frequency_hz": WholeBodyQP.frequency,
                              "force_weight": WholeBodyQP.force_weight}})
    plans = []
    for src, path in progress(files, desc="load plans", enabled=ctx.show_progress):
        p = load_plan(path)
        if config.get("quick_duration"):
            p = _truncate(p, config["quick_duration"])
        plans.append((src, path, p))
    # 1. the simulator against Pinocchio, per robot, before any replay
    checks, trusted = [], {}
    for _, _, p in plans:
        if p.robot.name in trusted:
            continue
        sm = scene.build(p)
        err = sim.check_against_pinocchio(sm, config["check_states"], ctx.seed)
        ok = all(v <= 1e-9 for v in err.values())
        trusted[p.robot.name] = ok
        checks.append({"robot": p.robot.name, "urdf": sm.urdf_origin,
                       "states": config["check_states"], "seed": ctx.seed,
                       "mass_matrix_rel_err": err["mass_matrix"],
                       "gravity_rel_err": err["gravity"], "bias_rel_err": err["bias"],
                       "tolerance": 1e-9, "passed": ok})
    cdf = pd.DataFrame(checks)
    write_table(cdf, ctx.results_dir / "check.csv", "replay: MuJoCo against Pinocchio",
                "Largest relative errors (max |Δ| / max |Pinocchio|) of MuJoCo's mass matrix, "
                "gravity torques and bias forces mapped to the suite's coordinates, over "
                "seeded random states (joints uniform in their limits, base within ±1 m, "
                "yaw ±π, roll/pitch ±0.8 rad, v ~ N(0, 1)).  A robot is replayed only if "
                "all three are <= 1e-9.")
    # 2. runs
    rows, crows = [], []
    jobs = []
    for src, path, p in plans:
        swept = _swept(src, path, config.get("sweep_motions", ["*"]))
        for cond in _conditions(config["sweeps"] if swept else {}):
            execs = config["executors"] if cond["condition"] == "nominal" else \
                config["sweep_executors"]
            surfs = config["surfaces"] if cond["condition"] == "nominal" else ["phase-gated"]
            for e in execs:
                for s in surfs:
                    jobs.append((src, path, p, e, s, cond))
    cache: dict = {}
    traces = {}
    for src, path, p, e, s, cond in progress(jobs, desc="replay", enabled=ctx.show_progress):
        base = _plan_row(src, path, p)
        if not trusted[p.robot.name]:
            rows.append({**base, "executor": e, "surfaces": s, "condition": cond["condition"],
                         "completed": False, "fell": False,
                         "note": "not replayed: simulator check failed"})
            continue
        row, cr, r = replay_one(p, cache, e, s, cond)
        groups = _group(p)
        full = {**base, **row}
        _summarise_contacts(full, cr, groups)
        rows.append(full)
        run_id = len(rows) - 1
        for c in cr:
            crows.append({"run": run_id, "motion": base["motion"], "executor": e,
                          "surfaces": s, "condition": cond["condition"],
                          "group": groups[c["contact"]], **c})
        if cond["condition"] == "nominal" and s == "phase-gated":
            traces[(f"{src}/{base['motion']}", e)] = (p, r)
    df = pd.DataFrame(rows)
    write_table(df, ctx.results_dir / "results.csv", "replay: every run (tidy)",
                _NOTE)
    write_table(pd.DataFrame(crows), ctx.results_dir / "contacts.csv",
                "replay: per planned contact of every run", _CONTACT_NOTE)
    summary = _summary(df, cdf)
    (ctx.results_dir / "results.md").write_text(_results_md(df, cdf, summary, files))
    (ctx.results_dir / "paper_claims.md").write_text(PAPER_CLAIMS)
    _figures(ctx, df, traces)
    return summary


def _truncate(plan, duration: float):
    """The first ``duration`` seconds of a plan (quick runs)."""
    n = int(round(duration / plan.dt)) + 1
    if n >= plan.n:
        return plan
    sl = slice(0, n)
    return replace(plan, duration=(n - 1) * plan.dt, t=plan.t[sl], q=plan.q[sl],
                   v=plan.v[sl], a=plan.a[sl], tau=plan.tau[sl], com=plan.com[sl],
                   active=plan.active[sl], force_cf=plan.force_cf[sl],
                   fn_socp=plan.fn_socp[sl],
                   force_points={k: f[sl] for k, f in plan.force_points.items()})


PAPER_CLAIMS = """# replay: what the paper states

Lengagne, Mathieu, Kheddar, Yoshida (RSJ 2010).  The paper plans motions; it
executes none (no simulation, no experiment on the robot is reported).  What the
replay tests physically is the reason the paper gives for continuous constraints:

- §1, Eq. 1: the motion must satisfy "∀i, ∀t ∈ [Δi] g_i(P, t) ≤ 0", "the set of
  continuous inequality constraint[s that] ensure the physical limits of the robot
  such as joint position velocity and torque limits".
- §2, Eq. 8: "To keep the balance of the robot the second line of Eq. 7 must be
  satisfied and each linear contact forces must ensure the unilaterality and
  no-sliding constraints: ∀i, ∀t ∈ [Δt] F_i^n(t) > 0, |F_i^t(t)|² ≤ μ_i F_i^n(t)²"
  (μ squared in our errata: `paper_results/contact_forces/errata.md`).
- Conclusion: "We can generate dynamic multi-contact motion, since we can deal with
  continuous equality and inequality constraints and compute the contact forces,
  based on a dynamic full-body model of the robot.  The next steps will be to
  implement for the collision avoidance in the optimization and to take into account
  the flexibilities of the actual robot."

Beyond the paper (issue 19 item 4): a motion whose friction and unilaterality hold
only at sample times (the grid method) may violate them between samples; the
replay asks whether that makes a simulated robot slip or fall where a motion whose
limits are certified for every t (taylor_model, chebyshev) does not.  The answer in
`results.md` is generated from the runs.  Not tested: the paper's own HRP-2 (its
model is not public; the suite's reconstruction is), joint flexibilities (the
conclusion's next step), sensing noise.
"""

_NOTE = """One row per run: a committed motion (its file and SHA-256 prefix, the plan's own
between-sample friction / unilaterality violations [N] and contact drift [m] from the
same 1 kHz samples the verification uses) executed in MuJoCo (1 ms step, elliptic
Coulomb cones, torque limits as actuator limits) by an executor (ff: feed-forward
torques; ff_pd: + joint PD; wbqp: whole-body tracking QP), with the table/wall solid
always or only during its planned contacts (surfaces), under a condition (nominal, or
one swept factor: mu_sim, mass_scale of the simulated robot, delay_ms of the control
loop).  fell: root body > 0.2 m below plan or > 45° from its planned orientation (the
run stops).  Errors against the plan; feet_*/hands_*: worst contact of the group
(slip: sliding path length [m]; ratio_max: largest |F_t|/F_n; cone_time_s: time at
the cone; fn_err_cf/socp_rms_N: RMS of the simulated normal force minus the plan's
closed-form / SOCP one; lost_time_s: planned but unloaded)."""

_CONTACT_NOTE = """One row per (run, planned contact), over its planned active steps:
slip_m (integral of the largest sliding speed of its loaded MuJoCo contacts),
displacement_m (largest in-plane distance of its points from their targets),
ratio_max and cone_time_s (friction use after the first 20 ms), normal-force
differences to the closed form and to the SOCP (RMS, max) [N], lost_time_s, and the
mean simulated and planned normal forces [N]."""


# --------------------------------------------------------------------------- summary
def _two_d(df: pd.DataFrame, executor: str, surfaces: str = "phase-gated") -> pd.DataFrame:
    d = df[(df.source == "motion_2d") & (df.executor == executor) &
           (df.surfaces == surfaces) & (df.condition == "nominal")]
    return d


def _verdict(df: pd.DataFrame) -> dict:
    """Item 4 from the numbers: the grid motions against the certified ones.

    Per 2D scenario and executor (nominal, phase-gated surfaces).
    """
    out = {}
    for e in ("wbqp", "ff_pd"):
        d = _two_d(df, e)
        for sc, g in d.groupby("scenario"):
            grid = g[g.method == "grid"]
            cert = g[g.method.isin(CERTIFIED)]
            if grid.empty or cert.empty:
                continue
            out[f"{sc}/{e}"] = {
                "grid_motions": grid.motion.tolist(),
                "grid_fell": grid.fell.astype(bool).tolist(),
                "grid_fall_time_s": [float(x) for x in grid.fall_time_s],
                "grid_base_pos_max_m": [float(x) for x in grid.base_pos_max_m],
                "grid_plan_friction_violation_N": [
                    float(x) for x in grid.plan_friction_violation_N],
                "grid_plan_unilaterality_violation_N": [
                    float(x) for x in grid.plan_unilaterality_violation_N],
                "grid_plan_drift_m": [float(x) for x in grid.plan_drift_m],
                "grid_feet_slip_m": [float(x) for x in grid.get(
                    "feet_slip_m", pd.Series(np.nan, index=grid.index))],
                "grid_hands_slip_m": [float(x) for x in grid.get(
                    "hands_slip_m", pd.Series(np.nan, index=grid.index))],
                "certified_motions": cert.motion.tolist(),
                "certified_fell": cert.fell.astype(bool).tolist(),
                "certified_base_pos_max_m": [float(x) for x in cert.base_pos_max_m],
                "certified_feet_slip_m": [float(x) for x in cert.get(
                    "feet_slip_m", pd.Series(np.nan, index=cert.index))],
                "certified_hands_slip_m": [float(x) for x in cert.get(
                    "hands_slip_m", pd.Series(np.nan, index=cert.index))],
            }
    return out


def _summary(df: pd.DataFrame, cdf: pd.DataFrame) -> dict:
    s = {"runs": int(len(df)), "motions": int(df.motion.nunique()),
         "check_passed": bool(cdf.passed.all()) if len(cdf) else False,
         "check_max_rel_err": float(cdf[["mass_matrix_rel_err", "gravity_rel_err",
                                         "bias_rel_err"]].to_numpy().max()) if len(cdf)
         else float("nan"),
         "item4": _verdict(df)}
    nom = df[(df.condition == "nominal")]
    for e in nom.executor.unique():
        for surf in nom.surfaces.unique():
            d = nom[(nom.executor == e) & (nom.surfaces == surf)]
            s[f"completed_{e}_{surf}"] = int(d.completed.astype(bool).sum())
            s[f"fell_{e}_{surf}"] = int(d.fell.astype(bool).sum())
    s["runs_fell"] = int(df.fell.astype(bool).sum())
    s["wall_time_runs_s"] = float(df.get("wall_time_s", pd.Series(dtype=float)).sum())
    return s


def item4_sentence(v: dict) -> str:
    """The item-4 answer of one (scenario, executor) entry of the summary, in words."""
    g_fell = [m for m, f in zip(v["grid_motions"], v["grid_fell"], strict=True) if f]
    c_fell = [m for m, f in zip(v["certified_motions"], v["certified_fell"], strict=True) if f]
    def slip(feet, hands) -> str:
        vals = [f"{w} {x * 1e3:.1f} mm" for w, x in (("feet", feet), ("hands", hands))
                if np.isfinite(x)]
        return f", sliding {', '.join(vals)}" if vals else ""

    ng = len(v["grid_motions"])
    nc = len(v["certified_motions"])
    parts = []
    for i, m in enumerate(v["grid_motions"]):
        f, t, e = v["grid_fell"][i], v["grid_fall_time_s"][i], v["grid_base_pos_max_m"][i]
        fr = v["grid_plan_friction_violation_N"][i]
        un = v["grid_plan_unilaterality_violation_N"][i]
        sl = slip(v.get("grid_feet_slip_m", [np.nan] * ng)[i],
                  v.get("grid_hands_slip_m", [np.nan] * ng)[i])
        what = f"falls at {t:.2f} s" if f else f"completes (max base error {e * 1e3:.0f} mm"
        what += sl + ("" if f else ")")
        parts.append(f"{m.split('_', 1)[1]} (plan: friction {fr:.3g} N, unilaterality "
                     f"{un:.3g} N over the limits between samples) {what}")
    cert = ", ".join(
        f"{m.split('_', 1)[1]} {'falls' if v['certified_fell'][i] else 'completes'} (max "
        f"base error {v['certified_base_pos_max_m'][i] * 1e3:.1f} mm"
        + slip(v.get("certified_feet_slip_m", [np.nan] * nc)[i],
               v.get("certified_hands_slip_m", [np.nan] * nc)[i]) + ")"
        for i, m in enumerate(v["certified_motions"]))
    if g_fell and not c_fell:
        head = "yes: a grid motion falls where every certified motion completes"
    elif not g_fell and not c_fell:
        head = "no fall on either side"
    elif c_fell and not g_fell:
        head = "no: certified motions fall, the grid ones do not"
    else:
        head = "both fall"
    return f"{head}. " + "; ".join(parts) + f"; certified: {cert}."


def _results_md(df: pd.DataFrame, cdf: pd.DataFrame, summary: dict, files) -> str:
    lines = ["# replay: the committed motions executed in MuJoCo", "",
             "Generated by the experiment (`repro/studies/replay.py`); do not edit by hand.",
             "", "## Simulator check (before any replay)", "",
             to_markdown(cdf[["robot", "mass_matrix_rel_err", "gravity_rel_err",
                              "bias_rel_err", "passed"]]) if len(cdf) else "(none)", "",
             "## Item 4: do the between-sample violations make the robot slip or fall?", "",
             "Nominal conditions, table/wall solid during the planned contact phases only "
             "(the question concerns the contact phases; see the solid rows for the "
             "approach).", ""]
    for k, v in summary["item4"].items():
        lines.append(f"- **{k}**: {item4_sentence(v)}")
    lines += ["", "## Nominal runs (short table; every column in `results.csv`)", ""]
    cols = ["source", "motion", "executor", "surfaces", "completed", "fall_time_s",
            "base_pos_max_m", "joint_max_rad", "com_drift_max_m", "feet_slip_m", "hands_slip_m",
            "hands_ratio_max", "feet_fn_err_cf_rms_N", "hands_fn_err_cf_rms_N",
            "saturation_time_s", "unplanned_contact_time_s"]
    nom = df[df.condition == "nominal"]
    lines += [to_markdown(nom[[c for c in cols if c in nom.columns]]), ""]
    sw = df[df.condition != "nominal"]
    if len(sw):
        lines += ["## Sweeps (phase-gated surfaces)", "",
                  to_markdown(sw[[c for c in ["source", "motion", "executor", "condition",
                                             "completed", "fall_time_s", "base_pos_max_m",
                                             "feet_slip_m", "hands_slip_m"]
                                 if c in sw.columns]]), ""]
    lines += ["## Motions replayed", ""]
    for src, p in files:
        lines.append(f"- `{p.relative_to(ROOT)}` ({src})")
    return "\n".join(lines) + "\n"


# --------------------------------------------------------------------------- figures
def _save(fig, ctx, what: str) -> None:
    """``figures/<experiment>_<what>.png`` (savefig) and the same as PDF (vector)."""
    path = ctx.figure(f"{ctx.name.replace('-', '_')}_{what}.png")
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path.with_suffix(".pdf"), bbox_inches="tight", metadata={"Creator": None})
    savefig(fig, path)


def _figures(ctx, df: pd.DataFrame, traces: dict) -> None:
    # (1) tracking of the flexing motions (and any other traced motion with hands)
    sel = [k for k in traces if not k[0].startswith("motion_2d/")] or list(traces)[:2]
    if sel:
        motions = sorted({m for m, _ in sel})
        fig, axes = plt.subplots(len(motions), 2, figsize=(10, 2.6 * len(motions)),
                                 squeeze=False)
        for i, m in enumerate(motions):
            for e, ls in (("wbqp", "-"), ("ff_pd", "--")):
                if (m, e) not in traces:
                    continue
                p, r = traces[(m, e)]
                err = [np.linalg.norm(r.base_pos[k] - ro.planned_base(p, k + 1)[0])
                       for k in range(r.steps)]
                axes[i, 0].plot(r.t, np.asarray(err) * 1e3, ls, label=e)
                if e == "wbqp":
                    fn = p.normal_cf()
                    for j, (key, c) in enumerate(p.contacts.items()):
                        sim_fn = r.force[c.frame] @ c.normal
                        axes[i, 1].plot(r.t, sim_fn, lw=0.8, label=f"{key} sim")
                        axes[i, 1].plot(p.t, fn[:, j], "k:", lw=0.8)
                        ok = np.isfinite(p.fn_socp[:, j])
                        axes[i, 1].plot(p.t[ok], p.fn_socp[ok, j], ".", ms=1.5, color="gray")
            axes[i, 0].set_title(f"{m}: base position error")
            axes[i, 0].set_ylabel("[mm]")
            axes[i, 0].legend(loc="upper left")
            axes[i, 1].set_title(f"{m}: normal forces, QP run (dotted: closed form, "
                                 "dots: SOCP)")
            axes[i, 1].set_ylabel("[N]")
            axes[i, 1].legend(loc="upper right", ncol=2, fontsize=6)
        for ax in axes[-1]:
            ax.set_xlabel("t [s]")
        fig.tight_layout()
        _save(fig, ctx, "tracking")
    # (2) item 4: 2D methods, base error / fall per executor
    d = df[(df.source == "motion_2d") & (df.condition == "nominal")]
    if len(d):
        scen = sorted(d.scenario.unique())
        fig, axes = plt.subplots(1, len(scen), figsize=(6 * len(scen), 3.6), squeeze=False)
        for ax, sc in zip(axes[0], scen, strict=True):
            g = d[d.scenario == sc]
            labels = sorted(g.motion.unique())
            x = np.arange(len(labels))
            combos = [(e, s) for e in ("ff_pd", "wbqp") for s in ("phase-gated", "solid")]
            w = 0.8 / len(combos)
            for i, (e, s) in enumerate(combos):
                vals, fell = [], []
                for m in labels:
                    row = g[(g.motion == m) & (g.executor == e) & (g.surfaces == s)]
                    vals.append(float(row.base_pos_max_m.iloc[0]) if len(row) else np.nan)
                    fell.append(bool(row.fell.iloc[0]) if len(row) else False)
                bars = ax.bar(x + (i - len(combos) / 2 + 0.5) * w, np.asarray(vals) * 1e3, w,
                              label=f"{e}, {s}")
                for b, f in zip(bars, fell, strict=True):
                    if f:
                        b.set_hatch("//")
            ax.set_xticks(x, [m.split("_", 1)[1] for m in labels], rotation=60, ha="right",
                          fontsize=6)
            ax.set_yscale("log")
            ax.set_ylabel("max base position error [mm] (hatched: fell)")
            ax.set_title(sc)
            ax.legend(fontsize=6, loc="upper left")
        fig.tight_layout()
        _save(fig, ctx, "2d_methods")
    _sweeps_figure(ctx, df)


def _sweeps_figure(ctx, df: pd.DataFrame) -> None:
    """Fraction of falls per condition, over the swept motions only (nominal included)."""
    sw = df[df.condition != "nominal"]
    if not len(sw):
        return
    swept = set(zip(sw.source, sw.motion, strict=True))
    conds = ["nominal", *sorted(sw.condition.unique())]
    allr = df[(df.surfaces == "phase-gated") & df.executor.isin(sw.executor.unique())]
    allr = allr[[(a, b) in swept for a, b in zip(allr.source, allr.motion, strict=True)]]
    fig, ax = plt.subplots(figsize=(9, 3.6))
    for e, mk in (("wbqp", "o"), ("ff_pd", "s")):
        for cert, col in ((True, "tab:green"), (False, "tab:red")):
            g = allr[(allr.executor == e) & (allr.method.isin(CERTIFIED) == cert)]
            names = ", ".join(sorted({m.split("_", 1)[-1][:12] for m in g.motion}))
            frac = [float(g[g.condition == c].fell.astype(bool).mean())
                    if len(g[g.condition == c]) else np.nan for c in conds]
            ax.plot(conds, frac, mk + "-", color=col,
                    label=f"{e}, {'certified' if cert else 'other'} ({names})")
    ax.set_ylabel("fraction of the swept runs that fell")
    ax.set_ylim(-0.05, 1.05)
    ax.legend(fontsize=6)
    ax.set_title("replay sweeps, one factor at a time (phase-gated surfaces)")
    fig.tight_layout()
    _save(fig, ctx, "sweeps")


def run(ctx) -> dict:
    """Replay every motion with every executor and sweep; write the tables and figures."""
    return run_config(ctx, QUICK if ctx.quick else FULL)


__all__ = ["CERTIFIED", "FULL", "NOMINAL", "QUICK", "SOURCES", "item4_sentence",
           "motion_files", "replay_one", "run", "run_config"]
