"""Contact forces as decision variables (``constraints.forces = "qp_forces"``): the force
polynomials of a motion, their file, their torques and their independent verification.

The NLP (:mod:`repro.motion.transcription`) gives every contact point a polynomial force per
interval of the constraint grid: the Bernstein coefficients of its local components
(F_t, F_n) [N], of the Taylor order n of the torque evaluator, are decision variables
(scaled by m·g).  On every interval of a phase it imposes

* Newton–Euler balance of the floating base, Eq. 9's constraint Σ_i wrench(F_i) + D2 = 0,
  as equalities on the n + 1 Bernstein coefficients of the order-n Taylor polynomial of
  D2 and of W·F (W: the wrench of the forces at the contact targets, the geometry of
  the closed form).  A polynomial of degree n vanishes iff its Bernstein (equivalently
  Taylor) coefficients do, so these are exactly "balance of the Taylor polynomials";
  they are linear in the force variables with the block W ⊗ I_{n+1}, of full row rank
  3(n + 1) for any non-degenerate stance, so they can never over-determine the problem
  (the build checks count and rank anyway).  Exact equalities rather than Bernstein
  bounds |·| <= tol: no extra parameter, half the rows, and the closed form
  F = K·D2 satisfies them exactly (W·K = −I), so the closed-form motion is feasible for
  the forces-as-variables problem and its cost is an upper bound of it;
* the planar Coulomb cone μF_n ∓ F_t >= 0 and unilaterality F_n >= fmin on the
  Bernstein coefficients of the force polynomials (the planar cone is polyhedral: the
  "inner pyramid" is the cone itself; a force polynomial whose Bernstein coefficients
  are in the convex cone stays in it on the whole interval — sound, continuous);
* the torques Γ = Γ_free − [Σ_i J_iᵀ A_i F_i]_actuated (Eq. 7, first row) with these
  polynomials, on Bernstein coefficients: with ``method = "taylor"`` of the degree-2n
  polynomial Taylor_n(Γ_free) − Taylor_n(J)ᵀ·A·F (the product with the force polynomial
  kept exact); with ``"taylor_model"`` of the order-n Taylor polynomial of Γ, whose full
  remainder the rigorous margins of the loop measure.  Truncating the product at order
  n, as the paper's method does for the closed form, drops J_k F_j τ^(k+j) (k + j > n):
  terms that grow with the force polynomial's high coefficients, which the optimiser
  chooses — on 2d-sit-to-stand it then found oscillating forces for which the true
  torques exceeded the limits by 10 N·m while every row held;

and the cost gains w_F ∫ Σ_i ‖F_i‖² dt (``constraints.force_regularization`` = w_F [m²],
exact through the Bernstein Gram matrix): without it the internal forces that produce no
torque (e.g. equal and opposite tangential forces at heel and toe) are undetermined.

What the polynomials do *not* satisfy exactly is the balance of the true D2 (only of its
Taylor polynomial): between the polynomial and the motion lies the Taylor remainder of
D2, r(t) = D2(t) + W·F(t).  The *corrected* forces F*(t) = F(t) + K·r(t) balance the
motion exactly (W·F* = −D2 because W·K = −I; for F = 0 they are the closed form), differ
from the optimiser's by K·r, and are the forces of the rigorous statements here:
:class:`QPTorqueFunction` (Γ with F*, generic over floats / jets / interval jets, the
quantity the ``taylor_model`` margin loop certifies) and :func:`verify_forces` (dense
1 kHz Pinocchio check of the optimiser's forces and of F*).  :mod:`repro.verification.verify`
stays independent of all this: it verifies every motion with the closed-form forces, so
for a ``qp_forces`` motion its torque / friction numbers are those of the closed form
applied to that motion, NOT of the optimised forces (the trajectory file says
``contact_model.forces = "qp_forces"`` and names the forces file).

The forces file ``forces.json`` (next to ``trajectory.json``; UTF-8 JSON, format
``repro-forces`` version 1)::

    {"format": "repro-forces", "version": 1, "robot": "hrp2_2d",
     "edges": [...],                     # interval edges [s] (the trajectory's)
     "order": 4,                         # polynomial degree n
     "basis": "bernstein",               # on each interval [e_i, e_i+1]
     "points": [{"contact_frame": "sole", "frame": "...", "local": [x, y, z]}, ...],
     "active": [[true, false, ...], ...],            # (N, n_points)
     "coefficients": [[[[F_t, F_n], ...], ...], ...]}  # (N, n + 1, n_points, 2) [N]

F_p(t) = Σ_j c[i, j, p] C(n, j) s^j (1 − s)^(n − j), s = (t − e_i)/(e_{i+1} − e_i), local
components in the contact frame (t, n) of the point (the trajectory's surface normal).
"""

from __future__ import annotations

import json
import math
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin

from repro import models
from repro.bounds import bernstein
from repro.errors import InputError
from repro.units import GRAVITY

FORMAT = "repro-forces"
VERSION = 1
G = GRAVITY  # [m/s²] (repro.units)


# --------------------------------------------------------------------------- the polynomials
@dataclass
class ForcePolynomials:
    """Piecewise-polynomial local contact forces of a motion (see the module docstring).

    Attributes:
        robot: model name; edges: (N + 1,) interval edges [s]; order: degree n.
        coefficients: (N, n + 1, n_points, 2) Bernstein coefficients of (F_t, F_n) [N].
        active: (N, n_points) bool, the points in contact on each interval.
        points: per robot contact point: contact frame, Pinocchio frame, local point [m].
    """

    robot: str
    edges: np.ndarray
    order: int
    coefficients: np.ndarray
    active: np.ndarray
    points: list[dict[str, Any]]

    def __post_init__(self):
        self.edges = np.asarray(self.edges, dtype=float)
        self.coefficients = np.asarray(self.coefficients, dtype=float)
        self.active = np.asarray(self.active, dtype=bool)
        N = self.edges.size - 1
        shape = (N, self.order + 1, len(self.points), 2)
        if self.coefficients.shape != shape:
            raise InputError(f"coefficients: expected shape {shape}, got "
                             f"{self.coefficients.shape}")
        if self.active.shape != (N, len(self.points)):
            raise InputError(f"active: expected shape {(N, len(self.points))}")
        if np.any(np.diff(self.edges) <= 0):
            raise InputError("edges: must increase strictly")

    @property
    def n_intervals(self) -> int:
        return self.edges.size - 1

    def taylor(self) -> np.ndarray:
        """(N, n + 1, n_points, 2) power coefficients in the local time τ = t − e_i [s]
        (Eq. 3: a = p @ B) [N/s^k]."""
        h = np.diff(self.edges)
        B = bernstein.bernstein_matrix(self.order, h)  # (N, n+1, n+1): a_k = Σ_j p_j B[j, k]
        return np.einsum("ijk,ijpc->ikpc", B, self.coefficients)

    def interval_of(self, t: np.ndarray) -> np.ndarray:
        """Interval index of times t [s] (the right one at an edge, the last at the end)."""
        return np.clip(np.searchsorted(self.edges, np.asarray(t, dtype=float), side="right")
                       - 1, 0, self.n_intervals - 1)

    def __call__(self, t: np.ndarray, intervals: np.ndarray | None = None) -> np.ndarray:
        """Forces (m, n_points, 2) [N] at times t [s] on the given intervals (default:
        :meth:`interval_of`; at a switch pass the left interval for the left side)."""
        t = np.atleast_1d(np.asarray(t, dtype=float))
        i = self.interval_of(t) if intervals is None else np.asarray(intervals, dtype=int)
        h = np.diff(self.edges)[i]
        s = np.clip((t - self.edges[i]) / h, 0.0, 1.0)
        n = self.order
        j = np.arange(n + 1)
        binom = np.array([math.comb(n, k) for k in j], dtype=float)
        basis = binom * s[:, None] ** j * (1.0 - s[:, None]) ** (n - j)  # (m, n+1)
        return np.einsum("mj,mjpc->mpc", basis, self.coefficients[i])

    def to_json(self) -> dict[str, Any]:
        return {"format": FORMAT, "version": VERSION, "robot": self.robot,
                "edges": self.edges.tolist(), "order": int(self.order), "basis": "bernstein",
                "points": self.points, "active": self.active.tolist(),
                "coefficients": self.coefficients.tolist()}

    def save(self, directory: str | Path) -> Path:
        """Write ``forces.json`` into ``directory``; returns its path."""
        d = Path(directory)
        d.mkdir(parents=True, exist_ok=True)
        p = d / "forces.json"
        p.write_text(json.dumps(self.to_json()))
        return p


def load(path: str | Path) -> ForcePolynomials:
    """Read a forces file (or ``forces.json`` in a directory).

    Raises:
        InputError: missing file, wrong format or version, inconsistent arrays.
    """
    p = Path(path)
    if p.is_dir():
        p = p / "forces.json"
    if not p.exists():
        raise InputError(f"path: forces file {str(p)!r} not found")
    try:
        d = json.loads(p.read_text())
    except json.JSONDecodeError as exc:
        raise InputError(f"path: {p.name} is not valid JSON: {exc}") from None
    if d.get("format") != FORMAT or d.get("version") != VERSION:
        raise InputError(f"path: {p.name} is not a {FORMAT} v{VERSION} file")
    if d.get("basis") != "bernstein":
        raise InputError(f"path: {p.name}: basis {d.get('basis')!r}, expected 'bernstein'")
    return ForcePolynomials(d["robot"], d["edges"], int(d["order"]), d["coefficients"],
                            d["active"], d["points"])


def from_solution(prob, sol) -> ForcePolynomials:
    """The force polynomials of a ``qp_forces`` solve (``sol.extras["forces"]``: (N, n + 1,
    n_points, c) Bernstein coefficients over the problem's contact points), written over
    every contact point of the robot (the layout of the verification; zeros and inactive
    for the points no contact of the scenario uses)."""
    if "forces" not in sol.extras:
        raise InputError("sol: not a qp_forces solution (no force variables)")
    robot = prob.robot
    allp = [(name, cf.frame, np.asarray(p, dtype=float))
            for name, cf in robot.contact_frames.items() for p in np.atleast_2d(cf.points)]
    where = [next(j for j, (n, _, loc) in enumerate(allp)
                  if n == pt.contact_frame and np.allclose(loc, pt.local)) for pt in prob.points]
    Fm = np.asarray(sol.extras["forces"], dtype=float)
    N = prob.n_intervals
    F = np.zeros((N, Fm.shape[1], len(allp), Fm.shape[3]))
    F[:, :, where] = Fm
    act = np.zeros((N, len(allp)), dtype=bool)
    for i in range(N):
        act[i, [where[p] for p in prob.phases[prob.interval_phase[i]].point_index]] = True
    pts = [{"contact_frame": n, "frame": f, "local": loc.tolist()} for n, f, loc in allp]
    return ForcePolynomials(robot.name, prob.edges, prob.order, F, act, pts)


# --------------------------------------------------------------------------- stances of a file
@dataclass
class _PhaseMaps:
    """Per phase of a trajectory file: closed-form map K (2 n, 3), wrench W (3, 2 n),
    frames A (n, 2, 2), active (n,), targets (n, 3) — padded to the robot's points."""

    K: np.ndarray
    W: np.ndarray
    A: np.ndarray
    active: np.ndarray
    targets: np.ndarray
    starts: np.ndarray
    first: np.ndarray
    last: np.ndarray


def _phase_maps(traj, forces: ForcePolynomials) -> _PhaseMaps:
    from repro.contact import Contact2D, closed_form_map_2d, wrench_of_forces_2d

    keys = [(p["contact_frame"], tuple(p["local"])) for p in forces.points]
    npt = len(keys)
    n_ph = len(traj.phases)
    cm = traj.contact_model
    K = np.zeros((n_ph, 2 * npt, 3))
    W = np.zeros((n_ph, 3, 2 * npt))
    A = np.tile(np.eye(2), (n_ph, npt, 1, 1))
    active = np.zeros((n_ph, npt), dtype=bool)
    targets = np.full((n_ph, npt, 3), np.nan)
    for k, ph in enumerate(traj.phases):
        cs, idx = [], []
        for c in ph["contacts"]:
            nrm = np.asarray(c["normal"], dtype=float)
            n2 = np.array([nrm[0], nrm[2]]) / np.hypot(nrm[0], nrm[2])
            R = np.column_stack([[n2[1], -n2[0]], n2])
            for loc, tg in zip(c["points_local"], c["targets"], strict=True):
                key = (c["frame"], tuple(float(v) for v in loc))
                if key not in keys:
                    raise InputError(f"phases[{k}].{c['key']}: point {key} is not in the "
                                     f"forces file's points")
                pi = keys.index(key)
                tg = np.asarray(tg, dtype=float)
                cs.append(Contact2D(tg[[0, 2]], R, cm["mu"], c.get("beta", cm["beta"]),
                                    c.get("alpha", cm["alpha"]), f"{c['key']}"))
                idx.append(pi)
                A[k, pi] = R
                active[k, pi] = True
                targets[k, pi] = tg
        Kc = closed_form_map_2d(cs)
        unit = np.eye(2 * len(idx)).reshape(-1, len(idx), 2)
        for j, pi in enumerate(idx):
            K[k, 2 * pi:2 * pi + 2] = Kc[2 * j:2 * j + 2]
            for c in range(2):
                W[k, :, 2 * pi + c] = wrench_of_forces_2d(cs, unit[2 * j + c])
    e = forces.edges
    if traj.edges is not None and (len(traj.edges) != len(e)
                                   or np.max(np.abs(np.asarray(traj.edges) - e)) > 1e-12):
        raise InputError("forces: the forces file's edges differ from the trajectory's")
    starts = np.array([p["start"] for p in traj.phases])
    mids = 0.5 * (e[:-1] + e[1:])
    iph = np.clip(np.searchsorted(starts, mids, side="right") - 1, 0, n_ph - 1)
    if np.any(forces.active != active[iph]):
        raise InputError("forces: the active points differ from the trajectory's phases")
    first = np.array([np.flatnonzero(iph == k).min() for k in range(n_ph)])
    last = np.array([np.flatnonzero(iph == k).max() for k in range(n_ph)])
    return _PhaseMaps(K, W, A, active, targets, starts, first, last)


# --------------------------------------------------------------------------- Γ(t), generic
class QPTorqueFunction:
    """Γ(t) [N·m] (m, n_act) of a motion with the corrected optimiser forces
    F* = F + K·(D2 + W·F) (exactly balanced; see the module docstring).

    Callable like :class:`repro.verification.verify.TorqueFunction` — float times (m,) [s],
    time jets, time jets with :class:`repro.scalars.intervals.Interval` coefficients (what
    :func:`repro.bounds.certify` passes) — written once with ``repro.scalars.taylor``: q, q̇,
    q̈ by Horner on the knot span's power polynomial, the generic RNEA
    (:func:`repro.dynamics.split`), the interval's force polynomial by Horner in its
    local time, Σ Jᵀ F* (:func:`repro.dynamics.generalized_contact_forces`).  Each time
    must lie in one knot span and one interval (the certificate's edges are the
    constraint intervals); span and interval are those of the jet's centre, on the right
    at an edge.
    """

    def __init__(self, traj, forces: ForcePolynomials):
        self.traj = traj
        self.forces = forces
        self.robot = models.load(traj.robot)
        if traj.robot != forces.robot:
            raise InputError(f"forces: file of {forces.robot!r}, trajectory of {traj.robot!r}")
        from repro.verification.verify import SplineAtTime

        self.state = SplineAtTime(traj)
        self.maps = _phase_maps(traj, forces)
        self.Ft = forces.taylor()  # (N, n+1, npt, 2)
        e = forces.edges
        mids = 0.5 * (e[:-1] + e[1:])
        self.interval_phase = np.clip(np.searchsorted(self.maps.starts, mids, side="right")
                                      - 1, 0, len(traj.phases) - 1)
        from repro.dynamics import ContactPoint

        self.cpoints = [ContactPoint(p["frame"], np.asarray(p["local"], dtype=float))
                        for p in forces.points]

    def __call__(self, t):
        from repro.dynamics import generalized_contact_forces, split
        from repro.scalars import taylor as tl
        from repro.verification.verify import horner

        q, v, a, centre = self.state(t)
        t, _ = self.state.centre(t)
        i = self.forces.interval_of(centre)
        ph = self.interval_phase[i]
        g, w = split(self.robot.model, q, v, a)
        d2 = [w[:, 1], w[:, 3], w[:, 5]]
        tf = t - self.forces.edges[i]
        npt = len(self.cpoints)
        F = [[horner(self.Ft[:, :, p, c], tf, i) for c in range(2)] for p in range(npt)]
        K, W, A = self.maps.K[ph], self.maps.W[ph], self.maps.A[ph]
        r = []
        for j in range(3):
            acc = d2[j]
            for p in range(npt):
                for c in range(2):
                    acc = acc + W[:, j, 2 * p + c] * F[p][c]
            r.append(acc)
        out = []
        for p in range(npt):
            loc = []
            for c in range(2):
                acc = F[p][c]
                for j in range(3):
                    acc = acc + K[:, 2 * p + c, j] * r[j]
                loc.append(acc)
            fx = A[:, p, 0, 0] * loc[0] + A[:, p, 0, 1] * loc[1]
            fz = A[:, p, 1, 0] * loc[0] + A[:, p, 1, 1] * loc[1]
            out.append(tl.stack([fx, 0.0 * fx, fz], axis=-1))
        Fw = tl.stack(out, axis=-2)
        gcf = generalized_contact_forces(self.robot.model, q, self.cpoints, Fw)
        return g - gcf[:, self.robot.n_base:]


# --------------------------------------------------------------------------- verification
@dataclass
class ForceVerification:
    """Dense verification of the optimiser's forces of a ``qp_forces`` motion.

    Attributes:
        balance_force: max |Fx, Fz| of D2 + W·F over the samples [N] (the Taylor
            remainder of D2: the optimiser's forces balance D2's polynomial only);
            balance_moment: max |My| of it [N·m].
        correction: max |F* − F| over samples and components [N].
        distance_closed_form: max |F − K·D2| [N] (how far the optimiser moved the forces).
        max_violation: family -> max violation (0 = satisfied): ``torque`` (Γ with F*)
            [N·m], ``friction`` / ``unilaterality`` of the optimiser's forces F
            (|F_t| − μF_n, −F_n) [N], ``friction_corrected`` / ``unilaterality_corrected``
            of F* [N].
        fmin_margin: min F_n − fmin of F over the samples [N].
        peak_torque_ratio: (n_act,) max |Γ_j| / Γ_max,j with F*.
        cost_dense: ∫ Σ Γ² dt with F* by the trapezoidal rule on the samples [N²·m²·s].
        certificate: :func:`repro.bounds.certify` table of Γ with F* (or None);
            certificate_summary: its summary.
        times: seconds per part.
    """

    balance_force: float
    balance_moment: float
    correction: float
    distance_closed_form: float
    max_violation: dict[str, float]
    fmin_margin: float
    peak_torque_ratio: np.ndarray
    cost_dense: float
    certificate: Any = None
    certificate_summary: dict[str, Any] = field(default_factory=dict)
    times: dict[str, float] = field(default_factory=dict)

    def to_dict(self) -> dict[str, Any]:
        out = {"balance_force_N": float(self.balance_force),
               "balance_moment_Nm": float(self.balance_moment),
               "correction_N": float(self.correction),
               "distance_closed_form_N": float(self.distance_closed_form),
               "fmin_margin_N": float(self.fmin_margin),
               "cost_dense": float(self.cost_dense),
               "peak_torque_ratio": [float(x) for x in self.peak_torque_ratio],
               "certificate": self.certificate_summary.get("status", "not run"),
               "certificate_counts": {k: self.certificate_summary.get(k)
                                      for k in ("proved", "violated", "undecided")},
               "times_s": {k: float(v) for k, v in self.times.items()}}
        out.update({f"max_violation_{k}": float(v) for k, v in self.max_violation.items()})
        return out


def verify_forces(traj, forces: ForcePolynomials, rate: float = 1000.0,
                  certificate: bool = True, certify_order: int = 6, certify_max_depth: int = 6
                  ) -> ForceVerification:
    """Verify the optimiser's forces of a ``qp_forces`` motion densely, independently of
    the NLP: Pinocchio's D2 and joint torques (:func:`repro.verification.verify.sample`, which
    also gives the closed-form forces), the force polynomials evaluated from the file,
    Pinocchio frame Jacobians for Σ Jᵀ (F* − K·D2); optionally the rigorous certificate
    of the torque limits with F* (:class:`QPTorqueFunction`).

    Args:
        traj: the motion (:class:`repro.trajectory.Trajectory`).
        forces: its force polynomials.
        rate: samples per second [Hz] (>= 1000, both sides of every switch added).
        certificate: run :func:`repro.bounds.certify` on Γ with F*.
        certify_order, certify_max_depth: its settings.
    """
    from repro.verification import verify

    times: dict[str, float] = {}
    t0 = time.perf_counter()
    robot = models.load(traj.robot)
    maps = _phase_maps(traj, forces)
    s = verify.sample(traj, rate)
    i = np.clip(np.clip(np.searchsorted(forces.edges, s.t, side="right") - 1, 0,
                        forces.n_intervals - 1), maps.first[s.phase], maps.last[s.phase])
    F = forces(s.t, i)  # (m, n_points, 2)
    act = maps.active[s.phase]
    F = np.where(act[..., None], F, 0.0)
    W, K, A = maps.W[s.phase], maps.K[s.phase], maps.A[s.phase]
    r = s.d2 + np.einsum("mjk,mk->mj", W, F.reshape(len(s.t), -1))  # (m, 3)
    Fs = F + np.einsum("mkj,mj->mk", K, r).reshape(F.shape)
    dF = Fs - s.forces  # the closed form is s.forces
    model = robot.model
    data = model.createData()
    nb = robot.n_base
    fids = [model.getFrameId(p["frame"]) for p in forces.points]
    locs = [np.asarray(p["local"], dtype=float) for p in forces.points]
    gam = np.array(s.gamma, copy=True)
    for m in range(len(s.t)):
        pin.computeJointJacobians(model, data, s.q[m])
        pin.updateFramePlacements(model, data)
        ext = np.zeros(model.nv)
        for p in np.flatnonzero(act[m]):
            M = data.oMf[fids[p]]
            rr = M.rotation @ locs[p]
            J = pin.getFrameJacobian(model, data, fids[p], pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)
            Jp = J[:3] - _skew(rr) @ J[3:]
            fw = A[m, p] @ dF[m, p]
            ext += Jp.T @ np.array([fw[0], 0.0, fw[1]])
        gam[m] -= ext[nb:]
    times["dense"] = time.perf_counter() - t0
    tau = np.asarray(robot.torque_limit, dtype=float)
    mu = float(traj.contact_model["mu"])
    fmin = float(traj.contact_model.get("fmin", 0.0))

    def worst(vals):
        return float(np.max(np.where(act, vals, -np.inf)))

    viol = {"torque": max(0.0, float(np.max(np.abs(gam) - tau))),
            "friction": max(0.0, worst(np.abs(F[..., 0]) - mu * F[..., 1])),
            "unilaterality": max(0.0, worst(-F[..., 1])),
            "friction_corrected": max(0.0, worst(np.abs(Fs[..., 0]) - mu * Fs[..., 1])),
            "unilaterality_corrected": max(0.0, worst(-Fs[..., 1]))}
    actc = np.repeat(act[..., None], 2, axis=-1)
    sq = np.sum(gam ** 2, axis=1)
    out = ForceVerification(
        balance_force=float(np.max(np.abs(r[:, 1:]))),
        balance_moment=float(np.max(np.abs(r[:, 0]))),
        correction=float(np.max(np.abs(np.where(actc, Fs - F, 0.0)))),
        distance_closed_form=float(np.max(np.abs(np.where(actc, F - s.forces, 0.0)))),
        max_violation=viol, fmin_margin=-worst(fmin - F[..., 1]),
        peak_torque_ratio=np.max(np.abs(gam), axis=0) / tau,
        cost_dense=float(np.sum(0.5 * (sq[1:] + sq[:-1]) * np.diff(s.t))), times=times)
    if certificate:
        from repro.bounds import certificate_summary, certify

        t0 = time.perf_counter()
        out.certificate = certify(QPTorqueFunction(traj, forces),
                                  verify.certificate_edges(traj), -tau, tau,
                                  order=certify_order, max_depth=certify_max_depth)
        out.certificate_summary = certificate_summary(out.certificate)
        times["certificate"] = time.perf_counter() - t0
    else:
        out.certificate_summary = {"status": "not run"}
    return out


def _skew(r: np.ndarray) -> np.ndarray:
    return np.array([[0.0, -r[2], r[1]], [r[2], 0.0, -r[0]], [-r[1], r[0], 0.0]])


__all__ = ["FORMAT", "VERSION", "ForcePolynomials", "ForceVerification", "QPTorqueFunction",
           "from_solution", "load", "verify_forces"]
