"""What makes a motion dynamic rather than quasi-static, and which limits it uses.

From the dense samples of :func:`repro.verification.verify.sample`:

* amplitude: per joint max − min of q [rad]; CoM excursion: largest distance
  of the CoM from its initial position [m];
* ``dynamic_ratio``: peak over time of ‖D2 − D2_static‖ / ‖D2_static‖ with
  moments taken about the CoM: D2_static is the weight (0 moment, force m·g)
  and D2 − D2_static = −(dL_G/dt, m·a_G) (centroidal momentum rate,
  Pinocchio), so the ratio is ‖(dL_G/dt [N·m], m·a_G [N])‖ / (m·g [N])
  (a quasi-static motion has a ratio near 0); ``dynamic_ratio_force_peak``
  and ``dynamic_ratio_moment_peak`` split it into ‖m·a_G‖ / (m·g) [-] and
  ‖dL_G/dt‖ / (m·g) [m];
* active torque limits: joints whose peak |Γ_j| reaches ``active_fraction``
  (default 0.98) of Γ_max,j.

Robot-agnostic: the centroidal momentum rate is a 6-vector for the planar and
the 3D models alike (``hrp2_2d`` is a 3D multibody moving in the x-z plane), and the
amplitudes are over the actuated joints ``q[n_base:]``; it takes the samples
of :func:`repro.verification.verify.sample` for either base.  (The scenario files
quote a ratio of the base rows of ``pin.rnea`` instead, moments about the base
origin: a different number for the same motion.)
"""

from __future__ import annotations

from typing import Any

import numpy as np

from repro import models
from repro.errors import InputError
from repro.units import GRAVITY
from repro.verification.verify import Samples

G = GRAVITY  # [m/s²] (repro.units)


def dynamic_report(samples: Samples, robot_name: str, active_fraction: float = 0.98
                   ) -> dict[str, Any]:
    """Amplitude, CoM excursion, dynamic ratio and active torque limits of a motion.

    Args:
        samples: dense samples of the motion (planar or 3D robot).
        robot_name: the robot they belong to.
        active_fraction: a limit is active when peak |Γ_j| >= this fraction of Γ_max,j.

    Raises:
        InputError: samples that do not belong to ``robot_name`` (shapes).
    """
    robot = models.load(robot_name)
    nb = robot.n_base
    m_ = len(samples.t)
    if samples.q.shape != (m_, robot.nq) or samples.gamma.shape != (m_, robot.n_actuated) \
            or np.shape(samples.dhg) != (m_, 6) or np.shape(samples.com) != (m_, 3):
        raise InputError(f"samples: shapes do not match robot {robot_name!r} (q "
                         f"{samples.q.shape}, gamma {samples.gamma.shape}; expected nq = "
                         f"{robot.nq}, {robot.n_actuated} actuated)")
    if m_ == 0:
        raise InputError("samples: empty")
    q = samples.q[:, nb:]
    amp = q.max(axis=0) - q.min(axis=0)
    com_exc = float(np.max(np.linalg.norm(samples.com - samples.com[0], axis=1)))
    m = robot.total_mass
    ratio = np.linalg.norm(samples.dhg, axis=1) / (m * G)
    r_force = np.linalg.norm(samples.dhg[:, :3], axis=1) / (m * G)
    r_moment = np.linalg.norm(samples.dhg[:, 3:], axis=1) / (m * G)
    peak = np.max(np.abs(samples.gamma), axis=0) / np.asarray(robot.torque_limit)
    active = [n for n, p in zip(robot.joint_names, peak, strict=True) if p >= active_fraction]
    return {
        "amplitude_rad": {n: float(a) for n, a in zip(robot.joint_names, amp, strict=True)},
        "max_amplitude_rad": float(amp.max()),
        "com_excursion_m": com_exc,
        "dynamic_ratio_peak": float(ratio.max()),
        "dynamic_ratio_time_s": float(samples.t[int(np.argmax(ratio))]),
        "dynamic_ratio_force_peak": float(r_force.max()),
        "dynamic_ratio_moment_peak": float(r_moment.max()),
        "peak_torque_ratio": {n: float(p) for n, p in zip(robot.joint_names, peak,
                                                             strict=True)},
        "active_torque_limits": active,
    }


__all__ = ["dynamic_report"]
