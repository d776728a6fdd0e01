"""The postures by name, with their declared parameters (a registry as data).

``names()`` lists them, ``get(name, robot, **params)`` solves one, and
``validate_params(name, params, robot)`` checks a parameter table before any solve
(unknown key, wrong type or range, unknown contact / joint / reference: a named
:class:`repro.errors.InputError`).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from repro.errors import NotFoundError
from repro.models import RobotModel
from repro.postures import generic, named
from repro.postures.ik import as_robot
from repro.postures.params import Param, validate
from repro.postures.result import Posture

_MARGIN = Param("margin", "number", "m", "CoM margin inside the support polygon", low=-1.0,
                high=1.0)
_TILT = Param("max_tilt", "number", "rad", "max angle hand normal / surface normal",
              low=0.0, high=3.1416)
_WIDTH = Param("hand_width", "optional_number", "m",
               "distance between the hand points (default: the robot's hand_spacing joints)",
               low=0.0)


@dataclass(frozen=True)
class PostureKind:
    """A named posture: its builder and its declared parameters."""

    name: str
    build: Callable[..., Posture]
    params: tuple[Param, ...]
    doc: str


POSTURES: dict[str, PostureKind] = {p.name: p for p in (
    PostureKind("half_sitting", named.half_sitting, (
        _MARGIN,
        Param("reference", "optional_str", "-",
              "robot reference configuration (default: the model's q0)"),
    ), "the reference configuration with every foot on the floor"),
    PostureKind("standing", named.half_sitting, (
        _MARGIN,
        Param("reference", "optional_str", "-",
              "robot reference configuration (default: the model's q0)"),
    ), "alias of half_sitting (the word for quadrupeds)"),
    PostureKind("hands_on_table", named.hands_on_table, (
        Param("height", "optional_number", "m", "table surface height", low=0.0, high=2.0),
        Param("distance", "optional_number", "m", "hand points ahead of the feet's midpoint",
              low=0.0),
        _WIDTH, _MARGIN,
        Param("com_x", "optional_number", "m", "imposed CoM x"),
        _TILT,
    ), "feet where half-sitting puts them, the hands on a horizontal table ahead"),
    PostureKind("hands_on_wall", named.hands_on_wall, (
        Param("distance", "optional_number", "m", "wall plane ahead of the feet's midpoint",
              low=0.0),
        Param("height", "optional_number", "m", "hand height", low=0.0),
        _WIDTH, _MARGIN, _TILT,
        Param("closed_form_cones", "bool", "-",
              "require the closed-form forces inside their cones"),
    ), "feet where half-sitting puts them, the hands on a vertical wall ahead"),
    PostureKind("sitting_on_chair", named.sitting_on_chair, (
        Param("seat_height", "number", "m", "seat surface height", low=0.05, high=1.0),
        Param("seat_x", "number", "m", "x of the seat frame"),
        Param("feet_x", "number", "m", "x of the sole frames"),
        _MARGIN,
    ), "the seat contact on a seat, the feet flat on the floor"),
    PostureKind("targets", generic.from_targets, (
        Param("targets", "targets", "-", "contact targets (repro.postures.generic)"),
        Param("reference", "reference", "-",
              "reference configuration name or {posture, params}"),
        Param("joints", "joints", "rad", "joint angles overriding the reference"),
        Param("balance", "bool", "-", "require static balance"),
        _MARGIN,
        Param("com_x", "optional_number", "m", "imposed CoM x"),
        Param("clearance", "number", "m", "collision-sphere clearance", low=-1e-12, high=1.0),
    ), "a target list declared as data (repro.postures.generic)"),
    PostureKind("configuration", generic.configuration, (
        Param("reference", "optional_str", "-",
              "robot reference configuration (default: the model's q0)"),
        Param("joints", "joints", "rad", "joint angles overriding the reference"),
    ), "a configuration given outright: no IK, no balance (fixed-base robots, given poses)"),
)}


def names() -> list[str]:
    """Names of the available postures."""
    return sorted(POSTURES)


def kind(name: str) -> PostureKind:
    """The :class:`PostureKind` ``name``; NotFoundError lists the valid names."""
    if name not in POSTURES:
        raise NotFoundError("posture", name, POSTURES)
    return POSTURES[name]


def validate_params(name: str, params: dict[str, Any], robot: RobotModel | str | None = None,
                    where: str = "params", resolve=None) -> dict[str, Any]:
    """Check the parameters of a posture.

    Check the parameters of posture ``name`` (see :mod:`repro.postures.params`);
    the target list of ``targets`` is checked against ``robot`` (required then).

    Returns:
        The validated parameters (numbers as floats; target lists hashable).

    Raises:
        NotFoundError: unknown posture name.
        InputError: unknown key, wrong type or range; the message starts with
            ``<where>.<key>``.
    """
    k = kind(name)
    out = validate(name, k.params, params, where)
    if name == "targets":
        if robot is None:
            raise ValueError("validate_params('targets', ...) needs the robot")
        out = generic.check(as_robot(robot), out, where, resolve=resolve)
    return out


def get(name: str, robot: RobotModel | str, **params) -> Posture:
    """Posture ``name`` for ``robot`` with ``params`` (validated first).

    Raises:
        NotFoundError: unknown name (the message lists the valid ones).
    """
    k = kind(name)
    p = validate_params(name, params, robot)
    return k.build(robot, **p)
