"""``hrp2_2d``: the sagittal-plane reduction of :mod:`repro.models.hrp2`.

Planar floating base ``(x, z, pitch)`` (composite of PX, PZ, RY; see
:mod:`repro.models.base`), then the pitch joints ``hip``, ``knee``, ``ankle``
(leg chain from the waist), ``chest`` (tp), ``shoulder`` (sp), ``elbow`` (e), in
that order in ``q[3:]``.

Reduction (derived in code from the 3D reconstruction, so it inherits its
sources):

* joints not in the plane (hip yaw/roll, ankle roll, chest yaw, head, shoulder
  roll/yaw, wrist, gripper) are fixed at 0 and their bodies merged into the body
  that carries them (e.g. the ankle-pitch and foot bodies into ``ankle``);
* left and right limbs are lumped: one leg and one arm carry the sum of both
  sides' spatial inertias (computed with Pinocchio's inertia algebra about the
  sagittal joint axis); the lateral offsets cancel (the CoM of each lumped
  body lies in the plane) and I_yy is exact for symmetric sagittal motions;
* limits of a lumped pair: torque limits summed (two motors in parallel),
  velocity limits the minimum, position limits the intersection of the two
  sides' intervals (identical for these pitch joints).

Contacts (points in the x-z plane): ``sole`` (heel and toe, in the sole frame
0.105 m below the ankle), ``hand`` (the 3D hand contact point), ``seat`` (two
points under the pelvis for sitting: an estimate, 0.10 m below the hip axis,
0.10 m behind and 0.05 m in front of it).
"""

from __future__ import annotations

import numpy as np
import pandas as pd
import pinocchio as pin

from repro.models import base as _base
from repro.models import hrp2 as _hrp2
from repro.models.robot import ContactFrame, PostureDefaults, RobotModel

#: 2D joint -> (3D joints lumped, 3D joints whose bodies are merged into it)
GROUPS = {
    "base": ((), ("root_joint", "rhy", "rhr", "lhy", "lhr", "ty")),
    "hip": (("rhp", "lhp"), ("rhp", "lhp")),
    "knee": (("rk", "lk"), ("rk", "lk")),
    "ankle": (("rap", "lap"), ("rap", "rar", "lap", "lar")),
    "chest": (("tp",), ("tp", "hy", "hp")),
    "shoulder": (("rsp", "lsp"), ("rsp", "rsr", "rsy", "lsp", "lsr", "lsy")),
    "elbow": (("re", "le"), ("re", "rwy", "rwp", "rh", "le", "lwy", "lwp", "lh")),
}
PARENT = {"hip": "base", "knee": "hip", "ankle": "knee", "chest": "base",
          "shoulder": "chest", "elbow": "shoulder"}
JOINTS = ["hip", "knee", "ankle", "chest", "shoulder", "elbow"]
SEAT_POINTS = np.array([[-0.10, 0.0, -0.10], [0.05, 0.0, -0.10]])  # [m] in the waist frame


def _sagittal(M: pin.SE3) -> pin.SE3:
    return pin.SE3(np.eye(3), np.array([M.translation[0], 0.0, M.translation[2]]))


def build_model(root: str = "planar", hrp2_model: pin.Model | None = None) -> pin.Model:
    """The lumped planar model ("planar" composite root, or "freeflyer" for the cross-check)."""
    m3 = _hrp2.build_model("spatial") if hrp2_model is None else hrp2_model
    d3 = m3.createData()
    pin.forwardKinematics(m3, d3, pin.neutral(m3))
    jt = pd.read_csv(_hrp2.JOINTS_CSV).set_index("joint")
    model = pin.Model()
    model.name = "hrp2_2d"
    nb = _base.BASE_SIZE[root]
    inf = 1e3
    rid = model.addJoint(0, _base.root_joint(root), pin.SE3.Identity(), "root_joint",
                         np.full(6 if root == "freeflyer" else 3, inf),
                         np.full(6 if root == "freeflyer" else 3, inf),
                         np.full(nb, -inf), np.full(nb, inf))
    anchors = {"base": pin.SE3.Identity()}
    ids = {"base": rid}

    def group_inertia(name):
        total = pin.Inertia.Zero()
        for j in GROUPS[name][1]:
            jid = m3.getJointId(j)
            total += anchors[name].actInv(d3.oMi[jid]).act(m3.inertias[jid])
        return total

    model.appendBodyToJoint(rid, group_inertia("base"), pin.SE3.Identity())
    model.addJointFrame(rid)
    model.addBodyFrame("waist", rid, pin.SE3.Identity(), -1)
    for name in JOINTS:
        lumped = GROUPS[name][0]
        anchors[name] = _sagittal(d3.oMi[m3.getJointId(lumped[0])])
        placement = anchors[PARENT[name]].actInv(anchors[name])
        rows = jt.loc[list(lumped)]
        jid = model.addJoint(ids[PARENT[name]], pin.JointModelRY(), placement, name,
                             np.array([rows["torque_limit"].sum()]),
                             np.array([rows["velocity_limit"].min()]),
                             np.array([rows["lower"].max()]), np.array([rows["upper"].min()]))
        ids[name] = jid
        model.appendBodyToJoint(jid, group_inertia(name), pin.SE3.Identity())
        model.addJointFrame(jid)
        model.addBodyFrame(name + "_link", jid, pin.SE3.Identity(), -1)
    op = pin.FrameType.OP_FRAME

    def add(fname, joint, M3: pin.SE3):
        M = anchors[joint].actInv(_sagittal(M3))
        model.addFrame(pin.Frame(fname, ids[joint], M, op))

    d3f = m3.createData()
    pin.framesForwardKinematics(m3, d3f, pin.neutral(m3))
    add("sole", "ankle", d3f.oMf[m3.getFrameId("r_sole")])
    add("hand", "elbow", d3f.oMf[m3.getFrameId("r_hand")])
    add("head_top", "chest", d3f.oMf[m3.getFrameId("head_top")])
    add("chest_frame", "chest", d3f.oMf[m3.getFrameId("chest")])
    model.addFrame(pin.Frame("seat", rid, pin.SE3.Identity(), op))
    return model


def collision_spheres() -> dict[str, list[tuple[np.ndarray, float]]]:
    """Collision spheres of the planar model (a drawing aid).

    The 3D model's spheres [m] of the trunk and right limbs, moved to the planar
    bodies that carry them (y set to 0): a drawing aid; in the plane the lumped
    arms overlap the trunk, so no self-collision pairs are defined in 2D.
    """
    s3 = _hrp2.collision_spheres()
    m3 = _hrp2.build_model("spatial")
    d3 = m3.createData()
    pin.framesForwardKinematics(m3, d3, pin.neutral(m3))
    # 3D sphere frame -> (2D body frame, 3D frame of that 2D body's joint)
    mp = {"waist": ("waist", "waist"), "chest": ("chest", "chest"), "head": ("chest", "chest"),
          "rhp_link": ("hip_link", "rhp_link"), "rk_link": ("knee_link", "rk_link"),
          "rar_link": ("ankle_link", "rap_link"), "rsy_link": ("shoulder_link", "rsp_link"),
          "re_link": ("elbow_link", "re_link"), "rwp_link": ("elbow_link", "re_link")}
    out: dict[str, list[tuple[np.ndarray, float]]] = {}
    for f3, spheres in s3.items():
        if f3 not in mp:
            continue
        f2, anchor = mp[f3]
        rel = d3.oMf[m3.getFrameId(anchor)].actInv(d3.oMf[m3.getFrameId(f3)])
        for c, r in spheres:
            c2 = rel.act(np.asarray(c, dtype=float))
            c2[1] = 0.0
            out.setdefault(f2, []).append((c2, r))
    return out


def load(hrp2: RobotModel | None = None) -> RobotModel:
    """The ``hrp2_2d`` :class:`RobotModel`."""
    model = build_model("planar")
    ff = build_model("freeflyer")
    idx = [model.joints[model.getJointId(n)].idx_v for n in JOINTS]
    hs = _hrp2.HALF_SITTING
    q0 = np.array([0.0, _hrp2.HALF_SITTING_Z, 0.0, hs["hp"], hs["k"], hs["ap"], 0.0, hs["sp"],
                   hs["e"]])
    geo = pd.read_csv(_hrp2.GEOMETRY_CSV).set_index("offset")
    heel = geo.loc["sole_x_back", "x"]
    toe = geo.loc["sole_x_front", "x"]
    contacts = {
        "sole": ContactFrame("sole", "sole", model.getFrameId("sole"),
                             np.array([[heel, 0.0, 0.0], [toe, 0.0, 0.0]]),
                             np.array([0.0, 0.0, 1.0]),
                             "heel and toe of the 3D sole (hrp2_geometry.csv), both feet lumped",
                             role="foot"),
        "hand": ContactFrame("hand", "hand", model.getFrameId("hand"), np.zeros((1, 3)),
                             np.array([0.0, 0.0, 1.0]), "3D hand contact point, both hands lumped",
                             role="hand"),
        "seat": ContactFrame("seat", "seat", model.getFrameId("seat"), SEAT_POINTS.copy(),
                             np.array([0.0, 0.0, 1.0]),
                             "estimate: pelvis bottom 0.10 m below the hip axis, "
                             "0.10 m behind / 0.05 m in front", role="seat"),
    }
    rows = []
    jt = pd.read_csv(_hrp2.JOINTS_CSV).set_index("joint")
    for n in JOINTS:
        lumped = GROUPS[n][0]
        jid = model.getJointId(n)
        iv = model.joints[jid].idx_v
        how = {"lower": "max of", "upper": "min of", "velocity_limit": "min of",
               "torque_limit": "sum of"}
        for q, val, unit in (("lower", model.lowerPositionLimit[iv], "rad"),
                             ("upper", model.upperPositionLimit[iv], "rad"),
                             ("velocity_limit", model.velocityLimit[iv], "rad/s"),
                             ("torque_limit", model.effortLimit[iv], "N.m")):
            rows.append(("joint", n, q, float(val), unit,
                         f"{how[q]} hrp2 {', '.join(lumped)} (hrp2_joints.csv: "
                         f"{_hrp2._pick(jt.loc[lumped[0], 'source'], q)})"))
    for jid in range(1, model.njoints):
        I = model.inertias[jid]
        grp = "base" if jid == 1 else model.names[jid]
        src = "sum of hrp2 bodies " + ", ".join(GROUPS[grp][1]) + " (hrp2_links.csv estimates)"
        for q, val, unit in (("mass", I.mass, "kg"), ("com_x", I.lever[0], "m"),
                             ("com_z", I.lever[2], "m"), ("iyy", I.inertia[1, 1], "kg.m^2")):
            rows.append(("link", grp, q, float(val), unit, src))
    params = pd.DataFrame(rows, columns=["kind", "name", "quantity", "value", "unit", "source"])
    sources = {
        "reduction": "derived from hrp2: sagittal joints kept, others fixed at 0, left/right "
        "lumped (inertias summed, torque limits summed, velocity min, position intersection)",
        "half-sitting posture": _hrp2.SRC_HALF_SITTING + " (sagittal joints)",
        "seat points": "estimate",
        "mu": _hrp2.SRC_HALF_SITTING + " (mu = 0.3)",
    }
    return RobotModel(
        name="hrp2_2d", model=model, freeflyer_model=ff, base="planar", q0=q0,
        lower=model.lowerPositionLimit[idx], upper=model.upperPositionLimit[idx],
        velocity_limit=model.velocityLimit[idx], torque_limit=model.effortLimit[idx],
        joint_names=list(JOINTS), contact_frames=contacts,
        collision_spheres=collision_spheres(), sources=sources, parameters=params, mu=_hrp2.MU,
        references={"half_sitting": q0}, posture_defaults=POSTURE_DEFAULTS,
    )


#: The hrp2 choices in the sagittal plane (``hands_on_table``/``hands_on_wall`` as on
#: hrp2) and the sitting-like reference of ``sitting_on_chair`` (hips and knees
#: flexed by 1.45 rad); stated choices, not public data.
POSTURE_DEFAULTS = PostureDefaults(
    table=_hrp2.POSTURE_DEFAULTS.table, wall=_hrp2.POSTURE_DEFAULTS.wall,
    reach_reference={"shoulder": -1.3, "elbow": -0.6},
    sitting_reference={"hip": -1.45, "knee": 1.45},
    source="stated choices (repro.models.hrp2_2d.POSTURE_DEFAULTS), not public data")
