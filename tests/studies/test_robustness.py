"""The robustness study's grid (repro.studies.robustness): the perturbations change what
they name and nothing else, the slowed scenario scales every time, the pass rule uses
the suite's tolerances, and the summary counts the success rate on the independently
feasible variants only."""

from __future__ import annotations

import math

import pandas as pd
import pytest

from repro.motion import scenario
from repro.studies import robustness as rb


def test_grid_is_the_issue_grid():
    cs = rb.cases(False)
    assert {c["case"] for c in cs} == set(rb.CASES_2D)
    per = len(cs) // len(rb.CASES_2D)
    assert per == 1 + 6 + 6 + 5 + 4
    assert rb.FACTORS["height"] == [-0.15, -0.10, -0.05, 0.05, 0.10, 0.15]
    assert len(rb.cases(True)) == 3


@pytest.mark.parametrize("case", rb.CASES_2D)
def test_obstacle_perturbation_moves_only_its_parameter(case):
    keys, hname, dname = rb.CASES[case]
    base = rb.variant(case, "base", 0.0)
    for factor, par in (("height", hname), ("distance", dname)):
        v = rb.variant(case, factor, 0.10)
        for k in keys:
            b = base.postures[k].params[par]
            assert math.isclose(v.postures[k].params[par], b + 0.10)
        assert v.duration == base.duration and v.physics == base.physics
    assert base.constraints["method"] == "taylor"


def test_duration_scales_every_time_and_mu_only_mu():
    base = rb.variant("2d-sit-to-stand", "base", 0.0)
    v = rb.variant("2d-sit-to-stand", "duration", 1.5)
    assert math.isclose(v.duration, 1.5 * base.duration)
    for a, b in zip(v.phases, base.phases, strict=True):
        assert math.isclose(a.start, 1.5 * b.start) and math.isclose(a.end, 1.5 * b.end)
    for k in base.postures:
        assert math.isclose(v.postures[k].time, 1.5 * base.postures[k].time)
    for k in base.contacts:
        assert math.isclose(v.contacts[k].ramp, 1.5 * base.contacts[k].ramp)
    m = rb.variant("2d-flexing", "mu", 0.6)
    sc = scenario.shipped("2d-flexing", quick=True)
    assert m.physics["mu"] == 0.6 and m.duration == sc.duration


def test_pass_rule_and_summary():
    good = {"success": True, "verdict": "pass", "drift_m": 5e-5}
    assert rb._passes(good)
    assert not rb._passes({**good, "verdict": "fail: drift"})
    assert not rb._passes({**good, "verdict": "fail: friction, torque"})
    assert not rb._passes({**good, "success": False})
    assert not rb._passes({"success": True})              # no verdict recorded
    df = pd.DataFrame([
        {"status": "ok", "case": "a", "factor": "mu", "value": 0.2, "feasible_lp": True,
         "passed": True, "recovered_by": "", "success": True, "diagnosis": "none"},
        {"status": "ok", "case": "a", "factor": "mu", "value": 0.4, "feasible_lp": True,
         "passed": False, "recovered_by": "", "success": False,
         "diagnosis": "infeasible"},
        {"status": "ok", "case": "a", "factor": "mu", "value": 0.6, "feasible_lp": False,
         "passed": False, "recovered_by": "", "success": False, "diagnosis": "not run"},
        {"status": "error: X", "case": "a", "factor": "mu", "value": 0.8,
         "feasible_lp": True, "passed": False, "recovered_by": "", "success": False,
         "diagnosis": ""}])
    s = rb.summarise(df)
    assert (s["variants"], s["feasible"], s["passed_feasible"]) == (3, 2, 1)
    assert s["success_rate_feasible"] == 0.5 and len(s["failures"]) == 2
    assert s["passed_by_variant"] == {"a/mu=0.2": True, "a/mu=0.4": False, "a/mu=0.6": False}
    assert s["failures_diagnosed"] is False               # the mu = 0.6 row: "not run"
