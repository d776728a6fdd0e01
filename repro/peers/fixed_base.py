"""The ``repro`` side of the peer comparison: a small fixed-base NLP (CasADi / IPOPT).

Kept small on purpose: :mod:`repro.motion` (issue 8) targets floating-base
multi-contact scenarios; this module is the fixed-base special case for the
problems of :mod:`repro.peers.problems` and can be merged into it later.  It
assembles components only:

* variables: the control points P (n_ctrl, n) of the problem's
  :class:`repro.curves.bspline.BSpline` (x = P.reshape(-1), C order);
* rest to rest: P_0 = P_1 = q_start, P_{n-2} = P_{n-1} = q_goal (variable bounds;
  exactly Drake's AddPathPositionConstraint / AddPathVelocityConstraint at s = 0, 1);
* position limits: bounds on every control point; velocity limits: the rows of
  :meth:`BSpline.limit_constraints` on the derivative control points (both the
  convex hull, paper §1, and what Drake's AddPositionBounds/AddVelocityBounds do);
* torques, on interval edges refining the knot spans (``per_span`` intervals
  per span): the order-n Taylor polynomial of τ(t) about each interval start
  (CasADi jets of the generic RNEA :func:`repro.dynamics.rnea` through the
  span's Taylor map, :func:`repro.dynamics.paths.interval_taylor_maps`; one
  interval's graph, ``Function.map`` over the intervals), converted to
  Bernstein coefficients (:func:`repro.bounds.bernstein.conversion_matrix`) and kept
  within the limits (Eqs. 2-5, the rows of :class:`repro.bounds.TaylorBernstein`);
  ``taylor_model``: the same rows with the limits tightened per interval by the
  rigorous remainder margins, in :func:`repro.bounds.certified_margin_loop`
  until :func:`repro.bounds.certify` proves the limits;
* cost: ∫_0^T Σ q̈² dt = x^T (G ⊗ I) x, G = :meth:`BSpline.gram` (2), identical to
  the quadratic cost given to Drake.

IPOPT (CasADi's, MUMPS) with the exact Hessian of the Lagrangian (CasADi AD);
rows scaled by the torque limits.
"""

from __future__ import annotations

import time
from typing import Any

import casadi as ca
import numpy as np

from repro.bounds import bernstein
from repro.errors import InputError, NotFoundError, SolverError
from repro.peers.problems import PeerProblem, initial_control_points
from repro.peers.solution import PeerSolution
from repro.peers.verify import interval_edges, torque_function

__all__ = ["FixedBaseNLP", "solve", "METHODS"]

METHODS = ("taylor", "taylor_model")


def _taylor_maps(spline, edges, order: int, expansion: str):
    """(edges, first control point of each interval's window, Taylor maps (N, order + 3,
    degree + 1)) about the interval starts (:func:`repro.dynamics.paths.interval_taylor_maps`)
    or midpoints (same windows: an interval lies inside one knot span)."""
    from repro.dynamics.paths import check_edges, interval_taylor_maps

    e, first, T = interval_taylor_maps(spline, edges, order)
    if expansion == "start":
        return e, first, T
    e, span = check_edges(spline, edges)
    M = spline.taylor_map(0.5 * (e[:-1] + e[1:]), order + 2)  # (N, order + 3, n_ctrl)
    idx = span[:, None] + np.arange(spline.degree + 1)[None, :]
    return e, span, np.take_along_axis(M, idx[:, None, :], axis=2)


class FixedBaseNLP:
    """The transcription of a :class:`PeerProblem` with Taylor-Bernstein torque rows.

    Args:
        prob: the problem.
        order: Taylor order n of the torque polynomials.
        per_span: intervals per knot span (uniform).
        expansion: Taylor expansion point, ``"start"`` of each interval (the
            paper, local time in [0, h]) or ``"mid"`` (local time in [-h/2, h/2]).
        ipopt_options: extra IPOPT options (``{"tol": 1e-8}``, ...).
        expand: let CasADi expand the MX graph to SX (faster evaluations, slower build).

    Attributes:
        edges: interval edges [s]; n_intervals; build_time [s].
    """

    def __init__(self, prob: PeerProblem, order: int = 4, per_span: int = 4,
                 expansion: str = "start", ipopt_options: dict | None = None,
                 expand: bool = True):
        from repro.dynamics import rnea
        from repro.scalars.taylor import sx_jet, to_casadi

        if isinstance(order, bool) or not isinstance(order, int | np.integer) or order < 1:
            raise InputError(f"order must be an integer >= 1, got {order!r}")
        t0 = time.perf_counter()
        self.prob = prob
        self.order = n = int(order)
        self.per_span = int(per_span)
        if expansion not in ("start", "mid"):
            raise InputError(f"expansion must be 'start' or 'mid', got {expansion!r}")
        self.expansion = expansion
        sp = prob.spline
        d, nj = sp.degree, prob.n_joints
        self.edges, first, tmaps = _taylor_maps(sp, interval_edges(prob, per_span), n, expansion)
        N = self.n_intervals = self.edges.size - 1
        h = float(np.diff(self.edges)[0])
        if not np.allclose(np.diff(self.edges), h, rtol=1e-12, atol=0.0):
            raise InputError("edges: expected uniform intervals")
        local = (0.0, h) if expansion == "start" else (-0.5 * h, 0.5 * h)
        conv = bernstein.conversion_matrix(n, interval=local)  # p = a @ conv
        # one interval: window control points and Taylor map -> scaled Bernstein coefficients
        # the Taylor coefficients of q of order > degree vanish inside a knot span: only
        # rows 0..d of the Taylor map are symbolic, the others are exact zeros (CasADi
        # then drops every product with them: a much smaller graph)
        Pw = ca.SX.sym("P", (d + 1) * nj)
        Tw = ca.SX.sym("T", (d + 1) * (d + 1))
        if np.max(np.abs(tmaps[:, d + 1:, :]), initial=0.0) != 0.0:
            raise InputError("Taylor maps of order > degree are not zero")  # never expected
        Qd = ca.mtimes(ca.reshape(Tw, d + 1, d + 1).T, ca.reshape(Pw, nj, d + 1).T)
        Qc = ca.vertcat(Qd, ca.SX.zeros(n + 3 - (d + 1), nj))  # (n + 3, nj)
        k = np.arange(n + 1, dtype=float)
        qj = sx_jet(Qc[0:n + 1, :], n, nj)
        vj = sx_jet(ca.mtimes(ca.diag(ca.DM(k + 1)), Qc[1:n + 2, :]), n, nj)
        aj = sx_jet(ca.mtimes(ca.diag(ca.DM((k + 1) * (k + 2))), Qc[2:n + 3, :]), n, nj)
        tau = ca.reshape(to_casadi(rnea(prob.model, qj, vj, aj)), nj, n + 1)  # [j, k]
        p = ca.mtimes(ca.diag(ca.DM(1.0 / prob.torque_limit)), ca.mtimes(tau, ca.DM(conv)))
        f = ca.Function("taylor_bernstein_interval", [Pw, Tw], [ca.vec(p)])
        fmap = f.map(N, "serial")
        x = ca.MX.sym("x", prob.n_ctrl * nj)
        X = ca.reshape(x, nj, prob.n_ctrl)  # column c = P_c
        W = ca.horzcat(*[ca.vec(X[:, int(c):int(c) + d + 1]) for c in first])
        Tall = ca.DM(np.ascontiguousarray(tmaps[:, :d + 1, :]).reshape(N, -1).T)
        g_tau = ca.vec(fmap(W, Tall))  # index i (n+1) nj + k nj + j
        A, b = sp.limit_constraints(-prob.velocity_limit, prob.velocity_limit, derivative=1)
        A = A.tocoo()
        As = ca.DM.triplet(A.row.tolist(), A.col.tolist(), A.data.tolist(), A.shape[0],
                           A.shape[1])
        scale = np.tile(1.0 / prob.velocity_limit, A.shape[0] // nj)
        g_vel = ca.mtimes(ca.diag(ca.DM(scale)), ca.mtimes(As, x))
        self._vel_ub = b * scale
        K = np.kron(np.asarray(sp.gram(2)), np.eye(nj))
        J = ca.bilin(ca.DM(K), x, x)
        self._n_tau = N * (n + 1) * nj
        self._rows = ca.Function("torque_rows", [x], [g_tau])
        opts = {"ipopt.print_level": 0, "print_time": False, "ipopt.sb": "yes",
                "expand": bool(expand)}
        for key, val in (ipopt_options or {}).items():
            opts[f"ipopt.{key}"] = val
        self.solver = ca.nlpsol("fixed_base", "ipopt",
                                {"x": x, "f": J, "g": ca.vertcat(g_tau, g_vel)}, opts)
        lbx = np.tile(prob.lower, prob.n_ctrl)
        ubx = np.tile(prob.upper, prob.n_ctrl)
        for c, qv in ((0, prob.q_start), (1, prob.q_start), (prob.n_ctrl - 2, prob.q_goal),
                      (prob.n_ctrl - 1, prob.q_goal)):
            lbx[c * nj:(c + 1) * nj] = qv
            ubx[c * nj:(c + 1) * nj] = qv
        self._lbx, self._ubx = lbx, ubx
        self.build_time = time.perf_counter() - t0

    def bernstein_rows(self, P) -> np.ndarray:
        """The torque rows at control points P (n_ctrl, n): Bernstein coefficients of the
        Taylor polynomials divided by the torque limits, shape (N, order + 1, n) [-]."""
        x = np.asarray(P, dtype=float).reshape(-1)
        g = np.asarray(self._rows(x), dtype=float).reshape(-1)
        return g.reshape(self.n_intervals, self.order + 1, self.prob.n_joints)

    def _torque_bounds(self, lower_t, upper_t) -> tuple[np.ndarray, np.ndarray]:
        N, n1, nj = self.n_intervals, self.order + 1, self.prob.n_joints
        lim = self.prob.torque_limit
        lo = np.broadcast_to(-lim, (N, nj)) if lower_t is None else np.asarray(lower_t)
        hi = np.broadcast_to(lim, (N, nj)) if upper_t is None else np.asarray(upper_t)
        if lo.shape != (N, nj) or hi.shape != (N, nj):
            raise InputError(f"lower_t, upper_t: expected shape ({N}, {nj})")
        lo = np.broadcast_to((lo / lim)[:, None, :], (N, n1, nj)).reshape(-1)
        hi = np.broadcast_to((hi / lim)[:, None, :], (N, n1, nj)).reshape(-1)
        return lo, hi

    def run(self, x0: np.ndarray, lower_t=None, upper_t=None) -> dict[str, Any]:
        """One IPOPT solve with per-interval torque limits (N, n_joints) [N·m]
        (default: the problem's limits).  Returns P, success, status, iterations,
        objective, solve_time [s]."""
        lo, hi = self._torque_bounds(lower_t, upper_t)
        lbg = np.concatenate([lo, np.full(self._vel_ub.size, -np.inf)])
        ubg = np.concatenate([hi, self._vel_ub])
        x0 = np.clip(np.asarray(x0, dtype=float).reshape(-1), self._lbx, self._ubx)
        t0 = time.perf_counter()
        res = self.solver(x0=x0, lbx=self._lbx, ubx=self._ubx, lbg=lbg, ubg=ubg)
        elapsed = time.perf_counter() - t0
        st = self.solver.stats()
        P = np.asarray(res["x"], dtype=float).reshape(self.prob.n_ctrl, self.prob.n_joints)
        return {"P": P, "success": bool(st.get("success", False)),
                "status": str(st.get("return_status", "")),
                "iterations": int(st.get("iter_count", -1)), "objective": float(res["f"]),
                "solve_time": elapsed}


def solve(prob: PeerProblem, method: str = "taylor", order: int = 4, per_span: int = 4,
          expansion: str = "start", max_rounds: int = 6, inflate: float = 1.25,
          certify_order: int | None = None, certify_max_depth: int = 6,
          nlp: FixedBaseNLP | None = None, ipopt_options: dict | None = None) -> PeerSolution:
    """Solve ``prob`` with ``repro``'s continuous torque constraints.

    Args:
        prob: the problem.
        method: ``"taylor"`` (the paper: Bernstein coefficients of the order-n
            Taylor polynomial within the limits; no guarantee) or
            ``"taylor_model"`` (the same, limits tightened by the rigorous
            remainder margins until the certificate proves them).
        order: Taylor order n; per_span: intervals per knot span; expansion:
            ``"start"`` (the paper) or ``"mid"`` (see :class:`FixedBaseNLP`).
        max_rounds, inflate, certify_order, certify_max_depth: of
            :func:`repro.bounds.certified_margin_loop` (``taylor_model``).
        nlp: reuse a built :class:`FixedBaseNLP` (same order and per_span).
        ipopt_options: extra IPOPT options.

    Returns:
        :class:`PeerSolution`; ``build_time`` is the CasADi/IPOPT construction,
        ``solve_time`` the solver time (``taylor_model``: the whole loop,
        margins and in-loop certificates included).

    Raises:
        NotFoundError: unknown method.  A failed IPOPT solve is reported as
        ``success=False`` (``taylor``) or raises SolverError inside the loop and is
        reported as a failed solution (``taylor_model``).
    """
    from repro.bounds import certified_margin_loop

    if method not in METHODS:
        raise NotFoundError("method", method, METHODS)
    if nlp is None:
        nlp = FixedBaseNLP(prob, order, per_span, expansion, ipopt_options)
    elif (nlp.order, nlp.per_span, nlp.expansion) != (order, per_span, expansion) \
            or nlp.prob is not prob:
        raise InputError("nlp: built for another problem, order, per_span or expansion")
    x0 = initial_control_points(prob)
    params = {"order": int(order), "intervals": nlp.n_intervals, "expansion": expansion}
    if method == "taylor":
        r = nlp.run(x0)
        return PeerSolution(prob.name, "repro", "taylor", "IPOPT", params, r["P"], r["success"],
                            r["status"], nlp.build_time, r["solve_time"], r["iterations"],
                            r["objective"], prob.duration)
    log: list[dict] = []

    def solve_round(lower_t, upper_t, previous):
        r = nlp.run(x0 if previous is None else previous, lower_t, upper_t)
        log.append(r)
        if not r["success"]:
            raise SolverError(f"IPOPT failed in round {len(log) - 1}: {r['status']}",
                              r["status"])
        return r["P"]

    t0 = time.perf_counter()
    try:
        res = certified_margin_loop(
            solve_round, lambda P: torque_function(prob, P), nlp.edges, -prob.torque_limit,
            prob.torque_limit, order=order, dim=prob.n_joints, expansion=expansion,
            max_rounds=max_rounds, inflate=inflate, certify_order=certify_order,
            certify_max_depth=certify_max_depth)
        status, success = res.status, res.certified
        rounds = res.rounds.to_dict("records")
    except SolverError as err:
        status, success, rounds = f"solver_failed: {err}", False, []
    elapsed = time.perf_counter() - t0
    last = log[-1] if log else {"P": x0, "objective": float("nan"), "status": "no solve"}
    return PeerSolution(
        prob.name, "repro", "taylor_model", "IPOPT", {**params, "rounds": len(log)},
        last["P"], bool(success and last.get("success", False)),
        f"{status} ({last['status']})", nlp.build_time, elapsed,
        int(sum(r["iterations"] for r in log)), float(last["objective"]), prob.duration,
        extra={"rounds": rounds, "ipopt_time": float(sum(r["solve_time"] for r in log))})
