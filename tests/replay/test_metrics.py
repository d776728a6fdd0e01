"""Metrics on hand-made runs whose values are known by construction."""

from pathlib import Path

import numpy as np
import pytest

from repro.replay import metrics as mt
from repro.replay.plan import hold, load_plan
from repro.replay.rollout import Rollout, planned_base

ROOT = Path(__file__).resolve().parents[2]
PLAN = ROOT / "paper_results/motion_2d/trajectories/" \
    "2d-flexing_taylor_model_order4_intervals_per_span2"


@pytest.fixture(scope="module")
def plan():
    return hold(load_plan(PLAN), 0, 1.0)   # 1001 samples, feet only


def _perfect(plan) -> Rollout:
    """A run that is the plan exactly (points on their targets, plan forces)."""
    n = plan.n - 1
    bp = np.array([planned_base(plan, k + 1)[0] for k in range(n)])
    br = np.array([planned_base(plan, k + 1)[1] for k in range(n)])
    pts, frc, rat, sld = {}, {}, {}, {}
    for i, c in enumerate(plan.contacts.values()):
        pts[c.frame] = np.repeat(c.targets[None], n, axis=0)
        frc[c.frame] = plan.force_cf[1:, i].copy()
        rat[c.frame] = np.full(n, 0.1)
        sld[c.frame] = np.zeros(n)
    na = plan.robot.n_actuated
    return Rollout(t=plan.t[1:].copy(), q=plan.q[1:].copy(), v=plan.v[1:].copy(),
                   base_pos=bp, base_rot=br, com=plan.com[1:].copy(),
                   tau_cmd=plan.tau[1:].copy(), tau=plan.tau[1:].copy(),
                   saturated=np.zeros((n, na), bool), points=pts, force=frc, ratio=rat,
                   slide_speed=sld, other=np.zeros(n), steps=n)


def test_a_perfect_run_has_zero_errors(plan):
    m = mt.run_metrics(plan, _perfect(plan))
    assert m["completed"] and not m["fell"]
    for k in ("joint_rms_rad", "joint_max_rad", "base_pos_max_m", "base_rot_max_rad",
              "com_drift_max_m", "saturation_time_s", "unplanned_contact_time_s"):
        assert m[k] == pytest.approx(0.0, abs=1e-12), k
    feet = next(c for c in mt.contact_metrics(plan, _perfect(plan), 0.3)
                if c["contact"] == "feet")
    assert feet["slip_m"] == 0.0 and feet["displacement_m"] == 0.0
    assert feet["fn_err_cf_rms_N"] == pytest.approx(0.0, abs=1e-9)
    assert feet["cone_time_s"] == 0.0 and feet["ratio_max"] == pytest.approx(0.1)


def test_known_offsets(plan):
    r = _perfect(plan)
    nb = plan.robot.n_base
    r.q[:, nb:] += 0.1                       # every joint 0.1 rad off
    r.base_pos[:, 0] += 0.01                 # base 1 cm forward
    sole = plan.contacts["feet"].frame
    r.slide_speed[sole][:500] = 0.004        # 4 mm/s for 0.5 s: 2 mm of sliding
    r.points[sole][:, :, 0] += 0.003         # points 3 mm from their targets in x
    r.ratio[sole][100:300] = 0.3             # 0.2 s at the cone (mu = 0.3)
    r.force[sole][:, 2] += 10.0              # 10 N more than the closed form
    r.saturated[200:350, 0] = True           # 0.15 s of saturation of the first joint
    r.other[600:650] = 50.0                  # a body touching for 50 ms
    m = mt.run_metrics(plan, r)
    assert m["joint_rms_rad"] == pytest.approx(0.1)
    assert m["joint_max_rad"] == pytest.approx(0.1)
    assert m["base_pos_max_m"] == pytest.approx(0.01)
    assert m["base_pos_rms_m"] == pytest.approx(0.01)
    assert m["saturation_time_s"] == pytest.approx(0.15)
    assert m["saturated_joints"] == plan.robot.joint_names[0]
    assert m["unplanned_contact_time_s"] == pytest.approx(0.05)
    assert m["unplanned_max_force_N"] == pytest.approx(50.0)
    feet = next(c for c in mt.contact_metrics(plan, r, 0.3) if c["contact"] == "feet")
    assert feet["slip_m"] == pytest.approx(0.002)
    assert feet["displacement_m"] == pytest.approx(0.003)
    assert feet["cone_time_s"] == pytest.approx(0.2)
    assert feet["fn_err_cf_rms_N"] == pytest.approx(10.0)
    assert feet["fn_err_cf_max_N"] == pytest.approx(10.0)


def test_lost_and_unplanned_contact(plan):
    r = _perfect(plan)
    sole = plan.contacts["feet"].frame
    hand = plan.contacts["hands"].frame
    r.force[sole][:100] = 0.0                # feet unloaded for 0.1 s: lost
    r.force[hand][:30] = [0.0, 0.0, 20.0]    # the hand touches though not planned
    feet = next(c for c in mt.contact_metrics(plan, r, 0.3) if c["contact"] == "feet")
    assert feet["lost_time_s"] == pytest.approx(0.1)
    m = mt.run_metrics(plan, r)
    assert m["unplanned_contact_time_s"] == pytest.approx(0.03)
    assert hand in m["unplanned_bodies"]


def test_plan_metrics_of_grid_and_certified_motions():
    """The plan's own between-sample violations match the committed verification table
    (independently computed by repro.verification at commit time)."""
    import pandas as pd

    tab = pd.read_csv(ROOT / "paper_results/motion_2d/results.csv")
    for d in ("2d-flexing_grid_grid_samples13",
              "2d-flexing_taylor_model_order4_intervals_per_span2"):
        pm = mt.plan_metrics(load_plan(ROOT / "paper_results/motion_2d/trajectories" / d))
        method = d.split("_")[1]
        row = tab[(tab.scenario == "2d-flexing") & (tab.constraint_method == method)]
        if method == "grid":
            row = row[row.parameters == "samples=13"]
        assert pm["plan_friction_violation_N"] == pytest.approx(
            float(row.viol_friction_N.iloc[0]), rel=0.02, abs=1e-3)
        assert pm["plan_unilaterality_violation_N"] == pytest.approx(
            float(row.viol_unilaterality_N.iloc[0]), rel=0.02, abs=1e-3)
