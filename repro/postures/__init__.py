"""Key postures: inverse kinematics plus static balance, through Pinocchio.

A posture is a list of contact targets (:class:`Target`: a contact frame of the
robot on a surface), a reference configuration the cost pulls towards, and whether
static balance is required; :func:`solve` finds it (SLSQP on Pinocchio's Jacobians,
then a Gauss–Newton polish) and checks it: targets within 1e-6 m, joint limits, CoM
margin inside the support polygon, static balance by an independent friction-cone LP
(HiGHS), the paper's closed-form forces (Eq. 9, β = α = 1) in their cones, static
torques within a fraction of the limits, self-collision clearances.  An inadmissible
posture raises :class:`PostureError` naming every cause with its number.

Modules (one concept each): :mod:`~repro.postures.targets` (targets and surfaces),
:mod:`~repro.postures.kinematics`, :mod:`~repro.postures.balance` (support polygon,
LP, closed form), :mod:`~repro.postures.ik` (the problem and the solver),
:mod:`~repro.postures.result` (:class:`Posture`), :mod:`~repro.postures.named` (the
named postures from contact roles), :mod:`~repro.postures.generic` (target lists as
data), :mod:`~repro.postures.params` (declared parameters),
:mod:`~repro.postures.registry` (names, get, validation).

Available postures (``names()``; ``get(name, robot, **params)``):
``half_sitting`` (alias ``standing``), ``hands_on_table``, ``hands_on_wall``,
``sitting_on_chair`` and ``targets`` (a target list declared as data).
"""

from __future__ import annotations

from repro.postures.balance import DEFAULT_MU, FMIN, G, balance_lp, support_polygon
from repro.postures.generic import from_targets
from repro.postures.ik import (
    LIMIT_MARGIN,
    TARGET_TOL,
    TORQUE_FRACTION,
    IKProblem,
    PostureError,
    build,
    closed_form_feasible_com,
    solve,
)
from repro.postures.named import (
    feet_targets,
    half_sitting,
    hands_on_table,
    hands_on_wall,
    sitting_on_chair,
)
from repro.postures.params import Param
from repro.postures.registry import POSTURES, PostureKind, get, kind, names, validate_params
from repro.postures.result import Posture
from repro.postures.targets import Target, on_surface, targets_of

__all__ = [
    "DEFAULT_MU", "FMIN", "G", "LIMIT_MARGIN", "POSTURES", "TARGET_TOL", "TORQUE_FRACTION",
    "IKProblem", "Param", "Posture", "PostureError", "PostureKind", "Target", "balance_lp",
    "build", "closed_form_feasible_com", "feet_targets", "from_targets", "get", "half_sitting",
    "hands_on_table", "hands_on_wall", "kind", "names", "on_surface", "sitting_on_chair",
    "solve", "support_polygon", "targets_of", "validate_params",
]
