"""``talos``: PAL Robotics' Talos from the installed ``example-robot-data`` (5.0.0).

The model is rebuilt from ``talos_data/robots/talos_reduced.urdf`` of the
installed package (nothing is downloaded) with the composite base of
:mod:`repro.models.base` as root joint, and the two gripper joints locked at 0
(``pin.buildReducedModel``): they carry 0.17 kg each and do not matter for
whole-body motions; the locked fingers' masses stay in the wrist body.  Armature
(rotor inertia) is *not* included (``model.armature == 0``), as in the paper's
rigid-body model; example-robot-data's loader would add 0.1 kg·m² per leg joint.

Public values (URDF): masses, inertias, joint position, velocity and torque
limits; the half-sitting posture (``talos.srdf``).  Defined here, with their
sources:

* sole corners: the foot collision box of ``talos_reduced_box.urdf``
  (``leg_*_6_link``: box 0.21 x 0.13 x 0.02 m centred 0.1 m below the ankle,
  i.e. x ±0.105 m, y ±0.065 m around the ankle axis), placed in the plane of the
  URDF sole frames ``left_sole_link`` / ``right_sole_link`` (0.107 m below the
  ankle; the box bottom is 3 mm lower, at 0.110 m);
* hand contact point: the centroid of the three gripper fingertip frames of the
  URDF (``gripper_*_fingertip_{1,2,3}_link``, fingers at the locked position),
  attached to the last wrist joint as frame ``<side>_hand_contact``.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pandas as pd
import pinocchio as pin

from repro.models import base as _base
from repro.models.robot import ContactFrame, PostureDefaults, RobotModel

LOCKED = ("gripper_left_joint", "gripper_right_joint")
SOLE_HALF = (0.105, 0.065)  # [m] half length / half width of the foot box (talos_reduced_box.urdf)
MU = None  # Talos's URDF states no friction coefficient; scenarios state theirs.


def data_dir() -> Path:
    """Directory ``.../share/example-robot-data/robots`` of the installed package."""
    from example_robot_data.robots_loader import getModelPath

    sub = "talos_data/robots/talos_reduced.urdf"
    return Path(getModelPath(sub)).resolve()


def urdf_path(box: bool = False) -> Path:
    """Path of the installed ``talos_reduced.urdf`` (or ``talos_reduced_box.urdf``)."""
    name = "talos_reduced_box.urdf" if box else "talos_reduced.urdf"
    return data_dir() / "talos_data" / "robots" / name


def srdf_path() -> Path:
    """Path of the installed ``talos.srdf`` (reference postures)."""
    return data_dir() / "talos_data" / "srdf" / "talos.srdf"


def urdf_total_mass() -> float:
    """Sum of every ``<link><inertial><mass>`` of the URDF [kg] (parsed independently)."""
    root = ET.parse(urdf_path()).getroot()
    return float(sum(float(m.get("value")) for m in root.iter("mass")))


def build_model(root: str = "spatial") -> pin.Model:
    """Talos with the given root ("spatial" composite or "freeflyer"), grippers locked."""
    full = pin.buildModelFromUrdf(str(urdf_path()), _base.root_joint(root))
    lock = [full.getJointId(n) for n in LOCKED]
    m = pin.buildReducedModel(full, lock, pin.neutral(full))
    m.name = "talos"
    # example-robot-data's finger frames: their centroid is the hand contact point.
    data = m.createData()
    pin.framesForwardKinematics(m, data, pin.neutral(m))
    for side in ("left", "right"):
        tips = [m.getFrameId(f"gripper_{side}_fingertip_{k}_link") for k in (1, 2, 3)]
        jid = m.frames[tips[0]].parentJoint
        oMj = data.oMi[jid]
        c = np.mean([oMj.actInv(data.oMf[t]).translation for t in tips], axis=0)
        m.addFrame(pin.Frame(f"{side}_hand_contact", jid, pin.SE3(np.eye(3), c),
                             pin.FrameType.OP_FRAME))
    return m


def half_sitting_freeflyer(m_ff: pin.Model) -> np.ndarray:
    """The SRDF ``half_sitting`` configuration for a free-flyer Talos model."""
    q = pin.neutral(m_ff)
    pin.loadReferenceConfigurations(m_ff, str(srdf_path()), False)
    return m_ff.referenceConfigurations["half_sitting"].copy() if \
        "half_sitting" in m_ff.referenceConfigurations else q


def collision_spheres() -> dict[str, list[tuple[np.ndarray, float]]]:
    """A few spheres per link [m] (estimates enclosing the URDF segment lengths)."""
    s: dict[str, list[tuple[np.ndarray, float]]] = {
        "base_link": [(np.array([0.0, 0.0, -0.05]), 0.16)],
        "torso_2_link": [(np.array([0.0, 0.0, 0.12]), 0.18), (np.array([0.0, 0.0, 0.28]), 0.17)],
        "head_2_link": [(np.array([0.0, 0.0, 0.1]), 0.13)],
    }
    for side in ("left", "right"):
        s[f"leg_{side}_3_link"] = [(np.array([0.0, 0.0, -0.10]), 0.09),
                                   (np.array([0.0, 0.0, -0.26]), 0.085)]
        s[f"leg_{side}_4_link"] = [(np.array([0.0, 0.0, -0.09]), 0.08),
                                   (np.array([0.0, 0.0, -0.23]), 0.075)]
        s[f"arm_{side}_3_link"] = [(np.array([0.0, 0.0, -0.07]), 0.07),
                                   (np.array([0.0, 0.0, -0.20]), 0.065)]
        s[f"arm_{side}_4_link"] = [(np.array([0.0, 0.0, -0.07]), 0.06),
                                   (np.array([0.0, 0.0, -0.19]), 0.06)]
        s[f"arm_{side}_7_link"] = [(np.array([0.0, 0.0, -0.13]), 0.07)]
    return s


def collision_pairs() -> list[tuple[str, str]]:
    """Arm segments (upper arm, forearm, gripper) against trunk and legs, both sides."""
    pairs = []
    for side in ("left", "right"):
        for arm in (f"arm_{side}_3_link", f"arm_{side}_4_link", f"arm_{side}_7_link"):
            for body in ("base_link", "torso_2_link", "leg_left_3_link", "leg_right_3_link",
                         "leg_left_4_link", "leg_right_4_link"):
                pairs.append((arm, body))
    return pairs


def load() -> RobotModel:
    """The ``talos`` :class:`RobotModel` (composite base; free-flyer twin attached)."""
    model = build_model("spatial")
    ff = build_model("freeflyer")
    names = list(model.names[2:])
    qff = half_sitting_freeflyer(ff)
    R = pin.Quaternion(qff[3:7]).toRotationMatrix()
    q0 = np.concatenate([qff[:3], _base.angles_from_rotation(R), qff[7:]])
    idx = [model.joints[model.getJointId(n)].idx_v for n in names]
    hx, hy = SOLE_HALF
    corners = np.array([[hx, hy, 0.0], [hx, -hy, 0.0], [-hx, -hy, 0.0], [-hx, hy, 0.0]])
    contacts = {}
    for s, side in (("r", "right"), ("l", "left")):
        sole = f"{side}_sole_link"
        contacts[f"{s}_sole"] = ContactFrame(
            f"{s}_sole", sole, model.getFrameId(sole), corners.copy(), np.array([0.0, 0.0, 1.0]),
            "talos_reduced_box.urdf foot collision box 0.21 x 0.13 m, in the URDF sole frame",
            role="foot")
        hand = f"{side}_hand_contact"
        contacts[f"{s}_hand"] = ContactFrame(
            f"{s}_hand", hand, model.getFrameId(hand), np.zeros((1, 3)),
            np.array([0.0, 0.0, 1.0]),
            "centroid of the URDF gripper fingertip frames; normal: frame +z (world +z "
            "when the forearm points down)", role="hand")
    src = "public: example-robot-data 5.0.0 talos_reduced.urdf"
    sources = {
        "kinematics, masses, inertias": src,
        "position, velocity, torque limits": src,
        "half-sitting posture": "public: example-robot-data 5.0.0 talos.srdf",
        "sole corners": "public: talos_reduced_box.urdf foot collision box (0.21 x 0.13 m)",
        "hand contact points": "public: centroid of the URDF gripper fingertip frames",
        "locked joints": "gripper_left_joint, gripper_right_joint locked at 0 "
        "(pin.buildReducedModel)",
        "armature": "not included (0)",
        "collision spheres": "estimate: a few spheres enclosing each segment",
        "urdf": "example-robot-data/robots/talos_data/robots/talos_reduced.urdf (installed)",
    }
    lower = model.lowerPositionLimit[idx]
    upper = model.upperPositionLimit[idx]
    vel = model.velocityLimit[idx]
    tau = model.effortLimit[idx]
    rows = []
    for i, n in enumerate(names):
        for q, val, unit in (("lower", lower[i], "rad"), ("upper", upper[i], "rad"),
                             ("velocity_limit", vel[i], "rad/s"),
                             ("torque_limit", tau[i], "N.m")):
            rows.append(("joint", n, q, float(val), unit, src))
    for jid in range(1, model.njoints):
        I = model.inertias[jid]
        rows.append(("link", model.names[jid], "mass", float(I.mass), "kg", src))
    params = pd.DataFrame(rows, columns=["kind", "name", "quantity", "value", "unit", "source"])
    return RobotModel(
        name="talos", model=model, freeflyer_model=ff, base="spatial", q0=q0,
        lower=lower, upper=upper, velocity_limit=vel, torque_limit=tau, joint_names=names,
        contact_frames=contacts, collision_spheres=collision_spheres(), sources=sources,
        parameters=params, mu=MU, collision_pairs=collision_pairs(),
        references={"half_sitting": q0}, posture_defaults=POSTURE_DEFAULTS, urdf=str(urdf_path()),
    )


#: Stated choices of the named postures on Talos (not public data): hrp2's table and wall
#: scaled to Talos's size (table 0.68 m high, hands 0.51 m ahead; wall 0.50 m ahead, hands
#: at 1.1 m), hands spaced like the arm_*_2 joints, elbows bent to -1.2 rad for the wall.
POSTURE_DEFAULTS = PostureDefaults(
    table=(0.68, 0.51), wall=(0.50, 1.1), hand_spacing=("arm_right_2_joint", "arm_left_2_joint"),
    reach_reference={"arm_right_4_joint": -1.2, "arm_left_4_joint": -1.2},
    source="stated choices (repro.models.talos.POSTURE_DEFAULTS), not public data")
