"""The one IPOPT driver of the motion NLP: options, callbacks, the :class:`Solution` and
the success rule.

IPOPT (CasADi's build, MUMPS) sees the transcription through CasADi callbacks
(``ca.Callback`` with *eval buffers*: the values and the Jacobian are written straight
into IPOPT's memory, no ``DM`` conversion), one evaluation per iterate cached for the
value / gradient / Jacobian / Hessian calls of that iterate.

Success rule (one for every robot and method): IPOPT's status ``Solve_Succeeded`` is
``"succeeded"``, ``Solved_To_Acceptable_Level`` is ``"acceptable"`` (IPOPT stopped at
``acceptable_tol`` after ``acceptable_iter`` consecutive acceptable iterates; the rows
are then satisfied to ``acceptable_constr_viol_tol``), anything else ``"failed"``.
:attr:`Solution.success` is True for the first two — the verification, not IPOPT's
tolerance, decides whether the motion holds — and the status class is reported
everywhere so a reader sees which one it was.
"""

from __future__ import annotations

import re
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import casadi as ca
import numpy as np
from threadpoolctl import threadpool_limits

from repro.errors import SolverError

#: IPOPT return status -> status class.
STATUS_CLASS = {"Solve_Succeeded": "succeeded", "Solved_To_Acceptable_Level": "acceptable"}


def status_class(status: str) -> str:
    """``"succeeded"``, ``"acceptable"`` or ``"failed"`` for an IPOPT return status."""
    return STATUS_CLASS.get(status, "failed")


@dataclass
class Solution:
    """Outcome of a motion solve (one IPOPT run, or the outer loops' last one with times
    and iterations summed over every run).

    Attributes:
        status: IPOPT return status (e.g. ``"Solve_Succeeded"``; the outer loops append
            their own verdict, e.g. ``"; margin loop not_certified"``).
        status_class: ``"succeeded"`` | ``"acceptable"`` | ``"failed"`` (module doc).
        success: the solve (and its outer loops) succeeded.
        P: control points (n_ctrl, nq) of the last iterate [m, rad].
        cost: unscaled cost (∫‖Γ‖² dt [N²·m²·s] or ∫‖q̈‖² dt [rad²/s³]).
        iterations: IPOPT iterations; solve_time: wall time of the solver calls [s];
        t_function: time in function evaluations (IPOPT's timing statistics, CPU) [s];
        t_linear_algebra: the rest of IPOPT's CPU time (MUMPS and bookkeeping) [s].
        max_violation: largest scaled bound violation per row family at the solution.
        log: path of the (last) IPOPT log file.
        rounds: table of the solves of the outer loops (continuation, exchange, margin).
        extras: timing split, row counts, loop verdicts, ... (documented by the loops).
    """

    status: str
    status_class: str
    success: bool
    P: np.ndarray
    cost: float
    iterations: int
    solve_time: float
    t_function: float
    t_linear_algebra: float
    max_violation: dict[str, float]
    log: str
    rounds: Any = None
    multistart_costs: list[float] = field(default_factory=list)
    extras: dict[str, Any] = field(default_factory=dict)

    def violated(self, tol: float = 1e-6) -> dict[str, float]:
        """The families whose scaled rows are violated by more than ``tol`` at the
        solution (family -> scaled violation)."""
        return {k: v for k, v in self.max_violation.items() if v > tol}


def parse_timing(text: str) -> dict[str, float]:
    """IPOPT's timing statistics: ``key`` = user CPU time [s], ``key_sys`` and
    ``key_wall`` [s] (IPOPT >= 3.14 prints ``cpu (sys: s wall: w)``)."""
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
    m = re.search(r"Number of (?:factorizations|symbolic factorizations)\s*[:=]\s*(\d+)", text)
    if m:
        out["factorizations"] = float(m.group(1))
    return out


# --------------------------------------------------------------------------- callbacks
class Oracle:
    """Caches one evaluation per x (and per level: values, or values + derivatives) of a
    transcription; counts and times the evaluations."""

    def __init__(self, tr, cost_ref: float):
        self.tr, self.cost_ref = tr, float(cost_ref)
        self._key: bytes | None = None
        self._val: dict[str, Any] = {}
        self.t = {"values": 0.0, "jacobian": 0.0, "hessian": 0.0}
        self.n = {"values": 0, "jacobian": 0, "hessian": 0}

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
    """A CasADi callback with fixed sparsities writing its output into the buffer IPOPT
    gives (``fn(*inputs) -> values`` in the output's nonzero order), optionally with a
    Jacobian callback ``jac(name)`` of structural sparsity ``jac_sparsity``."""

    def __init__(self, name: str, sp_in: list, sp_out, fn, jac=None, jac_sparsity=None,
                 names_in: list[str] | None = None, name_out: str | None = None):
        ca.Callback.__init__(self)
        self._sp_in, self._sp_out, self._fn = sp_in, sp_out, fn
        self._jacf, self._jsp = jac, jac_sparsity
        self._names_in, self._name_out = names_in, name_out
        self._nin = [s.nnz() for s in sp_in]
        self.construct(name, {})

    def get_n_in(self): return len(self._sp_in)
    def get_n_out(self): return 1
    def get_sparsity_in(self, i): return self._sp_in[i]
    def get_sparsity_out(self, i): return self._sp_out
    def get_name_in(self, i): return self._names_in[i] if self._names_in else f"i{i}"
    def get_name_out(self, i): return self._name_out or f"o{i}"
    def has_eval_buffer(self): return True

    def eval_buffer(self, arg, res):
        ins = [np.frombuffer(a, dtype=float, count=n) if n else np.zeros(0)
               for a, n in zip(arg, self._nin, strict=True)]
        out = np.frombuffer(res[0], dtype=float, count=self._sp_out.nnz())
        out[:] = self._fn(*ins)
        return 0

    def has_jacobian(self): return self._jacf is not None
    def has_jac_sparsity(self, oind, iind): return self._jsp is not None
    def get_jac_sparsity(self, oind, iind, symmetric): return self._jsp

    def get_jacobian(self, name, inames, onames, opts):
        self._jac = self._jacf(name)
        return self._jac


def callbacks(tr, oracle: Oracle, gauss_newton: bool, damping: float,
              kinematic_curvature: bool = True, exact: bool = False) -> dict[str, _Fn]:
    """The CasADi callbacks (f, g and, for Gauss–Newton or the exact Hessian, the
    Lagrangian Hessian) of a transcription, sharing ``oracle``."""
    nx, ng = tr.nx, tr.ng
    sp = ca.Sparsity(ng, nx, tr.indptr.tolist(), tr.indices.tolist())
    dx = ca.Sparsity.dense(nx, 1)
    one = ca.Sparsity.dense(1, 1)

    def jac_g(name):
        return _Fn(name, [dx, ca.Sparsity.dense(ng, 1)], sp,
                   lambda x, _: oracle(x, True)["jac"])

    def grad_f(name):
        return _Fn(name, [dx, one], ca.Sparsity.dense(1, nx),
                   lambda x, _: oracle(x, True)["grad"] / oracle.cost_ref)

    triu = ca.Sparsity.upper(nx)
    tril = np.tril_indices(nx)  # row-major lower = column-major upper of a symmetric matrix

    def hess(x, p, lam_f, lam_g):
        if exact:
            t0 = time.perf_counter()
            Hm = tr.lagrangian_hessian(x, float(lam_f[0]) / oracle.cost_ref, lam_g)
            oracle.t["hessian"] += time.perf_counter() - t0
            oracle.n["hessian"] += 1
            return Hm[tril]
        Hm = oracle(x, True)["hess"] * (float(lam_f[0]) / oracle.cost_ref)
        if kinematic_curvature:
            t0 = time.perf_counter()
            Hm = Hm + tr.constraint_hessian(x, lam_g)
            oracle.t["hessian"] += time.perf_counter() - t0
            oracle.n["hessian"] += 1
        Hm[np.diag_indices(nx)] += damping
        return Hm[tril]

    cbs = {"f": _Fn("f_motion", [dx], one,
                    lambda x: oracle(x, False)["cost"] / oracle.cost_ref, jac=grad_f),
           "g": _Fn("g_motion", [dx], ca.Sparsity.dense(ng, 1),
                    lambda x: oracle(x, False)["g"], jac=jac_g, jac_sparsity=sp)}
    if gauss_newton or exact:
        cbs["hess"] = _Fn("hess_motion", [dx, ca.Sparsity(0, 1), one,
                                          ca.Sparsity.dense(ng, 1)],
                          triu, hess, names_in=["x", "p", "lam_f", "lam_g"],
                          name_out="triu_hess_gamma_x_x")
    return cbs


def ipopt_options(opts: dict[str, Any], log: Path, show_progress: bool) -> dict[str, Any]:
    """IPOPT options of a scenario's ``[solver]`` table."""
    ip = {"linear_solver": opts["linear_solver"], "max_iter": int(opts["max_iter"]),
          "tol": float(opts["tol"]), "acceptable_tol": float(opts["acceptable_tol"]),
          "print_level": int(opts["print_level"]) if show_progress else 0,
          "output_file": str(log), "file_print_level": 5, "print_timing_statistics": "yes",
          "nlp_scaling_method": "gradient-based", "sb": "yes", "mu_strategy": "adaptive",
          # the Gauss-Newton tail converges linearly: stop after 5 consecutive iterates
          # within acceptable_tol (IPOPT's default waits 15)
          "acceptable_iter": int(opts.get("acceptable_iter", 5)),
          # rows are scaled (drift in mm, torques in fractions of the limit, forces in
          # m g): 1e-3 is 1 um, 0.1 % of a limit, 0.6 N on HRP-2; the verification
          # measures the true values against the stated tolerances
          "constr_viol_tol": float(opts.get("constr_viol_tol", 1e-3))}
    if "acceptable_constr_viol_tol" in opts:
        ip["acceptable_constr_viol_tol"] = float(opts["acceptable_constr_viol_tol"])
    if opts["hessian"] == "limited-memory":
        ip["hessian_approximation"] = "limited-memory"
    if opts.get("derivative_test", "none") != "none":
        ip["derivative_test"] = opts["derivative_test"]
        ip["derivative_test_print_all"] = "yes" if opts["derivative_test_print_all"] else "no"
        ip["derivative_test_tol"] = float(opts["derivative_test_tol"])
        ip["derivative_test_perturbation"] = float(opts["derivative_test_perturbation"])
        ip["point_perturbation_radius"] = float(opts["derivative_test_radius"])
    return ip


class _Iteration(ca.Callback):
    """IPOPT's iteration callback feeding a live progress line.

    ``live`` has the :class:`repro.results.progress.SolveProgress` protocol
    (``on_iteration(it, objective, inf_pr, inf_du)``).  The primal infeasibility is
    computed here from the iterate (max bound violation of the scaled rows and of the
    variables, the quantity of IPOPT's ``inf_pr`` column up to its own scaling); the
    callback receives no dual infeasibility (shown as ``-``).
    """

    def __init__(self, nx: int, ng: int, lbg, ubg, lbx, ubx, live):
        ca.Callback.__init__(self)
        self.nx, self.ng, self.live, self.it = int(nx), int(ng), live, 0
        self.lbg, self.ubg = np.asarray(lbg, float), np.asarray(ubg, float)
        self.lbx, self.ubx = np.asarray(lbx, float), np.asarray(ubx, float)
        self.construct("iteration", {})

    def get_n_in(self):  # noqa: D102
        return ca.nlpsol_n_out()

    def get_n_out(self):  # noqa: D102
        return 1

    def get_name_in(self, i):  # noqa: D102
        return ca.nlpsol_out(i)

    def get_name_out(self, i):  # noqa: D102
        return "ret"

    def get_sparsity_in(self, i):  # noqa: D102
        n = ca.nlpsol_out(i)
        size = {"x": self.nx, "f": 1, "g": self.ng, "lam_x": self.nx, "lam_g": self.ng,
                "lam_p": 0}[n]
        return ca.Sparsity.dense(size, 1)

    def eval(self, arg):  # noqa: D102
        x = np.asarray(arg[0]).ravel()
        g = np.asarray(arg[2]).ravel()
        pr = 0.0
        if g.size:
            pr = max(pr, float(np.max(np.maximum(self.lbg - g, g - self.ubg), initial=0.0)))
        pr = max(pr, float(np.max(np.maximum(self.lbx - x, x - self.ubx), initial=0.0)))
        try:
            self.live.on_iteration(self.it, float(arg[1]), pr, None)
        except Exception:  # noqa: BLE001 - a progress display must never break a solve
            pass
        self.it += 1
        return [0]


def solve(tr, x0: np.ndarray, opts: dict[str, Any], log: Path | None = None,
          show_progress: bool = False, cost_ref: float | None = None,
          live: Any = None) -> Solution:
    """One IPOPT run of a transcription from x0 (free variables).

    A live line (iteration, objective, primal infeasibility, elapsed, and where the
    IPOPT log is) is shown on an interactive terminal when IPOPT's own table is not
    (:class:`repro.results.progress.SolveProgress`; quiet in CI and in pipes), or on
    ``live`` when given (any object with its ``start`` / ``on_iteration`` / ``finish``).

    Args:
        tr: a :class:`repro.motion.transcription.Transcription`.
        x0: initial free variables (clipped into the variable bounds).
        opts: the scenario's solver table (``hessian``: ``"gauss-newton"`` or
            ``"limited-memory"``).
        log: IPOPT log file (default: a temporary file).
        cost_ref: cost scale (default: the cost at x0).
        live: a progress line (default: one on an interactive terminal, see above).
    """
    if opts["hessian"] not in ("gauss-newton", "limited-memory", "exact"):
        raise SolverError(f"solver.hessian: {opts['hessian']!r} is not offered "
                          "(gauss-newton, limited-memory, exact)")
    if log is None:
        log = Path(tempfile.mkdtemp(prefix="repro_ipopt_")) / "ipopt.log"
    lbx, ubx = tr.bounds_x()
    x0 = np.clip(np.asarray(x0, dtype=float), lbx, ubx)
    if cost_ref is None:
        cost_ref = max(tr.evaluate(x0, False)["cost"], 1e-12)
    oracle = Oracle(tr, cost_ref)
    gn = opts["hessian"] == "gauss-newton"
    exact = opts["hessian"] == "exact"
    cbs = callbacks(tr, oracle, gn, float(opts["gauss_newton_damping"]), exact=exact)
    X = ca.MX.sym("x", tr.nx)
    o = {"ipopt": ipopt_options(opts, log, show_progress), "print_time": False,
         "error_on_fail": False}
    if gn or exact:
        o["hess_lag"] = cbs["hess"]
    if live is None and not show_progress:
        from repro.results.progress import SolveProgress, interactive

        if interactive():
            sc = getattr(getattr(tr, "prob", None), "scenario", None)
            label = (f"{sc.name} {sc.constraints['method']}" if sc is not None
                     else "motion")
            live = SolveProgress(label, log_file=log)
    it_cb = None
    if live is not None:
        it_cb = _Iteration(tr.nx, tr.ng, tr.lbg, tr.ubg, lbx, ubx, live)
        o["iteration_callback"] = it_cb
        live.start()
    tc = time.perf_counter()
    solver = ca.nlpsol("motion", "ipopt", {"x": X, "f": cbs["f"](X), "g": cbs["g"](X)}, o)
    t_construct = time.perf_counter() - tc
    t0 = time.perf_counter()
    # numpy's BLAS on one thread while IPOPT runs: the evaluations' small dense products
    # gain nothing from threads, and two BLAS threads competing with MUMPS on a busy
    # 2-core machine made them 10-700x slower (measured: the Gauss-Newton blocks of the
    # quick hrp2 problem 1.26 s -> 0.05 s per evaluation); also makes the sums deterministic
    with threadpool_limits(limits=int(opts.get("blas_threads", 1)), user_api="blas"):
        res = solver(x0=x0, lbx=lbx, ubx=ubx, lbg=tr.lbg, ubg=tr.ubg)
    wall = time.perf_counter() - t0
    st = solver.stats()
    xs = np.asarray(res["x"]).ravel()
    status = str(st.get("return_status", "unknown"))
    cls = status_class(status)
    if live is not None:
        live.finish(status)
    text = log.read_text() if log.exists() else ""
    timing = parse_timing(text)
    t_fun = timing.get("function_evaluations", oracle.t["values"] + oracle.t["jacobian"])
    t_ipopt = timing.get("overall", wall)
    v = tr.evaluate(xs, False)
    extras_qp = {}
    if tr.qp:
        extras_qp = {"forces": tr.forces_by_point(tr.forces_of(xs)),
                     "force_regularization": v.get("force_regularization", 0.0)}
    cost = v["cost"] - v.get("force_regularization", 0.0)  # the motion's ∫‖Γ‖² alone
    return Solution(status, cls, cls != "failed", tr.P_of(xs), cost,
                    int(st.get("iter_count", -1)), wall, t_fun, max(t_ipopt - t_fun, 0.0),
                    tr.violations(v["g"]), str(log),
                    extras={"timing": timing, "x": xs, "g": v["g"],
                            "lam_g": np.asarray(res["lam_g"]).ravel(),
                            "t_setup": max(wall - timing.get("overall_wall", t_ipopt), 0.0),
                            "t_construct": t_construct, "oracle_time": dict(oracle.t),
                            "oracle_calls": dict(oracle.n), "n_rows": tr.ng,
                            "nnz_jacobian": tr.nnz, "cost_ref": cost_ref,
                            "families": tr.summary(), **extras_qp})


__all__ = ["STATUS_CLASS", "Oracle", "Solution", "callbacks", "ipopt_options", "parse_timing",
           "solve", "status_class"]
