"""Contact forces as decision variables (``constraints.forces = "qp_forces"``): the rows
of the force polynomials, and the polynomials of a solve written as their file.

The NLP (:mod:`repro.motion.transcription`) gives every contact point a polynomial force per
interval of the constraint grid: the Bernstein coefficients of its local components
(F_t, F_n) [N], of the Taylor order n of the torque evaluator, are decision variables
(scaled by m·g).  On every interval of a phase it imposes

* Newton–Euler balance of the floating base, Eq. 9's constraint Σ_i wrench(F_i) + D2 = 0,
  as equalities on the n + 1 Bernstein coefficients of the order-n Taylor polynomial of
  D2 and of W·F (W: the wrench of the forces at the contact targets, the geometry of
  the closed form).  A polynomial of degree n vanishes iff its Bernstein (equivalently
  Taylor) coefficients do, so these are exactly "balance of the Taylor polynomials";
  they are linear in the force variables with the block W ⊗ I_{n+1}, of full row rank
  3(n + 1) for any non-degenerate stance, so they can never over-determine the problem
  (the build checks count and rank anyway).  Exact equalities rather than Bernstein
  bounds |·| <= tol: no extra parameter, half the rows, and the closed form
  F = K·D2 satisfies them exactly (W·K = −I), so the closed-form motion is feasible for
  the forces-as-variables problem and its cost is an upper bound of it;
* the planar Coulomb cone μF_n ∓ F_t >= 0 and unilaterality F_n >= fmin on the
  Bernstein coefficients of the force polynomials (the planar cone is polyhedral: the
  "inner pyramid" is the cone itself; a force polynomial whose Bernstein coefficients
  are in the convex cone stays in it on the whole interval — sound, continuous);
* the torques Γ = Γ_free − [Σ_i J_iᵀ A_i F_i]_actuated (Eq. 7, first row) with these
  polynomials, on Bernstein coefficients: with ``method = "taylor"`` of the degree-2n
  polynomial Taylor_n(Γ_free) − Taylor_n(J)ᵀ·A·F (the product with the force polynomial
  kept exact); with ``"taylor_model"`` of the order-n Taylor polynomial of Γ, whose full
  remainder the rigorous margins of the loop measure.  Truncating the product at order
  n, as the paper's method does for the closed form, drops J_k F_j τ^(k+j) (k + j > n):
  terms that grow with the force polynomial's high coefficients, which the optimiser
  chooses — on 2d-sit-to-stand it then found oscillating forces for which the true
  torques exceeded the limits by 10 N·m while every row held;

and the cost gains w_F ∫ Σ_i ‖F_i‖² dt (``constraints.force_regularization`` = w_F [m²],
exact through the Bernstein Gram matrix): without it the internal forces that produce no
torque (e.g. equal and opposite tangential forces at heel and toe) are undetermined.

What the polynomials do *not* satisfy exactly is the balance of the true D2 (only of its
Taylor polynomial): between the polynomial and the motion lies the Taylor remainder of
D2, r(t) = D2(t) + W·F(t).  The *corrected* forces F*(t) = F(t) + K·r(t) balance the
motion exactly (W·F* = −D2 because W·K = −I; for F = 0 they are the closed form) and are
the forces of the rigorous statements: the verification's torque and contact families
and the ``taylor_model`` margin loop use them
(:meth:`repro.trajectory.functions.MotionFunctions.torques` with the force polynomials),
and :func:`repro.verification.forces.verify_forces` reports the optimiser's own forces
densely.

This module writes the forces of a solve as the force-polynomial file
(:func:`from_solution`; format and loader: :mod:`repro.trajectory.forces`).
"""

from __future__ import annotations

import numpy as np

from repro.errors import InputError
from repro.trajectory.forces import ForcePolynomials


def from_solution(prob, sol) -> ForcePolynomials:
    """The force polynomials of a ``qp_forces`` solve (``sol.extras["forces"]``: (N, n + 1,
    n_points, c) Bernstein coefficients over the problem's contact points), written over
    every contact point of the robot (the layout of the verification; zeros and inactive
    for the points no contact of the scenario uses)."""
    if "forces" not in sol.extras:
        raise InputError("sol: not a qp_forces solution (no force variables)")
    if np.asarray(sol.extras["forces"]).shape[-1] != 2:
        raise InputError("sol: the force-polynomial file (repro.trajectory.forces) holds "
                         "planar (F_t, F_n) forces only; this solve has "
                         f"{np.asarray(sol.extras['forces']).shape[-1]} components")
    robot = prob.robot
    allp = [(name, cf.frame, np.asarray(p, dtype=float))
            for name, cf in robot.contact_frames.items() for p in np.atleast_2d(cf.points)]
    where = [next(j for j, (n, _, loc) in enumerate(allp)
                  if n == pt.contact_frame and np.allclose(loc, pt.local)) for pt in prob.points]
    Fm = np.asarray(sol.extras["forces"], dtype=float)
    N = prob.n_intervals
    F = np.zeros((N, Fm.shape[1], len(allp), Fm.shape[3]))
    F[:, :, where] = Fm
    act = np.zeros((N, len(allp)), dtype=bool)
    for i in range(N):
        act[i, [where[p] for p in prob.phases[prob.interval_phase[i]].point_index]] = True
    pts = [{"contact_frame": n, "frame": f, "local": loc.tolist()} for n, f, loc in allp]
    return ForcePolynomials(robot.name, prob.edges, prob.order, F, act, pts)


__all__ = ["from_solution"]
