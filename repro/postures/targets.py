"""Contact targets of a posture: where a robot contact frame must be, as data.

A :class:`Target` is either a *placement* (a multi-point contact such as a sole or a
seat: the contact frame's origin and orientation are imposed, so every contact point
lies on the surface) or a *point* target (a single-point contact such as a hand or a
quadruped's foot: the point's position is imposed and its normal is kept within
``max_tilt`` of the surface normal).

:func:`on_surface` builds either kind from the robot's contact geometry: a surface
point, the surface normal, and a yaw about the normal — the rule every named posture
and every target list of a scenario goes through.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from repro.errors import InputError
from repro.models import RobotModel, load
from repro.models.base import base_rotation

#: Maximum tilt [rad] between a point contact's normal and the surface normal (hands).
DEFAULT_MAX_TILT = np.pi / 4
#: Tilt of point feet [rad]: a point transmits no moment, any orientation will do.
FREE_TILT = np.pi


@dataclass
class Target:
    """A contact target.

    Attributes:
        contact: contact name of the robot (``robot.contact_frames``).
        position: (3,) world position [m] of the frame origin (placement
            targets) or of the contact point (point targets).
        rotation: (3, 3) world orientation of the contact frame (placement
            target), or None (point target: position only).
        normal: (3,) world surface normal, pointing out of the surface into the
            robot (used for the tilt constraint and the force check).
        max_tilt: [rad] maximum angle between the frame's contact normal and
            ``normal`` (point targets only; π: unconstrained).
        support: whether the contact carries load in the posture (it counts in the
            support polygon and the balance LP); False: the contact is only put
            in place (touching, unloaded), e.g. the foot that lifts next.
    """

    contact: str
    position: np.ndarray
    rotation: np.ndarray | None = None
    normal: np.ndarray = field(default_factory=lambda: np.array([0.0, 0.0, 1.0]))
    max_tilt: float = DEFAULT_MAX_TILT
    support: bool = True


def align(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """The smallest rotation R with R a = b (unit vectors; Rodrigues' formula)."""
    a = np.asarray(a, float) / np.linalg.norm(a)
    b = np.asarray(b, float) / np.linalg.norm(b)
    v = np.cross(a, b)
    c = float(a @ b)
    if np.linalg.norm(v) < 1e-12:
        if c > 0:
            return np.eye(3)
        # half turn about any axis orthogonal to a
        p = np.array([1.0, 0, 0]) if abs(a[0]) < 0.9 else np.array([0, 1.0, 0])
        u = np.cross(a, p)
        u /= np.linalg.norm(u)
        return 2.0 * np.outer(u, u) - np.eye(3)
    K = np.array([[0, -v[2], v[1]], [v[2], 0, -v[0]], [-v[1], v[0], 0.0]])
    return np.eye(3) + K + K @ K / (1.0 + c)


def about(axis: np.ndarray, angle: float) -> np.ndarray:
    """Rotation of ``angle`` [rad] about the unit ``axis``."""
    u = np.asarray(axis, float) / np.linalg.norm(axis)
    K = np.array([[0, -u[2], u[1]], [u[2], 0, -u[0]], [-u[1], u[0], 0.0]])
    return np.eye(3) + np.sin(angle) * K + (1.0 - np.cos(angle)) * K @ K


def frame_yaw(R: np.ndarray) -> float:
    """Heading [rad] of a frame: atan2(R[1, 0], R[0, 0])."""
    return float(np.arctan2(R[1, 0], R[0, 0]))


def on_surface(robot: RobotModel, contact: str, point: np.ndarray,
               normal=(0.0, 0.0, 1.0), yaw: float = 0.0,
               max_tilt: float | None = None, support: bool = True) -> Target:
    """Target putting ``contact`` on a surface through ``point`` with ``normal``.

    Multi-point contacts become placements: the contact frame is turned so that
    its contact normal equals ``normal`` (smallest rotation) and then by ``yaw``
    about it [rad] (about world z: the heading for a floor); its origin is ``point``
    moved along the normal until the centroid of the contact points lies in the
    surface plane (for a sole frame whose points have z = 0: exactly ``point``).
    Single-point contacts become point targets at ``point``; ``max_tilt`` defaults
    to π/4 for hands and π (free) otherwise.

    Args:
        robot: the model.
        contact: one of ``robot.contact_frames``.
        point: (3,) world point of the surface [m].
        normal: (3,) surface normal into the robot (normalised here).
        yaw: heading about the normal [rad].
        max_tilt: [rad] (point targets).
        support: see :class:`Target`.
    """
    c = robot.contact(contact)
    n = np.asarray(normal, dtype=float)
    if n.shape != (3,) or not np.all(np.isfinite(n)) or np.linalg.norm(n) == 0:
        raise InputError(f"normal: expected a non-zero 3-vector, got {normal!r}")
    n = n / np.linalg.norm(n)
    p = np.asarray(point, dtype=float)
    if p.shape != (3,) or not np.all(np.isfinite(p)):
        raise InputError(f"point: expected a finite 3-vector, got {point!r}")
    if len(c.points) == 1:
        if max_tilt is None:
            max_tilt = DEFAULT_MAX_TILT if c.role == "hand" else FREE_TILT
        return Target(contact, p.copy(), None, n, float(max_tilt), support)
    if np.allclose(n, [0.0, 0.0, 1.0]) and np.allclose(c.normal, [0.0, 0.0, 1.0]):
        R = base_rotation(yaw, 0.0, 0.0)  # a floor: the heading only
    else:
        R = about(n, yaw) @ align(c.normal, n)
    cbar = R @ np.asarray(c.points, float).mean(axis=0)
    origin = p - float(cbar @ n) * n  # the points' centroid in the plane through `point`
    return Target(contact, origin, R, n, DEFAULT_MAX_TILT if max_tilt is None
                  else float(max_tilt), support)


def where_in(robot: RobotModel, q: np.ndarray, contact: str) -> tuple[np.ndarray, float]:
    """(point, yaw) of ``contact`` at configuration q.

    The point is the contact point (single-point
    contacts) or the frame origin (multi-point), and the frame's heading [rad].
    """
    c = robot.contact(contact)
    M = robot.frame_placement(q, c.frame)
    if len(c.points) == 1:
        return robot.contact_points(q, contact)[0].copy(), frame_yaw(M.rotation)
    return M.translation.copy(), frame_yaw(M.rotation)


def targets_of(robot: RobotModel | str, posture) -> list[Target]:
    """The contact targets a :class:`repro.postures.Posture` reached.

    Placements of multi-point contacts, positions of single-point ones), e.g. to rebuild its stance;
    contacts that were only put in place keep ``support = False``.
    """
    robot = load(robot) if isinstance(robot, str) else robot
    out = []
    sup = set(posture.supports) if posture.supports else set(posture.targets)
    for k, pts in posture.targets.items():
        if len(pts) == 1 and len(robot.contact(k).points) == 1:
            out.append(Target(k, pts[0], None, posture.normals[k], support=k in sup))
        else:
            M = robot.frame_placement(posture.q, robot.contact(k).frame)
            out.append(Target(k, M.translation.copy(), M.rotation.copy(), posture.normals[k],
                              support=k in sup))
    return out
