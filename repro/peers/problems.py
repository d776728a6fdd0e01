"""Fixed-base trajectory problems defined once and exported to every tool.

A :class:`PeerProblem` holds everything both ``repro`` and a peer tool need:
the fixed-base ``pinocchio.Model`` (the numbers ``repro`` uses; the URDF for a
peer is written from it by :mod:`repro.peers.urdf`), the joint limits, the two
postures, the B-spline space (degree, number of control points, duration) and
the cost.  The problem (the same in every tool):

    min_P  ∫_0^T Σ_j q̈_j(t)² dt          (exact quadratic form P^T (G ⊗ I) P)
    s.t.   q(0) = q_start, q̇(0) = 0, q(T) = q_goal, q̇(T) = 0
           lower <= q(t) <= upper,  |q̇(t)| <= velocity_limit   (control points: hull)
           |τ(t)| <= torque_limit for all t ∈ [0, T]          (each tool its own way)

with τ = M(q) q̈ + C(q, q̇) q̇ + g(q) the inverse dynamics.  Duration T is fixed
[s].  Units: [rad], [rad/s], [N·m], [s].

Problems (``names()``, ``get(name)``):

* ``arm2``: :func:`repro.models.planar_arm.two_link` (uniform rods, gravity
  -y) swinging from below the horizontal to above it;
* ``arm3``: :func:`repro.models.planar_arm.three_link`, the same kind of swing;
* ``hrp2_lean``: ``hrp2_2d`` re-rooted at the (fixed, lumped) feet: the chain
  ankle -> knee -> hip -> waist -> chest -> shoulder -> elbow, from the
  half-sitting posture to the lean-forward posture of the 2D flexing motion
  (``repro.postures.hands_on_table``, hands not in contact), with the HRP-2
  torque limits of ``hrp2_2d`` (both sides lumped).  The feet are welded to
  the floor, so balance (CoM, contact forces) is not part of this problem:
  the ankle may pull on the floor.  See :func:`ankle_rooted_chain`.

The torque limits of the arms are chosen below the peak torque of the
unconstrained optimum so that they are active (stated with each problem).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cache

import numpy as np
import pinocchio as pin

from repro.curves.bspline import BSpline
from repro.errors import InputError, NotFoundError

__all__ = ["PeerProblem", "ankle_rooted_chain", "get", "names", "initial_control_points"]


@dataclass(frozen=True)
class PeerProblem:
    """A fixed-base point-to-point problem (see the module docstring).

    Attributes:
        name: problem name.
        description: one line.
        model: fixed-base ``pinocchio.Model`` (revolute joints, nq == nv), gravity set.
        joint_names: joint names in ``q`` order.
        lower, upper: position limits [rad]; velocity_limit [rad/s]; torque_limit [N·m].
        q_start, q_goal: postures at t = 0 and t = T [rad] (rest to rest).
        degree: B-spline degree (Drake's ``spline_order`` is degree + 1).
        n_ctrl: number of control points.
        duration: T [s] (fixed).
        sources: quantity -> where its value came from.
    """

    name: str
    description: str
    model: pin.Model
    joint_names: tuple[str, ...]
    lower: np.ndarray
    upper: np.ndarray
    velocity_limit: np.ndarray
    torque_limit: np.ndarray
    q_start: np.ndarray
    q_goal: np.ndarray
    degree: int = 3
    n_ctrl: int = 10
    duration: float = 1.0
    sources: dict[str, str] = field(default_factory=dict)

    def __post_init__(self):
        n = self.model.nq
        if self.model.nv != n:
            raise InputError("model: nq must equal nv (revolute joints only)")
        if len(self.joint_names) != n:
            raise InputError(f"joint_names: expected {n} names")
        for a in ("lower", "upper", "velocity_limit", "torque_limit", "q_start", "q_goal"):
            arr = np.array(getattr(self, a), dtype=float)
            if arr.shape != (n,) or not np.all(np.isfinite(arr)):
                raise InputError(f"{a}: expected a finite array of shape ({n},)")
            arr.setflags(write=False)
            object.__setattr__(self, a, arr)
        if np.any(self.velocity_limit <= 0) or np.any(self.torque_limit <= 0):
            raise InputError("velocity_limit and torque_limit must be > 0")
        for a in ("q_start", "q_goal"):
            q = getattr(self, a)
            if np.any(q < self.lower) or np.any(q > self.upper):
                raise InputError(f"{a}: outside the position limits")
        BSpline(self.degree, self.n_ctrl, self.duration)  # validates the spline space
        if self.n_ctrl < 5:
            raise InputError("n_ctrl must be >= 5 (two fixed control points at each end)")

    @property
    def n_joints(self) -> int:
        """Number of joints."""
        return self.model.nq

    @property
    def spline(self) -> BSpline:
        """The B-spline space of the trajectory (clamped uniform on [0, duration])."""
        return BSpline(self.degree, self.n_ctrl, self.duration)

    def with_settings(self, **changes) -> PeerProblem:
        """A copy with some fields replaced (e.g. ``n_ctrl``, ``duration``)."""
        from dataclasses import replace

        return replace(self, **changes)


def initial_control_points(prob: PeerProblem) -> np.ndarray:
    """The initial guess shared by every tool, shape (n_ctrl, n_joints) [rad].

    Control points on the straight line from ``q_start`` to ``q_goal``
    (P_0 = P_1 = q_start, P_{n-2} = P_{n-1} = q_goal, the others evenly spaced).
    """
    n = prob.n_ctrl
    s = np.clip((np.arange(n) - 1.0) / (n - 3.0), 0.0, 1.0)
    P = prob.q_start[None, :] + s[:, None] * (prob.q_goal - prob.q_start)[None, :]
    P[s == 1.0] = prob.q_goal  # exact end postures (no rounding of q_start + (q_goal - q_start))
    return P


# ------------------------------------------------------------------ planar arms
def _arm_problem(name: str, arm, q_start, q_goal, torque_limit, duration: float,
                 note: str) -> PeerProblem:
    model = arm.to_pinocchio()
    n = arm.n_joints
    return PeerProblem(
        name=name, description=f"planar {n}-link arm under gravity, rest to rest in {duration} s",
        model=model, joint_names=tuple(model.names[1:]),
        lower=np.full(n, -np.pi), upper=np.full(n, np.pi),
        velocity_limit=np.full(n, 6.0), torque_limit=np.asarray(torque_limit, dtype=float),
        q_start=q_start, q_goal=q_goal, degree=3, n_ctrl=10, duration=duration,
        sources={"model": "repro.models.planar_arm (uniform rods)",
                 "limits": "chosen for this comparison: " + note})


def _arm2() -> PeerProblem:
    from repro.models.planar_arm import two_link

    return _arm_problem("arm2", two_link(), [-1.2, 0.6], [1.0, -0.4], [15.0, 4.2], 1.0,
                        "torque limits below the peaks of the unconstrained optimum "
                        "(active at the start of the swing)")


def _arm3() -> PeerProblem:
    from repro.models.planar_arm import three_link

    return _arm_problem("arm3", three_link(), [-1.2, 0.6, 0.4], [1.0, -0.4, -0.3],
                        [30.0, 10.0, 2.5], 1.0,
                        "torque limits below the peaks of the unconstrained optimum")


# ------------------------------------------------------------------ hrp2_2d at the ankle
#: Re-rooted chain: (new joint, original joint whose child body it moves, reversed axis)
_CHAIN = (("ankle", "knee", True), ("knee", "hip", True), ("hip", "root_joint", True),
          ("chest", "chest", False), ("shoulder", "shoulder", False), ("elbow", "elbow", False))


def ankle_rooted_chain(robot=None) -> pin.Model:
    """``hrp2_2d`` as a fixed-base chain rooted at the feet (welded to the floor).

    The world frame is the (lumped) sole frame of ``hrp2_2d`` with the foot flat;
    joints ``ankle, knee, hip`` turn about -y (the reversed leg: their
    coordinates and torques are those of ``hrp2_2d``'s ankle, knee, hip),
    ``chest, shoulder, elbow`` about +y as in ``hrp2_2d``.  Bodies: the shank
    (``hrp2_2d``'s knee body), the thigh (hip body), the waist (base body), then
    chest, arm and forearm unchanged; each inertia is moved to the new joint
    frame with Pinocchio's inertia algebra.  At a configuration q' of this chain,
    ``hrp2_2d`` at (base placed so the sole is at the origin and flat,
    hip = q'_hip, knee = q'_knee, ankle = q'_ankle, chest, shoulder, elbow) has
    the same body placements; its base pitch is -(hip + knee + ankle).
    ``tests/studies/test_peer_drake.py`` checks the torques against ``hrp2_2d`` with the
    sole pinned (contact wrench solved from the base rows).

    Args:
        robot: the ``hrp2_2d`` RobotModel (default ``repro.models.load("hrp2_2d")``).

    Returns:
        ``pinocchio.Model`` with 6 revolute joints, gravity -9.81 z [m/s²].
    """
    from repro import models

    r = models.load("hrp2_2d") if robot is None else robot
    m = r.model
    d = m.createData()
    q = pin.neutral(m)
    pin.framesForwardKinematics(m, d, q)
    for jid in range(1, m.njoints):
        if not np.allclose(d.oMi[jid].rotation, np.eye(3)):
            raise InputError("robot: expected joint frames aligned with the world at q = 0")
    sole = d.oMf[m.getFrameId("sole")]
    if not np.allclose(sole.rotation, np.eye(3)):
        raise InputError("robot: expected a sole frame aligned with the world at q = 0")

    def p(name: str) -> np.ndarray:
        return d.oMi[m.getJointId(name)].translation.copy()

    out = pin.Model()
    out.name = "hrp2_2d_ankle_rooted"
    out.gravity = pin.Motion(m.gravity)
    parent, parent_pos = 0, sole.translation.copy()
    for new, body_of, reversed_axis in _CHAIN:
        orig = m.getJointId(new)
        pos = p(new)
        jm = pin.JointModelRevoluteUnaligned(np.array([0.0, -1.0, 0.0])) if reversed_axis \
            else pin.JointModelRY()
        iv = m.joints[orig].idx_v
        jid = out.addJoint(parent, jm, pin.SE3(np.eye(3), pos - parent_pos), new,
                           np.array([m.effortLimit[iv]]), np.array([m.velocityLimit[iv]]),
                           np.array([m.lowerPositionLimit[iv]]),
                           np.array([m.upperPositionLimit[iv]]))
        bid = m.getJointId(body_of)
        shift = pin.SE3(np.eye(3), p(body_of) - pos)
        out.appendBodyToJoint(jid, shift.act(m.inertias[bid]), pin.SE3.Identity())
        out.addJointFrame(jid)
        out.addBodyFrame(new + "_link", jid, pin.SE3.Identity(), -1)
        parent, parent_pos = jid, pos
    hand = m.frames[m.getFrameId("hand")]
    out.addFrame(pin.Frame("hand", out.getJointId("elbow"), hand.placement,
                           pin.FrameType.OP_FRAME))
    return out


def _hrp2_lean() -> PeerProblem:
    from repro import models, postures

    r = models.load("hrp2_2d")
    chain = ankle_rooted_chain(r)
    names_ = tuple(n for n, _, _ in _CHAIN)
    idx = [r.joint_index(n) for n in names_]
    qa = r.actuated(postures.get("half_sitting", r).q)[idx]
    qb = r.actuated(postures.get("hands_on_table", r).q)[idx]
    return PeerProblem(
        name="hrp2_lean",
        description="hrp2_2d rooted at the feet: half-sitting to lean-forward (2D flexing, "
        "no hand contact), rest to rest in 0.8 s",
        model=chain, joint_names=names_,
        lower=r.lower[idx], upper=r.upper[idx], velocity_limit=r.velocity_limit[idx],
        torque_limit=r.torque_limit[idx], q_start=qa, q_goal=qb,
        degree=3, n_ctrl=10, duration=0.8,
        sources={"model": "repro.models.hrp2_2d re-rooted at the sole (ankle_rooted_chain)",
                 "limits": "hrp2_2d (HRP-2 limits, left and right lumped)",
                 "postures": "repro.postures half_sitting -> hands_on_table (hands free)",
                 "duration": "chosen short enough for the HRP-2 torque limits to be active"})


_REGISTRY = {"arm2": _arm2, "arm3": _arm3, "hrp2_lean": _hrp2_lean}


def names() -> list[str]:
    """Names of the problems."""
    return list(_REGISTRY)


@cache
def get(name: str) -> PeerProblem:
    """The problem ``name`` (cached).

    Raises:
        NotFoundError: unknown name (the message lists the valid ones).
    """
    if name not in _REGISTRY:
        raise NotFoundError("peer problem", name, _REGISTRY)
    return _REGISTRY[name]()
