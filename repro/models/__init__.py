"""Robot models: the HRP-2 reconstruction, its sagittal reduction, Talos, and robots as data.

``repro.models.load(name)`` returns a cached :class:`RobotModel` (shared between
callers: do not modify it in place); ``repro.models.names()`` lists the built-in and
registered names; ``repro.models.register(name, loader)`` adds one, and
``repro.models.from_table(table)`` builds (and registers) a robot from a URDF and a
robot table (:mod:`repro.models.spec`, :mod:`repro.models.urdf`).  Every model has a
composite floating base with nq == nv (see :mod:`repro.models.base` for the exact
meaning of the base coordinates and velocities; or a fixed base) and a quaternion
free-flyer twin (``.freeflyer_model``) with the mapping ``.to_freeflyer(q, v, a)``.

Index layout: ``q[:n_base]`` base coordinates (3D: x, y, z, yaw, roll, pitch;
2D: x, z, pitch; fixed: none), then the actuated joints in ``.joint_names`` order.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from repro.models.base import to_freeflyer
from repro.models.registry import builtins, load, names, register, register_spec, unregister
from repro.models.robot import ROLES, ContactFrame, PostureDefaults, RobotModel


def from_table(table: dict[str, Any], base_dir: str | Path | None = None,
               register_as: bool = True, where: str = "robot") -> RobotModel:
    """Build the model of a robot table (the ``[robot]`` table of a scenario).

    Args:
        table: the table (see :mod:`repro.models.spec`).
        base_dir: directory of relative paths (default: the working directory).
        register_as: also register it under its name (``load(name)`` then finds it).
        where: field path prefix of the error messages.

    Raises:
        ScenarioError: naming the field (bad URDF, unknown frame or joint, ...).
    """
    from repro.models import spec as _spec
    from repro.models import urdf as _urdf

    s = _spec.parse(table, base_dir, where)
    if register_as:
        return load(register_spec(s, where))
    return _urdf.build(s, where)


__all__ = ["ROLES", "ContactFrame", "PostureDefaults", "RobotModel", "builtins", "from_table",
           "load", "names", "register", "register_spec", "to_freeflyer", "unregister"]
