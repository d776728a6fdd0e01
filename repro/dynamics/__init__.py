"""Inverse dynamics and kinematics over generic scalars, and per-interval torque polynomials.

Generic scalars are floats, jets and intervals; the per-interval torque / D2
polynomials come with their derivative paths.

Numeric and generic (floats, numpy / CasADi / interval jets):
:func:`rnea`, :func:`split` (Eq. 7 without contact forces: Γ_free and D2),
:func:`joint_torques` (Eq. 7 first row with contact forces),
:func:`generalized_contact_forces`, :func:`frame_placement`,
:func:`contact_point_positions`, :func:`frame_jacobian`, :func:`contact_jacobians`,
:class:`ContactPoint`.

Along a B-spline (``repro.dynamics.paths``): :func:`spline_jets`,
:class:`TorquePolynomials` (paths ``"chebyshev"``, ``"casadi"``, ``"numpy"``),
:class:`ContactPhase`, :func:`closed_form_phase`, :func:`world_force_map`,
:class:`PolyValues`.

Taylor-jet graphs at compiled speed: :mod:`repro.dynamics.codegen` (CasADi functions
compiled to C, cached on disk, virtual-machine fallback), :mod:`repro.dynamics.jet_functions`
(values, Jacobian and curvature of a jet map from its top coefficient row),
:mod:`repro.dynamics.jet_graphs` (the graphs of the free dynamics, contact terms and
configuration maps), :mod:`repro.dynamics.torque_jets` (TorquePolynomials'
``casadi_backend="jets"/"compiled"`` and its ``curvature``) and
:mod:`repro.dynamics.kinematic_taylor` (Taylor polynomials of pose residuals and distances).

:func:`expanded_model` gives the composite-free twin of a model on which
Pinocchio's derivative algorithms are correct (they are not with
``JointModelComposite`` in Pinocchio 4.1).
"""

from repro.dynamics.compiled import expanded_model
from repro.dynamics.kinematics import (
    ContactPoint,
    contact_jacobians,
    contact_point_positions,
    frame_jacobian,
    frame_placement,
)
from repro.dynamics.paths import (
    ContactPhase,
    PolyValues,
    TorquePolynomials,
    closed_form_phase,
    spline_jets,
    world_force_map,
)
from repro.dynamics.rnea import rnea, split
from repro.dynamics.torques import generalized_contact_forces, joint_torques

__all__ = [
    "ContactPhase",
    "ContactPoint",
    "PolyValues",
    "TorquePolynomials",
    "closed_form_phase",
    "contact_jacobians",
    "contact_point_positions",
    "expanded_model",
    "frame_jacobian",
    "frame_placement",
    "generalized_contact_forces",
    "joint_torques",
    "rnea",
    "split",
    "spline_jets",
    "world_force_map",
]
