"""The one verification applied to the fixed-base problems of the peer comparison.

The one verification (:func:`repro.verification.verify.verify`) applied to the
fixed-base problems of :mod:`repro.peers.problems`, whatever tool produced the solution.

:func:`verify` takes the control points of a solution, writes them as a fixed-base
:class:`repro.trajectory.Trajectory` (one phase, no contact; base convention
``fixed``) of a :class:`FixedBaseRobot` built from the problem, and runs the same
verification as every other motion — neither optimiser's code is used:

* the dense samples (default 10 kHz, endpoints and every knot included): the trajectory
  from ``scipy.interpolate.BSpline``, the torques from Pinocchio's ``pinocchio.rnea``:
  maximum violation of |τ_j| <= τ_max,j in N·m and in % of that joint's limit; position
  and velocity violations [rad], [rad/s];
* the certificates of every family: the torque limits by :func:`repro.bounds.certify`
  on Taylor models of τ(t) (generic RNEA on interval jets of the spline) on the given
  interval edges (``proved`` a guarantee for every t within the tolerance of
  :mod:`repro.trajectory.tolerances`, ``violated`` a violation proved at some t, or
  ``undecided``); positions and velocities by the exact per-span ranges;

and adds what is specific to these problems: the boundary conditions (rest to rest)
[rad], [rad/s] and the cost ∫_0^T Σ q̈² dt by Gauss-Legendre quadrature on every knot
span (exact for the piecewise polynomial q̈²) [rad²/s³].
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import pandas as pd
from scipy.interpolate import BSpline as ScipyBSpline

from repro.errors import InputError
from repro.peers.problems import PeerProblem

__all__ = ["FixedBaseRobot", "Verification", "dense_torques", "interval_edges",
           "torque_function", "trajectory_of", "verify"]


@dataclass
class FixedBaseRobot:
    """A fixed-base robot of a peer problem, in the shape the verification reads."""

    name: str
    model: Any
    joint_names: list[str]
    lower: np.ndarray
    upper: np.ndarray
    velocity_limit: np.ndarray
    torque_limit: np.ndarray
    base: str = "fixed"
    n_base: int = 0
    contact_frames: dict[str, Any] = field(default_factory=dict)
    collision_spheres: dict[str, Any] = field(default_factory=dict)
    collision_pairs: list[tuple[str, str]] = field(default_factory=list)
    parameters: pd.DataFrame = field(default_factory=pd.DataFrame)

    @classmethod
    def of(cls, prob: PeerProblem) -> FixedBaseRobot:
        """The robot of a peer problem."""
        return cls(prob.name, prob.model, list(prob.joint_names), prob.lower, prob.upper,
                   prob.velocity_limit, prob.torque_limit)

    @property
    def nq(self) -> int:
        """Number of coordinates (the joints)."""
        return self.model.nq

    @property
    def n_actuated(self) -> int:
        """Number of actuated joints (all of them)."""
        return self.model.nv

    @property
    def total_mass(self) -> float:
        """Total mass of the bodies [kg]."""
        return float(sum(self.model.inertias[j].mass for j in range(1, self.model.njoints)))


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
        certificate: the torque family's certificate: ``proved`` / ``violated`` /
            ``undecided`` (or ``not run``).
        certificate_counts: verdict -> number of (interval, joint) rows.
        certificate_excess: largest proved violation beyond the limit [N·m] (0 if none).
        certificate_time: time of the certificates [s]; verify_time: dense check [s].
        verdict: the one verification's verdict (``pass`` / ``fail: families``).
        result: the full :class:`repro.verification.result.Verification`.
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
    verdict: str = ""
    result: Any = None


def interval_edges(prob: PeerProblem, per_span: int) -> np.ndarray:
    """Uniform interval edges [s] refining every knot span into ``per_span`` pieces."""
    if isinstance(per_span, bool) or not isinstance(per_span, int | np.integer) or per_span < 1:
        raise InputError(f"per_span must be an integer >= 1, got {per_span!r}")
    sp = prob.spline
    e = np.linspace(0.0, prob.duration, sp.n_spans * int(per_span) + 1)
    e[-1] = prob.duration
    return e


def _checked(prob: PeerProblem, P: np.ndarray) -> np.ndarray:
    P = np.asarray(P, dtype=float)
    if P.shape != (prob.n_ctrl, prob.n_joints) or not np.all(np.isfinite(P)):
        raise InputError(f"P: expected finite control points of shape "
                         f"({prob.n_ctrl}, {prob.n_joints}), got {P.shape}")
    return P


def trajectory_of(prob: PeerProblem, P: np.ndarray, edges: np.ndarray | None = None) -> Any:
    """The fixed-base :class:`repro.trajectory.Trajectory` of control points P."""
    from repro.trajectory import Trajectory, robot_record

    P = _checked(prob, P)
    rec = robot_record(FixedBaseRobot.of(prob))
    names = list(prob.joint_names)
    e = None if edges is None else np.asarray(edges, dtype=float)
    return Trajectory(prob.name, names, names, prob.degree,
                      np.asarray(prob.spline.knots, dtype=float).copy(), P.copy(),
                      float(prob.duration),
                      [{"start": 0.0, "end": float(prob.duration), "contacts": []}],
                      {"mu": 0.0, "forces": "closed_form"}, e, prob.name, "",
                      None, base="fixed", model=rec["model"], limits=rec["limits"])


def dense_torques(prob: PeerProblem, P: np.ndarray, rate: float = 10_000.0):
    """Dense (t, q, q̇, q̈, τ) of a solution, by scipy and Pinocchio.

    (t [s], q [rad], q̇ [rad/s], q̈ [rad/s²], τ [N·m]) on the dense grid of the one
    verification's sampler (uniform at ``rate`` [Hz] plus every knot; scipy + Pinocchio).
    """
    from repro.trajectory.functions import MotionFunctions
    from repro.verification import sampler

    if not np.isfinite(rate) or rate <= 0:
        raise InputError(f"rate must be a positive frequency [Hz], got {rate!r}")
    mf = MotionFunctions(trajectory_of(prob, P), FixedBaseRobot.of(prob))
    s = sampler.sample(mf, max(float(rate), 1000.0)) if rate >= 1000.0 else \
        sampler.sample_at(mf, np.union1d(np.linspace(0.0, prob.duration,
                                                     int(np.ceil(prob.duration * rate)) + 1),
                                         prob.spline.breakpoints))
    return s.t, s.q, s.v, s.a, s.gamma


def torque_function(prob: PeerProblem, P: np.ndarray):
    """τ(t) [N·m] of a solution as a function of a time batch.

    τ(t) [N·m] as a function of a time batch (floats, float jets, interval jets):
    :meth:`repro.trajectory.functions.MotionFunctions.torques` of the fixed-base motion.
    """
    from repro.trajectory.functions import MotionFunctions

    return MotionFunctions(trajectory_of(prob, P), FixedBaseRobot.of(prob)).torques


def verify(prob: PeerProblem, P: np.ndarray, edges: np.ndarray | None = None,
           rate: float = 10_000.0, certificate: bool = True, certify_order: int = 6,
           certify_max_depth: int = 6) -> Verification:
    """Verify control points ``P`` (n_ctrl, n_joints) [rad] of a solution of ``prob``.

    Args:
        prob: the problem.
        P: control points.
        edges: interval edges [s] of the certificate (must refine the knot spans;
            default: the knot spans).
        rate: dense-grid rate [Hz] (>= 1000).
        certificate: run the certificates.
        certify_order: Taylor-model order of the certificates.
        certify_max_depth: their maximal number of bisections.
    """
    from repro.verification import verify as one

    if not np.isfinite(rate) or rate < 1000.0:
        raise InputError(f"rate: the dense verification samples at >= 1000 Hz, got {rate!r}")
    traj = trajectory_of(prob, P, edges)
    robot = FixedBaseRobot.of(prob)
    t0 = time.perf_counter()
    res = one.verify(traj, rate=rate, certify_order=certify_order,
                     certify_max_depth=certify_max_depth, certificate=certificate,
                     robot=robot)
    s = res.samples
    lim = prob.torque_limit
    excess = np.abs(s.gamma) - lim[None, :]
    viol = np.maximum(excess, 0.0).max(axis=0)
    rel = excess / lim[None, :]
    i_worst = np.unravel_index(np.argmax(rel), rel.shape)
    vt = float(s.t[i_worst[0]]) if rel[i_worst] > 0 else float("nan")
    q, qd = s.q, s.v
    pos = max(float(np.max(q - prob.upper[None, :])), float(np.max(prob.lower[None, :] - q)),
              0.0)
    vel = max(float(np.max(np.abs(qd) - prob.velocity_limit[None, :])), 0.0)
    bnd = max(float(np.abs(q[0] - prob.q_start).max()), float(np.abs(q[-1] - prob.q_goal).max()),
              float(np.abs(qd[0]).max()), float(np.abs(qd[-1]).max()))
    # cost: Gauss-Legendre on every span, exact for the polynomial q̈² (degree 2(k-2))
    s2 = ScipyBSpline(np.asarray(prob.spline.knots), _checked(prob, P), prob.degree).derivative(2)
    x, w = np.polynomial.legendre.leggauss(prob.degree + 1)
    bp = np.asarray(prob.spline.breakpoints)
    a, b = bp[:-1], bp[1:]
    tq = (0.5 * (a + b)[:, None] + 0.5 * (b - a)[:, None] * x[None, :]).ravel()
    wq = (0.5 * (b - a)[:, None] * w[None, :]).ravel()
    cost = float(np.sum(wq[:, None] * s2(tq) ** 2))
    tc = res.families["torque"].certificate
    t_cert = float(sum(f.certificate.time_s for f in res.families.values()))
    t_all = time.perf_counter() - t0
    cexcess = float(tc.worst_value) if tc.status == "violated" else 0.0
    return Verification(
        rate=float(rate), n_points=int(s.t.size), max_torque_violation=float(viol.max()),
        max_torque_violation_pct=float((100.0 * viol / lim).max()),
        max_torque_ratio=float((np.abs(s.gamma) / lim[None, :]).max()),
        violation_time=vt, max_position_violation=pos, max_velocity_violation=vel,
        boundary_error=bnd, cost=cost, duration=float(prob.duration),
        certificate=tc.status, certificate_counts=dict(tc.counts), certificate_excess=cexcess,
        certificate_time=t_cert, verify_time=t_all - t_cert, verdict=res.verdict, result=res)
