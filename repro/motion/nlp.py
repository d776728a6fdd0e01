"""CasADi / IPOPT transcription of a :class:`repro.motion.problem.Problem`, and its solve.

Derivative path: CasADi jets of the generic RNEA (:mod:`repro.dynamics`) on
one evaluation point, symbolic in the ``degree + 1`` control points of its
knot span (``P_w``) with the span's Taylor map ``T`` (numeric) and the
phase's closed-form map ``K`` and contact frames ``A`` (numeric) as further
inputs; ``Function.map`` over the points.  One point's function returns the
order-n Taylor coefficients (about the point, local time τ [s]) of

* Γ = Γ_free − [Σ_i J_iᵀ A_i K_i D2]_actuated (n_act) [N·m]: the joint
  torques with the closed-form contact forces (Eq. 7 first row, Eqs. 9-15);
* the local contact forces F_i = K_i D2 (t, n) of every robot contact point [N];
* the pose (x, z, sin pitch) of every robot contact frame and the (x, z) of
  every contact point [m];
* and ∫_0^h Σ Γ² dτ [N²·m²·s], exact for the order-n polynomial (full-degree
  product, :func:`repro.scalars.polynomials.poly_mul` / ``poly_integral``).

This is the jets-of-the-generic-RNEA path of :mod:`repro.dynamics.paths`
(``"casadi"``) extended by the contact-force term Jᵀ F, which that module
does not provide (it returns Γ_free and D2 only).

Constraint rows per method (``constraints.method``):

* ``taylor`` (the paper, Eqs. 2-5) and ``taylor_model``: Bernstein
  coefficients of the Taylor polynomials on every interval (torque within
  ±Γ_max; friction μF_n ∓ F_t >= 0 and F_n >= fmin on the Bernstein control
  points of the force vector — the planar cone is polyhedral, so this is the
  sound vector-hull condition of :mod:`repro.contact.continuous`, exact cone;
  contact drift |b − target| <= ε).  ``taylor_model`` tightens the torque
  limits per interval by rigorous remainder margins in an outer loop
  (:func:`repro.bounds.certified_margin_loop`) until the final solution
  certifies;
* ``chebyshev``: the same on the interpolant at order + 1 Chebyshev nodes per
  interval (values → Bernstein by one constant matrix);
* ``grid``: the values at ``grid_samples`` uniform times (the baseline).

Rows are scaled: torques by Γ_max, forces by m·g, drift by ε.  Position limits
are variable bounds on the control points of the actuated joints, velocity
limits linear rows on the derivative control points (convex hull, §1).

Forces as decision variables (``constraints.forces = "qp_forces"``, methods
``taylor`` / ``taylor_model``): x = [control points, force variables]; the force
variables are the Bernstein coefficients / (m·g) of an order-n polynomial per interval
per contact point per local component (:func:`force_layout`); the point function takes
their Taylor coefficients instead of K; the rows gain the balance equalities
Bern(D2) + W·Bern(F) = 0 per interval, friction / unilaterality act on the force
variables directly, and the cost gains w_F ∫Σ‖F‖² dt (:func:`bernstein_gram`).  See
:mod:`repro.motion.qp_forces` for the formulation, its justification and its
verification.

Solver: :class:`Solver` builds the CasADi ``nlpsol`` (SX expansion, derivative graphs:
seconds to tens of seconds) once and reuses it for every solve of the problem
(multi-start, the ``taylor_model`` margin loop change only x0 and the bounds).
IPOPT's derivative checker (``solver.derivative_test``) runs at the start point
(``derivative_test_radius = 0``; IPOPT's own default perturbs it randomly by up to
10 m / 10 rad within the bounds) and works on the full x (fixed variables included);
:func:`derivative_entries` parses its report.  Its flags at the default tolerance are
forward-difference error (truncation (h/2)·|F''| of the rows scaled by 1/ε, rounding of
rows with large intermediate values), not derivative errors: see
``tests/motion/test_motion_solver.py``, which bounds every flagged entry.
"""

from __future__ import annotations

import math
import re
import shutil
import tempfile
import time
import weakref
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import casadi as ca
import numpy as np
import pandas as pd

from repro.bounds import bernstein
from repro.errors import InputError, SolverError
from repro.motion.problem import Family, Problem
from repro.units import GRAVITY

G = GRAVITY  # [m/s²] (repro.units)


# --------------------------------------------------------------------------- point function
def point_maps(spline, t: np.ndarray, order: int) -> tuple[np.ndarray, np.ndarray]:
    """Windows and Taylor maps of the spline at times t (the span on the right at a knot).

    Returns:
        (first control point (m,), T (m, order + 3, degree + 1)) with
        q^{(k)}(t)/k! = T[:, k] @ P[first : first + degree + 1].
    """
    t = np.asarray(t, dtype=float)
    d = spline.degree
    span = np.asarray(spline.span_index(t), dtype=int)
    M = spline.taylor_map(t, order + 2)
    idx = span[:, None] + np.arange(d + 1)[None, :]
    return span, np.take_along_axis(M, idx[:, None, :], axis=2)


def _obj(m: ca.SX, rows: list[int], factors: list[float]) -> np.ndarray:
    nq = m.size2()
    out = np.empty((len(rows), nq), dtype=object)
    for a, (k, f) in enumerate(zip(rows, factors, strict=True)):
        for j in range(nq):
            out[a, j] = m[k, j] * f
    return out


def point_function(prob: Problem, order: int, h: float, forces: str = "closed_form",
                   full_product: bool = False) -> ca.Function:
    """CasADi function of one evaluation point (see the module docstring).

    Inputs: ``P`` ((degree+1)·nq), ``T`` ((order+3)·(degree+1)), ``K``
    (2·n_pts·3, row-major (2 n_pts, 3)), ``A`` (n_pts·4, row-major (n_pts, 2, 2)).
    With ``forces = "qp_forces"`` the input ``K`` is replaced by ``F``
    ((order+1)·2 n_pts, degree-major): the Taylor coefficients (about the point,
    local time τ [s]) of the local forces (t, n) of every robot contact point [N],
    decision variables of the NLP instead of K·D2.
    Outputs (degree-major, entry k·m + r): ``gam`` ((order+1)·n_act),
    ``fl`` ((order+1)·2 n_pts) (K·D2, or ``F`` itself), ``pose`` ((order+1)·3
    n_frames), ``pts`` ((order+1)·2 n_pts), ``d2`` ((order+1)·3: the planar
    D2 = [My, Fx, Fz] [N·m, N]), ``cost`` (1).

    ``full_product`` (``qp_forces`` only): Σ J_iᵀ A_i F_i is the exact product of the
    order-n Taylor polynomial of the contact Jacobians with the force polynomial
    (degree 2n) instead of its truncation at order n, and ``gam`` has (2·order+1)·n_act
    entries: Γ_free's order-n Taylor polynomial minus that product.  The truncation
    drops J_k F_j τ^(k+j) for k + j > n, terms that grow with the force polynomial's
    high coefficients — which the optimiser controls: with the truncation it can make
    the true torques exceed the limits its rows see (measured on 2d-sit-to-stand).
    """
    if forces not in ("closed_form", "qp_forces"):
        raise InputError(f"forces: 'closed_form' or 'qp_forces', got {forces!r}")
    qp = forces == "qp_forces"
    from repro.dynamics import ContactPoint, frame_placement, generalized_contact_forces, split
    from repro.scalars.polynomials import poly_integral, poly_mul
    from repro.scalars.taylor import Jet, stack

    robot = prob.robot
    model = robot.model
    n, d, nq = order, prob.spline.degree, robot.nq
    nb, na = robot.n_base, robot.n_actuated
    npt = len(prob.points)
    frames = list(robot.contact_frames)
    Pw = ca.SX.sym("P", (d + 1) * nq)
    Tw = ca.SX.sym("T", (n + 3) * (d + 1))
    Kw = ca.SX.sym("F", (n + 1) * 2 * npt) if qp else ca.SX.sym("K", 2 * npt * 3)
    Aw = ca.SX.sym("A", npt * 4)
    Pm = ca.reshape(Pw, nq, d + 1).T
    Tm = ca.reshape(Tw, d + 1, n + 3).T
    Qc = ca.mtimes(Tm, Pm)  # (n + 3, nq)
    qj = Jet(_obj(Qc, list(range(n + 1)), [1.0] * (n + 1)))
    vj = Jet(_obj(Qc, list(range(1, n + 2)), [float(k + 1) for k in range(n + 1)]))
    aj = Jet(_obj(Qc, list(range(2, n + 3)), [float((k + 1) * (k + 2)) for k in range(n + 1)]))
    g, w = split(model, qj, vj, aj)
    wc = w.coefficients  # (n + 1, 6): D2 = [Mx, My, Mz, Fx, Fy, Fz]
    d2 = [wc[:, 1], wc[:, 3], wc[:, 5]]  # planar [My, Fx, Fz]
    if not qp:
        K = [[Kw[r * 3 + j] for j in range(3)] for r in range(2 * npt)]
    A = [[[Aw[p * 4 + a * 2 + b] for b in range(2)] for a in range(2)] for p in range(npt)]
    fl = np.empty((n + 1, npt, 2), dtype=object)
    fw = np.empty((n + 1, npt, 3), dtype=object)
    for k in range(n + 1):
        for p in range(npt):
            if qp:
                loc = [Kw[k * 2 * npt + 2 * p + c] for c in range(2)]
            else:
                loc = [sum((K[2 * p + c][j] * d2[j][k] for j in range(3)), ca.SX(0.0))
                       for c in range(2)]
            fl[k, p] = loc
            fx = A[p][0][0] * loc[0] + A[p][0][1] * loc[1]
            fz = A[p][1][0] * loc[0] + A[p][1][1] * loc[1]
            fw[k, p] = [fx, ca.SX(0.0), fz]
    pts = [ContactPoint(pt.frame, pt.local) for pt in prob.points]
    if qp and full_product:
        from repro.dynamics import contact_jacobians

        Jc = np.asarray(contact_jacobians(model, qj, pts).coefficients)  # (n+1, npt, 3, nv)
        nv = Jc.shape[-1]
        G = np.empty((2 * n + 1, nv), dtype=object)
        G[:] = ca.SX(0.0)
        for p in range(npt):
            for k in range(n + 1):
                for j in range(n + 1):
                    for v in range(nb, nv):
                        G[k + j, v] = G[k + j, v] + Jc[k, p, 0, v] * fw[j, p][0] \
                            + Jc[k, p, 2, v] * fw[j, p][2]
        gfree = np.asarray(g.coefficients)  # (n + 1, na)
        gc = np.empty((2 * n + 1, na), dtype=object)
        for k in range(2 * n + 1):
            for r in range(na):
                gc[k, r] = (gfree[k, r] if k <= n else ca.SX(0.0)) - G[k, nb + r]
    else:
        gcf = generalized_contact_forces(model, qj, pts, Jet(fw))
        gam = g - gcf[nb:]
        gc = np.asarray(gam.coefficients)  # (n + 1, na)
    poses = []
    for f in frames:
        R, pos = frame_placement(model, qj, robot.contact_frames[f].frame)
        poses.append(stack([pos[0], pos[2], R[0, 2]], axis=0))
    pose_c = np.asarray(stack(poses, axis=0).coefficients).reshape(n + 1, -1)
    from repro.dynamics import contact_point_positions

    P3 = contact_point_positions(model, qj, pts)  # (npt, 3)
    pc = np.asarray(P3.coefficients)[:, :, [0, 2]].reshape(n + 1, -1)
    # exact ∫_0^h Σ_r Γ_r(τ)² dτ of the order-n polynomials
    cost = ca.SX(0.0)
    if h > 0:
        for r in range(na):
            a = gc[:, r]
            sq = poly_mul(a, a)
            cost = cost + poly_integral(sq, 0.0, h)
    d2c = np.stack([np.asarray(x, dtype=object) for x in d2], axis=1)  # (n + 1, 3)
    f = ca.Function(
        f"motion_point_o{order}{'_qp' if qp else ''}{'_full' if full_product else ''}",
        [Pw, Tw, Kw, Aw],
        [ca.vertcat(*gc.reshape(-1)), ca.vertcat(*fl.reshape(-1)),
         ca.vertcat(*pose_c.reshape(-1)), ca.vertcat(*pc.reshape(-1)),
         ca.vertcat(*d2c.reshape(-1)), cost],
        ["P", "T", "F" if qp else "K", "A"], ["gam", "fl", "pose", "pts", "d2", "cost"])
    return f


# --------------------------------------------------------------------------- transcription
@dataclass
class PointSet:
    """Evaluation points of one mapped point function: times [s], phase, inputs."""

    times: np.ndarray
    phase: np.ndarray
    order: int
    outputs: dict[str, ca.MX] = field(default_factory=dict)


@dataclass
class Transcription:
    """The NLP: ``min f(x)`` s.t. ``lbg <= g(x) <= ubg``, ``lbx <= x <= ubx``.

    Attributes:
        x: MX symbol (n_ctrl·nq) (control points, C order); f, g: MX expressions.
        lbg, ubg: numpy bounds of g; families: constraint families; slices:
            family name -> slice of g.
        equality_rows: indices of rows with lbg == ubg.
        torque_slice: rows of the torque family; torque_layout: their shape
            (n_points_or_intervals, k, n_act) before flattening (C order).
        cost_scale: the objective is (cost + force regularisation) / cost_scale.
        functions: compiled CasADi functions (``g``, ``cost``, ``d2b``, ``jac_eq``;
            ``force_regularization`` with ``qp_forces``).
        n_params: number of control-point variables (the first entries of x);
        n_force: number of force variables (``qp_forces``; 0 for the closed form):
            Bernstein coefficients of the local forces divided by ``force_scale``
            (m·g [N]); force_index: their layout (:func:`force_layout`).
    """

    x: ca.MX
    f: ca.MX
    g: ca.MX
    lbg: np.ndarray
    ubg: np.ndarray
    families: list[Family]
    slices: dict[str, slice]
    equality_rows: np.ndarray
    torque_slice: slice | None
    torque_layout: tuple[int, ...] | None
    torque_limit: np.ndarray
    cost_scale: float
    build_time: float
    functions: dict[str, ca.Function] = field(default_factory=dict)
    n_params: int = 0
    n_force: int = 0
    force_index: np.ndarray | None = None
    force_scale: float = 1.0
    force_lbx: np.ndarray | None = None
    force_ubx: np.ndarray | None = None
    interval_K: np.ndarray | None = None

    @property
    def n_x(self) -> int:
        """Number of NLP variables (control points, then force variables)."""
        return self.n_params + self.n_force

    def force_start(self, P: np.ndarray) -> np.ndarray:
        """Force variables of the closed form of the motion P: on every interval the
        Bernstein coefficients K·Bern(D2) (K constant per interval, so this is the
        closed form's own polynomial), divided by ``force_scale``."""
        if self.n_force == 0:
            return np.zeros(0)
        xf = np.concatenate([np.asarray(P, dtype=float).reshape(-1), np.zeros(self.n_force)])
        d2b = np.asarray(self.functions["d2b"](xf))  # ((n+1)·3, N)
        N, k1, npt, _ = self.force_index.shape
        out = np.zeros(self.n_force)
        for i in range(N):
            for j in range(k1):
                fl = (self.interval_K[i] @ d2b[3 * j:3 * j + 3, i]).reshape(npt, 2)
                sel = self.force_index[i, j] >= 0
                out[self.force_index[i, j][sel]] = fl[sel] / self.force_scale
        return out

    def full_x(self, x: np.ndarray) -> np.ndarray:
        """The NLP vector from control points (n_ctrl, nq) or (n_params,) (the force
        variables from :meth:`force_start`), or a full vector (returned as is)."""
        x = np.asarray(x, dtype=float).reshape(-1)
        if x.size == self.n_x:
            return x
        if x.size != self.n_params:
            raise InputError(f"x0: expected {self.n_params} control-point entries or "
                             f"{self.n_x} NLP variables, got {x.size}")
        return np.concatenate([x, self.force_start(x)])

    def x_from(self, P: np.ndarray, forces: np.ndarray) -> np.ndarray:
        """The NLP vector of control points P and force Bernstein coefficients ``forces``
        (N, order + 1, n_pts, 2) [N] (e.g. a saved motion and its forces file)."""
        if self.n_force == 0:
            raise InputError("x_from: the forces are not NLP variables here")
        F = np.asarray(forces, dtype=float)
        if F.shape != self.force_index.shape:
            raise InputError(f"forces: expected shape {self.force_index.shape}, got {F.shape}")
        xf = np.zeros(self.n_force)
        sel = self.force_index >= 0
        xf[self.force_index[sel]] = F[sel] / self.force_scale
        return np.concatenate([np.asarray(P, dtype=float).reshape(-1), xf])

    def force_bernstein(self, x: np.ndarray) -> np.ndarray:
        """(N, order + 1, n_pts, 2) Bernstein coefficients of the local forces (t, n) [N]
        of a full NLP vector (zeros for points not in contact)."""
        if self.n_force == 0:
            raise InputError("force_bernstein: the forces are not NLP variables here "
                             "(constraints.forces = 'closed_form')")
        x = np.asarray(x, dtype=float).reshape(-1)
        xf = x[self.n_params:] * self.force_scale
        out = np.zeros(self.force_index.shape)
        sel = self.force_index >= 0
        out[sel] = xf[self.force_index[sel]]
        return out

    def equality_jacobian(self, x: np.ndarray) -> np.ndarray:
        """Dense Jacobian of the equality rows at x (rows, n_params)."""
        if "jac_eq" not in self.functions:
            ge = self.g[self.equality_rows.tolist()]
            self.functions["jac_eq"] = ca.Function("jac_eq", [self.x],
                                                   [ca.jacobian(ge, self.x)])
        return np.asarray(ca.DM(self.functions["jac_eq"](x)).full())

    def torque_bounds(self, lower_t: np.ndarray | None, upper_t: np.ndarray | None
                      ) -> tuple[np.ndarray, np.ndarray]:
        """lbg, ubg with the torque rows replaced by per-interval limits (N, n_act) [N·m]."""
        lbg, ubg = self.lbg.copy(), self.ubg.copy()
        if self.torque_slice is None:
            raise InputError("torque_bounds: the problem has no torque rows")
        N, k, na = self.torque_layout
        lim = self.torque_limit
        if upper_t is not None:
            u = np.broadcast_to((np.asarray(upper_t) / lim)[:, None, :], (N, k, na))
            ubg[self.torque_slice] = u.ravel()
        if lower_t is not None:
            lo = np.broadcast_to((np.asarray(lower_t) / lim)[:, None, :], (N, k, na))
            lbg[self.torque_slice] = lo.ravel()
        return lbg, ubg


def _kron_rows(M: np.ndarray, m: int) -> ca.DM:
    """Linear map sending degree-major coefficients (k·m + r) to Bernstein (j·m + r)."""
    return ca.DM(np.kron(M.T, np.eye(m)))


def _map_points(prob: Problem, x: ca.MX, times: np.ndarray, order: int, h: float,
                phase: np.ndarray, cache: dict, forces: ca.MX | None = None,
                full_product: bool = False) -> dict[str, ca.MX]:
    """Outputs of the point function mapped over ``times`` (columns).

    ``forces``: ((order+1)·2 n_pts, m) Taylor coefficients of the local forces at each
    point (``qp_forces``); None: the closed form K·D2 with the interval's map.
    ``full_product``: see :func:`point_function`.
    """
    mode = "closed_form" if forces is None else "qp_forces"
    key = (order, h, mode, full_product)
    if key not in cache:
        cache[key] = point_function(prob, order, h, mode, full_product)
    f = cache[key]
    sp = prob.spline
    d, nq = sp.degree, prob.nq
    first, T = point_maps(sp, times, order)
    idx = (first[:, None, None] + np.arange(d + 1)[None, :, None]) * nq \
        + np.arange(nq)[None, None, :]
    m = len(times)
    W = ca.reshape(x[idx.reshape(-1).tolist()], (d + 1) * nq, m)
    Tn = ca.DM(T.reshape(m, -1).T)
    As = np.stack([prob.phases[p].A.reshape(-1) for p in phase], axis=1)
    fm = f.map(m, "serial")
    if forces is None:
        Ks = prob.K_at(times, phase).reshape(m, -1).T
        return fm(P=W, T=Tn, K=ca.DM(Ks), A=ca.DM(As))
    return fm(P=W, T=Tn, F=forces, A=ca.DM(As))


def transcribe(prob: Problem) -> Transcription:
    """Build the CasADi NLP of a problem (see the module docstring)."""
    t_start = time.perf_counter()
    sc = prob.scenario
    cons = sc.constraints
    robot = prob.robot
    na, nq, nb = robot.n_actuated, robot.nq, robot.n_base
    n = cons["order"]
    N = prob.n_intervals
    h = prob.h
    method = cons["method"]
    npt = len(prob.points)
    frames = list(robot.contact_frames)
    mg = robot.total_mass * G
    mu = sc.physics["mu"]
    fmin = sc.physics["fmin"]
    eps = cons["drift_tolerance"]
    qp = cons["forces"] == "qp_forces"
    if qp and method not in ("taylor", "taylor_model"):
        raise InputError(
            f"constraints.forces: 'qp_forces' (force polynomials per interval) is "
            f"transcribed with the Taylor evaluators (method = 'taylor' or 'taylor_model'), "
            f"not with method = {method!r}")
    n_p = prob.n_params
    force_index = force_layout(prob, n) if qp else None
    n_force = int((force_index >= 0).sum()) if qp else 0
    x = ca.MX.sym("x", n_p + n_force)
    xp = x[:n_p]
    cache: dict = {}
    starts = prob.edges[:-1]
    Mb = bernstein.conversion_matrix(n, h)  # p = a @ Mb
    FB = FT = None
    if qp:
        # FB ((n+1)·2 n_pts, N): Bernstein coefficients [N] of the local force polynomials
        # (degree-major j·2 n_pts + 2 p + c; zero for inactive points); FT their Taylor
        # coefficients in the local time of the interval (a = p @ B, Eq. 3)
        R = (n + 1) * 2 * npt
        fi = force_index.reshape(N, R)
        rows, cols = np.nonzero(fi >= 0)
        flat = (rows * R + cols).tolist()
        var = (n_p + fi[rows, cols]).tolist()
        S = ca.DM(ca.Sparsity.triplet(N * R, n_p + n_force, flat, var), mg)
        FB = ca.reshape(ca.mtimes(S, x), R, N)
        FT = ca.mtimes(_kron_rows(bernstein.bernstein_matrix(n, h), 2 * npt), FB)
    # qp_forces with the paper's method: Jᵀ F as the exact product (degree 2n, see
    # point_function); with taylor_model the order-n truncation, whose remainder (the
    # dropped J_k F_j terms included) the rigorous margins of the loop measure
    full = qp and method == "taylor"
    iv = _map_points(prob, x, starts, n, h, prob.interval_phase, cache, forces=FT,
                     full_product=full)
    tau_max = np.asarray(robot.torque_limit, dtype=float)

    # ---- values used by the constraint families, per method
    if method in ("taylor", "taylor_model"):
        def bern(name: str, m: int) -> ca.MX:
            return ca.mtimes(_kron_rows(Mb, m), iv[name])  # ((n+1) m, N)
        src_phase = prob.interval_phase
        n_pts_eval, k_per = N, n + 1
        fl_b = FB if qp else bern("fl", 2 * npt)
        if full:
            gam_b = ca.mtimes(_kron_rows(bernstein.conversion_matrix(2 * n, h), na), iv["gam"])
            k_tau = 2 * n + 1
        else:
            gam_b, k_tau = bern("gam", na), n + 1
        pose_b, pts_b = bern("pose", 3 * len(frames)), bern("pts", 2 * npt)
        label = f"Bernstein coefficients of the order-{n} Taylor polynomials, {N} intervals"
    elif method == "chebyshev":
        from repro.bounds import ChebyshevBernstein

        cb = ChebyshevBernstein(n, prob.edges)
        nodes = cb.nodes(sc.duration)  # (N, n+1)
        # values -> Bernstein matrix: p[j] = Σ_i v[i] V[i, j]
        V = cb.from_values(np.tile(np.eye(n + 1)[None], (N, 1, 1)))[0]  # (n+1 nodes, n+1)
        ph = np.repeat(prob.interval_phase, n + 1)
        pv = _map_points(prob, x, nodes.reshape(-1), 0, 0.0, ph, cache)

        def bern(name: str, m: int) -> ca.MX:
            vals = ca.reshape(pv[name], m * (n + 1), N)  # column i: node-major (node·m + r)
            return ca.mtimes(_kron_rows(V, m), vals)
        src_phase = prob.interval_phase
        n_pts_eval, k_per = N, n + 1
        gam_b, fl_b = bern("gam", na), bern("fl", 2 * npt)
        k_tau = n + 1
        pose_b, pts_b = bern("pose", 3 * len(frames)), bern("pts", 2 * npt)
        label = (f"Bernstein coefficients of the degree-{n} Chebyshev interpolants, "
                 f"{N} intervals")
    else:  # grid
        G_n = cons["grid_samples"]
        ts = np.linspace(0.0, sc.duration, G_n)
        ph = prob.phase_at(ts)
        pv = _map_points(prob, x, ts, 0, 0.0, ph, cache)
        src_phase = ph
        n_pts_eval, k_per = G_n, 1
        k_tau = 1
        gam_b, fl_b, pose_b, pts_b = pv["gam"], pv["fl"], pv["pose"], pv["pts"]
        label = f"values at {G_n} uniform samples"

    fam: list[Family] = []
    g_parts: list[ca.MX] = []
    lb_parts: list[np.ndarray] = []
    ub_parts: list[np.ndarray] = []
    slices: dict[str, slice] = {}
    count = 0

    def add(name: str, kind: str, expr: ca.MX, lb: np.ndarray, ub: np.ndarray, unit: str,
            desc: str) -> None:
        nonlocal count
        r = int(expr.numel())
        if r == 0:
            return
        g_parts.append(ca.vec(expr))
        lb_parts.append(np.asarray(lb, dtype=float).ravel())
        ub_parts.append(np.asarray(ub, dtype=float).ravel())
        slices[name] = slice(count, count + r)
        count += r
        fam.append(Family(name, kind, r, unit, desc))

    fam.append(Family("position", "bounds", int(np.isfinite(prob.lbx[:, nb:]).sum()
                                                + np.isfinite(prob.ubx[:, nb:]).sum()),
                      "rad", "joint position limits on the control points (convex hull)"))
    fam.append(Family("boundary", "fixed", int(prob.fixed.sum()), "m, rad",
                      "control points fixed by the start/end key postures (rest: 3 each)"))
    if cons["velocity_limits"]:
        vl = np.concatenate([np.full(nb, np.inf), robot.velocity_limit])
        Av, bv = prob.spline.limit_constraints(-vl, vl, derivative=1, dim=nq)
        import scipy.sparse as sps

        Avc = sps.csc_matrix(Av)
        Adm = ca.DM(ca.Sparsity(Avc.shape[0], Avc.shape[1], Avc.indptr.tolist(),
                                Avc.indices.tolist()), Avc.data.tolist())
        add("velocity", "linear", ca.mtimes(Adm, xp), np.full(len(bv), -np.inf), bv, "rad/s",
            "joint velocity limits on the derivative's control points (convex hull)")

    torque_slice = torque_layout = None
    if cons["torque_limits"]:
        scale = ca.DM(np.tile(1.0 / tau_max, k_tau))
        expr = gam_b * ca.repmat(scale, 1, n_pts_eval)
        tlabel = (f"Bernstein coefficients of the degree-{2 * n} polynomials Taylor_{n}"
                  f"(Γ_free) − Taylor_{n}(J)ᵀ·F (exact product with the force polynomials), "
                  f"{N} intervals" if full else label)
        add("torque", "inequality", expr, -np.ones(n_pts_eval * k_tau * na),
            np.ones(n_pts_eval * k_tau * na), "N·m / Γ_max", f"|Γ| <= Γ_max on the {tlabel}")
        torque_slice = slices.get("torque")
        torque_layout = (n_pts_eval, k_tau, na)

    if cons["friction"]:
        # rows per evaluation point: active points only
        sel_t, sel_n = [], []
        for i in range(n_pts_eval):
            act = np.flatnonzero(prob.phases[src_phase[i]].active)
            for k in range(k_per):
                for p in act:
                    base = i * k_per * 2 * npt + k * 2 * npt + 2 * p
                    sel_t.append(base)
                    sel_n.append(base + 1)
        flv = ca.vec(fl_b) / mg
        Ft, Fn = flv[sel_t], flv[sel_n]
        flabel = (f"Bernstein coefficients of the order-{n} force polynomials (decision "
                  f"variables), {N} intervals" if qp else label)
        add("friction", "inequality", ca.vertcat(mu * Fn - Ft, mu * Fn + Ft),
            np.zeros(2 * len(sel_t)), np.full(2 * len(sel_t), np.inf), "N / (m g)",
            f"μ F_n ∓ F_t >= 0 (exact planar Coulomb cone) on the {flabel}")
        add("unilaterality", "inequality", Fn, np.full(len(sel_n), fmin / mg),
            np.full(len(sel_n), np.inf), "N / (m g)", f"F_n >= fmin = {fmin} N on the {flabel}")

    d2b = ca.mtimes(_kron_rows(Mb, 3), iv["d2"])  # ((n+1)·3, N) Bernstein coefficients of D2
    if qp:
        # Newton-Euler balance of the base, Eq. 9's constraint Σ_i wrench(F_i) + D2 = 0,
        # on the order-n polynomials of every interval: Bernstein coefficients of D2 plus
        # W (the wrench of the forces at the contact targets) times those of the forces
        parts = []
        for ph_ in prob.phases:
            ints = ph_.intervals.tolist()
            if not ints:
                continue
            Wk = ca.DM(np.kron(np.eye(n + 1), ph_.W))
            parts.append(ca.vec((ca.mtimes(Wk, FB[:, ints]) + d2b[:, ints]) / mg))
        e = ca.vertcat(*parts)
        z = np.zeros(int(e.numel()))
        add("balance", "equality", e, z, z, "N / (m g), N·m / (m g)",
            f"D2 + Σ wrench(F) = 0 on the {n + 1} Bernstein (equivalently Taylor) "
            f"coefficients of the order-{n} polynomials of every interval")

    mode = cons["contact"]
    coords = cons["contact_coordinates"]
    if mode != "none":
        # per contact, per phase where active: rows of pose / pts outputs and targets
        def contact_rows(cd, coord_mode):
            """(row offsets within one point's block, targets, scale) for a contact."""
            if coord_mode == "pose" and cd.flat:
                fi = frames.index(cd.frame)
                offs = [3 * fi + c for c in range(3)]
                tgt = cd.pose_target
                sc_ = np.array([eps, eps, eps / cd.half_length])
                return "pose", offs, tgt, sc_
            offs, tgt = [], []
            for j, pi in enumerate(cd.point_index):
                offs += [2 * pi, 2 * pi + 1]
                tgt += [cd.targets[j, 0], cd.targets[j, 2]]
            return "pts", offs, np.array(tgt), np.full(len(offs), eps)

        if mode in ("bernstein", "eq6"):
            m_pose, m_pts = 3 * len(frames), 2 * npt
            sel = {"pose": [], "pts": []}
            tg = {"pose": [], "pts": []}
            scl = {"pose": [], "pts": []}
            zero_k = {"pose": [], "pts": []}
            ne, kk, phs = (n_pts_eval, k_per, src_phase) if mode == "bernstein" else \
                (N, n + 1, prob.interval_phase)
            for i in range(ne):
                ph_ = prob.phases[phs[i]]
                for ck in ph_.contacts:
                    cd = prob.contacts[ck]
                    which, offs, tgt, sc_ = contact_rows(cd, coords)
                    mm = m_pose if which == "pose" else m_pts
                    for k in range(kk):
                        for o, tv, s in zip(offs, tgt, sc_, strict=True):
                            sel[which].append(i * kk * mm + k * mm + o)
                            tg[which].append(tv)
                            scl[which].append(s)
                            zero_k[which].append(k)
            for which in ("pose", "pts"):
                if not sel[which]:
                    continue
                s = np.array(scl[which])
                tv = np.array(tg[which])
                if mode == "bernstein":
                    src = pose_b if which == "pose" else pts_b
                    e = (ca.vec(src)[sel[which]] - ca.DM(tv)) / ca.DM(s)
                    add(f"contact_{which}", "inequality", e, -np.ones(len(s)), np.ones(len(s)),
                        "m / ε", f"|contact {which} − target| <= ε = {eps} m on the {label}")
                else:  # eq6: Taylor coefficients of the interval function
                    src = iv[which]
                    k = np.array(zero_k[which])
                    tgt = np.where(k == 0, tv, 0.0)
                    e = (ca.vec(src)[sel[which]] - ca.DM(tgt)) / ca.DM(s)
                    z = np.zeros(len(s))
                    add(f"contact_{which}", "equality", e, z, z, "m / ε",
                        f"Eq. 6 literally: a_0 = target, a_k = 0 (k = 1..{n}) on every "
                        f"interval")
        elif mode == "edges":
            ph_e = prob.phase_at(prob.edges)
            pe = _map_points(prob, x, prob.edges, 0, 0.0, ph_e, cache)
            m_pose, m_pts = 3 * len(frames), 2 * npt
            sel = {"pose": [], "pts": []}
            tg = {"pose": [], "pts": []}
            scl = {"pose": [], "pts": []}
            for e_i, te in enumerate(prob.edges):
                for ph_ in prob.phases:
                    if not (ph_.start - 1e-12 <= te <= ph_.end + 1e-12):
                        continue
                    for ck in ph_.contacts:
                        cd = prob.contacts[ck]
                        which, offs, tgt, sc_ = contact_rows(cd, coords)
                        mm = m_pose if which == "pose" else m_pts
                        for o, tv, s in zip(offs, tgt, sc_, strict=True):
                            r = e_i * mm + o
                            if r in sel[which]:
                                continue  # a contact active on both sides of a switch
                            sel[which].append(r)
                            tg[which].append(tv)
                            scl[which].append(s)
            for which in ("pose", "pts"):
                if not sel[which]:
                    continue
                s = np.array(scl[which])
                tv = np.array(tg[which])
                e = (ca.vec(pe[which])[sel[which]] - ca.DM(tv)) / ca.DM(s)
                z = np.zeros(len(s))
                add(f"contact_{which}", "equality", e, z, z, "m / ε",
                    "contact coordinate = target at every interval edge of its phases")

    # ---- cost
    kind = sc.cost["kind"]
    if kind == "torque":
        cost = ca.sum2(iv["cost"])
        cost_scale = (mg * 1.0) ** 2 * sc.duration
    else:
        Gm = prob.spline.gram(2)
        Pm = ca.reshape(xp, nq, prob.spline.n_ctrl).T  # (n_ctrl, nq)
        cost = ca.sum2(ca.sum1(Pm * ca.mtimes(ca.DM(Gm), Pm)))
        cost_scale = sc.duration
    reg = ca.MX(0.0)
    w_f = float(cons["force_regularization"])
    if qp and w_f > 0:
        # w_F Σ_i ∫_0^h Σ_p ‖F_p(τ)‖² dτ, exact: the Gram matrix of the Bernstein basis
        Gk = ca.DM(np.kron(bernstein_gram(n, h), np.eye(2 * npt)))
        reg = w_f * ca.sum1(ca.sum2(FB * ca.mtimes(Gk, FB)))
    g = ca.vertcat(*g_parts) if g_parts else ca.MX(0, 1)
    lbg = np.concatenate(lb_parts) if lb_parts else np.zeros(0)
    ubg = np.concatenate(ub_parts) if ub_parts else np.zeros(0)
    eq = np.flatnonzero(lbg == ubg)
    tr = Transcription(x, (cost + reg) / cost_scale, g, lbg, ubg, fam, slices, eq,
                       torque_slice, torque_layout, tau_max, cost_scale,
                       time.perf_counter() - t_start, n_params=n_p, n_force=n_force,
                       force_index=force_index, force_scale=mg)
    tr.functions["cost"] = ca.Function("cost", [x], [cost])
    tr.functions["g"] = ca.Function("g", [x], [g])
    tr.functions["d2b"] = ca.Function("d2b", [x], [d2b])
    if qp:
        tr.functions["force_regularization"] = ca.Function("force_regularization", [x], [reg])
        tr.force_lbx = np.full(n_force, -np.inf)
        tr.force_ubx = np.full(n_force, np.inf)
        tr.interval_K = prob.interval_K
    return tr


def force_layout(prob: Problem, order: int) -> np.ndarray:
    """Indices of the force variables: (N, order + 1, n_pts, 2) into the force block of
    x (interval-major, then Bernstein index, point, component (t, n)); -1 where the point
    is not in contact during the interval."""
    N, npt = prob.n_intervals, len(prob.points)
    idx = np.full((N, order + 1, npt, 2), -1, dtype=int)
    k = 0
    for i in range(N):
        act = np.flatnonzero(prob.phases[prob.interval_phase[i]].active)
        for j in range(order + 1):
            for p in act:
                idx[i, j, p] = (k, k + 1)
                k += 2
    return idx


def bernstein_gram(order: int, h: float) -> np.ndarray:
    """∫_0^h b_i(τ) b_j(τ) dτ of the degree-n Bernstein basis on [0, h] [s]:
    h·C(n, i)·C(n, j) / ((2n + 1)·C(2n, i + j))."""
    n = int(order)
    i = np.arange(n + 1)
    Cn = np.array([math.comb(n, k) for k in i], dtype=float)
    C2 = np.array([[math.comb(2 * n, a + b) for b in i] for a in i], dtype=float)
    return h * np.outer(Cn, Cn) / ((2 * n + 1) * C2)


# --------------------------------------------------------------------------- solve
@dataclass
class Solution:
    """Outcome of one IPOPT solve.

    Attributes:
        status: IPOPT return status (e.g. "Solve_Succeeded", "Infeasible_Problem_Detected").
        success: IPOPT reported success (Solve_Succeeded or Solved_To_Acceptable_Level).
        P: control points (n_ctrl, nq) of the last iterate [m, rad].
        cost: unscaled cost (∫ΣΓ² dt [N²·m²·s] or ∫Σq̈² dt).
        iterations: IPOPT iterations; solve_time: wall time of the solver call [s]
            (IPOPT's own time plus CasADi's overhead in the call, ``extras["t_setup"]``
            = wall time of the call − IPOPT's wall time;
            building the solver — SX expansion, derivative graphs — is not included:
            ``extras["t_construct"]``, 0 when the :class:`Solver`'s nlpsol was reused,
            ``extras["solver_reused"]``);
        t_function: time in function evaluations [s] (IPOPT's timing statistics, user
            CPU time: f, g, their derivatives and the Hessian); t_linear_algebra: the rest
            of IPOPT's own CPU time (the KKT factorisations and solves with MUMPS, and
            IPOPT's bookkeeping) [s] (their wall-clock counterparts are in
            ``extras["timing"]``, keys ``*_wall``);
        max_violation: scaled max bound violation of g at the solution, per family.
        log: path of the IPOPT log file; derivative_check: parsed derivative-checker
            report (None if not run): ``ran``, ``errors`` (IPOPT's count of flagged
            entries), ``no_errors_message`` and, with ``derivative_test_print_all``,
            ``entries`` (:func:`derivative_entries`).
    """

    status: str
    success: bool
    P: np.ndarray
    cost: float
    iterations: int
    solve_time: float
    t_function: float
    t_linear_algebra: float
    max_violation: dict[str, float]
    log: str
    derivative_check: dict | None = None
    multistart_costs: list[float] = field(default_factory=list)
    rounds: Any = None
    extras: dict = field(default_factory=dict)


_DERIV_LINE = re.compile(
    r"^([* ])\s+(?:(\d+)-th )?(grad_f|jac_g|obj_hess|constr_hess)\s*\[\s*(\d+)(?:,\s*(\d+))?\]"
    r"\s*=\s*(\S+)\s*v?\s*~\s*(\S+)\s+\[\s*(\S+)\]", re.M)


def derivative_entries(text: str) -> pd.DataFrame:
    """The entries printed by IPOPT's derivative checker, one row each.

    IPOPT (3.14) prints ``grad_f[j]``, ``jac_g [i, j]``, ``obj_hess[j, k]`` and
    ``<i>-th constr_hess[j, k]`` lines: the derivative from the NLP (``exact``),
    its forward-difference estimate ``approx`` = (F(x + h_j e_j) − F(x)) / h_j with
    h_j = ``derivative_test_perturbation``·max(1, |x_j|) (for the Hessians, 1.5× the
    difference of gradients, λ_i or the objective factor set to 1.5) and
    ``rel_error`` = |approx − exact| / max(|approx|, derivative_test_tol); a line is
    flagged (``*``) when rel_error >= derivative_test_tol.  Every entry appears only
    with ``derivative_test_print_all``, else only the flagged ones.  Indices are
    those of the full NLP vector x (the fixed control points included: the checker
    works on the user's problem, before ``fixed_variable_treatment`` removes them)
    and of g.

    Returns:
        DataFrame with columns kind, constraint (for constr_hess, else -1), row
        (g row for jac_g, -1 for grad_f / obj_hess; first Hessian index otherwise),
        col (variable index), exact, approx, rel_error, flagged.
    """
    recs = []
    for m in _DERIV_LINE.finditer(text):
        flag, icon, kind, i, j, ex, ap, rel = m.groups()
        if kind == "grad_f":
            row, col = -1, int(i)
        else:
            row, col = int(i), int(j)
        recs.append((kind, -1 if icon is None else int(icon), row, col, float(ex), float(ap),
                     float(rel), flag == "*"))
    return pd.DataFrame(recs, columns=["kind", "constraint", "row", "col", "exact", "approx",
                                       "rel_error", "flagged"])


def _parse_derivative_check(text: str, print_all: bool = False) -> dict:
    m = re.search(r"Derivative checker detected (\d+) error", text)
    ok = "No errors detected by derivative checker" in text
    errors = int(m.group(1)) if m else (0 if ok else -1)
    out = {"ran": ("Starting derivative checker" in text), "errors": errors,
           "no_errors_message": ok}
    if print_all:
        out["entries"] = derivative_entries(text)
    return out


def _parse_timing(text: str) -> dict[str, float]:
    """IPOPT's timing statistics: ``key`` = user CPU time [s] (the first number IPOPT
    prints; with 2 threads it can exceed the wall time), ``key_sys`` and ``key_wall``
    [s] (IPOPT >= 3.14 prints ``cpu (sys: s wall: w)``)."""
    out = {}
    for key, lab in (("function_evaluations", r"Function Evaluations"),
                     ("linear_system_factorization", r"LinearSystemFactorization"),
                     ("linear_system_backsolve", r"LinearSystemBackSolve"),
                     ("overall", r"OverallAlgorithm")):
        m = re.search(lab + r"\.*:\s+([\d.]+)(?:\s+\(sys:\s+([\d.]+)\s+wall:\s+([\d.]+)\))?",
                      text)
        if m:
            out[key] = float(m.group(1))
            if m.group(3) is not None:
                out[key + "_sys"] = float(m.group(2))
                out[key + "_wall"] = float(m.group(3))
    return out


class Solver:
    """An IPOPT solver built once for a transcription (re-solved with new bounds).

    The CasADi ``nlpsol`` is built on the first :meth:`solve` and reused by every later
    one (``Solution.extras["t_construct"]`` is 0 and ``["solver_reused"]`` True for
    them); each solve's IPOPT log is ``log_dir/ipopt_NN.log``.  On 2d-flexing with
    ``taylor_model`` (2 solves) this halves the construction time (measured: quick
    9.6 s -> 4.8 s, full 45.5 s -> 25.8 s; same iterates).

    Args:
        prob: the problem; log_dir: where IPOPT logs go (default: a temp dir);
        show_progress: print IPOPT's iteration table (iterations, objective,
            constraint violation) to the console.
        overrides: solver options overriding the scenario's (same keys).
    """

    def __init__(self, prob: Problem, log_dir: str | Path | None = None,
                 show_progress: bool = False, **overrides: Any):
        self.prob = prob
        self.opts = {**prob.scenario.solver, **overrides}
        self.log_dir = Path(log_dir) if log_dir is not None else Path(tempfile.mkdtemp(
            prefix="repro_ipopt_"))
        self.log_dir.mkdir(parents=True, exist_ok=True)
        self.show_progress = show_progress
        self.count = 0
        tr = prob.nlp
        self.nlp = {"x": tr.x, "f": tr.f, "g": tr.g}
        self._nlpsol: ca.Function | None = None
        self._journal: Path | None = None
        self.t_construct = 0.0

    def _solver(self) -> tuple[ca.Function, float]:
        """The CasADi nlpsol, built on first use and reused by every later solve.

        Only the numeric inputs (x0, lbx, ubx, lbg, ubg) change between the solves
        of one problem (multi-start, the ``taylor_model`` margin loop), never the
        expression graph, so the SX expansion and the derivative graphs are built
        once.  IPOPT writes every solve of the instance to one journal file
        (appending); :meth:`solve` cuts each solve's part into its own log.

        Returns:
            (nlpsol, construction time of this call [s], 0 when reused).
        """
        if self._nlpsol is not None:
            return self._nlpsol, 0.0
        tc = time.perf_counter()
        jdir = Path(tempfile.mkdtemp(prefix="repro_ipopt_journal_"))
        self._journal = jdir / "journal.log"
        self._nlpsol = self._build(self._journal)
        weakref.finalize(self, shutil.rmtree, jdir, True)
        self.t_construct = time.perf_counter() - tc
        return self._nlpsol, self.t_construct

    def _build(self, log: Path) -> ca.Function:
        o = self.opts
        ip = {
            "linear_solver": o["linear_solver"], "max_iter": int(o["max_iter"]),
            "tol": float(o["tol"]), "acceptable_tol": float(o["acceptable_tol"]),
            "hessian_approximation": o["hessian"], "print_level": int(o["print_level"])
            if self.show_progress else 0,
            "output_file": str(log), "file_print_level": 5,
            "print_timing_statistics": "yes", "nlp_scaling_method": "gradient-based",
            "fixed_variable_treatment": "make_parameter", "sb": "yes",
            "mu_strategy": "adaptive",
        }
        if o["derivative_test"] != "none":
            ip["derivative_test"] = o["derivative_test"]
            ip["derivative_test_print_all"] = "yes" if o["derivative_test_print_all"] else "no"
            ip["derivative_test_tol"] = float(o["derivative_test_tol"])
            ip["derivative_test_perturbation"] = float(o["derivative_test_perturbation"])
            ip["point_perturbation_radius"] = float(o["derivative_test_radius"])
        return ca.nlpsol("motion", "ipopt", self.nlp,
                         {"ipopt": ip, "print_time": False, "error_on_fail": False,
                          "expand": bool(o.get("expand", True))})

    def solve(self, x0: np.ndarray | None = None, lbg: np.ndarray | None = None,
              ubg: np.ndarray | None = None) -> Solution:
        """One IPOPT run from x0 (default: the problem's initial guess).

        Args:
            x0: control points (n_ctrl, nq) or (n_params,) — with ``qp_forces`` the force
                variables start at the closed form of that motion
                (:meth:`Transcription.force_start`) — or a full NLP vector.
            lbg, ubg: bounds of g (default: the transcription's).
        """
        prob, tr = self.prob, self.prob.nlp
        x0 = tr.full_x(prob.x0 if x0 is None else x0)
        lbg = tr.lbg if lbg is None else lbg
        ubg = tr.ubg if ubg is None else ubg
        self.count += 1
        log = self.log_dir / f"ipopt_{self.count:02d}.log"
        solver, t_construct = self._solver()
        offset = self._journal.stat().st_size if self._journal.exists() else 0
        lbx, ubx = x_bounds(prob)
        x0 = np.clip(x0, lbx, ubx)
        t0 = time.perf_counter()
        res = solver(x0=x0, lbx=lbx, ubx=ubx, lbg=lbg, ubg=ubg)
        wall = time.perf_counter() - t0
        if self._journal.exists():
            with open(self._journal, "rb") as fh:
                fh.seek(offset)
                log.write_bytes(fh.read())
        st = solver.stats()
        xs = np.asarray(res["x"]).ravel()
        status = str(st.get("return_status", "unknown"))
        success = bool(st.get("success", False)) or status in ("Solve_Succeeded",
                                                               "Solved_To_Acceptable_Level")
        t_fun = sum(float(v) for k, v in st.items()
                    if k.startswith("t_wall_nlp_") and isinstance(v, (int, float)))
        text = log.read_text() if log.exists() else ""
        timing = _parse_timing(text)
        if "function_evaluations" in timing:
            t_fun = timing["function_evaluations"]
        g = np.asarray(res["g"]).ravel()
        viol = {}
        for name, sl in tr.slices.items():
            v = np.maximum(g[sl] - ubg[sl], lbg[sl] - g[sl])
            viol[name] = float(np.max(v)) if v.size else 0.0
        cost = float(tr.functions["cost"](xs))
        dc = (_parse_derivative_check(text, bool(self.opts["derivative_test_print_all"]))
              if self.opts["derivative_test"] != "none" else None)
        t_ipopt = timing.get("overall", wall)
        # outside IPOPT's algorithm: wall time of the call minus IPOPT's own *wall* time
        # (its CPU time would count the waits of a shared machine as "setup")
        extras = {"timing": timing,
                  "t_setup": max(wall - timing.get("overall_wall", t_ipopt), 0.0),
                  "t_construct": t_construct, "solver_reused": t_construct == 0.0,
                  "x": xs, "x0": x0}
        if tr.n_force:
            extras["forces"] = tr.force_bernstein(xs)
            extras["force_regularization"] = float(tr.functions["force_regularization"](xs))
        return Solution(status, success, xs[:tr.n_params].reshape(prob.spline.n_ctrl, prob.nq),
                        cost, int(st.get("iter_count", -1)), wall, t_fun,
                        max(t_ipopt - t_fun, 0.0), viol, str(log), dc, extras=extras)


def x_bounds(prob: Problem) -> tuple[np.ndarray, np.ndarray]:
    """Bounds (lbx, ubx) of the full NLP vector: the control points' (joint position
    limits, boundary postures), then the force variables' (``qp_forces``)."""
    tr = prob.nlp
    lbx, ubx = prob.lbx.reshape(-1), prob.ubx.reshape(-1)
    if tr.n_force:
        lbx = np.concatenate([lbx, tr.force_lbx])
        ubx = np.concatenate([ubx, tr.force_ubx])
    return lbx, ubx


def solve(prob: Problem, log_dir: str | Path | None = None, show_progress: bool = False,
          seed: int = 0, **overrides: Any) -> Solution:
    """Solve a problem with its scenario's method (``taylor_model``: the margin loop).

    Multi-start (``solver.multistart = k > 0``, not with ``taylor_model``): k further
    solves from the initial guess with seeded Gaussian noise
    (``numpy.random.default_rng(seed)``, σ = ``multistart_scale`` [m, rad]) added to
    its free control points (with ``qp_forces`` the forces start at the closed form of
    each perturbed motion); the one built solver is reused.  The best successful solve
    is returned; ``multistart_costs`` lists every start's cost (the unperturbed start
    first; NaN for a failed start) and ``extras["multistart"]`` records the seed, σ,
    per start its distance from the initial guess, status, iterations and cost, and the
    spread (max − min) and standard deviation of the successful costs; the returned
    ``solve_time`` and ``extras["t_construct"]`` are those of all starts together.
    """
    s = Solver(prob, log_dir, show_progress, **overrides)
    method = prob.scenario.constraints["method"]
    if method == "taylor_model":
        sol = _margin_loop(prob, s)
    else:
        sol = s.solve()
    k = int(s.opts["multistart"])
    if k > 0 and method != "taylor_model":
        rng = np.random.default_rng(seed)
        scale = float(s.opts["multistart_scale"])
        sols = [sol]
        starts = [prob.x0.reshape(-1).copy()]
        free = ~prob.fixed.reshape(-1)
        for _ in range(k):
            x0 = prob.x0.reshape(-1).copy()
            x0[free] += rng.normal(0.0, scale, int(free.sum()))
            starts.append(x0)
            sols.append(s.solve(x0))
        costs = [si.cost if si.success else math.nan for si in sols]
        ok = [c for c in costs if not math.isnan(c)]
        okw = [i for i, si in enumerate(sols) if si.success]
        best = min(okw, key=lambda i: sols[i].cost) if okw else 0
        x_ref = prob.x0.reshape(-1)
        record = {
            "seed": int(seed), "scale": scale, "starts": len(sols), "best": int(best),
            "runs": [{"start": i, "distance": float(np.linalg.norm(st - x_ref)),
                      "status": si.status, "success": bool(si.success),
                      "iterations": int(si.iterations), "cost": float(si.cost)}
                     for i, (st, si) in enumerate(zip(starts, sols, strict=True))],
            "cost_spread": float(max(ok) - min(ok)) if ok else math.nan,
            "cost_std": float(np.std(ok)) if ok else math.nan,
            "successful": len(ok)}
        out = sols[best]
        out.multistart_costs = costs
        out.extras["multistart"] = record
        out.extras["multistart_starts"] = np.array(starts)
        out.solve_time = float(sum(si.solve_time for si in sols))
        out.extras["t_construct"] = float(sum(si.extras.get("t_construct", 0.0)
                                              for si in sols))
        sol = out
    return sol


def _margin_loop(prob: Problem, s: Solver) -> Solution:
    """taylor_model: Taylor-Bernstein torque rows with per-interval limits tightened by
    rigorous remainder margins, re-solved until the final solution certifies."""
    from repro.bounds import certified_margin_loop
    from repro.trajectory import from_solution
    from repro.verification.verify import torque_function

    tr = prob.nlp
    cons = prob.scenario.constraints
    tau = tr.torque_limit
    sols: list[Solution] = []

    def solve_fn(lower_t, upper_t, previous):
        lbg, ubg = tr.torque_bounds(lower_t, upper_t)
        x0 = None if previous is None else previous.extras.get("x", previous.P)
        sol = s.solve(x0, lbg, ubg)
        sols.append(sol)
        if not sol.success:
            raise SolverError("taylor_model: IPOPT failed inside the margin loop",
                              sol.status)
        return sol

    def quantity(sol):
        traj = from_solution(prob, sol.P)
        if tr.n_force:
            from repro.motion import qp_forces

            return qp_forces.QPTorqueFunction(traj, qp_forces.from_solution(prob, sol))
        return torque_function(traj)

    try:
        res = certified_margin_loop(
            solve_fn, quantity, prob.edges, -tau, tau, order=cons["order"],
            dim=prob.robot.n_actuated, max_rounds=cons["margin_rounds"],
            inflate=cons["margin_inflate"], certify_order=cons["certify_order"],
            certify_max_depth=cons["certify_max_depth"])
    except SolverError:
        last = sols[-1]
        last.extras["margin_loop"] = "solver_failed"
        last.rounds = len(sols)
        return last
    rounds = res.rounds
    status = res.status
    if status != "certified" and sols and sols[-1].success:
        # fallback: the rigorous remainder margins leave no room (interval over-estimation
        # of the whole-body dynamics); tighten instead by the certificate's proved
        # excess (plus 1e-3 of the limit) where a (interval, joint) is not proved and
        # re-solve.  Not a bound by itself: the final certificate decides.
        from repro.bounds import certificate_summary, certify

        lower_t = np.tile(-tau, (prob.n_intervals, 1))
        upper_t = np.tile(tau, (prob.n_intervals, 1))
        extra = []
        cert = res.certificate
        for r in range(cons["margin_rounds"]):
            bad = cert[cert["verdict"] != "proved"]
            for row in bad.itertuples():
                d = cons["margin_inflate"] * max(row.worst_excess, 0.0) + 1e-3 * tau[row.dim]
                if row.worst_value >= 0:
                    upper_t[row.interval, row.dim] -= d
                else:
                    lower_t[row.interval, row.dim] += d
            try:
                sol_r = solve_fn(lower_t, upper_t, sols[-1])
            except SolverError:
                status = "solver_failed"
                break
            cert = certify(quantity(sol_r), prob.edges, -tau, tau,
                           order=cons["certify_order"], max_depth=cons["certify_max_depth"])
            summ = certificate_summary(cert)
            extra.append({"round": len(rounds) + r, "fallback": "excess", **{
                k: summ[k] for k in ("proved", "violated", "undecided")},
                "max_excess": summ["max_excess"]})
            if summ["status"] == "proved":
                status = "certified"
                break
            status = "not_certified"
        import pandas as pd

        rounds = pd.concat([rounds.assign(fallback="remainder"), pd.DataFrame(extra)],
                           ignore_index=True)
        res.solution = sols[-1]
    sol = res.solution if res.solution is not None else sols[-1]
    sol.rounds = rounds
    sol.extras["margin_loop"] = status
    sol.extras["margin_max"] = float(max(res.margin_hi.max(), -res.margin_lo.min()))
    sol.extras["solves"] = len(sols)
    sol.iterations = int(sum(x.iterations for x in sols))
    sol.solve_time = float(sum(x.solve_time for x in sols))
    sol.t_function = float(sum(x.t_function for x in sols))
    sol.t_linear_algebra = float(sum(x.t_linear_algebra for x in sols))
    sol.extras["t_setup"] = float(sum(x.extras.get("t_setup", 0.0) for x in sols))
    sol.extras["t_construct"] = float(sum(x.extras.get("t_construct", 0.0) for x in sols))
    if status != "certified":
        sol.success = False
        sol.status = f"{sol.status}; margin loop {status}"
    return sol


__all__ = ["PointSet", "Solution", "Solver", "Transcription", "bernstein_gram",
           "derivative_entries", "force_layout", "point_function", "point_maps", "solve",
           "transcribe", "x_bounds"]
