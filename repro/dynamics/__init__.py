"""Inverse dynamics and kinematics over generic scalars (floats, jets, intervals).

Public API: :func:`rnea`, :func:`split`, :func:`joint_torques`,
:func:`frame_placement`, :func:`contact_point_positions`, :func:`frame_jacobian`,
:func:`contact_jacobians`, :class:`ContactPoint`.
"""

from repro.dynamics.kinematics import (
    ContactPoint,
    contact_jacobians,
    contact_point_positions,
    frame_jacobian,
    frame_placement,
)
from repro.dynamics.rnea import rnea, split
from repro.dynamics.torques import generalized_contact_forces, joint_torques

__all__ = [
    "ContactPoint",
    "contact_jacobians",
    "contact_point_positions",
    "frame_jacobian",
    "frame_placement",
    "generalized_contact_forces",
    "joint_torques",
    "rnea",
    "split",
]
