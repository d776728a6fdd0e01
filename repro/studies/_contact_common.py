"""Shared by the contact experiments: flexing postures, the flexing-like motion, stances.

Postures come from :mod:`repro.postures` when it provides a hands-on-table
posture; otherwise they are computed here by a damped least-squares inverse
kinematics with Pinocchio (feet kept at their half-sitting placements, both
hand points on a horizontal table, centre of mass placed horizontally at a
target), and the run records which source was used.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from repro.contact import Contact, weight_wrench
from repro.contact.stances import stance_from_model
from repro.errors import SolverError
from repro.units import GRAVITY

#: Table in front of the robot, relative to the centre of the feet [m]:
#: distance of the hand points ahead, height, lateral half-distance of the hands.
#: (ahead and height are the robots' posture_defaults.table; half_width is used by the IK fallback)
TABLE = {
#: touch_com / lean_com: CoM x ahead of the feet centre in the two hands-on-table postures.
    "hrp2": {"ahead": 0.45, "height": 0.60, "half_width": 0.22, "touch_com": 0.09,
             "lean_com": 0.14},
    "talos": {"ahead": 0.51, "height": 0.68, "half_width": 0.29, "touch_com": 0.10,
              "lean_com": 0.15},
}
FEET = ("l_sole", "r_sole")
HANDS = ("l_hand", "r_hand")


def _feet_centre(robot, q) -> np.ndarray:
    pts = np.vstack([robot.contact_points(q, f) for f in FEET])
    return pts.mean(0)


def ik_hands_on_table(robot, com_ahead: float, table: dict | None = None,
                      tol: float = 1e-6) -> np.ndarray:
    """A posture with both hand points on the table and the CoM ahead of the feet.

    The CoM is ``com_ahead`` [m] ahead of the feet centre (feet at their q0
    placements).

    Bounded nonlinear least squares (``scipy.optimize.least_squares``, analytic
    Pinocchio Jacobians) on the task residuals [feet 6D; hands 3D; CoM xy],
    weighted 1, plus a 1e-2-weighted pull towards q0 that selects one posture
    among the redundant ones; joint limits as bounds.

    Raises:
        SolverError: a task is missed by more than ``tol`` [m].
    """
    import scipy.optimize

    table = table or TABLE[robot.name]
    model = robot.model
    data = model.createData()
    q0 = robot.q0.copy()
    c0 = _feet_centre(robot, q0)
    feet = {f: robot.frame_placement(q0, robot.contact(f).frame).copy() for f in FEET}
    targets = {
        h: np.array([c0[0] + table["ahead"], c0[1] + s * table["half_width"], table["height"]])
        for h, s in zip(HANDS, (1.0, -1.0), strict=True)
    }
    com_target = c0[:2] + np.array([com_ahead, 0.0])
    nb = robot.n_base
    lo = np.r_[np.full(nb, -np.inf), robot.lower]
    hi = np.r_[np.full(nb, np.inf), robot.upper]
    reg = 1e-2

    def tasks(q):
        pin.forwardKinematics(model, data, q)
        pin.updateFramePlacements(model, data)
        pin.computeJointJacobians(model, data, q)
        rows, errs = [], []
        for f in FEET:
            fid = robot.frame_id(robot.contact(f).frame)
            M = data.oMf[fid]
            errs.append(pin.log6(feet[f].actInv(M)).vector)
            J = pin.getFrameJacobian(model, data, fid, pin.ReferenceFrame.LOCAL)
            rows.append(pin.Jlog6(feet[f].actInv(M)) @ J)
        for h in HANDS:
            cf = robot.contact(h)
            fid = robot.frame_id(cf.frame)
            M = data.oMf[fid]
            p = M.act(cf.points[0])
            J6 = pin.getFrameJacobian(model, data, fid, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)
            rows.append(J6[:3] - pin.skew(p - M.translation) @ J6[3:])
            errs.append(p - targets[h])
        com = pin.centerOfMass(model, data, q)
        rows.append(pin.jacobianCenterOfMass(model, data, q)[:2])
        errs.append(com[:2] - com_target)
        return np.concatenate(errs), np.vstack(rows)

    def fun(q):
        e, _ = tasks(q)
        return np.concatenate([e, reg * (q - q0)])

    def jac(q):
        _, J = tasks(q)
        return np.vstack([J, reg * np.eye(model.nv)])

    x0 = np.clip(q0, lo + 1e-9, hi - 1e-9)
    r = scipy.optimize.least_squares(fun, x0, jac=jac, bounds=(lo, hi), xtol=1e-12,
                                     ftol=1e-12, gtol=1e-12, max_nfev=400)
    # polish the tasks exactly (regularisation off), staying close to the solution
    q = r.x
    for _ in range(20):
        e, J = tasks(q)
        if np.abs(e).max() < 1e-10:
            break
        q = np.clip(q - np.linalg.lstsq(J, e, rcond=None)[0], lo, hi)
    e, _ = tasks(q)
    err = float(np.abs(e).max())
    if err > tol:
        raise SolverError(f"hands-on-table IK for {robot.name} did not reach the tasks",
                          f"max task error {err:.2e} m")
    return q


@dataclass
class FlexingPostures:
    standing: np.ndarray
    touch: np.ndarray
    lean: np.ndarray
    source: str


@functools.cache
def _postures(name: str) -> FlexingPostures:
    import repro.models as models
    robot = models.load(name)
    table = TABLE[name]
    c0x = _feet_centre(robot, robot.q0)[0]
    try:
        from repro import postures
        hs = postures.half_sitting(name)
        touch = postures.hands_on_table(name, height=table["height"], distance=table["ahead"],
                                        com_x=c0x + table["touch_com"])
        lean = postures.hands_on_table(name, height=table["height"], distance=table["ahead"],
                                       com_x=c0x + table["lean_com"])
        return FlexingPostures(hs.q.copy(), touch.q.copy(), lean.q.copy(),
                               "repro.postures (half_sitting, hands_on_table with com_x = "
                               f"feet centre + {table['touch_com']} m and "
                               f"+ {table['lean_com']} m)")
    except (ImportError, SolverError) as e:
        touch = ik_hands_on_table(robot, com_ahead=table["touch_com"], table=table)
        lean = ik_hands_on_table(robot, com_ahead=table["lean_com"], table=table)
        return FlexingPostures(robot.q0.copy(), touch, lean,
                               f"IK in repro.studies._contact_common (repro.postures failed: {e})")


def flexing_postures(robot) -> FlexingPostures:
    """Half-sitting, hands on the table with the CoM over the feet, leaning (CoM ahead).

    From :mod:`repro.postures` (IK + static balance) when it solves them, else
    from :func:`ik_hands_on_table`; ``.source`` says which.  Cached per robot.
    """
    return _postures(robot.name)


def smooth(s: np.ndarray):
    """Quintic blend 10s³ − 15s⁴ + 6s⁵ and its first two derivatives (zero at both ends)."""
    return (10 * s**3 - 15 * s**4 + 6 * s**5, 30 * s**2 - 60 * s**3 + 30 * s**4,
            60 * s - 180 * s**2 + 120 * s**3)


#: phases of the flexing-like motion: (from, to, duration [s], hands in contact)
def motion_phases(p: FlexingPostures):
    return [(p.standing, p.touch, 1.6, False), (p.touch, p.lean, 1.2, True),
            (p.lean, p.touch, 1.2, True), (p.touch, p.standing, 1.6, False)]


def flexing_motion(robot, p: FlexingPostures, samples_per_second: int = 50):
    """Joint-space quintic interpolation through the postures: t, q, v, a, hands flag.

    v and a are the exact derivatives of the interpolation (nq == nv: v = dq/dt).
    """
    ts, qs, vs, as_, hands = [], [], [], [], []
    t0 = 0.0
    for k, (qa, qb, T, h) in enumerate(motion_phases(p)):
        n = max(2, int(round(T * samples_per_second)))
        s = np.linspace(0.0, 1.0, n + 1)[(1 if k else 0):]
        b, db, ddb = smooth(s)
        d = qb - qa
        ts.append(t0 + s * T)
        qs.append(qa + b[:, None] * d)
        vs.append(db[:, None] * d / T)
        as_.append(ddb[:, None] * d / T**2)
        hands.append(np.full(len(s), h))
        t0 += T
    return (np.concatenate(ts), np.vstack(qs), np.vstack(vs), np.vstack(as_),
            np.concatenate(hands))


def robot_stance(robot, q, hands: bool, mu: float, beta_hands: float = 1.0,
                 alpha: float = 1.0, single: bool = False) -> list[Contact]:
    """Feet (4 corners each, or the left one only) [+ both hand points], flat surfaces."""
    names = ("l_sole",) if single else FEET
    if hands:
        names = names + HANDS
    beta = {n: (beta_hands if n in HANDS else 1.0) for n in names}
    return stance_from_model(robot, q, names, mu, beta, alpha, world_normal=(0.0, 0.0, 1.0))


def static_wrench(robot, q) -> np.ndarray:
    """D2 of the robot at rest at q: its weight at the CoM [N·m, N]."""
    return weight_wrench(robot.total_mass, robot.com(q), GRAVITY)
