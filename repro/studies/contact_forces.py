"""Experiment ``contact-forces``: the paper's closed-form forces along a flexing-like motion.

Paper claim (§2, Eqs. 8-15; §3, Fig. 1): the contact forces of a multi-contact
motion are the analytical minimiser of Eq. 9 (a 6×6 system), and must satisfy
unilaterality and no-sliding (Eq. 8) along the motion.  The paper shows no
force data.  This experiment

1. follows a flexing-like HRP-2 motion (half-sitting → both hands on a table
   → leaning forward on it → back), built by joint-space quintic interpolation
   between postures computed by inverse kinematics (feet fixed, hands on the
   table, CoM placed; see :mod:`repro.studies._contact_common`; it is not an
   optimised motion), with D2 from :func:`repro.dynamics.split` using the exact
   derivatives of the interpolation, and compares the forces of the closed
   form, of the QP with an inner 4-facet pyramid, and of the exact-cone SOCP
   (figure ``contact_forces_motion.png``);
2. measures the closed form's cone and unilaterality violations over the
   bench-contact test set versus μ and versus the β/α weights
   (``contact_forces_violations.png``);
3. sweeps β (hands) and α at the leaning posture to show how the weights move
   load between feet and hands (``contact_forces_weights.png``).

Tables in ``paper_results/contact_forces/``: ``results.csv`` (per motion sample
and method), ``summary.csv`` (per method along the motion),
``violations.csv``, ``weights.csv``.
"""

from __future__ import annotations

import time
import warnings

import numpy as np
import pandas as pd

from repro.contact import (
    ContactQP,
    ContactSOCP,
    closed_form,
    closed_form_2d,
    closed_form_map,
    cone_violation,
    stance_arrays,
    unilaterality_violation,
)
from repro.errors import InfeasibleContactError, SolverError
from repro.results.plotting import plt, savefig
from repro.results.progress import progress
from repro.results.tables import write_table
from repro.studies import _contact_common as cc
from repro.units import GRAVITY

NAME = "contact-forces"
DESCRIPTION = "closed-form contact forces (Eqs. 9-15) vs QP/SOCP along a flexing-like motion"
DEFAULT_SEED = 8
MU = 0.3            # HRP-2's published friction coefficient (repro/models/data/hrp2_public.csv)


def _motion(ctx, robot):
    from repro.dynamics import split
    post = cc.flexing_postures(robot)
    t, q, v, a, hands = cc.flexing_motion(robot, post, 15 if ctx.quick else 50)
    d2 = np.array([np.asarray(split(robot, qi, vi, ai)[1])
                   for qi, vi, ai in zip(q, v, a, strict=True)])
    d2s = np.array([cc.static_wrench(robot, qi) for qi in q])
    return post, t, q, hands, d2, d2s


def motion_forces(ctx, robot, beta_hands: float = 1.0, alpha: float = 1.0):
    """Forces along the motion for closed form, QP (inner 4-facet) and SOCP."""
    post, t, q, hands, d2, d2s = _motion(ctx, robot)
    mg = robot.total_mass * GRAVITY
    rows, forces = [], {m: [] for m in ("closed_form", "qp_inner4", "socp")}
    for i in progress(range(len(t)), "motion", enabled=ctx.show_progress):
        cs = cc.robot_stance(robot, q[i], bool(hands[i]), MU, beta_hands, alpha)
        _, _, mu, _ = stance_arrays(cs)
        sols = {}
        t0 = time.perf_counter()
        sols["closed_form"] = (closed_form(cs, d2[i]), time.perf_counter() - t0)
        for name, make in (("qp_inner4", lambda c=cs: ContactQP(c, solver="daqp", weight=mg)),
                           ("socp", lambda c=cs: ContactSOCP(c, weight=mg))):
            try:
                with warnings.catch_warnings():
                    warnings.simplefilter("ignore")
                    s = make().solve(d2[i])
                sols[name] = (s.forces, s.solve_time)
            except (InfeasibleContactError, SolverError):
                sols[name] = (None, np.nan)
        for name, (F, dt) in sols.items():
            full = np.full((10, 3), np.nan)
            if F is not None:
                full[:len(F)] = F
            forces[name].append(full)
            row = {"t_s": t[i], "hands_in_contact": bool(hands[i]), "method": name,
                   "found": F is not None, "solve_time_us": dt * 1e6,
                   "dynamic_ratio": float(np.linalg.norm(d2[i] - d2s[i])
                                          / np.linalg.norm(d2s[i]))}
            if F is not None:
                row.update(cone_violation_N=cone_violation(F, mu),
                           unilaterality_violation_N=unilaterality_violation(F),
                           min_normal_N=float(F[:, 2].min()),
                           hands_vertical_share=float(F[8:, 2].sum() / F[:, 2].sum())
                           if hands[i] else 0.0)
            rows.append(row)
    return pd.DataFrame(rows), {k: np.array(v) for k, v in forces.items()}, t, hands, post


def _plot_motion(ctx, t, hands, forces, robot):
    """Rows: F_n of every contact; hands' ‖F_t‖ and μF_n; cone margin of every contact.

    Colours by group (toe corners, heel corners, hands); the motion is left-right
    symmetric, so the lines of a group overlap (they are all drawn).
    """
    groups = [("toe corners (4)", "tab:blue", (0, 1, 4, 5)),
              ("heel corners (4)", "tab:green", (2, 3, 6, 7)),
              ("hand points (2)", "tab:red", (8, 9))]
    titles = {"closed_form": "closed form (Eqs. 9-15)",
              "qp_inner4": "QP, inner 4-facet pyramid (daqp)",
              "socp": "SOCP, exact cones (Clarabel)"}
    fig, ax = plt.subplots(3, 3, figsize=(13, 8.5), sharex=True, sharey="row")
    on = np.flatnonzero(hands)
    for j, (m, F) in enumerate(forces.items()):
        for r in range(3):
            a = ax[r, j]
            if len(on):
                a.axvspan(t[on[0]], t[on[-1]], color="0.9", zorder=0)
            a.axhline(0, color="k", lw=0.6)
        for label, col, idx in groups:
            for n, k in enumerate(idx):
                lw = 1.8 if k >= 8 else 1.2
                lab = label if n == 0 else None
                ax[0, j].plot(t, F[:, k, 2], color=col, lw=lw, label=lab)
                ft = np.hypot(F[:, k, 0], F[:, k, 1])
                ax[2, j].plot(t, ft - MU * F[:, k, 2], color=col, lw=lw, label=lab)
        for n, k in enumerate((8, 9)):
            ax[1, j].plot(t, np.hypot(F[:, k, 0], F[:, k, 1]), color="tab:red", lw=1.8,
                          label="‖F_t‖ (hands)" if n == 0 else None)
            ax[1, j].plot(t, MU * F[:, k, 2], color="k", lw=1.2, ls="--",
                          label="μ F_n (hands)" if n == 0 else None)
        ax[0, j].set_title(titles[m])
        ax[2, j].set_xlabel("time [s]")
    ax[0, 0].set_ylabel("normal force F_n [N]\n(< 0: pulling)")
    ax[1, 0].set_ylabel("hands: ‖F_t‖ and μF_n [N]")
    ax[2, 0].set_ylabel("‖F_t‖ − μF_n [N]\n(> 0: sliding)")
    ax[0, 0].legend(fontsize=7, loc="upper left")
    ax[1, 0].legend(fontsize=7, loc="upper left")
    fig.suptitle(f"{robot.name}: flexing-like motion (grey: hands on the table), μ = {MU}, "
                 "β = α = 1, D2 from repro.dynamics.split; left/right symmetric: the lines of "
                 "a group overlap", fontsize=9.5)
    fig.tight_layout()
    savefig(fig, ctx.figure("contact_forces_motion.png"))


def violations(ctx, rng) -> pd.DataFrame:
    """Closed-form Eq. 8 violations over the bench-contact test set (more wrenches)."""
    from repro.studies.bench_contact import build_test_set
    problems, _ = build_test_set(ctx.quick, rng, n_dyn=3 if ctx.quick else 20)
    rows = []
    for p in problems:
        if p.planar:
            F = closed_form_2d(p.contacts, p.wrench)
            mu = np.array([c.mu for c in p.contacts])
            cv = float(max(0.0, np.max(np.abs(F[:, 0]) - mu * F[:, 1])))
            uv = float(max(0.0, -F[:, 1].min()))
        else:
            F = closed_form(p.contacts, p.wrench)
            _, _, mu, _ = stance_arrays(p.contacts)
            cv, uv = cone_violation(F, mu), unilaterality_violation(F)
        rows.append({"robot": p.robot, "stance": p.stance, "mu": p.mu, "variant": p.variant,
                     "wrench": p.wrench_kind, "cone_violation_N": cv,
                     "unilaterality_violation_N": uv,
                     "cone_violation_rel_weight": cv / p.weight,
                     "unilaterality_violation_rel_weight": uv / p.weight,
                     "violates_eq8": bool(cv > 1e-6 * p.weight or uv > 1e-6 * p.weight)})
    return pd.DataFrame(rows)


def _plot_violations(ctx, df):
    fig, ax = plt.subplots(1, 3, figsize=(14, 4.2))
    pinv = df[df.variant == "pinv"]
    for (rob, st), g in pinv.groupby(["robot", "stance"]):
        m = g.groupby("mu").violates_eq8.mean()
        ax[0].plot(m.index, 100 * m.values, "o-", label=f"{rob} {st}")
        mx = g.groupby("mu").cone_violation_rel_weight.max()
        ax[1].plot(mx.index, 100 * mx.values, "o-", label=f"{rob} {st}")
    ax[0].set_xlabel("μ")
    ax[0].set_ylabel("problems violating Eq. 8 [%]")
    ax[0].set_title("closed form, β = α = 1 (pseudo-inverse)")
    ax[1].set_xlabel("μ")
    ax[1].set_ylabel("max over problems of (‖F_t‖ − μF_n)⁺ [% of m g]")
    ax[1].set_title("worst cone violation (colours as on the left)")
    ax[1].text(0.02, 0.97, "(‖F_t‖ − μF_n)⁺ also counts pulling contacts\n(F_n < 0), "
               "for which it grows with μ", transform=ax[1].transAxes, va="top", fontsize=7)
    ax[0].legend(fontsize=7)
    var = df.groupby(["variant", "stance"]).violates_eq8.mean().unstack()
    var = var.reindex(["pinv", "alpha=0.5", "alpha=4", "beta_hands=0.25", "beta_hands=4"])
    var.plot.bar(ax=ax[2], rot=20, width=0.8)
    ax[2].set_ylabel("fraction of problems violating Eq. 8")
    ax[2].set_title("closed form vs β/α (all μ, all wrenches)")
    ax[2].legend(fontsize=7, ncol=2)
    fig.tight_layout()
    savefig(fig, ctx.figure("contact_forces_violations.png"))


def weights(ctx, robot, post) -> pd.DataFrame:
    """β (hands) and α sweep at the leaning posture, static wrench."""
    q = post.lean
    d2 = cc.static_wrench(robot, q)
    mg = robot.total_mass * GRAVITY
    rows = []
    betas = np.logspace(-2, 2, 9 if ctx.quick else 33)
    for alpha in (0.5, 1.0, 4.0):
        for b in betas:
            cs = cc.robot_stance(robot, q, True, MU, float(b), alpha)
            F = (closed_form_map(cs) @ d2).reshape(-1, 3)
            row = {"beta_hands": b, "alpha": alpha, "method": "closed_form",
                   "hands_vertical_share": F[8:, 2].sum() / F[:, 2].sum(),
                   "min_normal_N": F[:, 2].min(),
                   "max_cone_excess_N": float(np.max(np.hypot(F[:, 0], F[:, 1])
                                                     - MU * F[:, 2])),
                   "cone_violation_N": cone_violation(F, MU)}
            rows.append(row)
            try:
                s = ContactSOCP(cs, weight=mg).solve(d2)
                G = s.forces
                rows.append({"beta_hands": b, "alpha": alpha, "method": "socp",
                             "hands_vertical_share": G[8:, 2].sum() / G[:, 2].sum(),
                             "min_normal_N": G[:, 2].min(),
                             "max_cone_excess_N": float(np.max(np.hypot(G[:, 0], G[:, 1])
                                                               - MU * G[:, 2])),
                             "cone_violation_N": s.cone_violation})
            except (InfeasibleContactError, SolverError):
                pass
    return pd.DataFrame(rows)


def _plot_weights(ctx, df):
    fig, ax = plt.subplots(1, 3, figsize=(14, 4.2))
    for alpha, c in zip((0.5, 1.0, 4.0), ("tab:blue", "tab:green", "tab:red"), strict=True):
        for m, ls in (("closed_form", "-"), ("socp", "--")):
            g = df[(df.alpha == alpha) & (df.method == m)]
            lab = f"{'closed form' if m == 'closed_form' else 'SOCP'}, α = {alpha:g}"
            ax[0].semilogx(g.beta_hands, 100 * g.hands_vertical_share, ls, color=c, label=lab)
            ax[1].semilogx(g.beta_hands, g.min_normal_N, ls, color=c, label=lab)
            ax[2].semilogx(g.beta_hands, g.max_cone_excess_N, ls, color=c, label=lab)
    ax[0].set_ylabel("hands' share of the vertical load [%]")
    ax[1].set_ylabel("smallest normal force [N] (< 0: pulling)")
    ax[1].axhline(0, color="k", lw=0.6)
    ax[2].set_ylabel("max over contacts of ‖F_t‖ − μF_n [N]  (> 0: sliding)")
    ax[2].axhline(0, color="k", lw=0.6)
    for a in ax:
        a.set_xlabel("β of the hand contacts (feet β = 1)")
    ax[0].legend(fontsize=7)
    fig.suptitle(f"HRP-2 leaning on the table (static), μ = {MU}: how β and α move load "
                 "(SOCP: same weighted cost with exact cones)", fontsize=10)
    fig.tight_layout()
    savefig(fig, ctx.figure("contact_forces_weights.png"))


def run(ctx) -> dict:
    """Run the comparison along the flexing-like motion and write its figures and tables."""
    import repro.models as models
    t0 = time.perf_counter()
    rng = np.random.default_rng(ctx.seed)
    robot = models.load("hrp2")
    ctx.config.update({"robot": "hrp2", "mu": MU, "qp": "daqp inner 4-facet pyramid",
                       "socp": "clarabel-native", "table": cc.TABLE["hrp2"],
                       "phases": [(float(p[2]), bool(p[3])) for p in
                                  cc.motion_phases(cc.flexing_postures(robot))]})
    df, forces, t, hands, post = motion_forces(ctx, robot)
    ctx.config["postures"] = post.source
    _plot_motion(ctx, t, hands, forces, robot)
    summ = []
    for m, g in df.groupby("method", sort=False):
        ok = g[g.found]
        summ.append({"method": m, "samples": len(g), "solved": int(g.found.sum()),
                     "samples_violating_eq8": int(((ok.cone_violation_N > 1e-6)
                                                  | (ok.unilaterality_violation_N > 1e-6)).sum()),
                     "max_cone_violation_N": float(ok.cone_violation_N.max()),
                     "max_unilaterality_violation_N": float(ok.unilaterality_violation_N.max()),
                     "min_normal_N": float(ok.min_normal_N.min()),
                     "max_hands_share": float(ok.hands_vertical_share.max()),
                     "median_solve_us": float(ok.solve_time_us.median()),
                     "max_dynamic_ratio": float(g.dynamic_ratio.max())})
    summ = pd.DataFrame(summ)
    out = ctx.results_dir
    write_table(df, out / "results.csv", "contact-forces: along the flexing-like motion",
                f"HRP-2, μ = {MU}, β = α = 1.  dynamic_ratio = ‖D2 − D2_static‖/‖D2_static‖.  "
                f"Postures: {post.source}.")
    write_table(summ, out / "summary.csv", "contact-forces: per method along the motion")
    viol = violations(ctx, rng)
    write_table(viol, out / "violations.csv", "Closed-form Eq. 8 violations on the test set",
                "bench-contact test set with more dynamic wrenches; violation tolerance 1e-6 m g.")
    _plot_violations(ctx, viol)
    w = weights(ctx, robot, post)
    write_table(w, out / "weights.csv", "β/α sweep at the leaning posture (static)")
    _plot_weights(ctx, w)
    s = summ.set_index("method")
    cfw = w[(w.method == "closed_form") & (w.alpha == 1.0)]
    return {
        "motion_samples": int(len(t)),
        "closed_form_samples_violating_eq8": int(s.loc["closed_form"].samples_violating_eq8),
        "closed_form_max_cone_violation_N": float(s.loc["closed_form"].max_cone_violation_N),
        "closed_form_min_normal_N": float(s.loc["closed_form"].min_normal_N),
        "socp_solved": int(s.loc["socp"].solved),
        "qp_solved": int(s.loc["qp_inner4"].solved),
        "max_dynamic_ratio": float(s.loc["closed_form"].max_dynamic_ratio),
        "testset_fraction_violating_eq8": float(viol.violates_eq8.mean()),
        "testset_problems": int(len(viol)),
        "hands_share_beta_0.01": float(cfw.hands_vertical_share.iloc[0]),
        "hands_share_beta_100": float(cfw.hands_vertical_share.iloc[-1]),
        "wall_time_s": time.perf_counter() - t0,
    }
