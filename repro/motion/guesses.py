"""Initial guesses of the motion NLP that already satisfy the contacts.

The default guess of :func:`repro.motion.problem.spline_variables` interpolates the key
postures linearly in time: between two key postures the contacts are not kept (the feet
of a 3D robot drift by millimetres in a transition, a hand goes through the table), and
nothing keeps the robot balanced.  :func:`contact_guess` replaces it by the solution of
the posture problem of :mod:`repro.postures` (IK with static balance) at the Greville
abscissa t_c of every free control point:

* the targets are the contacts active at t_c, at the scenario's targets (the same
  minimal-coordinate targets the drift rows hold);
* balance (CoM inside the support polygon with a margin, the paper's closed-form static
  forces in their cones, static torques within a fraction of the limits — the posture
  package's checks) is required on those contacts; where the balanced problem has no
  solution the posture is placed without balance, and where even that fails the default
  guess is kept (each fallback is recorded);
* the cost pulls towards the default guess at t_c (the key-posture interpolation), so
  the guess stays the scenario's motion, only made consistent;

then the free control points are chosen so that the spline passes through those
postures at the t_c (collocation at the Greville abscissae, a square system that the
Schoenberg–Whitney condition makes non-singular), solved per coordinate as a bounded
least-squares problem inside the joint limits (exact when the limits allow it).  Nothing
is tuned per case: the only choice is ``solver.guess`` (``"interpolate"`` | ``"contacts"``)
or the recovery stage ``"contacts"`` of :mod:`repro.motion.solve`.
"""

from __future__ import annotations

import time
from typing import Any

import numpy as np
import pandas as pd

from repro.errors import InputError, SolverError


def _targets(prob, keys) -> list:
    """The posture targets (:class:`repro.postures.Target`) of the problem's contacts."""
    from repro.postures import Target

    out = []
    for k in keys:
        c = prob.contacts[k]
        pt = c.pose_target
        rot = None if pt.rotation is None else np.array(pt.rotation, dtype=float)
        out.append(Target(c.frame, np.array(pt.position, dtype=float), rot,
                          np.asarray(c.normal, dtype=float)))
    return out


def posture_at(prob, t: float, q_ref: np.ndarray, balance: bool = True
               ) -> tuple[np.ndarray, str]:
    """A configuration at time t [s] with the contacts active then on their targets
    (module docstring), and how it was obtained (``balanced`` | ``placed`` |
    ``interpolated: <why>``)."""
    from repro import postures

    # the phases at t; at a switch, the one with the most contacts (each phase's contacts
    # hold on its closed time span: at the switch both stances' contacts are on target)
    tol = 1e-9 * prob.scenario.duration
    at = [ph for ph in prob.phases if ph.start - tol <= t <= ph.end + tol]
    keys = max(at, key=lambda ph: len(ph.contacts)).contacts if at else ()
    if not keys:
        return q_ref.copy(), "interpolated: no contact"
    targets = _targets(prob, keys)
    tries = ([("balanced", dict(balance=True)),
              ("balanced", dict(balance=True, closed_form_cones=False, torque_fraction=None))]
             if balance else [])
    tries.append(("placed", dict(balance=False)))
    why = ""
    for how, kw in tries:
        try:
            post = postures.solve(prob.robot, targets, q_ref=q_ref, limit_margin=0.0,
                                  margin=0.01, name=f"guess t={t:.3g}", **kw)
            return np.asarray(post.q, dtype=float), how
        except (SolverError, InputError) as exc:
            why = str(exc)
    return q_ref.copy(), f"interpolated: {why[:120]}"


def contact_guess(prob, balance: bool = True) -> tuple[np.ndarray, pd.DataFrame]:
    """Control points (n_ctrl, nq) [m, rad] of a guess that satisfies the contacts at the
    Greville abscissae (module docstring), and one row per free control point: time [s],
    how its posture was obtained, the largest change from the default guess [rad, m],
    the collocation residual (largest |spline(t_c) - posture|: 0 unless the joint limits
    cut the collocation) [rad, m], seconds.

    Args:
        prob: a :class:`repro.motion.problem.Problem`.
        balance: require static balance of the postures.
    """
    sp = prob.spline
    x0 = np.asarray(prob.x0, dtype=float)
    fixed = prob.fixed.all(axis=1)
    free = np.flatnonzero(~fixed)
    tg = sp.greville
    Q = x0.copy()
    recs: list[dict[str, Any]] = []
    for c in free:
        t0 = time.perf_counter()
        q, how = posture_at(prob, float(tg[c]), x0[c], balance)
        Q[c] = q
        recs.append({"control_point": int(c), "time_s": float(tg[c]), "how": how,
                     "change": float(np.abs(q - x0[c]).max()),
                     "seconds": time.perf_counter() - t0})
    # collocation: spline(t_c) = Q_c at the free control points' Greville abscissae, per
    # coordinate a bounded least-squares problem (exact when the collocated control points
    # are inside the joint limits, the closest spline inside them otherwise)
    from scipy.optimize import lsq_linear

    B = sp.basis(tg[free])
    rhs = Q[free] - B[:, fixed] @ x0[fixed]
    P = x0.copy()
    A = B[:, free]
    lb, ub = np.asarray(prob.lbx)[free], np.asarray(prob.ubx)[free]
    for j in range(P.shape[1]):
        if np.all(prob.fixed[free, j]):
            continue
        r = lsq_linear(A, rhs[:, j], bounds=(lb[:, j], ub[:, j]), method="bvls")
        P[free, j] = r.x
    P[prob.fixed] = x0[prob.fixed]
    res = np.abs(sp.basis(tg[free]) @ P - Q[free]).max(axis=1)
    for rec, r_ in zip(recs, res, strict=True):
        rec["collocation_residual"] = float(r_)
    return P, pd.DataFrame(recs)


__all__ = ["contact_guess", "posture_at"]
