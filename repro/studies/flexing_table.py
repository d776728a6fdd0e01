"""Flexing with the table as an obstacle (issue 18 item 3): do the distance rows matter?

Two solves of ``experiments/scenarios/flexing-hrp2-table.toml`` (its ``[quick]`` variant
for quick runs) that differ only in ``constraints.environment``: ``"exchange"`` (the
robot–table distance rows, :mod:`repro.dynamics.environment`, with the exchange rounds)
and ``"none"`` (no rows: the table is still in the file and measured).  Each is
verified by :mod:`repro.verification.verify` and, independently of the rows, the exact
Euclidean distance of every kept collision sphere to the table box
(:func:`repro.dynamics.environment.exact_distances`, not the face rows) is measured at
the verification's 1 kHz samples.  Claim exercised: a body that enters the table
without the rows does not with them.

Writes ``results.{csv,md}`` (one row per mode), ``clearance.{csv,md}`` (per kept frame:
the smallest clearance of each mode), the trajectories under ``<mode>/`` and
``figures/flexing_table_clearance.png``.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pandas as pd

from repro.dynamics.environment import exact_distances
from repro.motion import pipeline, scenario
from repro.results.plotting import WIDTH, plt, savefig
from repro.results.tables import write_table

NAME = "flexing-table"
DESCRIPTION = "hrp2 flexing with the table as an obstacle: distance rows vs none (issue 18)"
DEFAULT_SEED = 0
SCENARIO = "flexing-hrp2-table"
MODES = ("exchange", "none")


def _clearance(r: pipeline.MotionResult) -> tuple[np.ndarray, np.ndarray, list]:
    s = r.verification.samples
    d, rows = exact_distances(r.problem.robot, r.problem.obstacles, s.q)
    return np.asarray(s.t), d, rows


def run(ctx) -> dict[str, Any]:
    """Solve both modes, verify, measure the clearance, write the tables and figure."""
    recs, per_frame, curves = [], {}, {}
    out: dict[str, Any] = {}
    for mode in MODES:
        sc = scenario.shipped(SCENARIO, quick=ctx.quick).with_overrides(
            constraints={"environment": mode})
        if mode == MODES[0]:
            ctx.config.update({"scenario": sc.to_dict(), "scenario_file": sc.source})
        r = pipeline.run_scenario(sc, out_dir=ctx.results_dir / mode,
                                  show_progress=ctx.show_progress, seed=ctx.seed)
        t, d, rows = _clearance(r)
        margin = np.array([row.margin for row in rows])
        worst = d - margin[None, :]
        i, k = np.unravel_index(int(np.argmin(worst)), worst.shape)
        rounds = r.solution.rounds
        env_rows = (int(rounds["environment_rows"].iloc[-1])
                    if rounds is not None and "environment_rows" in rounds else 0)
        row = r.row()
        rec = {"mode": mode, "success": r.success, "status": r.solution.status,
               "solves": r.solution.extras.get("solves"), "iterations": r.solution.iterations,
               "solve_time_s": r.solution.solve_time, "cost": r.solution.cost,
               "environment_rows_imposed": env_rows,
               "min_clearance_m": float(worst.min()), "at_t_s": float(t[i]),
               "sphere": rows[k].label, "certificate": row.get("certificate"),
               "viol_torque_Nm": row.get("viol_torque_Nm"),
               "viol_friction_N": row.get("viol_friction_N"), "drift_m": row.get("drift_m"),
               "min_self_distance_m": row.get("min_distance_m"), "verdict": row.get("verdict")}
        recs.append(rec)
        curves[mode] = (t, worst.min(axis=1))
        for fr in dict.fromkeys(row_.frame for row_ in rows):
            cols = [j for j, row_ in enumerate(rows) if row_.frame == fr]
            per_frame.setdefault(fr, {})[mode] = float(worst[:, cols].min())
        out[mode] = rec
    df = pd.DataFrame(recs)
    note = ("Two solves of flexing-hrp2-table (quick variant: " + str(ctx.quick) + ") that "
            "differ only in constraints.environment. min_clearance_m: smallest exact "
            "Euclidean distance (minus the margin) of a kept collision sphere to the table "
            "box over the 1 kHz verification samples (negative: inside the table); the "
            "other columns are repro.verification.verify's (certificate: the torque "
            "family's; verdict: every family's, environment included).")
    write_table(df, ctx.results_dir / "results.csv", "Flexing with a table obstacle", note)
    pf = pd.DataFrame([{"frame": fr, **{f"min_clearance_{m}_m": v.get(m) for m in MODES}}
                       for fr, v in per_frame.items()])
    write_table(pf, ctx.results_dir / "clearance.csv", "Smallest clearance per body [m]",
                "Per collision-sphere frame kept away from the table: the smallest exact "
                "clearance over the motion, with and without the distance rows.")
    fig, ax = plt.subplots(figsize=(WIDTH, 0.45 * WIDTH))
    for mode, (t, w) in curves.items():
        ax.plot(t, 1000 * w, label=f"environment = {mode!r}")
    ax.axhline(0.0, color="k", lw=0.6)
    ax.set_xlabel("t [s]")
    ax.set_ylabel("min clearance to the table [mm]")
    ax.legend(loc="best", fontsize=7)
    savefig(fig, ctx.figure("flexing_table_clearance.png"))
    return out
