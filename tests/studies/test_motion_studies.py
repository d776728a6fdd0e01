"""The motion-2d comparison experiment, quick: taylor vs grid on the quick flexing case."""

from __future__ import annotations

import pandas as pd
import pytest

from repro import studies

pytestmark = pytest.mark.slow  # every test here runs an experiment's quick run


def test_motion_2d_quick(tmp_path):
    summary = studies.run("motion-2d", out=tmp_path, quick=True, show_progress=False)
    df = pd.read_csv(tmp_path / "paper_results" / "motion_2d_quick" / "results.csv")
    assert list(df["constraint_method"]) == ["taylor", "grid"]
    assert set(df["scenario"]) == {"2d-flexing"}
    for col in ("solve_time_s", "iterations", "cost", "viol_torque_Nm", "drift_m",
                "certificate", "dynamic_ratio", "status"):
        assert col in df.columns
    ok = df[df["success"]]
    assert len(ok) >= 1
    assert (ok["solve_time_s"] > 0).all() and (ok["cost"] > 0).all()
    assert (ok["drift_m"] > 0).all()
    tay = df[df["constraint_method"] == "taylor"].iloc[0]
    grid = df[df["constraint_method"] == "grid"].iloc[0]
    assert tay["success"] and tay["drift_m"] < 1e-2
    # the grid constrains the contacts (and torques, forces) at its 13 samples only:
    # between them its motion drifts off the contacts far more than the Taylor one
    if grid["success"]:
        assert grid["drift_m"] > 10 * tay["drift_m"]
    # failed solves are reported with their status, never silently dropped
    assert df["status"].notna().all()
    assert summary["2d-flexing"]["runs"] == 2
    assert (tmp_path / "figures" / "motion_2d_comparison_quick.png").exists()
