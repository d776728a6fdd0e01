"""3D contact residuals on minimal coordinates (repro.contact.pose) and the
Chebyshev configuration-polynomial path (repro.dynamics.kinematic_polynomials)."""

from __future__ import annotations

import math

import casadi as ca
import numpy as np
import pinocchio as pin
import pytest

from repro import models, postures
from repro.contact import pose as c3
from repro.curves.bspline import BSpline
from repro.errors import InputError
from repro.scalars import taylor
from repro.scalars.intervals import Interval
from repro.scalars.taylor import Jet
from tests.helpers import finite_differences as fdiff

CONTACTS = ["r_sole", "l_sole", "r_hand", "l_hand"]


@pytest.fixture(scope="module")
def setup():
    robot = models.load("hrp2")
    q = postures.hands_on_table(robot).q
    return robot, q, c3.targets_at(robot, q, CONTACTS)


def test_residuals_vanish_at_the_stance_and_match_pinocchio(setup):
    robot, q, tg = setup
    assert [t.n_rows for t in tg] == [6, 6, 3, 3]
    assert np.max(np.abs(c3.pose_residuals(robot, q, tg))) < 1e-14
    rng = np.random.default_rng(0)
    q2 = q + 0.1 * rng.standard_normal(robot.nq)
    y = c3.pose_residuals(robot, q2, tg)
    d = robot.model.createData()
    pin.framesForwardKinematics(robot.model, d, q2)
    r0 = 0
    for t in tg:
        M = d.oMf[robot.frame_id(t.frame)]
        if t.kind == "placement":
            assert np.allclose(y[r0:r0 + 3], M.translation - t.position, atol=1e-14)
            phi = pin.log3(np.asarray(t.rotation).T @ M.rotation)  # rotation vector
            th = np.linalg.norm(phi)
            assert np.allclose(y[r0 + 3:r0 + 6], math.sin(th) * phi / th, atol=1e-13)
        else:
            assert np.allclose(y[r0:r0 + 3], M.act(np.array(t.local_point)) - t.position,
                               atol=1e-14)
        r0 += t.n_rows
    assert np.max(np.abs(y)) > 0.01


def test_jacobian_matches_differences_and_is_minimal(setup):
    robot, q, tg = setup
    rng = np.random.default_rng(1)
    q2 = q + 0.1 * rng.standard_normal(robot.nq)
    y, J = c3.pose_jacobian(robot, q2, tg)
    assert np.allclose(y, c3.pose_residuals(robot, q2, tg), atol=1e-14)
    Jfd = fdiff.jacobian(lambda z: c3.pose_residuals(robot, z, tg), q2)
    assert np.max(np.abs(J - Jfd)) < 1e-8
    # minimal coordinates: 18 rows of rank 18; the 10 contact points' 30 coordinates
    # (Eq. 6 on every point) have the same rank 18: 12 redundant rows
    assert np.linalg.matrix_rank(J) == J.shape[0] == 18
    Jpts = np.vstack([_point_jac(robot, q2, c) for c in CONTACTS])  # differences: tol 1e-6
    assert Jpts.shape[0] == 30 and np.linalg.matrix_rank(Jpts, tol=1e-6) == 18
    assert np.linalg.matrix_rank(J, tol=1e-6) == 18


def _point_jac(robot, q, contact):
    return fdiff.jacobian(lambda z: robot.contact_points(z, contact), q)


def test_jets_on_every_backend(setup):
    robot, q, tg = setup
    rng = np.random.default_rng(2)
    A = 0.3 * rng.standard_normal((4, robot.nq))
    A[0] = q
    order, t0 = 3, 0.2
    c = np.array([sum(A[j] * math.comb(j, k) * t0 ** (j - k) for j in range(k, 4))
                  for k in range(order + 1)])
    qn = Jet(c)
    yn = np.asarray(c3.pose_residuals(robot, qn, tg).coefficients)
    f = [c3.pose_residuals(robot, sum(A[j] * (t0 + s) ** j for j in range(4)), tg)
         for s in (-1e-4, 0.0, 1e-4)]
    assert np.max(np.abs(yn[0] - f[1])) < 1e-13
    assert np.max(np.abs(yn[1] - (f[2] - f[0]) / 2e-4)) < 1e-6
    assert np.max(np.abs(yn[2] - (f[2] - 2 * f[1] + f[0]) / 2e-8)) < 1e-4
    qs = taylor.sx_jet("q", order, (robot.nq,))
    ys = c3.pose_residuals(robot, qs, tg)
    fn = ca.Function("y", [ca.vertcat(*qs.coefficients.ravel().tolist())], [taylor.to_casadi(ys)])
    got = np.asarray(fn(c.ravel())).reshape(order + 1, -1)
    assert np.max(np.abs(got - yn)) < 1e-12
    enc = c3.pose_residuals(robot, Jet(Interval(c - 1e-9, c + 1e-9)), tg).coefficients
    assert np.all(enc.contains(yn)) and np.max(np.asarray(enc.hi - enc.lo)) < 1e-4


def test_pose_polynomials_jacobian_and_support(setup):
    robot, q, tg = setup
    sp = BSpline(3, 6, 2.0)
    edges = np.linspace(0, 2.0, 7)
    rng = np.random.default_rng(3)
    P = q[None] + 0.05 * rng.standard_normal((6, robot.nq))
    pp = c3.PosePolynomials(robot, sp, edges, 4, tg)
    C, J = pp.jacobian(P)
    assert np.max(np.abs(C - pp.values(P))) < 1e-12
    t = np.linspace(0, 2.0, 101)
    ref = c3.pose_residuals(robot, np.asarray(sp.evaluate(P, t)), tg)
    assert np.max(np.abs(pp.cheb.evaluate(C, t) - ref)) < 1e-4
    dP = rng.standard_normal(P.shape)
    fd = (pp.values(P + 1e-6 * dP) - pp.values(P - 1e-6 * dP)).ravel() / 2e-6
    assert np.max(np.abs(J @ dP.ravel() - fd)) < 1e-6 * max(1.0, np.max(np.abs(fd)))
    # a foot does not depend on the arms, a hand does not depend on the legs
    arm = robot.q_index("rsp")
    leg = robot.q_index("lk")
    assert not pp.support[:12, arm].any() and pp.support[:6, robot.q_index("rk")].all()
    assert pp.support[12:15, arm].all() and not pp.support[12:, leg].any()
    assert pp.support[:, :6].all()  # the base moves everything


def test_bad_targets():
    robot = models.load("hrp2")
    with pytest.raises(InputError, match="targets"):
        c3.pose_residuals(robot, robot.q0, [])
    # a planar robot's targets lie in its plane (the contact model keeps the in-plane rows)
    r2 = models.load("hrp2_2d")
    t, = c3.targets_at(r2, r2.q0, ["sole"])
    assert t.kind == "placement" and abs(t.position[1]) < 1e-12
    assert np.allclose(c3.pose_residuals(r2, r2.q0, [t]), 0.0, atol=1e-12)
    # a target from explicit points: the least-squares placement (2 points: about y)
    w = r2.contact_points(r2.q0, "sole") + np.array([0.05, 0.0, 0.0])
    tp = c3.target_from_points(r2, "sole", w)
    assert np.allclose(np.asarray(tp.position), np.asarray(t.position) + [0.05, 0, 0], atol=1e-9)
    with pytest.raises(InputError, match="rigid"):
        c3.target_from_points(r2, "sole", w * 2.0)
