"""Non-dimensionalisation shared by the QP and SOCP formulations.

Forces are divided by a force scale ``s`` [N] (the norm of the wrench's
force, or of its moment divided by the stance radius; or a weight ``m g``
given by the user), moments are taken about the contact centroid and divided
by the stance radius ``L`` [m].  All unknowns and constraint rows are then
O(1), so that first-order and conic solvers whose tolerances are absolute
(SCS, OSQP, ECOS) behave the same whether forces are in newtons or not.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from repro.contact.contact import Contact, check_wrench, cross3, skew, stance_arrays


@dataclass
class ScaledStance:
    """A stance in scaled units: equality ``Geq x = beq(D2)`` with ``F = s x``."""

    positions: np.ndarray   # (n, 3) [m]
    rotations: np.ndarray   # (n, 3, 3)
    mu: np.ndarray          # (n,)
    weights: np.ndarray     # (n, 3) diagonal of the cost of Eq. 9
    centre: np.ndarray      # (3,) [m]
    length: float           # stance radius L [m]
    Geq: np.ndarray         # (6, 3n) rows: moments about centre / L, forces

    @classmethod
    def build(cls, contacts: Sequence[Contact]) -> ScaledStance:
        """The scaled stance of ``contacts``: centre and radius L from their positions [m]."""
        pos, rot, mu, w = stance_arrays(contacts)
        c = pos.mean(0)
        pc = pos - c
        L = float(max(np.sqrt((pc ** 2).sum(1).mean()), 1e-3))
        blocks = np.concatenate([skew(pc) @ rot / L, rot], axis=1)   # (n, 6, 3)
        return cls(pos, rot, mu, w, c, L, np.concatenate(list(blocks), axis=1))

    def scaled_rhs(self, wrench: np.ndarray, weight: float | None = None
                   ) -> tuple[np.ndarray, float]:
        """``(b, s)``: the scaled right-hand side ``b = rhs/s`` and the force scale s [N].

        ``s`` is ``weight`` if given, else the size of the wrench (>= 1e-9 N).
        """
        r = self.rhs_unscaled(wrench)
        s = float(weight) if weight is not None else float(max(np.sqrt(r @ r), 1e-9))
        return r / s, s

    def rhs_unscaled(self, wrench: np.ndarray) -> np.ndarray:
        """``-D2`` with moments about the centre, divided by L ([N])."""
        d2 = check_wrench(wrench)
        m = d2[:3] - cross3(self.centre, d2[3:])
        return -np.concatenate([m / self.length, d2[3:]])
