"""Shared part of the 2D motion case studies and of the ``motion-2d`` comparison.

The case studies are ``2d-flexing``, ``2d-sit-to-stand`` and ``2d-reach-wall``:
solve a shipped scenario, verify it, save its trajectory, draw its figures.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
import pinocchio as pin

from repro import models
from repro.motion import pipeline, scenario
from repro.results.plotting import WIDTH, plt, savefig
from repro.results.tables import write_table
from repro.trajectory.contacts import stance
from repro.trajectory.functions import MotionFunctions


def case_scenario(name: str, quick: bool) -> scenario.Scenario:
    """The shipped scenario ``name`` (its ``[quick]`` variant for quick runs).

    Quick runs use the L-BFGS Hessian to stay within test time.
    """
    sc = scenario.shipped(name, quick=quick)
    if quick:
        sc = sc.with_overrides(solver={"hessian": "limited-memory"})
    return sc


def failed_note(r: pipeline.MotionResult) -> str:
    if r.success:
        return ""
    return (f"**The solve FAILED (IPOPT status {r.solution.status}); the numbers below "
            f"describe its last iterate and are not a result.**\n\n")


# --------------------------------------------------------------------------- figures
def _joint_points(robot: models.RobotModel, q: np.ndarray) -> dict[str, np.ndarray]:
    m = robot.model
    d = m.createData()
    pin.framesForwardKinematics(m, d, q)
    out = {}
    for name in ("root_joint", *robot.joint_names):
        out[name] = d.oMi[m.getJointId(name)].translation[[0, 2]].copy()
    for f in ("sole", "hand", "head_top"):
        if m.existFrame(f):
            out[f] = d.oMf[m.getFrameId(f)].translation[[0, 2]].copy()
    cf = robot.contact("sole")
    M = d.oMf[cf.frame_id]
    out["heel"], out["toe"] = ((M.rotation @ p + M.translation)[[0, 2]] for p in cf.points)
    return out


def _draw_surfaces(ax, traj) -> None:
    for ph in traj.phases:
        for c in ph["contacts"]:
            tg = np.asarray(c["targets"])
            n = np.asarray(c["normal"])
            if c["frame"] == "sole":
                continue
            p = tg.mean(0)[[0, 2]]
            t = np.array([n[2], -n[0]])
            half = 0.12 if len(tg) == 1 else 0.5 * np.ptp(tg[:, 0]) + 0.08
            a, b = p - half * t, p + half * t
            ax.plot([a[0], b[0]], [a[1], b[1]], color="saddlebrown", lw=3, alpha=0.7)


def _surfaces(tr) -> list[tuple[np.ndarray, np.ndarray]]:
    """The (a, b) end points in the x-z plane of every non-floor contact surface [m], once each."""
    out, seen = [], set()
    for c in [c for p_ in tr.phases for c in p_["contacts"]]:
        if c["frame"] == "sole":
            continue
        tg = np.asarray(c["targets"], dtype=float)
        nrm = np.asarray(c["normal"], dtype=float)
        key = (c["frame"], tuple(np.round(tg.ravel(), 6)), tuple(np.round(nrm, 6)))
        if key in seen:
            continue
        seen.add(key)
        p = tg.mean(0)[[0, 2]]
        tt = np.array([nrm[2], -nrm[0]])
        half = 0.08 if len(tg) == 1 else 0.5 * np.ptp(tg[:, 0]) + 0.06
        out.append((p - half * tt, p + half * tt))
    return out


def figure_snapshots(r: pipeline.MotionResult, path: Path, n: int = 7) -> None:
    """Stick figures of the motion at n instants (side view, x-z plane).

    Each with its own copy of the contact surfaces (tables, walls, armrests).

    The shift between snapshots is the x extent of the robot *and* the surfaces over the
    whole motion plus a margin, so each snapshot's surfaces stay beside its own robot
    (a fixed 0.55 m put each table next to the following robot); dotted lines separate
    the snapshots.
    """
    robot = r.problem.robot
    tr = r.trajectory
    sp = tr.spline()
    ts = np.linspace(0.0, tr.duration, n)
    Q = sp.evaluate(tr.control_points, ts)
    pts = [_joint_points(robot, q) for q in Q]
    surfaces = _surfaces(tr)
    xs = [p_[0] for P in pts for p_ in P.values()] + \
        [e[0] for ab in surfaces for e in ab]
    lo, hi = float(min(xs)), float(max(xs))
    shift = (hi - lo) + 0.2
    fig, ax = plt.subplots(figsize=(WIDTH, 1.2 + 2.6 * min(1.0, 5.5 / (n * shift))))
    cmap = plt.get_cmap("viridis")
    for i, (t, P) in enumerate(zip(ts, pts, strict=True)):
        off = np.array([i * shift, 0.0])
        col = cmap(i / max(n - 1, 1))

        def seg(a, b, col=col, off=off, P=P):
            ax.plot([P[a][0] + off[0], P[b][0] + off[0]], [P[a][1], P[b][1]], "-o", color=col,
                    ms=2.0, lw=1.8)
        for a, b in (("root_joint", "hip"), ("hip", "knee"), ("knee", "ankle"),
                     ("ankle", "heel"), ("heel", "toe"), ("ankle", "toe"),
                     ("root_joint", "chest"), ("chest", "shoulder"), ("shoulder", "elbow"),
                     ("elbow", "hand"), ("chest", "head_top")):
            if a in P and b in P:
                seg(a, b)
        ph = r.problem.phase_at([t])[0]
        names = "+".join(r.problem.phases[ph].contacts)
        ax.text(off[0] + 0.5 * (lo + hi), -0.12, f"t={t:.2f} s\n{names}", fontsize=6.5,
                ha="center", va="top")
        for a_, b_ in surfaces:          # this snapshot's copy of the surfaces
            ax.plot([a_[0] + off[0], b_[0] + off[0]], [a_[1], b_[1]], color="saddlebrown",
                    lw=2.5, alpha=0.6)
        if i:
            ax.axvline(off[0] + lo - 0.1, color="0.6", ls=":", lw=0.8)
    ax.axhline(0.0, color="k", lw=1)
    ax.set_aspect("equal")
    ax.set_ylim(-0.3, 1.6)
    ax.set_xlim(lo - 0.1, lo - 0.1 + n * shift)
    ax.set_xlabel(f"x [m] (snapshot i drawn shifted by i × {shift:.2f} m)")
    ax.set_ylabel("z [m]")
    ax.grid(False)
    status = "" if r.success else f" — FAILED: {r.solution.status}"
    ax.set_title(f"{r.scenario.name}: snapshots (method {r.scenario.constraints['method']}; "
                 f"brown: contact surfaces){status}")
    savefig(fig, path)


def figure_joints(r: pipeline.MotionResult, path: Path) -> None:
    """Joint angles with their limits."""
    robot = r.problem.robot
    s = r.verification.samples
    nb = robot.n_base
    fig, axes = plt.subplots(2, 3, figsize=(9, 4.6), sharex=True)
    for j, ax in enumerate(axes.ravel()):
        ax.plot(s.t, s.q[:, nb + j], lw=1.5)
        for lim in (robot.lower[j], robot.upper[j]):
            ax.axhline(lim, color="r", ls="--", lw=1)
        ax.set_title(robot.joint_names[j])
        lo, hi = s.q[:, nb + j].min(), s.q[:, nb + j].max()
        pad = 0.3 * max(hi - lo, 0.2)
        ax.set_ylim(max(robot.lower[j], lo) - pad, min(robot.upper[j], hi) + pad)
        _phase_lines(ax, r)
    for ax in axes[-1]:
        ax.set_xlabel("t [s]")
    axes[0, 0].set_ylabel("q [rad]")
    axes[1, 0].set_ylabel("q [rad]")
    fig.suptitle(f"{r.scenario.name}: joint angles, limits dashed red "
                 f"(phase switches dotted)")
    fig.tight_layout()
    savefig(fig, path)


def _phase_lines(ax, r) -> None:
    for ph in r.problem.phases[1:]:
        ax.axvline(ph.start, color="gray", ls=":", lw=0.8)


def figure_torques(r: pipeline.MotionResult, path: Path) -> None:
    """Torques with limits, the NLP's per-interval bounds and the certificate's enclosures.

    The bounds of the NLP's Taylor polynomials are boxes (the paper's Eq. 5),
    the rigorous certificate's enclosures are hatched.
    """
    from repro.bounds import TaylorBernstein

    robot = r.problem.robot
    s = r.verification.samples
    e = r.problem.edges
    order = r.scenario.constraints["order"]
    tf = MotionFunctions(r.trajectory, robot).torques  # Γ(t) with the closed-form forces
    lo, hi = TaylorBernstein(order, e).bounds(tf, r.trajectory.duration)
    cert = r.verification.certificate
    fig, axes = plt.subplots(2, 3, figsize=(9.5, 4.8), sharex=True)
    for j, ax in enumerate(axes.ravel()):
        lim = robot.torque_limit[j]
        for i in range(len(e) - 1):
            ax.add_patch(plt.Rectangle((e[i], lo[i, j]), e[i + 1] - e[i], hi[i, j] - lo[i, j],
                                       fc="tab:orange", alpha=0.25, ec="tab:orange", lw=0.5))
        if cert is not None:
            cj = cert[cert["dim"] == j]
            for row in cj.itertuples():
                ax.add_patch(plt.Rectangle((row.t_start, row.lower_bound),
                                           row.t_end - row.t_start,
                                           row.upper_bound - row.lower_bound, fill=False,
                                           ec="tab:green", lw=0.6))
        ax.plot(s.t, s.gamma[:, j], lw=1.2, color="tab:blue")
        ax.axhline(lim, color="r", ls="--", lw=1)
        ax.axhline(-lim, color="r", ls="--", lw=1)
        ax.set_title(f"{robot.joint_names[j]} (|Γ| ≤ {lim:.1f} N·m)")
        _phase_lines(ax, r)
        peak = max(np.abs(s.gamma[:, j]).max(), np.abs(hi[:, j]).max(), np.abs(lo[:, j]).max())
        ax.set_ylim(-1.15 * max(lim, peak) if peak > 0.5 * lim else -1.3 * peak - 1,
                    1.15 * max(lim, peak) if peak > 0.5 * lim else 1.3 * peak + 1)
    for ax in axes[-1]:
        ax.set_xlabel("t [s]")
    axes[0, 0].set_ylabel("Γ [N·m]")
    axes[1, 0].set_ylabel("Γ [N·m]")
    fig.suptitle(f"{r.scenario.name}: torques (blue, Pinocchio 1 kHz), limits (red), "
                 f"order-{order} Taylor-Bernstein bounds per interval (orange boxes), "
                 f"certified enclosures (green)", fontsize=8)
    fig.tight_layout()
    savefig(fig, path)


def figure_forces(r: pipeline.MotionResult, path: Path) -> None:
    """Closed-form contact forces of every contact point: F_n and |F_t| against μF_n."""
    s = r.verification.samples
    robot = r.problem.robot
    st = stance(r.trajectory, robot)
    mu = r.scenario.physics["mu"]
    used = np.flatnonzero(s.active.any(axis=0))
    fig, axes = plt.subplots(1, len(used), figsize=(3.2 * len(used), 3.0), squeeze=False)
    for ax, p in zip(axes[0], used, strict=True):
        a = s.active[:, p]
        fn = np.where(a, s.forces[:, p, 1], np.nan)
        ft = np.where(a, np.abs(s.forces[:, p, 0]), np.nan)
        ax.plot(s.t, fn, label="F_n", lw=1.3)
        ax.plot(s.t, ft, label="|F_t|", lw=1.3)
        ax.plot(s.t, mu * fn, "--", label=f"μF_n (μ={mu})", lw=1)
        name, frame, loc = st.points[p]
        ax.set_title(f"{name} point {loc[[0, 2]].round(3).tolist()}", fontsize=8)
        ax.set_xlabel("t [s]")
        _phase_lines(ax, r)
    axes[0, 0].set_ylabel("force [N]")
    axes[0, 0].legend(loc="best")
    fig.suptitle(f"{r.scenario.name}: closed-form contact forces (Eq. 9, 1 kHz)", fontsize=9)
    fig.tight_layout()
    savefig(fig, path)


# --------------------------------------------------------------------------- one case
def run_case(ctx, scenario_name: str) -> dict[str, Any]:
    """Solve, verify, save and plot one shipped case (see the per-case study modules)."""
    sc = case_scenario(scenario_name, ctx.quick)
    ctx.config.update({"scenario": sc.to_dict(), "scenario_file": sc.source})
    r = pipeline.run_scenario(sc, out_dir=ctx.results_dir, show_progress=ctx.show_progress,
                              seed=ctx.seed)
    row = r.row()
    df = pd.DataFrame([row])
    note = (failed_note(r) + f"One solve of `{sc.name}` ({sc.description}); violations "
            "are the maxima over dense 1 kHz Pinocchio sampling (0 = satisfied), the "
            "certificate is repro.bounds.certify on the torque limits, drift is the "
            "largest distance of an active contact point from its target [m]; "
            "dynamic_ratio = peak ‖(dL_G/dt, m a_G)‖ / (m g). Trajectory: "
            "trajectory.json / trajectory.npz (re-verify with `repro verify`).")
    write_table(df, ctx.results_dir / "results.csv", f"{sc.name}: motion and verification",
                note)
    fam = pd.DataFrame([{"family": k, "max_violation": v, "unit": u}
                        for (k, v), u in zip(r.verification.max_violation.items(),
                                             ("N·m", "rad", "rad/s", "N", "N", "m"),
                                             strict=False)])
    write_table(fam, ctx.results_dir / "violations.csv", f"{sc.name}: verified violations",
                failed_note(r) + "Maximum over 1 kHz samples; drift is the max distance [m].")
    fams = r.solution.extras.get("families")
    if fams is not None:
        write_table(fams, ctx.results_dir / "families.csv", f"{sc.name}: constraint families",
                    "Rows of the NLP per row family (repro.motion.families), last solve.")
    if r.solution.rounds is not None and len(r.solution.rounds):
        write_table(r.solution.rounds, ctx.results_dir / "solves.csv",
                    f"{sc.name}: IPOPT runs", "One row per IPOPT run of the outer loops "
                    "(continuation stages, exchange rounds, margin rounds).")
    mr = r.solution.extras.get("margin_rounds")
    if mr is not None and len(mr):
        write_table(mr, ctx.results_dir / "margin_rounds.csv",
                    "taylor_model margin loop", "One row per round of the margin loop.")
    slug = scenario_name.replace("-", "_")
    figure_snapshots(r, ctx.figure(f"{slug}_snapshots.png"))
    figure_joints(r, ctx.figure(f"{slug}_joints.png"))
    figure_torques(r, ctx.figure(f"{slug}_torques.png"))
    figure_forces(r, ctx.figure(f"{slug}_forces.png"))
    out = {k: row[k] for k in ("status", "success", "solve_time_s", "iterations", "cost",
                               "viol_torque_Nm", "viol_friction_N", "viol_unilaterality_N",
                               "drift_m", "certificate", "dynamic_ratio",
                               "active_torque_limits")}
    out["t_function_s"] = r.solution.t_function
    out["t_linear_algebra_s"] = r.solution.t_linear_algebra
    out["verify_time_s"] = r.verify_time
    out["dynamic"] = r.dynamic
    return out
