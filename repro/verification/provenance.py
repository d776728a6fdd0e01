"""What a motion claims about itself, checked.

What a motion claims about itself, checked: the solve record, the model it was planned
with, its limits and physics (against the robot model, or against a scenario).

* **solve** (:func:`solve_record`): ``Solve_Succeeded`` is ``optimal``,
  ``Solved_To_Acceptable_Level`` is ``acceptable`` (IPOPT's own success category: the
  optimality conditions reached only ``acceptable_tol``; the motion may still satisfy
  every limit, which is what the families verify — shown distinctly, counted as a
  success); any record with ``success`` false is ``failed`` (the motion fails).  A file
  **without a solve record** (a hand-made motion, another planner's) is judged on its
  families alone, reported as ``not recorded``: the verification is about the motion,
  not about who made it.
* **model** (:func:`model_checks`): the file's model fingerprint
  (:mod:`repro.models.fingerprint`) and limits against the robot model the verification
  loads: a mismatch fails the motion (``model`` / ``limits`` rows, naming the differing
  parts); a version 1 file records neither (``not recorded``).
* **scenario** (:func:`scenario_mismatches`): with a scenario, the file's physics (μ, β,
  α, fmin, forces mode), fingerprint and limits must equal the scenario's and its
  robot's; :func:`check_scenario` raises :class:`MismatchError` (an InputError: the
  command refuses, exit code 2) naming every differing field.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from repro.errors import InputError

__all__ = ["Check", "MismatchError", "check_scenario", "model_checks", "scenario_mismatches",
           "solve_record"]


class MismatchError(InputError):
    """The file was not planned with the physics / model / limits it is checked against."""


@dataclass
class Check:
    """One provenance check (solve, model, limits).

    One provenance check: ``name`` (solve, model, limits), ``status`` (ok, optimal,
    acceptable, failed, mismatch, not recorded), ``passed``, ``detail``.
    """

    name: str
    status: str
    passed: bool
    detail: str = ""

    def to_dict(self) -> dict[str, Any]:
        """The check as a dict."""
        return {"name": self.name, "status": self.status, "passed": self.passed,
                "detail": self.detail}


def solve_record(solve: dict[str, Any] | None) -> Check:
    """Classify the solve record (module docstring)."""
    if not solve:
        return Check("solve", "not recorded", True, "no solve in the file: the motion is "
                     "judged on its families")
    status = str(solve.get("status", ""))
    success = bool(solve.get("success", False))
    it = solve.get("iterations")
    more = f"{status}" + (f", {it} iterations" if it is not None else "")
    if not success:
        return Check("solve", "failed", False, more)
    if status == "Solve_Succeeded":
        return Check("solve", "optimal", True, more)
    if status == "Solved_To_Acceptable_Level":
        return Check("solve", "acceptable", True, more + " (IPOPT reached acceptable_tol, "
                     "not tol)")
    return Check("solve", "success", True, more)


def _limit_arrays(robot: Any) -> dict[str, np.ndarray]:
    return {"lower": np.asarray(robot.lower, float), "upper": np.asarray(robot.upper, float),
            "velocity": np.asarray(robot.velocity_limit, float),
            "torque": np.asarray(robot.torque_limit, float)}


def limit_differences(recorded: dict[str, Any] | None, robot: Any) -> list[str]:
    """Limit kinds (lower, upper, velocity, torque) that differ from the robot's."""
    if recorded is None:
        return []
    cur = _limit_arrays(robot)
    out = []
    for k, v in cur.items():
        r = np.asarray(recorded.get(k, []), dtype=float)
        if r.shape != v.shape or not np.allclose(r, v, rtol=1e-12, atol=0.0):
            out.append(k)
    return out


def model_checks(traj: Any, robot: Any) -> list[Check]:
    """The file's fingerprint and limits against the robot model (module docstring)."""
    from repro.models.fingerprint import differences, fingerprint

    out = []
    rec = (traj.model or {}).get("fingerprint") if traj.model else None
    if rec is None:
        out.append(Check("model", "not recorded", True, "the file records no model "
                         "fingerprint (version 1)"))
    else:
        diff = differences(rec, fingerprint(robot))
        out.append(Check("model", "mismatch" if diff else "ok", not diff,
                         f"{getattr(robot, 'name', '')}: differs in {', '.join(diff)}" if diff
                         else f"fingerprint {rec['sha256'][:12]} matches"))
    if traj.limits is None:
        out.append(Check("limits", "not recorded", True, "the file records no limits "
                         "(version 1): the robot model's are used"))
    else:
        diff = limit_differences(traj.limits, robot)
        out.append(Check("limits", "mismatch" if diff else "ok", not diff,
                         f"the file's {', '.join(diff)} limits differ from the robot "
                         "model's" if diff else "the file's limits are the robot model's"))
    return out


def scenario_mismatches(traj: Any, sc: Any, robot: Any) -> list[str]:
    """Fields in which a trajectory differs from a scenario.

    Fields in which a trajectory differs from a scenario (``"contact_model.mu: file
    1.0, scenario 0.3"``, ...); empty when it was planned with it.
    """
    from repro.models.fingerprint import differences, fingerprint

    out = []
    if traj.robot != sc.robot:
        out.append(f"robot: file {traj.robot!r}, scenario {sc.robot!r}")
    cm = traj.contact_model or {}
    phys = dict(sc.physics)
    for k in ("mu", "beta", "alpha", "fmin"):
        fv, sv = cm.get(k), phys.get(k)
        if sv is None:
            continue
        if fv is None or not np.isclose(float(fv), float(sv), rtol=1e-12, atol=0.0):
            out.append(f"contact_model.{k}: file {fv!r}, scenario {sv!r}")
    fm, sm = cm.get("forces", "closed_form"), sc.constraints.get("forces", "closed_form")
    if fm != sm:
        out.append(f"contact_model.forces: file {fm!r}, scenario {sm!r}")
    rec = (traj.model or {}).get("fingerprint") if traj.model else None
    if rec is not None:
        diff = differences(rec, fingerprint(robot))
        if diff:
            out.append(f"model.fingerprint: the file's {traj.robot} differs from the "
                       f"scenario's robot in {', '.join(diff)}")
    diff = limit_differences(traj.limits, robot)
    if diff:
        out.append(f"limits: the file's {', '.join(diff)} limits differ from the scenario's "
                   "robot")
    if abs(float(traj.duration) - float(sc.duration)) > 1e-9 * float(sc.duration):
        out.append(f"duration: file {traj.duration!r} s, scenario {sc.duration!r} s")
    return out


def check_scenario(traj: Any, sc: Any, robot: Any) -> None:
    """Refuse a file that differs from the scenario (MismatchError).

    Raise :class:`MismatchError` naming every field in which the file differs from the
    scenario (physics, model fingerprint, limits).
    """
    bad = scenario_mismatches(traj, sc, robot)
    if bad:
        raise MismatchError("; ".join(bad) + f" (the file was not planned with scenario "
                            f"{getattr(sc, 'name', '')!r}: refusing to verify it against it)")
