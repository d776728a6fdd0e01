"""Contact points, their frames and the grasp matrix of Eq. 9.

Conventions (used by the whole :mod:`repro.contact` package):

* A contact is a point ``p_i`` [m] (world frame) with a rotation ``A_i`` whose
  columns are the local axes ``(t1, t2, n)``; ``n`` is the contact normal,
  pointing out of the environment's surface into the robot.
* ``F_i`` [N] is the force the environment exerts on the robot, expressed in
  the local frame ``(t1, t2, n)``: ``F_n > 0`` means the environment pushes.
* The wrench ``D2 = [Mx, My, Mz, Fx, Fy, Fz]`` ([N·m], [N]) is expressed in the
  world frame with moments about the world origin, and the contact forces
  balance it: ``sum_i [P̂_i A_i; A_i] F_i + D2 = 0`` (Eq. 9), with ``P̂_i`` the
  cross-product ("screw") matrix of ``p_i``.  For a robot standing still, D2
  is the weight's wrench (force ``-m g z`` applied at the centre of mass).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from repro.errors import DegenerateContactError, InputError
from repro.scalars.linalg import skew  # P̂ @ x == cross3(p, x), batched; re-exported
from repro.units import GRAVITY


def cross3(a, b) -> np.ndarray:
    """``a × b`` for arrays (..., 3) (broadcast); much faster than ``np.cross`` on small inputs."""
    a = np.asarray(a, dtype=float)
    b = np.asarray(b, dtype=float)
    return np.stack([a[..., 1] * b[..., 2] - a[..., 2] * b[..., 1],
                     a[..., 2] * b[..., 0] - a[..., 0] * b[..., 2],
                     a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]], axis=-1)


def frame_from_normal(normal: Sequence[float], tangent_hint: Sequence[float] | None = None
                      ) -> np.ndarray:
    """A rotation ``(t1, t2, n)`` whose third column is ``normal`` (normalised).

    ``t1`` is ``tangent_hint`` (default world x, or world y when x is nearly
    parallel to the normal) projected on the contact plane; ``t2 = n × t1``.
    """
    n = np.asarray(normal, dtype=float)
    if n.shape != (3,) or not np.all(np.isfinite(n)) or np.linalg.norm(n) == 0:
        raise InputError(f"normal must be a finite non-zero 3-vector, got {normal!r}")
    n = n / np.linalg.norm(n)
    if tangent_hint is None:
        tangent_hint = (1.0, 0.0, 0.0) if abs(n[0]) < 0.9 else (0.0, 1.0, 0.0)
    t = np.asarray(tangent_hint, dtype=float)
    t = t - n * (t @ n)
    if np.linalg.norm(t) < 1e-9:
        raise InputError("tangent_hint is parallel to the normal")
    t1 = t / np.linalg.norm(t)
    return np.column_stack([t1, cross3(n, t1), n])


@dataclass
class Contact:
    """One point contact with Coulomb friction (Eqs. 8-9).

    Attributes:
        position: (3,) contact point [m], world frame.
        rotation: (3, 3) columns ``t1, t2, n`` (world frame); ``n`` points into the robot.
        mu: friction coefficient [-] (> 0).
        beta: repartition weight β_i of Eq. 9 [-] (> 0).
        alpha: tangential weight α_i of Eq. 9 [-] (> 0).
        name: optional label (e.g. ``"l_sole_fl"``).
    """

    position: np.ndarray
    rotation: np.ndarray
    mu: float
    beta: float = 1.0
    alpha: float = 1.0
    name: str = ""

    def __post_init__(self) -> None:
        self.position = np.array(self.position, dtype=float)
        self.rotation = np.array(self.rotation, dtype=float)
        if self.position.shape != (3,) or not np.all(np.isfinite(self.position)):
            raise InputError(f"Contact.position must be a finite (3,) array, got {self.position!r}")
        R = self.rotation
        if R.shape != (3, 3) or not np.all(np.isfinite(R)):
            raise InputError("Contact.rotation must be a finite (3, 3) array")
        if np.abs(R.T @ R - np.eye(3)).max() > 1e-8 or np.linalg.det(R) < 0:
            raise InputError("Contact.rotation must be a proper rotation (columns t1, t2, n)")
        for nm in ("mu", "beta", "alpha"):
            v = getattr(self, nm)
            if not np.isfinite(v):
                raise InputError(f"Contact.{nm} must be finite, got {v!r}")
            setattr(self, nm, float(v))
        if self.mu < 0:
            raise InputError(f"Contact.mu must be >= 0, got {self.mu}")
        for nm in ("beta", "alpha"):
            v = getattr(self, nm)
            if v < 0:
                raise InputError(f"Contact.{nm} must be > 0, got {v}")
            if v == 0:
                raise DegenerateContactError(
                    f"Contact.{nm} = 0: the weight gamma = 1/({nm}) of Eqs. 12-13 is infinite, "
                    "the cost of Eq. 9 no longer penalises that force component and does not "
                    "determine the forces")

    @property
    def normal(self) -> np.ndarray:
        """Unit contact normal ``n`` (world frame)."""
        return self.rotation[:, 2]

    @classmethod
    def from_normal(cls, position, normal, mu: float, beta: float = 1.0, alpha: float = 1.0,
                    name: str = "", tangent_hint=None) -> Contact:
        """A contact at ``position`` [m] with normal ``normal`` (see :func:`frame_from_normal`)."""
        return cls(position, frame_from_normal(normal, tangent_hint), mu, beta, alpha, name)


def check_contacts(contacts: Sequence[Contact]) -> list[Contact]:
    """Validate a stance: a non-empty sequence of :class:`Contact`."""
    if isinstance(contacts, Contact):
        contacts = [contacts]
    contacts = list(contacts)
    if not contacts:
        raise InputError("contacts must be a non-empty sequence of Contact")
    for c in contacts:
        if not isinstance(c, Contact):
            raise InputError(f"contacts must hold Contact objects, got {type(c).__name__}")
    return contacts


def stance_arrays(contacts: Sequence[Contact]) -> tuple[np.ndarray, ...]:
    """Arrays of a stance: positions (n, 3) [m], rotations (n, 3, 3), mu (n,), weights (n, 3).

    ``weights[i] = (β_i α_i, β_i α_i, β_i)``: the diagonal of the cost of Eq. 9
    in the local frame (t1, t2, n).
    """
    cs = check_contacts(contacts)
    pos = np.array([c.position for c in cs])
    rot = np.array([c.rotation for c in cs])
    mu = np.array([c.mu for c in cs])
    w = np.array([[c.beta * c.alpha, c.beta * c.alpha, c.beta] for c in cs])
    return pos, rot, mu, w


def grasp_matrix(contacts: Sequence[Contact]) -> np.ndarray:
    """Grasp matrix ``G`` (6, 3n): column block i is ``[P̂_i A_i; A_i]`` (Eq. 9).

    ``G @ F.ravel()`` is the wrench [N·m, N] (world frame, moments about the
    world origin) of the local forces ``F`` (n, 3) [N].
    """
    pos, rot, _, _ = stance_arrays(contacts)
    top = skew(pos) @ rot                       # (n, 3, 3)
    blocks = np.concatenate([top, rot], axis=1)  # (n, 6, 3)
    return np.concatenate(list(blocks), axis=1)


def wrench_of_forces(contacts: Sequence[Contact], forces: np.ndarray) -> np.ndarray:
    """Wrench (6,) [N·m, N] of local forces (n, 3) [N]: ``sum_i [P̂_i A_i; A_i] F_i``."""
    pos, rot, _, _ = stance_arrays(contacts)
    forces = np.asarray(forces, dtype=float)
    if forces.shape != (len(pos), 3):
        raise InputError(f"forces must have shape ({len(pos)}, 3), got {forces.shape}")
    f = np.einsum("nij,nj->ni", rot, forces)
    return np.concatenate([cross3(pos, f).sum(0), f.sum(0)])


def newton_euler_residual(contacts: Sequence[Contact], forces: np.ndarray,
                          wrench: np.ndarray) -> float:
    """Norm [N and N·m mixed] of ``sum_i [P̂_i A_i; A_i] F_i + D2`` (0 when balanced).

    Moments are taken about the centroid of the contact points so that the
    number does not depend on where the world origin is.
    """
    pos, _, _, _ = stance_arrays(contacts)
    r = wrench_of_forces(contacts, forces) + check_wrench(wrench)
    c = pos.mean(0)
    r[:3] -= cross3(c, r[3:])
    return float(np.linalg.norm(r))


def check_wrench(wrench, name: str = "wrench") -> np.ndarray:
    """Validate a wrench D2: finite, shape (6,)."""
    w = np.asarray(wrench, dtype=float)
    if w.shape != (6,):
        raise InputError(f"{name} must have shape (6,) = [Mx, My, Mz, Fx, Fy, Fz], got {w.shape}")
    if not np.all(np.isfinite(w)):
        raise InputError(f"{name} contains NaN or inf: {w}")
    return w


def weight_wrench(mass: float, com, g: float = GRAVITY) -> np.ndarray:
    """D2 of a robot at rest: its weight (force ``-m g z`` [N]) applied at ``com`` [m].

    Args:
        mass: total mass [kg].
        com: centre of mass (3,) [m], world frame.
        g: gravity [m/s²].
    """
    com = np.asarray(com, dtype=float)
    f = np.array([0.0, 0.0, -mass * g])
    return np.concatenate([cross3(com, f), f])
