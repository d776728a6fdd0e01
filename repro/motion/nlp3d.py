"""The 3D NLP: rows, sparse Jacobian, Gauss–Newton Hessian, IPOPT, exchange method.

:class:`Transcription3D` turns a :class:`repro.motion.problem3d.Problem3D` into
IPOPT's NLP over the free control points x (the B-spline control points not
fixed by the boundary postures):

    min_x  ∫₀ᵀ ‖Γ(t)‖² dt / c_ref        s.t.  lbg <= g(x) <= ubg,  lbx <= x <= ubx

with one *ranged* row per quantity (two-sided limits are one row, not two),
all rows scaled to O(1):

============ ============================================ ===================
family       row                                          scale, bounds
============ ============================================ ===================
velocity     derivative control points of every joint     1/q̇_max, ±1
             (convex hull, component 1; linear)
torque       Bernstein coefficient m of Γ_j on interval i 1/Γ_max,j, ±1
             (grid: Γ_j at the interval's n + 1 nodes)
force        inscribed-pyramid friction and F_n >= fmin   1/(m g), [lb, ∞)
             on the Bernstein coefficients of D2 (Eq. 8)
drift        Bernstein coefficients of the contact's      1/1 mm, ±ε/1 mm
             minimal coordinates (active contacts only)
collision    Bernstein coefficients of sphere-pair        1/1 cm, [margin, ∞)
             distances (the exchange method's active set)
============ ============================================ ===================

Derivatives: every polynomial evaluator returns dense per-interval Jacobian
blocks over the degree + 1 control points of the interval's window; the
Bernstein (or node) transform is per interval and per output, so each
family's Jacobian has a *structural* pattern fixed at build time (never the
pattern of computed values: scipy drops computed zeros, IPOPT needs a fixed
structure).  Values are gathered into the fixed CSC pattern by one index array.

Cost ∫‖Γ‖² is exact per interval for the polynomial (Gram matrix
H_i[k, l] = h_i^{k+l+1}/(k+l+1) of the power basis); c_ref is its value at
the initial guess.  Hessian (``solver.hessian``): ``"gauss-newton"`` (default
for 3D) gives IPOPT 2 J_Γᵀ H J_Γ / c_ref + λ I — the Gauss–Newton Hessian of
the cost, damped by λ = ``solver.gauss_newton_damping`` (its eigenvalues span
1e-7..30 at the flexing guess: undamped, IPOPT takes steps of 100 rad), no
constraint curvature (second derivatives of the whole-body dynamics are not
available from Pinocchio on the composite base).  The damping changes the
steps, not the problem (IPOPT's optimality conditions use exact gradients);
``"limited-memory"``
is IPOPT's L-BFGS.  ``"exact"`` is refused.

Exchange method (``constraints.collision = "exchange"``): the collision rows
start with the (interval, pair) whose smallest Bernstein coefficient at the
initial guess is below ``collision_activation`` [m]; after each solve every
pair on every interval is evaluated, rows below the activation distance join
the set, and the problem is re-solved (warm start) while a row outside the
set is violated, at most ``collision_rounds`` solves.  ``"all"`` imposes
every row from the start.
"""

from __future__ import annotations

import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import casadi as ca
import numpy as np

from repro.bounds.bernstein import conversion_matrix
from repro.errors import ScenarioError, SolverError
from repro.motion.nlp import Solution, _parse_timing
from repro.motion.problem3d import Problem3D
from repro.motion.rows3d import force_rows
from repro.units import GRAVITY

G = GRAVITY  # [m/s²] (repro.units)
DRIFT_UNIT = 1e-3  #: [m] scale of the drift rows
DISTANCE_UNIT = 1e-2  #: [m] scale of the collision rows


def chebyshev_nodes(order: int) -> np.ndarray:
    """The n + 1 Chebyshev nodes in [0, 1] used by the Chebyshev evaluators."""
    j = np.arange(order + 1)
    return 0.5 * (1.0 - np.cos((2 * j + 1) * np.pi / (2 * (order + 1))))


def row_transform(edges: np.ndarray, order: int, method: str) -> np.ndarray:
    """(N, n + 1, n + 1) T with rows[i, m] = Σ_k a[i, k] T[i, k, m] for power
    coefficients a: Bernstein coefficients (Eq. 4) or, for ``grid``, the values at
    the interval's Chebyshev nodes."""
    h = np.diff(edges)
    if method == "grid":
        s = chebyshev_nodes(order)
        return (h[:, None, None] * s[None, None, :]) ** np.arange(order + 1)[None, :, None]
    return conversion_matrix(order, h)


@dataclass
class _Family:
    name: str
    unit: str
    rows: int
    description: str


class Transcription3D:
    """Rows, bounds, sparse Jacobian and Gauss–Newton Hessian of a 3D problem.

    Args:
        prob: the problem.
        collision_active: (N, n_pairs) bool, the (interval, pair) collision rows
            imposed (None: none; the solver's exchange method manages it).
        torque_bounds: optional (lower, upper) (N, n_act) per-interval torque limits
            [N·m] replacing ±Γ_max (the taylor_model margin loop).
        drift_tolerance: ε [m] overriding the scenario's (continuation stages).

    Attributes:
        families: list of row families (name, unit, rows, description);
        slices: family -> slice of g; lbg, ubg: scaled bounds; nx, ng, nnz.
    """

    def __init__(self, prob: Problem3D, collision_active: np.ndarray | None = None,
                 torque_bounds: tuple[np.ndarray, np.ndarray] | None = None,
                 drift_tolerance: float | None = None):
        self.prob = prob
        sc = prob.scenario
        cons = sc.constraints
        robot = prob.robot
        self.method = cons["method"]
        self.N, self.n1 = prob.n_intervals, prob.order + 1
        self.nq, self.d1 = robot.nq, prob.spline.degree + 1
        self.n_act = robot.n_actuated
        self.T = row_transform(prob.edges, prob.order, self.method)
        self.free = ~prob.fixed.reshape(-1)
        self.nx = int(self.free.sum())
        self.col_map = np.full(prob.n_params, -1)
        self.col_map[self.free] = np.arange(self.nx)
        self.first = np.asarray(prob.torque.first_ctrl)
        h = np.diff(prob.edges)
        kk = np.arange(self.n1)
        self.H = h[:, None, None] ** (kk[:, None] + kk[None, :] + 1) / (
            kk[:, None] + kk[None, :] + 1)
        self.tau = np.asarray(robot.torque_limit, dtype=float)
        self.weight = robot.total_mass * G
        self.families: list[_Family] = []
        self.slices: dict[str, slice] = {}
        lb, ub = [], []
        ents: list[tuple[str, np.ndarray, np.ndarray, np.ndarray]] = []  # family, keep, row, col
        r0 = 0

        def add(name, unit, n, lo, hi, desc):
            nonlocal r0
            self.families.append(_Family(name, unit, n, desc))
            self.slices[name] = slice(r0, r0 + n)
            lb.append(np.broadcast_to(lo, (n,)).astype(float))
            ub.append(np.broadcast_to(hi, (n,)).astype(float))
            r0 += n

        # ---- velocity (linear, constant Jacobian)
        nb = robot.n_base
        self.vel = None
        if cons["velocity_limits"]:
            D = prob.spline.derivative_matrix(1).tocoo()
            vmax = np.asarray(robot.velocity_limit, dtype=float)
            nj = robot.nq - nb
            nrow = (prob.spline.n_ctrl - 1) * nj
            rr = (D.row[:, None] * nj + np.arange(nj)[None, :]).ravel()
            cc = (D.col[:, None] * self.nq + nb + np.arange(nj)[None, :]).ravel()
            vv = (D.data[:, None] / vmax[None, :]).ravel()
            self.vel = (rr, cc, vv, nrow)
            add("velocity", "rad/s", nrow, -1.0, 1.0,
                "derivative control points of every joint (convex hull) / q̇_max")
            self._vel_D = prob.spline.derivative_matrix(1)
            self._vmax = vmax
        # ---- torque
        N, n1, na, d1, nq = self.N, self.n1, self.n_act, self.d1, self.nq
        i_, m_, r_, c_, j_ = np.meshgrid(np.arange(N), np.arange(n1), np.arange(na),
                                         np.arange(d1), np.arange(nq), indexing="ij")
        self.torque_on = bool(cons["torque_limits"])
        if self.torque_on:
            n = N * n1 * na
            rows = r0 + ((i_ * n1 + m_) * na + r_)
            cols = (self.first[i_] + c_) * nq + j_
            ents.append(("torque", np.ones(rows.shape, bool), rows, cols))
            if torque_bounds is None:
                lo = np.tile(-1.0, n)
                hi = np.tile(1.0, n)
            else:
                lt, ut = (np.asarray(a, dtype=float) for a in torque_bounds)
                lo = np.broadcast_to((lt / self.tau)[:, None, :], (N, n1, na)).ravel()
                hi = np.broadcast_to((ut / self.tau)[:, None, :], (N, n1, na)).ravel()
            what = "values at the n+1 nodes" if self.method == "grid" else "Bernstein coefficients"
            add("torque", "N·m", n, lo, hi, f"{what} of Γ_j per interval / Γ_max,j")
        # ---- forces
        self.force_phases = []
        if cons["friction"]:
            nf = 0
            lbs = []
            for p in prob.phases:
                A, lbp = force_rows(p.K, sc.physics["mu"], sc.physics["fmin"])
                ivs = np.asarray(p.intervals)
                na_ = A.shape[0]
                ii, mm, aa, cc2, jj = np.meshgrid(np.arange(ivs.size), np.arange(n1),
                                                  np.arange(na_), np.arange(d1),
                                                  np.arange(nq), indexing="ij")
                rows = r0 + nf + (ii * n1 + mm) * na_ + aa
                cols = (self.first[ivs[ii]] + cc2) * nq + jj
                ents.append((f"force{len(self.force_phases)}", np.ones(rows.shape, bool),
                             rows, cols))
                self.force_phases.append((A / self.weight, ivs))
                lbs.append(np.tile(lbp / self.weight, ivs.size * n1))
                nf += ivs.size * n1 * na_
            add("force", "N", nf, np.concatenate(lbs) if lbs else np.zeros(0), np.inf,
                "inscribed friction pyramid and F_n >= fmin on the Bernstein coefficients "
                "of D2 (closed-form map per phase) / (m g)")
        # ---- drift
        eps = float(cons["drift_tolerance"] if drift_tolerance is None else drift_tolerance)
        self.drift_tolerance = eps
        rowid, rows, cols = self._kinematic_rows(prob.pose, prob.pose_active, r0)
        nact = int(prob.pose_active.sum()) * n1
        self.pose_rowid = rowid
        self.pose_scale = 1.0 / (DRIFT_UNIT * prob.pose_unit)
        ents.append(("pose", rows >= 0, rows, cols))
        add("drift", "m", nact, -eps / DRIFT_UNIT, eps / DRIFT_UNIT,
            f"Bernstein coefficients of the active contacts' minimal coordinates, "
            f"|drift| <= ε = {eps:g} m (orientation rows ε / L)")
        # ---- collision
        self.coll_rowid = None
        if prob.distances is not None and collision_active is not None:
            dp = prob.distances
            ca_ = np.asarray(collision_active, dtype=bool)
            crow, rows, cols = self._kinematic_rows(dp, ca_, r0)
            cnt = int(ca_.sum()) * n1
            self.coll_rowid = crow
            ents.append(("collision", rows >= 0, rows, cols))
            add("collision", "m", cnt, float(cons["collision_margin"]) / DISTANCE_UNIT,
                np.inf, "Bernstein coefficients of sphere-pair distances (active set) "
                        "/ 1 cm")
        self.ng = r0
        self.lbg = np.concatenate(lb) if lb else np.zeros(0)
        self.ubg = np.concatenate(ub) if ub else np.zeros(0)

        # ---- fixed sparsity (structural), CSC over free columns
        R, C, src = [], [], []
        self._keep = {}
        if self.vel is not None:
            rr, cc, vv, _ = self.vel
            k = self.free[cc]
            R.append(rr[k])
            C.append(self.col_map[cc[k]])
            self._vel_vals = vv[k]
            src.append(("velocity", int(k.sum())))
        for name, keep, rows, cols in ents:
            k = keep & self.free[cols]
            self._keep[name] = np.flatnonzero(k.ravel())
            R.append(rows.ravel()[self._keep[name]])
            C.append(self.col_map[cols.ravel()[self._keep[name]]])
            src.append((name, self._keep[name].size))
        R = np.concatenate(R) if R else np.zeros(0, int)
        C = np.concatenate(C) if C else np.zeros(0, int)
        self._src = src
        self._perm = np.lexsort((R, C))
        self.nnz = int(R.size)
        colptr = np.searchsorted(C[self._perm], np.arange(self.nx + 1))
        self.sparsity = ca.Sparsity(self.ng, self.nx, colptr.astype(int).tolist(),
                                    R[self._perm].astype(int).tolist())
        self._rows, self._cols = R, C

    def _kinematic_rows(self, poly, active: np.ndarray, r0: int):
        """Row ids (N, n + 1, n_out) of the rows ``active`` (N, n_out) imposes on every
        Bernstein coefficient (ordered interval, m, output; -1 where not imposed), and
        the row and column of every entry of ``poly``'s Jacobian blocks."""
        N, n1, d1, nq = self.N, self.n1, self.d1, self.nq
        rowid = np.full((N, n1, active.shape[1]), -1)
        cnt = 0
        for i in range(N):
            rs = np.flatnonzero(active[i])
            for m in range(n1):
                rowid[i, m, rs] = r0 + cnt + np.arange(rs.size)
                cnt += rs.size
        sr, sq = poly.support_entries
        first = np.asarray(poly.first_ctrl)
        i_, m_, s_, c_ = np.meshgrid(np.arange(N), np.arange(n1), np.arange(sr.size),
                                     np.arange(d1), indexing="ij")
        return rowid, rowid[i_, m_, sr[s_]], (first[i_] + c_) * nq + sq[s_]

    # ------------------------------------------------------------------ evaluation
    def P_of(self, x: np.ndarray) -> np.ndarray:
        """Control points (n_ctrl, nq) of the free variables x [m, rad]."""
        P = self.prob.x0.reshape(-1).copy()
        P[self.free] = np.asarray(x, dtype=float).ravel()
        return P.reshape(self.prob.spline.n_ctrl, self.nq)

    def x_of(self, P: np.ndarray) -> np.ndarray:
        return np.asarray(P, dtype=float).reshape(-1)[self.free].copy()

    def evaluate(self, x: np.ndarray, jacobian: bool) -> dict[str, Any]:
        """Cost (scaled by 1 / c_ref later), g (scaled), and optionally the Jacobian
        values in the fixed CSC order, the cost gradient and the GN Hessian blocks."""
        prob = self.prob
        P = self.P_of(x)
        T = self.T
        out: dict[str, Any] = {}
        if jacobian:
            vals, blocks = prob.torque.jacobian_blocks(P)
        else:
            vals, blocks = prob.torque.values(P), None
        Cf = vals.coefficients  # (N, n1, n_out)
        na = self.n_act
        gam = Cf[..., :na]
        bt = np.einsum("ikm,ikr->imr", T, Cf)
        g = []
        if self.vel is not None:
            V = np.asarray(self._vel_D @ P)[:, prob.robot.n_base:] / self._vmax
            g.append(V.ravel())
        if self.torque_on:
            g.append((bt[..., :na] / self.tau).ravel())
        bJ = None
        if jacobian:
            bJ = np.einsum("ikm,ikrcj->imrcj", T, blocks)
        jv = []
        if self.vel is not None and jacobian:
            jv.append(self._vel_vals)
        if self.torque_on and jacobian:
            jv.append((bJ[:, :, :na] / self.tau[None, None, :, None, None]).ravel()
                      [self._keep["torque"]])
        if self.force_phases:
            fv = []
            for p, (A, ivs) in enumerate(self.force_phases):
                fv.append(np.einsum("ar,imr->ima", A, bt[ivs][..., na:]).ravel())
                if jacobian:
                    jv.append(np.einsum("ar,imrcj->imacj", A, bJ[ivs][:, :, na:]).ravel()
                              [self._keep[f"force{p}"]])
            g.append(np.concatenate(fv))
        # drift
        if jacobian:
            Cp, Bp = prob.pose.jacobian_blocks(P)
        else:
            Cp = prob.pose.values(P)
        bp = np.einsum("ikm,ikr->imr", self._bern_kin, Cp) * self.pose_scale
        sel = self.pose_rowid >= 0
        gd = np.empty(int(sel.sum()))
        gd[self.pose_rowid[sel] - self.slices["drift"].start] = bp[sel]
        g.append(gd)
        if jacobian:
            sr, _ = prob.pose.support_entries
            bpj = np.einsum("ikm,iksc->imsc", self._bern_kin, Bp) * \
                self.pose_scale[sr][None, None, :, None]
            jv.append(bpj.ravel()[self._keep["pose"]])
        if self.coll_rowid is not None:
            dp = prob.distances
            if jacobian:
                Cd, Bd = dp.jacobian_blocks(P)
            else:
                Cd = dp.values(P)
            bd = np.einsum("ikm,ikr->imr", self._bern_kin, Cd) / DISTANCE_UNIT
            sel = self.coll_rowid >= 0
            gc = np.empty(int(sel.sum()))
            gc[self.coll_rowid[sel] - self.slices["collision"].start] = bd[sel]
            g.append(gc)
            if jacobian:
                bdj = np.einsum("ikm,iksc->imsc", self._bern_kin, Bd) / DISTANCE_UNIT
                jv.append(bdj.ravel()[self._keep["collision"]])
        out["g"] = np.concatenate(g) if g else np.zeros(0)
        out["cost"] = float(np.einsum("ikr,ikl,ilr->", gam, self.H, gam))
        if jacobian:
            out["jac"] = np.concatenate(jv)[self._perm] if jv else np.zeros(0)
            Jg = blocks[:, :, :na]  # (N, n1, na, d1, nq)
            HC = np.einsum("ikl,ilr->ikr", self.H, gam)
            gw = 2.0 * np.einsum("ikr,ikrcj->icj", HC, Jg)
            W = self.d1 * self.nq
            grad = np.zeros(prob.n_params)
            hess = np.zeros((prob.n_params, prob.n_params))
            for i in range(self.N):
                a = self.first[i] * self.nq
                grad[a:a + W] += gw[i].ravel()
                Bi = Jg[i].reshape(self.n1, na, W)
                HB = np.einsum("kl,lrw->krw", self.H[i], Bi)
                hess[a:a + W, a:a + W] += 2.0 * Bi.reshape(-1, W).T @ HB.reshape(-1, W)
            out["grad"] = grad[self.free]
            out["hess"] = hess[np.ix_(self.free, self.free)]
        return out

    def constraint_hessian(self, x: np.ndarray, lam: np.ndarray) -> np.ndarray:
        """Σ λ_r ∇² g_r over the drift and collision rows (free × free) — exact for the
        Chebyshev interpolants of the kinematic rows: their values at the nodes are
        y(q(t_ij)) with q linear in P, so the Hessian is Σ_ij B_ijᵀ ∇²_q(μ_ij · y) B_ij
        (∇²_q from CasADi on the generic kinematics, built once).  The torque and force
        rows' curvature is not included (no second derivatives of the dynamics)."""
        prob = self.prob
        P = self.P_of(x)
        lam = np.asarray(lam, dtype=float).ravel()
        Hfull = np.zeros((prob.n_params, prob.n_params))
        Tk = self._bern_kin  # (N, n1 k, n1 m)
        parts = [("drift", prob.pose, self.pose_rowid, self.pose_scale)]
        if self.coll_rowid is not None:
            parts.append(("collision", prob.distances, self.coll_rowid,
                          np.full(prob.distances.n_pairs, 1.0 / DISTANCE_UNIT)))
        for name, poly, rowid, scale in parts:
            L = np.where(rowid >= 0, lam[np.maximum(rowid, 0)], 0.0)  # (N, n1 m, n_out)
            if not np.any(L):
                continue
            cheb = poly.cheb if hasattr(poly, "cheb") else poly._cheb
            W, B = cheb._W, cheb._B  # (N, k, j), (N, j, c)
            mu = np.einsum("imr,ikm,ikj->ijr", L, Tk, W) * scale[None, None, :]
            Q = cheb.node_configurations(P)  # (N, j, nq)
            fh = self._kin_hessian(name)
            Hq = np.asarray(fh(Q.reshape(-1, self.nq).T, mu.reshape(-1, mu.shape[-1]).T))
            Hq = Hq.reshape(self.nq, -1, self.nq).transpose(1, 0, 2).reshape(
                self.N, self.n1, self.nq, self.nq)
            first = np.asarray(cheb.first_ctrl)
            Wd = self.d1 * self.nq
            blocks = np.einsum("ijc,ijd,ijab->icadb", B, B, Hq).reshape(self.N, Wd, Wd)
            for i in range(self.N):
                a = first[i] * self.nq
                Hfull[a:a + Wd, a:a + Wd] += blocks[i]
        return Hfull[np.ix_(self.free, self.free)]

    def _kin_hessian(self, name: str):
        """CasADi map over nodes of (q, μ) -> ∇²_q (μ · y(q)) for the pose residuals
        (``drift``) or the sphere-pair distances (``collision``); built once."""
        cache = self.__dict__.setdefault("_kh", {})
        if name not in cache:
            from repro.contact.pose import pose_residuals
            from repro.dynamics.collision import distances
            from repro.scalars import taylor

            prob = self.prob
            q = ca.SX.sym("q", self.nq)
            jet = taylor.Jet(np.array([[q[i] for i in range(self.nq)]], dtype=object))
            if name == "drift":
                y = pose_residuals(prob.robot, jet, prob.pose.targets)
            else:
                y = distances(prob.robot, jet, prob.distances.pairs)
            c = np.asarray(y.coefficients)[0]
            Y = ca.vertcat(*[c[k] for k in range(c.shape[-1])])
            lam = ca.SX.sym("mu", Y.shape[0])
            H = ca.hessian(ca.dot(lam, Y), q)[0]
            cache[name] = ca.Function(f"hess_{name}", [q, lam], [ca.densify(H)]).map(
                self.N * self.n1)
        return cache[name]

    @property
    def _bern_kin(self) -> np.ndarray:
        """Bernstein transform for the kinematic rows (always Bernstein, also for grid)."""
        if not hasattr(self, "_bk"):
            self._bk = conversion_matrix(self.prob.order, np.diff(self.prob.edges))
        return self._bk

    def violations(self, g: np.ndarray) -> dict[str, float]:
        """Largest scaled bound violation per family (0 = satisfied)."""
        out = {}
        for name, sl in self.slices.items():
            v = np.maximum(g[sl] - self.ubg[sl], self.lbg[sl] - g[sl])
            out[name] = float(max(0.0, v.max())) if v.size else 0.0
        return out


def collision_minima(prob: Problem3D, P: np.ndarray) -> np.ndarray:
    """(N, n_pairs) smallest Bernstein coefficient of every sphere-pair distance on
    every interval at control points P [m] (of the Chebyshev interpolants)."""
    C = prob.distances.values(P)
    b = np.einsum("ikm,ikr->imr", conversion_matrix(prob.order, np.diff(prob.edges)), C)
    return b.min(axis=1)


# --------------------------------------------------------------------------- IPOPT
class _Oracle:
    """Caches one evaluation per x for the CasADi callbacks; counts and times them."""

    def __init__(self, tr: Transcription3D, cost_ref: float):
        self.tr, self.cost_ref = tr, cost_ref
        self._key, self._val = None, None
        self.t = {"values": 0.0, "jacobian": 0.0}
        self.n = {"values": 0, "jacobian": 0}

    def __call__(self, x: np.ndarray, jacobian: bool) -> dict[str, Any]:
        key = x.tobytes()
        if self._key == key and (not jacobian or "jac" in self._val):
            return self._val
        t0 = time.perf_counter()
        v = self.tr.evaluate(x, jacobian)
        lab = "jacobian" if jacobian else "values"
        self.t[lab] += time.perf_counter() - t0
        self.n[lab] += 1
        bad = [k for k in ("cost", "g", "grad", "jac") if k in v and not np.all(np.isfinite(v[k]))]
        if bad:
            raise SolverError(f"non-finite {', '.join(bad)} at an IPOPT iterate", "nonfinite")
        self._key, self._val = key, v
        return v


class _Fn(ca.Callback):
    """A one-output CasADi callback with fixed sparsities, optionally with a Jacobian
    callback (built by ``jac(name)``) of structural sparsity ``jac_sparsity``."""

    def __init__(self, name: str, sp_in: list, sp_out, fn, jac=None, jac_sparsity=None,
                 names_in: list[str] | None = None, name_out: str | None = None):
        ca.Callback.__init__(self)
        self._sp_in, self._sp_out, self._fn = sp_in, sp_out, fn
        self._jacf, self._jsp = jac, jac_sparsity
        self._names_in, self._name_out = names_in, name_out
        self.construct(name, {})

    def get_n_in(self): return len(self._sp_in)
    def get_n_out(self): return 1
    def get_sparsity_in(self, i): return self._sp_in[i]
    def get_sparsity_out(self, i): return self._sp_out
    def get_name_in(self, i): return self._names_in[i] if self._names_in else f"i{i}"
    def get_name_out(self, i): return self._name_out or f"o{i}"
    def eval(self, arg): return [self._fn(*arg)]
    def has_jacobian(self): return self._jacf is not None
    def has_jac_sparsity(self, oind, iind): return self._jsp is not None
    def get_jac_sparsity(self, oind, iind, symmetric): return self._jsp

    def get_jacobian(self, name, inames, onames, opts):
        self._jac = self._jacf(name)
        return self._jac


def _callbacks(tr: Transcription3D, oracle: _Oracle, gauss_newton: bool, damping: float,
               kinematic_curvature: bool = True):
    nx, ng, sp = tr.nx, tr.ng, tr.sparsity
    dx = ca.Sparsity.dense(nx, 1)
    one = ca.Sparsity.dense(1, 1)

    def vec(a):
        return np.asarray(a).ravel()

    def jac_g(name):
        return _Fn(name, [dx, ca.Sparsity.dense(ng, 1)], sp,
                   lambda x, _: ca.DM(sp, oracle(vec(x), True)["jac"]))

    def grad_f(name):
        return _Fn(name, [dx, one], ca.Sparsity.dense(1, nx),
                   lambda x, _: oracle(vec(x), True)["grad"].reshape(1, -1) / oracle.cost_ref)

    triu = ca.Sparsity.upper(nx)
    tril = np.tril_indices(nx)  # row-major lower = column-major upper of a symmetric matrix

    def hess(x, p, lam_f, lam_g):
        x = vec(x)
        Hm = oracle(x, True)["hess"] * (float(lam_f) / oracle.cost_ref)  # symmetric
        if kinematic_curvature:
            Hm = Hm + tr.constraint_hessian(x, vec(lam_g))
        Hm[np.diag_indices(nx)] += damping
        return ca.DM(triu, Hm[tril])

    cbs = {"f": _Fn("f3d", [dx], one, lambda x: oracle(vec(x), False)["cost"] / oracle.cost_ref,
                    jac=grad_f),
           "g": _Fn("g3d", [dx], ca.Sparsity.dense(ng, 1),
                    lambda x: oracle(vec(x), False)["g"], jac=jac_g, jac_sparsity=sp)}
    if gauss_newton:
        cbs["hess"] = _Fn("hess3d", [dx, ca.Sparsity(0, 1), one, ca.Sparsity.dense(ng, 1)],
                          triu, hess, names_in=["x", "p", "lam_f", "lam_g"],
                          name_out="triu_hess_gamma_x_x")
    return cbs


def _ipopt_solve(tr: Transcription3D, x0: np.ndarray, opts: dict, log: Path,
                 show_progress: bool, cost_ref: float) -> tuple[Solution, dict]:
    oracle = _Oracle(tr, cost_ref)
    gn = opts["hessian"] == "gauss-newton"
    cbs = _callbacks(tr, oracle, gn, float(opts["gauss_newton_damping"]))
    X = ca.MX.sym("x", tr.nx)
    ip = {"linear_solver": opts["linear_solver"], "max_iter": int(opts["max_iter"]),
          "tol": float(opts["tol"]), "acceptable_tol": float(opts["acceptable_tol"]),
          "print_level": int(opts["print_level"]) if show_progress else 0,
          "output_file": str(log), "file_print_level": 5, "print_timing_statistics": "yes",
          "nlp_scaling_method": "gradient-based", "sb": "yes", "mu_strategy": "adaptive",
          # the Gauss-Newton tail converges linearly: stop after 5 consecutive iterates
          # within acceptable_tol (IPOPT's default waits 15)
          "acceptable_iter": int(opts.get("acceptable_iter", 5)),
          # rows are scaled (drift in mm, torques in fractions of the limit, forces in m g):
          # 1e-3 is 1 um, 0.1 % of a limit, 0.6 N; the verification measures the true values
          "constr_viol_tol": 1e-3}
    if not gn:
        ip["hessian_approximation"] = "limited-memory"
    o = {"ipopt": ip, "print_time": False, "error_on_fail": False}
    if gn:
        o["hess_lag"] = cbs["hess"]
    tc = time.perf_counter()
    solver = ca.nlpsol("motion3d", "ipopt", {"x": X, "f": cbs["f"](X), "g": cbs["g"](X)}, o)
    t_construct = time.perf_counter() - tc
    prob = tr.prob
    lbx = prob.lbx.reshape(-1)[tr.free]
    ubx = prob.ubx.reshape(-1)[tr.free]
    x0 = np.clip(x0, lbx, ubx)
    t0 = time.perf_counter()
    res = solver(x0=x0, lbx=lbx, ubx=ubx, lbg=tr.lbg, ubg=tr.ubg)
    wall = time.perf_counter() - t0
    st = solver.stats()
    xs = np.asarray(res["x"]).ravel()
    status = str(st.get("return_status", "unknown"))
    success = status in ("Solve_Succeeded", "Solved_To_Acceptable_Level")
    text = log.read_text() if log.exists() else ""
    timing = _parse_timing(text)
    t_fun = timing.get("function_evaluations", oracle.t["values"] + oracle.t["jacobian"])
    t_ipopt = timing.get("overall", wall)
    v = tr.evaluate(xs, False)
    viol = tr.violations(v["g"])
    sol = Solution(status, success, tr.P_of(xs), v["cost"], int(st.get("iter_count", -1)), wall,
                   t_fun, max(t_ipopt - t_fun, 0.0), viol, str(log),
                   extras={"timing": timing,
                           "t_setup": max(wall - timing.get("overall_wall", t_ipopt), 0.0),
                           "t_construct": t_construct, "oracle_time": dict(oracle.t),
                           "oracle_calls": dict(oracle.n), "n_rows": tr.ng,
                           "nnz_jacobian": tr.nnz})
    return sol, v


@dataclass
class Rounds:
    """One solve of the exchange method / margin loop."""

    records: list[dict] = field(default_factory=list)


def solve3d(prob: Problem3D, log_dir: str | Path | None = None, show_progress: bool = False,
            **overrides: Any) -> Solution:
    """Solve a 3D problem (exchange method for the collision rows; ``taylor_model``:
    torque rows tightened by rigorous remainder margins until the solution certifies).

    Returns the last solve's :class:`repro.motion.nlp.Solution` with iterations and
    times summed over every solve, ``rounds`` a table of the solves, ``success``
    False unless the last IPOPT run succeeded, no collision row outside the set is
    violated, and (taylor_model) the certificate proved every row.
    """
    import pandas as pd

    sc = prob.scenario
    opts = {**sc.solver, **overrides}
    if opts["hessian"] == "exact":
        raise ScenarioError("solver.hessian: 'exact' is not available for 3D robots (no "
                            "second derivatives of the composite-base dynamics); use "
                            "'gauss-newton' or 'limited-memory'")
    cons = sc.constraints
    log_dir = Path(log_dir) if log_dir is not None else Path(tempfile.mkdtemp(
        prefix="repro_ipopt3d_"))
    log_dir.mkdir(parents=True, exist_ok=True)
    mode = cons["collision"]
    x = None
    active = None
    if prob.distances is not None:
        mins0 = collision_minima(prob, prob.x0)
        active = (mins0 < cons["collision_activation"]) if mode == "exchange" else \
            np.ones_like(mins0, dtype=bool)
    tr0 = Transcription3D(prob, active)
    x = tr0.x_of(prob.x0)
    cost_ref = max(tr0.evaluate(x, False)["cost"], 1e-12)
    records = []
    drift_override: list[float | None] = [None]
    sols: list[Solution] = []
    count = [0]

    def run(tr, x):
        count[0] += 1
        o = opts
        if drift_override[0] is not None:  # an intermediate continuation stage: a warm start
            o = {**opts, "tol": max(opts["tol"], 1e-3), "acceptable_tol": max(
                opts["acceptable_tol"], 1e-2)}
        sol, v = _ipopt_solve(tr, x, o, log_dir / f"ipopt_{count[0]:02d}.log",
                              show_progress, cost_ref)
        sols.append(sol)
        return sol

    def exchange(torque_bounds):
        nonlocal active, x
        rounds = int(cons["collision_rounds"]) if mode == "exchange" else 1
        sol = None
        for _ in range(rounds):
            tr = Transcription3D(prob, active, torque_bounds, drift_override[0])
            sol = run(tr, x)
            x = tr.x_of(sol.P)
            rec = {"solve": count[0], "status": sol.status, "iterations": sol.iterations,
                   "solve_time_s": sol.solve_time, "cost": sol.cost, "rows": tr.ng,
                   "collision_rows": tr.slices.get("collision", slice(0, 0)).stop
                   - tr.slices.get("collision", slice(0, 0)).start}
            if active is not None:
                mins = collision_minima(prob, sol.P)
                outside = ~active & (mins < cons["collision_margin"] - 1e-6)
                rec["violated_outside_set"] = int(outside.sum())
                rec["min_distance_m"] = float(mins.min())
                grow = ~active & (mins < cons["collision_activation"])
                active = active | grow
                records.append(rec)
                if not outside.any():
                    sol.extras["exchange"] = "converged"
                    break
                sol.extras["exchange"] = "rows violated outside the set"
            else:
                records.append(rec)
                break
            if not sol.success:
                break
        return sol

    # continuation on the drift tolerance: looser stages first (warm starts, solved to
    # tol 1e-3 only), then ε; a failed stage still warm-starts the next one
    eps = float(cons["drift_tolerance"])
    for stage in sorted(cons["drift_continuation"], reverse=True):
        drift_override[0] = stage
        exchange(None)
        records[-1]["drift_stage_m"] = stage
    drift_override[0] = None
    if cons["method"] == "taylor_model":
        sol = _margin_loop3d(prob, exchange, records)
    else:
        sol = exchange(None)
    records[-1]["drift_stage_m"] = eps
    # totals over every solve
    sol.rounds = pd.DataFrame(records)
    sol.iterations = int(sum(s.iterations for s in sols))
    sol.solve_time = float(sum(s.solve_time for s in sols))
    sol.t_function = float(sum(s.t_function for s in sols))
    sol.t_linear_algebra = float(sum(s.t_linear_algebra for s in sols))
    sol.extras["t_construct"] = float(sum(s.extras["t_construct"] for s in sols))
    sol.extras["solves"] = len(sols)
    sol.extras["cost_ref"] = cost_ref
    if sol.extras.get("exchange") == "rows violated outside the set":
        sol.success = False
        sol.status = f"{sol.status}; exchange method did not converge"
    return sol


def _margin_loop3d(prob: Problem3D, exchange, records) -> Solution:
    """taylor_model on 3D: :func:`repro.bounds.certified_margin_loop` around the
    exchange-method solve."""
    from repro.bounds import certified_margin_loop
    from repro.trajectory import from_solution
    from repro.verification.verify import torque_function

    cons = prob.scenario.constraints
    tau = np.asarray(prob.robot.torque_limit, dtype=float)
    last: list[Solution] = []

    def solve_fn(lower_t, upper_t, previous):
        tb = None if lower_t is None else (lower_t, upper_t)
        sol = exchange(tb)
        last.append(sol)
        if not sol.success:
            raise SolverError("taylor_model: IPOPT failed inside the margin loop", sol.status)
        return sol

    def quantity(sol):
        return torque_function(from_solution(prob, sol.P))

    try:
        res = certified_margin_loop(solve_fn, quantity, prob.edges, -tau, tau,
                                    order=cons["order"], dim=prob.robot.n_actuated,
                                    max_rounds=cons["margin_rounds"],
                                    inflate=cons["margin_inflate"],
                                    certify_order=cons["certify_order"],
                                    certify_max_depth=cons["certify_max_depth"])
    except SolverError:
        sol = last[-1]
        sol.extras["margin_loop"] = "solver_failed"
        return sol
    sol = res.solution if res.solution is not None else last[-1]
    sol.extras["margin_loop"] = res.status
    sol.extras["margin_max"] = float(max(res.margin_hi.max(), -res.margin_lo.min()))
    sol.extras["margin_rounds"] = res.rounds
    if res.status != "certified":
        sol.success = False
        sol.status = f"{sol.status}; margin loop {res.status}"
    return sol


__all__ = ["Transcription3D", "chebyshev_nodes", "collision_minima", "row_transform",
           "solve3d", "worst_rows"]


def worst_rows(tr: Transcription3D, g: np.ndarray, k: int = 3) -> list[dict]:
    """The ``k`` most violated rows of every family: family, scaled violation, interval,
    time span [s] and (where known) the output (joint, contact or sphere pair)."""
    prob = tr.prob
    out = []
    names = {"torque": list(prob.robot.joint_names),
             "drift": list(prob.pose_rows),
             "collision": [p.label for p in prob.distances.pairs] if prob.distances else []}
    for fam, sl in tr.slices.items():
        v = np.maximum(g[sl] - tr.ubg[sl], tr.lbg[sl] - g[sl])
        for j in np.argsort(v)[::-1][:k]:
            if v[j] <= 0:
                break
            row = sl.start + j
            rec = {"family": fam, "violation_scaled": float(v[j]), "row": int(row)}
            loc = None
            if fam == "torque":
                i, rem = divmod(j, tr.n1 * tr.n_act)
                loc = (i, names["torque"][rem % tr.n_act])
            elif fam == "drift":
                i, _, r = (a[0] for a in np.nonzero(tr.pose_rowid == row))
                loc = (i, names["drift"][r])
            elif fam == "collision" and tr.coll_rowid is not None:
                i, _, r = (a[0] for a in np.nonzero(tr.coll_rowid == row))
                loc = (i, names["collision"][r])
            if loc is not None:
                rec["interval"] = int(loc[0])
                rec["t_s"] = (float(prob.edges[loc[0]]), float(prob.edges[loc[0] + 1]))
                rec["output"] = loc[1]
            out.append(rec)
    return out
