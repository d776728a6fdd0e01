"""Experiment ``bspline-hull``: convex-hull joint limits versus sampled limits.

Paper claim (§1, first paragraph): bounding the B-spline control points (and
the control points of the derivative spline) by the joint limits guarantees
the position and velocity limits along the whole motion.

A three-joint trajectory (clamped uniform cubic B-spline, 18 control points,
4 s) starts and ends at rest and must pass through via points chosen so that
the unconstrained minimum-acceleration motion overshoots both the position
and the velocity limits.  It minimises ∫ Σ_j q̈_j² dt, an exact quadratic form
in the control points (Gram matrix, Gauss-Legendre per knot span), under one of
the following limit formulations, each solved as a QP through
``qpsolvers.solve_problem`` (proxqp by default):

* ``hull``: limits on the control points of q and q̇ (the paper);
* ``hull-refined-k``: limits on the control points after k levels of
  knot insertion (extension; the refined control points are a linear map
  R_k of the original ones, so the QP keeps its variables);
* ``sampled-N``: limits at N uniformly spaced times (the usual baseline).

For every variant the true maximum violation of the position and velocity
limits is measured with :meth:`repro.curves.bspline.BSpline.exact_bounds` (critical
points of the piecewise polynomial, no sampling).  The sampled objectives are
lower bounds and the hull objectives upper bounds of the optimum under the
exact continuous constraints, so the table brackets the price of the hull.

A second measurement: the gap between hull bounds and exact bounds versus the
knot-insertion level on seeded random splines, with the fitted log-log slope
against the knot spacing.
"""

from __future__ import annotations

import time
import warnings
from dataclasses import dataclass, field

import numpy as np
import pandas as pd
import qpsolvers
import scipy.sparse as sp
from qpsolvers.exceptions import QPError

from repro.curves.bspline import BSpline
from repro.errors import InputError, NotFoundError
from repro.results.plotting import plt, savefig
from repro.results.progress import progress
from repro.results.tables import write_table

NAME = "bspline-hull"
DESCRIPTION = "component 1: convex-hull (and refined-hull) joint limits vs limits at sampled times"
DEFAULT_SEED = 20100901

#: Solver options giving tight feasibility (qpsolvers' proxqp default eps_abs is 1e-3).
SOLVER_OPTIONS: dict[str, dict] = {
    "proxqp": {"eps_abs": 1e-10, "eps_rel": 0.0},
    "osqp": {"eps_abs": 1e-10, "eps_rel": 1e-10, "polish": True, "max_iter": 200_000},
    "clarabel": {"tol_feas": 1e-10, "tol_gap_abs": 1e-10, "tol_gap_rel": 1e-10},
    "daqp": {},
    "quadprog": {},
    "highs": {},
    "scs": {"eps_abs": 1e-9, "eps_rel": 1e-9},
}

#: Solvers that take sparse matrices natively (the others get dense arrays).
SPARSE_SOLVERS = {"osqp", "clarabel", "scs", "highs"}


@dataclass
class HullProblem:
    """The via-point trajectory problem of the experiment.

    Attributes:
        spline: the B-spline space (degree, n_ctrl, duration [s]).
        q_lower, q_upper: joint position limits [rad], shape (dim,).
        v_max: symmetric joint velocity limits [rad/s], shape (dim,).
        via_times: times of the via points [s], shape (n_via,).
        via_values: joint positions at the via points [rad], shape (n_via, dim).
        q_start, q_end: positions at t = 0 and t = T [rad] (the motion starts
            and ends at rest).
        cost_derivative: r of the cost ∫ Σ_j (d^r q_j/dt^r)² dt (2: acceleration).
    """

    spline: BSpline
    q_lower: np.ndarray
    q_upper: np.ndarray
    v_max: np.ndarray
    via_times: np.ndarray
    via_values: np.ndarray
    q_start: np.ndarray
    q_end: np.ndarray
    cost_derivative: int = 2
    _cache: dict = field(default_factory=dict, repr=False)

    @property
    def dim(self) -> int:
        """Number of joints."""
        return self.q_lower.size

    @property
    def n_var(self) -> int:
        """Number of QP variables (control points × joints)."""
        return self.spline.n_ctrl * self.dim

    def cost_matrix(self) -> np.ndarray:
        """H with ∫ Σ_j (d^r q_j/dt^r)² dt = ½ x^T H x, x = P.reshape(-1) [rad²/s^(2r-1)]."""
        if "H" not in self._cache:
            G = self.spline.gram(self.cost_derivative)
            self._cache["H"] = 2.0 * np.kron(G, np.eye(self.dim))
        return self._cache["H"]

    def objective(self, x: np.ndarray) -> float:
        """∫ Σ_j (d^r q_j/dt^r)² dt of the control points x (flattened, C order)."""
        return float(0.5 * x @ self.cost_matrix() @ x)

    def equalities(self) -> tuple[np.ndarray, np.ndarray]:
        """(A, b) of the via points, the end positions and zero end velocities."""
        s = self.spline
        eye = np.eye(self.dim)
        times = np.concatenate([[0.0], self.via_times, [s.duration]])
        values = np.vstack([self.q_start, self.via_values, self.q_end])
        A = np.vstack([np.kron(s.basis(times, 0), eye),
                       np.kron(s.basis([0.0, s.duration], 1), eye)])
        b = np.concatenate([values.reshape(-1), np.zeros(2 * self.dim)])
        return A, b

    def limit_rows(self, variant: str, param: int = 0) -> tuple[sp.csr_array, np.ndarray]:
        """Inequalities G x <= h of one limit formulation.

        Args:
            variant: ``"hull"`` (param = refinement levels, 0 for the paper's)
                or ``"sampled"`` (param = number of uniformly spaced times, >= 2).
            param: see ``variant``.
        """
        s = self.spline
        if variant == "hull":
            fine, R = s.refinement_matrix(param)
            Rk = sp.kron(R, sp.identity(self.dim), format="csr")
            A0, b0 = fine.limit_constraints(self.q_lower, self.q_upper, 0)
            A1, b1 = fine.limit_constraints(-self.v_max, self.v_max, 1)
            return sp.csr_array(sp.vstack([A0, A1]) @ Rk), np.concatenate([b0, b1])
        if variant == "sampled":
            if param < 2:
                raise InputError(f"the sampled variant needs N >= 2 times, got {param}")
            ts = np.linspace(0.0, s.duration, param)
            eye = sp.identity(self.dim, format="csr")
            B0 = sp.kron(s.basis_sparse(ts, 0), eye)
            B1 = sp.kron(s.basis_sparse(ts, 1), eye)
            G = sp.vstack([B0, -B0, B1, -B1], format="csr")
            h = np.concatenate([np.tile(self.q_upper, param), np.tile(-self.q_lower, param),
                                np.tile(self.v_max, param), np.tile(self.v_max, param)])
            return sp.csr_array(G), h
        raise NotFoundError("limit variant", variant, ["hull", "sampled"])

    def violations(self, P: np.ndarray) -> tuple[float, float]:
        """True maximum violation of the position [rad] and velocity [rad/s] limits over [0, T].

        0 when satisfied; from the exact range of the spline.
        """
        lo, hi = self.spline.exact_bounds(P, 0)
        vlo, vhi = self.spline.exact_bounds(P, 1)
        vp = max(0.0, float(np.max(hi - self.q_upper)), float(np.max(self.q_lower - lo)))
        vv = max(0.0, float(np.max(vhi - self.v_max)), float(np.max(-self.v_max - vlo)))
        return vp, vv


def default_problem(degree: int = 3, n_ctrl: int = 18, duration: float = 4.0) -> HullProblem:
    """The experiment's three-joint problem (limits loosely HRP-2-like magnitudes [rad], [rad/s]).

    Pairs of equal via points near a limit make the minimum-acceleration curve
    bulge beyond it between them; the swings between the pairs push the velocity.
    """
    tv = np.array([0.8, 1.4, 2.4, 3.0])
    qv = np.array([[0.88, 1.08, -1.32], [0.88, 1.08, -1.32],
                   [-0.85, -0.45, 0.65], [-0.85, -0.45, 0.65]])
    return HullProblem(
        spline=BSpline(degree, n_ctrl, duration),
        q_lower=np.array([-1.0, -0.6, -1.5]), q_upper=np.array([1.0, 1.2, 0.8]),
        v_max=np.array([2.0, 2.2, 2.6]),
        via_times=tv * duration / 4.0, via_values=qv,
        q_start=np.zeros(3), q_end=np.array([0.0, 0.3, -0.5]))


@dataclass
class VariantResult:
    """Outcome of one limit formulation (times in [s], violations in [rad], [rad/s])."""

    variant: str
    family: str
    param: int
    n_ineq: int
    found: bool
    status: str
    x: np.ndarray | None
    objective: float
    viol_pos: float
    viol_vel: float
    primal_residual: float
    build_time_s: float
    solve_time_s: float


def solve_variant(problem: HullProblem, family: str, param: int, solver: str = "proxqp",
                  repeats: int = 3) -> VariantResult:
    """Build and solve one variant; median build and solve wall times over ``repeats``.

    A QP that qpsolvers reports as not found (or that the solver refuses, e.g.
    quadprog on the positive semi-definite cost) is returned with ``found=False``,
    status ``"failed..."`` and NaN numbers (never a silent success).
    """
    if solver not in qpsolvers.available_solvers:
        raise NotFoundError("QP solver", solver, qpsolvers.available_solvers)
    A, b = problem.equalities()
    H = problem.cost_matrix()
    q = np.zeros(problem.n_var)
    opts = SOLVER_OPTIONS.get(solver, {})
    if solver in SPARSE_SOLVERS:
        H, A = sp.csc_matrix(H), sp.csc_matrix(A)
    builds, solves, sol = [], [], None
    for _ in range(max(1, repeats)):
        t0 = time.perf_counter()
        G, h = problem.limit_rows(family, param)
        G = sp.csc_matrix(G) if solver in SPARSE_SOLVERS else G.toarray()
        t1 = time.perf_counter()
        qp = qpsolvers.Problem(H, q, G, h, A, b)
        try:
            sol = qpsolvers.solve_problem(qp, solver=solver, **opts)
            error = None
        except QPError as exc:          # e.g. a solver that needs a positive definite H
            sol, error = None, f"{type(exc).__name__}: {exc}"
        t2 = time.perf_counter()
        builds.append(t1 - t0)
        solves.append(t2 - t1)
    if family == "hull":
        name = f"hull-refined-{param}" if param else "hull"
    else:
        name = f"sampled-{param}"
    if sol is None or not sol.found or sol.x is None or not np.all(np.isfinite(sol.x)):
        status = "failed" if error is None else f"failed ({error})"
        return VariantResult(name, family, param, G.shape[0], False, status, None, np.nan,
                             np.nan, np.nan, np.nan, float(np.median(builds)),
                             float(np.median(solves)))
    x = sol.x
    vp, vv = problem.violations(x.reshape(problem.spline.n_ctrl, problem.dim))
    return VariantResult(name, family, param, G.shape[0], True, "optimal", x, problem.objective(x),
                         vp, vv, float(sol.primal_residual()), float(np.median(builds)),
                         float(np.median(solves)))


def hull_gap_study(degree: int, n_ctrl: int, levels: list[int], n_splines: int,
                   rng: np.random.Generator, duration: float = 1.0) -> pd.DataFrame:
    """Mean gap between hull and exact bounds versus refinement level on random splines.

    Control points are i.i.d. standard normal [rad]; the gap of one spline is
    Σ_j (hull_max - exact_max) + (exact_min - hull_min) over its 3 joints.

    Returns:
        Tidy frame: degree, derivative, level, knot_spacing_s, mean_gap, max_gap,
        min_gap (the hull must contain the exact range: min_gap >= 0).
    """
    base = BSpline(degree, n_ctrl, duration)
    Ps = rng.standard_normal((n_splines, n_ctrl, 3))
    rows = []
    for r in (0, 1):
        exact = [base.exact_bounds(P, r) for P in Ps]
        for L in levels:
            fine, R = base.refinement_matrix(L)
            gaps = []
            for P, (lo, hi) in zip(Ps, exact, strict=True):
                hlo, hhi = fine.hull_bounds(R @ P, r)
                gaps.append(float(np.sum(hhi - hi) + np.sum(lo - hlo)))
            gaps = np.array(gaps)
            rows.append({"degree": degree, "derivative": r, "level": L,
                         "knot_spacing_s": fine.span_length, "mean_gap": gaps.mean(),
                         "max_gap": gaps.max(), "min_gap": gaps.min()})
    return pd.DataFrame(rows)


def fit_slope(df: pd.DataFrame, min_level: int) -> float:
    """Least-squares slope of log(mean_gap) against log(knot spacing) for level >= min_level."""
    d = df[df.level >= min_level]
    return float(np.polyfit(np.log(d.knot_spacing_s), np.log(d.mean_gap), 1)[0])


def run(ctx) -> dict:
    """Run the experiment (see the module docstring); returns the summary of run.json."""
    quick = ctx.quick
    solver = "proxqp"
    Ns = [5, 20, 200] if quick else [5, 10, 20, 50, 100, 200]
    ref_levels = [1, 2, 3]
    repeats = 2 if quick else 7
    gap_levels = list(range(0, 5)) if quick else list(range(0, 7))
    gap_splines = 20 if quick else 200
    gap_degrees = [3] if quick else [3, 5]
    slope_min_level = 2
    sweep_n_ctrl = [12, 14, 18] if quick else [10, 12, 14, 16, 18, 20, 24, 30]
    problem = default_problem()
    s = problem.spline
    ctx.config.update({
        "degree": s.degree, "n_ctrl": s.n_ctrl, "duration_s": s.duration, "joints": problem.dim,
        "cost": "integral of squared acceleration (exact Gram matrix)",
        "q_lower_rad": problem.q_lower.tolist(), "q_upper_rad": problem.q_upper.tolist(),
        "v_max_rad_s": problem.v_max.tolist(), "via_times_s": problem.via_times.tolist(),
        "via_values_rad": problem.via_values.tolist(), "q_start_rad": problem.q_start.tolist(),
        "q_end_rad": problem.q_end.tolist(), "solver": solver,
        "solver_options": SOLVER_OPTIONS.get(solver, {}), "sample_counts": Ns,
        "refinement_levels": ref_levels, "timing_repeats": repeats,
        "n_ctrl_sweep": sweep_n_ctrl,
        "gap_study": {"degrees": gap_degrees, "n_ctrl": 10, "levels": gap_levels,
                      "n_splines": gap_splines, "control_points": "iid N(0,1), 3 joints",
                      "slope_fit_min_level": slope_min_level},
    })

    cases = [("hull", 0)] + [("hull", L) for L in ref_levels] + [("sampled", N) for N in Ns]
    results = [solve_variant(problem, fam, p, solver, repeats)
               for fam, p in progress(cases, desc="variants", enabled=ctx.show_progress)]
    densest = next(r for r in results if r.family == "sampled" and r.param == max(Ns))
    rows = []
    for r in results:
        rows.append({
            "variant": r.variant, "family": r.family,
            "refinement_levels": r.param if r.family == "hull" else 0,
            "n_samples": r.param if r.family == "sampled" else 0,
            "n_inequalities": r.n_ineq, "status": r.status,
            "max_pos_violation_rad": r.viol_pos, "max_vel_violation_rad_s": r.viol_vel,
            "objective_rad2_s3": r.objective,
            "objective_ratio_to_densest_sampling": r.objective / densest.objective
            if r.found and densest.found else np.nan,
            "primal_residual": r.primal_residual,
            "build_time_s": r.build_time_s, "solve_time_s": r.solve_time_s,
        })
    df = pd.DataFrame(rows)
    write_table(df, ctx.results_dir / "results.csv", title="bspline-hull: limits on control points "
                "vs sampled times",
                note=(f"{problem.dim} joints, degree {s.degree}, {s.n_ctrl} control points, "
                      f"T = {s.duration} s; minimise ∫ Σ q̈² dt (rad²/s³) with solver {solver}. "
                      "Violations are the true maxima over [0, T] from the exact piecewise-"
                      "polynomial range (not sampled); status 'failed' means the QP was not "
                      f"solved. Times: median of {repeats} repeats (build = constraint matrices; "
                      "solve = qpsolvers call). Sampled objectives are lower bounds, hull "
                      "objectives upper bounds, of the optimum under the exact continuous limits."))

    gap_frames = [hull_gap_study(k, 10, gap_levels, gap_splines,
                                 np.random.default_rng(ctx.seed + k)) for k in gap_degrees]
    gap = pd.concat(gap_frames, ignore_index=True)
    slopes = {}
    for k in gap_degrees:
        for r in (0, 1):
            d = gap[(gap.degree == k) & (gap.derivative == r)]
            slopes[f"degree{k}_derivative{r}"] = fit_slope(d, slope_min_level)
    gap["fitted_slope"] = [slopes[f"degree{a}_derivative{b}"] for a, b in
                           zip(gap.degree, gap.derivative, strict=True)]
    write_table(gap, ctx.results_dir / "refinement.csv",
                title="bspline-hull: hull gap versus knot-insertion level",
                note=(f"Seeded random splines (seed {ctx.seed} + degree; {gap_splines} splines, "
                      "10 control points, T = 1 s, 3 joints, control points iid N(0,1)). Gap = "
                      "Σ_joints (hull max − exact max) + (exact min − hull min) of position "
                      "(derivative 0) or velocity (derivative 1). fitted_slope: least-squares "
                      f"slope of log(mean gap) vs log(knot spacing) over levels >= "
                      f"{slope_min_level} (2 = quadratic in the knot spacing)."))

    sweep_rows = []
    for n_ctrl in progress(sweep_n_ctrl, desc="n_ctrl sweep", enabled=ctx.show_progress):
        p = default_problem(n_ctrl=n_ctrl)
        ref = solve_variant(p, "sampled", max(Ns), solver, 1)
        for fam, par in [("hull", 0), ("hull", 1), ("hull", 3), ("sampled", max(Ns))]:
            v = ref if fam == "sampled" else solve_variant(p, fam, par, solver, 1)
            check = ""
            if not v.found:             # a failure claim is re-checked by a second solver
                second = "clarabel" if solver != "clarabel" else "proxqp"
                with warnings.catch_warnings(record=True) as caught:
                    warnings.simplefilter("always")
                    w = solve_variant(p, fam, par, second, 1)
                said = "; ".join(str(c.message) for c in caught)
                check = f"{second}: {'failed too' if not w.found else 'SOLVED'}"
                if said and not w.found:
                    check += f" ({said})"
            sweep_rows.append({
                "n_ctrl": n_ctrl, "variant": v.variant, "status": v.status,
                "second_solver_check": check,
                "max_pos_violation_rad": v.viol_pos, "max_vel_violation_rad_s": v.viol_vel,
                "objective_rad2_s3": v.objective,
                "objective_ratio_to_densest_sampling": v.objective / ref.objective
                if v.found and ref.found else np.nan})
    sweep = pd.DataFrame(sweep_rows)
    write_table(sweep, ctx.results_dir / "n_ctrl_sweep.csv",
                title="bspline-hull: the same problem with other numbers of control points",
                note=(f"Hull, refined hull (k = 1, 3) and sampled (N = {max(Ns)}) limits, "
                      f"solver {solver}; status 'failed' = no solution found, re-checked with a "
                      "second solver. Where the sampled problem fails too, the via points are "
                      "out of reach with that few control points; where only the hull fails, "
                      "the control-point constraints are infeasible although limit-respecting "
                      "motions exist in the same spline space (the refined hull finds one)."))

    _figure_trajectory(ctx, problem, results)
    _figure_violation(ctx, results)
    _figure_refinement(ctx, gap, slopes)

    def pick(name):
        return next(r for r in results if r.variant == name)

    hull = pick("hull")
    return {
        "hull_status": hull.status,
        "hull_max_pos_violation_rad": hull.viol_pos,
        "hull_max_vel_violation_rad_s": hull.viol_vel,
        "hull_objective_ratio": hull.objective / densest.objective,
        "refined_objective_ratio": {f"k{L}": pick(f"hull-refined-{L}").objective / densest.objective
                                    for L in ref_levels},
        "sampled_max_pos_violation_rad": {f"N{N}": pick(f"sampled-{N}").viol_pos for N in Ns},
        "sampled_max_vel_violation_rad_s": {f"N{N}": pick(f"sampled-{N}").viol_vel for N in Ns},
        "all_hull_variants_solved": all(r.found for r in results if r.family == "hull"),
        "hull_gap_slopes": slopes,
        "n_ctrl_hull_failed_refined3_solved": _hull_only_failures(sweep),
    }


def _hull_only_failures(sweep: pd.DataFrame) -> list[int]:
    """n_ctrl values where the paper's hull QP fails but the 3-level refined hull solves."""
    out = []
    for n, d in sweep.groupby("n_ctrl"):
        st = dict(zip(d.variant, d.status, strict=True))
        if st.get("hull") != "optimal" and st.get("hull-refined-3") == "optimal":
            out.append(int(n))
    return out


def _figure_trajectory(ctx, problem: HullProblem, results: list[VariantResult]) -> None:
    s = problem.spline
    t = np.linspace(0.0, s.duration, 1201)
    hull = next(r for r in results if r.variant == "hull")
    sampled = next((r for r in results if r.variant == "sampled-5"), None)
    fig, axes = plt.subplots(2, problem.dim, figsize=(12, 6), sharex=True)
    ds = s.derivative_spline(1)
    for j in range(problem.dim):
        limits = [(0, problem.q_lower[j], problem.q_upper[j], "rad"),
                  (1, -problem.v_max[j], problem.v_max[j], "rad/s")]
        for row, (r, lo, hi, unit) in enumerate(limits):
            ax = axes[row, j]
            ax.axhspan(hi, hi + 10, color="tab:red", alpha=0.08)
            ax.axhspan(lo - 10, lo, color="tab:red", alpha=0.08)
            ax.axhline(hi, color="tab:red", lw=1, label="limit")
            ax.axhline(lo, color="tab:red", lw=1)
            if hull.found:
                P = hull.x.reshape(s.n_ctrl, problem.dim)
                Q = s.derivative_control_points(P, r)
                g = s.greville if r == 0 else ds.greville
                ax.plot(t, s.evaluate(P, t, r)[:, j], color="tab:blue", lw=1.6,
                        label="hull-constrained q" if r == 0 else "hull-constrained q̇")
                ax.plot(g, Q[:, j], "o--", color="tab:blue", ms=3, lw=0.7, alpha=0.7,
                        label="control polygon")
                hlo, hhi = s.hull_bounds(P, r)
                ax.axhline(hhi[j], color="tab:blue", ls=":", lw=1, label="hull bounds")
                ax.axhline(hlo[j], color="tab:blue", ls=":", lw=1)
            if sampled is not None and sampled.found:
                P5 = sampled.x.reshape(s.n_ctrl, problem.dim)
                ax.plot(t, s.evaluate(P5, t, r)[:, j], color="tab:orange", lw=1.2,
                        label="limits at N = 5 samples")
                ts = np.linspace(0, s.duration, 5)
                ax.plot(ts, s.evaluate(P5, ts, r)[:, j], "s", color="tab:orange", ms=4)
            if r == 0:
                ax.plot(problem.via_times, problem.via_values[:, j], "kx", ms=7, mew=2,
                        label="via points")
            span = hi - lo
            ax.set_ylim(lo - 0.15 * span, hi + 0.15 * span)
            if sampled is not None and sampled.found and hull.found:
                _zoom_inset(ax, t, s.evaluate(P, t, r)[:, j], s.evaluate(P5, t, r)[:, j],
                            lo, hi, s.duration)
            ax.set_title(f"joint {j + 1}: {'position' if r == 0 else 'velocity'} [{unit}]")
            if row == 1:
                ax.set_xlabel("t [s]")
    handles, labels = axes[0, 0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="lower center", ncol=6, bbox_to_anchor=(0.5, -0.04))
    fig.suptitle("Minimum-acceleration trajectory with limits on the control points (paper §1) "
                 "vs limits at 5 sampled times")
    fig.tight_layout()
    savefig(fig, ctx.figure("bspline_hull_trajectory.png"))


def _zoom_inset(ax, t, q_hull, q_samp, lo, hi, duration) -> None:
    """Inset magnifying the neighbourhood of the sampled curve's worst excursion."""
    excess = np.maximum(q_samp - hi, lo - q_samp)
    i = int(np.argmax(excess))
    upper = q_samp[i] - hi > lo - q_samp[i]
    limit = hi if upper else lo
    w = 0.08 * duration
    sel = (t >= t[i] - w) & (t <= t[i] + w)
    vals = np.concatenate([q_hull[sel], q_samp[sel], [limit]])
    near = vals[np.abs(vals - limit) <= 0.1 * (hi - lo)]
    y0, y1 = near.min(), near.max()
    pad = 0.15 * (y1 - y0 + 1e-9)
    left = t[i] > 0.5 * duration
    box = [0.03 if left else 0.62, 0.06 if upper else 0.6, 0.35, 0.34]
    ins = ax.inset_axes(box)
    ins.plot(t[sel], q_hull[sel], color="tab:blue", lw=1.4)
    ins.plot(t[sel], q_samp[sel], color="tab:orange", lw=1.2)
    ins.axhline(limit, color="tab:red", lw=1)
    ins.set_xlim(t[i] - w, t[i] + w)
    ins.set_ylim(y0 - pad, y1 + pad)
    ins.tick_params(labelsize=6)
    ins.set_title(f"zoom; N = 5 excess {max(excess[i], 0.0):.3g}", fontsize=6, pad=2)
    ax.indicate_inset_zoom(ins, edgecolor="0.4", alpha=0.6)


def _figure_violation(ctx, results: list[VariantResult]) -> None:
    floor = 1e-12
    sampled = [r for r in results if r.family == "sampled" and r.found]
    hulls = [r for r in results if r.family == "hull"]
    fig, axes = plt.subplots(1, 2, figsize=(10, 3.8))
    for ax, attr, unit in [(axes[0], "viol_pos", "rad"), (axes[1], "viol_vel", "rad/s")]:
        N = [r.param for r in sampled]
        v = [max(getattr(r, attr), floor) for r in sampled]
        ax.loglog(N, v, "o-", color="tab:orange", label="limits at N sampled times")
        for r, mk in zip(hulls, ["s", "^", "v", "D"], strict=False):
            if r.found:
                ax.axhline(max(getattr(r, attr), floor), color="tab:blue", lw=0.8, alpha=0.6)
                ax.plot([min(N)], [max(getattr(r, attr), floor)], mk, color="tab:blue",
                        label=f"{r.variant}: {getattr(r, attr):.1e}")
            else:
                ax.plot([], [], mk, color="gray", label=f"{r.variant}: QP failed")
        ax.set_xlabel("number of sampled times N")
        ax.set_ylabel(f"true max violation [{unit}]")
        ax.set_title(f"{'position' if unit == 'rad' else 'velocity'} limit: true max violation")
        ax.text(0.98, 0.03, f"values < {floor:.0e} drawn at {floor:.0e}; hull variants are 0 up "
                "to the QP tolerance", transform=ax.transAxes, ha="right", va="bottom",
                fontsize=7, color="0.3")
        ax.set_ylim(floor / 3, 1.0)
        ax.legend(loc="center right")
    fig.tight_layout()
    savefig(fig, ctx.figure("bspline_hull_violation.png"))


def _figure_refinement(ctx, gap: pd.DataFrame, slopes: dict) -> None:
    fig, ax = plt.subplots(figsize=(6, 4.2))
    colors = {0: "tab:blue", 1: "tab:green"}
    markers = {3: "o", 5: "s"}
    for (k, r), d in gap.groupby(["degree", "derivative"]):
        ax.loglog(d.knot_spacing_s, d.mean_gap, marker=markers.get(k, "o"), color=colors[r],
                  ls="-" if k == 3 else "--",
                  label=f"degree {k}, {'position' if r == 0 else 'velocity'}: "
                        f"slope {slopes[f'degree{k}_derivative{r}']:.2f}")
    h = np.array(sorted(gap.knot_spacing_s.unique()))
    ref = gap.mean_gap.max() * (h / h.max()) ** 2
    ax.loglog(h, ref, color="gray", ls=":", label="slope 2 (reference)")
    ax.set_xlabel("knot spacing h [s] (T = 1 s; each level halves h)")
    ax.set_ylabel("mean hull gap (hull − exact range) [rad], [rad/s]")
    ax.set_title("Knot insertion tightens the hull: gap vs knot spacing")
    ax.legend()
    fig.tight_layout()
    savefig(fig, ctx.figure("bspline_hull_refinement.png"))
