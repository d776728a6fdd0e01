"""The 3D flexing scenario files (issue 9): they load, state what the issue asks,
and every key posture they name solves, balanced, on its robot."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from repro import models, postures
from repro.curves.bspline import BSpline
from repro.motion import scenario

FILES = {"flexing-hrp2": ("hrp2", 0.60, 0.45), "flexing-talos": ("talos", 0.68, 0.51),
         "flexing-g1": ("g1", 0.51, 0.39), "flexing-icub": ("icub", 0.41, 0.30)}
#: Peak base-wrench departure from static of a quintic 1 s reach, as the files state it.
DYNAMIC_RATIO = {"flexing-hrp2": 0.10, "flexing-talos": 0.10, "flexing-g1": 0.079,
                 "flexing-icub": 0.080}
FEET = ("r_foot", "l_foot")
HANDS = ("r_hand", "l_hand")


@pytest.fixture(scope="module", params=sorted(FILES))
def case(request):
    name = request.param
    sc = scenario.shipped(name)
    robot = models.load(sc.robot)
    solved = {}
    for kp in sc.postures.values():
        key = (kp.posture, tuple(sorted(kp.params.items())))
        if key not in solved:
            solved[key] = postures.get(kp.posture, robot, **kp.params)
    post = {k: solved[(kp.posture, tuple(sorted(kp.params.items())))]
            for k, kp in sc.postures.items()}
    return name, sc, robot, post


@pytest.mark.parametrize("quick", [False, True])
@pytest.mark.parametrize("name", sorted(FILES))
def test_scenario_states_the_flexing_motion(name, quick):
    sc = scenario.shipped(name, quick=quick)
    rname, height, distance = FILES[name]
    assert sc.robot == rname
    assert sc.physics["mu"] == 0.3
    assert 3.0 <= sc.duration <= 4.0
    # phases: feet -> feet + both hands -> feet, contiguous over [0, duration]
    assert [set(p.contacts) for p in sc.phases] == [set(FEET), set(FEET + HANDS), set(FEET)]
    assert sc.phases[0].start == 0.0 and sc.phases[-1].end == sc.duration
    for c in FEET + HANDS:
        assert sc.contacts[c].normal == (0.0, 0.0, 1.0)  # floor and table top, horizontal
    # start/end half-sitting with rest, hands-on-table at the table stated in the docstring
    assert sc.postures[sc.boundary["start"]].posture == "half_sitting"
    assert sc.postures[sc.boundary["end"]].posture == "half_sitting"
    assert sc.boundary["rest"] is True
    tables = [kp.params for kp in sc.postures.values() if kp.posture == "hands_on_table"]
    assert tables and all(p == {"height": height, "distance": distance} for p in tables)
    assert models.load(rname).posture_defaults.table == (height, distance)
    # the hand key postures sit at the contact switches
    on = sorted(kp.time for kp in sc.postures.values() if kp.posture == "hands_on_table")
    assert on == [sc.phases[1].start, sc.phases[1].end]
    # contact switches are knots of the B-spline (one set of breakpoints)
    spl = BSpline(sc.spline["degree"], sc.spline["n_ctrl"], sc.duration)
    for p in sc.phases[1:]:
        assert np.min(np.abs(spl.breakpoints - p.start)) < 1e-12
    # rest at both ends pins the first and last degree control points to half-sitting;
    # none of them may act during the hands phase (else the hands cannot hold still)
    t_hands = np.linspace(sc.phases[1].start, sc.phases[1].end, 41)
    Bh = np.asarray(spl.basis(t_hands, 0))
    d = sc.spline["degree"]
    assert np.max(np.abs(Bh[:, :d])) < 1e-12 and np.max(np.abs(Bh[:, -d:])) < 1e-12


def test_key_postures_solve_and_are_balanced(case):
    name, sc, robot, post = case
    _, height, distance = FILES[name]
    for k, p in post.items():
        assert p.residual < 1e-6, k
        assert p.balanced, k                       # CoM margin > 0 and balance LP strictly feasible
        assert robot.in_limits(p.q), k
        assert p.min_collision_distance > 0.0, k   # no sphere pair intersects
        assert p.closed_form_cone_violation is not None and p.closed_form_cone_violation < 1e-9
    hs = post[sc.boundary["start"]]
    lean = post["lean_in"]
    # the hands reach the table top, `distance` ahead of the sole frames' midpoint (independent
    # recomputation with Pinocchio's frame placements, not the posture's own record)
    mid = np.mean([robot.frame_placement(lean.q, robot.contact(c).frame).translation
                   for c in ("r_sole", "l_sole")], axis=0)  # sole frames, below the ankles
    for h in HANDS:
        p = robot.contact_points(lean.q, h)[0]
        assert abs(p[2] - height) < 1e-6
        assert abs(p[0] - mid[0] - distance) < 1e-6
        assert np.linalg.norm(p - robot.contact_points(hs.q, h)[0]) > 0.15  # the hands travel
    # feet do not move between the key postures
    for s in ("r_sole", "l_sole"):
        assert np.max(np.abs(robot.contact_points(lean.q, s) - robot.contact_points(hs.q, s))) \
            < 1e-6
        assert np.max(np.abs(robot.contact_points(hs.q, s)[:, 2])) < 1e-6


def _quintic_dynamicness(robot, q0, q1, T, n=101) -> float:
    """Peak ||D2 - D2_static|| / ||D2_static|| of a quintic time-scaling q0 -> q1 over T [s]."""
    m, d = robot.model, robot.model.createData()
    dq, worst = q1 - q0, 0.0
    for s in np.linspace(0.0, 1.0, n):
        p = 10 * s**3 - 15 * s**4 + 6 * s**5
        dp = (30 * s**2 - 60 * s**3 + 30 * s**4) / T
        ddp = (60 * s - 180 * s**2 + 120 * s**3) / T**2
        q = q0 + p * dq
        D = pin.rnea(m, d, q, dp * dq, ddp * dq)[:6].copy()
        Ds = pin.rnea(m, d, q, np.zeros(m.nv), np.zeros(m.nv))[:6].copy()
        worst = max(worst, np.linalg.norm(D - Ds) / np.linalg.norm(Ds))
    return worst


def test_timing_claim_in_the_files(case):
    """The files justify their 1.0 s transitions by a peak base-wrench departure of 10 %
    from static for a quintic reach; recompute it (and that it falls with the duration)."""
    name, sc, robot, post = case
    T = sc.phases[0].end - sc.phases[0].start
    q0, q1 = post[sc.boundary["start"]].q, post["lean_in"].q
    r = _quintic_dynamicness(robot, q0, q1, T)
    stated = DYNAMIC_RATIO[name]
    assert abs(r - stated) < 0.01
    assert _quintic_dynamicness(robot, q0, q1, 1.5 * T) < 0.5 * r
