"""Benchmark ``bench-contact``: the paper's closed form (Eqs. 9-15) versus QP and SOCP.

Paper claim (§2): contact forces are the analytical minimiser of Eq. 9 (a 6×6
system Ω); unilaterality and no-sliding (Eq. 8) must hold along the motion.
The paper gives no number.  This benchmark measures, on a test set of
contact problems written as data (in the spirit of qpbenchmark):

* per method (closed form; QP per qpsolvers backend with inner / outer
  pyramids of 4 and 8 facets; SOCP with exact cones per backend): success rate
  (Newton-Euler, exact Coulomb cone and unilaterality all hold within
  tolerance) over the problems that admit a solution (the exact-cone SOCP
  decides), violation of the true cone, Newton-Euler residual, distance to the
  SOCP optimum, runtime (shifted geometric mean, shift 10 µs, and medians);
* the region of static centre-of-mass (ground) positions for which the closed
  form keeps every normal force >= 0 (and inside the cones), versus the region
  where some admissible force exists (the support polygon for flat feet);
* soundness and tightness of the continuous Eq. 8 certificates on random force
  polynomials (ground truth by dense sampling and refinement);
* rates measured in one run: batched closed form with the stance changing at
  every sample, a naive numpy version, the scalar call, the fixed-stance map,
  and every QP backend warm-started along a wrench trajectory.

Outputs in ``paper_results/bench_contact/``: ``results.csv`` (per method),
``coverage.csv``, ``rates.csv``, ``continuous.csv`` (each with a markdown
twin), ``rows.csv`` (tidy, one row per problem × method, CSV only) and ``REPORT.md``.
"""

from __future__ import annotations

import time
import warnings
from dataclasses import dataclass, field

import numpy as np
import pandas as pd

from repro.contact import (
    Contact,
    ContactQP,
    ContactSOCP,
    apply_map,
    available_qp_solvers,
    available_socp_solvers,
    certify_hull,
    certify_scalar,
    closed_form,
    closed_form_2d,
    closed_form_batch,
    closed_form_map,
    cone_violation,
    friction_polynomial,
    newton_euler_residual,
    objective,
    sampled_margin,
    stance_arrays,
    unilaterality_violation,
)
from repro.contact.planar import Contact2D, solve_qp_2d, wrench_of_forces_2d
from repro.errors import InfeasibleContactError, SolverError
from repro.results.progress import progress
from repro.results.runinfo import cpu_name, package_versions
from repro.results.tables import to_markdown, write_table
from repro.studies import _contact_common as cc
from repro.units import GRAVITY

NAME = "bench-contact"
DESCRIPTION = "closed form (Eqs. 9-15) vs QP (pyramids, qpsolvers backends) vs SOCP: test set"
DEFAULT_SEED = 7

MUS = (0.3, 0.5, 0.8)
#: β/α variants: name -> (beta of the hand contacts, alpha of every contact)
VARIANTS = {"pinv": (1.0, 1.0), "alpha=0.5": (1.0, 0.5), "alpha=4": (1.0, 4.0),
            "beta_hands=0.25": (0.25, 1.0), "beta_hands=4": (4.0, 1.0)}
SHIFT_US = 10.0           # shifted geometric mean shift [µs]
TOL_REL = 1e-6            # success tolerance, relative to the weight m g
SLOW = ("scs", "highs")   # QP backends run on a subset (every SLOW_EVERY-th problem)
SLOW_EVERY = 4


@dataclass
class Problem:
    """One contact problem: a stance, a wrench, and labels (the test set is data)."""

    name: str
    robot: str
    stance: str
    mu: float
    variant: str
    wrench_kind: str
    group: str                      # problems of one group share the stance (built once)
    contacts: list = field(repr=False)
    wrench: np.ndarray = field(repr=False)
    weight: float = 0.0             # m g [N]
    planar: bool = False


@dataclass
class Method:
    """A way to compute the forces: family in {closed_form, qp, socp, closed_form_2d, qp_2d}."""

    name: str
    family: str
    solver: str = ""
    facets: int = 4
    inner: bool = True
    every: int = 1                  # run on every k-th problem (slow backends)


# ----------------------------------------------------------------------------- test set

def _dynamic_offsets(robot, q, n, rng):
    """ΔD2 = D2(q, v, a) − D2(q, 0, 0) for seeded random velocities and accelerations."""
    from repro.dynamics import split
    out = []
    zero = np.zeros(robot.nv)
    base = split(robot, q, zero, zero)[1]
    for _ in range(n):
        v = rng.normal(0, 0.3, robot.nv)
        a = rng.normal(0, 1.5, robot.nv)
        v[:3] = rng.normal(0, 0.1, 3)
        a[:3] = rng.normal(0, 0.6, 3)            # base linear acceleration [m/s²]
        a[3:6] = rng.normal(0, 0.6, 3)           # base angular [rad/s²]
        out.append(np.asarray(split(robot, q, v, a)[1]) - base)
    return out


def build_test_set(quick: bool, rng, n_dyn: int | None = None) -> tuple[list[Problem], dict]:
    """The problems (stances × μ × β/α variants × wrenches) and what they were built from.

    ``n_dyn`` dynamic wrenches per stance (default 1 quick, 6 full) besides the static one.
    """
    import repro.models as models
    problems: list[Problem] = []
    info = {}
    robots = ("hrp2",) if quick else ("hrp2", "talos")
    if n_dyn is None:
        n_dyn = 1 if quick else 6
    mus = (0.5,) if quick else MUS
    for rname in robots:
        robot = models.load(rname)
        post = cc.flexing_postures(robot)
        info[f"{rname}_postures"] = post.source
        mg = robot.total_mass * GRAVITY
        foot_c = robot.contact_points(robot.q0, "l_sole").mean(0)
        com0 = robot.com(robot.q0)
        stances = {
            "double": (robot.q0, False, False, cc.static_wrench(robot, robot.q0)),
            "flexing": (post.lean, True, False, cc.static_wrench(robot, post.lean)),
            "single": (robot.q0, False, True,
                       cc.weight_wrench(robot.total_mass, [foot_c[0], foot_c[1], com0[2]])),
        }
        for sname, (q, hands, single, static) in stances.items():
            dyn = _dynamic_offsets(robot, q, n_dyn, rng)
            wrenches = [("static", static)] + [(f"dynamic{k}", static + d)
                                               for k, d in enumerate(dyn)]
            for mu in mus:
                for vname, (bh, al) in VARIANTS.items():
                    if vname.startswith("beta_hands") and not hands:
                        continue
                    if quick and vname not in ("pinv", "alpha=4", "beta_hands=4"):
                        continue
                    cs = cc.robot_stance(robot, q, hands, mu, bh, al, single)
                    group = f"{rname}/{sname}/mu={mu}/{vname}"
                    for wk, w in wrenches:
                        problems.append(Problem(f"{group}/{wk}", rname, sname, mu, vname, wk,
                                                group, cs, np.asarray(w, float), mg))
    # 2D stances (hrp2_2d): feet (two sole points), feet + hand on the table, seat + feet
    r2 = models.load("hrp2_2d")
    mg2 = r2.total_mass * GRAVITY
    sole = r2.contact_points(r2.q0, "sole")
    seat = r2.contact_points(r2.q0, "seat")
    tab = cc.TABLE["hrp2"]
    xc = sole[:, 0].mean()
    com2 = r2.com(r2.q0)
    planar = {
        "2d_feet": ([(p[0], p[2]) for p in sole], xc),
        "2d_feet_hand": ([(p[0], p[2]) for p in sole] + [(xc + tab["ahead"], tab["height"])],
                         xc + tab["lean_com"]),
        "2d_seat_feet": ([(p[0], p[2]) for p in seat] + [(p[0], p[2]) for p in sole],
                         0.5 * (xc + seat[:, 0].mean())),
    }
    for sname, (pts, xcom) in planar.items():
        static = np.array([xcom * mg2, 0.0, -mg2])     # weight at x: My = z Fx − x Fz
        wrenches = [("static", static)]
        for k in range(n_dyn):
            acc = rng.normal(0, [0.6, 0.6])             # CoM acceleration x, z [m/s²]
            f = -r2.total_mass * acc                    # D2 gains −m a (free dynamics)
            d = static.copy()
            d[1] += f[0]
            d[2] += f[1]
            d[0] += com2[2] * f[0] - xcom * f[1] + rng.normal(0, 5.0)
            wrenches.append((f"dynamic{k}", d))
        for mu in mus:
            for vname, (bh, al) in VARIANTS.items():
                hand = sname == "2d_feet_hand"
                if vname.startswith("beta_hands") and not hand:
                    continue
                if quick and vname not in ("pinv", "alpha=4"):
                    continue
                cs = [Contact2D.from_normal(p, (0.0, 1.0), mu,
                                            bh if (hand and i == len(pts) - 1) else 1.0, al,
                                            f"p{i}") for i, p in enumerate(pts)]
                group = f"hrp2_2d/{sname}/mu={mu}/{vname}"
                for wk, w in wrenches:
                    problems.append(Problem(f"{group}/{wk}", "hrp2_2d", sname, mu, vname, wk,
                                            group, cs, np.asarray(w, float), mg2, True))
    return problems, info


def methods(quick: bool) -> list[Method]:
    """Closed form, every QP backend × {inner, outer} × {4, 8} facets, every SOCP backend."""
    out = [Method("closed_form", "closed_form"), Method("closed_form_2d", "closed_form_2d"),
           Method("qp_2d/quadprog", "qp_2d", "quadprog")]
    qps = [s for s in available_qp_solvers()]
    cones = [(4, True), (8, True), (4, False), (8, False)]
    for s in qps:
        for facets, inner in cones:
            if s in SLOW and (facets, inner) != (4, True):
                continue
            if quick and s in SLOW:
                continue
            out.append(Method(f"qp/{s}/{'inner' if inner else 'outer'}{facets}", "qp", s,
                              facets, inner, SLOW_EVERY if s in SLOW else 1))
    for s in available_socp_solvers():
        if quick and s == "scs":
            continue
        out.append(Method(f"socp/{s}", "socp", s, every=1 if s == "clarabel-native" else 2))
    return out


# ----------------------------------------------------------------------------- solving

def _solve_3d(m: Method, p: Problem, cache: dict):
    """(forces, status, solve_time [s], build_time [s]) or raises on failure."""
    if m.family == "closed_form":
        t0 = time.perf_counter()
        F = closed_form(p.contacts, p.wrench)
        return F, "closed form", time.perf_counter() - t0, 0.0
    key = (m.name, p.group)
    if key not in cache:
        if m.family == "qp":
            cache[key] = ContactQP(p.contacts, solver=m.solver, facets=m.facets, inner=m.inner,
                                   weight=p.weight)
        else:
            cache[key] = ContactSOCP(p.contacts, solver=m.solver, weight=p.weight)
    obj = cache[key]
    sol = obj.solve(p.wrench, warm_start=False) if m.family == "qp" else obj.solve(p.wrench)
    return sol.forces, sol.status, sol.solve_time, obj.build_time


def _solve_2d(m: Method, p: Problem):
    if m.family == "closed_form_2d":
        t0 = time.perf_counter()
        F = closed_form_2d(p.contacts, p.wrench)
        return F, "closed form", time.perf_counter() - t0, 0.0
    sol = solve_qp_2d(p.contacts, p.wrench, solver=m.solver)
    return sol.forces, sol.status, sol.solve_time, sol.build_time


def _metrics_2d(p: Problem, F):
    mu = np.array([c.mu for c in p.contacts])
    w = np.array([[c.beta * c.alpha, c.beta] for c in p.contacts])
    res = wrench_of_forces_2d(p.contacts, F) + p.wrench
    return (float(np.linalg.norm(res)), float(max(0.0, np.max(np.abs(F[:, 0]) - mu * F[:, 1]))),
            float(max(0.0, -F[:, 1].min())), 0.5 * float(np.sum(w * F ** 2)))


def run_test_set(problems: list[Problem], meths: list[Method], show: bool) -> pd.DataFrame:
    """Solve every problem with every applicable method; one tidy row per pair."""
    rows = []
    cache: dict = {}
    ref: dict[str, tuple] = {}
    # reference: exact cones (clarabel-native for 3D, exact planar QP for 2D)
    for p in progress(problems, "reference", enabled=show):
        try:
            if p.planar:
                s = solve_qp_2d(p.contacts, p.wrench, solver="quadprog")
            else:
                key = ("ref", p.group)
                if key not in cache:
                    cache[key] = ContactSOCP(p.contacts, weight=p.weight)
                s = cache[key].solve(p.wrench)
            ref[p.name] = (s.forces, s.objective)
        except (InfeasibleContactError, SolverError):
            ref[p.name] = None
    for m in progress(meths, "methods", enabled=show):
        for i, p in enumerate(problems):
            if p.planar != m.family.endswith("_2d") or i % m.every:
                continue
            row = {"problem": p.name, "robot": p.robot, "stance": p.stance, "mu": p.mu,
                   "variant": p.variant, "wrench": p.wrench_kind, "method": m.name,
                   "family": m.family, "solver": m.solver or "numpy",
                   "feasible": ref[p.name] is not None}
            try:
                with warnings.catch_warnings():
                    warnings.simplefilter("ignore")
                    F, status, t_solve, t_build = (_solve_2d(m, p) if p.planar
                                                   else _solve_3d(m, p, cache))
                found = True
            except (InfeasibleContactError, SolverError) as e:
                found, status, t_solve, t_build, F = False, str(e.status), np.nan, np.nan, None
            row.update(found=found, status=status, solve_time_us=t_solve * 1e6,
                       build_time_us=t_build * 1e6)
            if found:
                if p.planar:
                    ne, cv, uv, obj = _metrics_2d(p, F)
                else:
                    _, _, mu, _ = stance_arrays(p.contacts)
                    ne = newton_euler_residual(p.contacts, F, p.wrench)
                    cv, uv = cone_violation(F, mu), unilaterality_violation(F)
                    obj = objective(p.contacts, F)
                tol = TOL_REL * p.weight
                row.update(ne_residual=ne / p.weight, cone_violation_N=cv,
                           unilaterality_violation_N=uv, objective=obj,
                           success=bool(ne <= tol and cv <= tol and uv <= tol))
                r = ref[p.name]
                if r is not None:
                    row.update(dist_to_socp=float(np.linalg.norm(F - r[0])
                                                  / max(np.linalg.norm(r[0]), 1e-12)),
                               objective_gap=(obj - r[1]) / r[1])
            else:
                row.update(success=False)
            rows.append(row)
    return pd.DataFrame(rows)


def sgm(t_us: np.ndarray, shift: float = SHIFT_US) -> float:
    """Shifted geometric mean exp(mean(log(t + s))) − s [µs]."""
    t = np.asarray(t_us, dtype=float)
    t = t[np.isfinite(t)]
    return float(np.exp(np.mean(np.log(t + shift))) - shift) if len(t) else float("nan")


def summarise(df: pd.DataFrame) -> pd.DataFrame:
    """One row per (method, family, solver): success counts and errors of the test set."""
    rows = []
    for (m, fam, sol), g in df.groupby(["method", "family", "solver"], sort=False):
        feas = g[g.feasible]
        inf = g[~g.feasible]
        rows.append({
            "method": m, "family": fam, "solver": sol, "problems": len(g),
            "feasible_problems": len(feas),
            "success_rate": float(feas.success.mean()) if len(feas) else np.nan,
            "reported_infeasible_when_feasible": int((~feas.found).sum()),
            "infeasible_problems_correctly_reported": int((~inf.found).sum()),
            "median_cone_violation_N": float(feas.cone_violation_N.median()),
            "max_cone_violation_N": float(feas.cone_violation_N.max()),
            "max_unilaterality_violation_N": float(feas.unilaterality_violation_N.max()),
            "max_ne_residual_rel": float(g.ne_residual.max()),
            "median_dist_to_socp": float(feas.dist_to_socp.median())
            if "dist_to_socp" in feas else np.nan,
            "max_dist_to_socp": float(feas.dist_to_socp.max()) if "dist_to_socp" in feas
            else np.nan,
            "sgm_solve_us": sgm(g.solve_time_us[g.found]),
            "median_solve_us": float(g.solve_time_us[g.found].median()),
            "median_build_us": float(g.build_time_us[g.found].median()),
        })
    return pd.DataFrame(rows)


# ----------------------------------------------------------------------------- coverage

def _hull_area(points2d: np.ndarray) -> float:
    from scipy.spatial import ConvexHull
    return float(ConvexHull(points2d).volume)


def coverage(quick: bool, show: bool) -> pd.DataFrame:
    """Static CoM ground positions where the closed form and the exact-cone SOCP succeed.

    Where the closed form keeps F_n >= 0 (and Eq. 8) versus where the
    exact-cone SOCP finds admissible forces.
    """
    import repro.models as models
    rows = []
    n = 25 if quick else 61
    for rname in (("hrp2",) if quick else ("hrp2", "talos")):
        robot = models.load(rname)
        post = cc.flexing_postures(robot)
        for sname, q, hands, single in (("double", robot.q0, False, False),
                                        ("single", robot.q0, False, True),
                                        ("flexing", post.lean, True, False)):
            mu = 0.5
            cs = cc.robot_stance(robot, q, hands, mu, 1.0, 1.0, single)
            pos = stance_arrays(cs)[0]
            feet = pos[:8] if not single else pos[:4]
            lo, hi = pos[:, :2].min(0) - 0.05, pos[:, :2].max(0) + 0.05
            xs, ys = np.linspace(lo[0], hi[0], n), np.linspace(lo[1], hi[1], n)
            cell = (xs[1] - xs[0]) * (ys[1] - ys[0])
            zc = robot.com(q)[2]
            K = closed_form_map(cs)
            socp = ContactSOCP(cs, weight=robot.total_mass * GRAVITY)
            grid = np.array([[x, y] for x in xs for y in ys])
            D = np.array([cc.weight_wrench(robot.total_mass, [x, y, zc]) for x, y in grid])
            F = apply_map(K, D)
            uni = (F[..., 2] >= 0).all(-1)
            eq8 = uni & (np.hypot(F[..., 0], F[..., 1]) <= mu * F[..., 2]).all(-1)
            feas = np.zeros(len(grid), bool)
            for k in progress(range(len(grid)), f"coverage {rname}/{sname}", enabled=show):
                try:
                    socp.solve(D[k])
                    feas[k] = True
                except (InfeasibleContactError, SolverError):
                    pass
            rows.append({"robot": rname, "stance": sname, "mu": mu, "grid": f"{n}x{n}",
                         "feet_polygon_area_m2": _hull_area(feet[:, :2]),
                         "feasible_area_m2": feas.sum() * cell,
                         "closed_form_unilateral_area_m2": (uni & feas).sum() * cell,
                         "closed_form_eq8_area_m2": (eq8 & feas).sum() * cell,
                         "unilateral_fraction": (uni & feas).sum() / max(feas.sum(), 1),
                         "eq8_fraction": (eq8 & feas).sum() / max(feas.sum(), 1)})
    return pd.DataFrame(rows)


# ----------------------------------------------------------------------------- rates

def _naive_batch(pos, rot, wr, w):
    """Baseline: Ω by einsum over stacked grasp matrices, numpy's batched solve."""
    from repro.contact.contact import skew
    G = np.concatenate([skew(pos) @ rot, rot], axis=-2)                     # (N, n, 6, 3)
    om = np.einsum("snak,snk,snbk->sab", G, 1 / w, G)
    lam = np.linalg.solve(om, wr[..., None])[..., 0]
    return -np.einsum("snak,sa->snk", G, lam) / w


def rates(quick: bool, rng) -> tuple[pd.DataFrame, dict]:
    """Solves per second measured in this run (median of repeats)."""
    import os

    import repro.models as models
    from repro.dynamics import split
    load = tuple(round(x, 2) for x in os.getloadavg())
    robot = models.load("hrp2")
    post = cc.flexing_postures(robot)
    cs = cc.robot_stance(robot, post.lean, True, 0.5, 2.0, 2.0)
    pos0, rot0, _, w0 = stance_arrays(cs)
    N = 20_000 if quick else 200_000
    reps = 5
    # per-sample stances: positions jittered by 1 cm, normals tilted up to ~0.1 rad,
    # weights random: nothing is shared between samples
    pos = pos0 + rng.normal(0, 0.01, (N, *pos0.shape))
    ang = rng.normal(0, 0.05, (N, len(cs), 2))
    cx, sx, cy, sy = np.cos(ang[..., 0]), np.sin(ang[..., 0]), np.cos(ang[..., 1]), \
        np.sin(ang[..., 1])
    Rx = np.zeros((N, len(cs), 3, 3))
    Rx[..., 0, 0] = 1
    Rx[..., 1, 1], Rx[..., 1, 2], Rx[..., 2, 1], Rx[..., 2, 2] = cx, -sx, sx, cx
    Ry = np.zeros_like(Rx)
    Ry[..., 1, 1] = 1
    Ry[..., 0, 0], Ry[..., 0, 2], Ry[..., 2, 0], Ry[..., 2, 2] = cy, sy, -sy, cy
    rot = Rx @ Ry @ rot0
    beta = rng.uniform(0.5, 2.0, (N, len(cs)))
    alpha = rng.uniform(0.5, 4.0, (N, len(cs)))
    W = cc.static_wrench(robot, post.lean) + rng.normal(0, 20.0, (N, 6))

    def best(f):
        """The (min, median) wall time [s] over ``reps`` repeats.

        The min is timeit's convention, least disturbed by other jobs on the machine.
        """
        ts = []
        for _ in range(reps):
            t0 = time.perf_counter()
            f()
            ts.append(time.perf_counter() - t0)
        return float(np.min(ts)), float(np.median(ts))

    t_batch = best(lambda: closed_form_batch(pos, rot, W, beta, alpha))
    t_batch_a1 = best(lambda: closed_form_batch(pos, rot, W, beta, 1.0))
    wfull = np.stack([beta * alpha, beta * alpha, beta], -1)
    Nn = min(N, 50_000)
    t_naive = tuple(t * N / Nn for t in
                    best(lambda: _naive_batch(pos[:Nn], rot[:Nn], W[:Nn], wfull[:Nn])))
    # check the batched result against the scalar closed form on a few samples
    Fb = closed_form_batch(pos[:50], rot[:50], W[:50], beta[:50], alpha[:50])
    err = 0.0
    for i in range(0, 50, 7):
        ci = [Contact(pos[i, k], rot[i, k], 0.5, beta[i, k], alpha[i, k])
              for k in range(len(cs))]
        F = closed_form(ci, W[i])
        err = max(err, float(np.abs(Fb[i] - F).max() / np.abs(F).max()))
    n_scalar = 300 if quick else 2000
    ts = []
    for i in range(n_scalar):
        t0 = time.perf_counter()
        closed_form(cs, W[i])
        ts.append(time.perf_counter() - t0)
    t_scalar = (float(np.min(ts)), float(np.median(ts)))
    K = closed_form_map(cs)
    t_map = best(lambda: apply_map(K, W))

    def row(what, n, t, per=None):
        per = N if per is None else per
        return {"what": what, "samples": n, "time_per_solve_us": t[0] / per * 1e6,
                "median_time_per_solve_us": t[1] / per * 1e6, "solves_per_s": per / t[0]}
    rows = [
        row("closed form, batched, stance changing per sample (alpha != 1)", N, t_batch),
        row("closed form, batched, stance changing per sample (alpha = 1)", N, t_batch_a1),
        row("naive numpy batch (einsum Ω, np.linalg.solve)", Nn, t_naive),
        row("closed form, scalar call (fixed stance)", n_scalar, t_scalar, 1),
        row("fixed stance, precomputed map K (F = K D2)", N, t_map),
    ]
    # QP backends warm-started along a trajectory of wrenches (the lean motion's D2)
    tt, qs, vs, as_, hands = cc.flexing_motion(robot, post, 100 if not quick else 25)
    traj = [np.asarray(split(robot, q, v, a)[1]) for q, v, a, h in
            zip(qs, vs, as_, hands, strict=True) if h]
    for s in available_qp_solvers():
        if s in SLOW:
            continue
        qp = ContactQP(cs, solver=s, facets=4, inner=True, weight=robot.total_mass * GRAVITY)
        ts, tc, ok = [], [], 0
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            for d2 in traj:
                t0 = time.perf_counter()
                try:
                    sol = qp.solve(d2)
                    ok += 1
                    ts.append(sol.solve_time)
                except (InfeasibleContactError, SolverError):
                    pass
                tc.append(time.perf_counter() - t0)
        rows.append(row(f"QP {s} (inner 4-facet pyramid) warm-started along the motion: "
                        "solver call", ok, (float(np.min(ts)), float(np.median(ts))), 1))
        rows.append(row(f"QP {s} ... whole ContactQP.solve call (incl. metrics)", len(tc),
                        (float(np.min(tc)), float(np.median(tc))), 1))
    df = pd.DataFrame(rows)
    return df, {"batch_vs_scalar_max_rel_err": err, "trajectory_wrenches": len(traj),
                "loadavg": load}


# ----------------------------------------------------------------------------- continuous

def continuous(quick: bool, rng) -> pd.DataFrame:
    """Soundness / tightness of the Eq. 8 certificates on random force polynomials."""
    from repro.bounds.bernstein import power_to_bernstein
    n = 600 if quick else 3000
    dt, fmin = 0.1, 1.0
    rows = []
    for degree in (3, 5):
        for mu in (0.3, 0.8):
            a = rng.normal(0, 1, (n, 3, degree + 1)) / dt ** np.arange(degree + 1)
            a[:, 2, 0] += rng.uniform(0.5, 3.0, n)
            a[:, :2] *= rng.uniform(0.05, 0.8 * mu, (n, 1, 1))
            a *= 100.0
            cm, nm = sampled_margin(a, mu, dt)
            truth = (cm >= 0) & (nm >= fmin)
            g = friction_polynomial(a, mu)
            gb = power_to_bernstein(g, dt)
            fnb = power_to_bernstein(a[:, 2], dt)
            trunc = power_to_bernstein(g[..., :degree + 1], dt)   # order-d jet product
            cands = {
                "hull exact cone": certify_hull(a, mu, dt, fmin=fmin),
                "hull exact cone, 4 subdivisions": certify_hull(a, mu, dt, fmin=fmin,
                                                                subdivisions=4),
                "hull inner pyramid 8": certify_hull(a, mu, dt, cone="pyramid", facets=8,
                                                     fmin=fmin),
                "hull inner pyramid 4": certify_hull(a, mu, dt, cone="pyramid", facets=4,
                                                     fmin=fmin),
                "scalar g>=0 and F_n>=fmin": certify_scalar(a, mu, dt, fmin=fmin),
                "scalar, 4 subdivisions + elevate 2": certify_scalar(
                    a, mu, dt, fmin=fmin, subdivisions=4, elevate=2),
                "UNSOUND hull outer pyramid 4": certify_hull(a, mu, dt, cone="pyramid",
                                                             facets=4, inner=False, fmin=fmin),
                "UNSOUND scalar g>=0 only (no F_n)": gb.min(-1) >= 0,
                "UNSOUND truncated-jet g (order d)": (trunc.min(-1) >= 0)
                & (fnb.min(-1) >= fmin),
            }
            for name, c in cands.items():
                rows.append({"certificate": name, "degree": degree, "mu": mu, "curves": n,
                             "truly_admissible": int(truth.sum()), "certified": int(c.sum()),
                             "false_certificates": int((c & ~truth).sum()),
                             "tightness": float((c & truth).sum() / max(truth.sum(), 1))})
    return pd.DataFrame(rows)


# ----------------------------------------------------------------------------- report

def _report(ctx, summary, cov, rt, cont, extra) -> str:
    vers = package_versions()
    lines = ["# bench-contact report", "",
             "Generated by `make bench-contact` (repro.studies.bench_contact); do not edit.",
             "", f"- CPU: {cpu_name()} (one core; 2 on the machine)",
             f"- load average (1, 5, 15 min) when the rates were measured: "
             f"{extra['loadavg']} — other jobs shared the 2 cores; the rates scale with it",
             "- versions: " + ", ".join(f"{k} {v}" for k, v in vers.items()),
             f"- seed: {ctx.seed}; quick: {ctx.quick}", ""]
    r = rt.set_index("what")["solves_per_s"]
    tps = rt.set_index("what")["time_per_solve_us"]
    med0 = rt.set_index("what")["median_time_per_solve_us"]
    b = r.iloc[0]
    lines += ["## Rates against the issue's targets", "",
              f"- batched closed form, stance changing per sample (8 sole corners + 2 hands, "
              f"α ≠ 1): **{b:.3g} solves/s** (target ≥ 1e6: "
              f"{'met' if b >= 1e6 else 'NOT met, ' + format(b / 1e6, '.2f') + '×'}); "
              f"α = 1: {r.iloc[1]:.3g}/s; naive numpy baseline {r.iloc[2]:.3g}/s "
              f"(speed-up {r.iloc[0] / r.iloc[2]:.1f}×).",
              f"- scalar call {tps.iloc[3]:.1f} µs (median {med0.iloc[3]:.1f} µs); fixed-stance "
              f"map K: {r.iloc[4]:.3g} solves/s.",
              "- rates are best of 5 repeats (timeit's convention); medians are in rates.csv.",
              ]
    med = rt.set_index("what")["median_time_per_solve_us"]
    qp_rows = rt[rt.what.str.contains("solver call")]
    if len(qp_rows):
        best = qp_rows.loc[qp_rows.median_time_per_solve_us.idxmin()]
        lines.append(f"- fastest QP warm-started along the motion: {best.what.split(' (')[0]}"
                     f", median {best.median_time_per_solve_us:.1f} µs per solver call = "
                     f"{best.median_time_per_solve_us / med.iloc[0]:.0f}× the batched closed "
                     f"form's median time per sample, "
                     f"{best.median_time_per_solve_us / med.iloc[3]:.2f}× the median scalar "
                     f"closed-form call (target: within 3× of the closed form per sample: "
                     f"{'met' if best.median_time_per_solve_us <= 3 * med.iloc[0] else 'NOT met'}"
                     f" against the batched closed form).")
    sm = summary.set_index("method")
    cf, cf2 = sm.loc["closed_form"], sm.loc["closed_form_2d"]
    inner = sm[sm.index.str.contains("/inner")]
    outer = sm[sm.index.str.contains("/outer")]
    sound = cont[~cont.certificate.str.startswith("UNSOUND")]
    unsound = cont[cont.certificate.str.startswith("UNSOUND")]
    lines += ["", "## Key numbers (generated)", "",
              f"- The paper's closed form satisfies Eq. 8 (exact cone and F_n >= 0, within "
              f"{TOL_REL:g}·m g) on {100 * cf.success_rate:.1f} % of the "
              f"{int(cf.feasible_problems)} feasible 3D problems (2D: "
              f"{100 * cf2.success_rate:.1f} % of {int(cf2.feasible_problems)}); worst cone "
              f"violation {cf.max_cone_violation_N:.1f} N, worst pulling force "
              f"{cf.max_unilaterality_violation_N:.1f} N; it is at "
              f"{cf.median_dist_to_socp:.1e} (median) / {cf.max_dist_to_socp:.2f} (max) "
              "relative distance from the exact-cone optimum of the same cost.",
              f"- Inner pyramids: success {100 * inner.success_rate.min():.1f}–"
              f"{100 * inner.success_rate.max():.1f} % over backends; outer pyramids: "
              f"{100 * outer.success_rate.min():.1f}–{100 * outer.success_rate.max():.1f} % "
              f"(they admit sliding forces up to {outer.max_cone_violation_N.max():.1f} N).",
              f"- Continuous Eq. 8 certificates: {int(sound.false_certificates.sum())} false "
              f"certificates for the sound ones over {int(sound.curves.sum())} "
              "(certificate, curve) pairs; "
              f"{int(unsound.false_certificates.sum())} for the unsound variants (outer "
              "pyramid, scalar form without F_n >= fmin, truncated-jet product).",
              "", "## Methods on the test set", "", to_markdown(summary), "",
              "## Support region usable by the closed form", "", to_markdown(cov), "",
              "## Continuous Eq. 8 certificates (random force polynomials)", "",
              to_markdown(cont), "", "## Rates", "", to_markdown(rt), "",
              f"Batched vs scalar closed form, max relative difference: "
              f"{extra['batch_vs_scalar_max_rel_err']:.2e}.", ""]
    return "\n".join(lines)


def run(ctx) -> dict:
    """Run the benchmark and write its tables, figures and report; returns the summary."""
    rng = np.random.default_rng(ctx.seed)
    ctx.config.update({"mus": list(MUS), "variants": VARIANTS, "tol_rel": TOL_REL,
                       "shift_us": SHIFT_US, "slow_backends": list(SLOW),
                       "slow_every": SLOW_EVERY})
    t0 = time.perf_counter()
    problems, info = build_test_set(ctx.quick, rng)
    ctx.config.update(info)
    meths = methods(ctx.quick)
    df = run_test_set(problems, meths, ctx.show_progress)
    summary = summarise(df)
    cov = coverage(ctx.quick, ctx.show_progress)
    rt, extra = rates(ctx.quick, rng)
    cont = continuous(ctx.quick, rng)
    out = ctx.results_dir
    # the tidy per-(problem, method) table is large: CSV only (no markdown twin)
    df.to_csv(out / "rows.csv", index=False, float_format="%.6g")
    write_table(summary, out / "results.csv", "bench-contact: per method",
                f"Success: NE residual, exact-cone and unilaterality violations all <= "
                f"{TOL_REL:g}·m g, over the problems the exact-cone reference solves.  "
                f"sgm: shifted geometric mean (shift {SHIFT_US:g} µs) of the solver-call time.  "
                "Every (problem, method) row is in rows.csv (violations in N; NE residual "
                "relative to m g; dist_to_socp = ‖F − F_socp‖/‖F_socp‖).")
    write_table(cov, out / "coverage.csv", "Static CoM region usable by the closed form",
                "Grid of CoM ground positions (CoM height of the posture), μ = 0.5, β = α = 1.")
    write_table(rt, out / "rates.csv", "Rates measured in one run",
                "time_per_solve_us / solves_per_s: best of 5 repeats (batched, map) or fastest "
                "call (scalar, QP); median_time_per_solve_us: the median.  One core, shared "
                "machine: see the load average in REPORT.md.")
    write_table(cont, out / "continuous.csv", "Eq. 8 over an interval: certificates",
                "Random force polynomials on [0, 0.1] s, fmin = 1 N; truth by 2001 samples + "
                "bounded refinement; tightness = certified & true / true.")
    (out / "REPORT.md").write_text(_report(ctx, summary, cov, rt, cont, extra))
    cf = summary.set_index("method").loc["closed_form"]
    r = rt.set_index("what")["solves_per_s"]
    return {
        "problems": len(problems), "methods": len(meths), "rows": len(df),
        "feasible_problems_3d": int(df[(df.method == "closed_form")].feasible.sum()),
        "closed_form_success_rate": float(cf.success_rate),
        "closed_form_max_cone_violation_N": float(cf.max_cone_violation_N),
        "closed_form_2d_success_rate": float(
            summary.set_index("method").loc["closed_form_2d"].success_rate),
        "socp_success_rate": float(summary.set_index("method").loc["socp/clarabel-native"]
                                   .success_rate),
        "batched_closed_form_solves_per_s": float(r.iloc[0]),
        "naive_solves_per_s": float(r.iloc[2]),
        "map_solves_per_s": float(r.iloc[4]),
        "loadavg_at_rates": list(extra["loadavg"]),
        "false_certificates_sound": int(cont[~cont.certificate.str.startswith("UNSOUND")]
                                        .false_certificates.sum()),
        "false_certificates_unsound": int(cont[cont.certificate.str.startswith("UNSOUND")]
                                          .false_certificates.sum()),
        "min_unilateral_fraction": float(cov.unilateral_fraction.min()),
        "wall_time_s": time.perf_counter() - t0,
    }
