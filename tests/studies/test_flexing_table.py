"""The flexing-table study (issue 18 item 3): with the robot–table distance rows the
solved quick motion keeps every kept body out of the table and verifies; without them a
body enters it.  The clearance is measured independently of the rows (exact Euclidean
box distance of the spheres at the 1 kHz verification samples)."""

from __future__ import annotations

import pandas as pd
import pytest

from repro import studies

#: The verification's tolerance of the distance families [m] (as self-collision).
TOL = 1e-6


@pytest.mark.slow
def test_rows_keep_the_bodies_out_of_the_table(tmp_path):
    summary = studies.run("flexing-table", out=tmp_path, quick=True, show_progress=False)
    ex, none = summary["exchange"], summary["none"]
    assert ex["success"], ex["status"]
    assert ex["certificate"] == "proved"
    assert ex["environment_rows_imposed"] > 0
    assert ex["min_clearance_m"] >= -TOL, ex
    assert max(ex["viol_torque_Nm"], ex["viol_friction_N"]) == 0.0
    # without the rows the motion enters the table (by more than a millimetre)
    assert none["environment_rows_imposed"] == 0
    assert none["min_clearance_m"] < -1e-3, none
    d = tmp_path / "paper_results" / "flexing_table_quick"
    pf = pd.read_csv(d / "clearance.csv")
    assert (pf["min_clearance_exchange_m"] >= -TOL).all()
    assert (pf["min_clearance_none_m"] < -1e-3).any()
