"""Issue 11: repro.peers (problems, URDF export, the core on peer problems, verification) and Drake.

Drake tests skip with a reason when ``pydrake`` is absent (optional group
``peers``: ``pip install -e '.[peers]'``).
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from repro.bounds import TaylorBernstein
from repro.errors import InputError, NotFoundError
from repro.peers import ankle_rooted_chain, get, names
from repro.peers import drake as dk
from repro.peers.problems import initial_control_points
from repro.peers.urdf import urdf_from_problem
from repro.peers.verify import interval_edges, torque_function, verify

needs_drake = pytest.mark.skipif(not dk.available(),
                                 reason="Drake not installed (pip install -e '.[peers]')")


def _random_states(n: int, k: int, seed: int):
    rng = np.random.default_rng(seed)
    return rng.uniform(-2.0, 2.0, size=(k, 3, n))


# ------------------------------------------------------------------ without Drake
def test_problem_registry_and_bad_names():
    assert names() == ["arm2", "arm3", "hrp2_lean"]
    with pytest.raises(NotFoundError, match="arm2"):
        get("arm4")
    p = get("arm2")
    with pytest.raises(InputError, match="n_ctrl"):
        p.with_settings(n_ctrl=4)
    P0 = initial_control_points(p)
    np.testing.assert_array_equal(P0[0], p.q_start)
    np.testing.assert_array_equal(P0[-2], p.q_goal)


@pytest.mark.parametrize("name", ["arm2", "arm3", "hrp2_lean"])
def test_urdf_read_back_by_pinocchio(name):
    """The URDF parsed by Pinocchio's own parser gives the same inverse dynamics."""
    p = get(name)
    m2 = pin.buildModelFromXML(urdf_from_problem(p))
    m2.gravity = p.model.gravity
    assert m2.nq == p.n_joints
    d1, d2 = p.model.createData(), m2.createData()
    for q, v, a in _random_states(p.n_joints, 4, 1):
        np.testing.assert_allclose(pin.rnea(m2, d2, q, v, a), pin.rnea(p.model, d1, q, v, a),
                                   rtol=0, atol=1e-10)
    np.testing.assert_allclose(m2.effortLimit, p.torque_limit)


def test_planar_arm_pinocchio_matches_repro_jets_model():
    """The arms' Pinocchio model (exported to Drake) equals repro's jet RNEA."""
    from repro.models.planar_arm import three_link

    p = get("arm3")
    d = p.model.createData()
    for q, v, a in _random_states(3, 4, 2):
        np.testing.assert_allclose(three_link().inverse_dynamics(q, v, a),
                                   pin.rnea(p.model, d, q, v, a), atol=1e-12)


def test_ankle_rooted_chain_equals_hrp2_2d_with_pinned_sole():
    """Torques of the re-rooted chain = hrp2_2d's actuated torques when the sole is
    pinned: base velocity/acceleration from the sole constraint, sole wrench from the
    base rows (Pinocchio, floating model)."""
    from repro import models

    r = models.load("hrp2_2d")
    chain = ankle_rooted_chain(r)
    m, d = r.model, r.model.createData()
    dc = chain.createData()
    order = [r.joint_index(n) for n in ("ankle", "knee", "hip", "chest", "shoulder", "elbow")]
    fid = m.getFrameId("sole")
    rows = [0, 2, 4]  # planar: vx, vz, wy of the sole frame
    for qa, va, aa in _random_states(6, 3, 3) * 0.5:
        q = np.zeros(m.nq)
        q[3 + np.array(order)] = qa
        q[2] = -(q[3] + q[4] + q[5])            # foot flat: pitch + hip + knee + ankle = 0
        pin.framesForwardKinematics(m, d, q)
        q[[0, 1]] -= d.oMf[fid].translation[[0, 2]]  # sole at the origin
        pin.framesForwardKinematics(m, d, q)
        np.testing.assert_allclose(d.oMf[fid].translation, 0.0, atol=1e-12)
        np.testing.assert_allclose(d.oMf[fid].rotation, np.eye(3), atol=1e-12)
        J = pin.computeFrameJacobian(m, d, q, fid, pin.LOCAL)[rows]
        v = np.zeros(m.nv)
        v[3 + np.array(order)] = va
        v[:3] = np.linalg.solve(J[:, :3], -J[:, 3:] @ v[3:])
        a = np.zeros(m.nv)
        a[3 + np.array(order)] = aa
        pin.forwardKinematics(m, d, q, v, np.zeros(m.nv))
        drift = pin.getFrameAcceleration(m, d, fid, pin.LOCAL).vector[rows]
        a[:3] = np.linalg.solve(J[:, :3], -J[:, 3:] @ a[3:] - drift)
        tau = pin.rnea(m, d, q, v, a)
        w = np.linalg.solve(J[:, :3].T, tau[:3])   # sole wrench balancing the base rows
        act = (tau - J.T @ w)[3:]
        tc = pin.rnea(chain, dc, qa, va, aa)
        np.testing.assert_allclose(tc, act[order], rtol=0, atol=1e-8)
        assert np.abs(tc).max() > 1.0


def test_core_torque_rows_on_a_peer_arm_equal_taylor_bernstein():
    """The one motion core on a peer problem (a fixed-base scenario): its Bernstein torque
    rows equal repro.bounds.TaylorBernstein on numpy jets of the peer's RNEA, both
    expansion points; its boundary holds q_start / q_goal with q̇ = 0."""
    from repro.motion import problem
    from repro.motion.transcription import Transcription
    from repro.studies._peer_core import peer_scenario

    p = get("arm2")
    rng = np.random.default_rng(4)
    for expansion in ("start", "mid"):
        pb = problem.build(peer_scenario(p, "taylor", 4, 2, expansion))
        np.testing.assert_array_equal(pb.x0[pb.fixed], initial_control_points(p)[pb.fixed])
        assert pb.fixed[[0, 1, -2, -1]].all() and pb.fixed.sum() == 4 * p.n_joints
        tr = Transcription(pb)
        P = initial_control_points(p) + 0.2 * rng.normal(size=(p.n_ctrl, p.n_joints))
        P[pb.fixed] = pb.x0[pb.fixed]
        rows = tr.by_name["torque"].rows_of(tr.evaluation(tr.x_of(P), False))  # (N, k, n)
        tb = TaylorBernstein(4, pb.edges, expansion=expansion)
        ref = tb.bernstein_coefficients(torque_function(p, P), p.duration)  # (N, n, k)
        np.testing.assert_allclose(np.swapaxes(rows, 1, 2), ref, rtol=1e-10, atol=1e-9)


@pytest.mark.slow
def test_core_taylor_model_certifies_a_peer_arm_and_verify_agrees():
    """repro taylor_model on arm2 (the motion core): certified, and the dense Pinocchio
    check finds no violation; the plain taylor solution has Bernstein rows within the
    limits; the achieved cost is the core's objective."""
    from repro.studies._peer_core import solve_peer

    p = get("arm2")
    s = solve_peer(p, "taylor_model", 4, 2, "mid")
    assert s.success and s.extra["status_class"] != "failed"
    v = verify(p, s.P, s.extra["edges"], rate=2000.0)
    assert v.certificate == "proved"
    assert v.max_torque_violation == 0.0
    assert v.max_torque_ratio > 0.95                     # the limits are active
    assert v.max_position_violation == 0.0 and v.max_velocity_violation <= 1e-9
    assert v.boundary_error < 1e-9
    assert v.cost == pytest.approx(s.objective, rel=1e-7)
    t = solve_peer(p, "taylor", 4, 2, "mid")
    tb = TaylorBernstein(4, t.extra["edges"], expansion="mid")
    rows = tb.bernstein_coefficients(torque_function(p, t.P), p.duration)
    assert np.abs(rows / p.torque_limit[None, :, None]).max() <= 1.0 + 1e-6


# ------------------------------------------------------------------ with Drake
@needs_drake
@pytest.mark.parametrize("name", ["arm2", "arm3", "hrp2_lean"])
def test_drake_inverse_dynamics_equals_pinocchio(name):
    p = get(name)
    plant, ctx = dk.build_plant(p)
    d = p.model.createData()
    for q, v, a in _random_states(p.n_joints, 5, 5):
        np.testing.assert_allclose(dk.inverse_dynamics(plant, ctx, q, v, a),
                                   pin.rnea(p.model, d, q, v, a), rtol=0, atol=1e-10)
    np.testing.assert_allclose(plant.GetEffortUpperLimits(), p.torque_limit)


@needs_drake
def test_drake_bspline_is_repro_bspline():
    """Drake's clamped-uniform B-spline of order degree + 1 on [0, T] is repro's BSpline."""
    from pydrake.math import BsplineBasis, KnotVectorType
    from pydrake.trajectories import BsplineTrajectory

    p = get("arm3")
    P = initial_control_points(p) + np.random.default_rng(6).normal(size=(p.n_ctrl, 3))
    basis = BsplineBasis(p.degree + 1, p.n_ctrl, KnotVectorType.kClampedUniform, 0.0,
                         p.duration)
    traj = BsplineTrajectory(basis, [row.reshape(-1, 1) for row in P])
    t = np.linspace(0.0, p.duration, 37)
    ours = p.spline.evaluate(P, t)
    theirs = np.array([traj.value(x).ravel() for x in t])
    np.testing.assert_allclose(theirs, ours, atol=1e-12)
    np.testing.assert_allclose(np.asarray(basis.knots()), p.spline.knots, atol=1e-15)


@pytest.mark.slow
@needs_drake
def test_drake_sampled_solution_violates_between_samples():
    """Drake with N = 4 samples on arm3: limits hold at the samples (solver tolerance)
    and are violated between them, by the dense check and by a proved certificate."""
    p = get("arm3")
    s = dk.solve(p, 4, "default")
    assert s.success and s.duration == pytest.approx(p.duration)
    from repro.peers.verify import dense_torques

    t, _, _, _, tau = dense_torques(p, s.P, 5000.0)
    at = np.array([np.interp(s.sample_times, t, tau[:, j]) for j in range(3)]).T
    assert np.all(np.abs(at) <= p.torque_limit * (1 + 1e-3))
    v = verify(p, s.P, interval_edges(p, 2), rate=5000.0)
    assert v.max_torque_violation_pct > 1.0
    assert v.certificate == "violated"
    # a proved violation cannot exceed the true maximum (dense grid + tolerance)
    assert 0 < v.certificate_excess <= v.max_torque_violation * 1.01 + 1e-9
    assert v.cost == pytest.approx(s.objective, rel=1e-8)


@pytest.mark.slow
@needs_drake
def test_quick_run(tmp_path):
    """Quick experiment: one arm and hrp2_lean in both tools, real numbers from the table."""
    import pandas as pd

    from repro import studies

    summary = studies.run("peer-drake", out=tmp_path, quick=True, show_progress=False)
    df = pd.read_csv(tmp_path / "paper_results" / "peer_drake_quick" / "results.csv")
    assert set(df.problem) == {"arm2", "hrp2_lean"}
    assert set(df.tool) == {"drake", "repro"}
    assert df.success.all()
    rt = df[(df.method == "taylor_model")]
    assert (rt.certificate == "proved").all()
    assert (rt.max_torque_violation_Nm == 0).all()
    dr = df[(df.tool == "drake") & (df.N == 4)]
    assert (dr.max_torque_violation_pct > 1.0).all()       # 4 samples < 10 control points
    assert (dr.certificate == "violated").all()
    np.testing.assert_allclose(df.cost, df.tool_objective, rtol=1e-7)
    np.testing.assert_allclose(df.duration_s[df.problem == "arm2"], 1.0)
    assert (df.max_position_violation_rad == 0).all()
    assert summary["arm2.repro_certificate"] == "proved"
    assert (tmp_path / "figures" / "peer_drake_torques_quick.png").exists()
