"""The result of a contact-force solve (like qpsolvers' ``Solution``, with contact metrics)."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from repro.contact.contact import Contact, cross3, stance_arrays


@dataclass
class ContactSolution:
    """Forces of one stance and wrench, with how well they satisfy Eqs. 8-9.

    Attributes:
        forces: (n, 3) local forces (t1, t2, n) [N].
        found: the solver reported a solution.
        status: solver status string.
        objective: ``1/2 Σ β_i (α_i ‖F_t‖² + F_n²)`` [N²] (the cost of Eq. 9).
        newton_euler_residual: ``‖Σ G_i F_i + D2‖`` (moments about the contact centroid)
            [N, N·m].
        cone_violation: max over contacts of ``(‖F_t‖ − μ F_n)⁺`` [N] (exact Coulomb cone).
        unilaterality_violation: max over contacts of ``(fmin − F_n)⁺`` [N].
        build_time: time to build the problem [s] (0 when built once and reused).
        solve_time: time of the solve call [s].
        solver: name of the method/backend.
        extras: solver-specific information (iterations, ...).
    """

    forces: np.ndarray
    found: bool
    status: str
    objective: float
    newton_euler_residual: float
    cone_violation: float
    unilaterality_violation: float
    build_time: float
    solve_time: float
    solver: str
    extras: dict = field(default_factory=dict)


def objective(contacts: Sequence[Contact], forces: np.ndarray) -> float:
    """Cost of Eq. 9, ``1/2 Σ_i β_i (α_i ‖F_i^t‖² + (F_i^n)²)`` [N²]."""
    _, _, _, w = stance_arrays(contacts)
    return 0.5 * float(np.sum(w * np.asarray(forces) ** 2))


def make_solution(contacts: Sequence[Contact] | tuple, wrench: np.ndarray, forces: np.ndarray,
                  status: str, solver: str, build_time: float, solve_time: float,
                  fmin: float = 0.0, extras: dict | None = None) -> ContactSolution:
    """Assemble a :class:`ContactSolution` and evaluate its metrics.

    ``contacts`` may be the tuple returned by :func:`stance_arrays` (faster).
    """
    pos, rot, mu, w = contacts if isinstance(contacts, tuple) else stance_arrays(contacts)
    f = np.einsum("nij,nj->ni", rot, forces)
    r = np.concatenate([cross3(pos, f).sum(0), f.sum(0)]) + wrench
    c = pos.mean(0)
    r[:3] -= cross3(c, r[3:])
    margin = mu * forces[:, 2] - np.hypot(forces[:, 0], forces[:, 1])
    return ContactSolution(
        forces=forces, found=True, status=status,
        objective=0.5 * float(np.sum(w * forces ** 2)),
        newton_euler_residual=float(np.linalg.norm(r)),
        cone_violation=float(max(0.0, -margin.min())),
        unilaterality_violation=float(max(0.0, np.max(fmin - forces[:, 2]))),
        build_time=build_time, solve_time=solve_time, solver=solver, extras=extras or {})
