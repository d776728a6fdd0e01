"""Contact forces by a QP: Eq. 9's cost under Newton-Euler and linearised cones.

``min 1/2 Σ β_i (α_i ‖F_t‖² + F_n²)``  s.t.  ``Σ G_i F_i + D2 = 0``,
``F_i`` inside a pyramid of ``facets`` faces (inner = conservative, outer =
relaxed) and ``F_n >= fmin``.  Any backend installed for ``qpsolvers`` can be
named (``qpsolvers.available_solvers``); ``"proxqp-native"`` keeps one
ProxQP object per stance and only updates the right-hand sides between
solves (warm start from the previous solution).  When no inequality is
active the solution equals :func:`repro.contact.closed_form`'s (same cost,
same equality).  Units: [N], [N·m], [m], [s].
"""

from __future__ import annotations

import functools
import time
import warnings
from collections.abc import Sequence

import numpy as np
import qpsolvers
import scipy.sparse as sp

from repro.contact.cones import pyramid_rows
from repro.contact.contact import Contact, check_contacts, check_wrench, stance_arrays
from repro.contact.scaling import ScaledStance
from repro.contact.solution import ContactSolution, make_solution
from repro.errors import InfeasibleContactError, InputError, NotFoundError

NATIVE = ("proxqp-native",)

#: Tolerances used unless overridden (scaled problem: unknowns are O(1)).
DEFAULT_OPTIONS: dict[str, dict] = {
    "proxqp": {"eps_abs": 1e-10, "eps_rel": 0.0},
    "osqp": {"eps_abs": 1e-9, "eps_rel": 1e-9, "polishing": True, "max_iter": 20000,
             "raise_error": False},
    "scs": {"eps_abs": 1e-9, "eps_rel": 1e-9, "max_iters": 100000},
    "clarabel": {"tol_gap_abs": 1e-10, "tol_gap_rel": 1e-10, "tol_feas": 1e-10},
    "highs": {"output_flag": False},
    "daqp": {},
    "quadprog": {},
}


@functools.cache
def _usable(solver: str) -> bool:
    """Whether a qpsolvers backend solves a tiny QP (installed, licensed, working)."""
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            x = qpsolvers.solve_qp(np.eye(2), np.array([1.0, 1.0]), np.array([[1.0, 1.0]]),
                                   np.array([-1.0]), solver=solver,
                                   **DEFAULT_OPTIONS.get(solver, {}))
    except Exception:               # missing licence, broken install, ...
        return False
    return x is not None and bool(np.allclose(x, [-1.0, -1.0], atol=1e-4))


def available_qp_solvers() -> list[str]:
    """Backends usable by :class:`ContactQP`.

    The installed qpsolvers backends that solve a tiny QP (a commercial one
    without a licence is left out), plus the native paths.
    """
    qs = [s for s in sorted(qpsolvers.available_solvers) if _usable(s)]
    return qs + [s for s in NATIVE if "proxqp" in qs]


def _check_solver(solver: str) -> None:
    avail = available_qp_solvers()
    if solver not in avail:
        err = NotFoundError("QP solver", solver, avail)
        err.args = (err.args[0] + f" (install one with: pip install 'qpsolvers[{solver}]')",)
        raise err


class ContactQP:
    """A contact QP built once per stance and solved for many wrenches.

    Args:
        contacts: the stance.
        solver: a qpsolvers backend name, or ``"proxqp-native"``.
        cone: ``"pyramid"`` (linearised Coulomb cone) or ``"none"`` (unilaterality only).
        facets: number of pyramid faces (>= 3).
        inner: inscribed (True) or circumscribed (False) pyramid.
        fmin: lower bound on every normal force [N] (>= 0).
        weight: force scale [N] (e.g. m g); default: the norm of each wrench.
        offset: angle of the first facet [rad] (see :func:`repro.contact.cones.pyramid_facets`).
        **options: solver settings, overriding :data:`DEFAULT_OPTIONS`.

    Attributes:
        build_time: time spent building the matrices [s].
    """

    def __init__(self, contacts: Sequence[Contact], solver: str = "proxqp",
                 cone: str = "pyramid", facets: int = 4, inner: bool = True,
                 fmin: float = 0.0, weight: float | None = None,
                 offset: float | None = None, **options):
        t0 = time.perf_counter()
        self.contacts = check_contacts(contacts)
        _check_solver(solver)
        if cone not in ("pyramid", "none"):
            raise InputError(f"cone must be 'pyramid' or 'none', got {cone!r}")
        if not np.isfinite(fmin) or fmin < 0:
            raise InputError(f"fmin must be a finite force >= 0 [N], got {fmin!r}")
        if weight is not None and not (np.isfinite(weight) and weight > 0):
            raise InputError(f"weight must be a positive force [N], got {weight!r}")
        self.solver, self.cone, self.facets, self.inner = solver, cone, facets, inner
        self.fmin, self.weight = float(fmin), weight
        base = solver.replace("-native", "")
        self.options = {**DEFAULT_OPTIONS.get(base, {}), **options}
        self._arrays = stance_arrays(self.contacts)
        st = ScaledStance.build(self.contacts)
        self.stance = st
        n = len(self.contacts)
        self.n = n
        self._wscale = float(st.weights.mean())
        self.P = np.diag(st.weights.ravel() / self._wscale)
        self.q = np.zeros(3 * n)
        rows = []
        for i in range(n):
            blk = []
            if cone == "pyramid":
                blk.append(pyramid_rows(st.mu[i], facets, inner, offset))
            blk.append(np.array([[0.0, 0.0, -1.0]]))           # -F_n <= -fmin
            rows.append(np.vstack(blk))
        self._rows_per = rows[0].shape[0]
        Gin = np.zeros((n * self._rows_per, 3 * n))
        for i, r in enumerate(rows):
            Gin[i * self._rows_per:(i + 1) * self._rows_per, 3 * i:3 * i + 3] = r
        self.G = Gin
        self._fmin_rows = np.arange(n) * self._rows_per + self._rows_per - 1
        self.A = st.Geq
        if base in qpsolvers.sparse_solvers and base not in qpsolvers.dense_solvers:
            self._mats = (sp.csc_matrix(self.P), sp.csc_matrix(self.G), sp.csc_matrix(self.A))
        else:
            self._mats = (self.P, self.G, self.A)
        self._native = None
        self._last = None
        if solver == "proxqp-native":
            import proxsuite
            qp = proxsuite.proxqp.dense.QP(3 * n, 6, self.G.shape[0])
            qp.settings.eps_abs = self.options.get("eps_abs", 1e-10)
            qp.settings.eps_rel = self.options.get("eps_rel", 0.0)
            qp.init(self.P, self.q, self.A, np.zeros(6), self.G,
                    np.full(self.G.shape[0], -1e20), np.zeros(self.G.shape[0]))
            qp.solve()          # D2 = 0 (x = 0): factorises once; warm start needs a result
            qp.settings.initial_guess = \
                proxsuite.proxqp.InitialGuess.WARM_START_WITH_PREVIOUS_RESULT
            self._native = qp
        self.build_time = time.perf_counter() - t0

    def _h(self, s: float) -> np.ndarray:
        h = np.zeros(self.G.shape[0])
        h[self._fmin_rows] = -self.fmin / s
        return h

    def solve(self, wrench, initvals: np.ndarray | None = None,
              warm_start: bool = True) -> ContactSolution:
        """Solve for one wrench D2 [N·m, N] (world frame, moments about the origin).

        Args:
            wrench: (6,) D2.
            initvals: (n, 3) initial guess of the forces [N]; default: the
                previous solution when ``warm_start``.
            warm_start: reuse the previous solution as initial guess.

        Raises:
            InfeasibleContactError: the solver found no admissible force (status attached).
        """
        d2 = check_wrench(wrench)
        b, s = self.stance.scaled_rhs(d2, self.weight)
        h = self._h(s)
        x0 = None
        if initvals is not None:
            x0 = np.asarray(initvals, dtype=float)
            if x0.shape != (self.n, 3) or not np.all(np.isfinite(x0)):
                raise InputError(f"initvals must be a finite ({self.n}, 3) force array [N]")
            x0 = x0.ravel() / s
        elif warm_start and self._last is not None:
            x0 = self._last * self._last_s / s
        t0 = time.perf_counter()
        if self._native is not None:
            import proxsuite
            qp = self._native
            qp.update(b=b, u=h)
            if x0 is not None:
                qp.solve(x0, None, None)
            else:
                qp.solve()
            status = str(qp.results.info.status).split(".")[-1]
            extras = {"iterations": int(qp.results.info.iter), "cold_retry": False}
            if status != "PROXQP_SOLVED":
                # warm starts from a distant previous result can end in a false
                # infeasibility verdict: retry once from scratch before concluding
                IG = proxsuite.proxqp.InitialGuess
                qp.settings.initial_guess = IG.EQUALITY_CONSTRAINED_INITIAL_GUESS
                qp.solve()
                qp.settings.initial_guess = IG.WARM_START_WITH_PREVIOUS_RESULT
                status = str(qp.results.info.status).split(".")[-1]
                extras = {"iterations": int(qp.results.info.iter), "cold_retry": True}
            solve_time = time.perf_counter() - t0
            found = status == "PROXQP_SOLVED"
            x = np.array(qp.results.x) if found else None
        else:
            P, G, A = self._mats
            problem = qpsolvers.Problem(P, self.q, G, h, A, b)
            sol = qpsolvers.solve_problem(problem, solver=self.solver, initvals=x0,
                                          **self.options)
            solve_time = time.perf_counter() - t0
            found = bool(sol.found) and sol.x is not None and bool(np.all(np.isfinite(sol.x)))
            status = "solved" if found else "not found"
            x = sol.x if found else None
            extras = {k: v for k, v in (sol.extras or {}).items()
                      if isinstance(v, int | float | str)}
        if not found:
            self._last = None
            raise InfeasibleContactError(
                f"{self.solver}: no force inside the {'inner' if self.inner else 'outer'} "
                f"{self.facets}-facet pyramids with F_n >= {self.fmin} N balances D2={d2}",
                status)
        self._last, self._last_s = x, s
        forces = (x * s).reshape(self.n, 3)
        return make_solution(self._arrays, d2, forces, status, self.solver, self.build_time,
                             solve_time, self.fmin, extras)


def solve_qp(contacts: Sequence[Contact], wrench, solver: str = "proxqp",
             cone: str = "pyramid", facets: int = 4, inner: bool = True,
             fmin: float = 0.0, initvals: np.ndarray | None = None,
             **options) -> ContactSolution:
    """One-shot :class:`ContactQP` (build + solve); see it for the arguments."""
    qp = ContactQP(contacts, solver=solver, cone=cone, facets=facets, inner=inner,
                   fmin=fmin, **options)
    return qp.solve(wrench, initvals=initvals)
