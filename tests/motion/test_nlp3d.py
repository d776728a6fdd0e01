"""The 3D transcription (repro.motion.problem3d / nlp3d) against independent references:
central finite differences of its rows and cost, Pinocchio's dynamics at the grid nodes
(repro.verification.spatial), the Bernstein enclosure of its own polynomials, and bad input."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.sparse as sps

from repro.errors import InputError, ScenarioError
from repro.motion import nlp3d, scenario
from repro.motion.problem3d import build3d


@pytest.fixture(scope="module")
def cheb():
    sc = scenario.shipped("flexing-hrp2", quick=True).with_overrides(
        constraints={"method": "chebyshev"})
    return build3d(sc)


def _jac(tr, v):
    R, C = tr._rows[tr._perm], tr._cols[tr._perm]
    return sps.csc_array((v["jac"], R, np.searchsorted(C, np.arange(tr.nx + 1))),
                         shape=(tr.ng, tr.nx))


def _point(pb, seed):
    rng = np.random.default_rng(seed)
    P = pb.x0 + 0.02 * rng.standard_normal(pb.x0.shape) * ~pb.fixed
    return P


@pytest.mark.parametrize("method", ["chebyshev", "grid"])
def test_jacobian_and_gradient_match_central_differences(cheb, method):
    pb = cheb
    if method == "grid":
        pb = build3d(pb.scenario.with_overrides(constraints={"method": "grid"}))
    P = _point(pb, 3)
    active = nlp3d.collision_minima(pb, P) < 0.08
    tr = nlp3d.Transcription3D(pb, active)
    assert set(tr.slices) == {"velocity", "torque", "force", "drift", "collision"}
    x = tr.x_of(P)
    v = tr.evaluate(x, True)
    J = _jac(tr, v)
    rng = np.random.default_rng(11)
    h = 1e-6
    for c in rng.choice(tr.nx, 6, replace=False):
        e = np.zeros(tr.nx)
        e[c] = h
        gp, gm = tr.evaluate(x + e, False), tr.evaluate(x - e, False)
        fd = (gp["g"] - gm["g"]) / (2 * h)
        an = J[:, [c]].toarray().ravel()
        # the whole column, including the entries outside the structural pattern
        assert np.max(np.abs(fd - an)) <= 1e-5 * max(1.0, np.abs(an).max())
        fdc = (gp["cost"] - gm["cost"]) / (2 * h)
        assert abs(fdc - v["grad"][c]) <= 1e-5 * max(1.0, abs(fdc))


def test_gauss_newton_hessian_is_two_jt_h_j(cheb):
    pb = cheb
    tr = nlp3d.Transcription3D(pb, None)
    P = _point(pb, 5)
    x = tr.x_of(P)
    v = tr.evaluate(x, True)
    # J_gamma by central differences of the torque polynomials
    na, h = tr.n_act, 1e-6
    cols = np.random.default_rng(2).choice(tr.nx, 5, replace=False)
    Jg = []
    for c in cols:
        e = np.zeros(tr.nx)
        e[c] = h
        a = pb.torque.values(tr.P_of(x + e)).coefficients[..., :na]
        b = pb.torque.values(tr.P_of(x - e)).coefficients[..., :na]
        Jg.append((a - b) / (2 * h))
    Jg = np.stack(Jg, axis=-1)  # (N, n1, na, 5)
    ref = 2.0 * np.einsum("ikra,ikl,ilrb->ab", Jg, tr.H, Jg)
    got = v["hess"][np.ix_(cols, cols)]
    assert np.allclose(got, ref, rtol=1e-5, atol=1e-6 * np.abs(ref).max())
    assert np.allclose(v["hess"], v["hess"].T)


def test_bernstein_torque_rows_enclose_the_polynomials(cheb):
    pb = cheb
    tr = nlp3d.Transcription3D(pb, None)
    P = _point(pb, 7)
    g = tr.evaluate(tr.x_of(P), False)["g"][tr.slices["torque"]]
    b = g.reshape(tr.N, tr.n1, tr.n_act) * tr.tau
    C = pb.torque.values(P).gamma
    for i in range(tr.N):
        tau = np.linspace(0.0, pb.edges[i + 1] - pb.edges[i], 201)
        y = (tau[:, None] ** np.arange(tr.n1)[None, :]) @ C[i]
        assert np.all(y <= b[i].max(axis=0) + 1e-9 * np.abs(b).max())
        assert np.all(y >= b[i].min(axis=0) - 1e-9 * np.abs(b).max())


def test_grid_rows_are_pinocchio_torques_at_the_nodes(cheb):
    from repro import trajectory
    from repro.verification import spatial as verify3d

    pb = build3d(cheb.scenario.with_overrides(constraints={"method": "grid"}))
    tr = nlp3d.Transcription3D(pb, None)
    P = _point(pb, 9)
    g = tr.evaluate(tr.x_of(P), False)["g"][tr.slices["torque"]]
    rows = g.reshape(tr.N, tr.n1, tr.n_act) * tr.tau
    traj = trajectory.from_solution(pb, P)
    s = nlp3d.chebyshev_nodes(pb.order)
    i = np.arange(tr.N)
    t = (pb.edges[i, None] + np.diff(pb.edges)[:, None] * s[None, :]).ravel()
    ph = pb.interval_phase[np.repeat(i, tr.n1)]
    ref = verify3d.sample_at(traj, t, ph).gamma.reshape(tr.N, tr.n1, tr.n_act)
    assert np.max(np.abs(rows - ref)) <= 1e-7 * np.abs(ref).max()


def test_drift_rows_vanish_on_a_held_posture_and_scale_with_epsilon(cheb):
    pb = cheb
    tr = nlp3d.Transcription3D(pb, None)
    g = tr.evaluate(tr.x_of(pb.x0), False)["g"][tr.slices["drift"]]
    hands = [r for r, k in enumerate(pb.pose_rows) if k.endswith("hand")]
    sel = tr.pose_rowid[:, :, hands]
    sel = sel[sel >= 0] - tr.slices["drift"].start
    # the guess holds the lean posture during the hands phase: hands on their targets
    assert np.max(np.abs(g[sel])) * nlp3d.DRIFT_UNIT < 1e-9
    tr2 = nlp3d.Transcription3D(pb, None, drift_tolerance=1e-3)
    assert tr2.ubg[tr2.slices["drift"]].max() == pytest.approx(1e-3 / nlp3d.DRIFT_UNIT)


def test_exchange_rows_and_collision_minima(cheb):
    pb = cheb
    mins = nlp3d.collision_minima(pb, pb.x0)
    assert mins.shape == (pb.n_intervals, pb.distances.n_pairs)
    # the Bernstein minimum bounds the distance polynomial from below on every interval
    C = pb.distances.values(pb.x0)
    for i in range(pb.n_intervals):
        tau = np.linspace(0.0, pb.edges[i + 1] - pb.edges[i], 101)
        y = (tau[:, None] ** np.arange(pb.order + 1)[None, :]) @ C[i]
        assert np.all(y.min(axis=0) >= mins[i] - 1e-12)
    act = mins < 0.05
    tr = nlp3d.Transcription3D(pb, act)
    assert tr.slices["collision"].stop - tr.slices["collision"].start == act.sum() * tr.n1


def test_bad_inputs_name_the_problem(cheb):
    sc = cheb.scenario
    with pytest.raises(ScenarioError, match="solver.hessian"):
        nlp3d.solve3d(cheb, hessian="exact")
    with pytest.raises(InputError, match="not a 3D robot"):
        build3d(scenario.shipped("2d-flexing", quick=True))
    with pytest.raises(ScenarioError, match="drift_continuation"):
        sc.with_overrides(constraints={"drift_continuation": [1e-6]})
    with pytest.raises(ScenarioError, match="collision"):
        sc.with_overrides(constraints={"collision": "sometimes"})


def test_kinematic_constraint_hessian_matches_differences_of_the_jacobian(cheb):
    pb = cheb
    P = _point(pb, 13)
    tr = nlp3d.Transcription3D(pb, nlp3d.collision_minima(pb, P) < 0.08)
    x = tr.x_of(P)
    rng = np.random.default_rng(4)
    lam = np.zeros(tr.ng)
    for fam in ("drift", "collision"):
        sl = tr.slices[fam]
        lam[sl] = rng.standard_normal(sl.stop - sl.start)
    H = tr.constraint_hessian(x, lam)
    assert np.allclose(H, H.T, atol=1e-9 * np.abs(H).max())
    h = 1e-6
    for c in rng.choice(tr.nx, 5, replace=False):
        e = np.zeros(tr.nx)
        e[c] = h
        gp = _jac(tr, tr.evaluate(x + e, True)).T @ lam
        gm = _jac(tr, tr.evaluate(x - e, True)).T @ lam
        # only the kinematic rows carry λ here, so this is their curvature alone
        fd = (gp - gm) / (2 * h)
        assert np.max(np.abs(fd - H[:, c])) <= 1e-5 * max(1.0, np.abs(H[:, c]).max())


@pytest.mark.slow
def test_derivative_path_casadi_gives_the_same_rows_as_pinocchio(cheb):
    """constraints.derivative_path: the chebyshev rows differentiated by CasADi (AD of the
    generic RNEA at the nodes) equal those from Pinocchio's analytic derivatives; a Taylor
    method refuses 'pinocchio', and so does the planar transcription."""
    assert cheb.torque.path == "chebyshev"
    cas = build3d(cheb.scenario.with_overrides(constraints={"derivative_path": "casadi"}))
    assert (cas.torque.path, cas.torque.polynomial) == ("casadi", "chebyshev")
    P = _point(cheb, 7)
    a, b = nlp3d.Transcription3D(cheb, None), nlp3d.Transcription3D(cas, None)
    x = a.x_of(P)
    va, vb = a.evaluate(x, True), b.evaluate(x, True)
    assert np.max(np.abs(va["g"] - vb["g"])) < 1e-8 * max(1.0, np.abs(va["g"]).max())
    assert np.max(np.abs(va["jac"] - vb["jac"])) < 1e-8 * np.abs(va["jac"]).max()
    assert abs(va["cost"] - vb["cost"]) < 1e-10 * va["cost"]
    # solver.casadi_parallel = thread: the same numbers, mapped on one thread per CPU
    th = build3d(cas.scenario.with_overrides(solver={"casadi_parallel": "thread"}))
    assert th.torque.casadi_parallel == "thread"
    vt = nlp3d.Transcription3D(th, None).evaluate(x, True)
    assert np.array_equal(vt["g"], vb["g"]) and np.array_equal(vt["jac"], vb["jac"])
    with pytest.raises(ScenarioError, match="derivative_path"):
        build3d(cheb.scenario.with_overrides(constraints={"method": "taylor",
                                                          "derivative_path": "pinocchio"}))
    from repro.motion.problem import build

    with pytest.raises(ScenarioError, match="planar"):
        build(scenario.shipped("2d-flexing", quick=True).with_overrides(
            constraints={"derivative_path": "pinocchio"}))
    with pytest.raises(ScenarioError, match="derivative_path"):
        cheb.scenario.with_overrides(constraints={"derivative_path": "finite-differences"})


@pytest.mark.slow
def test_mid_expansion_rows_match_central_differences(cheb):
    """constraints.expansion = "mid" (taylor): the torque rows are Bernstein coefficients of
    the Taylor polynomial about each midpoint; their Jacobian matches central differences;
    other methods and the planar transcription refuse it."""
    sc = cheb.scenario.with_overrides(constraints={"method": "taylor", "expansion": "mid"})
    pb = build3d(sc)
    assert pb.torque.expansion == "mid" and pb.torque.path == "casadi"
    tr = nlp3d.Transcription3D(pb, None)
    P = _point(pb, 9)
    x = tr.x_of(P)
    v = tr.evaluate(x, True)
    J = _jac(tr, v)
    sl = tr.slices["torque"]
    h = 1e-6
    for c in np.random.default_rng(4).choice(tr.nx, 3, replace=False):
        e = np.zeros(tr.nx)
        e[c] = h
        fd = (tr.evaluate(x + e, False)["g"][sl] - tr.evaluate(x - e, False)["g"][sl]) / (2 * h)
        an = J[:, [c]].toarray().ravel()[sl]
        assert np.max(np.abs(fd - an)) <= 1e-5 * max(1.0, np.abs(an).max())
    with pytest.raises(ScenarioError, match="expansion"):
        build3d(cheb.scenario.with_overrides(constraints={"expansion": "mid"}))
    from repro.motion.problem import build

    with pytest.raises(ScenarioError, match="planar"):
        build(scenario.shipped("2d-flexing", quick=True).with_overrides(
            constraints={"expansion": "mid"}))
