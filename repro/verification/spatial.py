"""Names of the former 3D verification, kept as views of the one verification.

Names of the former 3D verification (``hrp2``, ``talos``), kept for the code that
imports them; every one is a view of the one verification
(:mod:`repro.verification.verify`, :mod:`repro.verification.sampler`,
:mod:`repro.verification.balance`, :mod:`repro.trajectory.contacts`).

Conventions (unchanged): q[:6] = (x, y, z, yaw, roll, pitch), nq == nv; D2 =
[Mx, My, Mz, Fx, Fy, Fz] [N·m, N] world frame, moments about the world origin; local
forces (t1, t2, n) of each point of :func:`repro.contact.frame_from_normal`.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from repro.errors import InputError
from repro.trajectory.contacts import POINTS_TOL, Stance
from repro.verification.balance import cop_margins, polygon_margin
from repro.verification.balance import socp_check as _socp_check
from repro.verification.sampler import base_wrench, centroidal_wrench

__all__ = ["POINTS_TOL", "Stances3D", "TorqueFunction3D", "base_wrench", "centroidal_wrench",
           "check_trajectory", "cop_margins", "polygon_margin", "sample", "sample_at",
           "sample_times", "socp_check", "stances", "verify"]

Stances3D = Stance


def check_trajectory(traj: Any, robot: Any) -> None:
    """Validate the parts of a 3D trajectory the verification reads.

    Validate the parts of a 3D trajectory the verification reads (InputError naming
    the field).
    """
    if robot.base != "spatial":
        raise InputError(f"robot: {robot.name!r} has a {robot.base!r} base; the 3D "
                         "verification needs base 'spatial'")
    names = [*robot.base_coordinates, *robot.joint_names]
    if list(traj.coordinates) != names:
        raise InputError(f"coordinates: expected the {len(names)} coordinates of "
                         f"{robot.name} (base {robot.base_coordinates} then joint_names), got "
                         f"{len(traj.coordinates)} that differ")
    P = np.asarray(traj.control_points)
    if P.ndim != 2 or P.shape[1] != robot.nq or not np.all(np.isfinite(P)):
        raise InputError(f"control_points: expected finite (n_ctrl, {robot.nq}), got "
                         f"{P.shape}")
    stances(traj, robot)


def stances(traj: Any, robot: Any) -> Stance:
    """The :class:`repro.trajectory.contacts.Stance` of a 3D trajectory."""
    from repro.trajectory.contacts import stance

    if getattr(robot, "base", None) != "spatial":
        raise InputError(f"robot: {getattr(robot, 'name', '')!r} has a "
                         f"{getattr(robot, 'base', None)!r} base; the 3D verification needs "
                         "base 'spatial'")
    names = [*robot.base_coordinates, *robot.joint_names]
    if list(traj.coordinates) != names:
        raise InputError(f"coordinates: expected the {len(names)} coordinates of "
                         f"{robot.name}")
    _check_phases(traj)
    return stance(traj, robot)


def _check_phases(traj: Any) -> None:
    from repro.trajectory.file import check_phases

    check_phases(traj.phases, traj.duration)


class TorqueFunction3D:
    """Γ(t) [N·m] of a 3D trajectory with the closed-form contact forces.

    Γ(t) [N·m] (m, n_act) of a 3D trajectory with the closed-form contact forces, on
    floats, float jets and interval jets (:meth:`MotionFunctions.torques`).
    """

    def __init__(self, traj: Any, robot: Any = None):
        from repro import models
        from repro.trajectory.functions import MotionFunctions

        self.traj = traj
        self.robot = robot if robot is not None else models.load(traj.robot)
        self.st = stances(traj, self.robot)
        self.functions = MotionFunctions(traj, self.robot)

    def __call__(self, t: Any) -> Any:
        """Γ at times or time jets t (m, n_act) [N·m]."""
        return self.functions.torques(t)


def sample_times(st: Stance, duration: float, rate: float) -> tuple[np.ndarray, np.ndarray]:
    """Sample times [s] at ``rate`` plus the left side of every switch, and their phases."""
    from repro.verification.sampler import sample_times as _times

    t, ph, _ = _times(st, duration, rate)
    return t, ph


def sample(traj: Any, rate: float = 1000.0) -> Any:
    """Dense samples of a 3D trajectory (:func:`repro.verification.verify.sample`)."""
    from repro import models
    from repro.verification import verify as _v

    robot = models.load(traj.robot)
    stances(traj, robot)
    return _v.sample(traj, rate, robot=robot)


def sample_at(traj: Any, t: Any, phase: Any = None, *, robot: Any = None,
              st: Any = None) -> Any:
    """The quantities of :func:`sample` at given times t (m,) [s] (any rate)."""
    from repro import models
    from repro.trajectory.functions import MotionFunctions
    from repro.verification import sampler

    robot = robot if robot is not None else models.load(traj.robot)
    stances(traj, robot)
    return sampler.sample_at(MotionFunctions(traj, robot), t, phase)


def socp_check(st: Stance, s: Any, mass: float, every: int = 1):
    """SOCP feasibility of D2 at every ``every``-th sample.

    SOCP feasibility of D2 at every ``every``-th sample
    (:func:`repro.verification.balance.socp_check`).
    """
    return _socp_check(st, s, mass, every)


def verify(traj: Any, rate: float = 1000.0, certify_order: int = 6,
           certify_max_depth: int = 6, socp_every: int = 1, certificate: bool = True):
    """:func:`repro.verification.verify.verify` (the one verification)."""
    from repro import models
    from repro.verification import verify as _v

    robot = models.load(traj.robot)
    stances(traj, robot)
    return _v.verify(traj, rate, certify_order, certify_max_depth, socp_every, certificate,
                     robot=robot)
