"""The flexing experiment, quick (issue 9): the coarse HRP-2 scenario solves with the
paper's taylor rows, verifies, and its saved trajectory re-verifies through
`repro verify` to the same numbers."""

from __future__ import annotations

import json

import numpy as np
import pandas as pd
import pytest

from repro import studies, trajectory
from repro.app.cli import main
from repro.verification import verify

pytestmark = pytest.mark.slow  # every test here runs an experiment's quick run


@pytest.fixture(scope="module")
def quick_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("flexing")
    summary = studies.run("flexing", out=out, quick=True, show_progress=False)
    return out, summary


def test_quick_flexing_solves_and_verifies(quick_run):
    out, summary = quick_run
    d = out / "paper_results" / "flexing_quick"
    df = pd.read_csv(d / "results.csv")
    assert list(df["robot"]) == ["hrp2"] and list(df["constraint_method"]) == ["taylor"]
    for col in ("solve_time_s", "iterations", "t_function_per_iter_s",
                "t_linear_algebra_per_iter_s", "cost", "status", "viol_torque_Nm",
                "viol_friction_N", "drift_m", "certificate", "dynamic_ratio",
                "active_torque_limits", "min_distance_m", "peak_rss_mb"):
        assert col in df.columns
    row = df.iloc[0]
    assert bool(row["success"]), row["status"]
    assert summary["results"]["hrp2_taylor_coarse"]["success"]
    # independent 1 kHz verification.  The rows bound the paper's Taylor polynomial of the
    # sole frame's position (3 rows of |.| <= ε) and of its orientation error (ε / L); the
    # true residual escapes the polynomial by its approximation error e (measured here with
    # Pinocchio at the solution, repro.motion.escape), so a corner moves by at most
    # 2·sqrt(3)·(ε + e) (20 % allowed for the sampling of e)
    from repro.motion import problem, scenario
    from repro.motion.escape import pose_row_error

    sc = scenario.shipped("flexing-hrp2", quick=True)
    eps = sc.constraints["drift_tolerance"]
    tr = trajectory.load(d / "hrp2_taylor" / "trajectory.json")
    err = pose_row_error(problem.build(sc), tr.control_points)
    assert 0.0 < row["drift_m"] <= 1.2 * 2 * np.sqrt(3) * (eps + err.max_band_units)
    assert row["viol_torque_Nm"] < 1.0
    assert row["viol_position_rad"] == 0.0 and row["viol_velocity_rad_s"] == 0.0
    assert row["min_distance_m"] > -1e-3  # no self-collision beyond 1 mm
    assert row["socp_infeasible_samples"] == 0
    assert row["iterations"] > 0 and row["cost"] > 0
    for f in ("snapshots", "joints", "torques", "forces", "comparison"):
        assert (out / "figures" / f"flexing_{f}_quick.png").stat().st_size > 10_000
    # exchange method: the solves table records the collision rows of each round
    solves = pd.read_csv(d / "hrp2_taylor" / "solves.csv")
    assert (solves["collision_rows"] > 0).all()
    assert solves["violated_outside_set"].iloc[-1] == 0


def test_saved_trajectory_reverifies_to_the_same_numbers(quick_run, capsys):
    out, _ = quick_run
    d = out / "paper_results" / "flexing_quick" / "hrp2_taylor"
    tr = trajectory.load(d / "trajectory.json")
    assert tr.robot == "hrp2" and len(tr.phases) == 3
    df = pd.read_csv(out / "paper_results" / "flexing_quick" / "results.csv")
    res = verify.verify(tr, certificate=False)
    v = res.to_dict()
    # the table keeps 6 significant digits
    for key, col in (("max_violation_torque", "viol_torque_Nm"),
                     ("max_violation_friction", "viol_friction_N"), ("max_drift_m", "drift_m")):
        assert np.isclose(v[key], df[col].iloc[0], rtol=1e-5, atol=1e-12), key
    # exit code: 0 only when the motion passes (the file's own tolerances)
    assert main(["verify", str(d), "--no-certificate", "--json"]) == (0 if res.passed else 1)
    txt = capsys.readouterr().out
    rep = json.loads(txt[txt.index("{"):])
    for key in ("max_violation_torque", "max_violation_friction", "max_drift_m",
                "max_violation_unilaterality", "max_violation_collision"):
        assert rep[key] == pytest.approx(v[key], rel=1e-12, abs=1e-15), key


def test_an_interrupted_run_resumes_without_solving_again(quick_run):
    out, _ = quick_run
    d = out / "paper_results" / "flexing_quick"
    first = pd.read_csv(d / "results.csv")
    (d / "results.csv").rename(d / "results_partial.csv")  # as if interrupted
    studies.run("flexing", out=out, quick=True, show_progress=False)
    again = pd.read_csv(d / "results.csv")
    run = json.loads((d / "run.json").read_text())
    assert run["config"]["resumed"] == ["hrp2_taylor"]
    assert not (d / "results_partial.csv").exists()
    # the solve columns are the recorded ones, the verification is recomputed and agrees
    for col in ("solve_time_s", "iterations", "cost", "status"):
        assert again[col].iloc[0] == first[col].iloc[0]
    for col in ("viol_torque_Nm", "viol_friction_N", "drift_m"):
        assert np.isclose(again[col].iloc[0], first[col].iloc[0], rtol=1e-5, atol=1e-12)
