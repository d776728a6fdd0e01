"""URDF writer for fixed-base revolute chains, from the ``pinocchio.Model`` repro uses.

Peer tools (Drake) read robots from URDF; this module writes one from the
very numbers of a :class:`repro.peers.problems.PeerProblem`'s model, so the
two tools integrate the same dynamics (checked to 1e-10 in
``tests/studies/test_peer_drake.py``).  Every joint of the model becomes a URDF
``revolute`` joint (axis from the joint type: RX/RY/RZ or the axis of a
RevoluteUnaligned joint), every body a link with its ``<inertial>`` (mass [kg],
centre of mass [m] and rotational inertia about it [kg·m²] in the link frame),
each joint gets ``<limit>`` (position [rad], velocity [rad/s], effort [N·m])
and a ``<transmission>`` (``SimpleTransmission`` with reduction 1), which is
what makes Drake create an actuator for it.  The root body is welded to the
``world`` link.  Gravity is not part of URDF: the caller sets it in the tool
(the model's ``gravity`` field).
"""

from __future__ import annotations

from xml.sax.saxutils import quoteattr

import numpy as np
import pinocchio as pin

from repro.errors import InputError

__all__ = ["urdf_from_model", "urdf_from_problem", "joint_axis", "link_name"]


def _fmt(v) -> str:
    return " ".join(repr(float(x)) for x in np.atleast_1d(v))


def joint_axis(joint) -> np.ndarray:
    """Unit axis (3,) of a revolute Pinocchio joint model, in the joint frame.

    Raises:
        InputError: the joint is not revolute (RX, RY, RZ or RevoluteUnaligned).
    """
    sn = joint.shortname()
    fixed = {"JointModelRX": (1.0, 0.0, 0.0), "JointModelRY": (0.0, 1.0, 0.0),
             "JointModelRZ": (0.0, 0.0, 1.0)}
    if sn in fixed:
        return np.array(fixed[sn])
    if sn == "JointModelRevoluteUnaligned":
        return np.asarray(joint.extract().axis, dtype=float)
    raise InputError(f"model: joint type {sn} is not supported (revolute joints only)")


def link_name(model: pin.Model, jid: int) -> str:
    """URDF link name of the body of joint ``jid`` (``<joint name>_link``)."""
    return f"{model.names[jid]}_link"


def urdf_from_model(model: pin.Model, name: str | None = None, lower=None, upper=None,
                    velocity=None, effort=None) -> str:
    """URDF text of a fixed-base revolute tree.

    Args:
        model: ``pinocchio.Model`` whose joints are all revolute (1 dof each).
        name: robot name (default ``model.name``).
        lower: lower position limit per joint [rad] (default the model's).
        upper: upper position limit per joint [rad] (default the model's).
        velocity: velocity limits [rad/s] (default the model's).
        effort: torque limits [N·m] (default the model's).

    Returns:
        The URDF document as a string.

    Raises:
        InputError: unsupported joint, limits of the wrong shape, or not finite.
    """
    nq = model.nq
    if model.nv != nq or any(model.joints[j].nq != 1 for j in range(1, model.njoints)):
        raise InputError("model: every joint must have one coordinate (revolute)")

    def lim(x, default, what):
        a = np.asarray(default if x is None else x, dtype=float).reshape(-1)
        if a.shape != (nq,) or not np.all(np.isfinite(a)):
            raise InputError(f"{what}: expected {nq} finite values")
        return a

    lo = lim(lower, model.lowerPositionLimit, "lower")
    hi = lim(upper, model.upperPositionLimit, "upper")
    vel = lim(velocity, model.velocityLimit, "velocity")
    eff = lim(effort, model.effortLimit, "effort")
    robot = name or model.name or "robot"
    out = [f'<?xml version="1.0"?>\n<robot name={quoteattr(robot)}>',
           '  <link name="world"/>',
           '  <link name="root"/>',
           '  <joint name="root_weld" type="fixed">\n    <parent link="world"/>\n'
           '    <child link="root"/>\n    <origin xyz="0 0 0" rpy="0 0 0"/>\n  </joint>']
    for jid in range(1, model.njoints):
        iv = model.joints[jid].idx_v
        I = model.inertias[jid]
        if I.mass <= 0:
            raise InputError(f"model: body of joint {model.names[jid]!r} has no mass")
        Ic = [float(x) for x in np.asarray(I.inertia).ravel()]
        li = [float(lo[iv]), float(hi[iv]), float(vel[iv]), float(eff[iv])]
        link = link_name(model, jid)
        out.append(
            f'  <link name={quoteattr(link)}>\n    <inertial>\n'
            f'      <origin xyz="{_fmt(I.lever)}" rpy="0 0 0"/>\n'
            f'      <mass value="{float(I.mass)!r}"/>\n'
            f'      <inertia ixx="{Ic[0]!r}" ixy="{Ic[1]!r}" ixz="{Ic[2]!r}" '
            f'iyy="{Ic[4]!r}" iyz="{Ic[5]!r}" izz="{Ic[8]!r}"/>\n'
            f'    </inertial>\n  </link>')
        M = model.jointPlacements[jid]
        rpy = pin.rpy.matrixToRpy(M.rotation)
        parent = model.parents[jid]
        plink = "root" if parent == 0 else link_name(model, parent)
        jname = model.names[jid]
        out.append(
            f'  <joint name={quoteattr(jname)} type="revolute">\n'
            f'    <parent link={quoteattr(plink)}/>\n    <child link={quoteattr(link)}/>\n'
            f'    <origin xyz="{_fmt(M.translation)}" rpy="{_fmt(rpy)}"/>\n'
            f'    <axis xyz="{_fmt(joint_axis(model.joints[jid]))}"/>\n'
            f'    <limit lower="{li[0]!r}" upper="{li[1]!r}" velocity="{li[2]!r}" '
            f'effort="{li[3]!r}"/>\n  </joint>')
        out.append(
            f'  <transmission name={quoteattr(jname + "_transmission")}>\n'
            '    <type>transmission_interface/SimpleTransmission</type>\n'
            f'    <joint name={quoteattr(jname)}>\n'
            '      <hardwareInterface>hardware_interface/EffortJointInterface'
            '</hardwareInterface>\n    </joint>\n'
            f'    <actuator name={quoteattr(jname + "_motor")}>\n'
            '      <mechanicalReduction>1</mechanicalReduction>\n    </actuator>\n'
            '  </transmission>')
    out.append("</robot>\n")
    return "\n".join(out)


def urdf_from_problem(prob) -> str:
    """URDF of a :class:`~repro.peers.problems.PeerProblem`: its model with its limits.

    Position [rad], velocity [rad/s] and torque [N·m] limits.
    """
    return urdf_from_model(prob.model, prob.name, prob.lower, prob.upper,
                           prob.velocity_limit, prob.torque_limit)
