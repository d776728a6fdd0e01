"""The motion NLP of a :class:`repro.motion.problem.Problem`: row families stacked into
one sparse, scaled problem over the free control points.

    min_x  C(x) / c_ref      s.t.  lbg <= g(x) <= ubg,   lbx <= x <= ubx

x are the B-spline control points not fixed by the boundary postures (C order of
``P.reshape(-1)``, fixed entries removed).  ``g`` stacks the families of
:mod:`repro.motion.families` in a fixed order (velocity, torque, force, drift,
collision); each family's Jacobian has a structural pattern fixed at build time, and the
values of one evaluation are gathered into IPOPT's CSC order by one permutation.

Cost ``constraints``-independent (the same objective for every constraint method, so
their costs compare): ``cost.kind = "torque"``: ∫₀ᵀ ‖Γ(t)‖² dt [N²·m²·s] of the
Chebyshev interpolants of Γ (order n on every interval, Pinocchio values; exact per
interval for the polynomial through the Gram matrix H_i[k, l] = h^{k+l+1}/(k+l+1) of the
power basis, an O(h^{n+1}) approximation of the true integral); ``"acceleration"``:
∫ ‖q̈‖² dt of the actuated joints, exact (spline Gram matrix).  c_ref is the cost at the
initial guess.

Second derivatives (``solver.hessian``): ``"gauss-newton"`` gives IPOPT the Gauss–Newton
Hessian of the cost, 2 J_Γᵀ H J_Γ / c_ref, plus the exact curvature of the kinematic rows
(drift and collision: Σ λ_r ∇² g_r through the generic kinematics in CasADi; their
Chebyshev interpolants are linear maps of y(q(t_node)) with q linear in P), plus a
damping λ I (``solver.gauss_newton_damping``; it changes the steps, not the problem:
IPOPT's optimality conditions use exact gradients).  No curvature of the torque and
force rows (second derivatives of the whole-body dynamics are not available from
Pinocchio on the composite base).  ``"limited-memory"`` is IPOPT's L-BFGS.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pandas as pd

from repro.bounds.bernstein import conversion_matrix
from repro.errors import InputError
from repro.motion import families as fam
from repro.motion.problem import Problem


def slot_transforms(prob: Problem) -> tuple[np.ndarray, np.ndarray]:
    """(T_rows, T_kin): per-slot maps from evaluator coefficients to rows (S, k, m).

    Polynomial methods: the Bernstein conversion of each interval (Eq. 4), for the
    torque/force rows and the kinematic rows alike.  ``grid``: the identity (1 × 1) per
    sample."""
    if prob.method == "grid":
        S = prob.torque.n_intervals
        one = np.ones((S, 1, 1))
        return one, one
    B = conversion_matrix(prob.order, np.diff(prob.edges))
    return B, B


def slot_layout(prob: Problem) -> tuple[list, np.ndarray, np.ndarray]:
    """(stance per slot, pose rows active per slot (S, n_pose), interval per slot)."""
    if prob.method == "grid":
        iv = np.asarray(prob.torque.sample_interval)
    else:
        iv = np.arange(prob.n_intervals)
    return [prob.interval_stance[i] for i in iv], prob.pose_active[iv], iv


class Transcription:
    """Rows, bounds, sparse Jacobian and Gauss–Newton Hessian of a problem.

    Args:
        prob: the problem.
        collision_active: (S, n_pairs) bool, the (slot, pair) collision rows imposed
            (None: none; the solver's exchange method manages it).
        drift_tolerance: ε [m] overriding the scenario's (continuation stages).

    Attributes:
        families: the row families in g order; slices: family name -> slice of g;
        lbg, ubg: scaled bounds; nx (free variables), ng (rows), nnz (Jacobian entries);
        sparsity: (indptr, indices) of the CSC Jacobian over the free variables.
    """

    ORDER = ("velocity", "torque", "force", "drift", "collision")

    def __init__(self, prob: Problem, collision_active: np.ndarray | None = None,
                 drift_tolerance: float | None = None):
        self.prob = prob
        sc = prob.scenario
        cons = sc.constraints
        robot = prob.robot
        self.nq, self.d1 = robot.nq, prob.spline.degree + 1
        self.n_act = robot.n_actuated
        self.free = ~prob.fixed.reshape(-1)
        self.nx = int(self.free.sum())
        self.col_map = np.full(prob.n_params, -1)
        self.col_map[self.free] = np.arange(self.nx)
        T_rows, T_kin = slot_transforms(prob)
        stance, active, _ = slot_layout(prob)
        first = np.asarray(prob.torque.first_ctrl)
        what = ("values at the samples" if prob.method == "grid"
                else "Bernstein coefficients")
        self.families: list[fam.RowFamily] = []
        if cons["velocity_limits"]:
            self.families.append(fam.VelocityRows(prob))
        if cons["torque_limits"]:
            self.families.append(fam.TorqueRows(prob, T_rows, first, what))
        if cons["friction"] and prob.contact_model.n_wrench:
            self.families.append(fam.ForceRows(prob, T_rows, first, stance, what))
        eps = float(cons["drift_tolerance"] if drift_tolerance is None else drift_tolerance)
        self.drift_tolerance = eps
        if prob.pose is not None and cons["contact"] != "none" and active.any():
            self.families.append(fam.DriftRows(prob, T_kin, active, eps))
        if prob.distances is not None and collision_active is not None:
            self.families.append(fam.CollisionRows(prob, T_kin, collision_active,
                                                   cons["collision_margin"]))
        self.by_name = {f.name: f for f in self.families}
        self._assemble()
        # cost
        self.cost_kind = sc.cost["kind"]
        self.cost_poly = prob.cost_torque
        h = np.diff(prob.edges)
        k1 = self.cost_poly.order + 1 if self.cost_kind == "torque" else 0
        kk = np.arange(k1)
        self.H = h[:, None, None] ** (kk[:, None] + kk[None, :] + 1) / (
            kk[:, None] + kk[None, :] + 1)
        if self.cost_kind == "acceleration":
            nb = robot.n_base
            G = prob.spline.gram(2)
            mask = np.zeros(self.nq)
            mask[nb:] = 1.0
            self._acc_H = np.kron(G, np.diag(mask))  # full (n_params, n_params)

    # ------------------------------------------------------------------ structure
    def _assemble(self) -> None:
        lb, ub, R, C = [], [], [], []
        self.slices: dict[str, slice] = {}
        self._keep: dict[str, np.ndarray] = {}
        r0 = 0
        for f in self.families:
            rows, cols = f.pattern()
            k = self.free[cols] if cols.size else np.zeros(0, bool)
            self._keep[f.name] = np.flatnonzero(k)
            R.append(r0 + rows[k])
            C.append(self.col_map[cols[k]])
            lb.append(f.lb)
            ub.append(f.ub)
            self.slices[f.name] = slice(r0, r0 + f.n_rows)
            r0 += f.n_rows
        self.ng = r0
        self.lbg = np.concatenate(lb) if lb else np.zeros(0)
        self.ubg = np.concatenate(ub) if ub else np.zeros(0)
        R = np.concatenate(R) if R else np.zeros(0, int)
        C = np.concatenate(C) if C else np.zeros(0, int)
        self._perm = np.lexsort((R, C))
        self.nnz = int(R.size)
        self.indptr = np.searchsorted(C[self._perm], np.arange(self.nx + 1)).astype(np.int64)
        self.indices = R[self._perm].astype(np.int64)
        self._rows, self._cols = R, C

    def refresh_bounds(self) -> None:
        """Re-read every family's bounds (after a family's ``set_slot_bounds``)."""
        self.lbg = np.concatenate([f.lb for f in self.families]) if self.families \
            else np.zeros(0)
        self.ubg = np.concatenate([f.ub for f in self.families]) if self.families \
            else np.zeros(0)

    def summary(self) -> pd.DataFrame:
        """The row families (family, kind, rows, unit, description)."""
        return pd.DataFrame([f.describe() for f in self.families])

    # ------------------------------------------------------------------ variables
    def P_of(self, x: np.ndarray) -> np.ndarray:
        """Control points (n_ctrl, nq) of the free variables x [m, rad]."""
        P = self.prob.x0.reshape(-1).copy()
        P[self.free] = np.asarray(x, dtype=float).ravel()
        return P.reshape(self.prob.spline.n_ctrl, self.nq)

    def x_of(self, P: np.ndarray) -> np.ndarray:
        """Free variables of control points P."""
        P = np.asarray(P, dtype=float)
        if P.size != self.prob.n_params:
            raise InputError(f"P: expected {self.prob.n_params} entries, got {P.size}")
        return P.reshape(-1)[self.free].copy()

    def bounds_x(self) -> tuple[np.ndarray, np.ndarray]:
        """(lbx, ubx) of the free variables."""
        return (self.prob.lbx.reshape(-1)[self.free], self.prob.ubx.reshape(-1)[self.free])

    # ------------------------------------------------------------------ evaluation
    def evaluation(self, x: np.ndarray, jacobian: bool) -> fam.Evaluation:
        """The shared per-slot evaluations at x (see :class:`repro.motion.families.Evaluation`)."""
        prob = self.prob
        P = self.P_of(x)
        ev = fam.Evaluation(P, jacobian)
        need_t = any(n in self.by_name for n in ("torque", "force"))
        if need_t:
            if jacobian:
                v, ev.torque_blocks = prob.torque.jacobian_blocks(P)
            else:
                v = prob.torque.values(P)
            ev.torque = v.coefficients
        if "drift" in self.by_name:
            if jacobian:
                ev.pose, ev.pose_blocks = prob.pose.jacobian_blocks(P)
            else:
                ev.pose = prob.pose.values(P)
        if "collision" in self.by_name:
            if jacobian:
                ev.dist, ev.dist_blocks = prob.distances.jacobian_blocks(P)
            else:
                ev.dist = prob.distances.values(P)
        if self.cost_kind == "torque":
            if self.cost_poly is prob.torque and need_t:
                ev.extras["cost"] = (ev.torque, ev.torque_blocks)
            elif jacobian:
                v, B = self.cost_poly.jacobian_blocks(P)
                ev.extras["cost"] = (v.coefficients, B)
            else:
                ev.extras["cost"] = (self.cost_poly.values(P).coefficients, None)
        return ev

    def evaluate(self, x: np.ndarray, jacobian: bool) -> dict[str, Any]:
        """Cost (unscaled), g (scaled rows) and, with ``jacobian``, the Jacobian values in
        CSC order, the cost gradient and the Gauss–Newton Hessian (free × free)."""
        ev = self.evaluation(x, jacobian)
        out: dict[str, Any] = {"P": ev.P}
        out["g"] = (np.concatenate([f.values(ev) for f in self.families]) if self.families
                    else np.zeros(0))
        if jacobian:
            parts = [f.jacobian(ev)[self._keep[f.name]] for f in self.families]
            out["jac"] = np.concatenate(parts)[self._perm] if parts else np.zeros(0)
        self._cost(ev, out, jacobian)
        return out

    def _cost(self, ev: fam.Evaluation, out: dict, jacobian: bool) -> None:
        prob = self.prob
        if self.cost_kind == "acceleration":
            p = ev.P.reshape(-1)
            Hp = self._acc_H @ p
            out["cost"] = float(p @ Hp)
            if jacobian:
                out["grad"] = 2.0 * Hp[self.free]
                out["hess"] = 2.0 * self._acc_H[np.ix_(self.free, self.free)]
            return
        C, B = ev.extras["cost"]
        na = self.n_act
        gam = C[..., :na]
        out["cost"] = float(np.einsum("ikr,ikl,ilr->", gam, self.H, gam))
        if not jacobian:
            return
        first = np.asarray(self.cost_poly.first_ctrl)
        Jg = B[:, :, :na]  # (N, k, na, d1, nq)
        HC = np.einsum("ikl,ilr->ikr", self.H, gam)
        gw = 2.0 * np.einsum("ikr,ikrcj->icj", HC, Jg)
        W = self.d1 * self.nq
        grad = np.zeros(prob.n_params)
        hess = np.zeros((prob.n_params, prob.n_params))
        k1 = gam.shape[1]
        for i in range(gam.shape[0]):
            a = first[i] * self.nq
            grad[a:a + W] += gw[i].ravel()
            Bi = Jg[i].reshape(k1, na, W)
            HB = np.einsum("kl,lrw->krw", self.H[i], Bi)
            hess[a:a + W, a:a + W] += 2.0 * Bi.reshape(-1, W).T @ HB.reshape(-1, W)
        out["grad"] = grad[self.free]
        out["hess"] = hess[np.ix_(self.free, self.free)]

    # ------------------------------------------------------------------ curvature
    def constraint_hessian(self, x: np.ndarray, lam: np.ndarray) -> np.ndarray:
        """Σ λ_r ∇² g_r over the drift and collision rows (free × free): exact for the
        interpolants / samples of the kinematic rows (values y(q(t_node)) with q linear in
        P: Σ_node B_nodeᵀ ∇²_q(μ_node · y) B_node, ∇²_q from CasADi on the generic
        kinematics, built once).  No curvature of the torque and force rows."""
        prob = self.prob
        P = self.P_of(x)
        lam = np.asarray(lam, dtype=float).ravel()
        Hfull = np.zeros((prob.n_params, prob.n_params))
        for name in ("drift", "collision"):
            f = self.by_name.get(name)
            if f is None:
                continue
            sl = self.slices[name]
            rowid = f.rowid
            L = np.where(rowid >= 0, lam[sl][np.maximum(rowid, 0)], 0.0)  # (S, m, n_out)
            if not np.any(L):
                continue
            poly = f.poly
            cheb = poly.cheb if hasattr(poly, "cheb") else poly._cheb
            Wm, Bn = cheb._W, cheb._B  # (S, k, j), (S, j, c)
            mu = np.einsum("imr,ikm,ikj->ijr", L, f.T, Wm) * f.scale_rows[None, None, :]
            Q = cheb.node_configurations(P)  # (S, j, nq)
            fh = self._kin_hessian(name, Q.shape[0] * Q.shape[1])
            Hq = np.asarray(fh(Q.reshape(-1, self.nq).T, mu.reshape(-1, mu.shape[-1]).T))
            Hq = Hq.reshape(self.nq, -1, self.nq).transpose(1, 0, 2).reshape(
                Q.shape[0], Q.shape[1], self.nq, self.nq)
            first = np.asarray(cheb.first_ctrl)
            Wd = self.d1 * self.nq
            blocks = np.einsum("ijc,ijd,ijab->icadb", Bn, Bn, Hq).reshape(Q.shape[0], Wd, Wd)
            for i in range(Q.shape[0]):
                a = first[i] * self.nq
                Hfull[a:a + Wd, a:a + Wd] += blocks[i]
        return Hfull[np.ix_(self.free, self.free)]

    def _kin_hessian(self, name: str, n_nodes: int):
        """CasADi map over nodes of (q, μ) -> ∇²_q (μ · y(q)) for the kept pose residual
        rows (``drift``) or the sphere-pair distances (``collision``); built once."""
        import casadi as ca

        cache = self.__dict__.setdefault("_kh", {})
        key = (name, n_nodes)
        if key not in cache:
            from repro.dynamics.collision import distances
            from repro.scalars import taylor

            prob = self.prob
            q = ca.SX.sym("q", self.nq)
            jet = taylor.Jet(np.array([[q[i] for i in range(self.nq)]], dtype=object))
            if name == "drift":
                y = prob.pose.residuals(prob.robot, jet)
            else:
                y = distances(prob.robot, jet, prob.distances.pairs)
            c = np.asarray(y.coefficients)[0]
            Y = ca.vertcat(*[c[k] for k in range(c.shape[-1])])
            lam = ca.SX.sym("mu", Y.shape[0])
            H = ca.hessian(ca.dot(lam, Y), q)[0]
            cache[key] = ca.Function(f"hess_{name}", [q, lam], [ca.densify(H)]).map(n_nodes)
        return cache[key]

    # ------------------------------------------------------------------ reporting
    def violations(self, g: np.ndarray) -> dict[str, float]:
        """Largest scaled bound violation per family (0 = satisfied)."""
        out = {}
        for name, sl in self.slices.items():
            v = np.maximum(g[sl] - self.ubg[sl], self.lbg[sl] - g[sl])
            out[name] = float(max(0.0, v.max())) if v.size else 0.0
        return out

    def worst_rows(self, g: np.ndarray, k: int = 3) -> list[dict]:
        """The ``k`` most violated rows of every family: family, scaled violation, slot,
        time span [s] (interval) or time (sample), output (joint, contact, pair)."""
        prob = self.prob
        _, _, iv = slot_layout(prob)
        out = []
        for f in self.families:
            sl = self.slices[f.name]
            v = np.maximum(g[sl] - self.ubg[sl], self.lbg[sl] - g[sl])
            lab = f.labels()
            for j in np.argsort(v)[::-1][:k]:
                if v[j] <= 0:
                    break
                rec = {"family": f.name, "violation_scaled": float(v[j]),
                       "row": int(sl.start + j), "output": str(lab["output"][j])}
                s = int(lab["slot"][j])
                if s >= 0:
                    rec["slot"] = s
                    i = int(iv[s])
                    rec["t_s"] = ((float(prob.torque.times[s]),) * 2 if prob.method == "grid"
                                  else (float(prob.edges[i]), float(prob.edges[i + 1])))
                out.append(rec)
        return out


__all__ = ["Transcription", "slot_layout", "slot_transforms"]
