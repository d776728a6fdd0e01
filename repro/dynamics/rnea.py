"""Recursive Newton–Euler inverse dynamics over generic scalars, and the Eq. 7 split.

Conventions (Pinocchio's): body quantities are expressed in the body (joint)
frame at its origin; a spatial motion is (angular ω [rad/s], linear v [m/s]),
a spatial force is (moment n [N·m], force f [N]).  Gravity enters as the
acceleration ``-g`` of the world, so ``rnea`` returns ``M(q) q̈ + h(q, q̇)``
[N·m or N per row] exactly like ``pin.rnea``.

Every step is a handful of component operations (``+ - *`` and ``sin``/``cos``
of joint angles) on batched arrays or jets; the recursion over joints is in
Python, the batch (samples or intervals) is a leading value axis of every
component.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from repro.dynamics import spatial as sp
from repro.dynamics._backend import as_input, components, cos, is_jet, sin, stack
from repro.dynamics.compiled import Compiled, Elem, compiled
from repro.errors import InputError


@dataclass
class _JointTerms:
    """Per-elementary-joint trigonometric terms of one configuration."""

    c: Any = None
    s: Any = None
    rot: tuple | None = None  # columns of the joint rotation (F, S kinds)
    pj: tuple | None = None  # joint translation (P, T, F kinds)


def _joint_terms(e: Elem, q: list[Any]) -> _JointTerms:
    t = _JointTerms()
    if e.kind == "R":
        t.c, t.s = cos(q[e.iq]), sin(q[e.iq])
    elif e.kind == "P":
        t.pj = sp.axis_vec(e.axis_kind, q[e.iq], e.axis)
    elif e.kind == "T":
        t.pj = (q[e.iq], q[e.iq + 1], q[e.iq + 2])
    elif e.kind == "F":
        t.pj = (q[e.iq], q[e.iq + 1], q[e.iq + 2])
        t.rot = sp.quat_to_cols(q[e.iq + 3], q[e.iq + 4], q[e.iq + 5], q[e.iq + 6])
    elif e.kind == "S":
        t.rot = sp.quat_to_cols(q[e.iq], q[e.iq + 1], q[e.iq + 2], q[e.iq + 3])
    return t


def _placement_inv_motion(e: Elem, w: sp.Vec, v: sp.Vec) -> tuple[sp.Vec, sp.Vec]:
    """Motion (w, v) of the parent frame expressed in the frame after the constant placement."""
    v = sp.vsub(v, sp.ccross(e.p0, w))  # v + w x p0
    if not e.R0_identity:
        w, v = sp.cmatTvec(e.R0, w), sp.cmatTvec(e.R0, v)
    return w, v


def _joint_inv_motion(e: Elem, t: _JointTerms, w: sp.Vec, v: sp.Vec) -> tuple[sp.Vec, sp.Vec]:
    """Motion expressed after the joint's own transform (child frame)."""
    if t.pj is not None:
        v = sp.vadd(v, sp.cross(w, t.pj))
    if e.kind == "R":
        return (sp.rotT_axis(e.axis_kind, t.c, t.s, w, e.axis),
                sp.rotT_axis(e.axis_kind, t.c, t.s, v, e.axis))
    if t.rot is not None:
        return sp.cols_matTvec(t.rot, w), sp.cols_matTvec(t.rot, v)
    return w, v


def _joint_force_to_parent(e: Elem, t: _JointTerms, n: sp.Vec, f: sp.Vec
                           ) -> tuple[sp.Vec, sp.Vec]:
    """Spatial force (n, f) of the child frame expressed in the parent frame."""
    if e.kind == "R":
        n = sp.rot_axis(e.axis_kind, t.c, t.s, n, e.axis)
        f = sp.rot_axis(e.axis_kind, t.c, t.s, f, e.axis)
    elif t.rot is not None:
        n, f = sp.cols_matvec(t.rot, n), sp.cols_matvec(t.rot, f)
    if t.pj is not None:
        n = sp.vadd(n, sp.cross(t.pj, f))
    if not e.R0_identity:
        n, f = sp.cmatvec(e.R0, n), sp.cmatvec(e.R0, f)
    n = sp.vadd(n, sp.ccross(e.p0, f))
    return n, f


def _joint_motion(e: Elem, qd: list[Any]) -> tuple[sp.Vec, sp.Vec]:
    """Joint motion S q̇ (angular, linear) in the child frame for the rates ``qd``."""
    i = e.iv
    if e.kind == "R":
        return sp.axis_vec(e.axis_kind, qd[i], e.axis), sp.ZERO3
    if e.kind == "P":
        return sp.ZERO3, sp.axis_vec(e.axis_kind, qd[i], e.axis)
    if e.kind == "T":
        return sp.ZERO3, (qd[i], qd[i + 1], qd[i + 2])
    if e.kind == "F":
        return (qd[i + 3], qd[i + 4], qd[i + 5]), (qd[i], qd[i + 1], qd[i + 2])
    return (qd[i], qd[i + 1], qd[i + 2]), sp.ZERO3  # S


def _joint_project(e: Elem, n: sp.Vec, f: sp.Vec) -> list[Any]:
    """S^T (n, f): the generalized force rows of an elementary joint."""
    if e.kind == "R":
        return [sp.axis_comp(e.axis_kind, n, e.axis)]
    if e.kind == "P":
        return [sp.axis_comp(e.axis_kind, f, e.axis)]
    if e.kind == "T":
        return list(f)
    if e.kind == "F":
        return list(f) + list(n)
    return list(n)


def _motion_cross(w: sp.Vec, v: sp.Vec, w2: sp.Vec, v2: sp.Vec) -> tuple[sp.Vec, sp.Vec]:
    """Spatial motion cross product (w, v) × (w2, v2)."""
    return sp.cross(w, w2), sp.vadd(sp.cross(w, v2), sp.cross(v, w2))


def _body_force(e: Elem, w: sp.Vec, v: sp.Vec, aw: sp.Vec, al: sp.Vec) -> tuple[sp.Vec, sp.Vec]:
    """Body force ``f = I a + v ×* (I v)`` of the body carried by ``e`` (moment, force)."""
    if e.mass == 0.0 and not np.any(e.inertia):
        return sp.ZERO3, sp.ZERO3
    m, c, ic = e.mass, e.lever, e.inertia
    # I v: h = m (v + w x c), L = Ic w + c x h
    h = tuple(sp.scale(m, x) for x in sp.vsub(v, sp.ccross(c, w)))
    L = sp.vadd(sp.cmatvec(ic, w), sp.ccross(c, h))
    # I a
    ha = tuple(sp.scale(m, x) for x in sp.vsub(al, sp.ccross(c, aw)))
    La = sp.vadd(sp.cmatvec(ic, aw), sp.ccross(c, ha))
    # v x* (L, h) = (w x L + v x h, w x h)
    n = sp.vadd(La, sp.vadd(sp.cross(w, L), sp.cross(v, h)))
    f = sp.vadd(ha, sp.cross(w, h))
    return n, f


@dataclass
class Pass:
    """Everything one RNEA pass computed (components, batched)."""

    tau: list[Any]
    world_moment: sp.Vec  # moment about the world origin of the root force [N·m]
    world_force: sp.Vec  # [N]
    terms: list[_JointTerms]
    ref: Any


def rnea_pass(c: Compiled, q: list[Any], v: list[Any], a: list[Any], ref: Any,
              gravity: bool = True) -> Pass:
    """Run the recursive Newton–Euler on components; see :func:`rnea`."""
    elems = c.elems
    n_e = len(elems)
    terms = [_joint_terms(e, q) for e in elems]
    W: list[Any] = [None] * n_e
    V: list[Any] = [None] * n_e
    AW: list[Any] = [None] * n_e
    AL: list[Any] = [None] * n_e
    N: list[Any] = [None] * n_e
    F: list[Any] = [None] * n_e
    a0 = sp.const(-c.gravity) if gravity else sp.ZERO3
    for i, e in enumerate(elems):
        t = terms[i]
        if e.parent < 0:
            w, vv, aw, al = sp.ZERO3, sp.ZERO3, sp.ZERO3, a0
        else:
            p = e.parent
            w, vv, aw, al = W[p], V[p], AW[p], AL[p]
        w, vv = _placement_inv_motion(e, w, vv)
        aw, al = _placement_inv_motion(e, aw, al)
        w, vv = _joint_inv_motion(e, t, w, vv)
        aw, al = _joint_inv_motion(e, t, aw, al)
        jw, jv = _joint_motion(e, v)
        w, vv = sp.vadd(w, jw), sp.vadd(vv, jv)
        ajw, ajv = _joint_motion(e, a)
        cw, cv = _motion_cross(w, vv, jw, jv)
        aw = sp.vadd(sp.vadd(aw, ajw), cw)
        al = sp.vadd(sp.vadd(al, ajv), cv)
        W[i], V[i], AW[i], AL[i] = w, vv, aw, al
        N[i], F[i] = _body_force(e, w, vv, aw, al)
    tau: list[Any] = [0.0] * c.nv
    wn, wf = sp.ZERO3, sp.ZERO3
    for i in range(n_e - 1, -1, -1):
        e = elems[i]
        rows = _joint_project(e, N[i], F[i])
        tau[e.iv:e.iv + e.nv] = rows
        n_p, f_p = _joint_force_to_parent(e, terms[i], N[i], F[i])
        if e.parent < 0:
            wn, wf = sp.vadd(wn, n_p), sp.vadd(wf, f_p)
        else:
            N[e.parent] = sp.vadd(N[e.parent], n_p)
            F[e.parent] = sp.vadd(F[e.parent], f_p)
    return Pass(tau=tau, world_moment=wn, world_force=wf, terms=terms, ref=ref)


def prepare(model, q, v=None, a=None):
    """Validate inputs; return (compiled, q comps, v comps, a comps, ref, any_jet)."""
    c = compiled(model)
    qv, _, qj = as_input(q, c.nq, "q")
    comps = [components(qv, c.nq)]
    ref = comps[0][0] if c.nq else 0.0
    anyjet = qj
    for x, name in ((v, "v"), (a, "a")):
        if x is None:
            comps.append([0.0] * c.nv)
            continue
        xv, _, xj = as_input(x, c.nv, name)
        comps.append(components(xv, c.nv))
        if xj and not anyjet:
            ref = comps[-1][0]
        anyjet = anyjet or xj
    if not anyjet:  # broadcast the batch shapes of q, v, a
        shapes = [np.shape(cc[0]) for cc in comps if cc and not isinstance(cc[0], float)]
        try:
            bshape = np.broadcast_shapes(*shapes)
        except ValueError as err:
            raise InputError(f"q, v, a: batch shapes do not broadcast: {shapes}") from err
        ref = np.zeros(bshape)
    return c, comps[0], comps[1], comps[2], ref, anyjet


def rnea(model, q, v, a, gravity: bool = True):
    """Inverse dynamics τ = M(q) q̈ + C(q, q̇) q̇ + g(q), equal to ``pin.rnea`` on floats.

    Args:
        model: ``pinocchio.Model`` or ``RobotModel``.
        q: configuration (..., nq) [m, rad] (array or jet).
        v: velocity (..., nv) [m/s, rad/s].
        a: acceleration (..., nv) [m/s², rad/s²].
        gravity: include gravity (``model.gravity``).

    Returns:
        τ (..., nv) [N, N·m]: a float array, or a jet if any input is a jet.
    """
    c, qc, vc, ac, ref, _ = prepare(model, q, v, a)
    p = rnea_pass(c, qc, vc, ac, ref, gravity)
    return stack(p.tau, ref)


def split(model, q, v, a):
    """Eq. 7 without contact forces: actuated torques and the free-dynamics wrench D2.

    ``gamma_free`` are the rows ``n_base:`` of ``rnea`` (the joint torques the
    motion needs if no contact force acted).  ``wrench`` is D2 =
    [Mx, My, Mz, Fx, Fy, Fz]: world frame, moments about the world origin,
    with the sign of Eq. 9, Σ_i [P̂_i A_i; A_i] F_i + D2 = 0, for F_i the forces
    the environment exerts on the robot.  It is minus the spatial force that
    the world must transmit to the floating base to produce the motion
    (computed in the recursion, mapped to the world frame, never from the
    base rows of τ): for a robot at rest D2 is the wrench of its weight, force
    m·g (g = ``model.gravity``, i.e. -m·9.81·ẑ) applied at the centre of mass.

    Args:
        model: ``pinocchio.Model`` or ``RobotModel``.
        q: configuration (..., nq) [m, rad].
        v: velocity (..., nv) [m/s, rad/s].
        a: acceleration (..., nv) [m/s², rad/s²].

    Returns:
        (gamma_free (..., nv - n_base) [N·m], wrench (..., 6) [N·m, N]).
    """
    c, qc, vc, ac, ref, _ = prepare(model, q, v, a)
    p = rnea_pass(c, qc, vc, ac, ref, True)
    gamma = stack(p.tau[c.n_base:], ref) if c.nv > c.n_base else None
    wrench = stack([sp.scale(-1.0, x) for x in (*p.world_moment, *p.world_force)], ref)
    if gamma is None:
        raise InputError("model: has no actuated rows (n_base == nv)")
    return gamma, wrench


__all__ = ["rnea", "split", "rnea_pass", "prepare", "is_jet"]
