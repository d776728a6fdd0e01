"""A posture declared as data: a list of contact targets, a reference, balance or not.

This is the form a scenario's ``[postures.<key>]`` table takes when it gives
``targets`` instead of a named posture::

    [postures.lean_in]
    time = 1.0
    reference = "start"        # another posture key, or a robot reference configuration
    joints = { left_elbow_joint = 0.8 }   # optional overrides of the reference [rad]
    balance = true             # CoM over the support, forces in the cones (default true)
    margin = 0.02              # [m] CoM margin inside the support polygon
    targets = [
      { contact = "r_sole" },                        # where it is in the reference, on z = 0
      { contact = "l_sole" },
      { contact = "r_hand", position = [0.35, -0.15, 0.45], normal = [0, 0, 1] },
    ]

Target fields (``contact`` required; 3D coordinates (x, y, z), planar (x, z)):

* ``position`` [m]: the surface point: the contact point (single-point contacts) or
  the frame origin (multi-point); omitted: where the contact is in the reference,
  moved by ``offset`` [m], on the plane at ``height`` [m] (default 0.0);
* ``normal``: the surface normal into the robot (default +z);
* ``yaw`` [rad]: heading of a multi-point contact about the normal (default: its
  heading in the reference when ``position`` is omitted, else 0);
* ``max_tilt`` [rad] (point contacts): bound on the angle between the contact normal
  and the surface normal (default π/4 for hands, free otherwise);
* ``support`` (default true): false puts the contact in place without load (it
  does not count in the support polygon nor in the balance).

:func:`check` validates such a parameter table against a robot (named errors);
:func:`from_targets` solves it.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from repro.errors import InputError, NotFoundError
from repro.models import RobotModel
from repro.postures.ik import as_robot, solve
from repro.postures.params import Frozen, freeze, number, vector
from repro.postures.result import Posture
from repro.postures.targets import Target, on_surface, where_in

TARGET_FIELDS = ("contact", "position", "offset", "height", "normal", "yaw", "max_tilt",
                 "support")


def _dims(robot: RobotModel) -> tuple[int, tuple[int, ...]]:
    """(dimension, coordinate indices of the world) of a robot's targets."""
    return (2, (0, 2)) if robot.base == "planar" else (3, (0, 1, 2))


def _lift(robot: RobotModel, v: tuple[float, ...]) -> np.ndarray:
    """Planar (x, z) -> (x, 0, z); 3D unchanged."""
    if robot.base == "planar":
        return np.array([v[0], 0.0, v[1]])
    return np.array(v, dtype=float)


def check_target(robot: RobotModel, t: Any, where: str) -> Frozen:
    """Validate one target table (fields, contact name, vector sizes)."""
    if not isinstance(t, dict):
        raise InputError(f"{where}: expected a table {{ contact = ..., ... }}, got {t!r}")
    bad = set(t) - set(TARGET_FIELDS)
    if bad:
        raise InputError(f"{where}.{sorted(bad)[0]}: unknown target field (known: "
                         f"{', '.join(TARGET_FIELDS)})")
    if "contact" not in t:
        raise InputError(f"{where}.contact: required (one of {', '.join(robot.contact_frames)})")
    if t["contact"] not in robot.contact_frames:
        raise InputError(f"{where}.contact: {t['contact']!r} is not a contact frame of "
                         f"{robot.name}; available: {', '.join(robot.contact_frames)}")
    d, _ = _dims(robot)
    out: dict[str, Any] = {"contact": t["contact"]}
    for k in ("position", "offset", "normal"):
        if k in t:
            out[k] = vector(t[k], f"{where}.{k}", (d,))
    if "normal" in out and not any(out["normal"]):
        raise InputError(f"{where}.normal: must be non-zero")
    if "position" in t and ("offset" in t or "height" in t):
        raise InputError(f"{where}: give either position, or offset/height relative to the "
                         f"reference, not both")
    if "height" in t:
        out["height"] = number(t["height"], f"{where}.height")
    if "yaw" in t:
        out["yaw"] = number(t["yaw"], f"{where}.yaw")
    if "max_tilt" in t:
        out["max_tilt"] = number(t["max_tilt"], f"{where}.max_tilt", 0.0, np.pi + 1e-12)
    if "support" in t:
        if not isinstance(t["support"], bool):
            raise InputError(f"{where}.support: expected true or false, got {t['support']!r}")
        out["support"] = t["support"]
    return freeze(out)


def check(robot: RobotModel | str, params: dict[str, Any], where: str = "params",
          resolve=None) -> dict[str, Any]:
    """Validate the parameters of a target-list posture against ``robot``.

    Args:
        robot: the model (its contacts, joints and reference configurations).
        params: ``targets`` (list of target tables, required), ``reference`` (str: a
            robot reference configuration, or a table ``{posture, params}`` of another
            posture), ``joints`` (joint -> angle [rad]), ``balance``, ``margin``,
            ``com_x``, ``clearance``.
        where: field path for the messages.
        resolve: optional callable ``name -> {posture, params}`` for a reference that
            is not a robot reference configuration (a scenario's posture keys).

    Returns:
        The normalised (hashable) parameters.

    Raises:
        InputError: naming the offending field.
    """
    robot = as_robot(robot)
    tl = params.get("targets")
    if not isinstance(tl, (list, tuple)) or not tl:
        raise InputError(f"{where}.targets: expected a non-empty list of target tables")
    out: dict[str, Any] = dict(params)
    out["targets"] = tuple(check_target(robot, t, f"{where}.targets[{i}]")
                           for i, t in enumerate(tl))
    seen = [t["contact"] for t in out["targets"]]
    dup = sorted({c for c in seen if seen.count(c) > 1})
    if dup:
        raise InputError(f"{where}.targets: contact {dup[0]!r} targeted twice")
    ref = params.get("reference")
    if isinstance(ref, str):
        if ref not in robot.references:
            if resolve is None:
                raise NotFoundError("reference configuration", ref, robot.references)
            out["reference"] = freeze(resolve(ref))
    elif isinstance(ref, dict):
        if set(ref) != {"posture", "params"}:
            raise InputError(f"{where}.reference: a posture reference is a table with "
                             f"'posture' and 'params'")
        out["reference"] = freeze(ref)
    elif ref is not None:
        raise InputError(f"{where}.reference: expected a name, got {ref!r}")
    joints = params.get("joints", {})
    if not isinstance(joints, dict):
        raise InputError(f"{where}.joints: expected a table joint = angle [rad]")
    for j, v in joints.items():
        if j not in robot.joint_names:
            raise InputError(f"{where}.joints.{j}: unknown joint of {robot.name}; available: "
                             f"{', '.join(robot.joint_names)}")
        number(v, f"{where}.joints.{j}")
    if joints:
        out["joints"] = freeze({j: float(v) for j, v in joints.items()})
    return out


def _q_ref(robot: RobotModel, reference, joints) -> np.ndarray:
    from repro.postures.registry import get

    if reference is None:
        q = robot.q0.copy()
    elif isinstance(reference, str):
        if reference not in robot.references:
            raise NotFoundError("reference configuration", reference, robot.references)
        q = robot.references[reference].copy()
    else:
        q = get(reference["posture"], robot, **dict(reference["params"])).q.copy()
    for j, v in dict(joints or {}).items():
        q[robot.q_index(j)] = float(v)
    return q


def build_targets(robot: RobotModel, targets, q_ref: np.ndarray) -> list[Target]:
    """Targets of validated target tables.

    :class:`Target` objects of validated target tables (positions omitted: taken
    from ``q_ref``).
    """
    out = []
    for t in targets:
        name = t["contact"]
        if "position" in t:
            p = _lift(robot, t["position"])
            yaw = float(t.get("yaw", 0.0))
        else:
            p0, yaw0 = where_in(robot, q_ref, name)
            off = _lift(robot, t.get("offset", (0.0,) * _dims(robot)[0]))
            p = np.array([p0[0] + off[0], p0[1] + off[1], float(t.get("height", 0.0)) + off[2]])
            if robot.base == "planar":
                p[1] = p0[1]
            yaw = float(t.get("yaw", yaw0))
        n = _lift(robot, t.get("normal", (0.0, 1.0) if robot.base == "planar"
                               else (0.0, 0.0, 1.0)))
        out.append(on_surface(robot, name, p, n, yaw=yaw, max_tilt=t.get("max_tilt"),
                              support=bool(t.get("support", True))))
    return out


def from_targets(robot: RobotModel | str, targets, reference=None, joints=None,
                 balance: bool = True, margin: float = 0.02, com_x: float | None = None,
                 clearance: float = 0.005) -> Posture:
    """Solve the target-list posture (parameters as :func:`check` describes them).

    Args:
        robot: model or name.
        targets: target tables (see the module docstring).
        reference: None (``robot.q0``), a reference configuration name, or a table
            ``{posture, params}`` of another posture whose solution is the reference.
        joints: joint -> angle [rad] overriding the reference.
        balance: require static balance (see :func:`repro.postures.solve`).
        margin: CoM margin [m].
        com_x: optional imposed CoM x [m].
        clearance: collision-sphere clearance [m].
    """
    robot = as_robot(robot)
    p = check(robot, {"targets": targets, "reference": reference, "joints": joints or {}},
              where="params")
    q_ref = _q_ref(robot, p.get("reference"), p.get("joints"))
    tg = build_targets(robot, p["targets"], q_ref)
    params = {"targets": p["targets"], "reference": p.get("reference"),
              "joints": p.get("joints"), "balance": balance, "margin": margin,
              "com_x": com_x, "clearance": clearance}
    return solve(robot, tg, q_ref=q_ref, margin=margin, com_x=com_x, clearance=clearance,
                 balance=balance, name="targets", params=params)


def configuration(robot: RobotModel | str, reference: Any = None, joints: Any = None
                  ) -> Posture:
    """A configuration given outright: no IK, no balance.

    A robot reference configuration (or the model's q0) with optional joint angles
    overriding it [rad].

    For a fixed-base robot (an arm bolted to the world) this is the only kind of key
    posture that makes sense; for a floating base the caller states the base coordinates
    through the reference, and nothing is checked but the joint limits.

    Raises:
        NotFoundError: an unknown reference or joint (listing the known ones).
        InputError: a configuration outside the joint position limits.
    """
    r = as_robot(robot)
    q = _q_ref(r, reference, joints)
    if not r.in_limits(q, 1e-12):
        raise InputError("configuration: outside the joint position limits")
    return Posture(name="configuration", robot=r.name,
                   params={"reference": reference, "joints": dict(joints or {})}, q=q,
                   targets={}, reached={}, normals={}, residual=0.0, com=r.com(q),
                   support_polygon=np.zeros((0, 2)), com_margin=float("nan"),
                   force_margin=float("nan"), lp_forces={}, closed_form_forces=None,
                   closed_form_cone_violation=None, min_collision_distance=None,
                   mu=float(r.mu) if r.mu is not None else float("nan"), iterations=0,
                   status="given", balance_required=False)
