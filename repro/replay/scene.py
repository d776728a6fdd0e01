"""The simulator scene of a plan: its world and the robot's contact geometry placed for it.

:func:`build` is what the experiment calls: the environment of the plan's contacts
(:func:`repro.replay.environment.from_contacts`) and the MuJoCo model
(:func:`repro.replay.sim.build`) with the friction of the plan (unless the settings
override it) and each point contact's sphere tangent to its point along the plan's
contact normal at touch-down (:func:`point_normals`).
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from repro.replay import environment as _env
from repro.replay import sim as _sim


def point_normals(plan) -> dict[str, np.ndarray]:
    """Contact frame -> its contact normal in the frame, for every one-point contact.

    The normal [unit] at the first planned active sample of each one-point
    contact of the plan (a hand).
    """
    out: dict[str, np.ndarray] = {}
    r = plan.robot
    for i, c in enumerate(plan.contacts.values()):
        if len(np.atleast_2d(c.points_local)) != 1:
            continue
        on = np.flatnonzero(plan.active[:, i])
        if on.size == 0:
            continue
        k = int(on[0])
        R = r.frame_placement(plan.q[k], r.contact(c.frame).frame).rotation
        out[c.frame] = R.T @ c.normal
    return out


def build(plan, settings: _sim.SimSettings | None = None, mu: float | None = None
          ) -> _sim.SimModel:
    """The :class:`repro.replay.sim.SimModel` of ``plan`` (module docstring).

    Args:
        plan: a :class:`repro.replay.plan.Plan`.
        settings: physics settings; their ``mu`` is replaced by ``mu`` or, when
            ``mu`` is None, by the plan's friction coefficient.
        mu: the simulated friction coefficient (default: the plan's).
    """
    settings = replace(settings or _sim.SimSettings(), mu=float(plan.mu if mu is None else mu))
    env = _env.from_contacts(plan.contacts.values())
    return _sim.build(plan.robot, env, settings, point_normals(plan))


__all__ = ["build", "point_normals"]
