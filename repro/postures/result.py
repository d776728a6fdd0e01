"""A solved posture and the checks it passed (:class:`Posture`, built by :func:`evaluate`)."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np

from repro.models import RobotModel
from repro.postures.balance import DEFAULT_MU, balance_lp, closed_form

if TYPE_CHECKING:  # pragma: no cover
    from repro.postures.ik import IKProblem


@dataclass
class Posture:
    """A solved posture and the checks it passed.

    Attributes:
        name: posture name; robot: robot name; params: the parameters it was built with.
        q: configuration (robot's layout) [m, rad].
        targets: contact name -> (k, 3) target positions of its points [m].
        reached: contact name -> (k, 3) positions reached [m].
        normals: contact name -> (3,) world surface normal.
        residual: max distance between reached and target points [m].
        com: (3,) centre of mass [m].
        support_polygon: (m, 2) vertices (x, y) of the support polygon [m]
            (2D robots: the two ends of the support interval, y = 0).
        com_margin: signed distance of the CoM projection to the polygon
            boundary, positive inside [m] (NaN: no supporting horizontal contact).
        force_margin: optimal value of the balance LP: the largest s such that
            forces with every normal component >= s and every pyramid facet
            slack >= s balance the weight [N]; > 0 means strictly balanced.
        lp_forces: contact name -> (k, 3) world forces of the LP solution [N].
        closed_form_forces: contact name -> (k, 3) local (t1, t2, n) forces of
            the paper's closed form, or None when ``repro.contact`` is missing.
        closed_form_cone_violation: max over points of (‖F_t‖ - μ F_n)⁺ and
            (-F_n)⁺ for the closed form [N], or None.
        min_collision_distance: smallest sphere-pair distance [m] (None in 2D).
        mu: friction coefficient used [-].
        iterations: SLSQP iterations; status: solver message.
        static_torque: (nv,) g(q) − Σ Jᵀ f with the forces named by
            ``torque_forces`` ("closed_form", or "lp" when the closed form is not
            used): base rows ~0 (equilibrium), actuated rows [N·m].
        torque_ratio: max over actuated joints of |τ| / torque_limit [-].
        supports: the contacts that carry load (the others are only in place).
        balance_required: whether the posture was solved with the balance rows.
    """

    name: str
    robot: str
    params: dict[str, Any]
    q: np.ndarray
    targets: dict[str, np.ndarray]
    reached: dict[str, np.ndarray]
    normals: dict[str, np.ndarray]
    residual: float
    com: np.ndarray
    support_polygon: np.ndarray
    com_margin: float
    force_margin: float
    lp_forces: dict[str, np.ndarray]
    closed_form_forces: dict[str, np.ndarray] | None
    closed_form_cone_violation: float | None
    min_collision_distance: float | None
    mu: float
    iterations: int
    status: str
    static_torque: np.ndarray = field(default_factory=lambda: np.zeros(0))
    torque_ratio: float = float("nan")
    torque_forces: str = ""
    supports: tuple[str, ...] = ()
    balance_required: bool = True

    @property
    def balanced(self) -> bool:
        """CoM strictly inside the support polygon and the balance LP strictly feasible."""
        return self.com_margin > 0 and self.force_margin > 0




def evaluate(robot: RobotModel, prob: IKProblem, q: np.ndarray, name: str, params: dict,
             nit: int, status: str) -> Posture:
    """Every check of a configuration q for the problem ``prob`` (see :class:`Posture`).

    Reached points, CoM margin, the balance LP and the closed-form forces on the
    supporting contacts, closest sphere pair, static torques.
    """
    targets, reached, normals = {}, {}, {}
    for t in prob.targets:
        c = robot.contact(t.contact)
        pts = c.points if t.rotation is not None else c.points[:1]
        targets[t.contact] = prob.target_points(t, c.points) if t.rotation is not None \
            else np.atleast_2d(t.position)
        reached[t.contact] = robot.contact_points(q, t.contact)[: len(pts)]
        normals[t.contact] = np.asarray(t.normal, float)
    residual = max(float(np.linalg.norm(reached[k] - targets[k], axis=1).max()) for k in targets)
    com = robot.com(q)
    cxy = com[[0, 1]]
    margin = float((prob.b - prob.A @ cxy).min()) if prob.A is not None else float("nan")
    mu = robot.mu if robot.mu is not None else DEFAULT_MU
    sup = [t.contact for t in prob.supports]
    if sup:
        pts = np.vstack([reached[k] for k in sup])
        nrm = np.vstack([np.repeat(normals[k][None], len(reached[k]), 0) for k in sup])
        s, f = balance_lp(pts, nrm, com, robot.total_mass, mu, planar=prob.planar)
        split = np.cumsum([len(reached[k]) for k in sup])[:-1]
        lp_forces = dict(zip(sup, np.split(f, split), strict=True))
        cf, cv = closed_form(pts, nrm, com, robot.total_mass, mu, prob.planar)
        cff = None if cf is None else dict(zip(sup, np.split(cf, split), strict=True))
    else:
        s, f, lp_forces, cf, cv, cff = -np.inf, np.zeros((0, 3)), {}, None, None, None
    dmin = None
    if prob.pairs:
        g, _ = prob.ineq(q)
        dmin = float(g[prob.families["clearance"]].min() + prob.clearance)
    if prob.cf_rows is not None:
        tau, which = prob.static_torque(q), "closed_form"
    else:
        tau, which = prob.static_torque(q, forces=f), "lp"
    ratio = float(np.max(np.abs(tau[robot.n_base:]) / robot.torque_limit)) \
        if robot.n_actuated else 0.0
    return Posture(name=name, robot=robot.name, params=params, q=q.copy(), targets=targets,
                   reached=reached, normals=normals, residual=residual, com=com,
                   support_polygon=prob.polygon, com_margin=margin, force_margin=s,
                   lp_forces=lp_forces, closed_form_forces=cff, closed_form_cone_violation=cv,
                   min_collision_distance=dmin, mu=mu, iterations=int(nit), status=status,
                   static_torque=tau, torque_ratio=ratio, torque_forces=which,
                   supports=tuple(sup), balance_required=prob.balance)
