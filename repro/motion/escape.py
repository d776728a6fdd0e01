"""How far the true contact residuals escape the polynomials the drift rows bound.

The drift rows of a transcription bound, per interval, a *polynomial* of each pose
residual row r(t) (minimal coordinates of a contact: position [m], orientation scaled by
the contact's length, :attr:`repro.motion.problem.Problem.pose_unit`): the Taylor
polynomial of the kinematics for ``taylor`` / ``taylor_model`` (the paper's, Eq. 2), the
Chebyshev interpolant of Pinocchio's values for ``chebyshev``.  The true residual differs
from it by the approximation error e(t) = r(t) − p(t), so a motion whose rows hold
|p(t)| ≤ ε keeps |r(t)| ≤ ε + max |e| only: the drift the verification measures can exceed
the band by that much (for the paper's method this is not a defect of the solve but the
approximation's escape, as Eq. 5 bounds the polynomial and not the function).

:func:`pose_row_error` measures max |e| on dense samples with Pinocchio (the residuals'
numeric evaluation, independent of the polynomial's construction), per row, over the
intervals where the row is imposed.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from repro.errors import InputError


@dataclass
class RowError:
    """Approximation error of the drift rows' polynomials at one motion.

    Attributes:
        per_row: (n_rows,) max |r(t) − p(t)| over the intervals where the row is imposed,
            in the row's unit ([m] position rows; orientation rows scaled, [m] as well
            after division by :attr:`pose_unit`).
        pose_unit: (n_rows,) the rows' tolerance multipliers (1, or 1 / L).
        contacts: (n_rows,) the contact key of each row.
        samples: samples per interval.
    """

    per_row: np.ndarray
    pose_unit: np.ndarray
    contacts: list[str]
    samples: int

    @property
    def max_band_units(self) -> float:
        """max over rows of the error divided by the row's multiplier [m] (0 without rows)."""
        if self.per_row.size == 0:
            return 0.0
        return float(np.max(self.per_row / self.pose_unit))


def pose_row_error(prob, P: np.ndarray, samples: int = 40) -> RowError:
    """Max |true residual − row polynomial| per drift row (module docstring).

    Args:
        prob: a built :class:`repro.motion.problem.Problem` with contacts.
        P: (n_ctrl, nq) control points [m, rad].
        samples: dense local times per interval (both ends included), >= 2.

    Raises:
        InputError: no pose rows (a motion without contacts), or samples < 2.
    """
    if prob.pose is None or len(prob.pose_rows) == 0:
        raise InputError("pose_row_error: the problem has no contact pose rows")
    if int(samples) < 2:
        raise InputError(f"samples: >= 2 expected, got {samples}")
    P = np.asarray(P, dtype=float)
    C = np.asarray(prob.pose.values(P))  # (N, k + 1, n_rows), power basis about the start
    edges = np.asarray(prob.edges, dtype=float)
    N, k1, nr = C.shape
    err = np.zeros(nr)
    tau01 = np.linspace(0.0, 1.0, int(samples))
    for i in range(N):
        active = np.asarray(prob.pose_active[i], dtype=bool)
        if not active.any():
            continue
        h = edges[i + 1] - edges[i]
        tau = tau01 * h
        Q = prob.spline.evaluate(P, edges[i] + tau)
        Y, _ = prob.pose.kin.evaluate_batch(Q, False)
        true = Y[:, prob.pose.rows]
        poly = np.stack([tau ** k for k in range(k1)], axis=1) @ C[i]  # (samples, n_rows)
        e = np.max(np.abs(true - poly), axis=0)
        err = np.where(active, np.maximum(err, e), err)
    return RowError(err, np.asarray(prob.pose_unit, dtype=float), list(prob.pose_rows),
                    int(samples))


__all__ = ["RowError", "pose_row_error"]
