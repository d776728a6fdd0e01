"""``hrp2``: a reconstruction of HRP-2 (floating base + 30 joints) from public facts.

Kinematics (joint order, names, axes, position limits, leg/arm lengths, hip and
waist offsets, ankle height, foot sole) are public; masses, inertias, velocity
and torque limits and the upper-body offsets are estimates computed by
:mod:`repro.models.hrp2_tables` and read here from the CSV tables of
``repro/models/data/`` (each row has its source).  The base body is the waist
(its origin at the height of the hip pitch axes: the public half-sitting base
height 0.648702 m equals 0.105 + 0.3 cos 0.4538 + 0.3 cos 0.4189 m).

Frames: one per joint (named after the joint), one per body (``<joint>_link``;
``waist``, ``chest`` = tp body, ``head`` = hp body), the soles ``r_sole`` /
``l_sole`` (0.105 m below the ankle, x forward, z up), the hand contact points
``r_hand`` / ``l_hand`` (on the wrist-pitch body, at the gripper joint) and
``head_top``.
"""

from __future__ import annotations

import numpy as np
import pandas as pd
import pinocchio as pin

from repro.models import base as _base
from repro.models.hrp2_tables import (
    GEOMETRY_CSV,
    HRP2_HEIGHT,
    HRP2_MASS,
    JOINTS_CSV,
    LINKS_CSV,
    public,
    public_source,
)
from repro.models.robot import ContactFrame, PostureDefaults, RobotModel

MU = public("contact.mu")  # friction coefficient (pinocchio_inv_dyn example_hrp2_config.py)

SRC_HALF_SITTING = public_source("half_sitting.base_z")

# Parent of each joint (by name; "root" = the floating base) and the geometry row
# giving its placement in the parent joint frame ('l' rows mirror 'r' rows in y).
_PARENT = {
    "hy": "root", "hr": "hy", "hp": "hr", "k": "hp", "ap": "k", "ar": "ap",
    "sp": "tp", "sr": "sp", "sy": "sr", "e": "sy", "wy": "e", "wp": "wy", "h": "wp",
}
_LEG_OFFSET = {"hy": "waist_to_rhy", "hr": "rhy_to_rhr", "hp": "rhr_to_rhp",
               "k": "rhp_to_rk", "ap": "rk_to_rap", "ar": "rap_to_rar"}
_ARM_OFFSET = {"sp": "tp_to_rsp", "sr": "rsp_to_rsr", "sy": "rsr_to_rsy", "e": "rsy_to_re",
               "wy": "re_to_rwy", "wp": "rwy_to_rwp", "h": "rwp_to_rh"}

# Half-sitting posture of the right side [rad] (public; the left arm roll is mirrored).
HALF_SITTING = {
    **{j: public(f"half_sitting.leg_{j}") for j in ("hy", "hr", "hp", "k", "ap", "ar")},
    **{j: public(f"half_sitting.right_arm_{j}") for j in ("sp", "sr", "sy", "e", "wy", "wp", "h")},
}
HALF_SITTING_Z = public("half_sitting.base_z")  # [m] base height (public, same source)

_AXIS = {"X": pin.JointModelRX, "Y": pin.JointModelRY, "Z": pin.JointModelRZ}


def tables() -> tuple[pd.DataFrame, pd.DataFrame, pd.DataFrame]:
    """(joints, links, geometry) data tables of the reconstruction."""
    return (pd.read_csv(JOINTS_CSV), pd.read_csv(LINKS_CSV), pd.read_csv(GEOMETRY_CSV))


def _placement(geo: pd.DataFrame, row: str, mirror: bool) -> pin.SE3:
    x, y, z = geo.loc[row, ["x", "y", "z"]].to_numpy(float)
    return pin.SE3(np.eye(3), np.array([x, -y if mirror else y, z]))


def _parent_and_offset(name: str):
    """(parent joint name, geometry row, mirror) of an HRP-2 joint."""
    if name in ("ty",):
        return "root", "waist_to_ty", False
    if name == "tp":
        return "ty", "ty_to_tp", False
    if name == "hy":
        return "tp", "tp_to_hy", False
    if name == "hp":
        return "hy", "hy_to_hp", False
    side, rest = name[0], name[1:]
    mirror = side == "l"
    if rest in _LEG_OFFSET:
        p = _PARENT[rest]
        return ("root" if p == "root" else side + p), _LEG_OFFSET[rest], mirror
    p = _PARENT[rest]
    return ("tp" if p == "tp" else side + p), _ARM_OFFSET[rest], mirror


def _inertia(row) -> pin.Inertia:
    I = np.array([[row.ixx, row.ixy, row.ixz], [row.ixy, row.iyy, row.iyz],
                  [row.ixz, row.iyz, row.izz]])
    return pin.Inertia(float(row.mass), np.array([row.com_x, row.com_y, row.com_z]), I)


def build_model(root: str = "spatial") -> pin.Model:
    """Build the Pinocchio model of the reconstruction.

    Args:
        root: "spatial" (composite base, nq == nv == 36) or "freeflyer"
            (quaternion base, nq = 37, nv = 36).
    """
    jt, lk, geo = tables()
    geo = geo.set_index("offset")
    lk = lk.set_index("body")
    model = pin.Model()
    model.name = "hrp2"
    inf = 1e3
    nb = _base.BASE_SIZE[root]
    nvb = 6
    root_id = model.addJoint(0, _base.root_joint(root), pin.SE3.Identity(), "root_joint",
                             np.full(nvb, inf), np.full(nvb, inf),
                             np.full(nb, -inf), np.full(nb, inf))
    model.appendBodyToJoint(root_id, _inertia(lk.loc["waist"]), pin.SE3.Identity())
    model.addJointFrame(root_id)
    model.addBodyFrame("waist", root_id, pin.SE3.Identity(), -1)
    ids = {"root": root_id}
    for row in jt.itertuples(index=False):
        parent, off, mirror = _parent_and_offset(row.joint)
        jid = model.addJoint(ids[parent], _AXIS[row.axis](), _placement(geo, off, mirror),
                             row.joint, np.array([row.torque_limit]),
                             np.array([row.velocity_limit]), np.array([row.lower]),
                             np.array([row.upper]))
        ids[row.joint] = jid
        model.appendBodyToJoint(jid, _inertia(lk.loc[row.joint]), pin.SE3.Identity())
        model.addJointFrame(jid)
        model.addBodyFrame(row.joint + "_link", jid, pin.SE3.Identity(), -1)
    op = pin.FrameType.OP_FRAME

    def add(name, joint, xyz):
        model.addFrame(pin.Frame(name, ids[joint], pin.SE3(np.eye(3), np.asarray(xyz, float)), op))

    add("chest", "tp", [0, 0, 0])
    add("head", "hp", [0, 0, 0])
    add("head_top", "hp", [0, 0, geo.loc["head_top", "z"]])
    sole = geo.loc["rar_to_sole", ["x", "y", "z"]].to_numpy(float)
    hand = geo.loc["rwp_to_hand_contact", ["x", "y", "z"]].to_numpy(float)
    for s in ("r", "l"):
        add(f"{s}_sole", f"{s}ar", sole)
        add(f"{s}_hand", f"{s}wp", hand)
    return model


def _sole_corners(geo: pd.DataFrame, side: str) -> np.ndarray:
    xb = geo.loc["sole_x_back", "x"]
    xf = geo.loc["sole_x_front", "x"]
    yi = geo.loc["sole_y_inner", "y"]
    yo = geo.loc["sole_y_outer", "y"]
    # right foot: inner side is +y; left foot: inner side is -y.
    if side == "r":
        ys = (yi, -yo)
    else:
        ys = (yo, -yi)
    return np.array([[xf, ys[0], 0.0], [xf, ys[1], 0.0], [xb, ys[1], 0.0], [xb, ys[0], 0.0]])


def collision_spheres() -> dict[str, list[tuple[np.ndarray, float]]]:
    """A few spheres per link [m] (estimates enclosing the segments; not public)."""
    s: dict[str, list[tuple[np.ndarray, float]]] = {
        "waist": [(np.array([0.0, 0.0, 0.05]), 0.13)],
        "chest": [(np.array([0.0, 0.0, 0.14]), 0.15), (np.array([0.0, 0.0, 0.30]), 0.14)],
        "head": [(np.array([0.0, 0.0, 0.13]), 0.11)],
    }
    for side in ("r", "l"):
        s[f"{side}hp_link"] = [(np.array([0.0, 0.0, -0.08]), 0.075),
                               (np.array([0.0, 0.0, -0.22]), 0.07)]
        s[f"{side}k_link"] = [(np.array([0.0, 0.0, -0.08]), 0.065),
                              (np.array([0.0, 0.0, -0.22]), 0.06)]
        s[f"{side}ar_link"] = [(np.array([0.05, 0.0, -0.07]), 0.06)]
        s[f"{side}sy_link"] = [(np.array([0.0, 0.0, -0.06]), 0.06),
                               (np.array([0.0, 0.0, -0.18]), 0.055)]
        s[f"{side}e_link"] = [(np.array([0.0, 0.0, -0.07]), 0.05),
                              (np.array([0.0, 0.0, -0.19]), 0.05)]
        s[f"{side}wp_link"] = [(np.array([0.0, 0.0, -0.06]), 0.05)]
    return s


def collision_pairs() -> list[tuple[str, str]]:
    """Arm segments (upper arm, forearm, hand) against trunk and legs, both sides."""
    pairs = []
    for s in ("r", "l"):
        for arm in (f"{s}sy_link", f"{s}e_link", f"{s}wp_link"):
            for body in ("waist", "chest", "rhp_link", "lhp_link", "rk_link", "lk_link"):
                pairs.append((arm, body))
    return pairs


def half_sitting(model_joint_names: list[str], n_base: int = 6) -> np.ndarray:
    """Half-sitting configuration (public) in the composite layout [m, rad]."""
    q = np.zeros(n_base + len(model_joint_names))
    q[2] = HALF_SITTING_Z
    for i, n in enumerate(model_joint_names):
        if n[0] in "rl" and n[1:] in HALF_SITTING:
            val = HALF_SITTING[n[1:]]
            if n[1:] == "sr" and n[0] == "l":
                val = -val  # right arm roll negative, left positive
            q[n_base + i] = val
    return q


def parameters_table(jt: pd.DataFrame, lk: pd.DataFrame, geo: pd.DataFrame) -> pd.DataFrame:
    """Every parameter in one tidy table (kind, name, quantity, value, unit, source)."""
    rows = []
    for r in jt.itertuples(index=False):
        for q, unit in (("lower", "rad"), ("upper", "rad"), ("velocity_limit", "rad/s"),
                        ("torque_limit", "N.m"), ("gear_ratio", "-")):
            rows.append(("joint", r.joint, q, float(getattr(r, q)), unit, _pick(r.source, q)))
    for r in lk.itertuples(index=False):
        for q, unit in (("mass", "kg"), ("com_x", "m"), ("com_y", "m"), ("com_z", "m"),
                        ("ixx", "kg.m^2"), ("iyy", "kg.m^2"), ("izz", "kg.m^2"),
                        ("ixy", "kg.m^2"), ("ixz", "kg.m^2"), ("iyz", "kg.m^2")):
            rows.append(("link", r.body, q, float(getattr(r, q)), unit, r.source))
    for r in geo.itertuples(index=False):
        for q in ("x", "y", "z"):
            rows.append(("geometry", r.offset, q, float(getattr(r, q)), "m", r.source))
    return pd.DataFrame(rows, columns=["kind", "name", "quantity", "value", "unit", "source"])


def _pick(source: str, quantity: str) -> str:
    """The part of a joint row's source string that concerns ``quantity``."""
    key = {"lower": "position", "upper": "position", "velocity_limit": "velocity",
           "torque_limit": "torque", "gear_ratio": "gear"}[quantity]
    for part in source.split("; "):
        if part.startswith(key + ":"):
            return part[len(key) + 1:].strip()
    return source


def load() -> RobotModel:
    """The ``hrp2`` :class:`RobotModel` (composite base; free-flyer twin attached)."""
    jt, lk, geo = tables()
    model = build_model("spatial")
    ff = build_model("freeflyer")
    names = list(jt["joint"])
    assert list(model.names[2:]) == names
    q0 = half_sitting(names)
    g = geo.set_index("offset")
    contacts = {}
    for s in ("r", "l"):
        contacts[f"{s}_sole"] = ContactFrame(
            f"{s}_sole", f"{s}_sole", model.getFrameId(f"{s}_sole"), _sole_corners(g, s),
            np.array([0.0, 0.0, 1.0]),
            "sole 0.2172 x 0.138 m, ankle at (0.059, 0.0933, 0.105) m in the foot box "
            "(jrl-walkgen HRP2Specificities.xml; corner convention: see hrp2_geometry.csv)",
            role="foot")
        contacts[f"{s}_hand"] = ContactFrame(
            f"{s}_hand", f"{s}_hand", model.getFrameId(f"{s}_hand"), np.zeros((1, 3)),
            np.array([0.0, 0.0, 1.0]),
            "estimate: one point at the gripper joint (hrp2_geometry.csv rwp_to_hand_contact); "
            "normal: +z of the hand frame, i.e. world +z when the forearm points down",
            role="hand")
    sources = {
        "joint order, names, position limits": "public: " + "sot-torque-control robot_data_test.py",
        "leg/arm lengths, hip/waist offsets, ankle height, foot sole": "public: jrl-walkgen "
        "HRP2Specificities.xml",
        "half-sitting posture": SRC_HALF_SITTING,
        "mu": SRC_HALF_SITTING + " (mu = 0.3)",
        "total mass 58 kg, height 1.54 m": "public: Kaneko et al., 'Humanoid robot HRP-2', "
        "ICRA 2004",
        "gear ratios": "public: HRP-2 configuration file (repository not named)",
        "masses, CoMs, inertias": "estimate: JVRC-1 mass distribution rescaled to 58 kg "
        "(repro/models/data/hrp2_links.csv)",
        "velocity and torque limits": "estimate: Talos URDF limits scaled by dynamic "
        "similarity (repro/models/data/hrp2_joints.csv)",
        "upper-body offsets, head box": "estimate: JVRC-1 offsets scaled by the arm-length "
        "ratio; head top set for the published height (repro/models/data/hrp2_geometry.csv)",
        "collision spheres": "estimate: a few spheres enclosing each segment",
        "published mass / height": f"{HRP2_MASS} kg / {HRP2_HEIGHT} m",
    }
    return RobotModel(
        name="hrp2", model=model, freeflyer_model=ff, base="spatial", q0=q0,
        lower=jt["lower"].to_numpy(float), upper=jt["upper"].to_numpy(float),
        velocity_limit=jt["velocity_limit"].to_numpy(float),
        torque_limit=jt["torque_limit"].to_numpy(float), joint_names=names,
        contact_frames=contacts, collision_spheres=collision_spheres(), sources=sources,
        parameters=parameters_table(jt, lk, geo), mu=MU, collision_pairs=collision_pairs(),
        references={"half_sitting": q0}, posture_defaults=POSTURE_DEFAULTS,
    )


#: Stated choices of the named postures on hrp2 (not public data; the paper gives no
#: dimensions): a table 0.60 m high with the hand points 0.45 m ahead of the feet, a wall
#: 0.45 m ahead with the hands at 1.0 m, hands spaced like the shoulder-pitch joints, and
#: for the wall the arms raised forward (shoulder pitch -1.3 rad, elbow -0.6 rad).
POSTURE_DEFAULTS = PostureDefaults(
    table=(0.60, 0.45), wall=(0.45, 1.0), hand_spacing=("rsp", "lsp"),
    reach_reference={"rsp": -1.3, "lsp": -1.3, "re": -0.6, "le": -0.6},
    source="stated choices (repro.models.hrp2.POSTURE_DEFAULTS), not public data")
