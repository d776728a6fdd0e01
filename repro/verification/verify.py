"""Independent verification of a motion: one verification for every robot.

Independent verification of a motion (a :class:`repro.trajectory.Trajectory`): one
verification for every robot — planar (``hrp2_2d``), spatial (``hrp2``, ``talos``) and
fixed-base arms (:mod:`repro.peers`).

Nothing here uses the optimiser or its constraint method:

1. **dense sampling** (:mod:`repro.verification.sampler`; >= 1 kHz, the knots and both
   sides of every force discontinuity) with Pinocchio's compiled dynamics and
   scipy's B-spline;
2. **one check and one certificate per family** (:mod:`repro.verification.families`):
   position, velocity (exact per-span ranges of the B-spline), torque, unilaterality,
   friction on the exact Coulomb cone, contact drift on minimal coordinates,
   self-collision, robot–environment distances (Taylor models with bisection,
   :func:`repro.bounds.certify`, on the functions of
   :class:`repro.trajectory.functions.MotionFunctions`);
3. **provenance** (:mod:`repro.verification.provenance`): the solve record, the model
   fingerprint and limits against the robot model;
4. **balance diagnostics** (:mod:`repro.verification.balance`): the SOCP check (would any
   force in the exact cones hold the motion?), CoP margins, the centroidal cross-check.

The result (:class:`repro.verification.result.Verification`) has ONE verdict
(``"pass"`` / ``"fail: families"``), the family table, and today's ``to_dict`` keys.
Tolerances: the file's (``tolerances``), else :data:`repro.trajectory.tolerances.DEFAULTS`;
or those given (a scenario's).

A ``qp_forces`` motion is verified with the optimiser's forces, corrected to balance
the motion exactly (F* = F + K·(D2 + W·F), :mod:`repro.verification.forces`), read from
its forces file (``contact_model.forces_file`` next to the trajectory, or ``forces=``);
without that file its torque / contact families cannot be verified and the motion
fails (check ``forces``).  Its legacy ``max_violation`` numbers stay those of the closed
form applied to the motion (the columns the forces-2d study compares).

This module also keeps the names the studies, viewers and tests import
(``TOLERANCES``, ``Samples``, ``sample``, ``torque_function``, ``TorqueFunction``,
``certificate_edges``), each a thin view of the one implementation.
"""

from __future__ import annotations

import time
from pathlib import Path
from typing import Any

import numpy as np

from repro.errors import InputError
from repro.trajectory.tolerances import DEFAULTS, Tolerances
from repro.verification.result import Verification
from repro.verification.sampler import Samples

__all__ = ["Samples", "TOLERANCES", "TorqueFunction", "Verification", "certificate_edges",
           "functions", "sample", "torque_function", "verify"]

#: Default tolerance of each family (one source: :mod:`repro.trajectory.tolerances`).
TOLERANCES = DEFAULTS.to_dict()


# --------------------------------------------------------------------------- building blocks
def functions(traj: Any, robot: Any = None, forces: Any = None,
              tolerances: Tolerances | None = None) -> Any:
    """The :class:`repro.trajectory.functions.MotionFunctions` of a motion."""
    from repro.trajectory.functions import MotionFunctions

    tol = tolerances if tolerances is not None else _file_tolerances(traj)
    return MotionFunctions(traj, robot, forces, drift_tolerance=tol.drift)


def _file_tolerances(traj: Any) -> Tolerances:
    return Tolerances.from_dict(getattr(traj, "tolerances", None) or None, "tolerances")


def sample(traj: Any, rate: float = 1000.0, robot: Any = None, forces: Any = None) -> Samples:
    """Dense samples of a motion.

    Dense samples at ``rate`` [Hz] (>= 1000) plus the knots and the left side of every
    switch (:func:`repro.verification.sampler.sample`).
    """
    from repro.verification import sampler

    return sampler.sample(functions(traj, robot, forces), rate)


class TorqueFunction:
    """Γ(t) [N·m] of a trajectory with its contact forces.

    Γ(t) [N·m] (m, n_act) of a trajectory with its contact forces, callable on float
    times, float jets and interval jets (:meth:`MotionFunctions.torques`).
    """

    def __init__(self, traj: Any, robot: Any = None, forces: Any = None):
        self.traj = traj
        self.functions = functions(traj, robot, forces)
        self.robot = self.functions.robot
        self.st = self.functions.stance

    def __call__(self, t: Any) -> Any:
        """Γ at times or time jets t (m, n_act) [N·m]."""
        return self.functions.torques(t)


def torque_function(traj: Any, robot: Any = None, forces: Any = None) -> TorqueFunction:
    """Γ(t) of a trajectory for :func:`repro.bounds.certify` (every robot)."""
    from repro.verification.spatial import TorqueFunction3D

    r = robot
    if r is None:
        from repro import models

        r = models.load(traj.robot)
    if getattr(r, "base", None) == "spatial":
        return TorqueFunction3D(traj, r)
    return TorqueFunction(traj, r, forces)


def certificate_edges(traj: Any) -> np.ndarray:
    """Edges of the certificate [s].

    Edges of the certificate [s]: the knots, the contact switches and the file's
    constraint intervals, merged (:attr:`MotionFunctions.partition`).
    """
    return np.array(functions(traj).partition.edges)


# --------------------------------------------------------------------------- the forces file
def _forces_of(traj: Any, forces: Any) -> tuple[Any, str, list[Any]]:
    """(force polynomials or None, forces mode, extra checks)."""
    from repro.verification.provenance import Check

    cm = traj.contact_model or {}
    mode = cm.get("forces", "closed_form")
    if forces is not None:
        return forces, "qp_forces (optimiser's forces, corrected to balance exactly)", []
    if mode != "qp_forces":
        return None, "closed_form", []
    from repro.trajectory import forces as ff

    name = cm.get("forces_file")
    d = traj.directory
    if name and d is not None and (Path(d) / name).exists():
        return ff.load(Path(d) / name), "qp_forces (optimiser's forces, corrected to " \
            "balance exactly)", []
    return None, "closed_form (qp_forces motion without its forces file)", [
        Check("forces", "missing", False,
              f"a qp_forces motion is verified with its forces file "
              f"({name or 'contact_model.forces_file'} not found): its torque and contact "
              "families were checked with the closed form instead")]


# --------------------------------------------------------------------------- legacy numbers
def _legacy(s: Samples, robot: Any, stance: Any, tau: np.ndarray, lim: dict[str, Any],
            nb: int) -> tuple[dict[str, float], dict[str, float]]:
    q, v = s.q[:, nb:], s.v[:, nb:]
    marg = {
        "torque": float(np.max(np.abs(s.gamma) - tau)) if s.gamma.size else -np.inf,
        "position": float(np.max(np.maximum(q - np.asarray(lim["upper"]),
                                            np.asarray(lim["lower"]) - q))),
        "velocity": float(np.max(np.abs(v) - np.asarray(lim["velocity"]))),
    }
    if stance.n_points and s.wrench is not None:
        act = s.active
        fn = s.local[..., 2]
        ft = np.linalg.norm(s.local[..., :2], axis=-1)
        marg["friction"] = float(np.max(np.where(act, ft - stance.mu * fn, -np.inf)))
        marg["unilaterality"] = float(np.max(np.where(act, -fn, -np.inf)))
        marg["drift"] = float(np.nanmax(s.drift)) if np.any(np.isfinite(s.drift)) else 0.0
    else:
        marg.update(friction=-np.inf, unilaterality=-np.inf, drift=0.0)
    if s.distances is not None:
        marg["collision"] = float(-s.distances.min())
    viol = {k: max(0.0, v) for k, v in marg.items() if k != "drift"}
    viol = {k: viol[k] for k in ("torque", "position", "velocity", "friction",
                                 "unilaterality") if k in viol}
    viol["drift"] = marg["drift"]
    if "collision" in marg:
        viol["collision"] = max(0.0, marg["collision"])
    return viol, marg


def _limits(robot: Any) -> dict[str, np.ndarray]:
    return {"lower": np.asarray(robot.lower, float), "upper": np.asarray(robot.upper, float),
            "velocity": np.asarray(robot.velocity_limit, float),
            "torque": np.asarray(robot.torque_limit, float)}


# --------------------------------------------------------------------------- verify
def verify(traj: Any, rate: float = 1000.0, certify_order: int = 6,
           certify_max_depth: int = 6, socp_every: int = 1, certificate: bool = True, *,
           robot: Any = None, forces: Any = None, tolerances: Tolerances | dict | None = None,
           families: list[str] | None = None) -> Verification:
    """Verify a trajectory (module docstring).

    Args:
        traj: the motion.
        rate: dense sampling rate [Hz] (>= 1000).
        certify_order: Taylor-model order of :func:`repro.bounds.certify`.
        certify_max_depth: its maximal number of bisections.
        socp_every: run the SOCP balance check on every k-th sample.
        certificate: run the certificates (the slow part); without them every family is
            ``not run`` and the verdict rests on the dense samples.
        robot: the robot model (default ``repro.models.load(traj.robot)``; fixed-base
            arms pass theirs).
        forces: a qp_forces motion's force polynomials (default: its forces file).
        tolerances: tolerances to check against (default: the file's, else the
            defaults); a dict overrides the defaults family by family.
        families: restrict to these families (default: every applicable one).

    Raises:
        InputError: bad arguments or an inconsistent file (the field named).
    """
    from repro import models
    from repro.verification import balance, sampler
    from repro.verification.families import applicable, run_family
    from repro.verification.provenance import model_checks, solve_record

    if isinstance(socp_every, bool) or not isinstance(socp_every, int | np.integer) or \
            socp_every < 1:
        raise InputError(f"socp_every: expected an integer >= 1, got {socp_every!r}")
    for name, v in (("certify_order", certify_order), ("certify_max_depth", certify_max_depth)):
        if isinstance(v, bool) or not isinstance(v, int | np.integer) or v < 0 or v > 30:
            raise InputError(f"{name}: expected an integer in [0, 30], got {v!r}")
    robot = robot if robot is not None else models.load(traj.robot)
    if isinstance(tolerances, dict):
        tolerances = Tolerances.from_dict(tolerances)
    tols = tolerances if tolerances is not None else _file_tolerances(traj)
    fp, mode, extra = _forces_of(traj, forces)
    times: dict[str, float] = {}
    t0 = time.perf_counter()
    mf = functions(traj, robot, fp, tols)
    times["setup"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    s = sampler.sample(mf, rate)
    times["dense"] = time.perf_counter() - t0
    lim = _limits(robot)
    nb = mf.n_base
    tau = lim["torque"]
    s_legacy = s
    if fp is not None:
        s_legacy = sampler.sample(functions(traj, robot, None, tols), rate)
    viol, marg = _legacy(s_legacy, robot, mf.stance, tau, lim, nb)
    peak = np.max(np.abs(s.gamma), axis=0) / tau

    names = applicable(mf)
    if families is not None:
        unknown = [f for f in families if f not in names]
        if unknown:
            raise InputError(f"families: {unknown[0]!r} is not a family of this motion "
                             f"(families: {', '.join(names)})")
        names = [n for n in names if n in families]
    results, cache = {}, {}
    for name in names:
        results[name] = run_family(name, mf, s, tols, lim, certificate, int(certify_order),
                                   int(certify_max_depth), cache)
    for name, f in results.items():
        times[f"family_{name}"] = f.time_dense + f.certificate.time_s

    t0 = time.perf_counter()
    counts, sidx, sforces = {"samples": 0, "feasible": 0, "infeasible": 0, "failed": 0}, \
        None, None
    if mf.stance.n_points and s.wrench is not None:
        counts, sidx, sforces = balance.socp_check(mf.stance, s, float(robot.total_mass),
                                                   int(socp_every))
    times["socp"] = time.perf_counter() - t0
    cop = balance.cop_margins(mf.stance, s) if s.wrench is not None else {}
    diag: dict[str, Any] = {}
    if s.wrench is not None:
        dd = np.abs(s.wrench - s.wrench_centroidal)
        diag["centroidal_crosscheck_force_N"] = float(dd[:, 3:].max())
        diag["centroidal_crosscheck_moment_Nm"] = float(dd[:, :3].max())
    diag["tolerances_source"] = "given" if tolerances is not None else (
        "file" if getattr(traj, "tolerances", None) else "defaults (the file states none)")
    tq = results.get("torque")
    cert = tq.certificate.table if tq is not None else None
    summ: dict[str, Any] = {"status": "not run"}
    if cert is not None:
        from repro.bounds import certificate_summary

        summ = certificate_summary(cert)
        times["certificate"] = tq.certificate.time_s
    checks = [solve_record(traj.solve)] + model_checks(traj, robot) + extra
    return Verification(viol, marg, peak, cert, summ, counts, cop, s, times, sidx, sforces,
                        families=results, tolerances=tols, checks=checks, forces_mode=mode,
                        diagnostics=diag)
