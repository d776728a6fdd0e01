"""The comparison of §3 on the 2D cases: the constraint methods, every solution verified.

Constraint methods for the torque (and force, drift) families, every
solution verified by the same independent checks.

For each 2D case (experiments/scenarios/2d-*.toml) the scenario is solved with

* ``taylor`` (the paper, Eqs. 2-5): orders 3, 4, 5 and two interval counts;
* ``grid``: N uniform samples, coarse to fine (the baseline);
* ``chebyshev``: order 4 (interpolation at Chebyshev nodes, beyond the paper);
* ``taylor_model``: order 4 with the rigorous remainder margins updated in an
  outer loop until the final solution certifies (beyond the paper);

and every solution is verified (1 kHz Pinocchio sampling, the rigorous
certificate, SOCP balance).  A failed solve is a row with its status, marked
``success = False``; its verified numbers describe its last iterate and are not
a result.  Every physical parameter comes from the scenario files.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pandas as pd

from repro.motion import pipeline
from repro.results.plotting import (
    LIMIT_COLOR,
    WIDTH,
    method_color,
    method_legend,
    plt,
    savefig,
    value_barh,
)
from repro.results.progress import progress
from repro.results.tables import write_table
from repro.studies._motion_cases import case_scenario

NAME = "motion-2d"
DESCRIPTION = "§3 comparison on the 2D cases: taylor / grid / chebyshev / taylor_model, verified"
DEFAULT_SEED = 0

#: 2d-sit-to-stand is left out: its paper-method solve fails (see paper_results/2d_sit_to_stand)
CASES = ("2d-flexing", "2d-reach-wall")


def configurations(quick: bool) -> list[dict[str, Any]]:
    """The constraint settings compared (overrides of the scenario's ``constraints``)."""
    if quick:
        return [{"method": "taylor", "order": 4, "intervals_per_span": 1},
                {"method": "grid", "grid_samples": 13, "intervals_per_span": 1}]
    return [
        {"method": "taylor", "order": 4, "intervals_per_span": 2},
        {"method": "taylor", "order": 3, "intervals_per_span": 2},
        {"method": "taylor", "order": 5, "intervals_per_span": 2},
        {"method": "taylor", "order": 4, "intervals_per_span": 1},
        {"method": "grid", "grid_samples": 13},
        {"method": "grid", "grid_samples": 49},
        {"method": "chebyshev", "order": 4, "intervals_per_span": 2},
        {"method": "taylor_model", "order": 4, "intervals_per_span": 2},
    ]


def run(ctx) -> dict:
    """Solve every case with every configuration, verify, write the table and figure."""
    cases = ("2d-flexing",) if ctx.quick else CASES
    confs = configurations(ctx.quick)
    ctx.config.update({"cases": list(cases), "configurations": confs})
    rows = []
    jobs = [(c, k) for c in cases for k in confs]
    for case, conf in progress(jobs, desc="motion-2d", enabled=ctx.show_progress):
        sc = case_scenario(case, ctx.quick).with_overrides(constraints=conf)
        extra = "_".join(f"{k}{v}" for k, v in conf.items() if k != "method")
        tag = f"{case}_{conf['method']}_{extra}"
        r = pipeline.run_scenario(sc, out_dir=ctx.results_dir / "trajectories" / tag,
                                  seed=ctx.seed)
        row = r.row()
        row["verify_time_s"] = r.verify_time
        rows.append(row)
    df = pd.DataFrame(rows)
    note = ("One row per (scenario, constraint method, parameters). Violations are maxima "
            "over dense 1 kHz Pinocchio sampling with the closed-form forces (0 = "
            "satisfied); certificate is repro.bounds.certify of the torque limits on "
            "the final motion; drift [m] the largest distance of an active contact point "
            "from its target; dynamic_ratio = peak ‖(dL_G/dt, m a_G)‖/(m g). Rows with "
            "success = False are FAILED solves (status given): not results. Solve times on "
            "this machine (2 cores shared), IPOPT + MUMPS.")
    write_table(df, ctx.results_dir / "results.csv",
                "motion-2d: constraint methods on the 2D cases, verified", note)
    _figure(df, ctx)
    summ: dict[str, Any] = {}
    for case in cases:
        d = df[df["scenario"] == case]
        ok = d[d["success"]]
        summ[case] = {
            "solved": int(len(ok)), "runs": int(len(d)),
            "grid_torque_violation_max": float(ok[ok["constraint_method"] == "grid"]
                                               ["viol_torque_Nm"].max())
            if (ok["constraint_method"] == "grid").any() else None,
            "taylor_torque_violation_max": float(ok[ok["constraint_method"] == "taylor"]
                                                 ["viol_torque_Nm"].max())
            if (ok["constraint_method"] == "taylor").any() else None,
            "taylor_model_certified": [c for c in ok[ok["constraint_method"] ==
                                                     "taylor_model"]["certificate"]],
            "solve_time_taylor4_s": float(d[(d["constraint_method"] == "taylor") &
                                            (d["parameters"].str.startswith("order=4"))]
                                          ["solve_time_s"].iloc[0])
            if (d["constraint_method"] == "taylor").any() else None,
        }
    return summ


def _label(case: str, method: str, params: str) -> str:
    short = params.replace("order=", "o").replace(",intervals=", " N=").replace(
        "samples=", "S=")
    return f"{case.replace('2d-', '')} {method} {short}"


def _figure(df: pd.DataFrame, ctx) -> None:
    """One row per (case, method, parameters): verified violations and solve time.

    Horizontal bars with their values: verified torque and friction violations
    (symlog: 0 reads "0", nothing is cut) and solve time.
    Colours: the method (legend inside the first panel; the same colours in every figure);
    hatched: a failed solve.
    """
    cases = list(dict.fromkeys(df["scenario"]))
    n = len(df)
    y = np.arange(n)
    ok = df["success"].astype(bool).to_numpy()
    colors = [method_color(m) for m in df["constraint_method"]]
    fig, axes = plt.subplots(1, 3, figsize=(WIDTH, 1.6 + 0.22 * n), sharey=True)
    for ax, (col, lab, log, fmt) in zip(axes, (
            ("viol_torque_Nm", "torque violation [N·m]\n(verified, 1 kHz)", True, "auto"),
            ("viol_friction_N", "friction violation [N]\n(verified, 1 kHz)", True, "auto"),
            ("solve_time_s", "solve time [s]", False, ".1f")), strict=True):
        value_barh(ax, y, df[col], colors, fmt, failed=~ok, log=log)
        ax.set_title(lab)
    axes[0].set_yticks(y)
    axes[0].set_yticklabels([_label(c, m, p) for c, m, p in
                             zip(df["scenario"], df["constraint_method"], df["parameters"],
                                 strict=True)], fontsize=6.5)
    axes[0].set_ylim(n - 0.5 + 1.6, -0.5)      # inverted; the bottom rows hold the legend
    for i, s in enumerate(ok):
        if not s:
            axes[-1].text(axes[-1].get_xlim()[1], i, "FAILED ", va="center", ha="right",
                          color=LIMIT_COLOR, fontsize=6.5)
    method_legend(axes[-1], df["constraint_method"], loc="lower right", ncols=2,
                  handlelength=1.0, columnspacing=0.8)
    fig.suptitle("motion-2d: " + ", ".join(cases) + " — every solution verified at 1 kHz")
    fig.tight_layout()
    savefig(fig, ctx.figure("motion_2d_comparison.png"))
