"""Beyond the paper: the same method on robots it was not written for (issue 18).

Shipped scenarios, every physical parameter fixed in the file before any solve:

* ``flexing-g1``: the Unitree G1 (29 DoF) leans both hands on a table and comes back
  (the paper's Fig. 1 motion);
* ``flexing-icub``: the same on iCub;
* ``go2-step``: the Unitree Go2 quadruped on three feet puts its front-left foot on
  a 0.10 m step, pushes on it and puts it back (free limb -> contact -> free limb with
  a foot instead of the hands: the method is not humanoid-specific).

Each is solved by :func:`repro.motion.pipeline.run_scenario` (the one motion core,
the constraint method of the file, ``taylor`` order 4), its trajectory saved
(``<scenario>/trajectory.json``, re-verifiable with ``repro verify``) and verified
independently (1 kHz Pinocchio sampling with the closed-form forces, the torque
certificate, SOCP balance, sole CoP margins, self-collision).

Resolution: the files' coarse ``[quick]`` variant (9 knot spans of 1/3 s), as the
``flexing`` study uses for HRP-2 (at the files' own 15 spans one HRP-2 solve takes
about 22 min here).  Default run: the three scenarios; quick run (tests): ``go2-step``
only.

The verdict column: the study's rule until the verification states its own (the rule
of ``repro solve``): *pass* when IPOPT succeeded (``Solve_Succeeded`` or
``Solved_To_Acceptable_Level``, the ``status_class`` column tells them apart), every
verified family is within :data:`repro.verification.verify.TOLERANCES` and the
certificate is not violated; else *fail* with the failing families.

Figure ``other_robots_joints.png``: per scenario, every actuated joint over time as
the fraction of its position range (0 = lower limit, 1 = upper), and the torque of
every joint as the fraction of its limit, with the contact switches.
"""

from __future__ import annotations

import logging
from typing import Any

import numpy as np
import pandas as pd

from repro.errors import ReproError
from repro.motion import pipeline, scenario
from repro.results.plotting import LIMIT_COLOR, plt, savefig
from repro.results.progress import progress
from repro.results.tables import write_table

NAME = "other-robots"
DESCRIPTION = ("beyond the paper: flexing on g1 and icub, a quadruped step (go2), solved "
               "by the one motion core and verified")
DEFAULT_SEED = 0
log = logging.getLogger(__name__)

#: (scenario, robot) of the default run, in table order.
CASES: tuple[tuple[str, str], ...] = (
    ("flexing-g1", "g1"),
    ("flexing-icub", "icub"),
    ("go2-step", "go2"),
)
QUICK_CASES: tuple[tuple[str, str], ...] = (("go2-step", "go2"),)

#: Columns of the readable markdown view.
SUMMARY = ("scenario", "robot", "status", "status_class", "verdict", "failing", "iterations",
           "solve_time_s", "cost", "viol_torque_Nm", "viol_friction_N", "drift_m",
           "certificate", "socp_infeasible_samples")


def verdict(r: pipeline.MotionResult) -> tuple[str, str]:
    """(``pass`` | ``fail``, failing families as text) of a solved, verified motion.

    The rule of ``repro solve`` (module docstring); the verification's own verdict,
    once it has one, is used instead.
    """
    own = getattr(r.verification, "verdict", None)
    if isinstance(own, str):
        return own, ";".join(getattr(r.verification, "failing", []) or [])
    from repro.verification.verify import TOLERANCES

    fails = [] if r.success else [f"solver: {r.solution.status}"]
    for fam, v in r.verification.max_violation.items():
        if v > TOLERANCES.get(fam, 0.0):
            fails.append(f"{fam} {v:.3g} > {TOLERANCES.get(fam, 0.0):g}")
    if r.verification.certificate_summary.get("status") == "violated":
        fails.append("certificate violated")
    return ("pass" if not fails else "fail"), ";".join(fails)


def run(ctx) -> dict:
    """Solve, verify, tabulate and draw the cases (quick: ``go2-step`` only)."""
    cases = QUICK_CASES if ctx.quick else CASES
    ctx.config.update({"cases": [c for c, _ in cases],
                       "resolution": "coarse ([quick] variant of each scenario file)"})
    rows, results = [], {}
    for name, robot in progress(cases, desc="other robots", enabled=ctx.show_progress):
        sc = scenario.shipped(name, quick=True)
        ctx.config.setdefault("scenarios", {})[name] = sc.to_dict()
        try:
            r = pipeline.run_scenario(sc, out_dir=ctx.results_dir / name,
                                      show_progress=ctx.show_progress, seed=ctx.seed)
        except ReproError as exc:  # reported as a failed row, the other cases still run
            log.error("%s: %s", name, exc)
            rows.append({"robot": robot, "scenario": name, "status": f"error: {exc}",
                         "status_class": "failed", "success": False, "verdict": "fail",
                         "failing": f"{type(exc).__name__}: {exc}"})
            continue
        row = {"robot": robot, **r.row(), **r.solve_details()}
        if "verdict" not in row:
            row["verdict"], row["failing"] = verdict(r)
        row["verify_time_s"] = float(r.verify_time)
        row["build_time_s"] = float(r.build_time)
        rows.append(row)
        results[name] = r
        write_table(pd.DataFrame(rows), ctx.results_dir / "results_partial.csv",
                    "other robots: rows so far (the run is not finished)", "partial")
    df = pd.DataFrame(rows)
    for f in ("results_partial.csv", "results_partial.md"):
        (ctx.results_dir / f).unlink(missing_ok=True)
    note = (
        "One row per scenario, solved on the coarse [quick] spline of its file by the one "
        "motion core (constraint method of the file), verified independently: maxima over "
        "1 kHz Pinocchio sampling with the closed-form forces (0 = satisfied; friction on "
        "the exact cone), drift [m] the largest distance of an active contact point from "
        "its target, certificate of the torque limits, SOCP balance check. verdict: pass "
        "only when IPOPT succeeded (status_class says whether at the acceptable level) and "
        "every family is within repro.verification.verify.TOLERANCES with the certificate "
        "not violated; failing lists what fails. A FAILED solve's verified numbers "
        "describe its last iterate and are not results. Times on a shared 2-core machine.")
    write_table(df, ctx.results_dir / "results.csv",
                "other robots: flexing on g1 and icub, a quadruped step on go2", note,
                summary_columns=[c for c in SUMMARY if c in df.columns])
    if results:
        _figure(ctx, results)
    num = {c: pd.to_numeric(df[c], errors="coerce") if c in df else pd.Series(np.nan, df.index)
           for c in ("iterations", "solve_time_s", "cost", "viol_torque_Nm", "drift_m")}
    return {
        "rows": int(len(df)), "passed": int((df["verdict"] == "pass").sum()),
        "results": {row.scenario: {
            "robot": row.robot, "status": row.status, "status_class": row.status_class,
            "success": bool(row.success), "verdict": row.verdict,
            **{c: float(num[c].iloc[i]) for c in num},
            "certificate": str(getattr(row, "certificate", "not run"))}
            for i, row in enumerate(df.itertuples())},
    }


def _figure(ctx, results: dict[str, Any]) -> None:
    """Joint positions (fraction of range) and torques (fraction of limit) per case."""
    n = len(results)
    fig, axes = plt.subplots(n, 2, figsize=(10.0, 2.9 * n), squeeze=False)
    for row, (name, r) in zip(axes, results.items(), strict=True):
        robot = r.problem.robot
        s = r.verification.samples
        nb = robot.n_base
        lo, hi = np.asarray(robot.lower), np.asarray(robot.upper)
        frac = (s.q[:, nb:] - lo) / np.where(hi > lo, hi - lo, 1.0)
        tau = np.abs(s.gamma) / np.asarray(robot.torque_limit)
        switches = [float(ph.start) for ph in r.problem.phases[1:]]
        ok, fails = verdict(r)
        state = (f"{r.solution.status}, {ok.upper()}" + (f" ({fails})" if fails else ""))
        for ax, y, lab in ((row[0], frac, "q: fraction of the position range"),
                           (row[1], tau, "|Γ| / Γ_max")):
            ax.plot(s.t, y, lw=0.8, alpha=0.8)
            for lim in ((0.0, 1.0) if ax is row[0] else (1.0,)):
                ax.axhline(lim, color=LIMIT_COLOR, ls="--", lw=1)
            for w in switches:
                ax.axvline(w, color="gray", ls=":", lw=0.8)
            ax.set_ylabel(lab, fontsize=8)
            ax.set_title(f"{name} ({robot.name}, {robot.n_actuated} joints): {state}",
                         fontsize=8)
        row[1].set_ylim(0.0, max(1.05, float(tau.max()) * 1.05))
    for ax in axes[-1]:
        ax.set_xlabel("t [s]")
    fig.suptitle("other robots: every actuated joint (one line each), 1 kHz verification "
                 "samples; limits dashed, contact switches dotted", fontsize=9)
    fig.tight_layout()
    savefig(fig, ctx.figure("other_robots_joints.png"))


__all__ = ["CASES", "QUICK_CASES", "verdict", "run"]
