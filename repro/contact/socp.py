"""Contact forces with the exact Coulomb cones (second-order cone program).

``min 1/2 Σ β_i (α_i ‖F_t‖² + F_n²)``  s.t.  ``Σ G_i F_i + D2 = 0``,
``‖F_i^t‖ ≤ μ_i F_i^n`` and ``F_i^n ≥ fmin``.  Two back ends:

* ``"clarabel-native"``: Clarabel's own interface, one solver object per
  stance whose right-hand side is updated between solves (fast path);
* any conic solver installed for cvxpy (``"clarabel"``, ``"scs"``,
  ``"ecos"`` if installed, ...), with D2 a cvxpy ``Parameter`` so the problem
  is canonicalised once per stance.

Both solve the scaled problem (:mod:`repro.contact.scaling`).  Units: [N], [N·m], [m], [s].
"""

from __future__ import annotations

import functools
import time
import warnings
from collections.abc import Sequence

import numpy as np
import scipy.sparse as sp

from repro.contact.contact import Contact, check_contacts, check_wrench, stance_arrays
from repro.contact.scaling import ScaledStance
from repro.contact.solution import ContactSolution, make_solution
from repro.errors import InfeasibleContactError, InputError, NotFoundError, SolverError

#: cvxpy solve() keywords used unless overridden (scaled problem: O(1) unknowns).
CVXPY_OPTIONS: dict[str, dict] = {
    "clarabel": {"tol_gap_abs": 1e-10, "tol_gap_rel": 1e-10, "tol_feas": 1e-10},
    "scs": {"eps_abs": 1e-9, "eps_rel": 1e-9, "max_iters": 200000},
    "ecos": {"abstol": 1e-10, "reltol": 1e-10, "feastol": 1e-10},
}

_INFEASIBLE = ("PrimalInfeasible", "AlmostPrimalInfeasible", "infeasible",
               "infeasible_inaccurate")


@functools.cache
def _usable(solver: str) -> bool:
    """Whether a cvxpy conic solver actually solves a tiny SOCP (installed and licensed)."""
    import cvxpy as cp
    x = cp.Variable(3)
    prob = cp.Problem(cp.Minimize(cp.sum_squares(x)), [cp.SOC(x[2], x[:2]), x[2] >= 1.0])
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            prob.solve(solver=solver)
    except Exception:               # missing licence, broken install, ...
        return False
    return prob.status in ("optimal", "optimal_inaccurate")


def available_socp_solvers() -> list[str]:
    """Backends usable by :class:`ContactSOCP`.

    ``"clarabel-native"`` (if clarabel is installed) and the conic solvers of
    cvxpy that are installed *and usable* (a commercial solver without a
    licence is left out).
    """
    out = []
    try:
        import clarabel  # noqa: F401
        out.append("clarabel-native")
    except ImportError:
        pass
    import cvxpy as cp
    conic = {"CLARABEL", "SCS", "ECOS", "MOSEK", "CVXOPT", "GUROBI", "COPT"}
    out += sorted(s.lower() for s in cp.installed_solvers() if s in conic and _usable(s))
    return out


class ContactSOCP:
    """An exact-cone contact problem built once per stance, solved for many wrenches.

    Args:
        contacts: the stance.
        solver: ``"clarabel-native"`` or a cvxpy conic solver name (case-insensitive).
        fmin: lower bound on the normal forces [N].
        weight: force scale [N] (e.g. m g); default: each wrench's norm.
        **options: solver settings (Clarabel settings or cvxpy solve() keywords).
    """

    def __init__(self, contacts: Sequence[Contact], solver: str = "clarabel-native",
                 fmin: float = 0.0, weight: float | None = None, **options):
        t0 = time.perf_counter()
        self.contacts = check_contacts(contacts)
        avail = available_socp_solvers()
        solver = solver.lower()
        if solver not in avail:
            err = NotFoundError("SOCP solver", solver, avail)
            err.args = (err.args[0] + f" (install it with: pip install {solver.split('-')[0]})",)
            raise err
        if not np.isfinite(fmin) or fmin < 0:
            raise InputError(f"fmin must be a finite force >= 0 [N], got {fmin!r}")
        self.solver, self.fmin, self.weight = solver, float(fmin), weight
        self.options = options if solver == "clarabel-native" else \
            {**CVXPY_OPTIONS.get(solver, {}), **options}
        self._arrays = stance_arrays(self.contacts)
        st = ScaledStance.build(self.contacts)
        self.stance = st
        n = len(self.contacts)
        self.n = n
        wsc = st.weights.ravel() / st.weights.mean()
        if solver == "clarabel-native":
            import clarabel
            rows = [sp.csc_matrix(st.Geq)]
            # F_n - fmin >= 0  :  s = -(-x_n) + (-fmin)  ->  A = -e_n, b = -fmin/s
            En = sp.csc_matrix((np.full(n, -1.0), (np.arange(n), 3 * np.arange(n) + 2)),
                               shape=(n, 3 * n))
            rows.append(En)
            soc = []
            for i in range(n):
                r = np.zeros((3, 3 * n))
                r[0, 3 * i + 2] = -st.mu[i]
                r[1, 3 * i] = -1.0
                r[2, 3 * i + 1] = -1.0
                soc.append(r)
            rows.append(sp.csc_matrix(np.vstack(soc)))
            self._A = sp.vstack(rows).tocsc()
            self._P = sp.diags(wsc).tocsc()
            self._cones = ([clarabel.ZeroConeT(6), clarabel.NonnegativeConeT(n)]
                           + [clarabel.SecondOrderConeT(3)] * n)
            settings = clarabel.DefaultSettings()
            settings.verbose = False
            settings.presolve_enable = False
            settings.input_sparse_dropzeros = False
            settings.tol_gap_abs = settings.tol_gap_rel = 1e-10
            settings.tol_feas = 1e-10
            for k, v in options.items():
                setattr(settings, k, v)
            self._settings = settings
            self._solver = None
            self._clarabel = clarabel
        else:
            import cvxpy as cp
            x = cp.Variable((n, 3))
            self._b = cp.Parameter(6)
            self._lo = cp.Parameter(nonneg=True)
            W = wsc.reshape(n, 3)
            cons = [st.Geq @ cp.reshape(x, (3 * n,), order="C") == self._b,
                    x[:, 2] >= self._lo,
                    cp.SOC(cp.multiply(st.mu, x[:, 2]), x[:, :2], axis=1)]
            self._x = x
            self._prob = cp.Problem(cp.Minimize(0.5 * cp.sum(cp.multiply(W, cp.square(x)))),
                                    cons)
            self._cvx_solver = solver.upper()
        self.build_time = time.perf_counter() - t0

    def solve(self, wrench) -> ContactSolution:
        """Solve for one wrench D2 (6,) [N·m, N].

        Raises:
            InfeasibleContactError: no force inside the exact cones balances it.
            SolverError: another solver failure.
        """
        d2 = check_wrench(wrench)
        b, s = self.stance.scaled_rhs(d2, self.weight)
        lo = self.fmin / s
        t0 = time.perf_counter()
        if self.solver == "clarabel-native":
            n = self.n
            bb = np.concatenate([b, np.full(n, -lo), np.zeros(3 * n)])
            if self._solver is None:
                self._solver = self._clarabel.DefaultSolver(
                    self._P, np.zeros(3 * n), self._A, bb, self._cones, self._settings)
            else:
                self._solver.update(b=bb)
            sol = self._solver.solve()
            solve_time = time.perf_counter() - t0
            status = str(sol.status).split(".")[-1]
            ok = status in ("Solved", "AlmostSolved")
            x = np.array(sol.x) if ok else None
            extras = {"iterations": int(sol.iterations)}
        else:
            self._b.value = b
            self._lo.value = lo
            try:
                self._prob.solve(solver=self._cvx_solver, **self.options)
            except Exception as e:                      # cvxpy.SolverError and friends
                raise SolverError(f"{self.solver} failed: {e}", "error") from e
            solve_time = time.perf_counter() - t0
            status = str(self._prob.status)
            ok = status in ("optimal", "optimal_inaccurate")
            x = np.asarray(self._x.value).ravel() if ok else None
            extras = {}
        if not ok:
            if status in _INFEASIBLE:
                raise InfeasibleContactError(
                    f"{self.solver}: no force inside the exact friction cones with "
                    f"F_n >= {self.fmin} N balances D2={d2}", status)
            raise SolverError(f"{self.solver} did not solve the contact SOCP", status)
        forces = (x * s).reshape(self.n, 3)
        return make_solution(self._arrays, d2, forces, status, self.solver, self.build_time,
                             solve_time, self.fmin, extras)


def solve_socp(contacts: Sequence[Contact], wrench, solver: str = "clarabel-native",
               fmin: float = 0.0, **options) -> ContactSolution:
    """One-shot :class:`ContactSOCP` (build + solve); see it for the arguments."""
    return ContactSOCP(contacts, solver=solver, fmin=fmin, **options).solve(wrench)
