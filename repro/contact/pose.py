"""3D contact equalities on minimal coordinates, as residuals on every scalar backend.

The pose of a flat contact (a sole) and the position of a point contact (a
hand), as residuals that vanish when the contact holds, on every scalar
backend and with numeric Jacobians.

Eq. 6 of the paper pins every Taylor coefficient of every contact coordinate;
imposed on the four corners of a sole it is rank-deficient (the corners move
rigidly: 12 coordinates, 6 degrees of freedom).  The minimal coordinates are:

* flat contact (a frame with several coplanar points, ``kind = "placement"``):
  r = [p - p* ; ½ vee(R*ᵀR - RᵀR*)] (6 rows): the frame origin's position
  error [m] and an orientation error [-] equal to sin of the rotation angle
  times its axis (expressed in the target frame), smooth, zero iff R = R*
  for errors below π/2;
* point contact (one point, ``kind = "point"``): r = p_point - p* (3 rows) [m];
  the orientation of the hand is free (friction is a point cone).

:func:`pose_residuals` is written with :mod:`repro.dynamics` kinematics and
:mod:`repro.scalars.taylor`, so it gives floats, numpy/CasADi jets (Taylor
coefficients for Eq. 6-like or Bernstein |drift| <= ε rows) and interval jets
(rigorous drift enclosures).  :func:`pose_jacobian` and :class:`PosePolynomials`
are the numeric path (Pinocchio joint Jacobians on the expanded model;
Chebyshev polynomials per interval with a sparse Jacobian, the layout of
:class:`repro.dynamics.TorquePolynomials`).

This module is new for the 3D transcription (issue 9); the planar problem
(:mod:`repro.motion.problem`) keeps its own (x, z, sin pitch) coordinates.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import pinocchio as pin
import scipy.sparse as sps

from repro.dynamics.compiled import compiled, expanded_model
from repro.dynamics.kinematics import ContactPoint, _as_points, frame_id, frame_placement
from repro.errors import InputError
from repro.scalars import taylor

_LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED


@dataclass(frozen=True)
class PoseTarget:
    """Where a robot contact must stay.

    Attributes:
        contact: robot contact name (``robot.contact_frames`` key).
        frame: Pinocchio frame of the contact.
        kind: ``"placement"`` (6 rows: origin position and orientation) or
            ``"point"`` (3 rows: the position of ``local_point``).
        position: (3,) world target of the frame origin (placement) or of the point [m].
        rotation: (3, 3) world target orientation (placement) or None.
        local_point: (3,) the point in the frame (point kind) [m].
    """

    contact: str
    frame: str
    kind: str
    position: tuple[float, float, float]
    rotation: tuple[tuple[float, ...], ...] | None = None
    local_point: tuple[float, float, float] = (0.0, 0.0, 0.0)

    @property
    def n_rows(self) -> int:
        """Number of minimal coordinates (6 or 3)."""
        return 6 if self.kind == "placement" else 3


def targets_at(robot, q, contacts: Sequence[str]) -> list[PoseTarget]:
    """Targets that hold the contacts where configuration q puts them.

    A contact with several points (a sole) becomes a placement target, a contact
    with one point (a hand) a point target.

    Args:
        robot: a 3D ``RobotModel``.
        q: configuration (nq,) [m, rad].
        contacts: contact names, e.g. ``["r_sole", "l_sole", "r_hand"]``.
    """
    if getattr(robot, "base", None) != "spatial":
        raise InputError("robot: targets_at needs a 3D RobotModel (base 'spatial')")
    out = []
    for name in contacts:
        cf = robot.contact(name)
        M = robot.frame_placement(q, cf.frame)
        if len(cf.points) > 1:
            out.append(PoseTarget(name, cf.frame, "placement",
                                  tuple(float(x) for x in M.translation),
                                  tuple(tuple(float(x) for x in r) for r in M.rotation)))
        else:
            lp = np.asarray(cf.points[0], dtype=float)
            out.append(PoseTarget(name, cf.frame, "point",
                                  tuple(float(x) for x in M.act(lp)), None,
                                  tuple(float(x) for x in lp)))
    return out


def _check_targets(targets) -> list[PoseTarget]:
    targets = list(targets)
    if not targets or not all(isinstance(t, PoseTarget) for t in targets):
        raise InputError("targets: expected a non-empty sequence of PoseTarget")
    for t in targets:
        if t.kind not in ("placement", "point"):
            raise InputError(f"targets: kind must be 'placement' or 'point', got {t.kind!r}")
        if t.kind == "placement" and t.rotation is None:
            raise InputError(f"targets: placement target {t.contact!r} needs a rotation")
    return targets


def pose_residuals(model, q, targets: Sequence[PoseTarget]):
    """Minimal-coordinate contact residuals (module docstring), generic scalars.

    Args:
        model: ``RobotModel`` or ``pinocchio.Model``.
        q: (..., nq) [m, rad], floats or a :class:`repro.scalars.taylor.Jet`.
        targets: from :func:`targets_at`.

    Returns:
        (..., Σ n_rows): per target its rows in order ([m] then [-] for a placement).
    """
    targets = _check_targets(targets)
    rows = []
    for t in targets:
        R, p = frame_placement(model, q, t.frame)
        if t.kind == "point":
            lp = np.asarray(t.local_point)
            pt = p + taylor.matvec(R, lp) if taylor.is_jet(R) else p + R @ lp
            e = pt - np.asarray(t.position)
            rows.extend(e[..., k] for k in range(3))
            continue
        Rs = np.asarray(t.rotation, dtype=float)
        A = taylor.matmul(Rs.T, R) if taylor.is_jet(R) else Rs.T @ R
        e = p - np.asarray(t.position)
        rows.extend(e[..., k] for k in range(3))
        rows.append(0.5 * (A[..., 2, 1] - A[..., 1, 2]))
        rows.append(0.5 * (A[..., 0, 2] - A[..., 2, 0]))
        rows.append(0.5 * (A[..., 1, 0] - A[..., 0, 1]))
    if any(taylor.is_jet(r) for r in rows):
        return taylor.stack(rows, axis=-1)
    return np.stack(rows, axis=-1)


class _NumericPose:
    """Residuals and their Jacobian from Pinocchio on the expanded model."""

    def __init__(self, model, targets: Sequence[PoseTarget]):
        self.c = compiled(model)
        if self.c.nq != self.c.nv:
            raise InputError("model: pose Jacobians need nq == nv (composite base)")
        self.m = expanded_model(model)
        self.d = self.m.createData()
        self.targets = _check_targets(targets)
        self.items = []
        self.n_rows = sum(t.n_rows for t in self.targets)
        self.support = np.zeros((self.n_rows, self.c.nv), dtype=bool)
        r0 = 0
        for t in self.targets:
            fid = frame_id(self.c, t.frame)
            (_, ej, _), = _as_points(self.c, [ContactPoint(fid, np.zeros(3))])
            if ej < 0:
                raise InputError(f"targets: frame {t.frame!r} is attached to the world")
            pl = self.c.model.frames[fid].placement
            Rjf, pjf = np.asarray(pl.rotation), np.asarray(pl.translation)
            lp = np.asarray(t.local_point, dtype=float)
            Rs = None if t.rotation is None else np.asarray(t.rotation, dtype=float)
            self.items.append((t, ej + 1, Rjf, pjf + Rjf @ lp, Rs, r0))
            for i in self.c.elems[ej].ancestors:
                e = self.c.elems[i]
                self.support[r0:r0 + t.n_rows, e.iv:e.iv + e.nv] = True
            r0 += t.n_rows

    def evaluate(self, q: np.ndarray, jacobian: bool) -> tuple[np.ndarray, np.ndarray | None]:
        m, d = self.m, self.d
        if jacobian:
            pin.computeJointJacobians(m, d, q)
        else:
            pin.forwardKinematics(m, d, q)
        y = np.empty(self.n_rows)
        J = np.zeros((self.n_rows, m.nv)) if jacobian else None
        for t, jid, Rjf, pj, Rs, r0 in self.items:
            M = d.oMi[jid]
            p = M.rotation @ pj + M.translation
            y[r0:r0 + 3] = p - np.asarray(t.position)
            if t.kind == "placement":
                A = Rs.T @ (M.rotation @ Rjf)
                y[r0 + 3:r0 + 6] = 0.5 * np.array([A[2, 1] - A[1, 2], A[0, 2] - A[2, 0],
                                                   A[1, 0] - A[0, 1]])
            if jacobian:
                J6 = pin.getJointJacobian(m, d, jid, _LWA)
                r = p - M.translation
                J[r0:r0 + 3] = J6[:3] - np.cross(r[:, None], J6[3:], axis=0)
                if t.kind == "placement":
                    J[r0 + 3:r0 + 6] = 0.5 * (np.trace(A) * np.eye(3) - A) @ Rs.T @ J6[3:]
        return y, J


def pose_jacobian(model, q, targets: Sequence[PoseTarget]) -> tuple[np.ndarray, np.ndarray]:
    """Residuals (Σ n_rows,) and their Jacobian (Σ n_rows, nq) from Pinocchio."""
    kin = _NumericPose(model, targets)
    q = np.asarray(q, dtype=float)
    if q.shape != (kin.c.nq,) or not np.all(np.isfinite(q)):
        raise InputError(f"q: expected {kin.c.nq} finite floats, got shape {q.shape}")
    return kin.evaluate(q, True)


class PosePolynomials:
    """Chebyshev polynomials of the pose residuals per interval.

    Layout of :class:`repro.dynamics.kinematic_polynomials.ConfigurationPolynomials`,
    for Bernstein |drift| <= ε rows or edge equalities in a 3D transcription.

    Args:
        robot: ``RobotModel``; spline, edges, order: as in
            :class:`repro.dynamics.TorquePolynomials`; targets: from :func:`targets_at`.
    """

    def __init__(self, robot, spline, edges, order: int, targets: Sequence[PoseTarget]):
        from repro.dynamics.kinematic_polynomials import ConfigurationPolynomials

        self.kin = _NumericPose(robot, targets)
        self.targets = self.kin.targets
        self.support = self.kin.support
        self.cheb = ConfigurationPolynomials(spline, edges, order, self.kin.c.nq,
                                             self.kin.n_rows, self.kin.evaluate, self.support)

    def values(self, P) -> np.ndarray:
        """(N, order + 1, Σ n_rows) [m / s^k, 1 / s^k]."""
        return self.cheb.values(P)

    def jacobian(self, P) -> tuple[np.ndarray, sps.csr_array]:
        """Values and the sparse Jacobian w.r.t. the flattened control points."""
        return self.cheb.jacobian(P)

    def jacobian_blocks(self, P) -> tuple[np.ndarray, np.ndarray]:
        """Values and dense Jacobian blocks (N, order + 1, S, degree + 1).

        Layout of
        :meth:`repro.dynamics.kinematic_polynomials.ConfigurationPolynomials.jacobian_blocks`.
        """
        return self.cheb.jacobian_blocks(P)

    @property
    def support_entries(self) -> tuple[np.ndarray, np.ndarray]:
        """(row, coordinate) index pairs of the Jacobian blocks' S axis."""
        return self.cheb.support_entries

    @property
    def first_ctrl(self) -> np.ndarray:
        """(N,) first control point of each interval's window."""
        return self.cheb.first_ctrl


__all__ = ["PosePolynomials", "PoseTarget", "pose_jacobian", "pose_residuals", "targets_at"]
