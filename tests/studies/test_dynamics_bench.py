"""Quick run of the bench-dynamics experiment into a temporary directory."""

from __future__ import annotations

import json

import pandas as pd
import pytest

from repro import studies

pytestmark = pytest.mark.slow  # every test here runs an experiment's quick run


def test_bench_dynamics_quick(tmp_path):
    summary = studies.run("bench-dynamics", out=tmp_path, quick=True)
    res = tmp_path / "paper_results" / "bench_dynamics_quick"
    df = pd.read_csv(res / "results.csv")
    assert (res / "results.md").exists() and (res / "run.json").exists()
    assert (tmp_path / "figures" / "bench_dynamics_times_quick.png").exists()
    run = json.loads((res / "run.json").read_text())
    assert run["config"]["robot"] == "hrp2"
    # the generic RNEA equals Pinocchio's
    err = df[(df.section == "rnea") & (df.metric == "max abs(tau - pin.rnea)")].value
    assert len(err) == 1 and float(err.iloc[0]) < 1e-9
    # CasADi jets and numpy jets agree to rounding
    assert summary["casadi_vs_numpy_rel"] < 1e-12
    # at equal order, Chebyshev interpolation is more accurate than the Taylor expansion
    assert 0 < summary["chebyshev_rel_error"] < summary["taylor_rel_error"]
    # every path produced timings and a Jacobian of the documented shape
    jac = df[(df.section == "paths") & (df.metric == "values + Jacobian")]
    assert set(jac.path) == {"chebyshev", "chebyshev + contacts", "casadi-symbolic-serial"}
    assert (jac.value > 0).all()
    # rows: 10 intervals x 4 coefficients x 36 outputs; columns: 8 control points x 36
    assert all("[1440, 288]" in n for n in jac.note)
    assert summary["chebyshev_peak_mb"] > 50
    # the jet graphs (section jets): the same numbers as today's CasADi path, in every
    # backend; curvature and the kinematic Taylor rows measured
    assert summary["jets_hrp2_2d_rel_diff"] < 1e-12
    jets = df[df.section == "jets"]
    assert {"today (casadi vm)", "jets (vm)", "compiled (cold)", "compiled (warm)"} <= set(
        jets.path)
    diff = jets[jets.metric.str.startswith("max relative difference")].value
    assert len(diff) >= 2 and (diff < 1e-12).all()
    curv = df[(df.section == "curvature") & (df.metric == "SX operations")]
    assert set(curv.path) == {"torque curvature (chebyshev)", "torque curvature (taylor)"}
    kin = df[df.section == "kinematics"]
    assert {"pose (18 rows)", "distances (10 rows)"} <= set(kin.path)
