"""The infeasibility diagnosis (repro.motion.diagnosis) and the recovery stages of
repro.motion.solve: the elastic variant's rows and derivatives against finite
differences, its slacks against the physics of a problem made infeasible on purpose
(normal forces that cannot sum to the weight at rest; μ too small, re-verified by the
independent verification at the μ the diagnosis says is needed), the key-posture static
balance against an independent scipy LP, an unreachable target named with its cause, and
a run stopped early diagnosed as feasible and recovered from the elastic iterate."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.optimize import linprog

from repro import trajectory
from repro.errors import ScenarioError
from repro.motion import diagnosis, problem, scenario, solve
from repro.motion.transcription import Transcription
from repro.units import GRAVITY
from repro.verification import verify
from tests.helpers import finite_differences as fdiff


def _flexing(**tables):
    sc = scenario.shipped("2d-flexing", quick=True)
    tables.setdefault("constraints", {})
    tables["constraints"] = {"method": "taylor", **tables["constraints"]}
    return sc.with_overrides(**tables)


@pytest.fixture(scope="module")
def flexing_problem():
    return problem.build(_flexing())


def test_row_groups_cover_every_bounded_row(flexing_problem):
    tr = Transcription(flexing_problem)
    gr = diagnosis.row_groups(tr)
    bounded = np.isfinite(tr.lbg) | np.isfinite(tr.ubg)
    assert np.all(gr.of_row[bounded] >= 0) and np.all(gr.of_row[~bounded] == -1)
    assert set(gr.table["family"]) <= {f.name for f in tr.families}
    assert (gr.table["scale"] > 0).all()
    # the force rows' physical unit is m g [N]: one scaled unit is the robot's weight
    w = flexing_problem.robot.total_mass * GRAVITY
    assert np.allclose(gr.table.loc[gr.table["family"] == "force", "scale"], w, rtol=1e-9)
    # the torque rows' unit is each joint's torque limit [N·m]
    t = gr.table[gr.table["family"] == "torque"]
    lim = dict(zip(flexing_problem.robot.joint_names, flexing_problem.robot.torque_limit,
                   strict=True))
    assert np.allclose(t["scale"], [lim[o] for o in t["output"]])


def test_elastic_start_is_feasible_and_jacobian_matches_finite_differences(flexing_problem):
    tr = Transcription(flexing_problem)
    el = diagnosis.ElasticTranscription(tr, cost_ref=1.0)
    z = el.start(tr.x_of(flexing_problem.x0))
    v = el.evaluate(z, True)
    assert np.all(v["g"] >= el.lbg - 1e-9) and np.all(v["g"] <= el.ubg + 1e-9)
    J = np.zeros((el.ng, el.nx))
    for c in range(el.nx):
        J[el.indices[el.indptr[c]:el.indptr[c + 1]], c] = \
            v["jac"][el.indptr[c]:el.indptr[c + 1]]
    rng = np.random.default_rng(0)
    cols = np.concatenate([rng.choice(el.nx_tr, 6, replace=False),
                           el.nx_tr + rng.choice(el.ns, 6, replace=False)])
    for c in cols:
        fd = fdiff.jacobian(lambda zz: el.evaluate(zz, False)["g"], z, columns=[c])[:, 0]
        assert np.allclose(J[:, c], fd, rtol=1e-4, atol=1e-6), c
        gfd = float(fdiff.jacobian(lambda zz: el.evaluate(zz, False)["cost"], z,
                                   columns=[c])[0, 0])
        assert math.isclose(v["grad"][c], gfd, rel_tol=1e-4, abs_tol=1e-7)


def test_elastic_exact_hessian_matches_finite_differences(flexing_problem):
    """The elastic Lagrangian's exact Hessian against central differences of its
    gradient λ_f ∇f + Jᵀλ (the slacks' rows and columns carry no curvature)."""
    tr = Transcription(flexing_problem, check=False)
    if not hasattr(tr, "lagrangian_hessian"):
        pytest.skip("the transcription has no exact Hessian")
    el = diagnosis.ElasticTranscription(tr, cost_ref=1.0)
    z = el.start(tr.x_of(flexing_problem.x0))
    rng = np.random.default_rng(1)
    lam = rng.normal(0.0, 1.0, el.ng)
    lam_f = 0.7

    def grad_l(zz):
        v = el.evaluate(zz, True)
        J = np.zeros((el.ng, el.nx))
        for c in range(el.nx):
            J[el.indices[el.indptr[c]:el.indptr[c + 1]], c] = \
                v["jac"][el.indptr[c]:el.indptr[c + 1]]
        return lam_f * v["grad"] + J.T @ lam

    H = el.lagrangian_hessian(z, lam_f, lam)
    for c in np.concatenate([rng.choice(el.nx_tr, 4, replace=False), [el.nx_tr]]):
        fd = fdiff.jacobian(grad_l, z, 1e-5, [c])[:, 0]
        assert np.allclose(H[:, c], fd, rtol=1e-3, atol=1e-5 * max(1.0, np.abs(fd).max())), c
    assert np.all(H[el.nx_tr:, :] == 0.0)


def _scipy_balance(points, normals, com, mass, mu):
    """Independent planar static balance LP: is there (f_x, f_z) per point with
    f_n > 0 strictly inside |f_t| < μ f_n summing to the weight and its moment?
    Returns the largest margin s (s > 0: balanceable)."""
    k = len(points)
    nv = 2 * k + 1
    A_eq, b_eq = np.zeros((3, nv)), np.zeros(3)
    for i, p in enumerate(points):
        A_eq[0, 2 * i] = 1.0                                     # Σ f_x = 0
        A_eq[1, 2 * i + 1] = 1.0                                 # Σ f_z = m g
        A_eq[2, 2 * i] = p[2]                                    # Σ (z f_x - x f_z) = -x_c m g
        A_eq[2, 2 * i + 1] = -p[0]
    W = mass * GRAVITY
    b_eq[1], b_eq[2] = W, -com[0] * W
    A_ub, b_ub = [], []
    for i, n in enumerate(normals):
        n2 = np.array([n[0], n[2]])
        t2 = np.array([n2[1], -n2[0]])
        for row in (n2, mu * n2 + t2, mu * n2 - t2):           # n·f >= s, μ n·f ± t·f >= s
            r = np.zeros(nv)
            r[2 * i:2 * i + 2] = -row
            r[-1] = 1.0
            A_ub.append(r)
            b_ub.append(0.0)
    c = np.zeros(nv)
    c[-1] = -1.0
    res = linprog(c, A_ub=np.array(A_ub), b_ub=b_ub, A_eq=A_eq, b_eq=b_eq,
                  bounds=[(None, None)] * (nv - 1) + [(None, W)], method="highs")
    assert res.status == 0
    return -res.fun


@pytest.mark.parametrize("mu", [0.02, 0.3])
def test_key_posture_balance_matches_an_independent_lp(mu):
    pb = problem.build(_flexing(physics={"mu": mu}))
    post = diagnosis.check_postures(pb)
    lp = post[post["check"] == "balance_lp"]
    assert len(lp) >= 4
    for r in lp.to_dict("records"):
        q = pb.postures[r["posture"]].q
        ph = next(p for p in pb.phases if "+".join(p.contacts) == r["where"])
        pts = np.vstack([pb.contacts[k].targets for k in ph.contacts])
        nrm = np.vstack([np.repeat(pb.contacts[k].normal[None], len(pb.contacts[k].targets), 0)
                         for k in ph.contacts])
        pts3 = pts if pts.shape[1] == 3 else np.column_stack([pts[:, 0], 0 * pts[:, 0], pts[:, 1]])
        n3 = nrm if nrm.shape[1] == 3 else np.column_stack([nrm[:, 0], 0 * nrm[:, 0], nrm[:, 1]])
        s = _scipy_balance(pts3, n3, pb.robot.com(q), pb.robot.total_mass, mu)
        assert (s > 1e-9) == bool(r["ok"]), (r, s)
        assert math.isclose(s, r["worst"], rel_tol=1e-5, abs_tol=1e-5)


def test_unreachable_target_is_named_with_its_cause():
    raw = _flexing().to_dict()
    for k in ("lean_in", "lean_out"):
        raw["postures"][k]["params"]["height"] = 1.5        # [m]: above the shoulders
    sc = scenario.from_dict(raw)
    from repro.postures import PostureError

    with pytest.raises(PostureError) as ei:
        problem.build(sc)
    d = diagnosis.from_error(ei.value, "lean_in")
    col = d.columns()
    assert d.status == "posture" and col["diagnosis_family"] == "posture:ik"
    assert col["diagnosis_unit"] == "m" and col["diagnosis_violation"] > 0.1
    assert "IK residual" in col["diagnosis_message"]


@pytest.mark.slow
def test_normal_forces_above_the_weight_need_the_physical_least_violation(monkeypatch):
    """fmin = 400 N on each of the two foot points cannot hold at rest (the normal forces
    then sum to m g exactly).  The build refuses it (physics.fmin, the boundary check);
    with that check switched off here, the diagnosis after the failed solve names the
    boundary posture at rest as certainly infeasible, and the least violation the elastic
    problem finds on the first interval is at least 2 fmin - m g in total on the
    normal-force rows."""
    fmin = 400.0
    sc = _flexing(physics={"fmin": fmin}, solver={"max_iter": 100, "recovery": []})
    with pytest.raises(ScenarioError, match=r"physics\.fmin: at t = 0 s"):
        problem.build(sc)
    monkeypatch.setattr(problem, "check_rest_boundaries", lambda *a, **k: None)
    pb = problem.build(sc)
    W = pb.robot.total_mass * GRAVITY
    assert 2 * fmin > W
    sol = solve.solve(pb)
    assert not sol.success
    tr = Transcription(pb)
    d = diagnosis.diagnose(tr, tr.x_of(pb.x0), pb.scenario.solver, sol.extras["cost_ref"])
    assert d.status == "posture"
    bad = d.postures[~d.postures["ok"].astype(bool) & d.postures["certain"].astype(bool)]
    assert set(bad["posture"]) >= {"start"} and "normal" in set(bad["check"])
    sp = d.spans
    first = sp[(sp["family"] == "force") & (sp["kind"] == "normal") & (sp["t_start"] <= 1e-9)]
    assert set(first["output"]) == {"feet[0]", "feet[1]"}
    assert first["violation"].sum() >= 2 * fmin - W - 1e-3 * W
    assert d.columns()["diagnosis_family"] == "posture:normal"


@pytest.mark.slow
def test_too_small_mu_reports_the_friction_needed_and_verification_agrees(tmp_path):
    """μ = 0.05: the diagnosis says which friction rows need how many newtons and the μ
    the closed-form forces need; independently, the verification (1 kHz samples of the
    closed-form forces) of the elastic iterate finds friction violated at μ = 0.05 by
    at most what the diagnosis reports (its Bernstein coefficients enclose the samples),
    and none at the μ it says is needed."""
    pb = problem.build(_flexing(physics={"mu": 0.05}, solver={"max_iter": 150,
                                                               "recovery": []}))
    sol = solve.solve(pb)
    assert not sol.success
    tr = Transcription(pb)
    d = diagnosis.diagnose(tr, tr.x_of(pb.x0), pb.scenario.solver, sol.extras["cost_ref"])
    assert d.status == "infeasible" and d.slack_max > diagnosis.ZERO_SLACK
    fr = d.spans[(d.spans["family"] == "force") & (d.spans["kind"] == "friction")]
    assert len(fr) and d.columns()["diagnosis_family"] == "force:friction"
    mu_need = float(fr["mu_needed"].max())
    assert 0.05 < mu_need < 0.3          # the shipped μ = 0.3 solves
    P = tr.P_of(d.x)
    v = verify.verify(trajectory.from_solution(pb, P), certificate=False).to_dict()
    assert 0.0 < v["max_violation_friction"] <= fr["violation"].max() * (1 + 1e-6) + 1e-6
    pb2 = problem.build(_flexing(physics={"mu": mu_need * 1.001}))
    v2 = verify.verify(trajectory.from_solution(pb2, P), certificate=False).to_dict()
    assert v2["max_violation_friction"] <= 1e-6


@pytest.mark.slow
def test_a_run_stopped_early_is_diagnosed_feasible_and_recovered(tmp_path):
    pb = problem.build(_flexing(solver={"max_iter": 15, "recovery": []}))
    failed = solve.solve(pb)
    assert not failed.success
    opts = {**pb.scenario.solver, "max_iter": 200, "recovery": ["elastic"]}
    chain = solve._Chain(pb, opts, tmp_path, False)
    chain.cost_ref = failed.extras["cost_ref"]
    x0 = Transcription(pb).x_of(pb.x0)
    sol = solve.recover(pb, opts, tmp_path, False, chain, x0, failed)
    d = sol.extras["diagnosis"]
    assert d.status == "feasible" and d.slack_max <= diagnosis.ZERO_SLACK
    assert sol.success and sol.extras["recovered_by"] == "elastic"
    assert list(sol.rounds["stage"][:2]) == ["direct", "elastic"]
    assert "from elastic" in set(sol.rounds["stage"])
    v = verify.verify(trajectory.from_solution(pb, sol.P), certificate=False)
    assert v.to_dict()["max_violation_torque"] <= 1e-6


def test_contact_guess_puts_the_active_contacts_on_their_targets():
    """The contact guess (repro.motion.guesses) at the Greville abscissae of its free
    control points: the active contacts' points on their targets (Pinocchio forward
    kinematics of the spline there) within 1 cm (the collocation is exact but for the
    control-point bounds), 10x closer than the key-posture interpolation."""
    from repro.motion import guesses

    sc = scenario.shipped("2d-sit-to-stand", quick=True)
    pb = problem.build(sc)
    P, tab = guesses.contact_guess(pb)
    assert (tab["how"] != "interpolated").all()
    sp, rob = pb.spline, pb.robot

    def worst(Pc):
        out = 0.0
        for t in tab["time_s"]:
            q = sp.basis(np.array([t]))[0] @ Pc
            for k in pb.phases[int(pb.phase_at(t)[0])].contacts:
                ct = pb.contacts[k]
                pts = rob.contact_points(q, ct.frame)
                tg = np.asarray(ct.targets)
                d = pts[:, [0, 2]] if tg.shape[1] == 2 else pts
                out = max(out, float(np.abs(d - tg).max()))
        return out

    assert worst(P) < 1e-2
    assert worst(pb.x0) > 10 * worst(P)
    assert tab["collocation_residual"].max() < 0.05
