"""Rigorous margins of every row family built on polynomials: what the ``taylor_model``
margin loop tightens, and what certifies its final motion.

A family's rows bound the Bernstein coefficients of a polynomial p of a quantity y of
the motion (the torques Γ, the free-dynamics wrench D2 whose closed-form forces the cone
rows constrain, the contact pose residuals, the sphere-pair distances).  By Eq. 5 the
rows hold p on every interval; the true y = p + r differs by the remainder r (the Taylor
remainder, or the interpolation error of a Chebyshev interpolant).  If r ∈ [r_lo, r_hi]
on interval i (a *rigorous* enclosure: :func:`polynomial_margin`, a Taylor model of y in
interval arithmetic minus p, bounded by its Bernstein coefficients, plus its Lagrange
remainder), then rows tightened by the worst contribution of r (for a row a·y >= b:
a·p >= b − min_{r in the box} a·r) imply the limits for y itself on the whole interval.
The margins are measured at the previous solution, so the loop (in
:mod:`repro.motion.solve`) re-solves until the certificate of every family proves its
limits at the final solution.

:class:`Quantity` adapters (one per family) give, for a problem and a solution:

* ``function(P)``: y(t) written with :mod:`repro.scalars.taylor` / :mod:`repro.dynamics`
  on floats, numpy jets and interval jets (the B-spline through
  :func:`repro.bounds.spline_of_time`);
* ``coefficients(P)``: the per-interval power coefficients of the polynomial p the rows
  use (the family's evaluator at P);
* ``certificate_function(P)`` with its limits: a function whose certification
  (:func:`repro.bounds.certify`) proves the family's limits on every interval;
* ``tighten(family, r_lo, r_hi)``: the family's rows tightened by the margins.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from repro.bounds import certificate_summary, certify
from repro.bounds.enclosure import _bernstein_intervals, enclose
from repro.errors import InputError
from repro.scalars.intervals import Interval


def _interval_index(edges: np.ndarray, t: Any) -> np.ndarray:
    """Interval of each time of a float array or a (interval) jet (from its lower end)."""
    from repro.scalars.taylor import Jet

    if isinstance(t, Jet):
        c0 = t.coefficients[0]
        lo = np.asarray(c0.lo if isinstance(c0, Interval) else c0, dtype=float)
    else:
        lo = np.atleast_1d(np.asarray(t, dtype=float))
    tol = 1e-12 * max(1.0, float(edges[-1]))
    return np.clip(np.searchsorted(edges, lo + tol, side="right") - 1, 0, edges.size - 2)


def polynomial_margin(f: Callable, edges, C: np.ndarray, order: int, depth: int = 3
                      ) -> tuple[np.ndarray, np.ndarray]:
    """Rigorous bounds of ``f − p`` per interval, p(τ) = Σ_k C[i, k] τ^k (τ = t − e_i).

    Each interval is also cut into 2, 4, ... 2^depth equal pieces; on every piece f gets
    its own Taylor model (about the piece's start) and p is re-expanded there (a Taylor
    shift in interval arithmetic, so the bound stays rigorous); the bound of an interval
    is the hull over its pieces, and the smallest of the depths' bounds is kept (each is
    rigorous).  Why: the remainder of a Taylor model is an interval evaluation of the
    (n + 1)-th Taylor coefficient over the whole piece, whose overestimation (the
    wrapping of ~10^4 interval operations of a 30-dof RNEA) grows fast with the piece's
    width: on the coarse HRP-2 flexing (1/6 s intervals) one enclosure per interval gave
    torque margins of 2.9e6 N·m and drift margins of 8 cm, which no limit leaves room
    for, where the true errors are below a newton-metre and 0.1 mm.

    Args:
        f: function of time (m,) -> (m, dim) on floats and (interval) jets.
        edges: (N + 1,) interval edges [s] (f smooth inside each).
        C: (N, k, dim) power coefficients of p about each interval start (any degree).
        order: Taylor-model order of the enclosure of f (>= k − 1 is sensible).
        depth: the finest subdivision, 2^depth pieces per interval (0: one enclosure).

    Returns:
        (r_lo, r_hi), each (N, dim), r_lo <= 0 <= r_hi, with p + r_lo <= f <= p + r_hi on
        every interval (units of f).
    """
    e = np.asarray(edges, dtype=float)
    C = np.asarray(C, dtype=float)
    N, k, dim = C.shape
    if N != e.size - 1:
        raise InputError(f"C: {N} intervals, edges give {e.size - 1}")
    if int(depth) < 0:
        raise InputError(f"depth must be >= 0, got {depth!r}")
    n = max(int(order), k - 1)
    r_lo = np.full((N, dim), -np.inf)
    r_hi = np.full((N, dim), np.inf)
    for d in range(int(depth) + 1):
        lo, hi = _margin_on_pieces(f, e, C, n, 2 ** d)
        r_lo, r_hi = np.maximum(r_lo, lo), np.minimum(r_hi, hi)
    return r_lo, r_hi


def _margin_on_pieces(f: Callable, e: np.ndarray, C: np.ndarray, n: int, m: int
                      ) -> tuple[np.ndarray, np.ndarray]:
    """:func:`polynomial_margin` with every interval cut into ``m`` equal pieces."""
    from math import comb

    N, k, dim = C.shape
    frac = np.arange(m + 1) / m
    cuts = e[:-1, None] + frac[None, :] * (e[1:] - e[:-1])[:, None]   # (N, m + 1)
    cuts[:, -1] = e[1:]
    a, b = cuts[:, :-1].ravel(), cuts[:, 1:].ravel()                   # (N m,)
    owner = np.repeat(np.arange(N), m)
    enc = enclose(f, a, b, n, "start")
    c = enc.coefficients                       # Interval (N m, dim, n + 1) about t0 = a
    # p about the piece start a = e_i + δ: coefficient j = Σ_{l>=j} C_l binom(l, j) δ^(l−j)
    delta = Interval(a) - Interval(e[:-1][owner])                      # (N m,), outward
    Cp = Interval(np.zeros((N * m, dim, n + 1)))
    Cs = np.moveaxis(C, 1, 2)[owner]                                   # (N m, dim, k)
    for j in range(k):
        acc = Interval(np.zeros((N * m, dim)))
        for l_ in range(j, k):
            acc = acc + Interval(Cs[:, :, l_]) * (float(comb(l_, j))
                                                 * delta ** (l_ - j))[:, None]
        Cp[:, :, j] = acc
    D = c - Cp
    lo_tau = (Interval(a) - Interval(enc.t0)).lo
    hi_tau = (Interval(b) - Interval(enc.t0)).hi
    bb = _bernstein_intervals(D, lo_tau, np.nextafter(hi_tau - lo_tau, np.inf))
    rng = Interval(bb.lo.min(axis=-1), bb.hi.max(axis=-1)) + enc.remainder  # (N m, dim)
    bad = ~enc.defined
    plo = np.where(bad[:, None], -np.inf, np.minimum(rng.lo, 0.0)).reshape(N, m, dim)
    phi = np.where(bad[:, None], np.inf, np.maximum(rng.hi, 0.0)).reshape(N, m, dim)
    return plo.min(axis=1), phi.max(axis=1)


@dataclass
class Quantity:
    """The quantity behind one row family (module docstring).

    Attributes:
        family: the row family's name; dim: number of outputs of y.
        function: P -> y(t); coefficients: P -> (N, k, dim) of the rows' polynomial.
        certificate: P -> (g(t), lower, upper) whose certification proves the family.
        rows: which family rows; history: margins per round.
    """

    family: str
    function: Callable
    coefficients: Callable
    certificate: Callable
    history: list = field(default_factory=list)


def quantities(prob, tr) -> list[Quantity]:
    """The quantities of the polynomial row families of a transcription (torque, force
    on the closed form, drift, collision, environment), for the
    margin loop.  Their callables take the
    :class:`repro.motion.ipopt.Solution` (its control points, its force variables)."""
    from repro.bounds.splines import spline_of_time
    from repro.dynamics import split
    from repro.trajectory import from_solution
    from repro.trajectory.functions import MotionFunctions

    robot, edges = prob.robot, prob.edges
    na = robot.n_actuated
    out: list[Quantity] = []
    qp = prob.forced is not None

    def q_of(sol):
        return spline_of_time(prob.spline, sol.P, 2)

    def ev(sol):
        return tr.evaluation(sol.extras["x"], False)

    if "torque" in tr.by_name:
        tau = np.asarray(robot.torque_limit, dtype=float)

        def torque_function(sol):
            if robot.base == "fixed":  # Γ = M q̈ + h: the RNEA along the spline
                from repro.dynamics import rnea

                qt = q_of(sol)
                return lambda t: rnea(robot.model, *qt(t))
            # Γ(t) of the motion (Eq. 7): the closed-form forces, or with qp_forces the
            # optimiser's forces corrected to balance the motion exactly
            traj = from_solution(prob, sol.P)
            fp = None
            if qp:
                from repro.motion import qp_forces

                fp = qp_forces.from_solution(prob, sol)
            return MotionFunctions(traj, robot, fp).torques

        def torque_coeffs(sol):
            e = ev(sol)
            return e.forced_gamma if qp else e.torque[..., :na]

        out.append(Quantity("torque", torque_function, torque_coeffs,
                            lambda sol: (torque_function(sol), -tau, tau)))

    if "force" in tr.by_name and not qp:
        f_rows = tr.by_name["force"]
        wr = list(prob.contact_model.wrench_rows)

        def d2_function(sol):
            qt = q_of(sol)

            def f(t):
                q, v, a = qt(t)
                _, w = split(robot.model, q, v, a)
                return w[:, wr]

            return f

        def force_certificate(sol):
            y = d2_function(sol)
            A, lb = f_rows.slot_rows()  # (S, rmax, nw), (S, rmax) [N]

            def g(t):
                from repro.scalars import taylor as tl

                w = y(t)
                idx = _interval_index(edges, t)
                As, ls = A[idx], lb[idx]
                rows = []
                for a in range(As.shape[1]):
                    acc = w[:, 0] * 0.0 - ls[:, a] if tl.is_jet(w) else -ls[:, a]
                    for j in range(As.shape[2]):
                        if np.any(As[:, a, j] != 0.0):
                            acc = acc + w[:, j] * As[:, a, j]
                    rows.append(acc)
                return tl.stack(rows, axis=-1) if tl.is_jet(w) else np.stack(rows, axis=-1)

            return g, 0.0, None

        out.append(Quantity("force", d2_function,
                            lambda sol: ev(sol).torque[..., [na + j for j in wr]],
                            force_certificate))

    if "drift" in tr.by_name:
        f_d = tr.by_name["drift"]

        def pose_function(sol):
            qt = q_of(sol)
            return lambda t: prob.pose.residuals(robot.model, qt(t)[0])

        def drift_certificate(sol):
            y = pose_function(sol)
            inv = 1.0 / f_d.slot_tolerances()  # (S, n_pose) [1/m], 0 where inactive

            def g(t):
                return y(t) * inv[_interval_index(edges, t)]

            return g, -1.0, 1.0

        out.append(Quantity("drift", pose_function, lambda sol: ev(sol).pose,
                            drift_certificate))

    if "collision" in tr.by_name:
        from repro.dynamics.collision import distances

        margin = float(prob.scenario.constraints["collision_margin"])

        def dist_function(sol):
            qt = q_of(sol)
            return lambda t: distances(robot.model, qt(t)[0], prob.distances.pairs)

        out.append(Quantity("collision", dist_function,
                            lambda sol: prob.distances.values(sol.P),
                            lambda sol: (dist_function(sol), margin, None)))

    if "environment" in tr.by_name:
        env = prob.environment
        env_margin = np.array([r.margin for r in env.rows])

        def env_function(sol):
            # the rows on each interval's imposed candidates (a box's separating face)
            qt = q_of(sol)
            return lambda t: env.imposed(qt(t)[0], _interval_index(edges, t))

        def env_certificate(sol):
            y = env_function(sol)
            return (lambda t: y(t) - env_margin), 0.0, None

        out.append(Quantity("environment", env_function, lambda sol: env.values(sol.P),
                            env_certificate))
    return out


def certify_all(prob, qs: list[Quantity], sol, order: int, max_depth: int) -> dict[str, Any]:
    """Certify every quantity's limits at a solution: family -> {"summary", "table"}."""
    out = {}
    for q in qs:
        g, lo, hi = q.certificate(sol)
        cert = certify(g, prob.edges, lo, hi, order=order, max_depth=max_depth)
        out[q.family] = {"summary": certificate_summary(cert), "table": cert}
    return out


__all__ = ["Quantity", "certify_all", "polynomial_margin", "quantities"]
