"""The :class:`RobotModel` every experiment runs on, and its contact frames.

Index layout of ``q`` (and of ``v = q̇``, ``a = q̈``; nq == nv):

* 3D models (``base == "spatial"``): ``q[:6] = (x, y, z, yaw, roll, pitch)``,
  base position in the world [m] and the angles of ``R = Rz(yaw) Rx(roll)
  Ry(pitch)`` [rad]; ``q[6:]`` the actuated joints in ``joint_names`` order.
* 2D model (``base == "planar"``): ``q[:3] = (x, z, pitch)``; ``q[3:]`` actuated.
* fixed-base model (``base == "fixed"``): ``q`` holds the actuated joints only.

Contact frames carry a *role* (``foot``, ``hand``, ``seat`` or ``other``): the named
postures of :mod:`repro.postures` build their targets from the roles (feet on the
floor, hands on the table), never from robot names.  Robot-specific stated choices
those postures need (default table and wall, which joints space the hands, an
arm-forward reference) are the model's :class:`PostureDefaults`.

``v`` is exactly ``dq/dt`` (see :mod:`repro.models.base`): the base linear
velocity is the world-frame velocity of the base origin.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import pandas as pd
import pinocchio as pin

from repro.errors import InputError, NotFoundError
from repro.models import base as _base

#: Contact roles the named postures of :mod:`repro.postures` understand.
ROLES = ("foot", "hand", "seat", "other")


@dataclass(frozen=True)
class ContactFrame:
    """Contact points attached to one frame of the robot.

    Attributes:
        name: contact name (e.g. "r_sole", "r_hand").
        frame: Pinocchio frame name the points are expressed in.
        frame_id: its index in ``model.frames``.
        points: (k, 3) contact points in the frame [m] (four sole corners for a
            foot, one point for a hand, two or three points in 2D).
        normal: (3,) nominal contact normal in the frame (unit; for a foot flat
            on the floor or a hand pressing down on a table, the world +z once
            the frame is in its nominal orientation).
        source: where the points come from.
        role: "foot", "hand", "seat" or "other" (:data:`ROLES`).
    """

    name: str
    frame: str
    frame_id: int
    points: np.ndarray
    normal: np.ndarray
    source: str = ""
    role: str = "other"


@dataclass(frozen=True)
class PostureDefaults:
    """Robot-specific stated choices the named postures use when a parameter is omitted.

    Attributes:
        table: (height, distance) [m] of the table of ``hands_on_table`` (surface
            height above the floor; hand points ahead of the feet's midpoint), or None.
        wall: (distance, height) [m] of ``hands_on_wall`` (wall plane ahead of the
            feet's midpoint; hand height), or None.
        hand_spacing: (right, left) joint names whose y distance at the standing
            posture is the default distance between the two hand points (hands under
            the shoulders), or None (then the hands' own y distance is used).
        reach_reference: joint -> angle [rad] overriding the standing posture in the
            reference of ``hands_on_wall`` (arms raised forward: a push, not a crouch).
        sitting_reference: joint -> angle [rad] of the sitting-like reference of
            ``sitting_on_chair`` (hips and knees flexed).
        source: why these values (stated choices, not public data).
    """

    table: tuple[float, float] | None = None
    wall: tuple[float, float] | None = None
    hand_spacing: tuple[str, str] | None = None
    reach_reference: dict[str, float] = field(default_factory=dict)
    sitting_reference: dict[str, float] = field(default_factory=dict)
    source: str = ""


@dataclass
class RobotModel:
    """A robot with a nq == nv composite floating base, limits and contact data.

    Attributes:
        name: registry name ("hrp2", "hrp2_2d", "talos").
        model: the ``pinocchio.Model`` with the composite base as joint 1.
        freeflyer_model: the same bodies with Pinocchio's quaternion free-flyer
            root (cross-check; for ``hrp2_2d`` a 3D free-flyer moving in the plane).
        base: "spatial" (6 base coordinates) or "planar" (3).
        q0: reference posture (half-sitting for the humanoids) [m, rad].
        lower, upper: position limits of the actuated joints [rad].
        velocity_limit: [rad/s], torque_limit: [N·m], actuated joints.
        joint_names: actuated joints, in ``q[n_base:]`` order.
        contact_frames: contact name -> :class:`ContactFrame`.
        collision_spheres: frame name -> list of (center in the frame [m], radius [m]).
        sources: quantity -> where its value came from.
        parameters: tidy table of every parameter with its source column.
        mu: friction coefficient of the robot's published setup (or None).
        collision_pairs: pairs of ``collision_spheres`` frames whose spheres must
            not intersect (arms against torso and legs), for self-collision
            distances.
        references: named reference configurations (robot layout) [m, rad], e.g.
            the SRDF's; ``q0`` is one of them.
        posture_defaults: the stated choices of the named postures
            (:class:`PostureDefaults`).
        urdf: the URDF the model was built from (absolute path), or None.
    """

    name: str
    model: pin.Model
    freeflyer_model: pin.Model
    base: str
    q0: np.ndarray
    lower: np.ndarray
    upper: np.ndarray
    velocity_limit: np.ndarray
    torque_limit: np.ndarray
    joint_names: list[str]
    contact_frames: dict[str, ContactFrame]
    collision_spheres: dict[str, list[tuple[np.ndarray, float]]]
    sources: dict[str, str]
    parameters: pd.DataFrame = field(default_factory=pd.DataFrame)
    mu: float | None = None
    collision_pairs: list[tuple[str, str]] = field(default_factory=list)
    references: dict[str, np.ndarray] = field(default_factory=dict)
    posture_defaults: PostureDefaults = field(default_factory=PostureDefaults)
    urdf: str | None = None

    def __post_init__(self):
        for a in ("q0", "lower", "upper", "velocity_limit", "torque_limit"):
            arr = np.array(getattr(self, a), dtype=float)
            arr.setflags(write=False)
            setattr(self, a, arr)
        if self.model.nq != self.model.nv:
            raise InputError(f"model: nq ({self.model.nq}) != nv ({self.model.nv})")
        n = len(self.joint_names)
        if self.model.nq != self.n_base + n:
            raise InputError("joint_names: length does not match the model")
        for a in ("lower", "upper", "velocity_limit", "torque_limit"):
            if getattr(self, a).shape != (n,):
                raise InputError(f"{a}: expected shape ({n},)")
        for a, b in self.collision_pairs:
            for f in (a, b):
                if f not in self.collision_spheres:
                    raise InputError(f"collision_pairs: {f!r} has no collision spheres")
        if self.base not in _base.COMPOSITE_KINDS:
            raise InputError(f"base: {self.base!r}; expected one of "
                             f"{', '.join(_base.COMPOSITE_KINDS)}")
        for c in self.contact_frames.values():
            if c.role not in ROLES:
                raise InputError(f"contact_frames.{c.name}.role: {c.role!r}; expected one "
                                 f"of {', '.join(ROLES)}")
        refs = {}
        for k, q in self.references.items():
            arr = np.array(q, dtype=float)
            if arr.shape != (self.nq,):
                raise InputError(f"references.{k}: expected shape ({self.nq},)")
            arr.setflags(write=False)
            refs[k] = arr
        self.references = refs

    def sphere_centers(self, q) -> list[tuple[str, np.ndarray, float]]:
        """World centres and radii of every collision sphere at q.

        World centres [m] and radii [m] of every collision sphere at q:
        a list of (frame, center, radius).
        """
        data = self.model.createData()
        pin.framesForwardKinematics(self.model, data, self._check_q(q, "q"))
        out = []
        for f, spheres in self.collision_spheres.items():
            M = data.oMf[self.frame_id(f)]
            for c, r in spheres:
                out.append((f, M.act(np.asarray(c, dtype=float)), float(r)))
        return out

    # ------------------------------------------------------------------ sizes
    def role(self, role: str) -> list[str]:
        """Names of the contact frames of a role.

        Names of the contact frames of ``role`` ("foot", "hand", ...), in
        ``contact_frames`` order.
        """
        if role not in ROLES:
            raise NotFoundError("contact role", role, ROLES)
        return [n for n, c in self.contact_frames.items() if c.role == role]

    @property
    def n_base(self) -> int:
        """Number of base coordinates (6 spatial, 3 planar, 0 fixed)."""
        return _base.BASE_SIZE[self.base]

    @property
    def base_coordinates(self) -> tuple[str, ...]:
        """Names of the base coordinates, in ``q[:n_base]`` order."""
        return _base.BASE_COORDINATES[self.base]

    @property
    def nq(self) -> int:
        """Size of q (== nv)."""
        return self.model.nq

    @property
    def nv(self) -> int:
        """Size of v (== nq)."""
        return self.model.nv

    @property
    def n_actuated(self) -> int:
        """Number of actuated joints."""
        return len(self.joint_names)

    @property
    def total_mass(self) -> float:
        """Sum of the link masses [kg]."""
        return float(sum(I.mass for I in self.model.inertias))

    # --------------------------------------------------------- index mapping
    def actuated(self, q) -> np.ndarray:
        """The actuated-joint part ``q[n_base:]`` of a configuration (or velocity)."""
        q = self._check_q(q, "q")
        return q[self.n_base:].copy()

    def base_part(self, q) -> np.ndarray:
        """The base part ``q[:n_base]`` [m, rad]."""
        q = self._check_q(q, "q")
        return q[: self.n_base].copy()

    def make_q(self, actuated, base=None) -> np.ndarray:
        """Assemble ``q`` from actuated joint values [rad] and base coordinates.

        Args:
            actuated: (n_actuated,) joint values in ``joint_names`` order, or a
                dict name -> value (missing joints take their ``q0`` value).
            base: (n_base,) base coordinates; default ``q0``'s.
        """
        q = self.q0.copy()
        if isinstance(actuated, dict):
            for k, val in actuated.items():
                q[self.n_base + self.joint_index(k)] = float(val)
        else:
            a = np.asarray(actuated, dtype=float)
            if a.shape != (self.n_actuated,):
                raise InputError(f"actuated: expected shape ({self.n_actuated},), got {a.shape}")
            q[self.n_base:] = a
        if base is not None:
            b = np.asarray(base, dtype=float)
            if b.shape != (self.n_base,):
                raise InputError(f"base: expected shape ({self.n_base},), got {b.shape}")
            q[: self.n_base] = b
        return q

    def joint_index(self, name: str) -> int:
        """Index of actuated joint ``name`` in ``joint_names`` (and in ``q[n_base:]``)."""
        try:
            return self.joint_names.index(name)
        except ValueError:
            raise NotFoundError("joint", name, self.joint_names) from None

    def q_index(self, name: str) -> int:
        """Index of actuated joint ``name`` in ``q``."""
        return self.n_base + self.joint_index(name)

    # ---------------------------------------------------------------- frames
    def frame_id(self, name: str) -> int:
        """Index of frame ``name``; raises NotFoundError listing the valid frames."""
        if not self.model.existFrame(name):
            raise NotFoundError("frame", name, [f.name for f in self.model.frames])
        return self.model.getFrameId(name)

    def contact(self, name: str) -> ContactFrame:
        """Contact frame ``name``; raises NotFoundError listing the valid contacts."""
        if name not in self.contact_frames:
            raise NotFoundError("contact frame", name, self.contact_frames)
        return self.contact_frames[name]

    def frame_placement(self, q, name: str) -> pin.SE3:
        """World placement of frame ``name`` at configuration q [m]."""
        fid = self.frame_id(name)
        data = self.model.createData()
        pin.framesForwardKinematics(self.model, data, self._check_q(q, "q"))
        return data.oMf[fid]

    def contact_points(self, q, name: str) -> np.ndarray:
        """World positions (k, 3) [m] of the points of contact ``name`` at q."""
        c = self.contact(name)
        M = self.frame_placement(q, c.frame)
        return c.points @ M.rotation.T + M.translation

    def com(self, q) -> np.ndarray:
        """Centre of mass (3,) in the world [m]."""
        data = self.model.createData()
        return pin.centerOfMass(self.model, data, self._check_q(q, "q")).copy()

    def in_limits(self, q, tol: float = 0.0) -> bool:
        """Whether the actuated joints of q are within [lower - tol, upper + tol] [rad]."""
        a = self.actuated(q)
        return bool(np.all(a >= self.lower - tol) and np.all(a <= self.upper + tol))

    # ------------------------------------------------------------ free-flyer
    def to_freeflyer(self, q, v=None, a=None):
        """Map a state of this model to its free-flyer twin.

        Map ``(q, v, a)`` of this model to :attr:`freeflyer_model` (see
        :func:`repro.models.base.to_freeflyer`).
        """
        q = self._check_q(q, "q")
        return _base.to_freeflyer(self.base, q, v, a)

    def _check_q(self, q, argname: str) -> np.ndarray:
        q = np.asarray(q, dtype=float)
        if q.shape != (self.nq,):
            raise InputError(f"{argname}: expected shape ({self.nq},), got {q.shape}")
        if not np.all(np.isfinite(q)):
            raise InputError(f"{argname}: contains NaN or inf")
        return q

    def __repr__(self) -> str:
        return (f"RobotModel({self.name!r}, base={self.base}, nq=nv={self.nq}, "
                f"actuated={self.n_actuated}, mass={self.total_mass:.2f} kg)")
