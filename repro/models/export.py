"""URDF export of a :class:`repro.models.RobotModel` (issue 18 item 5).

:func:`to_urdf` writes any model of the suite (the HRP-2 reconstruction, ``hrp2_2d``,
Talos, later URDF robots) as a URDF that Pinocchio, Drake, MuJoCo or a viewer can
load: the kinematic tree, every link's inertia, every joint's position, velocity
and effort limits, the frames the suite uses (soles, hands, bodies) and
collision primitives (:func:`collision_primitives`).

**Floating root convention.** URDF has no free-floating root joint that every
parser accepts, so the file has none: its root link is the model's base body
(``waist`` for hrp2 and hrp2_2d, ``base_link`` for Talos) and the consumer
attaches the floating joint to it:

* 3D models (``base == "spatial"``): a 6-DoF free joint (Pinocchio
  ``buildModelFromUrdf(path, pin.JointModelFreeFlyer())``, MuJoCo ``<freejoint/>``,
  Drake's default floating body).  The suite's own coordinates
  ``q[:6] = (x, y, z, yaw, roll, pitch)`` of that base map to the free-flyer state
  with :func:`repro.models.base.to_freeflyer` (``RobotModel.to_freeflyer``); the
  composite joint :func:`repro.models.base.composite_spatial` as root gives the
  suite's coordinates exactly.
* planar models (``base == "planar"``): a slide along world x, a slide along world
  z and a hinge about y, in that order (:func:`repro.models.base.composite_planar`);
  the URDF describes the bodies in the x-z plane.

The same statement is written as a comment at the top of the file.

**What is exact.** Masses, centres of mass and rotational inertias (about the
centre of mass, in the link frame; URDF ``<inertial>`` with ``rpy = 0``), joint
placements (``xyz`` and ``rpy`` from the rotation matrix) and limits are printed
with 17 significant digits, so Pinocchio's model of the exported file equals the
source model to float rounding (mass matrix, gravity torques and frame placements:
``tests/models/test_export.py``, relative 1e-9).  Inertias of bodies that the
source model merged from fixed links stay merged on the joint's link; each
non-joint frame (soles, hands, body frames of merged links, operational frames)
becomes a massless link attached by a fixed joint to the link of its parent joint.

**Collision primitives** (:func:`collision_primitives`, also used by the simulator
of :mod:`repro.replay.sim`): each flat contact (three or more coplanar points, a
sole) is a box whose bottom face is the points' bounding rectangle in the contact
plane, :data:`SOLE_THICKNESS` thick on the robot's side of the plane; each
two-point contact (the sagittal sole of ``hrp2_2d``) a box of length the segment
and width :data:`PLANAR_SOLE_WIDTH`; each point contact (a hand) a sphere of
radius :data:`HAND_RADIUS` tangent to the contact plane at the point, on the
robot's side of its normal; and every collision sphere of ``robot.collision_spheres``.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pinocchio as pin

from repro.errors import InputError
from repro.models.robot import RobotModel

#: Thickness of a sole box [m] (estimate; Talos's foot collision box is 0.02 m thick).
SOLE_THICKNESS = 0.02
#: Width of the box of a two-point (sagittal) sole [m]: the planar model ignores it
#: (HRP-2's foot is 0.138 m wide, jrl-walkgen HRP2Specificities.xml).
PLANAR_SOLE_WIDTH = 0.138
#: Radius of the sphere that stands for a point (hand) contact [m] (estimate).
HAND_RADIUS = 0.02

_FT = pin.FrameType


@dataclass(frozen=True)
class Primitive:
    """A collision primitive attached to a frame of the robot.

    Attributes:
        name: unique name (``<contact>_box``, ``<contact>_sphere``,
            ``<frame>_sphere<k>``).
        frame: Pinocchio frame the primitive is attached to.
        kind: ``"box"`` or ``"sphere"``.
        size: half extents (3,) [m] of a box, (radius,) [m] of a sphere.
        translation: (3,) centre in the frame [m].
        rotation: (3, 3) orientation in the frame (box axes as columns).
        contact: name of the contact frame it stands for, or ``""`` for a body sphere.
    """

    name: str
    frame: str
    kind: str
    size: tuple[float, ...]
    translation: np.ndarray
    rotation: np.ndarray
    contact: str = ""


def _plane_basis(n: np.ndarray) -> np.ndarray:
    """Columns (t1, t2, n): t1 the frame's x axis projected on the plane (else y)."""
    n = n / np.linalg.norm(n)
    for e in (np.array([1.0, 0.0, 0.0]), np.array([0.0, 1.0, 0.0])):
        t = e - (e @ n) * n
        if np.linalg.norm(t) > 1e-6:
            t1 = t / np.linalg.norm(t)
            return np.column_stack([t1, np.cross(n, t1), n])
    raise InputError("normal: degenerate")  # unreachable for a unit normal


def collision_primitives(robot: RobotModel) -> list[Primitive]:
    """The contact geometry and collision spheres of ``robot`` (module docstring).

    Raises:
        InputError: a multi-point contact whose points are not in one plane
            perpendicular to its normal.
    """
    out: list[Primitive] = []
    for name, cf in robot.contact_frames.items():
        pts = np.atleast_2d(np.asarray(cf.points, dtype=float))
        B = _plane_basis(np.asarray(cf.normal, dtype=float))
        n = B[:, 2]
        if len(pts) == 1:
            out.append(Primitive(f"{name}_sphere", cf.frame, "sphere", (HAND_RADIUS,),
                                 pts[0] + HAND_RADIUS * n, np.eye(3), name))
            continue
        h = pts @ n
        if np.ptp(h) > 1e-9:
            raise InputError(f"contact_frames[{name!r}]: points are not in a plane "
                             f"perpendicular to the normal (spread {np.ptp(h):.3g} m)")
        uv = pts @ B[:, :2]
        lo, hi = uv.min(axis=0), uv.max(axis=0)
        half = 0.5 * (hi - lo)
        if half[1] < 1e-9:  # collinear points along t1 (a sagittal sole)
            half[1] = 0.5 * PLANAR_SOLE_WIDTH
        if half[0] < 1e-9:
            raise InputError(f"contact_frames[{name!r}]: points coincide in the plane")
        centre = B[:, :2] @ (0.5 * (lo + hi)) + (h[0] + 0.5 * SOLE_THICKNESS) * n
        out.append(Primitive(f"{name}_box", cf.frame, "box",
                             (float(half[0]), float(half[1]), 0.5 * SOLE_THICKNESS),
                             centre, B, name))
    for frame, spheres in robot.collision_spheres.items():
        for k, (c, r) in enumerate(spheres):
            out.append(Primitive(f"{frame}_sphere{k}", frame, "sphere", (float(r),),
                                 np.asarray(c, dtype=float), np.eye(3)))
    return out


# --------------------------------------------------------------------------- URDF text
def _num(x: float) -> str:
    return repr(float(x))


def _vec(v) -> str:
    return " ".join(_num(x) for x in v)


def _origin(parent: ET.Element, M: pin.SE3) -> None:
    ET.SubElement(parent, "origin", xyz=_vec(M.translation),
                  rpy=_vec(pin.rpy.matrixToRpy(M.rotation)))


_AXES = {"X": (1.0, 0.0, 0.0), "Y": (0.0, 1.0, 0.0), "Z": (0.0, 0.0, 1.0)}


def _joint_kind(jm) -> tuple[str, tuple[float, float, float]]:
    """(URDF type, axis) of a one-DoF Pinocchio joint model."""
    sn = jm.shortname()
    if sn in ("JointModelRX", "JointModelRY", "JointModelRZ"):
        return "revolute", _AXES[sn[-1]]
    if sn in ("JointModelPX", "JointModelPY", "JointModelPZ"):
        return "prismatic", _AXES[sn[-1]]
    if sn == "JointModelRevoluteUnaligned":
        return "revolute", tuple(float(a) for a in jm.extract().axis)
    if sn == "JointModelPrismaticUnaligned":
        return "prismatic", tuple(float(a) for a in jm.extract().axis)
    raise InputError(f"joint model {sn}: only one-DoF revolute/prismatic joints can be "
                     "exported below the floating root")


def _body_frame(model: pin.Model, jid: int) -> int | None:
    """The BODY frame of joint ``jid`` at its origin (the link Pinocchio's URDF parser
    or the suite's builders attach to the joint), or None."""
    for fid, f in enumerate(model.frames):
        if f.type == _FT.BODY and f.parentJoint == jid and \
                np.allclose(f.placement.homogeneous, np.eye(4), atol=1e-15):
            return fid
    return None


def _root_comment(robot: RobotModel) -> str:
    if robot.base == "planar":
        return ("floating root convention: this file has no root joint; attach to the "
                "root link a slide along world x, a slide along world z and a hinge about "
                "y, in that order (repro.models.base.composite_planar): q[:3] = (x, z, "
                "pitch) of repro.")
    return ("floating root convention: this file has no root joint; attach a 6-DoF free "
            "joint to the root link (Pinocchio JointModelFreeFlyer, MuJoCo freejoint). "
            "repro's q[:6] = (x, y, z, yaw, roll, pitch) with R = Rz(yaw) Rx(roll) "
            "Ry(pitch) (repro.models.base.composite_spatial); map to the free-flyer "
            "state with repro.models.base.to_freeflyer.")


def to_urdf(robot: RobotModel, collisions: bool = True) -> str:
    """The URDF text of ``robot`` (module docstring: conventions, what is exact).

    Args:
        robot: the model (its ``model`` with the composite base as joint 1).
        collisions: write the :func:`collision_primitives` as ``<collision>`` elements.

    Raises:
        InputError: a joint below the root is not a one-DoF revolute/prismatic joint,
            or two exported links or joints would share a name.
    """
    model = robot.model
    root = ET.Element("robot", name=robot.name)
    root.append(ET.Comment(f" generated by repro.models.export from the repro model "
                           f"{robot.name!r}; {_root_comment(robot)} "))
    link_of: dict[int, str] = {}
    body_fids: set[int] = set()
    for jid in range(1, model.njoints):
        fid = _body_frame(model, jid)
        if fid is None:
            name = "root_link" if jid == 1 else f"{model.names[jid]}_link"
        else:
            name = model.frames[fid].name
            body_fids.add(fid)
        link_of[jid] = name
    links: dict[str, ET.Element] = {}

    def add_link(name: str) -> ET.Element:
        if name in links:
            raise InputError(f"link name {name!r}: used twice in the export of {robot.name}")
        el = ET.SubElement(root, "link", name=name)
        links[name] = el
        return el

    joint_names: set[str] = set()

    def add_joint(name: str, kind: str, parent: str, child: str, M: pin.SE3) -> ET.Element:
        if name in joint_names:
            raise InputError(f"joint name {name!r}: used twice in the export of {robot.name}")
        joint_names.add(name)
        el = ET.SubElement(root, "joint", name=name, type=kind)
        _origin(el, M)
        ET.SubElement(el, "parent", link=parent)
        ET.SubElement(el, "child", link=child)
        return el

    act = {n: i for i, n in enumerate(robot.joint_names)}
    for jid in range(1, model.njoints):
        el = add_link(link_of[jid])
        I = model.inertias[jid]
        if I.mass > 0:
            inl = ET.SubElement(el, "inertial")
            ET.SubElement(inl, "origin", xyz=_vec(I.lever), rpy="0 0 0")
            ET.SubElement(inl, "mass", value=_num(I.mass))
            J = I.inertia
            ET.SubElement(inl, "inertia", ixx=_num(J[0, 0]), ixy=_num(J[0, 1]),
                          ixz=_num(J[0, 2]), iyy=_num(J[1, 1]), iyz=_num(J[1, 2]),
                          izz=_num(J[2, 2]))
        if jid == 1:
            continue
        name = model.names[jid]
        kind, axis = _joint_kind(model.joints[jid])
        parent = model.parents[jid]
        if parent < 1:
            raise InputError(f"joint {name!r}: attached to the universe; the export needs "
                             "a floating root as joint 1")
        j = add_joint(name, kind, link_of[parent], link_of[jid], model.jointPlacements[jid])
        ET.SubElement(j, "axis", xyz=_vec(axis))
        if name in act:
            i = act[name]
            lo, up = robot.lower[i], robot.upper[i]
            vel, eff = robot.velocity_limit[i], robot.torque_limit[i]
        else:
            iq, iv = model.joints[jid].idx_q, model.joints[jid].idx_v
            lo, up = model.lowerPositionLimit[iq], model.upperPositionLimit[iq]
            vel, eff = model.velocityLimit[iv], model.effortLimit[iv]
        ET.SubElement(j, "limit", lower=_num(lo), upper=_num(up), effort=_num(eff),
                      velocity=_num(vel))
    # every other frame (operational frames, body frames of merged links) as a
    # massless link fixed to its parent joint's link
    for fid, f in enumerate(model.frames):
        if f.type in (_FT.JOINT, _FT.FIXED_JOINT) or fid in body_fids or f.parentJoint < 1:
            continue
        add_link(f.name)
        prev = model.frames[f.previousFrame] if 0 <= f.previousFrame < len(model.frames) \
            else None
        jname = prev.name if prev is not None and prev.type == _FT.FIXED_JOINT and \
            prev.parentJoint == f.parentJoint else f"{f.name}_joint"
        add_joint(jname, "fixed", link_of[f.parentJoint], f.name, f.placement)
    if collisions:
        for p in collision_primitives(robot):
            fr = model.frames[robot.frame_id(p.frame)]
            link = links[fr.name if fr.name in links else link_of[fr.parentJoint]]
            M = pin.SE3(p.rotation, p.translation)
            if fr.name not in links:  # a joint frame: the primitive sits on the joint's link
                M = fr.placement * M
            c = ET.SubElement(link, "collision", name=p.name)
            _origin(c, M)
            g = ET.SubElement(c, "geometry")
            if p.kind == "box":
                ET.SubElement(g, "box", size=_vec(2.0 * np.asarray(p.size)))
            else:
                ET.SubElement(g, "sphere", radius=_num(p.size[0]))
    ET.indent(root, space=" ")
    return '<?xml version="1.0"?>\n' + ET.tostring(root, encoding="unicode") + "\n"


def write_urdf(robot: RobotModel, path: str | Path, collisions: bool = True) -> Path:
    """Write :func:`to_urdf` of ``robot`` to ``path``; returns the path."""
    p = Path(path)
    if p.is_dir():
        raise InputError(f"path: {str(p)!r} is a directory; give a file name")
    p.parent.mkdir(parents=True, exist_ok=True)
    p.write_text(to_urdf(robot, collisions))
    return p


def root_link(robot: RobotModel) -> str:
    """Name of the exported root link (the base body)."""
    fid = _body_frame(robot.model, 1)
    return "root_link" if fid is None else robot.model.frames[fid].name


def load_exported(urdf: str | Path, base: str) -> pin.Model:
    """Pinocchio model of an exported URDF (text or path) with the root joint of ``base``
    ("spatial", "planar" or "freeflyer"; :func:`repro.models.base.root_joint`)."""
    from repro.models.base import root_joint

    text = Path(urdf).read_text() if isinstance(urdf, Path) else str(urdf)
    if not text.lstrip().startswith("<"):
        text = Path(text).read_text()
    return pin.buildModelFromXML(text, root_joint(base))


__all__ = ["HAND_RADIUS", "PLANAR_SOLE_WIDTH", "Primitive", "SOLE_THICKNESS",
           "collision_primitives", "load_exported", "root_link", "to_urdf", "write_urdf"]
