"""QP (linearised cones) and SOCP (exact cones) contact forces against each other."""

import numpy as np
import pytest

from repro.contact import (
    ContactQP,
    ContactSOCP,
    available_qp_solvers,
    available_socp_solvers,
    closed_form,
    cone_violation,
    in_pyramid,
    solve_qp,
    solve_socp,
)
from repro.contact.stances import rectangle_contacts
from repro.errors import InfeasibleContactError, InputError, NotFoundError
from tests.helpers.contact_fixtures import MASS, double_support, flexing, static_wrench

QP = [s for s in available_qp_solvers() if s != "highs"]
SOCP = available_socp_solvers()
#: relative agreement expected from each backend (first-order methods are looser)
TOL = {"osqp": 1e-6, "scs": 1e-5}


def _pushing_wrench():
    """Weight ahead of the feet plus a 150 N oblique push: the closed form leaves the cones."""
    d2 = static_wrench(com=(0.20, 0.0, 0.75))
    push = 150.0 * np.array([np.cos(0.4), np.sin(0.4), 0.0])
    d2[3:] += push
    d2[:3] += np.cross([0.20, 0.0, 0.75], push)
    return d2


def test_backends_include_the_required_ones():
    for s in ("proxqp", "osqp", "daqp", "clarabel", "quadprog"):
        assert s in QP
    assert "clarabel-native" in SOCP and "clarabel" in SOCP


@pytest.mark.parametrize("solver", QP)
def test_qp_equals_closed_form_when_no_cone_is_active(solver):
    cs = double_support(mu=0.8)
    d2 = static_wrench(com=(0.06, 0.01, 0.7))
    F = closed_form(cs, d2)
    assert cone_violation(F, 0.8) == 0 and F[:, 2].min() > 20.0     # strictly inside
    sol = solve_qp(cs, d2, solver=solver)
    tol = TOL.get(solver, 1e-8)
    assert np.abs(sol.forces - F).max() <= tol * np.abs(F).max()
    assert sol.newton_euler_residual <= max(tol, 1e-9) * np.linalg.norm(d2)


@pytest.mark.parametrize("solver", QP)
def test_qp_satisfies_active_cones_and_backends_agree(solver):
    mu = 0.5
    cs = flexing(mu=mu, beta_hands=2.0, alpha=2.0)
    d2 = _pushing_wrench()
    assert cone_violation(closed_form(cs, d2), mu) > 1.0              # cones matter here
    ref = solve_qp(cs, d2, solver="quadprog")                          # exact active set
    sol = solve_qp(cs, d2, solver=solver)
    tol = TOL.get(solver, 1e-8)
    scale = np.abs(ref.forces).max()
    assert np.abs(sol.forces - ref.forces).max() <= tol * 10 * scale
    assert sol.newton_euler_residual <= max(tol, 1e-9) * np.linalg.norm(d2)
    assert in_pyramid(sol.forces, mu, 4, inner=True, tol=tol * scale).all()
    assert sol.cone_violation <= tol * scale                           # inner ⊂ exact cone
    assert sol.found and sol.solve_time > 0 and sol.solver == solver


@pytest.mark.parametrize("solver", SOCP)
def test_socp_exact_cone_is_bracketed_by_the_pyramids(solver):
    mu = 0.3
    cs = flexing(mu=mu, beta_hands=2.0, alpha=2.0, tilt=0.2)
    d2 = _pushing_wrench()
    s = solve_socp(cs, d2, solver=solver)
    tol = TOL.get(solver, 1e-8)
    scale = np.abs(s.forces).max()
    assert s.cone_violation <= tol * scale
    assert s.newton_euler_residual <= max(tol, 1e-9) * np.linalg.norm(d2)
    inner = solve_qp(cs, d2, solver="quadprog", facets=8, inner=True)
    outer = solve_qp(cs, d2, solver="quadprog", facets=8, inner=False)
    # feasible sets: inner pyramid ⊂ cone ⊂ outer pyramid
    assert outer.objective <= s.objective * (1 + tol) and s.objective <= inner.objective * (1 + tol)
    assert outer.objective < inner.objective
    fine = solve_qp(cs, d2, solver="quadprog", facets=64, inner=True)
    assert abs(fine.objective - s.objective) <= 2e-3 * s.objective
    ref = solve_socp(cs, d2, solver="clarabel-native")
    assert np.abs(s.forces - ref.forces).max() <= tol * 10 * scale


def test_fmin_and_warm_start_along_a_trajectory():
    cs = flexing(mu=0.5)
    qp = ContactQP(cs, solver="proxqp-native", fmin=5.0)
    cold = ContactQP(cs, solver="daqp", fmin=5.0)
    for k in range(30):
        d2 = static_wrench(com=(0.05 + 0.01 * k, 0.0, 0.75))
        a, b = qp.solve(d2), cold.solve(d2, warm_start=False)
        assert a.forces[:, 2].min() >= 5.0 - 1e-7
        assert np.abs(a.forces - b.forces).max() <= 1e-7 * np.abs(b.forces).max()
    assert qp.build_time > 0 and a.build_time == qp.build_time
    # the SOCP object updates its right-hand side between solves: same as fresh solves
    socp = ContactSOCP(cs, fmin=5.0)
    for k in range(0, 30, 6):
        d2 = static_wrench(com=(0.05 + 0.01 * k, 0.0, 0.75))
        a, b = socp.solve(d2), solve_socp(cs, d2, fmin=5.0)
        assert np.abs(a.forces - b.forces).max() <= 1e-7 * np.abs(b.forces).max()


def test_infeasible_wrench_raises_with_status():
    foot = rectangle_contacts([0.0, 0.0, 0.0], mu=0.5)
    d2 = static_wrench(com=(0.30, 0.0, 0.7))       # CoM 0.19 m ahead of the sole's toe
    with pytest.raises(InfeasibleContactError) as e:
        solve_socp(foot, d2)
    assert e.value.status and "Infeasible" in e.value.status
    for solver in ("quadprog", "proxqp", "proxqp-native", "daqp"):
        with pytest.raises(InfeasibleContactError) as e:
            solve_qp(foot, d2, solver=solver)
        assert e.value.status
    with pytest.raises(InfeasibleContactError):
        solve_socp(foot, d2, solver="clarabel")
    # a lateral push beyond friction: infeasible even with the CoM above the foot
    d2 = static_wrench(com=(0.0, 0.0, 0.7))
    d2[3] += 0.9 * MASS * 9.81
    with pytest.raises(InfeasibleContactError):
        solve_socp(foot, d2)


def test_unknown_solver_and_bad_options_raise():
    cs = double_support()
    with pytest.raises(NotFoundError) as e:
        solve_qp(cs, static_wrench(), solver="gurobo")
    assert "proxqp" in str(e.value) and "pip install" in str(e.value)
    with pytest.raises(NotFoundError):
        solve_socp(cs, static_wrench(), solver="mosec")
    with pytest.raises(InputError):
        solve_qp(cs, static_wrench(), cone="sphere")
    with pytest.raises(InputError):
        solve_qp(cs, static_wrench(), facets=2)
    with pytest.raises(InputError):
        solve_qp(cs, static_wrench(), fmin=-1.0)
    with pytest.raises(InputError):
        ContactQP(cs).solve(np.full(6, np.nan))
    with pytest.raises(InputError):
        ContactQP(cs).solve(static_wrench(), initvals=np.zeros((3, 3)))


def test_unilaterality_only_qp_and_planar_qp():
    from repro.contact import Contact2D, closed_form_2d
    from repro.contact.planar import solve_qp_2d
    cs = double_support(mu=0.5)
    d2 = static_wrench(com=(0.06, 0.01, 0.7))
    sol = solve_qp(cs, d2, solver="quadprog", cone="none")
    assert np.abs(sol.forces - closed_form(cs, d2)).max() < 1e-8 * np.abs(sol.forces).max()
    # planar: exact (linear) cone; compare with scipy's SLSQP on the same problem
    import scipy.optimize
    pc = [Contact2D.from_normal([-0.06, 0.0], [0, 1], 0.3),
          Contact2D.from_normal([0.16, 0.0], [0, 1], 0.3),
          Contact2D.from_normal([0.45, 0.6], [0, 1], 0.3, beta=2.0)]
    d = np.array([30.0, 150.0, -569.0])
    F = closed_form_2d(pc, d)
    assert np.any(np.abs(F[:, 0]) > 0.3 * F[:, 1] + 1.0)            # closed form slides
    q = solve_qp_2d(pc, d)
    assert q.cone_violation < 1e-9 and q.newton_euler_residual < 1e-9 * np.linalg.norm(d)
    from repro.contact.planar import grasp_matrix_2d
    G = grasp_matrix_2d(pc)
    w = np.array([1, 1, 1, 1, 2, 2.0])
    cons = [{"type": "eq", "fun": lambda f: G @ f + d}] + [
        {"type": "ineq", "fun": lambda f, i=i: 0.3 * f[2 * i + 1] - abs(f[2 * i])}
        for i in range(3)]
    r = scipy.optimize.minimize(lambda f: 0.5 * np.sum(w * f ** 2), F.ravel(), method="SLSQP",
                                constraints=cons, options={"ftol": 1e-12, "maxiter": 500})
    assert abs(q.objective - r.fun) <= 1e-6 * r.fun
    assert np.abs(q.forces.ravel() - r.x).max() < 1e-3 * np.abs(r.x).max()
    assert np.abs(solve_qp_2d(pc, d, solver="proxqp").forces - q.forces).max() < 1e-6 * 600
