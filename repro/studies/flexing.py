"""§3 and Fig. 1 of the paper: the humanoid leans both hands on a table and comes back.

Scenarios ``experiments/scenarios/flexing-{hrp2,talos}.toml`` (both feet flat for
the whole motion; feet -> feet + both hands -> feet; half-sitting at both ends;
every physical parameter fixed in the file).  Each configuration is solved by
the motion transcription (:mod:`repro.motion.transcription`), its trajectory saved
(``<robot>_<method>/trajectory.json``, re-verifiable with ``repro verify``) and
verified independently (1 kHz Pinocchio sampling with the closed-form forces,
the rigorous certificate of the torque limits, the SOCP balance check, sole CoP
margins, sphere-pair self-collision).

Configurations: on ``hrp2`` the paper's ``taylor`` (order 4), the ``grid``
baseline (Pinocchio values at the n + 1 nodes of each interval), ``chebyshev``
and ``taylor_model`` (rigorous margins, outer loop); on ``talos`` ``taylor``.
Quick runs (CI): the coarse ``[quick]`` scenario variant, hrp2 ``taylor`` only.

Figures (for the first successful configuration in the order above, its label
says which): Fig. 1 snapshots (perspective and side views with the table), the
main joints with limits, torques with limits and per-interval Bernstein bounds,
contact forces per contact (closed form, QP and SOCP recomputed on the final
motion) against μF_n; and the comparison of the configurations.
"""

from __future__ import annotations

import resource
from typing import Any

import numpy as np
import pandas as pd

from repro.motion import pipeline, scenario
from repro.results.plotting import (
    FAILED_COLOR,
    LIMIT_COLOR,
    WIDTH,
    figsize,
    method_color,
    plt,
    savefig,
    value_barh,
)
from repro.results.progress import progress
from repro.results.tables import write_table
from repro.units import GRAVITY

NAME = "flexing"
DESCRIPTION = ("§3 / Fig. 1: HRP-2 and Talos lean both hands on a table and come back "
               "(3D, taylor / grid / chebyshev / taylor_model), verified")
DEFAULT_SEED = 0

#: (robot, constraint overrides) per tier, in figure priority order.  Every tier uses
#: the coarse scenario variant (``[quick]``: 9 knot spans of 1/3 s): at the files' own
#: resolution (15 spans) one hrp2 solve takes about 15 min here; ``flexing-full`` runs
#: it once (``"resolution": "file"``) with the paper's method.
#: ``make all`` (default): the paper's method on hrp2 (Fig. 1) and the rigorous
#: ``taylor_model`` on the same problem (the motion whose every family the margin loop
#: certifies: the one a user should take; issue 16); ``make paper`` (experiment
#: ``flexing-full``): every method on hrp2, the paper's on talos, and the tractability
#: table; quick (CI): the paper's method only.
CONFIGURATIONS: tuple[tuple[str, dict[str, Any]], ...] = (
    ("hrp2", {"method": "taylor"}),
    ("hrp2", {"method": "taylor_model"}),
)
FULL_CONFIGURATIONS: tuple[tuple[str, dict[str, Any]], ...] = (
    ("hrp2", {"method": "taylor", "resolution": "file"}),
    ("hrp2", {"method": "taylor"}),
    ("hrp2", {"method": "grid"}),
    ("talos", {"method": "taylor"}),
    ("hrp2", {"method": "chebyshev"}),
    ("hrp2", {"method": "taylor_model", "margin_rounds": 3}),
)
QUICK_CONFIGURATIONS = (("hrp2", {"method": "taylor"}),)

#: Joints drawn in the joint figure: right hip pitch, knee, ankle pitch, chest pitch,
#: right shoulder pitch, elbow.
MAIN_JOINTS = {
    "hrp2": ("rhp", "rk", "rap", "tp", "rsp", "re"),
    "talos": ("leg_right_3_joint", "leg_right_4_joint", "leg_right_5_joint", "torso_2_joint",
              "arm_right_2_joint", "arm_right_4_joint"),
}


def _peak_rss_mb() -> float:
    """Peak resident memory of this process so far [MB] (Linux ru_maxrss is in kB)."""
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def run(ctx) -> dict:
    """Solve, verify and draw the configurations of the experiment (quick: fewer)."""
    confs = QUICK_CONFIGURATIONS if ctx.quick else CONFIGURATIONS
    return run_tier(ctx, confs, coarse=True, prefix="flexing", tractable=False)


def run_tier(ctx, confs, coarse: bool, prefix: str, tractable: bool) -> dict:
    """Solve, verify and plot configurations ``confs``; figures ``<prefix>_*.png``.

    On the coarse (``[quick]``) or the files' own scenario resolution.
    """
    ctx.config.update({"configurations": [{"robot": r, **c} for r, c in confs],
                       "resolution": "coarse ([quick] variant)" if coarse else "scenario file"})
    rows, results = [], {}
    previous = _previous_rows(ctx.results_dir)
    for robot, conf in progress(confs, desc="flexing", enabled=ctx.show_progress):
        conf = dict(conf)
        file_res = conf.pop("resolution", "coarse") == "file"
        sc = scenario.shipped(f"flexing-{robot}", quick=coarse and not file_res
                              ).with_overrides(constraints=conf)
        tag = f"{robot}_{conf['method']}" + ("_file_resolution" if file_res else "")
        ctx.config.setdefault("scenarios", {})[tag] = sc.to_dict()
        if tag in previous and (ctx.results_dir / tag / "trajectory.json").exists():
            # resume: the solve is not repeated; its recorded row is kept and the saved
            # trajectory is verified again (independently of the solver, as always)
            row, r = _resume(sc, ctx.results_dir / tag, previous[tag])
            rows.append(row)
            results[tag] = r
            ctx.config.setdefault("resumed", []).append(tag)
            continue
        r = pipeline.run_scenario(sc, out_dir=ctx.results_dir / tag,
                                  show_progress=ctx.show_progress, seed=ctx.seed)
        row = {"robot": robot, "resolution": "file" if file_res or not coarse else "coarse",
               **r.row()}
        s = r.solution
        row.update({**r.solve_details(), "peak_rss_mb": _peak_rss_mb()})
        rows.append(row)
        results[tag] = r
        write_table(pd.DataFrame(rows), ctx.results_dir / "results_partial.csv",
                    "flexing: rows so far (the run is not finished)", "partial")
        if s.rounds is not None and len(s.rounds):
            s.rounds.assign(robot=robot, constraint_method=conf["method"]).to_csv(
                ctx.results_dir / tag / "solves.csv", index=False)
        mr = s.extras.get("margin_rounds")
        if mr is not None and len(mr):
            # taylor_model: per round, each family's certificate and margin, and the
            # families whose margins closed the band when the loop stopped
            mr.to_csv(ctx.results_dir / tag / "margin_rounds.csv", index=False)
    df = pd.DataFrame(rows)
    for f in ("results_partial.csv", "results_partial.md"):
        (ctx.results_dir / f).unlink(missing_ok=True)
    note = (
        "One row per (robot, constraint method). FAILED solves (success = False) are "
        "reported with their IPOPT status; their verified numbers describe the last "
        "iterate and are not results. Violations: maxima over 1 kHz Pinocchio sampling "
        "with the closed-form forces (0 = satisfied; friction on the exact cone); drift "
        "[m]: largest distance of an active contact point from its target; certificate: "
        "repro.bounds.certify of the torque limits; socp_infeasible_samples: samples "
        "where NO force in the exact cones balances the motion; min_distance_m: closest "
        "sphere pair (negative = penetration). Times on this 2-core machine (shared), "
        "IPOPT + MUMPS, summed over every IPOPT solve of the row (drift continuation "
        "stages, exchange-method rounds, margin-loop rounds: `solves`); per-iteration "
        "split from IPOPT's timing statistics. peak_rss_mb: peak resident memory of the "
        "whole experiment process up to that row (monotone).")
    write_table(df, ctx.results_dir / "results.csv",
                "flexing: the paper's Fig. 1 motion on hrp2 (and talos), verified", note)
    if tractable:
        tract = tractability(ctx)
        write_table(tract, ctx.results_dir / "tractability.csv",
                    "flexing: what makes the 3D NLP tractable (issue 9 §2)",
                    "hrp2 quick-resolution problem (9 spans), chebyshev rows, from the same "
                    "initial guess, IPOPT limited to the same number of iterations: rows, "
                    "Jacobian non-zeros and the median time per iteration [s] of each "
                    "variant. 'two-sided' counts the rows a one-sided transcription would "
                    "need (ranged rows halve the torque/velocity/drift rows); it is counted, "
                    "not solved.")
    main = next((results[k] for k in results if results[k].success), None)
    main_tag = next((k for k in results if results[k].success), next(iter(results)))
    if main is None:
        main = results[main_tag]
    _figures(ctx, main, main_tag, prefix)
    _comparison_figure(ctx, df, prefix)
    return {
        "rows": int(len(df)), "succeeded": int(df["success"].sum()),
        "figure_motion": main_tag, "figure_motion_success": bool(main.success),
        "results": {f"{r.robot}_{r.constraint_method}_{r.resolution}": {
            "status": r.status, "success": bool(r.success), "iterations": int(r.iterations),
            "solve_time_s": float(r.solve_time_s), "cost": float(r.cost),
            "viol_torque_Nm": float(r.viol_torque_Nm), "drift_m": float(r.drift_m),
            "certificate": r.certificate, "dynamic_ratio": float(r.dynamic_ratio),
            "active_torque_limits": r.active_torque_limits} for r in df.itertuples()},
    }


def _tag(row: dict, coarse: bool) -> str:
    return f"{row['robot']}_{row['constraint_method']}" + (
        "_file_resolution" if coarse and row.get("resolution") == "file" else "")


def _previous_rows(d) -> dict[str, dict]:
    """Rows of an interrupted run in ``d``: tag -> row.

    They are in ``results_partial.csv``, removed when a run completes.  A
    completed run is never resumed: ``make`` re-solves.
    """
    p = d / "results_partial.csv"
    if not p.exists():
        return {}
    return {_tag(row, True): row for row in pd.read_csv(p).to_dict("records")}


def _resume(sc, d, row: dict):
    """The (row, MotionResult) of a configuration solved earlier.

    The problem rebuilt, the saved trajectory re-verified, the solve columns
    taken from the recorded row.
    """
    import time

    from repro import trajectory
    from repro.motion import ipopt, problem
    from repro.verification import dynamic as report
    from repro.verification import verify

    pb = problem.build(sc)
    tr = trajectory.load(d / "trajectory.json")
    t0 = time.perf_counter()
    vs = sc.verify
    v = verify.verify(tr, rate=vs["rate"], certify_order=vs["certify_order"],
                      certify_max_depth=vs["certify_max_depth"], socp_every=vs["socp_every"])
    vt = time.perf_counter() - t0
    dyn = report.dynamic_report(v.samples, pb.robot.name)
    sol = ipopt.Solution(str(row["status"]), ipopt.status_class(str(row["status"])),
                         bool(row["success"]), tr.control_points,
                         float(row["cost"]), int(row["iterations"]), float(row["solve_time_s"]),
                         float(row["t_function_s"]), float(row["t_linear_algebra_s"]), {}, "",
                         extras={"n_rows": int(row["n_constraints"]),
                               "t_setup": float(row["t_setup_s"]),
                               "t_construct": float(row["t_construct_s"]),
                               "solves": int(row["solves"])})
    r = pipeline.MotionResult(sc, pb, sol, tr, v, dyn, d / "trajectory.json", 0.0, vt)
    new = {**row, **{k: val for k, val in r.row().items()
                     if k.startswith(("viol_", "drift", "certificate", "cert_", "socp_", "cop_"))
                     or k == "parameters"}}
    new["verify_time_s"] = vt
    return new, r


# --------------------------------------------------------------------------- figures
def _label(r: pipeline.MotionResult, tag: str) -> str:
    v = r.verification.to_dict()
    state = "optimised" if r.success else f"FAILED solve ({r.solution.status}), last iterate"
    return (f"{state}: {tag.replace('_', ', ')}; verified torque violation "
            f"{v['max_violation_torque']:.3g} N·m, drift {v['max_drift_m']:.2g} m, "
            f"certificate {v['certificate']}")


def _figures(ctx, r: pipeline.MotionResult, tag: str, prefix: str) -> None:
    from repro.studies._flexing_figure import fig1

    robot = r.problem.robot
    tr = r.trajectory
    fig1(tr, ctx.figure(f"{prefix}_snapshots.png"), label=_label(r, tag))
    s = r.verification.samples
    names = list(robot.joint_names)
    joints = [j for j in MAIN_JOINTS.get(robot.name, ()) if j in names] or names[:6]
    idx = [names.index(j) for j in joints]
    nb = robot.n_base
    switches = [ph.start for ph in r.problem.phases[1:]]
    # joints
    fig, axes = plt.subplots(2, 3, figsize=(10, 5), sharex=True)
    for ax, j, name in zip(axes.ravel(), idx, joints, strict=False):
        ax.plot(s.t, s.q[:, nb + j], lw=1.4)
        for lim in (robot.lower[j], robot.upper[j]):
            ax.axhline(lim, color="r", ls="--", lw=1)
        lo, hi = s.q[:, nb + j].min(), s.q[:, nb + j].max()
        pad = 0.3 * max(hi - lo, 0.2)
        ax.set_ylim(max(robot.lower[j], lo) - pad, min(robot.upper[j], hi) + pad)
        ax.set_title(name, fontsize=9)
        for w in switches:
            ax.axvline(w, color="gray", ls=":", lw=0.8)
    for ax in axes[-1]:
        ax.set_xlabel("t [s]")
    fig.suptitle(f"{r.scenario.name}: main joints (1 kHz), limits dashed red, contact "
                 f"switches dotted\n{_label(r, tag)}", fontsize=8)
    fig.tight_layout()
    savefig(fig, ctx.figure(f"{prefix}_joints.png"))
    # torques with the NLP's per-interval bounds
    from repro.motion.transcription import Transcription

    trn = Transcription(r.problem, check=False)
    fam = trn.by_name["torque"]
    b = fam.rows_of(trn.evaluation(trn.x_of(tr.control_points), False))  # (S, m, n_act)
    blo, bhi = b.min(axis=1), b.max(axis=1)
    tau = fam.tau
    e = r.problem.edges
    peak = np.abs(s.gamma).max(axis=0) / tau
    top = [int(k) for k in np.argsort(peak)[::-1][:6]]
    fig, axes = plt.subplots(2, 3, figsize=(10.5, 5.2), sharex=True)
    for ax, j in zip(axes.ravel(), top, strict=False):
        lim = tau[j]
        for i in range(len(e) - 1) if blo.shape[0] == len(e) - 1 else ():
            ax.add_patch(plt.Rectangle((e[i], blo[i, j]), e[i + 1] - e[i], bhi[i, j] - blo[i, j],
                                       fc="tab:orange", alpha=0.25, ec="tab:orange", lw=0.5))
        ax.plot(s.t, s.gamma[:, j], lw=1.2, color="tab:blue")
        ax.axhline(lim, color="r", ls="--", lw=1)
        ax.axhline(-lim, color="r", ls="--", lw=1)
        ax.set_title(f"{names[j]} (peak {100 * peak[j]:.0f} % of {lim:.3g} N·m)", fontsize=8)
        for w in switches:
            ax.axvline(w, color="gray", ls=":", lw=0.8)
    for ax in axes[-1]:
        ax.set_xlabel("t [s]")
    fig.suptitle(f"{r.scenario.name}: the six joints closest to their torque limit; Γ "
                 f"(blue, Pinocchio 1 kHz), limits (red), per-interval bounds of the NLP's "
                 f"rows (orange: {r.problem.method} order {r.problem.order})\n{_label(r, tag)}",
                 fontsize=8)
    fig.tight_layout()
    savefig(fig, ctx.figure(f"{prefix}_torques.png"))
    _force_figure(ctx, r, tag, prefix)


def _force_figure(ctx, r: pipeline.MotionResult, tag: str, prefix: str, every: int = 20
                  ) -> None:
    """Per contact: total normal force and tangential magnitude against μF_n.

    Closed form (1 kHz), QP (ProxQP, inscribed pyramid) and SOCP (exact
    cones) recomputed on the final motion's D2 (every ``every``-th sample).
    """
    from repro.contact import ContactQP
    from repro.errors import InfeasibleContactError
    from repro.trajectory.contacts import stance

    s, v = r.verification.samples, r.verification
    robot = r.problem.robot
    st = stance(r.trajectory, robot)
    mu = r.scenario.physics["mu"]
    groups: dict[str, list[int]] = {}
    for p, nm in enumerate(s.point_names):
        groups.setdefault(nm.split("[")[0], []).append(p)
    keys = [k for k in groups if s.active[:, groups[k]].any()]
    qps: dict[int, Any] = {}
    sel = np.arange(0, len(s.t), every)
    fq = np.full((sel.size, len(s.point_names), 3), np.nan)
    for a, i in enumerate(sel):
        k = int(s.phase[i])
        if k not in qps:
            qps[k] = ContactQP(st.contacts[k], solver="proxqp", weight=robot.total_mass * GRAVITY)
        try:
            sol = qps[k].solve(s.d2[i])
        except InfeasibleContactError:
            continue
        fq[a, st.order[k]] = sol.forces
    ncol = min(2, len(keys))
    nrow = -(-len(keys) // ncol)
    fig, axes = plt.subplots(nrow, ncol, figsize=figsize(nrow, ncol), squeeze=False)
    for ax in axes.ravel()[len(keys):]:
        ax.set_visible(False)
    for ax, key in zip(axes.ravel(), keys, strict=False):
        ids = groups[key]
        act = s.active[:, ids[0]]

        def tot(F, ids=ids):
            fn = F[..., ids, 2].sum(axis=-1)
            ft = np.linalg.norm(F[..., ids, :2].sum(axis=-2), axis=-1)
            return fn, ft

        fn, ft = tot(s.forces)
        fn = np.where(act, fn, np.nan)
        ft = np.where(act, ft, np.nan)
        cf = method_color("closed_form")
        ax.plot(s.t, fn, lw=1.4, color=cf, label="F_n closed form")
        ax.plot(s.t, ft, lw=1.2, color="#ff7f0e", label="|F_t| closed form")
        ax.plot(s.t, mu * fn, "--", lw=1, color=cf, label=f"μF_n (μ={mu})")
        qn, qt = tot(fq)
        ax.plot(s.t[sel], np.where(act[sel], qn, np.nan), "s", ms=2.5,
                color=method_color("qp"), label="F_n QP")
        if v.socp_samples is not None and len(v.socp_samples):
            ss = np.asarray(v.socp_samples)
            sn, _ = tot(v.socp_forces)
            ax.plot(s.t[ss][::every], np.where(act[ss], sn, np.nan)[::every], ".", ms=2.5,
                    color=method_color("socp"), label="F_n SOCP")
        ax.set_title(f"{key}: resultant of its {len(ids)} contact points" if len(ids) > 1
                     else f"{key}: one contact point", fontsize=8)
        ax.set_xlabel("t [s]")
    for ax in axes[:, 0]:
        ax.set_ylabel("force [N]")
    # two columns fit in the gap between F_n and μF_n (the sole forces leave it free)
    axes[0, 0].legend(fontsize=6, loc="center", ncols=2, handlelength=1.5, columnspacing=1.0)
    fig.suptitle(f"{r.scenario.name}: contact forces recomputed on the final motion "
                 f"(closed form Eq. 9, QP, SOCP)\n{_label(r, tag)}", fontsize=8)
    fig.tight_layout()
    savefig(fig, ctx.figure(f"{prefix}_forces.png"))


def _comparison_figure(ctx, df: pd.DataFrame, prefix: str) -> None:
    """One row per configuration: solve time, iterations, cost and verified violations.

    Horizontal bars, value written on each bar: solve time, IPOPT iterations,
    cost, and the verified violations (torque, friction, drift) on a linear
    axis where 0 reads "0".  Colours: the method (repro.results.plotting); a failed
    solve is grey and hatched and says so.
    """
    lab = [f"{r} {m}" + (" (file res.)" if res == "file" else "")
           for r, m, res in zip(df["robot"], df["constraint_method"], df["resolution"],
                                strict=True)]
    n = len(df)
    y = np.arange(n)
    ok = df["success"].astype(bool).to_numpy()
    colors = [method_color(m) if s else FAILED_COLOR
              for m, s in zip(df["constraint_method"], ok, strict=True)]
    fig, axes = plt.subplots(1, 4, figsize=(WIDTH, 1.9 + 0.42 * n), sharey=True)

    def bars(ax, vals, fmt, title, colors=colors, offset=0.0, height=0.6, label=None):
        value_barh(ax, y, vals, colors, fmt, failed=~ok, height=height, offset=offset,
                   label=label)
        if title:
            ax.set_title(title)

    bars(axes[0], df["solve_time_s"], ".0f", "solve time\n[s]")
    bars(axes[1], df["iterations"], ".0f", "IPOPT\niterations")
    bars(axes[2], df["cost"], ".0f", "cost ∫ΣΓ² dt\n[N²m²s]")
    ax = axes[3]
    fam = [("viol_torque_Nm", "torque [N·m]", 1.0, "#1f77b4"),
           ("viol_friction_N", "friction [N]", 1.0, "#ff7f0e"),
           ("drift_m", "drift [mm]", 1e3, "#2ca02c")]
    fam = [f for f in fam if f[0] in df]
    h = 0.8 / max(len(fam), 1)
    allv = []
    for k, (col, name, scale, c) in enumerate(fam):
        v = df[col].to_numpy(dtype=float) * scale
        allv.append(np.nan_to_num(v))
        bars(ax, v, ".3g", "", colors=[c] * n, offset=(k - (len(fam) - 1) / 2) * h,
             height=h, label=name)
    top = max(float(np.max(allv)) if allv else 0.0, 1e-12)
    ax.set_xlim(0, 1.45 * top)                  # room for the longest value label
    ax.set_title("verified violations\n(0: within the limits)")
    ax.legend(loc="lower right", handlelength=1.0, fontsize=6)
    axes[0].set_yticks(y)
    axes[0].set_yticklabels(lab)
    axes[0].set_ylim(n - 0.5 + 1.4, -0.5)        # inverted; room for the legend at the bottom
    for i, s in enumerate(ok):
        if not s:
            axes[0].text(0, i, " FAILED", va="center", color=LIMIT_COLOR, fontsize=7)
    # the bar colours are the methods' (named on the y axis; same colours in every figure)
    fig.suptitle(f"{prefix}: configurations compared (grey, hatched: failed solve)")
    fig.tight_layout()
    savefig(fig, ctx.figure(f"{prefix}_comparison.png"))


def tractability(ctx, iterations: int = 8) -> pd.DataFrame:
    """Rows, Jacobian size and time per IPOPT iteration of transcription variants.

    Of the quick hrp2 problem: the exchange method vs every collision row;
    2 intervals per span at order 4 vs 1 at order 6; Gauss-Newton vs L-BFGS
    Hessian.
    """
    import tempfile
    from pathlib import Path

    from repro.motion import ipopt, problem
    from repro.motion.solve import collision_minima
    from repro.motion.transcription import Transcription

    base = scenario.shipped("flexing-hrp2", quick=True).with_overrides(
        constraints={"method": "chebyshev", "drift_continuation": []},
        solver={"max_iter": iterations, "tol": 1e-12})
    variants = [
        ("exchange set (default)", {}, {}),
        ("all collision rows", {"collision": "all"}, {}),
        ("1 interval per span, order 6", {"intervals_per_span": 1, "order": 6}, {}),
        ("L-BFGS Hessian", {}, {"hessian": "limited-memory"}),
    ]
    rows = []
    for label, cons, solv in variants:
        sc = base.with_overrides(constraints=cons, solver=solv) if (cons or solv) else base
        pb = problem.build(sc)
        c = sc.constraints
        mins = collision_minima(pb, pb.x0)
        active = mins < c["collision_activation"] if c["collision"] == "exchange" else \
            np.ones_like(mins, dtype=bool)
        tr = Transcription(pb, active)
        x0 = tr.x_of(pb.x0)
        with tempfile.TemporaryDirectory() as d:
            sol = ipopt.solve(tr, x0, {**sc.solver, "acceptable_iter": 10 ** 6},
                              Path(d) / "ipopt.log", False)
        two_sided = sum(f.n_rows for f in tr.families if f.name in ("velocity", "torque",
                                                                    "drift"))
        rows.append({"variant": label, "rows": tr.ng, "rows_if_two_sided": tr.ng + two_sided,
                     "jacobian_nnz": tr.nnz, "iterations": sol.iterations,
                     "s_per_iteration": sol.solve_time / max(sol.iterations, 1),
                     "function_s_per_iteration": sol.t_function / max(sol.iterations, 1),
                     "linear_algebra_s_per_iteration":
                         sol.t_linear_algebra / max(sol.iterations, 1),
                     "violation_after": max(sol.max_violation.values())})
    return pd.DataFrame(rows)
