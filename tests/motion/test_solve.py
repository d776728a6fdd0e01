"""The one IPOPT driver and its outer loops (repro.motion.ipopt / solve): status classes,
timing statistics of a real IPOPT log, multi-start seeding, an infeasible problem
reported as failed, the exchange method's bookkeeping, the qp_forces solve against its
own rows and the independent balance of its forces."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

from repro.errors import ScenarioError
from repro.motion import ipopt, problem, scenario, solve
from repro.motion.transcription import Transcription


@pytest.fixture(scope="module")
def quick_problem():
    sc = scenario.shipped("2d-flexing", quick=True).with_overrides(
        constraints={"method": "chebyshev", "intervals_per_span": 1})
    return problem.build(sc)


def test_status_classes():
    assert ipopt.status_class("Solve_Succeeded") == "succeeded"
    assert ipopt.status_class("Solved_To_Acceptable_Level") == "acceptable"
    for s in ("Infeasible_Problem_Detected", "Maximum_Iterations_Exceeded", "unknown"):
        assert ipopt.status_class(s) == "failed"


def test_ipopt_timing_statistics_parse_cpu_and_wall(tmp_path):
    line = "OverallAlgorithm....................:     12.500 (sys:      0.250 wall:     20.000)"
    t = ipopt.parse_timing(line)
    assert (t["overall"], t["overall_sys"], t["overall_wall"]) == (12.5, 0.25, 20.0)
    assert ipopt.parse_timing("OverallAlgorithm....: 3.0") == {"overall": 3.0}
    x = ca.MX.sym("x", 2)
    log = tmp_path / "ipopt.log"
    s = ca.nlpsol("s", "ipopt", {"x": x, "f": (x[0] - 1) ** 2 + (x[1] - 2) ** 4},
                  {"ipopt": {"print_timing_statistics": "yes", "output_file": str(log),
                             "file_print_level": 5, "print_level": 0, "sb": "yes"},
                   "print_time": False})
    s(x0=[0.0, 0.0])
    t = ipopt.parse_timing(log.read_text())
    assert {"overall", "overall_wall", "function_evaluations", "function_evaluations_wall"} \
        <= set(t)
    assert 0.0 <= t["function_evaluations_wall"] <= t["overall_wall"] + 1e-3


@pytest.mark.slow
def test_multistart_seeds_give_different_starts_and_record_the_spread(quick_problem):
    pb = quick_problem
    tr = Transcription(pb)
    x_ref = tr.x_of(pb.x0)
    scale = 0.02
    out = {}
    for seed in (0, 1):
        sol = solve.solve(pb, seed=seed, multistart=1, multistart_scale=scale, max_iter=60)
        ms = sol.extras["multistart"]
        starts = sol.extras["multistart_starts"]
        assert ms["seed"] == seed and ms["starts"] == 2 == len(sol.multistart_costs)
        assert np.array_equal(starts[0], x_ref)
        d = starts[1] - x_ref
        assert 0.5 * scale < np.std(d) < 1.5 * scale  # σ = multistart_scale
        assert np.isclose(ms["runs"][1]["distance"], np.linalg.norm(d))
        ok = [c for c in sol.multistart_costs if np.isfinite(c)]
        assert len(ok) == ms["successful"]
        if ok:
            assert ms["cost_spread"] == pytest.approx(max(ok) - min(ok), abs=1e-9)
        out[seed] = starts[1]
    assert np.abs(out[0] - out[1]).max() > 0.01
    again = np.random.default_rng(1).normal(0.0, scale, x_ref.size)
    assert np.allclose(out[1] - x_ref, again, rtol=0, atol=1e-15)


@pytest.mark.slow
def test_infeasible_scenario_reports_failure(monkeypatch):
    """An infeasible problem (fmin = 2000 N per foot point) ends as a failed solve, not an
    exception.  The build refuses this one at its rest boundary (physics.fmin); that check
    is switched off here so that the solver meets the infeasibility."""
    sc = scenario.shipped("2d-flexing", quick=True).with_overrides(
        physics={"fmin": 2000.0}, solver={"max_iter": 150},
        constraints={"method": "chebyshev", "intervals_per_span": 1})
    with pytest.raises(ScenarioError, match=r"physics\.fmin"):
        problem.build(sc)
    monkeypatch.setattr(problem, "check_rest_boundaries", lambda *a, **k: None)
    sol = solve.solve(problem.build(sc))
    assert not sol.success and sol.status_class == "failed"
    assert sol.status in ("Infeasible_Problem_Detected", "Maximum_Iterations_Exceeded",
                          "Restoration_Failed")


@pytest.mark.slow
def test_qp_forces_solution_satisfies_its_rows_and_balances():
    """Forces as variables: the solution satisfies its balance equalities, and its forces
    balance the motion's free-dynamics wrench (independently: Pinocchio's D2 at the
    interval midpoints through the stance geometry) up to the Taylor remainder."""
    from repro import trajectory
    from repro.motion import qp_forces
    from repro.verification.forces import verify_forces

    sc = scenario.shipped("2d-flexing", quick=True).with_overrides(
        constraints={"method": "taylor", "forces": "qp_forces", "intervals_per_span": 2},
        solver={"max_iter": 200})
    pb = problem.build(sc)
    sol = solve.solve(pb)
    assert sol.success, sol.status
    assert sol.max_violation["balance"] < 1e-4
    F = qp_forces.from_solution(pb, sol)
    traj = trajectory.from_solution(pb, sol.P)
    qv = verify_forces(traj, F, certificate=False)
    d = qv.to_dict()
    # the optimiser's forces balance the true D2 up to the polynomial's remainder
    assert d["balance_force_N"] < 5.0
    assert d["max_violation_friction"] < 1.0


@pytest.mark.slow
def test_a_margin_loop_failure_is_reported_not_raised_and_not_recovered():
    # one margin round: the quick taylor_model problem needs two to certify, so the loop
    # ends not_certified; the failure is returned (no traceback) without recovery stages
    sc = scenario.shipped("2d-flexing", quick=True).with_overrides(
        constraints={"method": "taylor_model", "margin_rounds": 1})
    sol = solve.solve(problem.build(sc))
    assert not sol.success
    assert sol.extras["margin_loop"] == "not_certified"
    assert sol.extras["recovery"][0]["stage"] == "none"
    assert sol.extras["recovered_by"] is None
