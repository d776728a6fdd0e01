"""The dense sampler of the verification, with Pinocchio only.

The dense sampler of the verification: every quantity of a motion at >= 1 kHz, plus
the knots and both sides of every force discontinuity, with Pinocchio only.

Nothing here uses the optimiser, its constraint method or the generic (jet) dynamics of
:mod:`repro.dynamics`; the trajectory is evaluated by ``scipy.interpolate.BSpline``
(de Boor), the dynamics by Pinocchio's compiled algorithms:

* ``pin.rnea`` on the composite base: the joint rows and the base rows.  The base rows
  are the wrench the world must apply to the base; D2 = [Mx, My, Mz, Fx, Fy, Fz]
  [N·m, N] (world frame, moments about the world origin, the sign of Eq. 9) is minus it,
  moved to the origin: spatial base ``D2 = −[n_p + p × f ; f]`` with f = τ[0:3] (world
  axes of the translation) and τ[3:6] = Eᵀ n_p (E = [ẑ, Rz(ψ) x̂, Rz(ψ) Rx(φ) ŷ], the yaw,
  roll, pitch axes in the world; n_p the moment about the base origin p); planar base
  (x, z, θ): ``D2 = −[0, τ_θ + z τ_x − x τ_z, 0, τ_x, 0, τ_z]`` (in-plane components);
* ``pin.computeCentroidalMomentumTimeVariation``: the CoM c and ḣ_G = (m c̈, L̇_G), the
  independent second route to D2 = −[L̇_G + c × F ; F], F = m c̈ − m g (cross-check);
* the contact forces of each phase (:mod:`repro.trajectory.contacts`: F_loc = K·D2 or a
  qp_forces motion's corrected polynomials) act at the robot's contact points through
  Pinocchio's frame Jacobians (``LOCAL_WORLD_ALIGNED``; Σ_p J_pᵀ F_p =
  J_frameᵀ [Σ F_p ; Σ r_p × F_p], r_p the point from the frame origin): Γ = τ_joints −
  [Σ J_pᵀ F_p]_joints;
* the contact drift on minimal coordinates (placements ``data.oMf``), the distance of
  every active contact point from its target, the self-collision sphere distances and
  the robot–environment distances (sphere centres from ``data.oMf``).

Sample times: ``ceil(rate·T) + 1`` uniform times, every knot, and every time where the
forces may jump (contact switches; interval edges where a β ramp changes the map) twice:
once in the phase / interval on the left (the left limit) and once on the right.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
import pinocchio as pin

from repro.errors import InputError

__all__ = ["DriftSamples", "Samples", "base_wrench", "centroidal_wrench", "sample",
           "sample_at", "sample_times"]

_LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED


@dataclass
class DriftSamples:
    """Minimal-coordinate drift of the contacts of one phase at its samples.

    Attributes:
        phase: the phase; index: (k,) indices of its samples; labels: row labels;
        tolerance: (n_rows,) ε [m] of each row; values: (k, n_rows) residuals [m].
    """

    phase: int
    index: np.ndarray
    labels: list[str]
    tolerance: np.ndarray
    values: np.ndarray


@dataclass
class Samples:
    """Dense samples of a motion (Pinocchio).

    Legacy attributes (m samples, n_pts = every point of every robot contact frame):
    t [s], phase, q [m, rad], v, a, gamma (m, n_act) [N·m], active (m, n_pts),
    drift (m, n_pts) [m] (distance of each active point from its target; NaN where
    inactive), com (m, 3) [m], dhg (m, 6) centroidal momentum rate (m c̈ [N], L̇_G
    [N·m]); point_names (n_pts,) ``"<contact>[j]"``; and, by robot base:

    * planar (``hrp2_2d``): d2 (m, 3) [My, Fx, Fz] [N·m, N], forces (m, n_pts, 2) local
      (t, n) [N], forces_world None;
    * spatial (``hrp2``, ``talos``): d2 (m, 6) [Mx, My, Mz, Fx, Fy, Fz] [N·m, N],
      forces (m, n_pts, 3) local (t1, t2, n) [N], forces_world (m, n_pts, 3) [N];
    * fixed base: d2, forces of shape (m, 0).

    Unified attributes (every base): wrench (m, 6) D2 [N·m, N] (None: fixed base);
    wrench_centroidal (m, 6) the same from the centroidal dynamics; local (m, n_pts, 3)
    local forces (t1, t2, n) [N]; world (m, n_pts, 3) [N]; drift_rows: one
    :class:`DriftSamples` per phase with contacts; distances (m, n_pairs) [m] and
    pair_labels; environment (m, n_rows) [m] and environment_labels; left (m,) True for
    the left-limit copies at a discontinuity; interval (m,) ramp / force interval of
    each sample (-1 if none); for a qp_forces motion (``local`` is then the corrected
    F*), optimiser (m, n_pts, 3) the optimiser's own local forces F and residual (m, 6)
    D2 + W·F, the balance they miss [N·m, N].

    Forces of inactive points are 0.
    """

    t: np.ndarray
    phase: np.ndarray
    q: np.ndarray
    v: np.ndarray
    a: np.ndarray
    gamma: np.ndarray
    d2: np.ndarray
    forces: np.ndarray
    active: np.ndarray
    drift: np.ndarray
    com: np.ndarray
    dhg: np.ndarray
    point_names: list[str] = field(default_factory=list)
    forces_world: np.ndarray | None = None
    wrench: np.ndarray | None = None
    wrench_centroidal: np.ndarray | None = None
    local: np.ndarray | None = None
    world: np.ndarray | None = None
    drift_rows: list[DriftSamples] = field(default_factory=list)
    distances: np.ndarray | None = None
    pair_labels: list[str] = field(default_factory=list)
    environment: np.ndarray | None = None
    environment_labels: list[str] = field(default_factory=list)
    left: np.ndarray | None = None
    interval: np.ndarray | None = None
    optimiser: np.ndarray | None = None
    residual: np.ndarray | None = None


# --------------------------------------------------------------------------- D2 helpers
def base_wrench(q: np.ndarray, tau_base: np.ndarray) -> np.ndarray:
    """D2 (m, 6) [N·m, N] from the base rows of ``pin.rnea`` on the spatial composite base.

    Args:
        q: (m, >= 6) configurations (base first) [m, rad].
        tau_base: (m, 6) rows 0..5 of M q̈ + h [N, N·m]: the world-axes force and the
            yaw, roll, pitch components of the moment about the base origin.

    Raises:
        InputError: at the roll = ±π/2 singularity of the base angles.
    """
    q = np.atleast_2d(q)
    tb = np.atleast_2d(tau_base)
    yaw, roll = q[:, 3], q[:, 4]
    cy, sy, cr, sr = np.cos(yaw), np.sin(yaw), np.cos(roll), np.sin(roll)
    if np.any(np.abs(cr) < 1e-9):
        raise InputError("q: base roll at ±π/2, the base angles are singular there")
    z = np.zeros_like(yaw)
    # E[:, :, k] = world axis of sub-joint k (yaw z, roll Rz x, pitch Rz Rx y)
    E = np.stack([np.stack([z, z, z + 1.0], -1), np.stack([cy, sy, z], -1),
                  np.stack([-sy * cr, cy * cr, sr], -1)], -1)  # (m, 3, 3)
    n_p = np.linalg.solve(np.swapaxes(E, 1, 2), tb[:, 3:6, None])[..., 0]
    f = tb[:, :3]
    n_o = n_p + np.cross(q[:, :3], f)
    return -np.concatenate([n_o, f], axis=1)


def planar_base_wrench(q: np.ndarray, tau_base: np.ndarray) -> np.ndarray:
    """D2 (m, 6) from the base rows of a planar composite base.

    D2 (m, 6) from the base rows (x, z, pitch) of a planar composite base (the
    out-of-plane components Mx, Mz, Fy are 0).
    """
    q, tb = np.atleast_2d(q), np.atleast_2d(tau_base)
    my_o = tb[:, 2] + q[:, 1] * tb[:, 0] - q[:, 0] * tb[:, 1]
    z = np.zeros(len(q))
    return -np.stack([z, my_o, z, tb[:, 0], z, tb[:, 1]], axis=1)


def centroidal_wrench(com: np.ndarray, dhg: np.ndarray, mass: float,
                      gravity: np.ndarray) -> np.ndarray:
    """D2 (m, 6) from the centroidal momentum rate and the CoM.

    D2 (m, 6) from the centroidal momentum rate ḣ_G = (m c̈, L̇_G) [N, N·m] and the CoM c
    [m]: D2 = −[L̇_G + c × F ; F] with F = m c̈ − m g (g = ``model.gravity``).
    """
    com, dhg = np.atleast_2d(com), np.atleast_2d(dhg)
    F = dhg[:, :3] - mass * np.asarray(gravity, dtype=float)
    return -np.concatenate([dhg[:, 3:] + np.cross(com, F), F], axis=1)


# --------------------------------------------------------------------------- times
def sample_times(st: Any, duration: float, rate: float, knots: np.ndarray | None = None
                 ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Sample times [s], their phases and left-limit flags.

    Sample times [s], their phases and left-limit flags, sorted by time (at a
    discontinuity the left copy first).

    Args:
        st: the :class:`repro.trajectory.contacts.Stance`.
        duration: T [s].
        rate: sampling rate [Hz] (>= 1000).
        knots: breakpoints to include (optional).
    """
    if not np.isfinite(rate) or rate < 1000.0:
        raise InputError(f"rate: dense verification needs >= 1000 Hz, got {rate!r}")
    T = float(duration)
    m = int(np.ceil(rate * T)) + 1
    t = np.linspace(0.0, T, m)
    if knots is not None:
        t = np.union1d(t, np.asarray(knots, dtype=float))
    ph = st.phase_at(t)  # right side at a switch
    left = np.zeros(t.size, dtype=bool)
    sw = st.switch_times()
    if sw.size:
        ph_l = st.phase_at(sw)
        at_switch = np.isin(sw, st.starts[1:])
        ph_l = np.where(at_switch, ph_l - 1, ph_l)  # left of a phase switch: phase k - 1
        t = np.concatenate([t, sw])
        ph = np.concatenate([ph, ph_l])
        left = np.concatenate([left, np.ones(sw.size, dtype=bool)])
    o = np.lexsort((~left, t))  # at a discontinuity: the left copy first
    return t[o], ph[o], left[o]


# --------------------------------------------------------------------------- sampling
def sample(mf: Any, rate: float = 1000.0) -> Samples:
    """Dense samples of a motion at ``rate`` [Hz] (module docstring).

    Args:
        mf: the motion's :class:`repro.trajectory.functions.MotionFunctions` (only its
            stance, robot and trajectory are used: the numbers are Pinocchio's).
        rate: sampling rate [Hz] (>= 1000).
    """
    st = mf.stance
    t, ph, left = sample_times(st, mf.traj.duration, rate, mf.spline.partition.edges)
    return sample_at(mf, t, ph, left)


def _intervals(edges_part: Any, t: np.ndarray, ph: np.ndarray, left: np.ndarray,
               first: np.ndarray, last: np.ndarray) -> np.ndarray:
    i = edges_part.locate(t)
    at_edge = np.isin(t, edges_part.edges[1:-1])
    i = np.where(left & at_edge, i - 1, i)
    return np.clip(i, first[ph], last[ph])


def sample_at(mf: Any, t: Any, phase: Any = None, left: Any = None) -> Samples:
    """The quantities of :func:`sample` at given times t (m,) [s] (any rate).

    Args:
        mf: :class:`repro.trajectory.functions.MotionFunctions` of the motion.
        t: times in [0, T] [s].
        phase: phase of each time (default: the right one at a switch).
        left: True where a sample is the left limit at a discontinuity (default none).
    """
    from scipy.interpolate import BSpline as ScipyBSpline

    traj, robot, st = mf.traj, mf.robot, mf.stance
    T = float(traj.duration)
    t = np.atleast_1d(np.asarray(t, dtype=float))
    if t.ndim != 1 or not np.all(np.isfinite(t)) or t.min() < 0 or t.max() > T * (1 + 1e-12):
        raise InputError(f"t: expected finite times in [0, {T}] s")
    t = np.clip(t, 0.0, T)
    ph = st.phase_at(t) if phase is None else np.asarray(phase, dtype=int)
    if ph.shape != t.shape or (ph.size and (ph.min() < 0 or ph.max() >= st.n_phases)):
        raise InputError("phase: expected one valid phase index per time")
    left = np.zeros(t.size, dtype=bool) if left is None else np.asarray(left, dtype=bool)
    P = np.asarray(traj.control_points, dtype=float)
    spl = ScipyBSpline(np.asarray(traj.knots, dtype=float), P, int(traj.degree))
    Q, V, Acc = (np.ascontiguousarray(spl.derivative(r)(t) if r else spl(t))
                 for r in range(3))
    model = robot.model
    data = model.createData()
    nb, M, base = mf.n_base, len(t), mf.base
    cnames = list(st.frames)
    fids = [model.getFrameId(robot.contact(c).frame if hasattr(robot, "contact") else
                             robot.contact_frames[c].frame) for c in cnames]
    pose_frames = sorted({cp.frame for poses in st.poses for cp in poses})
    pfid = {f: model.getFrameId(f) for f in pose_frames}
    spheres = getattr(robot, "collision_spheres", None) or {}
    sph_frames = sorted({p.frame_a for p in mf.pairs} | {p.frame_b for p in mf.pairs}
                        | {fr for _, fr, _, _ in mf.environment_rows()})
    sfid = {f: model.getFrameId(f) for f in sph_frames}
    tau = np.empty((M, model.nv))
    com = np.empty((M, 3))
    dhg = np.empty((M, 6))
    Rf = np.empty((len(cnames), M, 3, 3))
    pf = np.empty((len(cnames), M, 3))
    Jf = np.empty((len(cnames), M, 6, model.nv))
    Rp = {f: np.empty((M, 3, 3)) for f in pose_frames}
    pp = {f: np.empty((M, 3)) for f in pose_frames}
    Rs = {f: np.empty((M, 3, 3)) for f in sph_frames}
    ps = {f: np.empty((M, 3)) for f in sph_frames}
    rnea, cmtv = pin.rnea, pin.computeCentroidalMomentumTimeVariation
    jac, upd, gfj = pin.computeJointJacobians, pin.updateFramePlacements, pin.getFrameJacobian
    for i in range(M):
        q = Q[i]
        tau[i] = rnea(model, data, q, V[i], Acc[i])
        cmtv(model, data, q, V[i], Acc[i])
        com[i] = data.com[0]
        dhg[i] = data.dhg.vector
        jac(model, data, q)
        upd(model, data)
        for c, fid in enumerate(fids):
            Mf = data.oMf[fid]
            Rf[c, i] = Mf.rotation
            pf[c, i] = Mf.translation
            Jf[c, i] = gfj(model, data, fid, _LWA)
        for f, fid in pfid.items():
            Rp[f][i] = data.oMf[fid].rotation
            pp[f][i] = data.oMf[fid].translation
        for f, fid in sfid.items():
            Rs[f][i] = data.oMf[fid].rotation
            ps[f][i] = data.oMf[fid].translation
    n_pts = st.n_points
    act = st.active[ph] if n_pts else np.zeros((M, 0), dtype=bool)
    wc = None
    F_opt = resid = None
    if base == "fixed":
        d2 = None
        F = np.zeros((M, n_pts, 3))
        interval = np.full(M, -1)
    else:
        d2 = base_wrench(Q, tau[:, :6]) if base == "spatial" else \
            planar_base_wrench(Q, tau[:, :3])
        wc = centroidal_wrench(com, dhg, float(robot.total_mass),
                               np.asarray(model.gravity.linear))
        interval = np.full(M, -1)
        if st.interval_K is not None:
            interval = _intervals(st.intervals, t, ph, left, st.first, st.last)
            K = st.interval_K[interval]
        else:
            K = st.K[ph]
        F = np.einsum("mrj,mj->mr", K, d2).reshape(M, n_pts, 3)
        if mf._qp is not None:
            qp = mf._qp
            ii = _intervals(qp["partition"], t, ph, left, qp["first"], qp["last"])
            interval = ii
            F, F_opt, resid = _corrected(mf, t, ii, ph, d2, K)
    Fw = np.einsum("mpab,mpb->mpa", st.R[ph], F) if n_pts else F
    drift = np.full((M, n_pts), np.nan)
    ext = np.zeros((M, model.nv))
    for c, name in enumerate(cnames):
        ids = st.frames[name]
        loc = np.array([st.points[p][2] for p in ids])
        r = np.einsum("mab,kb->mka", Rf[c], loc)
        pos = r + pf[c][:, None, :]
        d = np.linalg.norm(pos - st.targets[ph][:, ids], axis=2)
        drift[:, ids] = np.where(act[:, ids], d, np.nan)
        f = Fw[:, ids].sum(axis=1)
        n = np.cross(r, Fw[:, ids]).sum(axis=1)
        ext += np.einsum("mav,ma->mv", Jf[c], np.concatenate([f, n], axis=1))
    gam = tau[:, nb:] - ext[:, nb:]
    rows = _drift_rows(mf, ph, Rp, pp)
    dist, labels = None, []
    if mf.pairs:
        dist = np.empty((M, len(mf.pairs)))
        for k, pr in enumerate(mf.pairs):
            ca = np.einsum("mab,b->ma", Rs[pr.frame_a], np.asarray(pr.center_a)) + \
                ps[pr.frame_a]
            cb = np.einsum("mab,b->ma", Rs[pr.frame_b], np.asarray(pr.center_b)) + \
                ps[pr.frame_b]
            dist[:, k] = np.linalg.norm(ca - cb, axis=1) - pr.radius_a - pr.radius_b
        labels = [p.label for p in mf.pairs]
    env, env_labels = _environment(mf, Rs, ps, spheres, M)
    # legacy shapes
    if base == "planar":
        d2_legacy = d2[:, [1, 3, 5]]
        forces_legacy = F[..., [0, 2]]
        fw_legacy = None
    elif base == "spatial":
        d2_legacy, forces_legacy, fw_legacy = d2, F, Fw
    else:
        d2_legacy = np.zeros((M, 0))
        forces_legacy = np.zeros((M, 0))
        fw_legacy = None
    return Samples(t, ph, Q, V, Acc, gam, d2_legacy, forces_legacy, act, drift, com, dhg,
                   point_names=list(st.point_names), forces_world=fw_legacy, wrench=d2,
                   wrench_centroidal=wc, local=F, world=Fw, drift_rows=rows, distances=dist,
                   pair_labels=labels, environment=env, environment_labels=env_labels,
                   left=left, interval=interval, optimiser=F_opt, residual=resid)


def _corrected(mf: Any, t: np.ndarray, ii: np.ndarray, ph: np.ndarray, d2: np.ndarray,
               K: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Corrected forces F*, optimiser forces F and balance residual r.

    (F*, F, r): the corrected forces F* = F + K r, the optimiser's F and the balance
    residual r = D2 + W F of a qp_forces motion at the samples (local (t1, t2, n)).
    """
    qp = mf._qp
    st = mf.stance
    fp = mf.forces_poly
    Fp = fp(t, ii)  # (m, n_file_points, 2)
    M, n_pts = len(t), st.n_points
    F = np.zeros((M, n_pts, 3))
    for j, p in enumerate(qp["index"]):
        F[:, p, 0] = Fp[:, j, 0]
        F[:, p, 2] = Fp[:, j, 1]
    F = np.where(st.active[ph][..., None], F, 0.0)
    r = d2 + np.einsum("mjk,mk->mj", st.W[ph], F.reshape(M, -1))
    return F + np.einsum("mkj,mj->mk", K, r).reshape(M, n_pts, 3), F, r


def _drift_rows(mf: Any, ph: np.ndarray, Rp: dict, pp: dict) -> list[DriftSamples]:
    st = mf.stance
    out = []
    planar = mf.base == "planar"
    for k in range(st.n_phases):
        idx = np.flatnonzero(ph == k)
        if not st.poses[k] or idx.size == 0:
            continue
        vals, labels, tol = [], [], []
        for cp in st.poses[k]:
            R, p = Rp[cp.frame][idx], pp[cp.frame][idx]
            labels += cp.rows
            tol += [cp.tolerance] * len(cp.rows)
            if cp.kind == "point":
                e = p + R @ cp.local_point - cp.position
                vals += [e[:, 0], e[:, 2]] if planar else [e[:, c] for c in range(3)]
                continue
            e = p - cp.position
            L = cp.length
            if planar:
                vals += [e[:, 0], e[:, 2], (R[:, 0, 2] - cp.rotation[0, 2]) * L]
                continue
            A = np.einsum("ba,mbc->mac", cp.rotation, R)  # R*ᵀ R
            vals += [e[:, 0], e[:, 1], e[:, 2], 0.5 * L * (A[:, 2, 1] - A[:, 1, 2]),
                     0.5 * L * (A[:, 0, 2] - A[:, 2, 0]), 0.5 * L * (A[:, 1, 0] - A[:, 0, 1])]
        out.append(DriftSamples(k, idx, labels, np.asarray(tol), np.stack(vals, axis=1)))
    return out


def _environment(mf: Any, Rs: dict, ps: dict, spheres: dict, M: int
                 ) -> tuple[np.ndarray | None, list[str]]:
    rows = mf.environment_rows()
    if not rows:
        return None, []
    from repro.dynamics.obstacles import Box, signed_distance

    obs = {str(o["name"]): o for o in mf.obstacles}
    boxes = mf.environment_obstacles()
    out = np.empty((M, len(rows)))
    labels = []
    for i, (name, fr, s, _) in enumerate(rows):
        cl, r = spheres[fr][s]
        c = np.einsum("mab,b->ma", Rs[fr], np.asarray(cl, dtype=float)) + ps[fr]
        o = obs[name]
        if isinstance(boxes[name], Box):  # exact Euclidean signed distance (not smooth)
            out[:, i] = signed_distance(boxes[name], c, float(r))
        elif o["kind"] == "plane":
            n = np.asarray(o["normal"], dtype=float)
            n = n / np.linalg.norm(n)
            out[:, i] = (c - np.asarray(o["point"], dtype=float)) @ n - float(r)
        else:
            out[:, i] = np.linalg.norm(c - np.asarray(o["center"], dtype=float), axis=1) - \
                float(r) - float(o["radius"])
        labels.append(f"{name}~{fr}[{s}]")
    return out, labels

