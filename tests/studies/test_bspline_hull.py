"""The bspline-hull experiment: its problem, its variants and a quick run."""

import json

import numpy as np
import pandas as pd
import pytest

from repro import studies
from repro.errors import InputError, NotFoundError
from repro.studies import bspline_hull as bh


@pytest.fixture(scope="module")
def problem():
    return bh.default_problem()


def dense_violation(problem, x, r, n=20001):
    s = problem.spline
    t = np.union1d(np.linspace(0, s.duration, n), s.breakpoints)
    v = s.evaluate(x.reshape(s.n_ctrl, problem.dim), t, r)
    lo, hi = (problem.q_lower, problem.q_upper) if r == 0 else (-problem.v_max, problem.v_max)
    return max(0.0, float(np.max(v - hi)), float(np.max(lo - v)))


def test_cost_matrix_is_the_integral_of_squared_acceleration(problem):
    rng = np.random.default_rng(0)
    s = problem.spline
    x = rng.normal(size=problem.n_var)
    t = np.linspace(0, s.duration, 40001)
    acc = s.evaluate(x.reshape(s.n_ctrl, problem.dim), t, 2)
    trapz = np.trapezoid((acc ** 2).sum(axis=1), t)
    assert problem.objective(x) == pytest.approx(trapz, rel=1e-6)


def test_unconstrained_motion_violates_both_limits(problem):
    """The via points must push the motion against the limits, else nothing is tested."""
    A, b = problem.equalities()
    H = problem.cost_matrix()
    n = problem.n_var
    kkt = np.block([[H, A.T], [A, np.zeros((A.shape[0], A.shape[0]))]])
    x = np.linalg.solve(kkt, np.concatenate([np.zeros(n), b]))[:n]
    vp, vv = problem.violations(x.reshape(problem.spline.n_ctrl, problem.dim))
    assert vp > 0.02 and vv > 0.02


def test_sampled_baseline_violates_hull_does_not(problem):
    hull = bh.solve_variant(problem, "hull", 0, repeats=1)
    s5 = bh.solve_variant(problem, "sampled", 5, repeats=1)
    assert hull.found and s5.found
    # exact violation (critical points) agrees with an independent dense sampling
    for res in (hull, s5):
        for r, v in ((0, res.viol_pos), (1, res.viol_vel)):
            d = dense_violation(problem, res.x, r)
            assert d <= v + 1e-12 and v - d < 1e-6
    assert s5.viol_pos > 1e-3 and s5.viol_vel > 1e-3
    assert hull.viol_pos <= 1e-9 and hull.viol_vel <= 1e-9
    # the equality constraints hold for both
    A, b = problem.equalities()
    np.testing.assert_allclose(A @ hull.x, b, atol=1e-8)
    np.testing.assert_allclose(A @ s5.x, b, atol=1e-8)


def test_second_solver_agrees_on_the_hull_qp(problem):
    a = bh.solve_variant(problem, "hull", 1, solver="proxqp", repeats=1)
    b = bh.solve_variant(problem, "hull", 1, solver="clarabel", repeats=1)
    assert a.found and b.found
    assert a.objective == pytest.approx(b.objective, rel=1e-7)
    np.testing.assert_allclose(a.x, b.x, atol=1e-5)
    # quadprog needs a positive definite cost; ∫ q̈² is only semi-definite: reported failed
    c = bh.solve_variant(problem, "hull", 0, solver="quadprog", repeats=1)
    assert not c.found and c.status.startswith("failed (")


def test_variant_arguments_are_checked(problem):
    with pytest.raises(NotFoundError, match="sampled"):
        problem.limit_rows("grid", 3)
    with pytest.raises(InputError, match="N >= 2"):
        problem.limit_rows("sampled", 1)
    with pytest.raises(NotFoundError, match="proxqp"):
        bh.solve_variant(problem, "hull", 0, solver="no-such-solver")


def test_failed_qp_is_reported_as_failed():
    p = bh.default_problem()
    p.v_max = np.full(3, 0.5)       # the via points cannot be reached at 0.5 rad/s
    res = bh.solve_variant(p, "hull", 0, repeats=1)
    assert not res.found and res.status == "failed" and np.isnan(res.objective)


@pytest.mark.slow
def test_quick_run_writes_tables_figures_and_real_numbers(tmp_path):
    summary = studies.run("bspline-hull", out=tmp_path, quick=True)
    res_dir = tmp_path / "paper_results" / "bspline_hull_quick"
    df = pd.read_csv(res_dir / "results.csv")
    assert (res_dir / "results.md").exists()
    rows = df.set_index("variant")
    want = {"hull", "hull-refined-1", "hull-refined-3", "sampled-5", "sampled-200"}
    assert want <= set(rows.index)
    hulls = rows[rows.family == "hull"]
    assert (hulls.status == "optimal").all()
    assert (hulls.max_pos_violation_rad <= 1e-9).all()
    assert (hulls.max_vel_violation_rad_s <= 1e-9).all()
    assert rows.loc["sampled-5", "max_pos_violation_rad"] > 1e-3
    assert rows.loc["sampled-5", "max_vel_violation_rad_s"] > 1e-3
    # nested feasible sets: hull ⊂ refined-1 ⊂ refined-2 ⊂ refined-3, and every hull
    # variant is feasible for the sampled problems -> ordered objectives
    obj = rows.objective_rad2_s3
    tol = 1e-7 * obj["hull"]
    assert obj["hull"] >= obj["hull-refined-1"] - tol >= obj["hull-refined-2"] - 2 * tol
    assert obj["hull-refined-3"] >= obj["sampled-200"] - tol
    assert rows.loc["hull", "objective_ratio_to_densest_sampling"] > 1.0
    assert (df.solve_time_s > 0).all() and (df.build_time_s > 0).all()
    # refinement study: quadratic gap decay, hull always contains the exact range
    gap = pd.read_csv(res_dir / "refinement.csv")
    assert (gap.min_gap >= -1e-9).all()
    for key, slope in summary["hull_gap_slopes"].items():
        assert 1.8 < slope < 2.2, key
    # fewer control points: the hull's conservativeness makes the QP infeasible at
    # n_ctrl = 14 although the refined hull finds a limit-respecting motion
    sweep = pd.read_csv(res_dir / "n_ctrl_sweep.csv").set_index(["n_ctrl", "variant"])
    assert sweep.loc[(14, "hull"), "status"] == "failed"
    assert sweep.loc[(14, "hull"), "second_solver_check"].startswith("clarabel: failed too")
    assert "Infeasible" in sweep.loc[(14, "hull"), "second_solver_check"]
    assert sweep.loc[(14, "hull-refined-3"), "status"] == "optimal"
    assert sweep.loc[(14, "hull-refined-3"), "max_vel_violation_rad_s"] <= 1e-9
    assert 14 in summary["n_ctrl_hull_failed_refined3_solved"]
    rec = json.loads((res_dir / "run.json").read_text())
    assert rec["config"]["solver"] == "proxqp" and rec["config"]["quick"] is True
    assert rec["extra"]["hull_gap_slopes"] == summary["hull_gap_slopes"]
    for name in ("trajectory", "violation", "refinement"):
        png = tmp_path / "figures" / f"bspline_hull_{name}_quick.png"
        assert png.stat().st_size > 10_000
