"""Forward kinematics, contact points and contact Jacobians over generic scalars.

Placements are (R, p): rotation (..., 3, 3) and position (..., 3) [m] of a
frame in the world.  Jacobians are Pinocchio's ``LOCAL_WORLD_ALIGNED``: the
velocity of the frame origin (or of a point attached to it) and the angular
velocity, both in world axes, rows [vx, vy, vz, wx, wy, wz] [m/s, rad/s per
unit of q̇].
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from repro.dynamics import spatial as sp
from repro.dynamics._backend import is_jet, stack
from repro.dynamics.compiled import Compiled
from repro.dynamics.rnea import _joint_terms, _JointTerms, prepare
from repro.errors import InputError, NotFoundError
from repro.scalars import taylor


@dataclass(frozen=True)
class ContactPoint:
    """A point attached to a frame of the model.

    Attributes:
        frame: frame name or id.
        point: position of the point in that frame (3,) [m].
    """

    frame: str | int
    point: np.ndarray = field(default_factory=lambda: np.zeros(3))


def frame_id(c: Compiled, frame: str | int) -> int:
    """Frame id of a name or id; :class:`NotFoundError` lists the frames."""
    m = c.model
    if isinstance(frame, (int, np.integer)) and not isinstance(frame, bool):
        if 0 <= int(frame) < m.nframes:
            return int(frame)
        raise InputError(f"frame: id {frame} out of range [0, {m.nframes})")
    if isinstance(frame, str) and m.existFrame(frame):
        return int(m.getFrameId(frame))
    raise NotFoundError("frame", str(frame), [f.name for f in m.frames])


def flat_points(points) -> list[Any]:
    """Contact points one by one.

    A ``repro.models`` ``ContactFrame`` becomes one :class:`ContactPoint` per point, in
    order; a single point becomes a list of one; anything else is kept.
    """
    if isinstance(points, (ContactPoint, str, int)):
        points = [points]
    flat = []
    for pt in points:
        if hasattr(pt, "frame") and hasattr(pt, "points"):  # a RobotModel ContactFrame
            flat.extend(ContactPoint(pt.frame, np.asarray(x, dtype=float))
                        for x in np.atleast_2d(pt.points))
        else:
            flat.append(pt)
    return flat


def _as_points(c: Compiled, points) -> list[tuple[int, int, np.ndarray]]:
    """Normalise contact points to (frame id, joint elem, point in joint frame)."""
    out = []
    for pt in flat_points(points):
        if isinstance(pt, ContactPoint):
            fr, off = pt.frame, np.asarray(pt.point, dtype=float)
        elif isinstance(pt, (str, int)):
            fr, off = pt, np.zeros(3)
        elif isinstance(pt, Sequence) and len(pt) == 2:
            fr, off = pt[0], np.asarray(pt[1], dtype=float)
        else:
            raise InputError(f"points: expected ContactPoint or (frame, point), got {pt!r}")
        if off.shape != (3,) or not np.all(np.isfinite(off)):
            raise InputError(f"points: point of frame {fr!r} must be 3 finite floats [m]")
        fid = frame_id(c, fr)
        f = c.model.frames[fid]
        pl = f.placement
        pj = np.asarray(pl.rotation) @ off + np.asarray(pl.translation)  # in joint frame
        out.append((fid, c.joint_elem[f.parentJoint], pj))
    return out


@dataclass
class Poses:
    """World placements of every elementary joint frame (components)."""

    rot: list[Any]  # columns of R per elem
    pos: list[Any]  # p per elem
    pre_rot: list[Any]  # columns of R after the constant placement, before the joint
    terms: list[_JointTerms]


def forward_kinematics(c: Compiled, q: list[Any], terms: list[_JointTerms] | None = None,
                       upto: set[int] | None = None) -> Poses:
    """World placements of the elementary joints (only ``upto`` and ancestors if given)."""
    elems = c.elems
    if terms is None:
        terms = [_joint_terms(e, q) if upto is None or i in upto else None
                 for i, e in enumerate(elems)]
    rot: list[Any] = [None] * len(elems)
    pos: list[Any] = [None] * len(elems)
    pre: list[Any] = [None] * len(elems)
    for i, e in enumerate(elems):
        if upto is not None and i not in upto:
            continue
        if e.parent < 0:
            R, p = sp.IDENTITY_COLS, sp.ZERO3
        else:
            R, p = rot[e.parent], pos[e.parent]
        p = sp.vadd(p, sp.cols_matvec(R, sp.const(e.p0)))
        if not e.R0_identity:
            R = sp.cols_const_right(R, e.R0)
        pre[i] = R
        t = terms[i]
        if t.pj is not None:
            p = sp.vadd(p, sp.cols_matvec(R, t.pj))
        if e.kind == "R":
            R = sp.cols_rot_right(e.axis_kind, R, t.c, t.s, e.axis)
        elif t.rot is not None:
            R = tuple(sp.cols_matvec(R, col) for col in t.rot)
        rot[i], pos[i] = R, p
    return Poses(rot=rot, pos=pos, pre_rot=pre, terms=terms)


def _upto(c: Compiled, elems: list[int]) -> set[int]:
    s: set[int] = set()
    for i in elems:
        if i >= 0:
            s.update(c.elems[i].ancestors)
    return s


def _rot_out(cols, ref) -> Any:
    # R[..., i, j] = cols[j][i]
    rows = [stack([cols[j][i] for j in range(3)], ref) for i in range(3)]
    if any(is_jet(r) for r in rows):
        return taylor.stack(rows, axis=-2)
    return np.stack(rows, axis=-2)


def frame_placement(model, q, frame: str | int) -> tuple[Any, Any]:
    """World placement of a frame.

    Args:
        model: ``pinocchio.Model`` or ``RobotModel``.
        q: configuration (..., nq) [m, rad] (array or jet).
        frame: frame name or id.

    Returns:
        (R (..., 3, 3), p (..., 3) [m]), like ``data.oMf[frame]`` after
        ``pin.framesForwardKinematics``.
    """
    c, qc, _, _, ref, _ = prepare(model, q)
    fid = frame_id(c, frame)
    f = c.model.frames[fid]
    ej = c.joint_elem[f.parentJoint]
    if ej < 0:
        R, p = sp.IDENTITY_COLS, sp.ZERO3
    else:
        ps = forward_kinematics(c, qc, upto=_upto(c, [ej]))
        R, p = ps.rot[ej], ps.pos[ej]
    pl = f.placement
    p = sp.vadd(p, sp.cols_matvec(R, sp.const(np.asarray(pl.translation))))
    R = sp.cols_const_right(R, np.asarray(pl.rotation))
    return _rot_out(R, ref), stack(list(p), ref)


def _point_positions(c: Compiled, ps: Poses, pts) -> list[sp.Vec]:
    out = []
    for _, ej, pj in pts:
        if ej < 0:
            out.append(sp.const(pj))
        else:
            out.append(sp.vadd(ps.pos[ej], sp.cols_matvec(ps.rot[ej], sp.const(pj))))
    return out


def contact_point_positions(model, q, points) -> Any:
    """World positions of points attached to frames.

    Args:
        model: ``pinocchio.Model`` or ``RobotModel``.
        q: configuration (..., nq) [m, rad].
        points: sequence of :class:`ContactPoint` or ``(frame, point)`` pairs
            (point in the frame [m]); a bare frame name means its origin; a
            ``repro.models`` ``ContactFrame`` stands for all its points.

    Returns:
        (..., n_points, 3) [m].
    """
    c, qc, _, _, ref, _ = prepare(model, q)
    pts = _as_points(c, points)
    ps = forward_kinematics(c, qc, upto=_upto(c, [e for _, e, _ in pts]))
    pos = _point_positions(c, ps, pts)
    rows = [stack(list(p), ref) for p in pos]
    if any(is_jet(r) for r in rows):
        return taylor.stack(rows, axis=-2)
    return np.stack(rows, axis=-2)


def _jacobian_columns(c: Compiled, ps: Poses, ej: int, p: sp.Vec) -> list[tuple[sp.Vec, sp.Vec]]:
    """(linear, angular) world columns for every velocity index (zeros where unaffected)."""
    cols: list[tuple[sp.Vec, sp.Vec]] = [(sp.ZERO3, sp.ZERO3)] * c.nv
    if ej < 0:
        return cols
    for i in c.elems[ej].ancestors:
        e = c.elems[i]
        R, o, R1 = ps.rot[i], ps.pos[i], ps.pre_rot[i]
        r = sp.vsub(p, o)
        if e.kind == "R":
            w = sp.cols_matvec(R1, sp.const(e.axis))
            cols[e.iv] = (sp.cross(w, r), w)
        elif e.kind == "P":
            cols[e.iv] = (sp.cols_matvec(R1, sp.const(e.axis)), sp.ZERO3)
        elif e.kind == "T":
            for k in range(3):
                cols[e.iv + k] = (R1[k], sp.ZERO3)
        elif e.kind == "F":
            for k in range(3):
                cols[e.iv + k] = (R[k], sp.ZERO3)
                cols[e.iv + 3 + k] = (sp.cross(R[k], r), R[k])
        else:  # S
            for k in range(3):
                cols[e.iv + k] = (sp.cross(R[k], r), R[k])
    return cols


def _jac_out(cols, ref, rows: int = 6) -> Any:
    # J[..., r, k]
    lin_ang = [[cols[k][0][r] for k in range(len(cols))] for r in range(3)]
    if rows == 6:
        lin_ang += [[cols[k][1][r] for k in range(len(cols))] for r in range(3)]
    rr = [stack(row, ref) for row in lin_ang]
    if any(is_jet(x) for x in rr):
        return taylor.stack(rr, axis=-2)
    return np.stack(rr, axis=-2)


def frame_jacobian(model, q, frame: str | int, point=None) -> Any:
    """``LOCAL_WORLD_ALIGNED`` Jacobian of a frame (or of a point attached to it).

    Args:
        model: ``pinocchio.Model`` or ``RobotModel``.
        q: configuration (..., nq) [m, rad].
        frame: frame name or id.
        point: optional point in the frame (3,) [m]; default its origin.

    Returns:
        (..., 6, nv): rows (linear [m/s], angular [rad/s]) per unit q̇, as
        ``pin.getFrameJacobian(..., pin.LOCAL_WORLD_ALIGNED)``.
    """
    c, qc, _, _, ref, _ = prepare(model, q)
    pts = _as_points(c, [ContactPoint(frame, np.zeros(3) if point is None else point)])
    ej = pts[0][1]
    ps = forward_kinematics(c, qc, upto=_upto(c, [ej]))
    (p,) = _point_positions(c, ps, pts)
    return _jac_out(_jacobian_columns(c, ps, ej, p), ref)


def contact_jacobians(model, q, points) -> Any:
    """Linear ``LOCAL_WORLD_ALIGNED`` Jacobians of contact points.

    Args:
        model: ``pinocchio.Model`` or ``RobotModel``.
        q: configuration (..., nq) [m, rad].
        points: as in :func:`contact_point_positions`.

    Returns:
        (..., n_points, 3, nv) [m/s per unit q̇].
    """
    c, qc, _, _, ref, _ = prepare(model, q)
    pts = _as_points(c, points)
    ps = forward_kinematics(c, qc, upto=_upto(c, [e for _, e, _ in pts]))
    pos = _point_positions(c, ps, pts)
    js = [_jac_out(_jacobian_columns(c, ps, ej, p), ref, rows=3)
          for (_, ej, _), p in zip(pts, pos, strict=True)]
    if any(is_jet(j) for j in js):
        return taylor.stack(js, axis=-3)
    return np.stack(js, axis=-3)


__all__ = ["ContactPoint", "frame_placement", "frame_jacobian", "contact_point_positions",
           "contact_jacobians", "forward_kinematics", "frame_id"]
