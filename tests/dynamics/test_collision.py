"""Self-collision sphere distances (repro.dynamics.collision) against Pinocchio frame
placements, finite differences, and across the scalar backends."""

from __future__ import annotations

import math

import casadi as ca
import numpy as np
import pinocchio as pin
import pytest

from repro import models, postures
from repro.curves.bspline import BSpline
from repro.dynamics import collision as col
from repro.errors import InputError, NotFoundError
from repro.scalars import taylor
from repro.scalars.intervals import Interval
from repro.scalars.taylor import Jet
from tests.helpers import finite_differences as fdiff

ORDER = 3


@pytest.fixture(scope="module", params=["hrp2", "talos"])
def robot(request):
    return models.load(request.param)


def _reference(robot, q, pairs):
    """Distances from Pinocchio's frame placements (oMf), computed independently."""
    d = robot.model.createData()
    pin.framesForwardKinematics(robot.model, d, q)
    out = []
    for p in pairs:
        ca_ = d.oMf[robot.frame_id(p.frame_a)].act(np.array(p.center_a))
        cb_ = d.oMf[robot.frame_id(p.frame_b)].act(np.array(p.center_b))
        out.append(np.linalg.norm(ca_ - cb_) - p.radius_a - p.radius_b)
    return np.array(out)


def _random_q(robot, rng, amp=0.3):
    q = robot.q0.copy()
    q[robot.n_base:] = np.clip(q[robot.n_base:] + amp * rng.standard_normal(robot.n_actuated),
                               robot.lower, robot.upper)
    q[:6] += 0.2 * rng.standard_normal(6)
    return q


def test_pairs_cover_the_collision_links(robot):
    pairs = col.sphere_pairs(robot)
    n = sum(len(robot.collision_spheres[a]) * len(robot.collision_spheres[b])
            for a, b in robot.collision_pairs)
    assert len(pairs) == n > 50
    assert {(p.frame_a, p.frame_b) for p in pairs} == set(robot.collision_pairs)


def test_float_distances_match_pinocchio_placements(robot):
    pairs = col.sphere_pairs(robot)
    rng = np.random.default_rng(0)
    qs = np.array([_random_q(robot, rng) for _ in range(4)])
    d = col.distances(robot, qs, pairs)  # batch (4, n_pairs)
    assert d.shape == (4, len(pairs))
    for k in range(4):
        assert np.max(np.abs(d[k] - _reference(robot, qs[k], pairs))) < 1e-12
    # the key posture's own record of its clearance (RobotModel.sphere_centers) agrees
    p = postures.hands_on_table(robot)
    dmin, _ = col.minimum_distance(robot, p.q)
    assert abs(dmin - p.min_collision_distance) < 1e-12
    assert dmin > 0


def test_interpenetration_gives_negative_distance(hrp2):
    # right arm straight down and rolled inward, within its joint limits: the hand and
    # forearm spheres enter the hip and waist spheres (joint limits alone do not prevent it)
    pairs = col.sphere_pairs(hrp2, [("rwp_link", "rhp_link"), ("re_link", "chest"),
                                    ("rwp_link", "waist")])
    q = hrp2.q0.copy()
    q[hrp2.q_index("rsp")] = 0.0
    q[hrp2.q_index("rsr")] = 0.1
    q[hrp2.q_index("re")] = 0.0
    assert hrp2.in_limits(q)
    d = col.distances(hrp2, q, pairs)
    assert np.allclose(d, _reference(hrp2, q, pairs), atol=1e-12)
    assert d.min() < -0.01 and d.max() > 0.0


def test_jacobian_matches_central_differences(robot):
    pairs = col.sphere_pairs(robot)
    rng = np.random.default_rng(1)
    for _ in range(3):
        q = _random_q(robot, rng)
        d, J = col.distance_jacobian(robot, q, pairs)
        assert np.max(np.abs(d - _reference(robot, q, pairs))) < 1e-12
        Jfd = fdiff.jacobian(lambda z: col.distances(robot, z, pairs), q)
        assert np.max(np.abs(J - Jfd)) < 1e-7 * max(1.0, np.max(np.abs(J)))
        # distances between links are invariant under a rigid motion of the whole robot:
        # the base columns vanish, the joint columns do not
        assert np.max(np.abs(J[:, :6])) < 1e-12
        assert np.max(np.abs(J[:, 6:])) > 0.1


def _poly_q(robot, seed):
    rng = np.random.default_rng(seed)
    A = 0.4 * rng.standard_normal((4, robot.nq))
    A[0] = _random_q(robot, rng, 0.2)
    return A


def _q_of_t(A, t):
    return sum(A[j] * t**j for j in range(A.shape[0]))


def _q_jet(A, t0, order):
    c = [sum(A[j] * math.comb(j, k) * t0 ** (j - k) for j in range(k, A.shape[0]))
         for k in range(order + 1)]
    return Jet(np.array(c))


def test_numpy_jets_are_the_taylor_coefficients(hrp2):
    pairs = col.sphere_pairs(hrp2)[::7]
    A = _poly_q(hrp2, 3)
    t0 = 0.3
    dj = col.distances(hrp2, _q_jet(A, t0, ORDER), pairs)
    c = np.asarray(dj.coefficients)
    # independent: derivatives of the float distances along q(t) by finite differences
    h = 1e-3
    f = [col.distances(hrp2, _q_of_t(A, t0 + k * h), pairs) for k in (-2, -1, 0, 1, 2)]
    d1 = (f[3] - f[1]) / (2 * h)
    d2 = (f[3] - 2 * f[2] + f[1]) / h**2
    d3 = (f[4] - 2 * f[3] + 2 * f[1] - f[0]) / (2 * h**3)
    assert np.max(np.abs(c[0] - f[2])) < 1e-12
    assert np.max(np.abs(c[1] - d1)) < 1e-5
    assert np.max(np.abs(c[2] - d2 / 2)) < 1e-4
    assert np.max(np.abs(c[3] - d3 / 6)) < 1e-3 * max(1.0, np.max(np.abs(c[3])))
    assert np.max(np.abs(c[3])) > 1e-2  # non-trivial third coefficients


def test_casadi_jets_equal_numpy_jets(hrp2):
    pairs = col.sphere_pairs(hrp2)[::11]
    A = _poly_q(hrp2, 4)
    qn = _q_jet(A, 0.2, ORDER)
    qs = taylor.sx_jet("q", ORDER, (hrp2.nq,))
    ds = col.distances(hrp2, qs, pairs)
    f = ca.Function("d", [ca.vertcat(*qs.coefficients.ravel().tolist())], [taylor.to_casadi(ds)])
    got = np.asarray(f(np.asarray(qn.coefficients).ravel())).reshape(ORDER + 1, len(pairs))
    ref = np.asarray(col.distances(hrp2, qn, pairs).coefficients)
    assert np.max(np.abs(got - ref)) < 1e-12


def test_interval_jets_enclose_numpy_jets(hrp2):
    pairs = col.sphere_pairs(hrp2)[::9]
    A = _poly_q(hrp2, 5)
    qn = _q_jet(A, 0.1, ORDER)
    c = np.asarray(qn.coefficients)
    qi = Jet(Interval(c - 1e-9, c + 1e-9))
    enc = col.distances(hrp2, qi, pairs).coefficients
    ref = np.asarray(col.distances(hrp2, qn, pairs).coefficients)
    assert np.all(enc.contains(ref))
    assert np.max(np.asarray(enc.hi - enc.lo)) < 1e-4  # and not vacuous


def _spline_case(robot, n_ctrl=6, T=2.0, per_span=2, seed=6):
    sp = BSpline(3, n_ctrl, T)
    bp = sp.breakpoints
    edges = np.unique(np.concatenate([np.linspace(bp[i], bp[i + 1], per_span + 1)
                                      for i in range(len(bp) - 1)]))
    rng = np.random.default_rng(seed)
    P = robot.q0[None, :] + 0.15 * rng.standard_normal((n_ctrl, robot.nq))
    return sp, edges, P


def test_distance_polynomials_chebyshev_values_and_jacobian(hrp2):
    pairs = col.sphere_pairs(hrp2)[::5]
    sp, edges, P = _spline_case(hrp2)
    dp = col.DistancePolynomials(hrp2, sp, edges, 4, pairs)
    C = dp.values(P)
    assert C.shape == (len(edges) - 1, 5, len(pairs))
    # dense check against the float distances along the spline
    t = np.linspace(0, sp.duration, 301)
    Q = np.asarray(sp.evaluate(P, t))
    ref = col.distances(hrp2, Q, pairs)
    err = np.max(np.abs(dp.evaluate(C, t) - ref))
    assert err < 1e-4  # interpolation error at order 4 on 0.25 s intervals
    # Taylor path: coefficients 0 and 1 are the value and the rate at each interval start
    Cn = col.DistancePolynomials(hrp2, sp, edges, 4, pairs, path="numpy").values(P)
    e0 = edges[:-1]
    h = 1e-6
    assert np.max(np.abs(Cn[:, 0] - col.distances(hrp2, np.asarray(sp.evaluate(P, e0)),
                                                  pairs))) < 1e-12
    rate = (col.distances(hrp2, np.asarray(sp.evaluate(P, e0 + h)), pairs)
            - col.distances(hrp2, np.asarray(sp.evaluate(P, np.maximum(e0 - h, 0.0))), pairs))
    rate /= (e0 + h - np.maximum(e0 - h, 0.0))[:, None]
    assert np.max(np.abs(Cn[1:, 1] - rate[1:])) < 1e-5
    # Jacobian against central differences of the values
    C2, J = dp.jacobian(P)
    assert np.max(np.abs(C2 - C)) < 1e-12
    rng = np.random.default_rng(7)
    dP = rng.standard_normal(P.shape)
    fd = fdiff.directional(dp.values, P, dP)
    assert np.max(np.abs(J @ dP.ravel() - fd)) < 1e-6 * max(1.0, np.max(np.abs(fd)))
    # sparsity: control-point windows x the dofs of each pair, and nothing outside
    assert J.nnz == (len(edges) - 1) * 5 * (sp.degree + 1) * int(dp.support.sum())
    assert not dp.support[:, :6].any() and dp.support.sum() < 0.5 * dp.support.size
    Jfull = np.zeros(J.shape)
    rows = np.arange(J.shape[0])[:, None]
    cols = np.arange(J.shape[1])[None, :]
    in_support = dp.support[rows % len(pairs), cols % hrp2.nq]
    for c in range(J.shape[1]):  # FD of columns, compared where the pattern says zero
        if c % 7 == 0:  # (a large step: outside the support the function is exactly constant)
            e = np.zeros(P.size)
            e[c] = 1e-3
            Jfull[:, c] = (dp.values(P + e.reshape(P.shape)) - dp.values(P - e.reshape(P.shape))
                           ).ravel() / 2e-3
    assert np.max(np.abs(np.where(in_support, 0.0, Jfull))) < 1e-7 * np.max(np.abs(Jfull))
    assert np.max(np.abs(np.where(in_support, Jfull, 0.0))) > 1e-2


def test_bad_inputs_are_named(hrp2):
    with pytest.raises(NotFoundError, match="nope"):
        col.sphere_pairs(hrp2, [("nope", "chest")])
    with pytest.raises(InputError, match="pairs"):
        col.distances(hrp2, hrp2.q0, [])
    with pytest.raises(InputError, match="itself"):
        col.sphere_pairs(hrp2, [("chest", "chest")])
    sp, edges, P = _spline_case(hrp2)
    with pytest.raises(NotFoundError):
        col.DistancePolynomials(hrp2, sp, edges, 4, path="casadi")
    dp = col.DistancePolynomials(hrp2, sp, edges, 2, col.sphere_pairs(hrp2)[:3])
    with pytest.raises(InputError, match="P"):
        dp.values(P[:-1])
