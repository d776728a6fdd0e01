"""A fingerprint of a robot model: what a motion was planned with, recorded in its file.

The fingerprint is a SHA-256 of a canonical JSON text of the model's numbers, split into
named parts so that a mismatch can say *what* differs:

* ``kinematics``: every joint (name, Pinocchio type, parent, placement) and the base
  convention;
* ``inertias``: every body's mass [kg], centre of mass [m] and rotational inertia
  [kg·m²] (Pinocchio's ``model.inertias``);
* ``limits``: the actuated joint names and their position [rad], velocity [rad/s] and
  torque [N·m] limits;
* ``contacts``: every contact frame (name, Pinocchio frame, its parent joint and
  placement, the contact points [m], the normal);
* ``collision``: the collision spheres (frame, centre [m], radius [m]) and pairs;
* ``parameters``: the parameter table's rows (kind, name, quantity, value, unit), its
  source texts excluded (a citation fix does not change the model).

Floats are written with ``repr`` (the shortest text that reads back to the same
double), so the hash is the same on every platform for the same numbers, and any change
of a number changes it.  ``fingerprint(robot)`` takes a :class:`repro.models.RobotModel`
(or anything with the same attributes, e.g. a fixed-base arm adapter);
:func:`differences` names the parts in which two fingerprints differ.
"""

from __future__ import annotations

import hashlib
import json
from typing import Any

import numpy as np

from repro.errors import InputError

__all__ = ["PARTS", "differences", "fingerprint"]

#: The parts of a fingerprint, in order.
PARTS = ("kinematics", "inertias", "limits", "contacts", "collision", "parameters")


def _num(x: Any) -> Any:
    a = np.asarray(x, dtype=float)
    if a.ndim == 0:
        return repr(float(a))
    return [_num(v) for v in a]


def _digest(obj: Any) -> str:
    text = json.dumps(obj, sort_keys=True, separators=(",", ":"), ensure_ascii=True)
    return hashlib.sha256(text.encode("ascii")).hexdigest()


def _placement(M: Any) -> dict[str, Any]:
    return {"R": _num(np.asarray(M.rotation)), "p": _num(np.asarray(M.translation))}


def _kinematics(model: Any, base: str) -> dict[str, Any]:
    joints = []
    for j in range(1, model.njoints):
        joints.append({"name": model.names[j], "type": model.joints[j].shortname(),
                       "parent": int(model.parents[j]),
                       "placement": _placement(model.jointPlacements[j]),
                       "nq": int(model.joints[j].nq), "nv": int(model.joints[j].nv)})
    return {"base": base, "joints": joints, "gravity": _num(np.asarray(model.gravity.linear))}


def _inertias(model: Any) -> list[dict[str, Any]]:
    out = []
    for j in range(1, model.njoints):
        Y = model.inertias[j]
        out.append({"joint": model.names[j], "mass": _num(Y.mass), "lever": _num(Y.lever),
                    "inertia": _num(np.asarray(Y.inertia))})
    return out


def _contacts(model: Any, frames: dict[str, Any]) -> list[dict[str, Any]]:
    out = []
    for name, cf in frames.items():
        fid = model.getFrameId(cf.frame)
        fr = model.frames[fid]
        out.append({"name": name, "frame": cf.frame, "parent": model.names[fr.parentJoint],
                    "placement": _placement(fr.placement),
                    "points": _num(np.atleast_2d(cf.points)),
                    "normal": _num(getattr(cf, "normal", np.zeros(3)))})
    return out


def _collision(robot: Any) -> dict[str, Any]:
    spheres = getattr(robot, "collision_spheres", None) or {}
    pairs = getattr(robot, "collision_pairs", None) or []
    return {"spheres": {k: [{"c": _num(c), "r": _num(r)} for c, r in v]
                        for k, v in sorted(spheres.items())},
            "pairs": [list(p) for p in pairs]}


def _parameters(robot: Any) -> list[list[Any]]:
    df = getattr(robot, "parameters", None)
    if df is None or len(df) == 0:
        return []
    cols = [c for c in ("kind", "name", "quantity", "value", "unit") if c in df.columns]
    rows = []
    for rec in df[cols].itertuples(index=False):
        rows.append([_num(v) if isinstance(v, float | np.floating | int | np.integer)
                     and not isinstance(v, bool) else str(v) for v in rec])
    return rows


def fingerprint(robot: Any) -> dict[str, Any]:
    """The fingerprint of a robot model (module docstring).

    Args:
        robot: a :class:`repro.models.RobotModel` (``model``, ``base``, ``joint_names``,
            ``lower``, ``upper``, ``velocity_limit``, ``torque_limit``,
            ``contact_frames``, ``collision_spheres``, ``collision_pairs``,
            ``parameters``) or an object with the same attributes.

    Returns:
        ``{"algorithm": "sha256", "sha256": <hex of the whole>, "parts": {part: hex}}``.
    """
    try:
        model = robot.model
        limits = {"joint_names": [str(n) for n in robot.joint_names],
                  "lower": _num(robot.lower), "upper": _num(robot.upper),
                  "velocity": _num(robot.velocity_limit), "torque": _num(robot.torque_limit)}
        content = {
            "kinematics": _kinematics(model, str(robot.base)),
            "inertias": _inertias(model),
            "limits": limits,
            "contacts": _contacts(model, dict(getattr(robot, "contact_frames", {}) or {})),
            "collision": _collision(robot),
            "parameters": _parameters(robot),
        }
    except AttributeError as exc:
        raise InputError(f"robot: not a robot model ({exc})") from None
    parts = {k: _digest(content[k]) for k in PARTS}
    return {"algorithm": "sha256", "sha256": _digest(parts), "parts": parts}


def differences(recorded: dict[str, Any] | None, current: dict[str, Any]) -> list[str]:
    """Parts in which a recorded fingerprint differs from the current one.

    ``[]`` when they agree; ``["sha256"]`` when the recorded one has no parts to compare.

    Raises:
        InputError: ``recorded`` is not a fingerprint.
    """
    if recorded is None:
        return []
    if not isinstance(recorded, dict) or "sha256" not in recorded:
        raise InputError("model.fingerprint: expected {'sha256': ..., 'parts': {...}}")
    if recorded["sha256"] == current["sha256"]:
        return []
    rp = recorded.get("parts") or {}
    diff = [k for k in PARTS if k in rp and rp[k] != current["parts"].get(k)]
    return diff or ["sha256"]
