"""The motion NLP of a :class:`repro.motion.problem.Problem`: row families stacked into
one sparse, scaled problem over the free control points.

    min_x  C(x) / c_ref      s.t.  lbg <= g(x) <= ubg,   lbx <= x <= ubx

x are the B-spline control points not fixed by the boundary postures (C order of
``P.reshape(-1)``, fixed entries removed).  ``g`` stacks the families of
:mod:`repro.motion.families` in a fixed order (velocity, torque, force, drift, collision,
environment); each family's Jacobian has a structural pattern fixed at build time, and the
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
(drift, collision, environment: Σ λ_r ∇² g_r through the generic kinematics in CasADi; their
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
        check: run the equality count / rank check (:meth:`check_equalities`).
        row_active: family name -> bool mask over its rows: only those rows enter g (the
            exchange method of ``constraints.exchange``); absent families: every row.
        environment_active: (S, n_rows) bool, the (slot, robot–environment row) rows
            imposed on the candidates ``prob.environment.choice`` selects (None: none).

    Attributes:
        families: the row families in g order; slices: family name -> slice of g;
        lbg, ubg: scaled bounds; nx (free variables), ng (rows), nnz (Jacobian entries);
        sparsity: (indptr, indices) of the CSC Jacobian over the free variables.
    """

    ORDER = ("velocity", "torque", "force", "drift", "collision", "environment")
    #: Families with the exact curvature of their rows (:meth:`constraint_hessian`).
    KINEMATIC = ("drift", "collision", "environment")

    def __init__(self, prob: Problem, collision_active: np.ndarray | None = None,
                 drift_tolerance: float | None = None, check: bool = True,
                 row_active: dict[str, np.ndarray] | None = None,
                 environment_active: np.ndarray | None = None):
        self.prob = prob
        sc = prob.scenario
        cons = sc.constraints
        robot = prob.robot
        self.nq, self.d1 = robot.nq, prob.spline.degree + 1
        self.n_act = robot.n_actuated
        self.qp = prob.forced is not None
        self.layout = fam.ForceLayout(prob) if self.qp else None
        self.n_force = self.layout.n if self.qp else 0
        self.free_p = ~prob.fixed.reshape(-1)
        self.nx_p = int(self.free_p.sum())
        self.free = np.concatenate([self.free_p, np.ones(self.n_force, dtype=bool)])
        self.nx = self.nx_p + self.n_force
        self.col_map = np.full(prob.n_params + self.n_force, -1)
        self.col_map[self.free] = np.arange(self.nx)
        T_rows, T_kin = slot_transforms(prob)
        stance, active, _ = slot_layout(prob)
        first = np.asarray(prob.torque.first_ctrl)
        what = ("values at the samples" if prob.method == "grid"
                else "Bernstein coefficients")
        self.families: list[fam.RowFamily] = []
        npar = prob.n_params
        if cons["velocity_limits"]:
            self.families.append(fam.VelocityRows(prob))
        if self.qp:
            if cons["torque_limits"]:
                self.families.append(fam.ForcedTorqueRows(prob, self.layout, npar))
            if cons["friction"]:
                self.families.append(fam.ForceVariableRows(prob, self.layout, npar))
            self.families.append(fam.BalanceRows(prob, self.layout, npar))
        else:
            if cons["torque_limits"]:
                self.families.append(fam.TorqueRows(prob, T_rows, first, what))
            if cons["friction"] and prob.contact_model.n_wrench:
                self.families.append(fam.ForceRows(prob, T_rows, first, stance, what))
        eps = float(cons["drift_tolerance"] if drift_tolerance is None else drift_tolerance)
        self.drift_tolerance = eps
        mode = cons["contact"]
        if prob.pose is not None and mode == "bernstein" and active.any():
            self.families.append(fam.DriftRows(prob, T_kin, active, eps))
        elif prob.pose is not None and mode == "edges":
            self.families.append(fam.EdgeContactRows(prob, prob.edge_pose, prob.edge_active,
                                                     eps))
        elif prob.pose is not None and mode == "eq6":
            if prob.method == "grid":
                raise InputError("constraints.contact: 'eq6' constrains the coefficients of "
                                 "the interval polynomials; method 'grid' has none")
            self.families.append(fam.Eq6Rows(prob, prob.pose_active, eps))
        if prob.distances is not None and collision_active is not None:
            self.families.append(fam.CollisionRows(prob, T_kin, collision_active,
                                                   cons["collision_margin"]))
        if prob.environment is not None and environment_active is not None:
            self.families.append(fam.EnvironmentRows(prob, T_kin, environment_active))
        self.by_name = {f.name: f for f in self.families}
        self.row_active = {k: np.asarray(v, dtype=bool) for k, v in (row_active or {}).items()
                           if k in self.by_name}
        for k, m in self.row_active.items():
            if m.shape != (self.by_name[k].n_rows,):
                raise InputError(f"row_active[{k!r}]: expected {self.by_name[k].n_rows} rows, "
                                 f"got {m.shape}")
        self._assemble()
        self.n_equalities = 0
        self.equality_rank = 0
        # cost
        self.cost_kind = sc.cost["kind"]
        self.cost_poly = prob.forced if self.qp else prob.cost_torque
        h = np.diff(prob.edges)
        k1 = (prob.forced.k_gamma if self.qp else self.cost_poly.order + 1) \
            if self.cost_kind == "torque" else 0
        self.w_force = float(cons["force_regularization"]) if self.qp else 0.0
        if self.qp:
            from repro.bounds.bernstein import bernstein_gram

            self._Gf = np.stack([bernstein_gram(prob.order, hi) for hi in h])  # (N, n1, n1)
        kk = np.arange(k1)
        self.H = h[:, None, None] ** (kk[:, None] + kk[None, :] + 1) / (
            kk[:, None] + kk[None, :] + 1)
        if self.cost_kind == "acceleration":
            nb = robot.n_base
            G = prob.spline.gram(2)
            mask = np.zeros(self.nq)
            mask[nb:] = 1.0
            self._acc_H = np.kron(G, np.diag(mask))  # full (n_params, n_params)
        if check and any(f.kind == "equality" for f in self.families):
            self.check_equalities()

    # ------------------------------------------------------------------ structure
    def _assemble(self) -> None:
        lb, ub, R, C = [], [], [], []
        self.slices: dict[str, slice] = {}
        self._keep: dict[str, np.ndarray] = {}
        r0 = 0
        self._row_sel: dict[str, np.ndarray] = {}
        for f in self.families:
            rows, cols = f.pattern()
            k = self.free[cols] if cols.size else np.zeros(0, bool)
            n = f.n_rows
            act = self.row_active.get(f.name)
            if act is not None:  # a subset of the rows: renumber them
                new = np.full(n, -1)
                new[act] = np.arange(int(act.sum()))
                k = k & act[rows]
                rows = new[rows]
                self._row_sel[f.name] = np.flatnonzero(act)
                n = int(act.sum())
            self._keep[f.name] = np.flatnonzero(k)
            R.append(r0 + rows[k])
            C.append(self.col_map[cols[k]])
            sel = self._row_sel.get(f.name)
            lb.append(f.lb if sel is None else f.lb[sel])
            ub.append(f.ub if sel is None else f.ub[sel])
            self.slices[f.name] = slice(r0, r0 + n)
            r0 += n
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

    def check_equalities(self) -> None:
        """Equality rows vs degrees of freedom, and the rank of their Jacobian at the guess.

        Rows that depend on control points fixed by the boundary postures only (e.g. a
        foot's pose at t = 0) are dropped when the postures satisfy them.

        Raises:
            OverdeterminedError: more equality rows than free variables, rows violated by
                the boundary postures, or a rank-deficient equality Jacobian (redundant
                rows, e.g. every point of a rigid contact instead of its pose), with the
                numbers.
        """
        from repro.errors import OverdeterminedError

        prob = self.prob
        eq = np.flatnonzero(self.lbg == self.ubg)
        fams = ", ".join(f"{f.name}: {f.n_rows}" for f in self.families if f.kind == "equality")
        self.n_equalities = int(eq.size)
        if eq.size > self.nx:
            forces = f", {self.n_force} force variables" if self.n_force else ""
            raise OverdeterminedError(
                f"contact equalities: {eq.size} equality rows ({fams}) for {self.nx} free "
                f"variables (n_ctrl x nq = {prob.n_params}, {int(prob.fixed.sum())} fixed by "
                f"the boundary postures{forces}): over-determined (IPOPT would stop with "
                f"Not_Enough_Degrees_Of_Freedom). Impose the contact on minimal coordinates "
                f"(constraints.contact = 'bernstein' or 'edges', contact_coordinates = 'pose')")
        x0 = self.x_of(prob.x0)
        v = self.evaluate(x0, True)
        import scipy.sparse as sps

        J = sps.csc_matrix((v["jac"], self.indices, self.indptr),
                           shape=(self.ng, self.nx)).tocsr()[eq].toarray()
        const = np.linalg.norm(J, axis=1) == 0.0
        if const.any():
            bad = const & (np.abs(v["g"][eq] - self.lbg[eq]) > 1e-6)
            if bad.any():
                raise OverdeterminedError(
                    f"contact equalities: {int(bad.sum())} rows depend only on control "
                    f"points fixed by the boundary postures and are violated by them: the "
                    f"boundary postures do not put the contacts on their targets")
            self.lbg[eq[const]], self.ubg[eq[const]] = -np.inf, np.inf
            J, eq = J[~const], eq[~const]
            self.n_equalities = int(eq.size)
        if eq.size == 0:
            return
        s = np.linalg.svd(J, compute_uv=False)
        rank = int(np.sum(s > 1e-9 * max(s.max(), 1.0)))
        self.equality_rank = rank
        if rank < eq.size:
            raise OverdeterminedError(
                f"contact equalities: {eq.size} rows ({fams}) but their Jacobian has rank "
                f"{rank} at the initial guess ({self.nx} free variables): {eq.size - rank} "
                f"redundant rows (e.g. every point of a rigid contact instead of its pose). "
                f"Use constraints.contact_coordinates = 'pose'")

    def _sel(self, f, v: np.ndarray) -> np.ndarray:
        s = self._row_sel.get(f.name)
        return v if s is None else v[s]

    def refresh_bounds(self) -> None:
        """Re-read every family's bounds (after a family's ``set_slot_bounds``)."""
        self.lbg = np.concatenate([self._sel(f, f.lb) for f in self.families]) \
            if self.families else np.zeros(0)
        self.ubg = np.concatenate([self._sel(f, f.ub) for f in self.families]) \
            if self.families else np.zeros(0)

    def all_rows(self, ev: fam.Evaluation) -> dict[str, np.ndarray]:
        """Every row of every family (the inactive ones of the exchange too), scaled, with
        the families' own bounds: name -> (values, lb, ub)."""
        return {f.name: (f.values(ev), f.lb, f.ub) for f in self.families}

    def summary(self) -> pd.DataFrame:
        """The row families (family, kind, rows, rows imposed (the exchange method's set;
        = rows otherwise), unit, description)."""
        recs = []
        for f in self.families:
            d = f.describe()
            sl = self.slices[f.name]
            d["rows_imposed"] = sl.stop - sl.start
            recs.append(d)
        cols = ["family", "kind", "rows", "rows_imposed", "unit", "description"]
        return pd.DataFrame(recs, columns=cols)

    # ------------------------------------------------------------------ variables
    def P_of(self, x: np.ndarray) -> np.ndarray:
        """Control points (n_ctrl, nq) of the free variables x [m, rad]."""
        P = self.prob.x0.reshape(-1).copy()
        P[self.free_p] = np.asarray(x, dtype=float).ravel()[:self.nx_p]
        return P.reshape(self.prob.spline.n_ctrl, self.nq)

    def forces_of(self, x: np.ndarray) -> np.ndarray:
        """(N, n + 1, k_max, c) force Bernstein coefficients [N] of x (``qp_forces``)."""
        if not self.qp:
            raise InputError("forces_of: the forces are not variables here "
                             "(constraints.forces = 'closed_form')")
        return self.layout.forces(np.asarray(x, dtype=float).ravel()[self.nx_p:])

    def force_start(self, P: np.ndarray) -> np.ndarray:
        """(N, n + 1, k_max, c) the closed form of motion P: on every interval K_local ·
        Bern(D2[wrench_rows]) (K constant per interval, so this is the closed form's own
        polynomial) [N]."""
        prob = self.prob
        fp = prob.forced
        _, Wr = fp.values(np.asarray(P, dtype=float).reshape(prob.spline.n_ctrl, self.nq),
                          np.zeros(self.layout.index.shape))
        B = conversion_matrix(prob.order, np.diff(prob.edges))
        d2b = np.einsum("ikm,ikr->imr", B, Wr[..., list(prob.contact_model.wrench_rows)])
        F = np.zeros(self.layout.index.shape)
        c = fp.n_comp
        for i in range(prob.n_intervals):
            K = prob.interval_stance[i].K_local
            k = K.shape[0] // c
            F[i, :, :k] = (d2b[i] @ K.T).reshape(-1, k, c)
        return F

    def forces_by_point(self, F: np.ndarray) -> np.ndarray:
        """(N, n + 1, n_points, c) the force coefficients F (N, n + 1, k_max, c) over the
        problem's contact points (zeros where a point is not in contact) [N]."""
        prob = self.prob
        out = np.zeros((F.shape[0], F.shape[1], len(prob.points), F.shape[3]))
        for i in range(F.shape[0]):
            idx = prob.phases[prob.interval_phase[i]].point_index
            out[i, :, idx] = np.moveaxis(F[i, :, :len(idx)], 1, 0)
        return out

    def forces_from_points(self, Fp: np.ndarray, points: list | None = None) -> np.ndarray:
        """Inverse of :meth:`forces_by_point`: (N, n + 1, k_max, c) from coefficients over
        points [N] — the problem's contact points, or the ``points`` of a forces file
        (dicts with ``contact_frame`` and ``local``, e.g. every point of the robot)."""
        prob = self.prob
        Fp = np.asarray(Fp, dtype=float)
        if points is not None:
            where = [next(j for j, p in enumerate(points)
                          if p["contact_frame"] == pt.contact_frame
                          and np.allclose(p["local"], pt.local)) for pt in prob.points]
            Fp = Fp[:, :, where]
        F = np.zeros(self.layout.index.shape)
        for i in range(F.shape[0]):
            idx = prob.phases[prob.interval_phase[i]].point_index
            F[i, :, :len(idx)] = Fp[i][:, idx]
        return F

    def x_of(self, P: np.ndarray, forces: np.ndarray | None = None) -> np.ndarray:
        """Free variables of control points P (and, with ``qp_forces``, of the force
        coefficients ``forces``, default the closed form of P)."""
        P = np.asarray(P, dtype=float)
        if P.size != self.prob.n_params:
            raise InputError(f"P: expected {self.prob.n_params} entries, got {P.size}")
        xp = P.reshape(-1)[self.free_p].copy()
        if not self.qp:
            return xp
        F = self.force_start(P) if forces is None else forces
        return np.concatenate([xp, self.layout.variables(F)])

    def bounds_x(self) -> tuple[np.ndarray, np.ndarray]:
        """(lbx, ubx) of the free variables (force variables unbounded)."""
        inf = np.full(self.n_force, np.inf)
        return (np.concatenate([self.prob.lbx.reshape(-1)[self.free_p], -inf]),
                np.concatenate([self.prob.ubx.reshape(-1)[self.free_p], inf]))

    # ------------------------------------------------------------------ evaluation
    def evaluation(self, x: np.ndarray, jacobian: bool) -> fam.Evaluation:
        """The shared per-slot evaluations at x (see :class:`repro.motion.families.Evaluation`)."""
        prob = self.prob
        P = self.P_of(x)
        ev = fam.Evaluation(P, jacobian)
        if self.qp:
            ev.extras["xf"] = np.asarray(x, dtype=float).ravel()[self.nx_p:]
            ev.forces = self.layout.forces(ev.extras["xf"])
            if jacobian:
                out = prob.forced.jacobian_blocks(P, ev.forces)
                ev.forced_gamma, ev.forced_wrench = out[0], out[1]
                ev.forced_blocks = out[2:]
            else:
                ev.forced_gamma, ev.forced_wrench = prob.forced.values(P, ev.forces)
            if self.cost_kind == "torque":
                ev.extras["cost"] = (ev.forced_gamma, None if not jacobian
                                     else ev.forced_blocks)
            need_t = False
        else:
            need_t = any(n in self.by_name for n in ("torque", "force"))
        if need_t:
            if jacobian:
                v, ev.torque_blocks = prob.torque.jacobian_blocks(P)
            else:
                v = prob.torque.values(P)
            ev.torque = v.coefficients
        if "contact_edges" in self.by_name:
            if jacobian:
                ev.extras["edge_pose"], ev.extras["edge_pose_blocks"] = \
                    prob.edge_pose.jacobian_blocks(P)
            else:
                ev.extras["edge_pose"] = prob.edge_pose.values(P)
        if "drift" in self.by_name or "contact_eq6" in self.by_name:
            if jacobian:
                ev.pose, ev.pose_blocks = prob.pose.jacobian_blocks(P)
            else:
                ev.pose = prob.pose.values(P)
        if "collision" in self.by_name:
            if jacobian:
                ev.dist, ev.dist_blocks = prob.distances.jacobian_blocks(P)
            else:
                ev.dist = prob.distances.values(P)
        if "environment" in self.by_name:
            if jacobian:
                ev.extras["environment"], ev.extras["environment_blocks"] = \
                    prob.environment.jacobian_blocks(P)
            else:
                ev.extras["environment"] = prob.environment.values(P)
        if self.cost_kind == "torque" and not self.qp:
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
        out["g"] = (np.concatenate([self._sel(f, f.values(ev)) for f in self.families])
                    if self.families else np.zeros(0))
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
        if self.qp:
            self._cost_qp(ev, out, jacobian)
            return
        C, B = ev.extras["cost"]
        na = self.n_act
        gam = C[..., :na]
        out["cost"] = float(np.einsum("ikr,ikl,ilr->", gam, self.H, gam))
        if not jacobian:
            return
        first = np.asarray(self.cost_poly.first_ctrl)
        N, k1 = gam.shape[:2]
        W = self.d1 * self.nq
        Jg = np.ascontiguousarray(B[:, :, :na]).reshape(N, k1, na, W)
        # gradient 2 Jᵀ (H ⊗ I) γ and Gauss–Newton blocks 2 Jᵀ (H ⊗ I) J, batched
        HC = np.matmul(self.H, gam)  # (N, k, na)
        gw = 2.0 * np.matmul(HC.reshape(N, 1, k1 * na), Jg.reshape(N, k1 * na, W))[:, 0]
        HB = np.matmul(self.H, Jg.reshape(N, k1, na * W)).reshape(N, k1 * na, W)
        blocks = 2.0 * np.matmul(np.swapaxes(Jg.reshape(N, k1 * na, W), 1, 2), HB)
        grad = np.zeros(prob.n_params)
        hess = np.zeros((prob.n_params, prob.n_params))
        for i in range(N):
            a = first[i] * self.nq
            grad[a:a + W] += gw[i]
            hess[a:a + W, a:a + W] += blocks[i]
        fp = self.free_p
        out["grad"] = grad[fp]
        out["hess"] = hess[np.ix_(fp, fp)]

    def _cost_qp(self, ev: fam.Evaluation, out: dict, jacobian: bool) -> None:
        """∫‖Γ‖² of the forced Γ polynomials + w_F Σ ∫ Σ_p ‖F_p‖² (exact Gram matrices),
        gradient and Gauss–Newton Hessian over (control points, force variables)."""
        prob = self.prob
        gam = ev.forced_gamma
        F = ev.forces  # (N, n1, km, c)
        reg = float(np.einsum("ijpc,ijl,ilpc->", F, self._Gf, F)) if self.w_force else 0.0
        out["cost"] = float(np.einsum("ikr,ikl,ilr->", gam, self.H, gam)) + self.w_force * reg
        out["force_regularization"] = self.w_force * reg
        if not jacobian:
            return
        BPg, _, BF = ev.forced_blocks
        N, kg, na = gam.shape
        first = np.asarray(prob.forced.first_ctrl)
        Wp = self.d1 * self.nq
        n_all = prob.n_params + self.n_force
        grad = np.zeros(n_all)
        hess = np.zeros((n_all, n_all))
        idx_f = self.layout.index
        scale = self.layout.scale
        for i in range(N):
            fi = idx_f[i].reshape(-1)
            kf = fi >= 0
            cols = np.concatenate([first[i] * self.nq + np.arange(Wp),
                                   prob.n_params + fi[kf]])
            Ji = np.concatenate([BPg[i].reshape(kg * na, Wp),
                                 BF[i].reshape(kg * na, -1)[:, kf] * scale], axis=1)
            Hi = np.kron(self.H[i], np.eye(na))  # rows (k, r) of gam[i].ravel()
            g_i = gam[i].reshape(-1)
            grad[cols] += 2.0 * Ji.T @ (Hi @ g_i)
            hess[np.ix_(cols, cols)] += 2.0 * Ji.T @ Hi @ Ji
            if self.w_force:
                Gk = np.kron(self._Gf[i], np.eye(F.shape[2] * F.shape[3]))  # (j p c) order
                fv = F[i].reshape(-1)
                fc = prob.n_params + fi
                grad[fc[kf]] += (2.0 * self.w_force * scale * (Gk @ fv))[kf]
                hess[np.ix_(fc[kf], fc[kf])] += 2.0 * self.w_force * scale ** 2 * Gk[np.ix_(kf, kf)]
        out["grad"] = grad[self.free]
        out["hess"] = hess[np.ix_(self.free, self.free)]

    # ------------------------------------------------------------------ curvature
    def constraint_hessian(self, x: np.ndarray, lam: np.ndarray) -> np.ndarray:
        """Σ λ_r ∇² g_r over the drift, collision and environment rows (free × free).

        Exact for their
        polynomials (Taylor jets, Chebyshev interpolants or samples of the kinematics:
        each evaluator's ``curvature``, compiled graphs, :mod:`repro.dynamics.jet_graphs`).
        No curvature of the torque and force rows (the Gauss–Newton Hessian)."""
        prob = self.prob
        P = self.P_of(x)
        lam = np.asarray(lam, dtype=float).ravel()
        n_all = prob.n_params + self.n_force
        Hfull = np.zeros((n_all, n_all))
        for name in self.KINEMATIC:
            f = self.by_name.get(name)
            if f is None:
                continue
            sl = self.slices[name]
            rowid = f.rowid
            # multipliers in the family's own row order: the rows the exchange method keeps
            # (row_active) are a subset, the others have multiplier 0
            sel = self._row_sel.get(name)
            lam_f = np.zeros(int(f.n_rows))
            if sel is None:
                lam_f[:sl.stop - sl.start] = lam[sl]
            else:
                lam_f[sel] = lam[sl]
            ok = (rowid >= 0) & (rowid < lam_f.size)
            L = np.where(ok, lam_f[np.clip(rowid, 0, max(lam_f.size - 1, 0))]
                         if lam_f.size else 0.0, 0.0)  # (S, m, n_out)
            if not np.any(L):
                continue
            mu = np.einsum("imr,ikm->ikr", L, f.T) * f.scale_rows[None, None, :]
            blocks = f.poly.curvature(P, mu)  # (S, W, W)
            first = np.asarray(f.poly.first_ctrl)
            Wd = self.d1 * self.nq
            for i in range(blocks.shape[0]):
                a = first[i] * self.nq
                Hfull[a:a + Wd, a:a + Wd] += blocks[i]
        return Hfull[np.ix_(self.free, self.free)]

    def check_exact_hessian(self) -> None:
        """Whether the exact Lagrangian Hessian is available (``solver.hessian = "exact"``):
        every evaluator whose rows enter g (and the cost's) must give its curvature, and
        its Hessian graphs must be small enough (:class:`repro.errors.GraphTooLargeError`
        is raised by the evaluators before building one).

        Raises:
            ScenarioError: naming what has no curvature, or is too large, and why.
        """
        from repro.errors import GraphTooLargeError, ScenarioError

        prob = self.prob
        if self.qp:
            raise ScenarioError("solver.hessian: 'exact' is not offered with forces as "
                                "variables (the forced torque polynomials have no curvature "
                                "graph); use 'gauss-newton'")
        P = prob.x0
        try:
            for ev in {id(e): e for e in (prob.torque, self.cost_poly)}.values():
                ev.curvature(P, np.zeros((ev.n_intervals, ev.order + 1, ev.n_out)))
        except GraphTooLargeError as exc:
            raise ScenarioError(f"solver.hessian: 'exact' needs the Hessian of the "
                                f"{prob.robot.name} dynamics' jets, too large here ({exc}); use "
                                f"'gauss-newton', or method 'chebyshev' whose curvature is of "
                                f"order 0") from None

    def lagrangian_hessian(self, x: np.ndarray, lam_f: float, lam: np.ndarray
                           ) -> np.ndarray:
        """The exact Hessian of the Lagrangian λ_f f + Σ λ_r g_r (free × free): the cost's
        (its Gauss–Newton part plus the curvature of its Γ polynomials weighted by 2 H γ),
        the torque and force rows' (the curvature of the [Γ ; D2] polynomials weighted by
        the multipliers mapped to their coefficients), the kinematic rows'
        (:meth:`constraint_hessian`).  f is scaled by ``1 / cost_ref`` by the caller
        (``lam_f`` includes it)."""
        prob = self.prob
        P = self.P_of(x)
        lam = np.asarray(lam, dtype=float).ravel()
        v = self.evaluate(x, True)
        H = lam_f * v["hess"] + self.constraint_hessian(x, lam)
        n_all = prob.n_params + self.n_force
        Hd = np.zeros((n_all, n_all))

        def scatter(ev, blocks):
            first = np.asarray(ev.first_ctrl)
            Wd = self.d1 * self.nq
            for i in range(blocks.shape[0]):
                a = first[i] * self.nq
                Hd[a:a + Wd, a:a + Wd] += blocks[i]

        na = self.n_act
        tq = prob.torque
        mu = np.zeros((tq.n_intervals, tq.order + 1, tq.n_out))
        f = self.by_name.get("torque")
        if f is not None:
            L = np.zeros(f.n_rows)
            sel = self._row_sel.get("torque")
            lt = lam[self.slices["torque"]]
            L[sel if sel is not None else slice(None)] = lt
            L = L.reshape(f.S, f.m, f.na) / f.tau
            mu[..., :na] += np.einsum("imr,ikm->ikr", L, f.T)
        f = self.by_name.get("force")
        if f is not None:
            L = np.zeros(f.n_rows)
            sel = self._row_sel.get("force")
            L[sel if sel is not None else slice(None)] = lam[self.slices["force"]]
            for A, slots, r0, na_ in f.groups:
                Ls = L[r0:r0 + slots.size * f.m * na_].reshape(slots.size, f.m, na_)
                w = np.einsum("ima,ar->imr", Ls, A)  # weights of the Bernstein rows of D2
                mu[np.ix_(slots, np.arange(mu.shape[1]), f.wrows)] += np.einsum(
                    "imr,ikm->ikr", w, f.T[slots])
        if self.cost_kind == "torque":
            C = self.cost_poly.values(P).coefficients[..., :na]
            mc = np.zeros((C.shape[0], C.shape[1], self.cost_poly.n_out))
            mc[..., :na] = 2.0 * lam_f * np.matmul(self.H, C)
            if self.cost_poly is tq:
                mu += mc
            else:
                scatter(self.cost_poly, self.cost_poly.curvature(P, mc))
        if np.any(mu):
            scatter(tq, tq.curvature(P, mu))
        return H + Hd[np.ix_(self.free, self.free)]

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
            lab = {key: self._sel(f, val) for key, val in f.labels().items()}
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
