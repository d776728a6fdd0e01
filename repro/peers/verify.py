"""One independent verification for every solution, whatever tool produced it.

:func:`verify` takes the control points of a solution and measures, with code
that neither optimiser uses to constrain torques:

* the trajectory from ``scipy.interpolate.BSpline`` on the problem's clamped
  uniform knots (q, q̇, q̈ by scipy's own derivative splines);
* the torques from Pinocchio's C++ ``pinocchio.rnea`` at every time of a
  dense uniform grid (default 10 kHz, endpoints and every knot included):
  maximum violation of |τ_j| <= τ_max,j in N·m and in % of that joint's limit;
* position and velocity violations on the same grid [rad], [rad/s];
* the boundary conditions (rest to rest) [rad], [rad/s];
* the cost ∫_0^T Σ q̈² dt by Gauss-Legendre quadrature on every knot span
  (exact for the piecewise polynomial q̈²) [rad²/s³];
* the certificate of the torque limits, :func:`repro.bounds.certify` on
  the Taylor models of τ(t) (generic RNEA on interval jets of the spline,
  :func:`repro.bounds.spline_of_time`), on the given interval edges:
  ``proved`` (a guarantee for every t), ``violated`` (a violation proved at
  some t) or ``undecided``.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np
import pinocchio as pin
from scipy.interpolate import BSpline as ScipyBSpline

from repro.errors import InputError
from repro.peers.problems import PeerProblem

__all__ = ["Verification", "verify", "torque_function", "dense_torques", "interval_edges"]


@dataclass
class Verification:
    """Measured quality of one solution (units in the field names' docstrings).

    Attributes:
        rate: grid rate [Hz]; n_points: grid size.
        max_torque_violation: max_t,j (|τ_j| - τ_max,j)⁺ [N·m].
        max_torque_violation_pct: max_j of that joint's violation / τ_max,j [%].
        max_torque_ratio: max_t,j |τ_j| / τ_max,j [-].
        violation_time: time of the largest % violation [s] (NaN if none).
        max_position_violation [rad], max_velocity_violation [rad/s].
        boundary_error: max deviation from rest-to-rest conditions [rad, rad/s].
        cost: ∫ Σ q̈² dt [rad²/s³]; duration [s].
        certificate: ``proved`` / ``violated`` / ``undecided`` (or ``not run``).
        certificate_counts: verdict -> number of (interval, joint) rows.
        certificate_excess: largest proved violation [N·m] (0 if none).
        certificate_time: time of the certificate [s]; verify_time: dense check [s].
    """

    rate: float
    n_points: int
    max_torque_violation: float
    max_torque_violation_pct: float
    max_torque_ratio: float
    violation_time: float
    max_position_violation: float
    max_velocity_violation: float
    boundary_error: float
    cost: float
    duration: float
    certificate: str
    certificate_counts: dict
    certificate_excess: float
    certificate_time: float
    verify_time: float


def interval_edges(prob: PeerProblem, per_span: int) -> np.ndarray:
    """Uniform interval edges [s] refining every knot span into ``per_span`` pieces."""
    if isinstance(per_span, bool) or not isinstance(per_span, int | np.integer) or per_span < 1:
        raise InputError(f"per_span must be an integer >= 1, got {per_span!r}")
    sp = prob.spline
    e = np.linspace(0.0, prob.duration, sp.n_spans * int(per_span) + 1)
    e[-1] = prob.duration
    return e


def _scipy_spline(prob: PeerProblem, P: np.ndarray) -> ScipyBSpline:
    P = np.asarray(P, dtype=float)
    if P.shape != (prob.n_ctrl, prob.n_joints) or not np.all(np.isfinite(P)):
        raise InputError(f"P: expected finite control points of shape "
                         f"({prob.n_ctrl}, {prob.n_joints}), got {P.shape}")
    return ScipyBSpline(np.asarray(prob.spline.knots), P, prob.degree, extrapolate=False)


def dense_torques(prob: PeerProblem, P: np.ndarray, rate: float = 10_000.0):
    """(t [s], q [rad], q̇ [rad/s], q̈ [rad/s²], τ [N·m]) on the dense grid, by scipy and
    Pinocchio.  The grid is uniform at ``rate`` [Hz] plus every knot."""
    if not np.isfinite(rate) or rate <= 0:
        raise InputError(f"rate must be a positive frequency [Hz], got {rate!r}")
    T = prob.duration
    n = int(np.ceil(T * rate)) + 1
    t = np.union1d(np.linspace(0.0, T, n), prob.spline.breakpoints)
    s = _scipy_spline(prob, P)
    q, qd, qdd = s(t), s.derivative(1)(t), s.derivative(2)(t)
    # scipy leaves t = T undefined with extrapolate=False only beyond T; guard anyway
    if not (np.all(np.isfinite(q)) and np.all(np.isfinite(qd)) and np.all(np.isfinite(qdd))):
        raise InputError("P: the spline is not finite on [0, T]")
    model = prob.model
    data = model.createData()
    tau = np.empty_like(q)
    for i in range(t.size):
        tau[i] = pin.rnea(model, data, q[i], qd[i], qdd[i])
    return t, q, qd, qdd, tau


def torque_function(prob: PeerProblem, P: np.ndarray):
    """τ(t) [N·m] as a function of a time batch (floats, float jets, interval jets):
    the generic RNEA of :mod:`repro.dynamics` on :func:`repro.bounds.spline_of_time`."""
    from repro.bounds import spline_of_time
    from repro.dynamics import rnea

    q_of_t = spline_of_time(prob.spline, np.asarray(P, dtype=float), 2)

    def f(t):
        q, qd, qdd = q_of_t(t)
        return rnea(prob.model, q, qd, qdd)

    return f


def verify(prob: PeerProblem, P: np.ndarray, edges: np.ndarray | None = None,
           rate: float = 10_000.0, certificate: bool = True, certify_order: int = 6,
           certify_max_depth: int = 6) -> Verification:
    """Verify control points ``P`` (n_ctrl, n_joints) [rad] of a solution of ``prob``.

    Args:
        prob: the problem.
        P: control points.
        edges: interval edges [s] of the certificate (must refine the knot spans;
            default: the knot spans).
        rate: dense-grid rate [Hz].
        certificate: run :func:`repro.bounds.certify`.
        certify_order, certify_max_depth: its Taylor-model order and bisection depth.
    """
    from repro.bounds import certificate_summary, certify

    t0 = time.perf_counter()
    t, q, qd, qdd, tau = dense_torques(prob, P, rate)
    lim = prob.torque_limit
    excess = np.abs(tau) - lim[None, :]
    viol = np.maximum(excess, 0.0).max(axis=0)          # per joint [N·m]
    pct = 100.0 * viol / lim
    ratio = np.abs(tau) / lim[None, :]
    rel = excess / lim[None, :]
    i_worst = np.unravel_index(np.argmax(rel), rel.shape)
    vt = float(t[i_worst[0]]) if rel[i_worst] > 0 else float("nan")
    pos = max(float(np.max(q - prob.upper[None, :])), float(np.max(prob.lower[None, :] - q)), 0.0)
    vel = max(float(np.max(np.abs(qd) - prob.velocity_limit[None, :])), 0.0)
    bnd = max(float(np.abs(q[0] - prob.q_start).max()), float(np.abs(q[-1] - prob.q_goal).max()),
              float(np.abs(qd[0]).max()), float(np.abs(qd[-1]).max()))
    # cost: Gauss-Legendre on every span, exact for the polynomial q̈² (degree 2(k-2))
    s2 = _scipy_spline(prob, P).derivative(2)
    x, w = np.polynomial.legendre.leggauss(prob.degree + 1)
    bp = np.asarray(prob.spline.breakpoints)
    a, b = bp[:-1], bp[1:]
    tq = (0.5 * (a + b)[:, None] + 0.5 * (b - a)[:, None] * x[None, :]).ravel()
    wq = (0.5 * (b - a)[:, None] * w[None, :]).ravel()
    cost = float(np.sum(wq[:, None] * s2(tq) ** 2))
    t_dense = time.perf_counter() - t0
    verdict, counts, cexcess, t_cert = "not run", {}, 0.0, 0.0
    if certificate:
        t1 = time.perf_counter()
        e = np.asarray(bp if edges is None else edges, dtype=float)
        cert = certify(torque_function(prob, P), e, -lim, lim, order=certify_order,
                       max_depth=certify_max_depth)
        summ = certificate_summary(cert)
        verdict = summ["status"]
        counts = {k: summ[k] for k in ("proved", "violated", "undecided")}
        cexcess = summ["max_excess"]
        t_cert = time.perf_counter() - t1
    return Verification(
        rate=float(rate), n_points=int(t.size), max_torque_violation=float(viol.max()),
        max_torque_violation_pct=float(pct.max()), max_torque_ratio=float(ratio.max()),
        violation_time=vt, max_position_violation=pos, max_velocity_violation=vel,
        boundary_error=bnd, cost=cost, duration=float(prob.duration), certificate=verdict,
        certificate_counts=counts, certificate_excess=float(cexcess),
        certificate_time=t_cert, verify_time=t_dense)
