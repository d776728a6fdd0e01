"""Robot models: ``hrp2`` (reconstruction), ``hrp2_2d`` (sagittal reduction), ``talos``.

``repro.models.load(name)`` returns a cached :class:`RobotModel` (shared
between callers: do not modify it in place); ``repro.models.names()`` lists the
registered names.  Every model has a composite floating base with nq == nv
(see :mod:`repro.models.base` for the exact meaning of the base coordinates
and velocities) and a quaternion free-flyer twin (``.freeflyer_model``) with
the mapping ``.to_freeflyer(q, v, a)``.

Index layout: ``q[:n_base]`` base coordinates (3D: x, y, z, yaw, roll, pitch;
2D: x, z, pitch), then the actuated joints in ``.joint_names`` order.
"""

from __future__ import annotations

from collections.abc import Callable
from functools import cache

from repro.errors import NotFoundError
from repro.models.base import to_freeflyer
from repro.models.robot import ContactFrame, RobotModel


def _hrp2() -> RobotModel:
    from repro.models import hrp2

    return hrp2.load()


def _hrp2_2d() -> RobotModel:
    from repro.models import hrp2_2d

    return hrp2_2d.load()


def _talos() -> RobotModel:
    from repro.models import talos

    return talos.load()


_REGISTRY: dict[str, Callable[[], RobotModel]] = {
    "hrp2": _hrp2,
    "hrp2_2d": _hrp2_2d,
    "talos": _talos,
}


def names() -> list[str]:
    """Names of the available models, sorted."""
    return sorted(_REGISTRY)


@cache
def load(name: str) -> RobotModel:
    """The model ``name`` (built once per process, then cached).

    Raises:
        NotFoundError: unknown name; the message lists the valid ones.
    """
    if name not in _REGISTRY:
        raise NotFoundError("model", name, _REGISTRY)
    return _REGISTRY[name]()


__all__ = ["ContactFrame", "RobotModel", "load", "names", "to_freeflyer"]
