"""Independent verification of a motion (a :class:`repro.trajectory.Trajectory`).

Nothing here uses the optimiser or its constraint method:

1. **dense sampling** (``rate`` >= 1 kHz, plus both sides of every contact
   switch) with Pinocchio's numeric dynamics: ``pin.rnea`` on the composite
   base model gives the joint rows and the base rows; the base rows are the
   wrench the contacts must provide, so D2 = −[M_y^O, F_x, F_z] (moment moved
   from the base origin to the world origin).  The closed-form forces of each
   phase (Eq. 9 at the target points) are applied at the robot's contact points
   through Pinocchio's frame Jacobians.  Maximum violation of every family:
   torque [N·m], position [rad], velocity [rad/s], friction (‖F_t‖ − μF_n)
   [N], unilaterality (−F_n) [N], contact drift (distance of every active
   contact point from its target) [m];
2. the **rigorous certificate** of the torque limits: :func:`repro.bounds.certify`
   on :class:`TorqueFunction` (the same Γ(t) written once with the generic
   RNEA, evaluated on interval jets; Taylor models with bisection);
3. an **independent balance check**: at each dense sample, does *any* force
   inside the exact friction cones balance D2 (SOCP feasibility,
   :class:`repro.contact.ContactSOCP` with Clarabel), and the centre-of-pressure
   margin of every flat (multi-point) contact under the closed-form forces [m].

This module is the entry point for every robot: :func:`sample`, :func:`verify`
and :func:`torque_function` dispatch on ``robot.base``; robots with a
``"spatial"`` base (``hrp2``, ``talos``) are handled by
:mod:`repro.verification.spatial` (6-D D2, exact 3D Coulomb cones, CoP margins of
the soles in their plane), with the same families and the same
:class:`Verification` result.

Caveat on (2): the certificate is rigorous for the piecewise-polynomial
trajectory with the power-form coefficients of its knot spans
(:meth:`repro.curves.bspline.BSpline.span_polynomials`, exact up to float rounding
of that conversion, ~1e-16 relative) and for the floats of the closed-form
map K taken as exact.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import pandas as pd
import pinocchio as pin

from repro import models
from repro.errors import InfeasibleContactError, InputError, SolverError
from repro.trajectory import Trajectory
from repro.units import GRAVITY

#: Verified violations below these are reported as satisfied (float rounding) [unit].
TOLERANCES = {"torque": 1e-6, "position": 1e-9, "velocity": 1e-9, "friction": 1e-6,
              "unilaterality": 1e-6, "drift": 1e-4, "collision": 1e-6}


# --------------------------------------------------------------------------- shared setup
@dataclass
class _Stances:
    """Per-phase closed-form maps padded to the robot's contact points."""

    points: list[tuple[str, str, np.ndarray]]  # (contact frame, pin frame, local point)
    K: np.ndarray  # (n_phases, 2 n_pts, 3)
    A: np.ndarray  # (n_phases, n_pts, 2, 2)
    active: np.ndarray  # (n_phases, n_pts) bool
    targets: np.ndarray  # (n_phases, n_pts, 3)
    contacts2d: list[list]
    flat: list[list[tuple[str, list[int]]]]
    starts: np.ndarray
    ends: np.ndarray
    edges: np.ndarray | None = None
    interval_K: np.ndarray | None = None
    first: np.ndarray | None = None
    last: np.ndarray | None = None

    def K_at(self, t: np.ndarray, phase: np.ndarray) -> np.ndarray:
        """Closed-form maps (m, 2 n_pts, 3) at times t [s] with phases ``phase``."""
        if self.interval_K is None:
            return self.K[phase]
        from repro.motion import weights

        return self.interval_K[weights.interval_of(self.edges, t, self.first[phase],
                                                   self.last[phase])]


def _stances(traj: Trajectory, robot: models.RobotModel) -> _Stances:
    from repro.contact import Contact2D, closed_form_map_2d

    pts: list[tuple[str, str, np.ndarray]] = []
    index: dict[str, list[int]] = {}
    for name, cf in robot.contact_frames.items():
        index[name] = []
        for p in np.atleast_2d(cf.points):
            index[name].append(len(pts))
            pts.append((name, cf.frame, np.asarray(p, dtype=float)))
    n_pts, n_ph = len(pts), len(traj.phases)
    cm = traj.contact_model
    K = np.zeros((n_ph, 2 * n_pts, 3))
    A = np.tile(np.eye(2), (n_ph, n_pts, 1, 1))
    active = np.zeros((n_ph, n_pts), dtype=bool)
    targets = np.full((n_ph, n_pts, 3), np.nan)
    c2 = []
    flat = []
    for i, ph in enumerate(traj.phases):
        cs, idx, fl = [], [], []
        for c in ph["contacts"]:
            if c["frame"] not in index:
                raise InputError(f"phases[{i}]: unknown contact frame {c['frame']!r} of "
                                 f"{robot.name}")
            nrm = np.asarray(c["normal"], dtype=float)
            n2 = np.array([nrm[0], nrm[2]]) / np.hypot(nrm[0], nrm[2])
            R = np.column_stack([[n2[1], -n2[0]], n2])
            tg = np.asarray(c["targets"], dtype=float)
            ids = index[c["frame"]]
            if len(ids) != len(tg):
                raise InputError(f"phases[{i}].{c['key']}: {len(tg)} targets for "
                                 f"{len(ids)} points")
            for j, pi in enumerate(ids):
                cs.append(Contact2D(tg[j, [0, 2]], R, cm["mu"], c.get("beta", cm["beta"]),
                                    c.get("alpha", cm["alpha"]),
                                    f"{c['key']}[{j}]"))
                idx.append(pi)
                A[i, pi] = R
                active[i, pi] = True
                targets[i, pi] = tg[j]
            if len(ids) > 1:
                fl.append((c["key"], ids))
        Kc = closed_form_map_2d(cs)
        for j, pi in enumerate(idx):
            K[i, 2 * pi:2 * pi + 2] = Kc[2 * j:2 * j + 2]
        c2.append(cs)
        flat.append(fl)
    starts = np.array([p["start"] for p in traj.phases])
    ends = np.array([p["end"] for p in traj.phases])
    st = _Stances(pts, K, A, active, targets, c2, flat, starts, ends)
    ramps = {c["key"]: float(c.get("ramp", 0.0)) for ph in traj.phases for c in ph["contacts"]}
    if any(r > 0 for r in ramps.values()):
        from repro.motion import weights

        if traj.edges is None:
            raise InputError("edges: a trajectory with β ramps must store its interval edges")
        e = np.asarray(traj.edges, dtype=float)
        mids = 0.5 * (e[:-1] + e[1:])
        iph = np.clip(np.searchsorted(starts, mids, side="right") - 1, 0, n_ph - 1)
        facs = weights.interval_factors(
            e, [(p["start"], p["end"], [c["key"] for c in p["contacts"]]) for p in traj.phases],
            ramps)
        iK = np.empty((len(mids), 2 * n_pts, 3))
        for i, f in enumerate(facs):
            k = iph[i]
            if all(v == 1.0 for v in f.values()):
                iK[i] = K[k]
                continue
            cs = [Contact2D(c.position, c.rotation, c.mu,
                            c.beta * f[c.name.split("[")[0]], c.alpha, c.name)
                  for c in c2[k]]
            Kc = closed_form_map_2d(cs)
            Kf = np.zeros((2 * n_pts, 3))
            order = [pi for c in traj.phases[k]["contacts"] for pi in index[c["frame"]]]
            for j, pi in enumerate(order):
                Kf[2 * pi:2 * pi + 2] = Kc[2 * j:2 * j + 2]
            iK[i] = Kf
        st.edges, st.interval_K = e, iK
        st.first = np.array([np.flatnonzero(iph == k).min() for k in range(n_ph)])
        st.last = np.array([np.flatnonzero(iph == k).max() for k in range(n_ph)])
    return st


def _phase_at(st: _Stances, t: np.ndarray) -> np.ndarray:
    return np.clip(np.searchsorted(st.starts, t, side="right") - 1, 0, len(st.starts) - 1)


# --------------------------------------------------------------------------- Γ(t), generic
def horner(C: np.ndarray, x, rows) -> Any:
    """Σ_j C[rows, j] x^j by Horner's scheme (generic scalars).

    Args:
        C: power-basis coefficients (n_pieces, k, ...) of piecewise polynomials.
        x: local times (m, 1, ...) broadcasting against C[rows, j] (floats, or the
            coefficients of a :class:`repro.scalars.taylor.Jet` of local times [s]).
        rows: (m,) piece of each time.
    """
    Cs = C[rows]
    out = Cs[:, -1]
    for j in range(Cs.shape[1] - 2, -1, -1):
        out = out * x + Cs[:, j]
    return out


class SplineAtTime:
    """q, q̇, q̈ [rad or m, /s, /s²] of a trajectory's B-spline at times or time jets.

    Callable on float times (m,) [s], on time jets (float coefficients) and on time
    jets with :class:`repro.scalars.intervals.Interval` coefficients (what
    :func:`repro.bounds.certify` passes): Horner's scheme on the knot span's
    power-form polynomial (:meth:`repro.curves.bspline.BSpline.span_polynomials`) in the local
    time.  The span is that of the jet's centre; a jet at t0 describes [t0, t0 + h],
    so at a knot or a switch (up to the rounding of the edges) the span on the right.
    Shared by the torque functions of :mod:`repro.verification.verify`,
    :mod:`repro.verification.spatial` and :mod:`repro.motion.qp_forces`.
    """

    def __init__(self, traj: Trajectory):
        self.spline = traj.spline()
        P = np.asarray(traj.control_points, dtype=float)
        self.C = [self.spline.span_polynomials(P, r) for r in range(3)]
        self.span_starts = np.asarray(self.spline.breakpoints[:-1], dtype=float)
        self.duration = float(traj.duration)

    def centre(self, t) -> tuple[Any, np.ndarray]:
        """(t as a float array or the jet itself, its centres (m,) nudged to the right)."""
        from repro.scalars import taylor as tl

        if isinstance(t, tl.Jet):
            c0 = t.coefficients[0]
            centre = np.asarray(c0.mid() if hasattr(c0, "mid") else c0, dtype=float)
        else:
            t = np.asarray(t, dtype=float)
            centre = t
        T = self.duration
        return t, np.clip(np.atleast_1d(centre) + 1e-9 * T, 0.0, T)

    def __call__(self, t) -> tuple[Any, Any, Any, np.ndarray]:
        """(q, q̇, q̈, centres (m,)) at ``t`` (each (m, nq), floats or jets)."""
        t, centre = self.centre(t)
        s = np.asarray(self.spline.span_index(centre), dtype=int)
        tcol = (t - self.span_starts[s])[:, None]
        q, v, a = (horner(C, tcol, s) for C in self.C)
        return q, v, a, centre


class TorqueFunction:
    """Γ(t) [N·m] (m, n_act) of a trajectory with the closed-form contact forces.

    Callable on float times (m,) [s], on time jets (float coefficients) and on
    time jets with :class:`repro.scalars.intervals.Interval` coefficients (what
    :func:`repro.bounds.certify` passes): q, q̇, q̈ by Horner's scheme on
    the knot span's power-form polynomial in the local time, the generic RNEA
    (:func:`repro.dynamics.split`), the phase's closed-form map on D2 and
    Σ Jᵀ F (:func:`repro.dynamics.generalized_contact_forces`).  Each time
    must lie inside one knot span and one phase (the certificate's edges
    contain every breakpoint and switch); the span and phase are those of the
    jet's centre.
    """

    def __init__(self, traj: Trajectory):
        self.traj = traj
        self.robot = models.load(traj.robot)
        if self.robot.base == "spatial":
            raise InputError(f"traj: {traj.robot!r} is a 3D robot; use "
                             "repro.verification.spatial.TorqueFunction3D (or torque_function)")
        self.state = SplineAtTime(traj)
        self.st = _stances(traj, self.robot)
        from repro.dynamics import ContactPoint

        self.cpoints = [ContactPoint(f, p) for _, f, p in self.st.points]

    def __call__(self, t):
        from repro.dynamics import generalized_contact_forces, split
        from repro.scalars import taylor as tl

        # span and phase of each time: on the right at a knot or switch (SplineAtTime)
        q, v, a, centre = self.state(t)
        ph = _phase_at(self.st, centre)
        g, w = split(self.robot.model, q, v, a)
        d2 = [w[:, 1], w[:, 3], w[:, 5]]
        K, A = self.st.K_at(centre, ph), self.st.A[ph]  # (m, 2n, 3), (m, n, 2, 2)
        forces = []
        for p in range(len(self.cpoints)):
            loc = []
            for c in range(2):
                acc = 0.0
                for j in range(3):
                    acc = acc + K[:, 2 * p + c, j] * d2[j]
                loc.append(acc)
            fx = A[:, p, 0, 0] * loc[0] + A[:, p, 0, 1] * loc[1]
            fz = A[:, p, 1, 0] * loc[0] + A[:, p, 1, 1] * loc[1]
            forces.append(tl.stack([fx, 0.0 * fx, fz], axis=-1))
        F = tl.stack(forces, axis=-2)
        gcf = generalized_contact_forces(self.robot.model, q, self.cpoints, F)
        return g - gcf[:, self.robot.n_base:]


def torque_function(traj: Trajectory):
    """Γ(t) of a trajectory: :class:`TorqueFunction` (planar) or
    :class:`repro.verification.spatial.TorqueFunction3D` (3D robots)."""
    if _is_spatial(traj):
        from repro.verification import spatial as verify3d

        return verify3d.TorqueFunction3D(traj)
    return TorqueFunction(traj)


# --------------------------------------------------------------------------- dense sampling
@dataclass
class Samples:
    """Dense samples of a motion (Pinocchio).

    Attributes (m samples, n_pts = every point of every robot contact frame):
    t [s], phase, q [m, rad], v, a, gamma (m, n_act) [N·m], active (m, n_pts),
    drift (m, n_pts) [m] (NaN where inactive), com (m, 3) [m], dhg (m, 6)
    centroidal momentum rate (linear m c̈ [N], angular L̇_G about the CoM [N·m]);
    point_names (n_pts,) ``"<contact>[j]"``; and, by robot base:

    * planar (``hrp2_2d``): d2 (m, 3) [My, Fx, Fz] [N·m, N], forces (m, n_pts, 2)
      local (t, n) [N], forces_world None;
    * spatial (``hrp2``, ``talos``): d2 (m, 6) [Mx, My, Mz, Fx, Fy, Fz] [N·m, N]
      (world frame, moments about the world origin), forces (m, n_pts, 3) local
      (t1, t2, n) [N], forces_world (m, n_pts, 3) world [N].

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


def _is_spatial(traj: Trajectory) -> bool:
    return models.load(traj.robot).base == "spatial"


def sample(traj: Trajectory, rate: float = 1000.0) -> Samples:
    """Dense samples at ``rate`` [Hz] (>= 1000) plus the left side of every switch
    (3D robots: :func:`repro.verification.spatial.sample`)."""
    if _is_spatial(traj):
        from repro.verification import spatial as verify3d

        return verify3d.sample(traj, rate)
    if not np.isfinite(rate) or rate < 1000.0:
        raise InputError(f"rate: dense verification needs >= 1000 Hz, got {rate!r}")
    robot = models.load(traj.robot)
    sp = traj.spline()
    st = _stances(traj, robot)
    T = traj.duration
    m = int(np.ceil(rate * T)) + 1
    t = np.linspace(0.0, T, m)
    ph = _phase_at(st, np.minimum(t + 1e-9 * T, T))  # right side at a switch
    sw = st.starts[1:]
    t = np.concatenate([t, sw])
    ph = np.concatenate([ph, np.arange(len(sw))])  # left side of switch k: phase k
    o = np.argsort(t, kind="stable")
    t, ph = t[o], ph[o]
    P = traj.control_points
    Q, V, Acc = (sp.evaluate(P, t, r) for r in range(3))
    Ks = st.K_at(t, ph)
    model = robot.model
    data = model.createData()
    nb = robot.n_base
    n_pts = len(st.points)
    fids = [model.getFrameId(f) for _, f, _ in st.points]
    gam = np.empty((len(t), robot.n_actuated))
    d2 = np.empty((len(t), 3))
    F = np.zeros((len(t), n_pts, 2))
    drift = np.full((len(t), n_pts), np.nan)
    com = np.empty((len(t), 3))
    dhg = np.empty((len(t), 6))
    for i in range(len(t)):
        q, v, a = Q[i], V[i], Acc[i]
        tau = pin.rnea(model, data, q, v, a)
        xb, zb = q[0], q[1]
        my_o = tau[2] + (zb * tau[0] - xb * tau[1])
        w = -np.array([my_o, tau[0], tau[1]])
        d2[i] = w
        k = ph[i]
        Fl = (Ks[i] @ w).reshape(n_pts, 2)
        F[i] = Fl
        pin.computeJointJacobians(model, data, q)
        pin.updateFramePlacements(model, data)
        ext = np.zeros(model.nv)
        for p in np.flatnonzero(st.active[k]):
            M = data.oMf[fids[p]]
            r = M.rotation @ st.points[p][2]
            pos = M.translation + r
            drift[i, p] = np.linalg.norm(pos - st.targets[k, p])
            J = pin.getFrameJacobian(model, data, fids[p], pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)
            Jp = J[:3] - _skew(r) @ J[3:]
            fw2 = st.A[k, p] @ Fl[p]
            ext += Jp.T @ np.array([fw2[0], 0.0, fw2[1]])
        gam[i] = tau[nb:] - ext[nb:]
        pin.computeCentroidalMomentumTimeVariation(model, data, q, v, a)
        com[i] = data.com[0]
        dhg[i] = np.asarray(data.dhg.vector)
    names = [f"{c}[{j}]" for c, idx in _point_index(robot).items() for j in range(len(idx))]
    return Samples(t, ph, Q, V, Acc, gam, d2, F, st.active[ph], drift, com, dhg,
                   point_names=names)


def _point_index(robot: models.RobotModel) -> dict[str, list[int]]:
    out: dict[str, list[int]] = {}
    n = 0
    for name, cf in robot.contact_frames.items():
        k = len(np.atleast_2d(cf.points))
        out[name] = list(range(n, n + k))
        n += k
    return out


def _skew(r: np.ndarray) -> np.ndarray:
    return np.array([[0.0, -r[2], r[1]], [r[2], 0.0, -r[0]], [-r[1], r[0], 0.0]])


# --------------------------------------------------------------------------- verification
@dataclass
class Verification:
    """Verified numbers of a motion.

    Attributes:
        max_violation: family -> max violation over the dense samples (> 0 means
            violated) [N·m, rad, rad/s, N, N, m].
        margins: family -> the signed worst value (negative = inside the limits).
        peak_torque_ratio: (n_act,) max |Γ_j| / Γ_max,j.
        certificate: :func:`repro.bounds.certify` table; certificate_summary: its summary.
        socp: balance-check counts (samples, feasible, infeasible, failed).
        cop_margin: flat contact key -> min CoP margin [m] (negative: outside).
        samples: the :class:`Samples`; times: seconds spent per part.
        socp_samples: (3D robots) indices into ``samples`` of the SOCP-checked samples.
        socp_forces: (3D robots) (len(socp_samples), n_pts, 3) the SOCP's local forces
            (t1, t2, n) [N] (exact cones, the cost of Eq. 9), 0 for inactive points, NaN
            where the SOCP is infeasible or failed.
    """

    max_violation: dict[str, float]
    margins: dict[str, float]
    peak_torque_ratio: np.ndarray
    certificate: pd.DataFrame | None
    certificate_summary: dict[str, Any]
    socp: dict[str, int]
    cop_margin: dict[str, float]
    samples: Samples
    times: dict[str, float] = field(default_factory=dict)
    socp_samples: np.ndarray | None = None
    socp_forces: np.ndarray | None = None

    def to_dict(self) -> dict[str, Any]:
        """Plain numbers (for run.json, tables and the CLI)."""
        out: dict[str, Any] = {f"max_violation_{k}": float(v)
                               for k, v in self.max_violation.items()}
        out["max_drift_m"] = float(self.margins["drift"])
        out["peak_torque_ratio"] = [float(x) for x in self.peak_torque_ratio]
        out["certificate"] = self.certificate_summary.get("status", "not run")
        out["certificate_counts"] = {k: self.certificate_summary.get(k)
                                     for k in ("proved", "violated", "undecided")}
        out["certificate_min_margin"] = self.certificate_summary.get("min_margin")
        out["certificate_max_excess"] = self.certificate_summary.get("max_excess")
        out["socp"] = dict(self.socp)
        out["cop_margin_m"] = {k: float(v) for k, v in self.cop_margin.items()}
        out["n_samples"] = int(self.samples.t.size)
        out["times_s"] = {k: float(v) for k, v in self.times.items()}
        return out


def certificate_edges(traj: Trajectory) -> np.ndarray:
    """Edges for the certificate: the trajectory's constraint intervals if stored, else
    the knot breakpoints and the contact switches [s]."""
    if traj.edges is not None:
        return np.asarray(traj.edges, dtype=float)
    bp = np.asarray(traj.spline().breakpoints, dtype=float)
    sw = np.array([p["start"] for p in traj.phases[1:]])
    return np.unique(np.concatenate([bp, sw]))


def verify(traj: Trajectory, rate: float = 1000.0, certify_order: int = 6,
           certify_max_depth: int = 6, socp_every: int = 1, certificate: bool = True
           ) -> Verification:
    """Verify a trajectory (see the module docstring).

    Args:
        traj: the motion.
        rate: dense sampling rate [Hz] (>= 1000).
        certify_order, certify_max_depth: settings of :func:`repro.bounds.certify`.
        socp_every: run the SOCP balance check on every k-th sample.
        certificate: run the rigorous certificate (the slow part).

    3D robots (``robot.base == "spatial"``) are verified by
    :func:`repro.verification.spatial.verify` (same families, exact 3D cones, 6-D D2).
    """
    if _is_spatial(traj):
        from repro.verification import spatial as verify3d

        return verify3d.verify(traj, rate, certify_order, certify_max_depth, socp_every,
                               certificate)
    from repro.bounds import certificate_summary, certify
    from repro.contact import ContactSOCP, planar_to_3d

    robot = models.load(traj.robot)
    times = {}
    t0 = time.perf_counter()
    s = sample(traj, rate)
    times["dense"] = time.perf_counter() - t0
    tau = np.asarray(robot.torque_limit)
    nb = robot.n_base
    mu = float(traj.contact_model["mu"])
    marg = {
        "torque": float(np.max(np.abs(s.gamma) - tau)),
        "position": float(np.max(np.maximum(s.q[:, nb:] - robot.upper,
                                            robot.lower - s.q[:, nb:]))),
        "velocity": float(np.max(np.abs(s.v[:, nb:]) - np.asarray(robot.velocity_limit))),
    }
    act = s.active
    ft, fn = s.forces[..., 0], s.forces[..., 1]
    marg["friction"] = float(np.max(np.where(act, np.abs(ft) - mu * fn, -np.inf)))
    marg["unilaterality"] = float(np.max(np.where(act, -fn, -np.inf)))
    marg["drift"] = float(np.nanmax(s.drift))
    viol = {k: max(0.0, v) for k, v in marg.items() if k != "drift"}
    viol["drift"] = marg["drift"]
    peak = np.max(np.abs(s.gamma), axis=0) / tau

    # SOCP balance check
    t0 = time.perf_counter()
    st = _stances(traj, robot)
    socps = {}
    counts = {"samples": 0, "feasible": 0, "infeasible": 0, "failed": 0}
    for i in range(0, len(s.t), socp_every):
        k = int(s.phase[i])
        if k not in socps:
            socps[k] = ContactSOCP([planar_to_3d(c) for c in st.contacts2d[k]],
                                   solver="clarabel-native", fmin=0.0,
                                   weight=robot.total_mass * GRAVITY)
        my, fx, fz = s.d2[i]
        counts["samples"] += 1
        try:
            socps[k].solve(np.array([0.0, my, 0.0, fx, 0.0, fz]))
            counts["feasible"] += 1
        except InfeasibleContactError:
            counts["infeasible"] += 1
        except SolverError:
            counts["failed"] += 1
    times["socp"] = time.perf_counter() - t0

    # CoP margins of flat contacts
    cop: dict[str, float] = {}
    for k, fl in enumerate(st.flat):
        rows = s.phase == k
        if not rows.any():
            continue
        for key, ids in fl:
            tvec = st.A[k, ids[0]][:, 0]
            sc = np.array([st.targets[k, p][[0, 2]] @ tvec for p in ids])
            fnk = s.forces[rows][:, ids, 1]
            tot = fnk.sum(axis=1)
            with np.errstate(divide="ignore", invalid="ignore"):
                c = (fnk * sc).sum(axis=1) / tot
                m_ = np.minimum(c - sc.min(), sc.max() - c)
            m_ = np.where(tot > 0, m_, -np.inf)
            cop[key] = float(min(cop.get(key, np.inf), m_.min()))

    cert = None
    summ: dict[str, Any] = {"status": "not run"}
    if certificate:
        t0 = time.perf_counter()
        cert = certify(torque_function(traj), certificate_edges(traj), -tau, tau,
                       order=certify_order, max_depth=certify_max_depth)
        summ = certificate_summary(cert)
        times["certificate"] = time.perf_counter() - t0
    return Verification(viol, marg, peak, cert, summ, counts, cop, s, times)


__all__ = ["Samples", "SplineAtTime", "TOLERANCES", "TorqueFunction", "Verification",
           "certificate_edges", "horner", "sample", "torque_function", "verify"]
