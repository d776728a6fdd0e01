"""Contact forces of a multi-contact stance (paper §2, Eqs. 8-15).

* :mod:`~repro.contact.contact`: :class:`Contact`, grasp matrix, wrench helpers;
* :mod:`~repro.contact.closed_form`: the paper's closed form (Eqs. 9-15): scalar,
  batched over samples, constant map K (F = K·D2) and on jets;
* :mod:`~repro.contact.planar`: the sagittal 2D variant (3×3 Ω, exact-cone planar QP);
* :mod:`~repro.contact.cones`: Coulomb-cone checks and linearised pyramids;
* :mod:`~repro.contact.qp`: Eq. 9's cost under linearised cones (qpsolvers backends);
* :mod:`~repro.contact.socp`: exact cones (Clarabel native, cvxpy);
* :mod:`~repro.contact.continuous`: Eq. 8 certified over an interval (Bernstein);
* :mod:`~repro.contact.stances`: stances from geometry or from a robot model.

Conventions: wrench ``D2 = [Mx, My, Mz, Fx, Fy, Fz]`` (world frame, moments
about the world origin), forces (n, 3) in each contact's local frame
(t1, t2, n), ``Σ_i [P̂_i A_i; A_i] F_i + D2 = 0``, ``F_n > 0`` pushing.
"""

from repro.contact.closed_form import (
    apply_map,
    closed_form,
    closed_form_batch,
    closed_form_map,
    omega,
)
from repro.contact.cones import (
    cone_margin,
    cone_violation,
    in_cone,
    in_pyramid,
    pyramid_facets,
    pyramid_rows,
    unilaterality_violation,
)
from repro.contact.contact import (
    Contact,
    cross3,
    frame_from_normal,
    grasp_matrix,
    newton_euler_residual,
    skew,
    stance_arrays,
    weight_wrench,
    wrench_of_forces,
)
from repro.contact.continuous import (
    bernstein_forces,
    certify_hull,
    certify_scalar,
    friction_polynomial,
    hull_margins,
    sampled_margin,
    scalar_margins,
)
from repro.contact.planar import (
    Contact2D,
    closed_form_2d,
    closed_form_map_2d,
    grasp_matrix_2d,
    planar_to_3d,
    solve_qp_2d,
    wrench_of_forces_2d,
)
from repro.contact.qp import ContactQP, available_qp_solvers, solve_qp
from repro.contact.socp import ContactSOCP, available_socp_solvers, solve_socp
from repro.contact.solution import ContactSolution, objective

__all__ = [
    "Contact", "Contact2D", "ContactQP", "ContactSOCP", "ContactSolution", "apply_map",
    "available_qp_solvers", "available_socp_solvers", "bernstein_forces", "certify_hull",
    "certify_scalar", "closed_form", "closed_form_2d", "closed_form_batch", "closed_form_map",
    "closed_form_map_2d", "cone_margin", "cone_violation", "cross3", "frame_from_normal",
    "friction_polynomial", "grasp_matrix", "grasp_matrix_2d", "hull_margins", "in_cone",
    "in_pyramid", "newton_euler_residual", "objective", "omega", "planar_to_3d",
    "pyramid_facets", "pyramid_rows", "sampled_margin", "scalar_margins", "skew", "solve_qp",
    "solve_qp_2d", "solve_socp", "stance_arrays", "unilaterality_violation", "weight_wrench",
    "wrench_of_forces", "wrench_of_forces_2d",
]
