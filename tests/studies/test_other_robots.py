"""The other-robots study (issue 18): quick run (``go2-step``, coarse spline), its table,
trajectory, figure, and the report block built from them.

References: the saved trajectory re-verified from the file by
:func:`repro.verification.verify.verify` (independent of the solve) gives the table's
verified numbers; the verdict column follows the rule stated in the module (recomputed
here from the re-verification and ``TOLERANCES``); the report's lines carry the table's
statuses and say "verified" only for rows whose verdict is ``pass``.
"""

from __future__ import annotations

import shutil

import numpy as np
import pandas as pd
import pytest

from repro import trajectory
from repro.app import report
from repro.studies import RunContext, other_robots
from repro.verification import verify


@pytest.fixture(scope="module")
def quick_run(tmp_path_factory):
    root = tmp_path_factory.mktemp("other_robots")
    ctx = RunContext("other-robots", root / "paper_results" / "other_robots_quick",
                     root / "figures", quick=True)
    ctx.results_dir.mkdir(parents=True)
    ctx.figures_dir.mkdir(parents=True)
    summary = other_robots.run(ctx)
    return root, ctx, summary


@pytest.mark.slow
def test_quick_run_table_and_files(quick_run):
    root, ctx, summary = quick_run
    df = pd.read_csv(ctx.results_dir / "results.csv")
    assert list(df.scenario) == [c for c, _ in other_robots.QUICK_CASES]
    for col in ("status", "status_class", "verdict", "iterations", "cost", "viol_torque_Nm",
                "drift_m", "certificate"):
        assert col in df.columns
    assert (ctx.results_dir / "results.md").is_file()
    assert ctx.figure("other_robots_joints.png").is_file()
    assert summary["rows"] == len(df)
    for row in df.itertuples():
        tr = trajectory.load(ctx.results_dir / row.scenario / "trajectory.json")
        assert tr.robot == row.robot
        v = verify.verify(tr)
        assert np.isclose(v.max_violation["torque"], row.viol_torque_Nm, rtol=1e-6, atol=1e-9)
        assert np.isclose(v.margins["drift"], row.drift_m, rtol=1e-6, atol=1e-12)
        own = getattr(v, "verdict", None)
        if isinstance(own, str):  # the verification's one verdict, recomputed from the file
            assert row.verdict == own
        else:  # the study's fallback rule (module docstring)
            within = all(val <= verify.TOLERANCES.get(k, 0.0)
                         for k, val in v.max_violation.items())
            expect = "pass" if (bool(row.success) and within
                                and str(row.certificate) != "violated") else "fail"
            assert row.verdict == expect, row.verdict
        assert bool(row.success) == (row.status_class in ("succeeded", "acceptable"))


@pytest.mark.slow
def test_report_block_follows_the_table(quick_run, tmp_path):
    _, ctx, _ = quick_run
    pr = tmp_path / "paper_results"
    shutil.copytree(ctx.results_dir, pr / "other_robots")
    (tmp_path / "figures").mkdir()
    text, _ = report.build(tmp_path)
    block = text.split("## Beyond the paper: other robots", 1)[1].split("\n## ", 1)[0]
    df = pd.read_csv(pr / "other_robots" / "results.csv")
    for row in df.itertuples():
        line = next(ln for ln in block.splitlines() if ln.startswith(f"- {row.scenario} "))
        assert row.status in line
        assert ("**verified**" in line) == (row.verdict == "pass")
    # a failing verdict is never called verified
    df["verdict"] = "fail"
    df["failing"] = "drift 1 > 0.0001"
    df.to_csv(pr / "other_robots" / "results.csv", index=False)
    text, _ = report.build(tmp_path)
    block = text.split("## Beyond the paper: other robots", 1)[1].split("\n## ", 1)[0]
    assert "**verified**" not in block and "**not verified** (verdict fail (drift" in block
    assert f"0 of {len(df)} motions pass" in block
