"""The whole chain for one scenario: build -> solve -> trajectory file -> verify -> report.

A failed solve (IPOPT status other than success, or a ``taylor_model`` margin
loop that does not certify) is reported as failed with its status; its
trajectory is still saved and verified (so the failure can be inspected), but
:attr:`MotionResult.success` is False and tables must not present it as a result.

The verdict is the one verification's (:func:`repro.verification.verify.verify`): a
motion passes only if its solve succeeded and every family is within its tolerance on
the dense samples with a certificate that is not violated.  The tolerances are the
scenario's (``[tolerances]`` over :data:`repro.trajectory.tolerances.DEFAULTS`, the drift
tolerance ``constraints.drift_tolerance``), written into the trajectory file and checked
from it.  :meth:`MotionResult.row` carries ``verdict`` ("pass" / "fail: family, ..."),
``status_class`` (succeeded | acceptable | failed) beside IPOPT's ``status``, and per
family ``<family>_verdict``, ``_excess``, ``_tolerance``, ``_certificate``, ``_margin``
(:meth:`repro.verification.result.Verification.columns`).

With ``constraints.forces = "qp_forces"`` the optimiser's force polynomials are saved
as ``forces.json`` beside the trajectory (named in its ``contact_model.forces_file``,
format :mod:`repro.trajectory.forces`); the verdict's torque and contact families use
them, corrected to balance the motion exactly, and
:func:`repro.verification.forces.verify_forces` reports the optimiser's own forces
(``extras["qp_forces"]``, the ``qp_*`` columns of :meth:`MotionResult.row`); the legacy
``viol_*`` columns stay those of the closed-form forces applied to the motion.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from repro import trajectory
from repro.motion import diagnosis, ipopt, problem, solve
from repro.motion.scenario import Scenario
from repro.verification import dynamic as report
from repro.verification import verify


@dataclass
class MotionResult:
    """Outcome of :func:`run_scenario`.

    Attributes:
        scenario, problem, solution, trajectory, verification: the pieces.
        dynamic: :func:`repro.verification.dynamic.dynamic_report`.
        trajectory_path: the saved JSON sidecar (or None).
        build_time, verify_time: [s].
    """

    scenario: Scenario
    problem: problem.Problem
    solution: ipopt.Solution
    trajectory: trajectory.Trajectory
    verification: verify.Verification
    dynamic: dict[str, Any]
    trajectory_path: Path | None
    build_time: float
    verify_time: float
    extras: dict[str, Any] = field(default_factory=dict)

    @property
    def success(self) -> bool:
        """The solve (and its outer loops) succeeded (not the verdict: :attr:`passed`)."""
        return bool(self.solution.success)

    @property
    def passed(self) -> bool:
        """The motion passes the verification (solve succeeded, every family holds)."""
        return bool(self.verification.passed)

    def row(self) -> dict[str, Any]:
        """One tidy row for the comparison tables."""
        sc, s, v = self.scenario, self.solution, self.verification
        c = sc.constraints
        if c["method"] == "grid":
            params = f"samples={c['grid_samples']}"
        else:
            params = (f"order={c['order']},intervals={self.problem.n_intervals}"
                      + (",expansion=mid" if c["expansion"] == "mid" else ""))
        vd = v.to_dict()
        qp = self.extras.get("qp_forces")
        qd = qp.to_dict() if qp is not None else {}
        nan = float("nan")
        ms = self.solution.extras.get("multistart")
        row = {
            "scenario": sc.name, "constraint_method": c["method"], "parameters": params,
            "forces": c["forces"],
            "n_ctrl": sc.spline["n_ctrl"], "n_variables": self.problem.n_params,
            "n_constraints": int(s.extras.get("n_rows", -1)),
            "status": s.status, "status_class": s.status_class, "success": s.success,
            "solve_time_s": s.solve_time,
            "iterations": s.iterations, "t_function_s": s.t_function,
            "t_linear_algebra_s": s.t_linear_algebra,
            "t_setup_s": s.extras.get("t_setup", float("nan")),
            "t_construct_s": s.extras.get("t_construct", float("nan")), "cost": s.cost,
            "viol_torque_Nm": vd["max_violation_torque"],
            "viol_position_rad": vd["max_violation_position"],
            "viol_velocity_rad_s": vd["max_violation_velocity"],
            "viol_friction_N": vd["max_violation_friction"],
            "viol_unilaterality_N": vd["max_violation_unilaterality"],
            "drift_m": vd["max_drift_m"],
            "certificate": vd["certificate"],
            "cert_undecided": (vd["certificate_counts"] or {}).get("undecided"),
            "socp_infeasible_samples": vd["socp"]["infeasible"],
            "cop_margin_min_m": min(vd["cop_margin_m"].values()) if vd["cop_margin_m"]
            else float("nan"),
            "max_amplitude_rad": self.dynamic["max_amplitude_rad"],
            "com_excursion_m": self.dynamic["com_excursion_m"],
            "dynamic_ratio": self.dynamic["dynamic_ratio_peak"],
            "active_torque_limits": ";".join(self.dynamic["active_torque_limits"]) or "none",
            "multistart_starts": ms["starts"] if ms else 1,
            "multistart_successful": ms["successful"] if ms else int(s.success),
            "multistart_cost_spread": ms["cost_spread"] if ms else nan,
            "force_regularization": s.extras.get("force_regularization", nan),
            "qp_viol_torque_Nm": qd.get("max_violation_torque", nan),
            "qp_viol_friction_N": qd.get("max_violation_friction", nan),
            "qp_viol_unilaterality_N": qd.get("max_violation_unilaterality", nan),
            "qp_viol_friction_corrected_N": qd.get("max_violation_friction_corrected", nan),
            "qp_balance_residual_N": qd.get("balance_force_N", nan),
            "qp_balance_residual_Nm": qd.get("balance_moment_Nm", nan),
            "qp_force_correction_N": qd.get("correction_N", nan),
            "qp_distance_closed_form_N": qd.get("distance_closed_form_N", nan),
            "qp_certificate": qd.get("certificate", "not run") if qp is not None
            else "not applicable",
            "qp_active_torque_limits": (";".join(
                nm for nm, p in zip(self.problem.robot.joint_names, qp.peak_torque_ratio,
                                    strict=True) if p >= 0.98) or "none")
            if qp is not None else "not applicable",
            **diagnosis.columns_of(s),
        }
        # the verdict (repro.verification.result.Verification.columns): verdict,
        # solve_status, proved, forces_verified and the per-family columns
        row.update(v.columns())
        return row

    def solve_details(self) -> dict[str, Any]:
        """Per-iteration split of IPOPT's time [s] (CPU, its timing statistics), the number
        of IPOPT solves (continuation stages, exchange rounds, margin rounds), build and
        verification times [s], and the self-collision family (violation [m], closest
        sphere pair [m], NaN without sphere pairs): the 3D tables' columns beside
        :meth:`row`."""
        s, v = self.solution, self.verification
        it = max(int(s.iterations), 1)
        return {"t_function_per_iter_s": float(s.t_function) / it,
                "t_linear_algebra_per_iter_s": float(s.t_linear_algebra) / it,
                "solves": int(s.extras.get("solves", 1)),
                "viol_collision_m": float(v.max_violation.get("collision", float("nan"))),
                "min_distance_m": -float(v.margins.get("collision", float("nan"))),
                "verify_time_s": float(self.verify_time), "build_time_s": float(self.build_time)}


def run_scenario(sc: Scenario, out_dir: str | Path | None = None, show_progress: bool = False,
                 seed: int = 0, certificate: bool = True) -> MotionResult:
    """Build, solve, save (``out_dir/trajectory.{npz,json}`` and the IPOPT logs), verify.

    Args:
        sc: the scenario.
        out_dir: where the trajectory and logs go (None: a temporary log dir, no file).
        show_progress: IPOPT's iteration table on the console.
        seed: multi-start seed.
        certificate: run the rigorous certificate in the verification.
    """
    t0 = time.perf_counter()
    log_dir = None if out_dir is None else Path(out_dir) / "ipopt"
    pb = problem.build(sc)
    bt = time.perf_counter() - t0
    sol = solve.solve(pb, log_dir=log_dir, show_progress=show_progress, seed=seed)
    info = {"status": sol.status, "status_class": sol.status_class, "success": sol.success,
            "iterations": sol.iterations, "solve_time_s": sol.solve_time, "cost": sol.cost}
    tr = trajectory.from_solution(pb, sol.P, info)
    if pb.obstacles and hasattr(tr, "environment"):  # the file's obstacles (trajectory v2)
        tr.environment = [ob.to_dict() for ob in pb.obstacles]
    fp = None
    if sc.constraints["forces"] == "qp_forces":
        from repro.motion import qp_forces
        from repro.verification.forces import verify_forces

        fp = qp_forces.from_solution(pb, sol)
        tr.contact_model["forces_file"] = "forces.json"
        if out_dir is not None:
            fp.save(out_dir)
    path = tr.save(out_dir) if out_dir is not None else None
    t0 = time.perf_counter()
    vs = sc.verify
    v = verify.verify(tr, rate=vs["rate"], certify_order=vs["certify_order"],
                      certify_max_depth=vs["certify_max_depth"], socp_every=vs["socp_every"],
                      certificate=certificate, robot=pb.robot, forces=fp)
    extras: dict[str, Any] = {}
    if fp is not None:
        extras["qp_forces"] = verify_forces(
            tr, fp, rate=vs["rate"], certificate=certificate,
            certify_order=vs["certify_order"], certify_max_depth=vs["certify_max_depth"],
            robot=pb.robot)
    vt = time.perf_counter() - t0
    dyn = report.dynamic_report(v.samples, pb.robot.name)
    return MotionResult(sc, pb, sol, tr, v, dyn, path, bt, vt, extras)


__all__ = ["MotionResult", "run_scenario"]
