"""Independent verification of a 3D motion (robots with ``base == "spatial"``:
``hrp2``, ``talos``; q[:6] = (x, y, z, yaw, roll, pitch), nq == nv).

:mod:`repro.verification.verify` is the entry point (it dispatches here on
``robot.base``); this module holds the 3D stance, the dense sampler, the
generic Γ(t) for the certificate and the balance check.  Nothing here uses the
optimiser or its constraint method.

**Contact model** (the one the 3D NLP uses, through
``TorquePolynomials(..., phases=[ContactPhase(points, world_force_map(K, rots), ...)])``):
in each phase every point j of every contact c is one
``repro.contact.Contact.from_normal(targets[j], normal, mu, beta, alpha)``
(its frame (t1, t2, n) from :func:`repro.contact.frame_from_normal`, default
tangent hint), in the order of the phase's contacts then of the points; the
closed-form map K = ``closed_form_map(stance)`` (3 n, 6) gives the local forces
F_loc = K · D2 (t1, t2, n) [N], and ``world_force_map(K, rotations)`` the world
forces of the environment on the robot.  D2 = [Mx, My, Mz, Fx, Fy, Fz]
[N·m, N] is the free-dynamics wrench with moments about the world origin, the
sign of Eq. 9: Σ_i [P̂_i A_i; A_i] F_i + D2 = 0 (for a robot at rest D2 is the
weight's wrench, force −m·9.81·ẑ at the CoM).  The joint torques are
Γ = [M q̈ + h − Σ_p J_pᵀ F_p]_actuated (:mod:`repro.dynamics.torques`).

1. **Dense sampling** (:func:`sample`; >= 1 kHz plus the left side of every
   switch), Pinocchio only: ``pin.rnea`` on the composite base gives the joint
   rows and the base rows; the base rows are the wrench the world must apply
   to the base, so with f = τ[0:3] (world axes: the translation sub-joint) and
   τ[3:6] = Eᵀ n_p (E = [ẑ, Rz(ψ) x̂, Rz(ψ) Rx(φ) ŷ], the yaw, roll and pitch
   axes in the world, n_p the moment about the base origin p),
   D2 = −[n_p + p × f ; f].  ``pin.computeCentroidalMomentumTimeVariation``
   gives the CoM and ḣ_G (the independent second route to D2, compared in the
   tests: D2 = −[L̇_G + c × F ; F], F = m c̈ − m g).  The forces of each phase
   act at the robot's contact points through Pinocchio's frame Jacobians
   (``LOCAL_WORLD_ALIGNED``, one per contact frame: Σ_p J_pᵀ F_p =
   J_frameᵀ [Σ F_p ; Σ r_p × F_p], r_p the point from the frame origin).
2. **Rigorous certificate** of the torque limits: :class:`TorqueFunction3D`
   (Γ(t) with the generic RNEA :func:`repro.dynamics.split` and
   :func:`repro.dynamics.generalized_contact_forces` on floats, float jets and
   Interval-coefficient jets) through :func:`repro.bounds.certify`.
3. **Balance check**: at each ``socp_every``-th sample, does *any* force
   inside the exact Coulomb cones (F_n >= 0) balance D2
   (:class:`repro.contact.ContactSOCP`, Clarabel); and the centre-of-pressure
   margin of every flat contact (a sole: its coplanar points) under the
   closed-form normal forces: signed distance of the CoP to the boundary of
   the convex hull of the points in the contact plane, positive inside,
   negative outside (minus the distance to the polygon), −inf when the total
   normal force is <= 0 [m].

β ramps (``ramp > 0``, :mod:`repro.motion.weights`) are supported as in the
planar verification: K is constant per interval of the stored ``edges``.

Caveat on (2): rigorous for the piecewise-polynomial trajectory with the
power-form coefficients of its knot spans (float rounding of that conversion,
~1e-16 relative) and for the floats of the closed-form world map taken as
exact (as the planar certificate).
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Any

import numpy as np
import pinocchio as pin

from repro import models
from repro.errors import (
    DegenerateContactError,
    InfeasibleContactError,
    InputError,
    SolverError,
)
from repro.trajectory import Trajectory
from repro.units import GRAVITY
from repro.verification.verify import SplineAtTime

_LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
#: Tolerance on the points_local of a file against the robot's contact points [m].
POINTS_TOL = 1e-9


# --------------------------------------------------------------------------- stances
@dataclass
class Stances3D:
    """Per-phase closed-form maps of a 3D trajectory, padded to the robot's contact points.

    Attributes:
        points: (contact name, Pinocchio frame, point in the frame [m]) of every
            point of every robot contact frame (``robot.contact_frames`` order).
        point_names: ``"<contact>[j]"`` for each point.
        frames: contact name -> indices of its points in ``points``.
        K: (n_phases, 3 n_pts, 6) local closed-form maps (rows of inactive points 0)
            [N per unit of D2]: F_loc[p] = K[k, 3p:3p+3] @ D2.
        Kw: (n_phases, 3 n_pts, 6) the same in the world frame.
        R: (n_phases, n_pts, 3, 3) contact frames (t1, t2, n) (identity if inactive).
        active: (n_phases, n_pts) bool.
        targets: (n_phases, n_pts, 3) target positions [m] (NaN if inactive).
        contacts: per phase, the :class:`repro.contact.Contact` stance in its order.
        order: per phase, the padded point index of each stance contact.
        flat: per phase, (contact key, point indices) of each contact with >= 3 points.
        starts, ends: phase times [s].
        edges, interval_K, interval_Kw, first, last: per-interval maps (β ramps only).
    """

    points: list[tuple[str, str, np.ndarray]]
    point_names: list[str]
    frames: dict[str, list[int]]
    K: np.ndarray
    Kw: np.ndarray
    R: np.ndarray
    active: np.ndarray
    targets: np.ndarray
    contacts: list[list[Any]]
    order: list[list[int]]
    flat: list[list[tuple[str, list[int]]]]
    starts: np.ndarray
    ends: np.ndarray
    edges: np.ndarray | None = None
    interval_K: np.ndarray | None = None
    interval_Kw: np.ndarray | None = None
    first: np.ndarray | None = None
    last: np.ndarray | None = None

    def maps_at(self, t: np.ndarray, phase: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Local and world maps (m, 3 n_pts, 6) at times t [s] with phases ``phase``."""
        if self.interval_K is None:
            return self.K[phase], self.Kw[phase]
        from repro.motion import weights

        i = weights.interval_of(self.edges, t, self.first[phase], self.last[phase])
        return self.interval_K[i], self.interval_Kw[i]

    def phase_at(self, t: np.ndarray) -> np.ndarray:
        """Phase index of times t [s] (the right one at a switch)."""
        return np.clip(np.searchsorted(self.starts, t, side="right") - 1, 0,
                       len(self.starts) - 1)


def _finite(x, shape, name: str) -> np.ndarray:
    try:
        a = np.asarray(x, dtype=float)
    except (TypeError, ValueError):
        raise InputError(f"{name}: expected numbers, got {x!r}") from None
    if a.shape != shape or not np.all(np.isfinite(a)):
        raise InputError(f"{name}: expected finite numbers of shape {shape}, got "
                         f"{a.shape}")
    return a


def _positive(x, name: str, allow_zero: bool = False) -> float:
    try:
        v = float(x)
    except (TypeError, ValueError):
        raise InputError(f"{name}: expected a number, got {x!r}") from None
    if not np.isfinite(v) or v < 0 or (v == 0 and not allow_zero):
        raise InputError(f"{name}: must be finite and {'>=' if allow_zero else '>'} 0, "
                         f"got {x!r}")
    return v


def check_trajectory(traj: Trajectory, robot: models.RobotModel) -> None:
    """Validate the parts of a 3D trajectory the verification reads (InputError naming
    the field)."""
    if robot.base != "spatial":
        raise InputError(f"robot: {robot.name!r} has a {robot.base!r} base; the 3D "
                         "verification needs base 'spatial'")
    names = [*robot.base_coordinates, *robot.joint_names]
    if list(traj.coordinates) != names:
        raise InputError(f"coordinates: expected the {len(names)} coordinates of "
                         f"{robot.name} (base {robot.base_coordinates} then joint_names), got "
                         f"{len(traj.coordinates)} that differ")
    P = np.asarray(traj.control_points)
    if P.ndim != 2 or P.shape[1] != robot.nq or not np.all(np.isfinite(P)):
        raise InputError(f"control_points: expected finite (n_ctrl, {robot.nq}), got "
                         f"{P.shape}")
    if not traj.phases:
        raise InputError("phases: at least one contact phase is needed")
    T = float(traj.duration)
    tol = 1e-9 * T
    prev = 0.0
    for i, ph in enumerate(traj.phases):
        for k in ("start", "end", "contacts"):
            if k not in ph:
                raise InputError(f"phases[{i}]: lacks the field {k!r}")
        s, e = float(ph["start"]), float(ph["end"])
        if abs(s - prev) > tol or not e > s:
            raise InputError(f"phases[{i}].start/end: phases must be contiguous and "
                             f"increasing from 0 s, got [{s}, {e}] after {prev}")
        prev = e
    if abs(prev - T) > tol:
        raise InputError(f"phases[-1].end: the last phase must end at the duration {T} s, "
                         f"got {prev}")
    mu = traj.contact_model.get("mu") if isinstance(traj.contact_model, dict) else None
    if mu is None:
        raise InputError("contact_model.mu: missing")
    _positive(mu, "contact_model.mu", allow_zero=True)


def stances(traj: Trajectory, robot: models.RobotModel) -> Stances3D:
    """The :class:`Stances3D` of a 3D trajectory (module docstring: contact model).

    Raises:
        InputError: a phase or contact field is missing or inconsistent (named).
        DegenerateContactError: a phase's stance has a singular Ω (e.g. one hand only).
    """
    from repro.contact import Contact, closed_form_map
    from repro.dynamics import world_force_map

    check_trajectory(traj, robot)
    pts: list[tuple[str, str, np.ndarray]] = []
    names: list[str] = []
    frames: dict[str, list[int]] = {}
    for name, cf in robot.contact_frames.items():
        frames[name] = []
        for j, p in enumerate(np.atleast_2d(cf.points)):
            frames[name].append(len(pts))
            pts.append((name, cf.frame, np.asarray(p, dtype=float)))
            names.append(f"{name}[{j}]")
    n_pts, n_ph = len(pts), len(traj.phases)
    cm = traj.contact_model
    mu = float(cm["mu"])
    K = np.zeros((n_ph, 3 * n_pts, 6))
    Kw = np.zeros((n_ph, 3 * n_pts, 6))
    R = np.tile(np.eye(3), (n_ph, n_pts, 1, 1))
    active = np.zeros((n_ph, n_pts), dtype=bool)
    targets = np.full((n_ph, n_pts, 3), np.nan)
    stance, orders, flat = [], [], []
    for i, ph in enumerate(traj.phases):
        cs, idx, fl, seen = [], [], [], set()
        if not isinstance(ph["contacts"], list) or not ph["contacts"]:
            raise InputError(f"phases[{i}].contacts: expected a non-empty list")
        for j, c in enumerate(ph["contacts"]):
            where = f"phases[{i}].contacts[{j}]"
            for k in ("key", "frame", "targets", "normal"):
                if k not in c:
                    raise InputError(f"{where}: lacks the field {k!r}")
            fr = c["frame"]
            if fr not in frames:
                raise InputError(f"{where}.frame: unknown contact frame {fr!r} of "
                                 f"{robot.name} (available: {', '.join(frames)})")
            if fr in seen:
                raise InputError(f"{where}.frame: {fr!r} appears twice in the phase")
            seen.add(fr)
            ids = frames[fr]
            tg = _finite(c["targets"], (len(ids), 3), f"{where}.targets")
            if c.get("points_local") is not None:
                pl = _finite(c["points_local"], (len(ids), 3), f"{where}.points_local")
                ref = np.array([pts[p][2] for p in ids])
                if np.max(np.abs(pl - ref)) > POINTS_TOL:
                    raise InputError(f"{where}.points_local: differ from {robot.name}'s "
                                     f"contact points of {fr!r} by "
                                     f"{np.max(np.abs(pl - ref)):.3g} m")
            nrm = _finite(c["normal"], (3,), f"{where}.normal")
            if abs(np.linalg.norm(nrm) - 1.0) > 1e-6:
                raise InputError(f"{where}.normal: must be a unit vector, norm "
                                 f"{np.linalg.norm(nrm):.9g}")
            beta = _positive(c.get("beta", cm.get("beta", 1.0)), f"{where}.beta")
            alpha = _positive(c.get("alpha", cm.get("alpha", 1.0)), f"{where}.alpha")
            _positive(c.get("ramp", 0.0), f"{where}.ramp", allow_zero=True)
            for jj, pi in enumerate(ids):
                ct = Contact.from_normal(tg[jj], nrm, mu, beta, alpha, f"{c['key']}[{jj}]")
                cs.append(ct)
                idx.append(pi)
                R[i, pi] = ct.rotation
                active[i, pi] = True
                targets[i, pi] = tg[jj]
            if len(ids) >= 3:
                fl.append((str(c["key"]), list(ids)))
        try:
            Kc = closed_form_map(cs)
        except DegenerateContactError as exc:
            raise DegenerateContactError(f"phases[{i}]: {exc}") from exc
        Kwc = world_force_map(Kc, np.stack([ct.rotation for ct in cs]))
        for j, pi in enumerate(idx):
            K[i, 3 * pi:3 * pi + 3] = Kc[3 * j:3 * j + 3]
            Kw[i, 3 * pi:3 * pi + 3] = Kwc[3 * j:3 * j + 3]
        stance.append(cs)
        orders.append(idx)
        flat.append(fl)
    starts = np.array([float(p["start"]) for p in traj.phases])
    ends = np.array([float(p["end"]) for p in traj.phases])
    st = Stances3D(pts, names, frames, K, Kw, R, active, targets, stance, orders, flat,
                   starts, ends)
    ramps = {c["key"]: float(c.get("ramp", 0.0)) for ph in traj.phases for c in ph["contacts"]}
    if any(r > 0 for r in ramps.values()):
        _ramped_maps(traj, st, ramps)
    return st


def _ramped_maps(traj: Trajectory, st: Stances3D, ramps: dict[str, float]) -> None:
    """Per-interval maps with the β ramps of :mod:`repro.motion.weights`."""
    from repro.contact import Contact, closed_form_map
    from repro.dynamics import world_force_map
    from repro.motion import weights

    if traj.edges is None:
        raise InputError("edges: a trajectory with β ramps must store its interval edges")
    e = np.asarray(traj.edges, dtype=float)
    if e.ndim != 1 or e.size < 2 or np.any(np.diff(e) <= 0):
        raise InputError("edges: expected strictly increasing times [s]")
    n_ph = len(st.starts)
    mids = 0.5 * (e[:-1] + e[1:])
    iph = st.phase_at(mids)
    facs = weights.interval_factors(
        e, [(p["start"], p["end"], [c["key"] for c in p["contacts"]]) for p in traj.phases],
        ramps)
    iK = np.empty((len(mids), *st.K.shape[1:]))
    iKw = np.empty_like(iK)
    for i, f in enumerate(facs):
        k = iph[i]
        if all(v == 1.0 for v in f.values()):
            iK[i], iKw[i] = st.K[k], st.Kw[k]
            continue
        cs = [Contact(c.position, c.rotation, c.mu, c.beta * f[c.name.rsplit("[", 1)[0]],
                      c.alpha, c.name) for c in st.contacts[k]]
        Kc = closed_form_map(cs)
        Kwc = world_force_map(Kc, np.stack([c.rotation for c in cs]))
        iK[i], iKw[i] = 0.0, 0.0
        for j, pi in enumerate(st.order[k]):
            iK[i, 3 * pi:3 * pi + 3] = Kc[3 * j:3 * j + 3]
            iKw[i, 3 * pi:3 * pi + 3] = Kwc[3 * j:3 * j + 3]
    missing = [k for k in range(n_ph) if not np.any(iph == k)]
    if missing:
        raise InputError(f"edges: phase {missing[0]} contains no interval")
    st.edges, st.interval_K, st.interval_Kw = e, iK, iKw
    st.first = np.array([np.flatnonzero(iph == k).min() for k in range(n_ph)])
    st.last = np.array([np.flatnonzero(iph == k).max() for k in range(n_ph)])


# --------------------------------------------------------------------------- D2 helpers
def base_wrench(q: np.ndarray, tau_base: np.ndarray) -> np.ndarray:
    """D2 (m, 6) [N·m, N] from the base rows of ``pin.rnea`` on the composite base.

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


def centroidal_wrench(com: np.ndarray, dhg: np.ndarray, mass: float,
                      gravity: np.ndarray) -> np.ndarray:
    """D2 (m, 6) from the centroidal momentum rate ḣ_G = (m c̈, L̇_G) [N, N·m] and the CoM c
    [m]: D2 = −[L̇_G + c × F ; F] with F = m c̈ − m g (g = ``model.gravity``)."""
    com, dhg = np.atleast_2d(com), np.atleast_2d(dhg)
    F = dhg[:, :3] - mass * np.asarray(gravity, dtype=float)
    return -np.concatenate([dhg[:, 3:] + np.cross(com, F), F], axis=1)


# --------------------------------------------------------------------------- Γ(t), generic
class TorqueFunction3D:
    """Γ(t) [N·m] (m, n_act) of a 3D trajectory with the closed-form contact forces.

    Callable on float times (m,) [s], on time jets (float coefficients) and on
    time jets with :class:`repro.scalars.intervals.Interval` coefficients (what
    :func:`repro.bounds.certify` passes): q, q̇, q̈ by Horner's scheme on the
    knot span's power-form polynomial in the local time, the generic RNEA
    (:func:`repro.dynamics.split`: Γ_free and D2), the world forces
    F_p = Kw[p] · D2 of the phase (maps padded to every robot contact point, zero
    rows for inactive ones; points inactive over the whole batch are skipped) and
    Σ_p J_pᵀ F_p
    (:func:`repro.dynamics.generalized_contact_forces`).  Each time must lie in
    one knot span and one phase; the span and phase are those of the jet's
    centre (right side at a breakpoint, as the certificate's intervals start
    there).
    """

    def __init__(self, traj: Trajectory, robot: models.RobotModel | None = None):
        from repro.dynamics import ContactPoint

        self.traj = traj
        self.robot = robot if robot is not None else models.load(traj.robot)
        self.st = stances(traj, self.robot)
        self.state = SplineAtTime(traj)
        self.cpoints = [ContactPoint(f, p) for _, f, p in self.st.points]

    def __call__(self, t):
        from repro.dynamics import generalized_contact_forces, split
        from repro.scalars import taylor as tl

        q, v, a, centre = self.state(t)
        ph = self.st.phase_at(centre)
        g, w = split(self.robot.model, q, v, a)
        _, Kw = self.st.maps_at(centre, ph)  # (m, 3 n_pts, 6)
        # points active at some time of the batch (the others carry no force)
        used = [p for p in range(len(self.cpoints)) if np.any(Kw[:, 3 * p:3 * p + 3] != 0.0)]
        d2 = [w[:, j] for j in range(6)]
        forces = []
        for p in used:
            comps = []
            for r in range(3 * p, 3 * p + 3):
                acc = 0.0
                for j in range(6):
                    kj = Kw[:, r, j]
                    if np.any(kj != 0.0):
                        acc = acc + kj * d2[j]
                comps.append(acc if not isinstance(acc, float) else 0.0 * d2[0])
            forces.append(tl.stack(comps, axis=-1))
        if not forces:
            return g
        F = tl.stack(forces, axis=-2)
        gcf = generalized_contact_forces(self.robot.model, q, [self.cpoints[p] for p in used],
                                         F)
        return g - gcf[:, self.robot.n_base:]


# --------------------------------------------------------------------------- dense sampling
def sample_times(st: Stances3D, duration: float, rate: float) -> tuple[np.ndarray, np.ndarray]:
    """Sample times [s] at ``rate`` plus the left side of every switch, and their phases
    (sorted by time; at a switch the left side, phase k, comes before the right one)."""
    T = float(duration)
    m = int(np.ceil(rate * T)) + 1
    t = np.linspace(0.0, T, m)
    ph = st.phase_at(np.minimum(t + 1e-9 * T, T))  # right side at a switch
    sw = st.starts[1:]
    t = np.concatenate([t, sw])
    ph = np.concatenate([ph, np.arange(len(sw))])  # left side of switch k: phase k
    o = np.lexsort((ph, t))  # at a switch: the left side (earlier phase) first
    return t[o], ph[o]


def sample(traj: Trajectory, rate: float = 1000.0):
    """Dense samples (:class:`repro.verification.verify.Samples`, 3D shapes) at ``rate`` [Hz]
    (>= 1000) plus the left side of every switch; Pinocchio numeric dynamics only.

    3D shapes (m samples, n_pts = every robot contact point, named in
    ``Samples.point_names``): d2 (m, 6) [Mx, My, Mz, Fx, Fy, Fz] [N·m, N] (world
    frame, moments about the origin); forces (m, n_pts, 3) local (t1, t2, n) [N]
    (0 where inactive); forces_world (m, n_pts, 3) [N]; active, drift (m, n_pts)
    [m]; com (m, 3) [m]; dhg (m, 6) (m c̈ [N], L̇_G [N·m]).
    """
    if not np.isfinite(rate) or rate < 1000.0:
        raise InputError(f"rate: dense verification needs >= 1000 Hz, got {rate!r}")
    robot = models.load(traj.robot)
    st = stances(traj, robot)
    t, ph = sample_times(st, traj.duration, rate)
    return sample_at(traj, t, ph, robot=robot, st=st)


def sample_at(traj: Trajectory, t, phase=None, *, robot: models.RobotModel | None = None,
              st: Stances3D | None = None):
    """The quantities of :func:`sample` at given times t (m,) [s] (any rate).

    Args:
        traj: a 3D trajectory.
        t: times in [0, duration] [s].
        phase: phase index of each time (default: the right one at a switch).
        robot, st: the loaded robot and its :func:`stances` (computed if omitted).
    """
    from repro.verification.verify import Samples

    robot = robot if robot is not None else models.load(traj.robot)
    st = st if st is not None else stances(traj, robot)
    t = np.atleast_1d(np.asarray(t, dtype=float))
    T = float(traj.duration)
    if t.ndim != 1 or not np.all(np.isfinite(t)) or t.min() < 0 or t.max() > T * (1 + 1e-12):
        raise InputError(f"t: expected finite times in [0, {T}] s")
    ph = st.phase_at(np.minimum(t + 1e-9 * T, T)) if phase is None else \
        np.asarray(phase, dtype=int)
    if ph.shape != t.shape or ph.min() < 0 or ph.max() >= len(st.starts):
        raise InputError("phase: expected one valid phase index per time")
    sp = traj.spline()
    P = np.asarray(traj.control_points, dtype=float)
    Q, V, Acc = (np.ascontiguousarray(sp.evaluate(P, t, r)) for r in range(3))
    model = robot.model
    data = model.createData()
    nb, M = robot.n_base, len(t)
    cnames = list(st.frames)
    fids = [model.getFrameId(robot.contact(c).frame) for c in cnames]
    tau = np.empty((M, model.nv))
    com = np.empty((M, 3))
    dhg = np.empty((M, 6))
    Rf = np.empty((len(cnames), M, 3, 3))
    pf = np.empty((len(cnames), M, 3))
    Jf = np.empty((len(cnames), M, 6, model.nv))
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
    d2 = base_wrench(Q, tau[:, :6])
    K, Kw = st.maps_at(t, ph)
    n_pts = len(st.points)
    F = np.einsum("mrj,mj->mr", K, d2).reshape(M, n_pts, 3)
    Fw = np.einsum("mrj,mj->mr", Kw, d2).reshape(M, n_pts, 3)
    act = st.active[ph]
    drift = np.full((M, n_pts), np.nan)
    ext = np.zeros((M, model.nv))
    for c, name in enumerate(cnames):
        ids = st.frames[name]
        loc = np.array([st.points[p][2] for p in ids])  # (k, 3)
        r = np.einsum("mab,kb->mka", Rf[c], loc)  # (m, k, 3) from the frame origin
        pos = r + pf[c][:, None, :]
        d = np.linalg.norm(pos - st.targets[ph][:, ids], axis=2)
        drift[:, ids] = np.where(act[:, ids], d, np.nan)
        f = Fw[:, ids].sum(axis=1)
        n = np.cross(r, Fw[:, ids]).sum(axis=1)
        ext += np.einsum("mav,ma->mv", Jf[c], np.concatenate([f, n], axis=1))
    gam = tau[:, nb:] - ext[:, nb:]
    return Samples(t, ph, Q, V, Acc, gam, d2, F, act, drift, com, dhg,
                   point_names=list(st.point_names), forces_world=Fw)


# --------------------------------------------------------------------------- balance check
def _polygon(points2: np.ndarray) -> np.ndarray:
    """Vertices (k, 2) of the convex hull of 2D points, counter-clockwise."""
    from scipy.spatial import ConvexHull

    hull = ConvexHull(points2)
    return points2[hull.vertices]  # scipy: counter-clockwise for 2D


def polygon_margin(poly: np.ndarray, x: np.ndarray) -> np.ndarray:
    """Signed distance [m] of points x (m, 2) to the boundary of a convex polygon
    (k, 2, counter-clockwise): positive inside, negative outside."""
    a = poly
    b = np.roll(poly, -1, axis=0)
    e = b - a  # (k, 2)
    L = np.linalg.norm(e, axis=1)
    nrm = np.stack([-e[:, 1], e[:, 0]], axis=1) / L[:, None]  # inward normals (CCW)
    rel = x[:, None, :] - a[None]  # (m, k, 2)
    sd = np.einsum("mka,ka->mk", rel, nrm)  # distance to each edge line, >0 inside
    inside = np.all(sd >= 0, axis=1)
    s = np.clip(np.einsum("mka,ka->mk", rel, e) / L ** 2, 0.0, 1.0)
    dseg = np.linalg.norm(rel - s[..., None] * e[None], axis=2).min(axis=1)
    return np.where(inside, sd.min(axis=1), -dseg)


def cop_margins(st: Stances3D, s) -> dict[str, float]:
    """Min CoP margin [m] of every flat contact over the samples (module docstring)."""
    cop: dict[str, float] = {}
    for k, fl in enumerate(st.flat):
        rows = s.phase == k
        if not rows.any():
            continue
        for key, ids in fl:
            A = st.R[k, ids[0]]
            X = st.targets[k, ids] @ A[:, :2]  # (k, 2) in the contact plane (t1, t2)
            poly = _polygon(X)
            fn = s.forces[rows][:, ids, 2]
            tot = fn.sum(axis=1)
            ok = tot > 0
            m_ = np.full(tot.shape, -np.inf)
            if ok.any():
                c = (fn[ok] @ X) / tot[ok, None]
                m_[ok] = polygon_margin(poly, c)
            cop[key] = float(min(cop.get(key, np.inf), m_.min()))
    return cop


def socp_check(st: Stances3D, s, mass: float, every: int = 1
               ) -> tuple[dict[str, int], np.ndarray, np.ndarray]:
    """SOCP feasibility (exact cones, F_n >= 0) of D2 at every ``every``-th sample.

    Returns:
        (counts {samples, feasible, infeasible, failed}, indices of the checked
        samples, their SOCP local forces (k, n_pts, 3) [N]: 0 for inactive points,
        NaN where infeasible or failed).
    """
    from repro.contact import ContactSOCP

    socps: dict[int, Any] = {}
    counts = {"samples": 0, "feasible": 0, "infeasible": 0, "failed": 0}
    idx = np.arange(0, len(s.t), every)
    out = np.zeros((len(idx), len(st.points), 3))
    for a, i in enumerate(idx):
        k = int(s.phase[i])
        if k not in socps:
            socps[k] = ContactSOCP(st.contacts[k], solver="clarabel-native", fmin=0.0,
                                   weight=mass * GRAVITY)
        counts["samples"] += 1
        try:
            sol = socps[k].solve(s.d2[i])
        except InfeasibleContactError:
            counts["infeasible"] += 1
            out[a] = np.nan
            continue
        except SolverError:
            counts["failed"] += 1
            out[a] = np.nan
            continue
        counts["feasible"] += 1
        out[a, st.order[k]] = sol.forces
    return counts, idx, out


# --------------------------------------------------------------------------- verification
def verify(traj: Trajectory, rate: float = 1000.0, certify_order: int = 6,
           certify_max_depth: int = 6, socp_every: int = 1, certificate: bool = True):
    """Verify a 3D trajectory; same arguments and result as
    :func:`repro.verification.verify.verify`."""
    from repro.bounds import certificate_summary, certify
    from repro.verification.verify import Verification, certificate_edges

    if isinstance(socp_every, bool) or not isinstance(socp_every, int | np.integer) or \
            socp_every < 1:
        raise InputError(f"socp_every: expected an integer >= 1, got {socp_every!r}")
    robot = models.load(traj.robot)
    times: dict[str, float] = {}
    t0 = time.perf_counter()
    s = sample(traj, rate)
    times["dense"] = time.perf_counter() - t0
    st = stances(traj, robot)
    tau = np.asarray(robot.torque_limit)
    nb = robot.n_base
    mu = float(traj.contact_model["mu"])
    act = s.active
    ft = np.linalg.norm(s.forces[..., :2], axis=-1)
    fn = s.forces[..., 2]
    marg = {
        "torque": float(np.max(np.abs(s.gamma) - tau)),
        "position": float(np.max(np.maximum(s.q[:, nb:] - robot.upper,
                                            robot.lower - s.q[:, nb:]))),
        "velocity": float(np.max(np.abs(s.v[:, nb:]) - np.asarray(robot.velocity_limit))),
        "friction": float(np.max(np.where(act, ft - mu * fn, -np.inf))),
        "unilaterality": float(np.max(np.where(act, -fn, -np.inf))),
        "drift": float(np.nanmax(s.drift)),
    }
    if getattr(robot, "collision_pairs", None):
        # self-collision: penetration of the closest sphere pair (positive = collision) [m]
        from repro.dynamics.collision import distances, sphere_pairs

        t0 = time.perf_counter()
        d = np.asarray(distances(robot, s.q, sphere_pairs(robot)))
        marg["collision"] = float(-d.min())
        times["collision"] = time.perf_counter() - t0
    viol = {k: max(0.0, v) for k, v in marg.items() if k != "drift"}
    viol["drift"] = marg["drift"]
    peak = np.max(np.abs(s.gamma), axis=0) / tau
    t0 = time.perf_counter()
    counts, sidx, sforces = socp_check(st, s, robot.total_mass, int(socp_every))
    times["socp"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    cop = cop_margins(st, s)
    times["cop"] = time.perf_counter() - t0
    cert = None
    summ: dict[str, Any] = {"status": "not run"}
    if certificate:
        t0 = time.perf_counter()
        cert = certify(TorqueFunction3D(traj, robot), certificate_edges(traj), -tau, tau,
                       order=certify_order, max_depth=certify_max_depth)
        summ = certificate_summary(cert)
        times["certificate"] = time.perf_counter() - t0
    return Verification(viol, marg, peak, cert, summ, counts, cop, s, times, sidx, sforces)


__all__ = ["POINTS_TOL", "Stances3D", "TorqueFunction3D", "base_wrench", "centroidal_wrench",
           "check_trajectory", "cop_margins", "polygon_margin", "sample", "sample_at",
           "sample_times",
           "socp_check", "stances", "verify"]
