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
        robot: a ``RobotModel`` (any base; a planar robot's targets lie in its plane).
        q: configuration (nq,) [m, rad].
        contacts: contact names, e.g. ``["r_sole", "l_sole", "r_hand"]``.
    """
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


def target_from_points(robot, contact: str, world) -> PoseTarget:
    """The target of contact ``contact`` whose points must sit at ``world`` (k, 3) [m].

    A contact with several points gets the placement that maps its local points onto
    ``world`` in the least-squares sense (Kabsch; for two points, e.g. the heel and toe
    of a planar sole, the rotation about the axis normal to both the points' line and
    world y); a one-point contact gets that point.

    Raises:
        InputError: ``world`` of the wrong shape, or points whose distances differ from
            the contact's own (a rigid contact cannot reach them) by more than 1 mm.
    """
    cf = robot.contact(contact)
    local = np.atleast_2d(np.asarray(cf.points, dtype=float))
    W = np.atleast_2d(np.asarray(world, dtype=float))
    if W.shape != local.shape or not np.all(np.isfinite(W)):
        raise InputError(f"points of {contact!r}: expected {local.shape[0]} finite world "
                         f"points (k, 3), got shape {W.shape}")
    if len(local) == 1:
        return PoseTarget(contact, cf.frame, "point", tuple(float(x) for x in W[0]), None,
                          tuple(float(x) for x in local[0]))
    dl = np.linalg.norm(local[:, None] - local[None], axis=-1)
    dw = np.linalg.norm(W[:, None] - W[None], axis=-1)
    if np.abs(dl - dw).max() > 1e-3:
        raise InputError(f"points of {contact!r}: their distances differ from the contact's "
                         f"by {np.abs(dl - dw).max():.3g} m (a rigid contact cannot reach them)")
    lc, wc = local.mean(0), W.mean(0)
    Lc, Wc = local - lc, W - wc
    if len(local) == 2:  # rotation about y taking the local segment onto the world one
        a, b = Lc[1] - Lc[0], Wc[1] - Wc[0]
        th = np.arctan2(a[2], a[0]) - np.arctan2(b[2], b[0])
        c, s = np.cos(th), np.sin(th)
        R = np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])
    else:
        U, _, Vt = np.linalg.svd(Wc.T @ Lc)
        D = np.diag([1.0, 1.0, np.sign(np.linalg.det(U @ Vt))])
        R = U @ D @ Vt
    # frame placement: world = R_f local + p_f with the contact's points given in the frame
    p = wc - R @ lc
    return PoseTarget(contact, cf.frame, "placement", tuple(float(x) for x in p),
                      tuple(tuple(float(x) for x in r) for r in R))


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


    def evaluate_batch(self, Q: np.ndarray, jacobian: bool
                       ) -> tuple[np.ndarray, np.ndarray | None]:
        """Residuals (M, n_rows) and Jacobians (M, n_rows, nv) at M configurations.

        The Pinocchio calls run per configuration, the residual algebra is vectorised.
        """
        m, d = self.m, self.d
        M = Q.shape[0]
        jids = sorted({it[1] for it in self.items})
        col = {j: a for a, j in enumerate(jids)}
        Rj = np.empty((M, len(jids), 3, 3))
        pj = np.empty((M, len(jids), 3))
        J6 = np.empty((M, len(jids), 6, m.nv)) if jacobian else None
        for s in range(M):
            if jacobian:
                pin.computeJointJacobians(m, d, Q[s])
            else:
                pin.forwardKinematics(m, d, Q[s])
            for j, a in col.items():
                Mi = d.oMi[j]
                Rj[s, a] = Mi.rotation
                pj[s, a] = Mi.translation
                if jacobian:
                    J6[s, a] = pin.getJointJacobian(m, d, j, _LWA)
        Y = np.empty((M, self.n_rows))
        J = np.zeros((M, self.n_rows, m.nv)) if jacobian else None
        for t, jid, Rjf, pl, Rs, r0 in self.items:
            a = col[jid]
            R = Rj[:, a]
            r = R @ pl  # (M, 3): the point from the joint origin
            p = r + pj[:, a]
            Y[:, r0:r0 + 3] = p - np.asarray(t.position)
            if t.kind == "placement":
                A = Rs.T[None] @ (R @ Rjf)
                Y[:, r0 + 3] = 0.5 * (A[:, 2, 1] - A[:, 1, 2])
                Y[:, r0 + 4] = 0.5 * (A[:, 0, 2] - A[:, 2, 0])
                Y[:, r0 + 5] = 0.5 * (A[:, 1, 0] - A[:, 0, 1])
            if jacobian:
                Jl, Ja = J6[:, a, :3], J6[:, a, 3:]
                # v_point = v_origin + ω × r = J_lin - [r]x J_ang
                rx = np.zeros((M, 3, 3))
                rx[:, 0, 1], rx[:, 0, 2], rx[:, 1, 2] = -r[:, 2], r[:, 1], -r[:, 0]
                rx[:, 1, 0], rx[:, 2, 0], rx[:, 2, 1] = r[:, 2], -r[:, 1], r[:, 0]
                J[:, r0:r0 + 3] = Jl - rx @ Ja
                if t.kind == "placement":
                    tr = np.trace(A, axis1=1, axis2=2)[:, None, None]
                    J[:, r0 + 3:r0 + 6] = 0.5 * ((tr * np.eye(3) - A) @ Rs.T[None]) @ Ja
        return Y, J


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
    for Bernstein |drift| <= ε rows or edge equalities in a transcription.

    Args:
        robot: ``RobotModel``; spline, edges, order: as in
            :class:`repro.dynamics.TorquePolynomials`; targets: from :func:`targets_at`.
        rows: indices of the residual rows kept (default: all, in target order; a
            planar robot keeps the rows that vary in its plane,
            :meth:`repro.contact.models.ContactModel.pose_rows`).
        polynomial: ``"chebyshev"`` (interpolant of Pinocchio's values, default) or
            ``"taylor"`` (the Taylor polynomial of the generic kinematics about each
            interval start or midpoint, :class:`repro.dynamics.kinematic_taylor.
            KinematicTaylorPolynomials`).
        backend: ``"compiled"`` or ``"vm"`` (Taylor polynomials only).
        expansion: ``"start"`` or ``"mid"`` (Taylor polynomials only).

    Attributes:
        rows: the kept rows (indices into the rows of :func:`pose_residuals`).
    """

    def __init__(self, robot, spline, edges, order: int, targets: Sequence[PoseTarget],
                 rows: Sequence[int] | None = None, polynomial: str = "chebyshev",
                 backend: str = "compiled", expansion: str = "start"):
        from repro.dynamics.kinematic_polynomials import ConfigurationPolynomials

        self.kin = _NumericPose(robot, targets)
        self.targets = self.kin.targets
        self.rows = (np.arange(self.kin.n_rows) if rows is None
                     else np.asarray(rows, dtype=int))
        if self.rows.size == 0 or self.rows.min() < 0 or self.rows.max() >= self.kin.n_rows:
            raise InputError(f"rows: indices in [0, {self.kin.n_rows}) expected")
        self.support = self.kin.support[self.rows]
        sel = self.rows

        def fn(q, jacobian):
            y, J = self.kin.evaluate(q, jacobian)
            return y[sel], (None if J is None else J[sel])

        def batch(Q, jacobian):
            Y, J = self.kin.evaluate_batch(Q, jacobian)
            return Y[:, sel], (None if J is None else J[:, sel])

        fn.batch = batch

        self.polynomial = polynomial
        self.robot = robot
        if polynomial == "taylor":
            from repro.dynamics.kinematic_taylor import KinematicTaylorPolynomials

            desc = {"targets": repr(self.targets), "rows": self.rows.tolist()}
            self.cheb = KinematicTaylorPolynomials(
                robot, spline, edges, order, lambda q: self.residuals(robot, q),
                int(sel.size), self.support, desc, "pose residuals",
                "vm" if backend == "vm" else ("compiled" if backend == "compiled" else "vm"),
                expansion)
        else:
            self.cheb = ConfigurationPolynomials(spline, edges, order, self.kin.c.nq,
                                                 int(sel.size), fn, self.support)

    @property
    def n_out(self) -> int:
        """Number of kept rows."""
        return int(self.rows.size)

    def curvature(self, P, mu) -> np.ndarray:
        """Exact curvature ∇²_{P_w} Σ μ[i, k, r] C[i, k, r] per interval.

        Returns (N, (d+1) nq, (d+1) nq) blocks of the kept rows' polynomials (the Taylor
        jets' own graph, or the compiled node Hessians of the Chebyshev interpolant).
        """
        if self.polynomial == "taylor":
            return self.cheb.curvature(P, mu)
        if not hasattr(self, "_jet0"):
            from repro.dynamics import jet_graphs as jg

            desc = {"targets": repr(self.targets), "rows": self.rows.tolist()}
            self._jet0 = jg.configuration_map(self.robot, 0, "pose residuals",
                                              lambda q: self.residuals(self.robot, q),
                                              self.n_out, desc)
        return self.cheb.curvature(P, mu, self._jet0)

    def residuals(self, model, q):
        """The kept rows of :func:`pose_residuals` at q (floats or jets)."""
        r = pose_residuals(model, q, self.targets)
        if taylor.is_jet(r):
            return r[..., self.rows]
        return np.asarray(r)[..., self.rows]

    def values(self, P) -> np.ndarray:
        """(N, order + 1, n_rows) [m / s^k, 1 / s^k]."""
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


__all__ = ["PosePolynomials", "PoseTarget", "pose_jacobian", "pose_residuals", "target_from_points",
           "targets_at"]
