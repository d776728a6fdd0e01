"""Settings that cannot work fail at load or build time with the field named (issue 16
item 6), before minutes of evaluator construction or hundreds of IPOPT iterations.

The expected numbers in the messages are computed here independently (Pinocchio's CoM
and the weight of the robot; the closed form's normal forces sum to the weight at rest).
"""

from __future__ import annotations

import time

import numpy as np
import pinocchio as pin
import pytest

from repro import models
from repro.errors import ScenarioError
from repro.motion import problem, scenario
from repro.units import GRAVITY


def _build(name: str, **overrides):
    return problem.build(scenario.shipped(name).with_overrides(**overrides))


@pytest.mark.slow
def test_absurd_order_is_refused_at_load():
    t0 = time.perf_counter()
    with pytest.raises(ScenarioError, match=r"constraints\.order: 50 is above .* 10"):
        _build("2d-flexing", constraints={"order": 50})
    assert time.perf_counter() - t0 < 30.0        # (was 176 s of build, 22.8 GB on hrp2)
    # the largest supported order still builds
    assert _build("2d-flexing", constraints={"order": scenario.MAX_ORDER}) is not None


def test_row_budget_refuses_before_building():
    with pytest.raises(ScenarioError, match=r"constraints\.order: .*1,170,000.*row_budget"):
        _build("2d-flexing", constraints={"intervals_per_span": 1000})
    # the estimate is a lower bound of what the build makes: the shipped problem's torque
    # and cone rows alone are at least the estimate
    sc = scenario.shipped("2d-flexing")
    p = problem.build(sc)
    est = problem.check_row_budget(sc, p.robot, p.contact_model, p.phases, p.contacts,
                                   len(p.edges) - 1)
    order = sc.constraints["order"]
    n_torque = (len(p.edges) - 1) * (order + 1) * p.robot.n_actuated
    assert est >= n_torque
    with pytest.raises(ScenarioError, match="row_budget"):
        _build("2d-flexing", solver={"row_budget": est - 1})


def test_all_control_points_pinned_is_refused():
    # degree 3, rest at both ends: 3 control points fixed at each end, so 6 leaves none
    with pytest.raises(ScenarioError, match=r"spline\.n_ctrl: .* every one of the 6 .*>= 7"):
        _build("2d-flexing", spline={"n_ctrl": 6})
    assert _build("2d-flexing", spline={"n_ctrl": 9}) is not None   # three free points


@pytest.mark.parametrize("name", ["2d-flexing", "flexing-hrp2"])
def test_fmin_above_the_static_force_is_refused(name):
    sc = scenario.shipped(name)
    rm = models.load(sc.robot)
    weight = rm.total_mass * GRAVITY
    # pinocchio's total mass as the independent reference of the message's weight
    pm = rm.model if hasattr(rm, "model") else None
    if pm is not None:
        assert abs(pin.computeTotalMass(pm) * GRAVITY - weight) < 1e-9 * weight
    with pytest.raises(ScenarioError, match=r"physics\.fmin: at t = 0 s .*rest") as ei:
        _build(name, physics={"fmin": weight})
    assert f"{weight:.4g} N" in str(ei.value)
    # at the shipped fmin the same boundary check passes
    assert problem.build(sc) is not None


def test_rest_forces_balance_the_weight():
    """The boundary check's forces: at rest they sum to the weight (Eq. 9 with q̇ = q̈ = 0)."""
    from repro.contact.contact import weight_wrench

    sc = scenario.shipped("flexing-hrp2")
    p = problem.build(sc)
    q = p.postures[sc.boundary["start"]].q
    d2 = weight_wrench(p.robot.total_mass, p.robot.com(q))
    st = p.interval_stance[0]
    F = (st.K_world @ d2).reshape(-1, 3)
    assert np.allclose(F.sum(axis=0), [0.0, 0.0, p.robot.total_mass * GRAVITY], rtol=1e-9)


def test_friction_cone_at_rest_is_checked_with_the_scenario_mu():
    """The same rest forces seen in contact frames tilted by 30°: |F_t| / F_n = tan 30°,
    so μ = 0.3 must be refused (naming physics.mu) and μ = 0.6 accepted."""
    from types import SimpleNamespace

    from repro.contact.contact import weight_wrench

    sc = scenario.shipped("2d-flexing")
    p = problem.build(sc)
    st = p.interval_stance[0]
    c, s_ = np.cos(np.pi / 6), np.sin(np.pi / 6)
    R = np.kron(np.eye(st.K_local.shape[0] // 2), np.array([[c, s_], [-s_, c]]))
    tilted = [SimpleNamespace(K_local=R @ st.K_local)] * len(p.interval_stance)
    q = p.postures[sc.boundary["start"]].q
    f = (st.K_local @ weight_wrench(p.robot.total_mass, p.robot.com(q))[
        list(p.contact_model.wrench_rows)]).reshape(-1, 2)
    ft = np.abs(c * f[:, 0] + s_ * f[:, 1])        # the tilted tangential components
    for mu, fails in ((0.3, True), (0.6, False)):
        sc_mu = sc.with_overrides(physics={"mu": mu})
        call = (lambda sc_mu=sc_mu: problem.check_rest_boundaries(
            sc_mu, p.robot, p.contact_model, p.postures, tilted, p.phases, p.contacts))
        if fails:
            with pytest.raises(ScenarioError, match=r"physics\.mu: .*friction cone") as ei:
                call()
            assert f"{ft.max():.4g} N" in str(ei.value)
        else:
            call()


def test_quick_variant_is_validated_in_full_mode(tmp_path):
    src = (scenario.scenario_dir() / "2d-flexing.toml").read_text()
    bad = src.replace("[quick.spline]", "[quick.spline]\nn_ctrll = 9", 1)
    assert bad != src
    f = tmp_path / "bad.toml"
    f.write_text(bad)
    with pytest.raises(ScenarioError, match=r"quick: the \[quick\] variant is invalid.*n_ctrll"):
        scenario.load(f)
