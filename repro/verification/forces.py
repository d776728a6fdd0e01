"""Verification of the optimiser's forces of a ``qp_forces`` motion.

The optimiser's force polynomials F (:mod:`repro.trajectory.forces`) satisfy the
balance of the *Taylor polynomial* of D2 only: between them and the motion lies the
Taylor remainder r(t) = D2(t) + W·F(t) (W: the wrench of local forces applied at the
contact targets, ``W·K = −I``).  The *corrected* forces F* = F + K·r balance the motion
exactly (W·F* = −D2; for F = 0 they are the closed form), differ from the optimiser's by
K·r, and are the forces of the rigorous statements: :class:`QPTorqueFunction` (Γ with F*
on floats / jets / interval jets, what the ``taylor_model`` margin loop certifies) and
the one verification (:func:`repro.verification.verify.verify` with the forces file),
whose torque, unilaterality and friction families use F*.

:func:`verify_forces` reports, densely (Pinocchio, >= 1 kHz), how far the optimiser's
own forces are from that: balance residual, correction, distance to the closed form,
friction and unilaterality of F and of F*, torques with F*, and optionally the torque
certificate with F*.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np

__all__ = ["ForceVerification", "QPTorqueFunction", "verify_forces"]


class QPTorqueFunction:
    """Γ(t) [N·m] with the corrected optimiser forces F*.

    Γ(t) [N·m] (m, n_act) of a motion with the corrected optimiser forces F* (module
    docstring), on float times, float jets and interval jets
    (:meth:`repro.trajectory.functions.MotionFunctions.torques`).
    """

    def __init__(self, traj: Any, forces: Any, robot: Any = None):
        from repro.trajectory.functions import MotionFunctions

        self.traj = traj
        self.forces = forces
        self.functions = MotionFunctions(traj, robot, forces)
        self.robot = self.functions.robot

    def __call__(self, t: Any) -> Any:
        """Γ at times or time jets t (m, n_act) [N·m]."""
        return self.functions.torques(t)


@dataclass
class ForceVerification:
    """Dense verification of the optimiser's forces of a ``qp_forces`` motion.

    Attributes:
        balance_force: max |Fx, Fz| of D2 + W·F over the samples [N] (the Taylor
            remainder of D2: the optimiser's forces balance D2's polynomial only);
            balance_moment: max |My| of it [N·m].
        correction: max |F* − F| over samples and components [N].
        distance_closed_form: max |F − K·D2| [N] (how far the optimiser moved the forces).
        max_violation: family -> max violation (0 = satisfied): ``torque`` (Γ with F*)
            [N·m], ``friction`` / ``unilaterality`` of the optimiser's forces F
            (|F_t| − μF_n, −F_n) [N], ``friction_corrected`` / ``unilaterality_corrected``
            of F* [N].
        fmin_margin: min F_n − fmin of F over the samples [N].
        peak_torque_ratio: (n_act,) max |Γ_j| / Γ_max,j with F*.
        cost_dense: ∫ Σ Γ² dt with F* by the trapezoidal rule on the samples [N²·m²·s].
        certificate: :func:`repro.bounds.certify` table of Γ with F* (or None);
            certificate_summary: its summary.
        times: seconds per part.
    """

    balance_force: float
    balance_moment: float
    correction: float
    distance_closed_form: float
    max_violation: dict[str, float]
    fmin_margin: float
    peak_torque_ratio: np.ndarray
    cost_dense: float
    certificate: Any = None
    certificate_summary: dict[str, Any] = field(default_factory=dict)
    times: dict[str, float] = field(default_factory=dict)

    def to_dict(self) -> dict[str, Any]:
        """Plain numbers (for run.json and the tables)."""
        out = {"balance_force_N": float(self.balance_force),
               "balance_moment_Nm": float(self.balance_moment),
               "correction_N": float(self.correction),
               "distance_closed_form_N": float(self.distance_closed_form),
               "fmin_margin_N": float(self.fmin_margin),
               "cost_dense": float(self.cost_dense),
               "peak_torque_ratio": [float(x) for x in self.peak_torque_ratio],
               "certificate": self.certificate_summary.get("status", "not run"),
               "certificate_counts": {k: self.certificate_summary.get(k)
                                      for k in ("proved", "violated", "undecided")},
               "times_s": {k: float(v) for k, v in self.times.items()}}
        out.update({f"max_violation_{k}": float(v) for k, v in self.max_violation.items()})
        return out


def verify_forces(traj: Any, forces: Any, rate: float = 1000.0, certificate: bool = True,
                  certify_order: int = 6, certify_max_depth: int = 6, robot: Any = None
                  ) -> ForceVerification:
    """Verify the optimiser's forces of a ``qp_forces`` motion densely (module docstring).

    Args:
        traj: the motion (:class:`repro.trajectory.Trajectory`).
        forces: its :class:`repro.trajectory.forces.ForcePolynomials`.
        rate: samples per second [Hz] (>= 1000, both sides of every switch added).
        certificate: run :func:`repro.bounds.certify` on Γ with F*.
        certify_order: its Taylor-model order.
        certify_max_depth: its maximal number of bisections.
        robot: the robot model (default: the trajectory's).
    """
    from repro.trajectory.functions import MotionFunctions
    from repro.verification import sampler

    times: dict[str, float] = {}
    t0 = time.perf_counter()
    mf = MotionFunctions(traj, robot, forces)
    s = sampler.sample(mf, rate)
    cf = sampler.sample_at(MotionFunctions(traj, mf.robot), s.t, s.phase, s.left)
    times["dense"] = time.perf_counter() - t0
    robot = mf.robot
    st = mf.stance
    act = s.active
    F, Fs, Fc = s.optimiser, s.local, cf.local
    tau = np.asarray(robot.torque_limit, dtype=float)
    mu, fmin = st.mu, st.fmin

    def worst(vals: np.ndarray) -> float:
        return float(np.max(np.where(act, vals, -np.inf)))

    def ft(x: np.ndarray) -> np.ndarray:
        return np.linalg.norm(x[..., :2], axis=-1)

    gam = s.gamma
    viol = {"torque": max(0.0, float(np.max(np.abs(gam) - tau))),
            "friction": max(0.0, worst(ft(F) - mu * F[..., 2])),
            "unilaterality": max(0.0, worst(-F[..., 2])),
            "friction_corrected": max(0.0, worst(ft(Fs) - mu * Fs[..., 2])),
            "unilaterality_corrected": max(0.0, worst(-Fs[..., 2]))}
    actc = np.repeat(act[..., None], 3, axis=-1)
    sq = np.sum(gam ** 2, axis=1)
    r = s.residual
    out = ForceVerification(
        balance_force=float(np.max(np.abs(r[:, 3:]))),
        balance_moment=float(np.max(np.abs(r[:, :3]))),
        correction=float(np.max(np.abs(np.where(actc, Fs - F, 0.0)))),
        distance_closed_form=float(np.max(np.abs(np.where(actc, F - Fc, 0.0)))),
        max_violation=viol, fmin_margin=-worst(fmin - F[..., 2]),
        peak_torque_ratio=np.max(np.abs(gam), axis=0) / tau,
        cost_dense=float(np.sum(0.5 * (sq[1:] + sq[:-1]) * np.diff(s.t))), times=times)
    if certificate:
        from repro.bounds import certificate_summary, certify

        t0 = time.perf_counter()
        out.certificate = certify(mf.torques, mf.partition.edges, -tau, tau,
                                  order=certify_order, max_depth=certify_max_depth)
        out.certificate_summary = certificate_summary(out.certificate)
        times["certificate"] = time.perf_counter() - t0
    else:
        out.certificate_summary = {"status": "not run"}
    return out
