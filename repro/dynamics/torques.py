"""Joint torques with contact forces applied (the first row of Eq. 7).

Sign convention: ``forces`` are the forces the environment exerts on the
robot (the contact issue's convention, F_n > 0 pushing).  The equation of
motion is M q̈ + h = S^T Γ + Σ_i J_iᵀ F_i, so

    Γ = [M q̈ + h - Σ_i J_iᵀ F_i]_actuated,

and the non-actuated (base) rows of M q̈ + h - Σ_i J_iᵀ F_i vanish exactly
when the forces balance the free-dynamics wrench, Σ_i [P̂_i A_i; A_i] F_i + D2 = 0
(Eq. 9).  The paper writes Eq. 7 with + Jᵀ F_c, i.e. with F_c the forces the
robot exerts on the environment; the two agree with F_c = -F.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from repro.dynamics import spatial as sp
from repro.dynamics._backend import is_jet, stack
from repro.dynamics.kinematics import (
    _as_points,
    _jacobian_columns,
    _point_positions,
    _upto,
    forward_kinematics,
)
from repro.dynamics.rnea import prepare, rnea_pass
from repro.errors import InputError


def _force_components(forces, n_pts: int, rotations) -> list[sp.Vec]:
    if is_jet(forces):
        shape = tuple(forces.shape)
        if len(shape) < 2 or shape[-2:] != (n_pts, 3):
            raise InputError(f"forces: expected a jet of shape (..., {n_pts}, 3), got {shape}")
        f = forces
    else:
        f = np.asarray(forces, dtype=float)
        if f.ndim < 2 or f.shape[-2:] != (n_pts, 3):
            raise InputError(f"forces: expected shape (..., {n_pts}, 3) [N], got {f.shape}")
        if not np.all(np.isfinite(f)):
            raise InputError("forces: contains NaN or infinite values")
    out = []
    if rotations is not None:
        A = np.asarray(rotations, dtype=float)
        if A.shape != (n_pts, 3, 3) or not np.all(np.isfinite(A)):
            raise InputError(f"rotations: expected ({n_pts}, 3, 3) finite, got {A.shape}")
    for i in range(n_pts):
        fi = (f[..., i, 0], f[..., i, 1], f[..., i, 2])
        if rotations is not None:
            fi = sp.cmatvec(A[i], fi)
        out.append(fi)
    return out


def generalized_contact_forces(model, q, points, forces, rotations=None) -> Any:
    """Σ_i J_iᵀ F_i (..., nv) [N·m, N]: the generalized force of point forces.

    Args: as :func:`_gcf`.
    """
    c, qc, _, _, ref, _ = prepare(model, q)
    return stack(_gcf(c, q, points, forces, rotations), ref)


def _gcf(model, q, points, forces, rotations=None, ps=None) -> list[Any]:
    """Σ_i J_iᵀ F_i as components (length nv): the generalized force of point forces.

    Args:
        model: ``pinocchio.Model`` or ``RobotModel``.
        q: configuration (..., nq) [m, rad].
        points: contact points (see :func:`repro.dynamics.contact_point_positions`).
        forces: (..., n_points, 3) [N], world frame (or local, see ``rotations``).
        rotations: optional (n_points, 3, 3): columns (t1, t2, n) of each
            contact frame; forces are then given in those frames, F_world = A_i F_i.
        ps: precomputed poses (internal).
    """
    c, qc, _, _, ref, _ = prepare(model, q)
    pts = _as_points(c, points)
    fc = _force_components(forces, len(pts), rotations)
    if ps is None:
        ps = forward_kinematics(c, qc, upto=_upto(c, [e for _, e, _ in pts]))
    pos = _point_positions(c, ps, pts)
    tau: list[Any] = [0.0] * c.nv
    for (_, ej, _), p, f in zip(pts, pos, fc, strict=True):
        cols = _jacobian_columns(c, ps, ej, p)
        for k in range(c.nv):
            lin = cols[k][0]
            if all(sp.is_zero(x) for x in lin):
                continue
            tau[k] = sp.add(tau[k], sp.dot(lin, f))
    return tau


def joint_torques(model, q, v, a, contacts, forces, rotations=None, rows: str = "actuated"):
    """Γ of Eq. 7 (first row) with the contact forces applied at the contact points.

    Args:
        model: ``pinocchio.Model`` or ``RobotModel``.
        q: configuration (..., nq) [m, rad] (arrays or jets).
        v: velocity (..., nv) [m/s, rad/s].
        a: acceleration (..., nv) [m/s², rad/s²].
        contacts: contact points: :class:`~repro.dynamics.ContactPoint` or
            ``(frame, point_in_frame [m])`` pairs.
        forces: (..., n_contacts, 3) [N], forces of the environment on the robot
            in the world frame, or in each contact's frame if ``rotations`` given.
        rotations: optional (n_contacts, 3, 3) contact frames (columns t1, t2, n).
        rows: ``"actuated"`` (Γ, rows ``n_base:``) or ``"all"`` (every row of
            M q̈ + h - Σ Jᵀ F; the base rows are the Newton–Euler residual).

    Returns:
        (..., nv - n_base) or (..., nv) [N·m, N].
    """
    if rows not in ("actuated", "all"):
        raise InputError(f"rows: expected 'actuated' or 'all', got {rows!r}")
    c, qc, vc, ac, ref, _ = prepare(model, q, v, a)
    p = rnea_pass(c, qc, vc, ac, ref, True)
    pts = _as_points(c, contacts)
    ps = forward_kinematics(c, qc, terms=p.terms)
    ext = _gcf(c, q, contacts, forces, rotations, ps=ps) if pts else \
        [0.0] * c.nv
    tau = [sp.sub(t, e) for t, e in zip(p.tau, ext, strict=True)]
    if rows == "actuated":
        tau = tau[c.n_base:]
    return stack(tau, ref)


__all__ = ["joint_torques", "generalized_contact_forces"]
