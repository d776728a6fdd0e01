"""Tests of repro.postures: targets reached, limits, static balance checked against
independent references (a second LP solver, Pinocchio forward kinematics)."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.optimize import linprog

import repro.models as models
from repro import postures
from repro.errors import InputError, NotFoundError, SolverError

CASES = [
    ("half_sitting", "hrp2", {}), ("hands_on_table", "hrp2", {}),
    ("hands_on_table", "hrp2", {"height": 0.75, "distance": 0.35}),
    ("hands_on_wall", "hrp2", {}),
    ("half_sitting", "hrp2_2d", {}), ("hands_on_table", "hrp2_2d", {}),
    ("hands_on_wall", "hrp2_2d", {}), ("sitting_on_chair", "hrp2_2d", {}),
    ("sitting_on_chair", "hrp2_2d", {"seat_height": 0.40, "seat_x": -0.25}),
    ("half_sitting", "talos", {}), ("hands_on_table", "talos", {}),
]


@pytest.fixture(scope="module")
def solved():
    return {(n, r, tuple(sorted(p.items()))): postures.get(n, r, **p) for n, r, p in CASES}


@pytest.mark.parametrize("case", CASES, ids=lambda c: f"{c[0]}-{c[1]}-{len(c[2])}")
def test_posture_reaches_targets_within_limits(solved, case):
    name, rname, params = case
    p = solved[(name, rname, tuple(sorted(params.items())))]
    robot = models.load(rname)
    assert p.robot == rname and p.name == name
    # independent recomputation of the contact points by forward kinematics
    for contact, target in p.targets.items():
        pts = robot.contact_points(p.q, contact)[: len(target)]
        assert np.abs(pts - target).max() < 1e-6
    assert p.residual < 1e-6
    a = robot.actuated(p.q)
    assert np.all(a >= robot.lower) and np.all(a <= robot.upper)
    # key postures keep LIMIT_MARGIN from the limits (the references already do)
    assert np.min(np.minimum(a - robot.lower, robot.upper - a)) >= postures.LIMIT_MARGIN - 1e-9
    assert p.com_margin >= 0.02 - 1e-7
    assert p.balanced
    # CoM reported equals Pinocchio's
    assert np.allclose(p.com, robot.com(p.q))
    if p.min_collision_distance is not None:
        assert p.min_collision_distance >= 0.005 - 1e-7


def test_parameters_change_the_targets(solved):
    p = solved[("hands_on_table", "hrp2", (("distance", 0.35), ("height", 0.75)))]
    assert np.allclose(p.reached["r_hand"][0, 2], 0.75, atol=1e-9)
    assert np.allclose(p.reached["l_hand"][0, 2], 0.75, atol=1e-9)
    feet_mid = 0.5 * (p.reached["r_sole"].mean(0) + p.reached["l_sole"].mean(0))
    sole_mid_x = 0.5 * (models.load("hrp2").frame_placement(p.q, "r_sole").translation[0]
                        + models.load("hrp2").frame_placement(p.q, "l_sole").translation[0])
    assert p.reached["r_hand"][0, 0] - sole_mid_x == pytest.approx(0.35, abs=1e-9)
    assert feet_mid[2] == pytest.approx(0.0, abs=1e-9)
    s = solved[("sitting_on_chair", "hrp2_2d", (("seat_height", 0.40), ("seat_x", -0.25)))]
    assert np.allclose(s.reached["seat"][:, 2], 0.40, atol=1e-9)


def test_half_sitting_hrp2_statically_balanced(solved):
    """CoM inside the sole polygon; forces in the μ = 0.3 cones (LP and closed form)."""
    p = solved[("half_sitting", "hrp2", ())]
    robot = models.load("hrp2")
    # joint angles are the published ones (only the base height moves, by < 1e-5 m)
    assert np.abs(robot.actuated(p.q) - robot.actuated(robot.q0)).max() < 1e-4
    assert abs(p.q[2] - 0.648702) < 1e-5
    # CoM inside the polygon: check against an independent point-in-hull test (LP
    # feasibility of a convex combination of the sole corners)
    corners = np.vstack([p.reached["r_sole"], p.reached["l_sole"]])[:, :2]
    res = linprog(np.zeros(8), A_eq=np.vstack([corners.T, np.ones(8)]),
                  b_eq=np.append(p.com[:2], 1.0), bounds=[(0, None)] * 8, method="highs-ipm")
    assert res.status == 0
    assert p.mu == 0.3
    # LP forces: balance the weight and lie in the exact cones
    F = np.vstack([p.lp_forces["r_sole"], p.lp_forces["l_sole"]])
    W = robot.total_mass * postures.G
    assert np.allclose(F.sum(0), [0, 0, W], atol=1e-6 * W)
    pts = np.vstack([p.reached["r_sole"], p.reached["l_sole"]])
    moment = np.cross(pts, F).sum(0) - np.cross(p.com, [0, 0, W])
    assert np.abs(moment).max() < 1e-6 * W
    assert np.all(np.linalg.norm(F[:, :2], axis=1) <= 0.3 * F[:, 2] + 1e-9)
    assert np.all(F[:, 2] > 0)
    if p.closed_form_forces is not None:  # repro.contact present: paper's forces in cones
        assert p.closed_form_cone_violation == pytest.approx(0.0, abs=1e-9)


def test_balance_lp_detects_imbalance():
    """CoM outside the feet: no balancing forces (force margin <= 0)."""
    pts = np.array([[0.1, 0.1, 0], [0.1, -0.1, 0], [-0.1, -0.1, 0], [-0.1, 0.1, 0.0]])
    nrm = np.tile([0, 0, 1.0], (4, 1))
    s_in, F = postures.balance_lp(pts, nrm, np.array([0.0, 0, 0.8]), 50.0, 0.3)
    s_out, _ = postures.balance_lp(pts, nrm, np.array([0.15, 0, 0.8]), 50.0, 0.3)
    assert s_in > 0 and s_out <= 0
    # symmetric stance: the optimum is the equal vertical share W/4, whose smallest
    # slack is the pyramid facet's (mu/sqrt 2) W/4
    assert s_in == pytest.approx(0.3 / np.sqrt(2) * 50.0 * postures.G / 4, rel=1e-6)
    assert np.allclose(F[:, 2], 50.0 * postures.G / 4, rtol=1e-6)
    # a vertical wall alone cannot hold the weight with mu = 0.3
    wall = np.array([[0.3, 0.1, 1.0], [0.3, -0.1, 1.0], [0.3, 0.1, 0.8], [0.3, -0.1, 0.8]])
    s_wall, _ = postures.balance_lp(wall, np.tile([-1.0, 0, 0], (4, 1)),
                                    np.array([0.0, 0, 0.8]), 50.0, 0.3)
    assert s_wall <= 0


def test_infeasible_target_raises():
    with pytest.raises(SolverError):
        postures.hands_on_table("hrp2_2d", height=1.9, distance=1.5)


def test_unknown_names_list_valid_ones():
    with pytest.raises(NotFoundError) as e:
        postures.get("handstand", "hrp2")
    for n in postures.names():
        assert n in str(e.value)
    with pytest.raises(NotFoundError):
        postures.solve("hrp2", [postures.Target("r_foot", np.zeros(3), np.eye(3))])
    with pytest.raises(InputError):
        postures.sitting_on_chair("hrp2")
    with pytest.raises(InputError):
        postures.hands_on_table("hrp2", height=-1.0)


def _closed_form_violation(points, normals, com, mass, mu):
    """Independent recomputation through repro.contact's scalar closed form."""
    from repro.contact import Contact, closed_form, frame_from_normal, weight_wrench

    cs = [Contact(position=p, rotation=frame_from_normal(n), mu=mu)
          for p, n in zip(points, normals, strict=True)]
    F = closed_form(cs, weight_wrench(mass, com, postures.G))
    return max(float(np.max(np.linalg.norm(F[:, :2], axis=1) - mu * F[:, 2])),
               float(np.max(-F[:, 2])))


@pytest.mark.parametrize("case", [c for c in CASES if c[0] != "hands_on_wall"
                                  and c[1] != "hrp2_2d"], ids=lambda c: f"{c[0]}-{c[1]}")
def test_closed_form_static_forces_in_cones(solved, case):
    pytest.importorskip("repro.contact")
    name, rname, params = case
    p = solved[(name, rname, tuple(sorted(params.items())))]
    robot = models.load(rname)
    pts = np.vstack(list(p.reached.values()))
    nrm = np.vstack([np.repeat(p.normals[k][None], len(v), 0) for k, v in p.reached.items()])
    assert _closed_form_violation(pts, nrm, p.com, robot.total_mass, p.mu) <= 1e-9
    assert p.closed_form_cone_violation <= 1e-9


def test_wall_stance_closed_form_never_admissible():
    """No CoM position lets the closed form (β = α = 1) hold the wall stance: the LP
    says so, and a grid of CoM positions through the scalar closed form agrees."""
    pytest.importorskip("repro.contact")
    robot = models.load("hrp2")
    p = postures.hands_on_wall(robot)
    targets = postures.targets_of(robot, p)
    assert postures.closed_form_feasible_com(robot, targets) < 0
    pts = np.vstack(list(p.reached.values()))
    nrm = np.vstack([np.repeat(p.normals[k][None], len(v), 0) for k, v in p.reached.items()])
    for cx in np.linspace(-0.3, 0.6, 10):
        for cy in np.linspace(-0.2, 0.2, 5):
            v = _closed_form_violation(pts, nrm, np.array([cx, cy, 0.8]), robot.total_mass, 0.3)
            assert v > 0
    feet = [t for t in targets if "sole" in t.contact]
    assert postures.closed_form_feasible_com(robot, feet) > 0


@pytest.mark.parametrize("case", CASES, ids=lambda c: f"{c[0]}-{c[1]}-{len(c[2])}")
def test_static_torques_match_pinocchio_and_respect_limits(solved, case):
    """Posture.static_torque equals pin.rnea(q, 0, 0, fext) with the contact forces as
    external forces; its base rows vanish (equilibrium); closed-form postures keep
    the static torques within TORQUE_FRACTION of the limits."""
    import pinocchio as pin

    name, rname, params = case
    p = solved[(name, rname, tuple(sorted(params.items())))]
    robot = models.load(rname)
    m, d = robot.model, robot.model.createData()
    pin.framesForwardKinematics(m, d, p.q)
    fext = [pin.Force.Zero() for _ in range(m.njoints)]
    for k, pts in p.reached.items():
        if p.torque_forces == "closed_form":
            Fl = p.closed_form_forces[k]
            n = p.normals[k]
            if robot.base == "planar":
                t = np.array([n[2], 0.0, -n[0]])
                Fw = Fl[:, :1] * t + Fl[:, 2:] * n
            else:
                from repro.contact import frame_from_normal
                Fw = Fl @ frame_from_normal(n).T
        else:
            Fw = p.lp_forces[k]
        jid = m.frames[robot.frame_id(robot.contact(k).frame)].parentJoint
        oMj = d.oMi[jid]
        for x, f in zip(pts, Fw, strict=True):
            fl = oMj.rotation.T @ f
            fext[jid] += pin.Force(fl, np.cross(oMj.actInv(x), fl))
    z = np.zeros(m.nv)
    tau = pin.rnea(m, d, p.q, z, z, fext)
    assert np.allclose(tau, p.static_torque, atol=1e-8 * np.abs(tau).max())
    assert np.abs(tau[: robot.n_base]).max() < 1e-8 * robot.total_mass * postures.G
    if p.torque_forces == "closed_form":
        assert p.torque_ratio <= postures.TORQUE_FRACTION + 1e-9
