"""Generic numeric dynamics and kinematics against Pinocchio (independent C++ reference)."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from repro.dynamics import (
    ContactPoint,
    contact_jacobians,
    contact_point_positions,
    frame_jacobian,
    frame_placement,
    generalized_contact_forces,
    joint_torques,
    rnea,
    split,
)
from repro.errors import InputError, NotFoundError
from tests.helpers.dynamics_models import all_models, custom_model, random_states, talos_composite

MODELS = all_models()
N_STATES = 100


def _rel(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.max(np.abs(a - b)) / max(np.max(np.abs(b)), 1e-300))


@pytest.mark.parametrize("name", sorted(MODELS))
def test_rnea_matches_pinocchio(name):
    m = MODELS[name]
    d = m.createData()
    Q, V, A = random_states(m, N_STATES, seed=1)
    T = rnea(m, Q, V, A)  # one batched call
    assert T.shape == (N_STATES, m.nv)
    ref = np.array([pin.rnea(m, d, Q[i], V[i], A[i]) for i in range(N_STATES)])
    assert np.max(np.abs(ref)) > 1.0  # the states are not trivial
    for i in range(N_STATES):
        assert _rel(T[i], ref[i]) < 1e-10, (name, i)
    # unbatched call, and without gravity (= pin with zero gravity)
    assert _rel(rnea(m, Q[0], V[0], A[0]), ref[0]) < 1e-10
    m0 = pin.Model(m)
    m0.gravity = pin.Motion.Zero()
    t0 = pin.rnea(m0, m0.createData(), Q[0], V[0], A[0])
    assert _rel(rnea(m, Q[0], V[0], A[0], gravity=False), t0) < 1e-10


def _frames(m: pin.Model, k: int, seed: int) -> list[int]:
    rng = np.random.default_rng(seed)
    ids = [i for i in range(m.nframes) if m.frames[i].parentJoint > 0]
    return [int(i) for i in rng.choice(ids, size=min(k, len(ids)), replace=False)]


@pytest.mark.parametrize("name", sorted(MODELS))
def test_frame_placements_and_jacobians_match_pinocchio(name):
    m = MODELS[name]
    d = m.createData()
    Q, _, _ = random_states(m, N_STATES, seed=2)
    frames = _frames(m, 4, seed=3)
    out = {f: (frame_placement(m, Q, f), frame_jacobian(m, Q, f)) for f in frames}
    for i in range(N_STATES):
        pin.computeJointJacobians(m, d, Q[i])
        pin.updateFramePlacements(m, d)
        for f in frames:
            (R, p), J = out[f]
            oMf = d.oMf[f]
            scale = max(1.0, np.max(np.abs(oMf.translation)))
            assert np.max(np.abs(R[i] - oMf.rotation)) < 1e-10
            assert np.max(np.abs(p[i] - oMf.translation)) < 1e-10 * scale
            Jref = pin.getFrameJacobian(m, d, f, pin.LOCAL_WORLD_ALIGNED)
            assert _rel(J[i], Jref) < 1e-10, (name, f, i)


def test_contact_points_and_jacobians_match_pinocchio():
    m = talos_composite()
    d = m.createData()
    rng = np.random.default_rng(4)
    pts = [ContactPoint("left_sole_link", rng.uniform(-0.1, 0.1, 3)),
           ("right_sole_link", rng.uniform(-0.1, 0.1, 3)),
           "gripper_left_joint"]
    Q, _, _ = random_states(m, 20, seed=5)
    P = contact_point_positions(m, Q, pts)
    J = contact_jacobians(m, Q, pts)
    assert P.shape == (20, 3, 3) and J.shape == (20, 3, 3, m.nv)
    for i in range(20):
        pin.computeJointJacobians(m, d, Q[i])
        pin.updateFramePlacements(m, d)
        for k, pt in enumerate(pts):
            fr, off = (pt.frame, pt.point) if isinstance(pt, ContactPoint) else (
                (pt[0], pt[1]) if isinstance(pt, tuple) else (pt, np.zeros(3)))
            fid = m.getFrameId(fr)
            oMf = d.oMf[fid]
            assert np.allclose(P[i, k], oMf.act(off), atol=1e-12)
            # Jacobian of the point: shift the frame Jacobian by the lever arm
            Jf = pin.getFrameJacobian(m, d, fid, pin.LOCAL_WORLD_ALIGNED)
            r = oMf.rotation @ off
            Jp = Jf[:3] - np.cross(r, Jf[3:].T).T
            assert _rel(J[i, k], Jp) < 1e-10


@pytest.mark.parametrize("name", ["custom_composite", "talos_composite"])
def test_split_at_rest_is_the_weight_wrench(name):
    m = MODELS[name]
    d = m.createData()
    Q, _, _ = random_states(m, 10, seed=6)
    z = np.zeros((10, m.nv))
    gamma, D2 = split(m, Q, z, z)
    mass = sum(i.mass for i in m.inertias)
    g = np.array([0.0, 0.0, -9.81])
    assert np.allclose(m.gravity.linear, g)
    for i in range(10):
        com = pin.centerOfMass(m, d, Q[i])
        weight = mass * g  # force of gravity on the robot: -m 9.81 z
        # D2 is the wrench of the weight: force -m g z at the CoM, moment com x force
        assert np.allclose(D2[i, 3:], weight, rtol=0, atol=1e-9 * mass)
        assert np.allclose(D2[i, :3], np.cross(com, weight), atol=1e-9 * mass)
        # sign check spelled out: the vertical force is negative (gravity pulls down),
        # so the contact forces of Eq. 9 (sum F + D2 = 0) push up
        assert D2[i, 5] < 0
        assert np.allclose(gamma[i], pin.computeGeneralizedGravity(m, d, Q[i])[6:], atol=1e-9)


@pytest.mark.parametrize("name", ["custom_composite", "talos_composite", "humanoid_ff"])
def test_split_wrench_equals_pinocchio_base_force_in_world(name):
    m = MODELS[name]
    d = m.createData()
    Q, V, A = random_states(m, N_STATES, seed=7)
    gamma, D2 = split(m, Q, V, A)
    nb = m.joints[1].nv
    for i in range(N_STATES):
        tau = pin.rnea(m, d, Q[i], V[i], A[i])
        pin.forwardKinematics(m, d, Q[i])  # pin.rnea does not update oMi
        fw = d.oMi[1].act(d.f[1])
        ref = -np.concatenate([fw.angular, fw.linear])
        assert _rel(D2[i], ref) < 1e-10
        assert _rel(gamma[i], tau[nb:]) < 1e-10


def _eq9_forces(points_world: np.ndarray, D2: np.ndarray) -> np.ndarray:
    """Min-norm world forces with Σ [p̂ F; F] + D2 = 0 (independent: numpy lstsq)."""
    n = len(points_world)
    G = np.zeros((6, 3 * n))
    for i, p in enumerate(points_world):
        G[:3, 3 * i:3 * i + 3] = np.array([[0, -p[2], p[1]], [p[2], 0, -p[0]], [-p[1], p[0], 0]])
        G[3:, 3 * i:3 * i + 3] = np.eye(3)
    F, *_ = np.linalg.lstsq(G, -D2, rcond=None)
    assert np.allclose(G @ F + D2, 0, atol=1e-9)
    return F.reshape(n, 3)


def test_joint_torques_with_eq9_forces_zero_base_rows_and_match_pin_fext():
    m = talos_composite()
    d = m.createData()
    pts = [(fr, np.array([sx * 0.1, sy * 0.05, 0.0])) for fr in ("left_sole_link",
           "right_sole_link") for sx in (-1, 1) for sy in (-1, 1)]
    pts.append(("gripper_left_joint", np.zeros(3)))
    Q, V, A = random_states(m, 10, seed=8)
    _, D2 = split(m, Q, V, A)
    P = contact_point_positions(m, Q, pts)
    F = np.stack([_eq9_forces(P[i], D2[i]) for i in range(10)])
    full = joint_torques(m, Q, V, A, pts, F, rows="all")
    gam = joint_torques(m, Q, V, A, pts, F)
    assert np.allclose(gam, full[:, 6:])
    for i in range(10):
        tau = pin.rnea(m, d, Q[i], V[i], A[i])
        assert np.max(np.abs(full[i, :6])) < 1e-8 * np.max(np.abs(tau[:6]))
        # independent reference: pin.rnea with external forces in the joint frames
        pin.forwardKinematics(m, d, Q[i])
        pin.updateFramePlacements(m, d)
        fext = [pin.Force.Zero() for _ in range(m.njoints)]
        for (fr, off), f in zip(pts, F[i], strict=True):
            fid = m.getFrameId(fr)
            j = m.frames[fid].parentJoint
            pw = d.oMf[fid].act(off)
            wf = pin.Force(f, np.cross(pw, f))  # world force at the point, about the origin
            fext[j] = fext[j] + d.oMi[j].actInv(wf)
        ref = pin.rnea(m, d, Q[i], V[i], A[i], fext)
        assert _rel(full[i], ref) < 1e-10
    # contact forces in local contact frames give the same torques
    rng = np.random.default_rng(9)
    rots = np.stack([pin.exp3(rng.standard_normal(3)) for _ in pts])
    Floc = np.einsum("kji,nkj->nki", rots, F)
    assert np.allclose(joint_torques(m, Q, V, A, pts, Floc, rotations=rots), gam, atol=1e-9)
    # generalized force of the contacts equals J^T F with pinocchio's Jacobians
    Jt = generalized_contact_forces(m, Q[0], pts, F[0])
    pin.computeJointJacobians(m, d, Q[0])
    pin.updateFramePlacements(m, d)
    ref = np.zeros(m.nv)
    for (fr, off), f in zip(pts, F[0], strict=True):
        fid = m.getFrameId(fr)
        Jf = pin.getFrameJacobian(m, d, fid, pin.LOCAL_WORLD_ALIGNED)
        r = d.oMf[fid].rotation @ off
        ref += (Jf[:3] - np.cross(r, Jf[3:].T).T).T @ f
    assert _rel(Jt, ref) < 1e-10


def test_bad_inputs_raise():
    m = custom_model(0)
    q = np.zeros(m.nq)
    v = np.zeros(m.nv)
    with pytest.raises(InputError, match="q"):
        rnea(m, q[:-1], v, v)
    with pytest.raises(InputError, match="v"):
        rnea(m, q, np.zeros(m.nv + 1), v)
    with pytest.raises(InputError, match="a"):
        rnea(m, q, v, np.full(m.nv, np.nan))
    bad = q.copy()
    bad[3] = np.inf
    with pytest.raises(InputError, match="q"):
        split(m, bad, v, v)
    with pytest.raises(InputError, match="batch"):
        rnea(m, np.zeros((3, m.nq)), np.zeros((2, m.nv)), v)
    with pytest.raises(NotFoundError, match="f0"):
        frame_placement(m, q, "no_such_frame")
    with pytest.raises(InputError, match="model"):
        rnea("hrp2x", q, v, v)
    with pytest.raises(InputError, match="forces"):
        joint_torques(m, q, v, v, [("f0", np.zeros(3))], np.zeros((2, 3)))
    with pytest.raises(InputError, match="points"):
        contact_point_positions(m, q, [("f0", np.zeros(2))])
    mp = pin.Model()
    mp.addJoint(0, pin.JointModelPlanar(), pin.SE3.Identity(), "planar")
    with pytest.raises(InputError, match="JointModelPlanar"):
        rnea(mp, np.zeros(mp.nq), np.zeros(mp.nv), np.zeros(mp.nv))
