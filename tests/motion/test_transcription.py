"""The one motion transcription (repro.motion.problem / families / transcription) on a
planar and a spatial robot, against independent references: central finite differences
of its rows and cost, Pinocchio's dynamics at the grid samples (the verification's
sampler), the Bernstein enclosure of its own polynomials, the closed form, bad input."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.sparse as sps

from repro.errors import OverdeterminedError, ScenarioError
from repro.motion import problem, scenario, solve
from repro.motion.transcription import Transcription
from repro.units import DRIFT_UNIT

CASES = {"planar": "2d-flexing", "spatial": "flexing-hrp2"}


@pytest.fixture(scope="module", params=sorted(CASES))
def cheb(request):
    sc = scenario.shipped(CASES[request.param], quick=True).with_overrides(
        constraints={"method": "chebyshev"})
    return problem.build(sc)


def _jac(tr, v):
    return sps.csc_array((v["jac"], tr.indices, tr.indptr), shape=(tr.ng, tr.nx))


def _point(pb, seed, scale=0.02):
    rng = np.random.default_rng(seed)
    return pb.x0 + scale * rng.standard_normal(pb.x0.shape) * ~pb.fixed


def _check_columns(tr, x, n_cols=5, seed=11, rtol=1e-5):
    v = tr.evaluate(x, True)
    J = _jac(tr, v)
    rng = np.random.default_rng(seed)
    h = 1e-6
    for c in rng.choice(tr.nx, n_cols, replace=False):
        e = np.zeros(tr.nx)
        e[c] = h
        gp, gm = tr.evaluate(x + e, False), tr.evaluate(x - e, False)
        fd = (gp["g"] - gm["g"]) / (2 * h)
        an = J[:, [c]].toarray().ravel()
        # the whole column, including the entries outside the structural pattern
        for f in tr.families:
            sl = tr.slices[f.name]
            assert np.max(np.abs(fd[sl] - an[sl]), initial=0.0) <= \
                rtol * max(1.0, np.abs(an[sl]).max(initial=0.0)), (f.name, c)
        fdc = (gp["cost"] - gm["cost"]) / (2 * h)
        assert abs(fdc - v["grad"][c]) <= rtol * max(1.0, abs(fdc))


def test_families_of_both_contact_models(cheb):
    tr = Transcription(cheb, solve.collision_minima(cheb, cheb.x0) < 0.05
                       if cheb.distances is not None else None)
    names = [f.name for f in tr.families]
    assert names[:4] == ["velocity", "torque", "force", "drift"]
    cm = cheb.contact_model
    assert cm.name == cheb.robot.base
    # rows per point: planar 2 facets + F_n; spatial 4 facets + F_n
    per_point = {"planar": 3, "spatial": 5}[cm.name]
    f = tr.by_name["force"]
    n1 = cheb.order + 1
    pts = sum(len(cheb.interval_stance[i].contacts) for i in range(cheb.n_intervals))
    assert f.n_rows == pts * n1 * per_point
    s = tr.summary()
    assert list(s.columns) == ["family", "kind", "rows", "rows_imposed", "unit", "description"]
    assert int(s.rows.sum()) == int(s.rows_imposed.sum()) == tr.ng


@pytest.mark.slow
@pytest.mark.parametrize("method", ["chebyshev", "grid", "taylor"])
def test_jacobian_and_gradient_match_central_differences(cheb, method):
    pb = cheb if method == "chebyshev" else problem.build(
        cheb.scenario.with_overrides(constraints={"method": method}))
    P = _point(pb, 3)
    active = (solve.collision_minima(pb, P) < 0.08) if pb.distances is not None else None
    tr = Transcription(pb, active)
    _check_columns(tr, tr.x_of(P))


def test_gauss_newton_hessian_is_two_jt_h_j(cheb):
    pb = cheb
    tr = Transcription(pb)
    x = tr.x_of(_point(pb, 5))
    v = tr.evaluate(x, True)
    na, h = pb.robot.n_actuated, 1e-6
    cols = np.random.default_rng(2).choice(tr.nx, 5, replace=False)
    Jg = []
    for c in cols:
        e = np.zeros(tr.nx)
        e[c] = h
        a = pb.cost_torque.values(tr.P_of(x + e)).coefficients[..., :na]
        b = pb.cost_torque.values(tr.P_of(x - e)).coefficients[..., :na]
        Jg.append((a - b) / (2 * h))
    Jg = np.stack(Jg, axis=-1)
    ref = 2.0 * np.einsum("ikra,ikl,ilrb->ab", Jg, tr.H, Jg)
    got = v["hess"][np.ix_(cols, cols)]
    assert np.allclose(got, ref, rtol=1e-5, atol=1e-6 * np.abs(ref).max())
    assert np.allclose(v["hess"], v["hess"].T)


def test_bernstein_torque_rows_enclose_the_polynomials(cheb):
    pb = cheb
    tr = Transcription(pb)
    P = _point(pb, 7)
    b = tr.by_name["torque"].rows_of(tr.evaluation(tr.x_of(P), False))
    C = pb.torque.values(P).gamma
    n1 = pb.order + 1
    for i in range(pb.n_intervals):
        tau = np.linspace(0.0, pb.edges[i + 1] - pb.edges[i], 201)
        y = (tau[:, None] ** np.arange(n1)[None, :]) @ C[i]
        assert np.all(y <= b[i].max(axis=0) + 1e-9 * np.abs(b).max())
        assert np.all(y >= b[i].min(axis=0) - 1e-9 * np.abs(b).max())


def test_grid_rows_are_pinocchio_torques_at_the_samples(cheb):
    from repro import trajectory
    from repro.verification import verify

    pb = problem.build(cheb.scenario.with_overrides(constraints={"method": "grid",
                                                                 "grid_samples": 13}))
    tr = Transcription(pb)
    P = _point(pb, 9)
    rows = tr.by_name["torque"].rows_of(tr.evaluation(tr.x_of(P), False))[:, 0]
    t = pb.torque.times
    assert rows.shape == (13, pb.robot.n_actuated)
    traj = trajectory.from_solution(pb, P)
    s = verify.sample(traj, 1000.0)
    # the dense sampler's value at the sample times (on its 1 kHz grid; at a contact switch
    # the sampler has both sides and the grid one of them: the closer of the two)
    at = [np.flatnonzero(np.abs(s.t - ti) < 1e-12) for ti in t]
    assert all(a.size for a in at)
    scale = np.abs(s.gamma).max()
    for r, a in zip(rows, at, strict=True):
        assert min(np.max(np.abs(r - s.gamma[j])) for j in a) <= 1e-7 * scale


def test_drift_rows_vanish_on_a_held_posture_and_scale_with_epsilon(cheb):
    pb = cheb
    tr = Transcription(pb)
    f = tr.by_name["drift"]
    g = f.values(tr.evaluation(tr.x_of(pb.x0), False))
    lab = f.labels()
    hands = np.array(["hand" in str(o) for o in lab["output"]])
    # the guess holds the lean posture during the hands phase: hands on their targets
    assert np.max(np.abs(g[hands])) * DRIFT_UNIT < 1e-9
    tr2 = Transcription(pb, drift_tolerance=1e-3)
    assert tr2.ubg[tr2.slices["drift"]].max() == pytest.approx(1e-3 / DRIFT_UNIT)


def test_kinematic_constraint_hessian_matches_differences_of_the_jacobian(cheb):
    pb = cheb
    P = _point(pb, 13)
    act = (solve.collision_minima(pb, P) < 0.08) if pb.distances is not None else None
    tr = Transcription(pb, act)
    x = tr.x_of(P)
    rng = np.random.default_rng(4)
    lam = np.zeros(tr.ng)
    for fam in ("drift", "collision"):
        if fam in tr.slices:
            sl = tr.slices[fam]
            lam[sl] = rng.standard_normal(sl.stop - sl.start)
    H = tr.constraint_hessian(x, lam)
    assert np.allclose(H, H.T, atol=1e-9 * np.abs(H).max())
    h = 1e-6
    for c in rng.choice(tr.nx, 4, replace=False):
        e = np.zeros(tr.nx)
        e[c] = h
        gp = _jac(tr, tr.evaluate(x + e, True)).T @ lam
        gm = _jac(tr, tr.evaluate(x - e, True)).T @ lam
        fd = (gp - gm) / (2 * h)
        assert np.max(np.abs(fd - H[:, c])) <= 1e-5 * max(1.0, np.abs(H[:, c]).max())


def test_overdetermined_contact_modes_raise_with_the_numbers():
    """The paper's Eq. 6 taken literally, and edge equalities on a coarse spline, cannot be
    imposed: the count check refuses them before any solve, with the numbers."""
    base = scenario.shipped("2d-flexing", quick=True).with_overrides(
        constraints={"method": "chebyshev"})
    for mode, match in (("eq6", r"660 equality rows .* for 81 free variables"),
                        ("edges", r"137 equality rows .* for 81 free variables")):
        pb = problem.build(base.with_overrides(constraints={"contact": mode}))
        with pytest.raises(OverdeterminedError, match=match):
            Transcription(pb)


def test_bad_settings_name_the_field(cheb):
    sc = cheb.scenario
    with pytest.raises(ScenarioError, match="solver.hessian"):
        sc.with_overrides(solver={"hessian": "newton"})
    with pytest.raises(ScenarioError, match="derivative_path"):
        problem.build(sc.with_overrides(constraints={"method": "taylor",
                                                     "derivative_path": "pinocchio"}))
    with pytest.raises(ScenarioError, match="expansion"):
        problem.build(sc.with_overrides(constraints={"expansion": "mid"}))
    with pytest.raises(ScenarioError, match="qp_forces"):
        problem.build(sc.with_overrides(constraints={"forces": "qp_forces"}))
    with pytest.raises(ScenarioError, match="drift_continuation"):
        sc.with_overrides(constraints={"drift_continuation": [1e-6]})


@pytest.mark.slow
def test_derivative_path_casadi_gives_the_same_rows_as_pinocchio(cheb):
    """constraints.derivative_path: the chebyshev rows differentiated by CasADi (AD of the
    generic RNEA at the nodes) equal those from Pinocchio's analytic derivatives, on both
    contact models; solver.casadi_parallel = thread gives the same numbers."""
    assert cheb.torque.path == "chebyshev"
    cas = problem.build(cheb.scenario.with_overrides(constraints={"derivative_path": "casadi"}))
    assert (cas.torque.path, cas.torque.polynomial) == ("casadi", "chebyshev")
    P = _point(cheb, 7)
    a, b = Transcription(cheb), Transcription(cas)
    x = a.x_of(P)
    va, vb = a.evaluate(x, True), b.evaluate(x, True)
    assert np.max(np.abs(va["g"] - vb["g"])) < 1e-8 * max(1.0, np.abs(va["g"]).max())
    assert np.max(np.abs(va["jac"] - vb["jac"])) < 1e-8 * np.abs(va["jac"]).max()
    assert abs(va["cost"] - vb["cost"]) < 1e-10 * va["cost"]
    th = problem.build(cas.scenario.with_overrides(solver={"casadi_parallel": "thread"}))
    vt = Transcription(th).evaluate(x, True)
    assert np.array_equal(vt["g"], vb["g"]) and np.array_equal(vt["jac"], vb["jac"])


@pytest.mark.slow
def test_mid_expansion_rows_match_central_differences(cheb):
    """constraints.expansion = "mid" (taylor) on both contact models: rows are Bernstein
    coefficients of the Taylor polynomial about each midpoint; Jacobian = differences."""
    sc = cheb.scenario.with_overrides(constraints={"method": "taylor", "expansion": "mid"})
    pb = problem.build(sc)
    assert pb.torque.expansion == "mid" and pb.torque.path == "casadi"
    tr = Transcription(pb)
    _check_columns(tr, tr.x_of(_point(pb, 9)), n_cols=3)


@pytest.mark.slow
def test_qp_forces_rows_and_closed_form_start():
    """Forces as variables on the planar case: the closed form of the guess satisfies the
    balance rows exactly (W·K = −I) and its force rows equal the closed-form rows; the
    Jacobian (control points and force variables) equals central differences."""
    sc = scenario.shipped("2d-flexing", quick=True).with_overrides(
        constraints={"method": "taylor", "forces": "qp_forces"})
    pb = problem.build(sc)
    tr = Transcription(pb)
    assert {"balance", "force", "torque"} <= set(tr.by_name)
    assert tr.by_name["balance"].kind == "equality" and tr.n_force > 0
    P = _point(pb, 21)
    x = tr.x_of(P)
    v = tr.evaluate(x, False)
    assert np.max(np.abs(v["g"][tr.slices["balance"]])) < 1e-9
    cf = problem.build(sc.with_overrides(constraints={"forces": "closed_form"}))
    tc = Transcription(cf)
    g_cf = tc.evaluate(tc.x_of(P), False)["g"][tc.slices["force"]]
    assert np.allclose(np.sort(v["g"][tr.slices["force"]]), np.sort(g_cf), atol=1e-9)
    _check_columns(tr, x, n_cols=4)
    # the force-variable columns too
    J = _jac(tr, tr.evaluate(x, True))
    h = 1e-6
    for c in np.random.default_rng(3).choice(np.arange(tr.nx_p, tr.nx), 3, replace=False):
        e = np.zeros(tr.nx)
        e[c] = h
        fd = (tr.evaluate(x + e, False)["g"] - tr.evaluate(x - e, False)["g"]) / (2 * h)
        an = J[:, [c]].toarray().ravel()
        assert np.max(np.abs(fd - an)) <= 1e-5 * max(1.0, np.abs(an).max())


def test_exchange_sets_of_torque_and_force_rows(cheb):
    """constraints.exchange = [torque, force]: only the rows within the activation distance
    of a bound enter g; those that do are the full transcription's rows, and the Jacobian
    of the reduced set equals central differences."""
    sc = cheb.scenario.with_overrides(constraints={"exchange": ["torque", "force"]})
    pb = problem.build(sc)
    full = Transcription(pb)
    x = full.x_of(_point(pb, 17, 0.005))
    ev = full.evaluation(x, False)
    masks = {}
    for name in ("torque", "force"):
        f = full.by_name[name]
        v = f.values(ev)
        masks[name] = np.minimum(v - f.lb, f.ub - v) <= 0.1
        assert 0 < masks[name].sum() < f.n_rows
    tr = Transcription(pb, row_active=masks)
    s = tr.summary().set_index("family")
    for name in ("torque", "force"):
        assert s.loc[name, "rows_imposed"] == masks[name].sum() < s.loc[name, "rows"]
        a = tr.evaluate(x, False)["g"][tr.slices[name]]
        b = full.evaluate(x, False)["g"][full.slices[name]][masks[name]]
        assert np.array_equal(a, b)
    _check_columns(tr, x, n_cols=3)


@pytest.mark.slow
@pytest.mark.parametrize("method", ["taylor", "chebyshev"])
def test_exact_lagrangian_hessian_matches_differences(method):
    """solver.hessian = "exact" on the planar robot: the Lagrangian Hessian (cost, torque,
    force, drift rows through the evaluators' curvature graphs) equals central differences
    of the Lagrangian's gradient; the 3D humanoid refuses it for Taylor rows, naming why."""
    sc = scenario.shipped("2d-flexing", quick=True).with_overrides(
        constraints={"method": method}, solver={"hessian": "exact"})
    pb = problem.build(sc)
    tr = Transcription(pb)
    tr.check_exact_hessian()
    x = tr.x_of(_point(pb, 31, 0.01))
    rng = np.random.default_rng(8)
    lam = rng.standard_normal(tr.ng)
    lam_f = 0.7
    H = tr.lagrangian_hessian(x, lam_f, lam)
    assert np.allclose(H, H.T, atol=1e-8 * np.abs(H).max())

    def grad(z):
        v = tr.evaluate(z, True)
        return lam_f * v["grad"] + _jac(tr, v).T @ lam

    h = 1e-6
    for c in rng.choice(tr.nx, 4, replace=False):
        e = np.zeros(tr.nx)
        e[c] = h
        fd = (grad(x + e) - grad(x - e)) / (2 * h)
        assert np.max(np.abs(fd - H[:, c])) <= 1e-5 * max(1.0, np.abs(H[:, c]).max())
    if method == "taylor":
        from repro.errors import ScenarioError as SE

        p3 = problem.build(scenario.shipped("flexing-hrp2", quick=True).with_overrides(
            constraints={"method": "taylor"}, solver={"hessian": "exact"}))
        with pytest.raises(SE, match="too large"):
            Transcription(p3).check_exact_hessian()


def test_qp_forces_on_a_spatial_robot_is_refused_before_the_solve():
    sc = scenario.shipped("flexing-hrp2", quick=True).with_overrides(
        constraints={"method": "taylor", "forces": "qp_forces"})
    with pytest.raises(ScenarioError, match="planar .F_t, F_n. forces only"):
        problem.build(sc)
