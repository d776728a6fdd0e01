"""Executors: what torque the robot's joints get at each control step.

Each executor maps (control step k, measured state (q, v) in the suite's
composite-base coordinates) to the actuated joint torques τ [N·m]; the simulator
clips them to the torque limits.

* :class:`FeedForward` (a): the plan's torques τ_plan(t_k) alone (open loop).
* :class:`FeedForwardPD` (b): τ_plan + K_p (q_d − q) + K_d (q̇_d − q̇) on the actuated
  joints, with the gains of :func:`pd_gains`.
* :class:`WholeBodyQP` (c): :mod:`repro.replay.wbqp`, a whole-body tracking QP with the
  planned contacts.

Gains (:func:`pd_gains`).  K_p = τ_max / θ_sat with θ_sat = :data:`PD_SATURATION_ERROR`
(0.1 rad, about 6°): each drive uses its full torque to correct an error of θ_sat, so
its stiffness scales with its strength (the light wrist and gripper joints get stiff
enough to reject the plan's small torque errors, the legs are not driven into
saturation by millimetre errors).  K_d = 2 ζ sqrt(K_p I) (ζ = 1): critical damping of
the inertia I the joint moves while the permanent contacts (those active in every
phase: the feet) hold -- the composite moment of inertia, about the joint axis at the
plan's first configuration, of the bodies on the side of the joint away from the feet
(for a leg joint, the rest of the robot; for a trunk, arm or head joint, the subtree it
carries; :func:`stance_inertia`).  The damping is applied by the simulated drive on the
current joint velocity (``damping``: MuJoCo's actuator velocity bias, integrated
implicitly), like a drive's inner velocity loop; a control delay delays the rest of the
command (feed-forward, position term, K_d q̇_d).  (A stiffness from I ω² alone, tried
first, left the light distal joints so soft that the plans' small torque residuals
moved them by 0.3 rad, and explicit damping made the foot-floor contact chatter.)
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import pinocchio as pin

from repro.models.robot import RobotModel

#: Joint error at which the PD term alone reaches the torque limit [rad] (module docstring).
PD_SATURATION_ERROR = 0.1
#: Damping ratio of the joint PD loops.
PD_DAMPING = 1.0


def permanent_contacts(plan) -> list[str]:
    """Contact keys active in every phase of the plan (the feet)."""
    keys = set(plan.keys)
    for _, _, act in plan.phases:
        keys &= set(act)
    return [k for k in plan.keys if k in keys]


def _subtree(model: pin.Model, j: int) -> set[int]:
    out = {j}
    for k in range(j + 1, model.njoints):
        if model.parents[k] in out:
            out.add(k)
    return out


def stance_inertia(robot: RobotModel, q: np.ndarray, anchor_frames: list[str]) -> np.ndarray:
    """Moment of inertia (n_act,) [kg·m²] each actuated joint moves, the anchors fixed.

    About the joint's axis line at q, with the anchor frames fixed (module docstring).
    """
    model = robot.model
    data = model.createData()
    pin.forwardKinematics(model, data, q)
    anchors = {model.frames[robot.frame_id(f)].parentJoint for f in anchor_frames}
    world = [data.oMi[j].act(model.inertias[j]) for j in range(model.njoints)]
    out = np.empty(robot.n_actuated)
    for i, name in enumerate(robot.joint_names):
        j = model.getJointId(name)
        sub = _subtree(model, j)
        bodies = sub if not (anchors & sub) else set(range(1, model.njoints)) - sub
        sn = model.joints[j].shortname()
        if sn.endswith(("RX", "RY", "RZ")):
            axis_local = np.eye(3)["XYZ".index(sn[-1])]
        else:
            axis_local = np.asarray(model.joints[j].extract().axis, dtype=float)
        a = data.oMi[j].rotation @ axis_local
        p = data.oMi[j].translation
        total = 0.0
        for b in bodies:
            Ib = world[b]
            r = Ib.lever - p
            r_perp = r - (r @ a) * a
            total += a @ Ib.inertia @ a + Ib.mass * (r_perp @ r_perp)
        out[i] = total
    return out


def pd_gains(robot: RobotModel, q: np.ndarray, anchor_frames: list[str],
             saturation_error: float = PD_SATURATION_ERROR, damping: float = PD_DAMPING
             ) -> tuple[np.ndarray, np.ndarray]:
    """PD gains (K_p [N·m/rad], K_d [N·m·s/rad]) of every actuated joint.

    K_p = τ_max / θ_sat, K_d = 2 ζ sqrt(K_p I) with I = :func:`stance_inertia`
    (module docstring).
    """
    inertia = stance_inertia(robot, q, anchor_frames)
    kp = np.asarray(robot.torque_limit, dtype=float) / saturation_error
    return kp, 2.0 * damping * np.sqrt(kp * inertia)


@dataclass
class FeedForward:
    """(a) The plan's torques alone."""

    plan: object
    name: str = "ff"

    def __call__(self, k: int, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """The planned torques of sample ``k`` (the last one after the plan) [N·m]."""
        return self.plan.tau[min(k, self.plan.n - 1)]

    def describe(self) -> dict:
        """Settings for the run record."""
        return {"executor": self.name}


@dataclass
class ZeroTorque:
    """No torque at all (a reference: the robot must fall)."""

    plan: object
    name: str = "zero"

    def __call__(self, k: int, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """Zero torques [N·m]."""
        return np.zeros(self.plan.robot.n_actuated)

    def describe(self) -> dict:
        """Settings for the run record."""
        return {"executor": self.name}


@dataclass
class FeedForwardPD:
    """(b) The plan's torques + joint PD (:func:`pd_gains` unless given)."""

    plan: object
    kp: np.ndarray | None = None
    kd: np.ndarray | None = None
    saturation_error: float = PD_SATURATION_ERROR
    name: str = "ff_pd"
    _nb: int = field(init=False, default=0)

    def __post_init__(self):
        r = self.plan.robot
        if self.kp is None or self.kd is None:
            frames = [self.plan.contacts[k].frame for k in permanent_contacts(self.plan)]
            frames = [r.contact(f).frame for f in frames]
            kp, kd = pd_gains(r, self.plan.q[0], frames, self.saturation_error)
            self.kp = kp if self.kp is None else np.asarray(self.kp, dtype=float)
            self.kd = kd if self.kd is None else np.asarray(self.kd, dtype=float)
        self._nb = r.n_base

    @property
    def damping(self) -> np.ndarray:
        """K_d, applied by the simulated drive on the current joint velocity."""
        return self.kd

    def __call__(self, k: int, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """Planned torques of sample ``k`` plus the PD correction towards its q, v [N·m]."""
        k = min(k, self.plan.n - 1)
        nb = self._nb
        p = self.plan
        return p.tau[k] + self.kp * (p.q[k, nb:] - q[nb:]) + self.kd * p.v[k, nb:]

    def describe(self) -> dict:
        """Settings for the run record (gains per joint)."""
        return {"executor": self.name, "pd_saturation_error_rad": self.saturation_error,
                "pd_damping": PD_DAMPING,
                "kp": dict(zip(self.plan.robot.joint_names, map(float, self.kp), strict=True)),
                "kd": dict(zip(self.plan.robot.joint_names, map(float, self.kd), strict=True))}


__all__ = ["FeedForward", "FeedForwardPD", "PD_DAMPING", "PD_SATURATION_ERROR", "ZeroTorque",
           "pd_gains", "permanent_contacts", "stance_inertia"]
