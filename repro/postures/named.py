"""The named postures, as target lists built from the contact roles a robot declares.

Nothing here depends on a robot's name: the feet are the contacts of role ``foot``,
the hands those of role ``hand``, the seat the one of role ``seat``; the parameters a
caller omits (table height and distance, wall distance and height, hand spacing, the
arm-forward and sitting references) come from the robot's
:class:`repro.models.PostureDefaults` (stated choices, with their source).

* :func:`half_sitting` (alias ``standing``): the reference configuration with every
  foot on the floor z = 0 where it is (x, y and heading kept);
* :func:`hands_on_table`: feet there, the hands on a horizontal table ahead;
* :func:`hands_on_wall`: feet there, the hands on a vertical wall ahead;
* :func:`sitting_on_chair`: the seat contact on a seat, the feet flat on the floor.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from repro.errors import InputError, NotFoundError
from repro.models import RobotModel
from repro.models.base import base_rotation
from repro.postures.ik import as_robot, solve
from repro.postures.result import Posture
from repro.postures.targets import DEFAULT_MAX_TILT, Target, on_surface, where_in


def _planar(robot: RobotModel) -> bool:
    return robot.base == "planar"


def _role(robot: RobotModel, role: str, posture: str) -> list[str]:
    names = robot.role(role)
    if not names:
        raise InputError(f"robot {robot.name!r} declares no contact of role {role!r} (needed by "
                         f"{posture}); its contacts: " + ", ".join(
                             f"{n} ({c.role})" for n, c in robot.contact_frames.items()))
    return names


def reference_q(robot: RobotModel, name: str | None) -> np.ndarray:
    """A reference configuration of the robot by name (None: ``robot.q0``)."""
    if name is None:
        return robot.q0.copy()
    if name not in robot.references:
        raise NotFoundError("reference configuration", name, robot.references)
    return robot.references[name].copy()


def feet_targets(robot: RobotModel, q: np.ndarray) -> list[Target]:
    """Every foot on the floor where it is in q.

    Every foot on the floor (z = 0) where it is in ``q`` (x, y and heading kept):
    placements for multi-point feet (soles), point targets with a free normal for
    single-point feet (a quadruped's).
    """
    out = []
    for name in _role(robot, "foot", "the feet targets"):
        p, yaw = where_in(robot, q, name)
        if _planar(robot) and len(robot.contact(name).points) > 1:
            out.append(Target(name, np.array([p[0], p[1], 0.0]), np.eye(3)))
        else:
            out.append(on_surface(robot, name, np.array([p[0], p[1], 0.0]), yaw=yaw))
    return out


def _feet_center(targets: list[Target]) -> np.ndarray:
    return np.mean([t.position for t in targets], axis=0)


def _hand_width(robot: RobotModel, q: np.ndarray, hands: list[str]) -> float:
    """Default distance between the two hand points [m].

    Default distance between the two hand points [m]: the y distance of the robot's
    ``hand_spacing`` joints at q (hands under the shoulders), else of the hands.
    """
    js = robot.posture_defaults.hand_spacing
    if js is None:
        y = sorted(where_in(robot, q, h)[0][1] for h in hands)
        return float(y[-1] - y[0])
    data = robot.model.createData()
    pin.forwardKinematics(robot.model, data, q)
    for j in js:
        if not robot.model.existJointName(j):
            raise NotFoundError("joint", j, robot.joint_names)
    r, left = (data.oMi[robot.model.getJointId(j)].translation[1] for j in js)
    return float(left - r)


def _hands(robot: RobotModel, q: np.ndarray, feet: list[Target], distance: float,
           height: float, hand_width: float | None, normal: np.ndarray, max_tilt: float,
           posture: str) -> tuple[list[Target], float | None]:
    """The hand targets of a table or wall posture.

    The hand targets at ``distance`` ahead of the feet's midpoint, ``height`` high,
    ``hand_width`` apart (each hand on its own side of the feet's midpoint in q).
    """
    hands = _role(robot, "hand", posture)
    c = _feet_center(feet)
    if _planar(robot) or len(hands) == 1:
        if len(hands) != 1:
            raise InputError(f"robot {robot.name!r}: a planar model has one (lumped) hand "
                             f"contact, found {hands}")
        return [on_surface(robot, hands[0], np.array([c[0] + distance, c[1] if not
                                                      _planar(robot) else 0.0, height]),
                           normal, max_tilt=max_tilt)], hand_width
    if len(hands) != 2:
        raise InputError(f"robot {robot.name!r}: {posture} places two hands; role 'hand' has "
                         f"{len(hands)}: {hands}")
    if hand_width is None:
        hand_width = _hand_width(robot, q, hands)
    sides = [1.0 if where_in(robot, q, h)[0][1] > c[1] else -1.0 for h in hands]
    if sides[0] == sides[1]:
        raise InputError(f"robot {robot.name!r}: both hands {hands} are on the same side of the "
                         f"feet's midpoint in the reference posture")
    return [on_surface(robot, h, np.array([c[0] + distance, c[1] + s * hand_width / 2, height]),
                       normal, max_tilt=max_tilt) for h, s in zip(hands, sides, strict=True)], \
        hand_width


def _defaults(robot: RobotModel, what: str, names: tuple[str, str],
              given: tuple[float | None, float | None]) -> tuple[float, float]:
    """The given values, the omitted ones from ``robot.posture_defaults.<what>``."""
    dflt = getattr(robot.posture_defaults, what)
    if dflt is None and None in given:
        raise InputError(f"{', '.join(names)}: robot {robot.name!r} states no default {what}; "
                         f"give both")
    a, b = given
    return (dflt[0] if a is None else float(a)), (dflt[1] if b is None else float(b))


def half_sitting(robot: RobotModel | str, margin: float = 0.02,
                 reference: str | None = None) -> Posture:
    """The reference posture with every foot on the floor (z = 0).

    The joint angles stay those of the reference (``robot.q0``, or the named
    reference configuration) up to the least change that puts the feet exactly on
    the floor (for ``hrp2`` the public base height 0.648702 m leaves the soles 4 µm
    above it).
    """
    robot = as_robot(robot)
    q_ref = reference_q(robot, reference)
    feet = feet_targets(robot, q_ref)
    params: dict = {"margin": margin}
    if reference is not None:
        params["reference"] = reference
    return solve(robot, feet, q_ref=None if reference is None else q_ref, margin=margin,
                 name="half_sitting", params=params)


def hands_on_table(robot: RobotModel | str, height: float | None = None,
                   distance: float | None = None, hand_width: float | None = None,
                   margin: float = 0.02, com_x: float | None = None,
                   max_tilt: float = DEFAULT_MAX_TILT) -> Posture:
    """Feet at their half-sitting places, the hands on a horizontal table in front.

    Args:
        robot: RobotModel or name.
        height: table surface height above the floor [m] (default: the robot's
            ``posture_defaults.table``).
        distance: x of the hand contact points from the midpoint of the feet [m].
        hand_width: y distance between the two hand points [m] (default: the
            distance between the robot's ``hand_spacing`` joints; ignored in 2D).
        margin: CoM margin inside the support polygon (feet + hands) [m].
        com_x: optional CoM x position to impose [m] (e.g. to lean on the hands).
        max_tilt: max angle between hand normal and table normal [rad].
    """
    robot = as_robot(robot)
    height, distance = _defaults(robot, "table", ("height", "distance"), (height, distance))
    if not (0.0 < height < 2.0):
        raise InputError(f"height: table height {height} m out of (0, 2)")
    if distance <= 0.0:
        raise InputError(f"distance: must be > 0, got {distance}")
    hs = half_sitting(robot)
    feet = feet_targets(robot, hs.q)
    hands, hand_width = _hands(robot, hs.q, feet, distance, height, hand_width,
                               np.array([0.0, 0.0, 1.0]), max_tilt, "hands_on_table")
    params = {"height": height, "distance": distance, "hand_width": hand_width,
              "margin": margin, "com_x": com_x, "max_tilt": max_tilt}
    return solve(robot, feet + hands, q_ref=hs.q, margin=margin, com_x=com_x,
                 name="hands_on_table", params=params)


def hands_on_wall(robot: RobotModel | str, distance: float | None = None,
                  height: float | None = None,
                  hand_width: float | None = None, margin: float = 0.02,
                  max_tilt: float = DEFAULT_MAX_TILT, closed_form_cones: bool = False) -> Posture:
    """Feet at their half-sitting places, the hands on a vertical wall in front.

    Args:
        robot: RobotModel or name.
        distance: wall plane x from the midpoint of the feet [m] (default: the
            robot's ``posture_defaults.wall``).
        height: hand contact height [m] (default: the robot's).
        hand_width: y distance between the hand points [m] (3D; default: the
            distance between the ``hand_spacing`` joints).
        margin: CoM margin inside the feet polygon [m] (the robot can stand
            without pushing; the wall forces are checked by the balance LP).
        max_tilt: max angle between hand normal and wall normal [rad].
        closed_form_cones: default False: with β = α = 1 the paper's
            closed form loads the wall contacts with a share of the weight that
            is tangential to the wall, outside μ = 0.3 cones for every CoM
            position (see :func:`repro.postures.closed_form_feasible_com`); the
            posture is statically balanced (LP) but not with the closed-form forces.

    The reference is half-sitting with the robot's ``reach_reference`` joint angles
    (arms raised forward: a wall push, not a crouch).
    """
    robot = as_robot(robot)
    distance, height = _defaults(robot, "wall", ("distance", "height"), (distance, height))
    if distance <= 0.0 or height <= 0.0:
        raise InputError(f"distance, height: must be > 0, got {distance}, {height}")
    hs = half_sitting(robot)
    feet = feet_targets(robot, hs.q)
    hands, hand_width = _hands(robot, hs.q, feet, distance, height, hand_width,
                               np.array([-1.0, 0.0, 0.0]), max_tilt, "hands_on_wall")
    params = {"distance": distance, "height": height, "hand_width": hand_width,
              "margin": margin, "max_tilt": max_tilt}
    q_ref = hs.q.copy()
    for j, v in robot.posture_defaults.reach_reference.items():
        q_ref[robot.q_index(j)] = v
    return solve(robot, feet + hands, q_ref=q_ref, margin=margin, name="hands_on_wall",
                 params=params, closed_form_cones=closed_form_cones)


def sitting_on_chair(robot: RobotModel | str, seat_height: float = 0.32,
                     seat_x: float = -0.30, feet_x: float = 0.0,
                     margin: float = 0.02) -> Posture:
    """The seat contact on a seat, the feet flat on the floor.

    Args:
        robot: a model with a contact of role ``seat`` (``hrp2_2d``: the pelvis).
        seat_height: seat surface height [m].
        seat_x: x of the seat frame (the hip axis above the seat contact points) [m].
        feet_x: x of the sole frames [m].
        margin: CoM margin inside the support (feet to seat) [m].

    The reference is ``robot.q0`` with the robot's ``sitting_reference`` joint
    angles and the base over the seat.
    """
    robot = as_robot(robot)
    seat = _role(robot, "seat", "sitting_on_chair")[0]
    if not (0.05 < seat_height < 1.0):
        raise InputError(f"seat_height: {seat_height} m out of (0.05, 1)")
    planar = _planar(robot)
    if robot.base not in ("planar", "spatial"):
        raise InputError(f"robot: sitting_on_chair needs a floating base; {robot.name!r} is "
                         f"{robot.base}")
    q_ref = robot.q0.copy()
    for j, v in robot.posture_defaults.sitting_reference.items():
        q_ref[robot.q_index(j)] = v
    q_ref[0] = seat_x
    seat_pts = robot.contact(seat).points
    frame_z = seat_height - float(seat_pts[:, 2].mean())
    q_ref[1 if planar else 2] = frame_z
    R0 = np.eye(3) if planar else base_rotation(0.0, 0.0, 0.0)
    feet = []
    for f in _role(robot, "foot", "sitting_on_chair"):
        y = 0.0 if planar else where_in(robot, robot.q0, f)[0][1]
        feet.append(Target(f, np.array([feet_x, y, 0.0]), R0))
    yc = 0.0 if planar else float(np.mean([t.position[1] for t in feet]))
    targets = feet + [Target(seat, np.array([seat_x, yc, frame_z]), R0)]
    params = {"seat_height": seat_height, "seat_x": seat_x, "feet_x": feet_x, "margin": margin}
    return solve(robot, targets, q_ref=q_ref, margin=margin, name="sitting_on_chair",
                 params=params)
