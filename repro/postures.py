"""Key postures: inverse kinematics plus static balance, through Pinocchio.

A posture is the solution of

    min_q  Σ_i w_i (q_i - q_ref,i)²
    s.t.   contact targets reached exactly (feet / seat: full placement of the
           contact frame; hands: position of the contact point),
           hand contact normals within ``max_tilt`` of the surface normal,
           joint position limits,
           CoM projection inside the support polygon with a margin [m],
           self-collision spheres of ``robot.collision_pairs`` apart (3D),

solved with SciPy's SLSQP on Pinocchio's analytic Jacobians (the composite
base makes ∂/∂q equal Pinocchio's ∂/∂v), then polished by Gauss–Newton steps
on the equality residuals so that every target is reached to ~1e-12 m.
Every returned :class:`Posture` has been checked: targets within 1e-6 m,
limits, CoM margin, and static balance by an independent friction-cone LP
(HiGHS): some contact forces inside the (inner-pyramid, hence exact) cones
with μ = ``robot.mu`` (0.3 for HRP-2) balance the weight.  When
``repro.contact`` is importable the paper's closed-form forces (Eq. 9,
β = α = 1) are computed too and their cone violation reported (3D only).

Available postures (``names()``; ``get(name, robot, **params)``):
``half_sitting``, ``hands_on_table``, ``hands_on_wall``, ``sitting_on_chair`` (2D).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import pinocchio as pin
from scipy.optimize import linprog, minimize
from scipy.spatial import ConvexHull

from repro.errors import InputError, NotFoundError, SolverError
from repro.models import RobotModel, load
from repro.models.base import base_rotation
from repro.scalars.linalg import skew
from repro.units import GRAVITY

G = GRAVITY  # [m/s²] (repro.units)
TARGET_TOL = 1e-6        # [m] every posture reaches its targets within this distance
DEFAULT_MU = 0.3         # friction coefficient when the robot states none [-]
FMIN = 1e-3              # [N] minimum normal force (public HRP-2 setup, pinocchio_inv_dyn)
LIMIT_MARGIN = 0.05      # [rad] key postures keep this distance from the joint limits
TORQUE_FRACTION = 0.8    # static torques of key postures within this fraction of the limits
_LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED


@dataclass
class Target:
    """A contact target.

    Attributes:
        contact: contact name of the robot (``robot.contact_frames``).
        position: (3,) world position [m] of the frame origin (placement
            targets) or of the contact point (point targets).
        rotation: (3, 3) world orientation of the contact frame (placement
            target), or None (point target: position only).
        normal: (3,) world surface normal, pointing out of the surface into the
            robot (used for the tilt constraint and the force check).
        max_tilt: [rad] maximum angle between the frame's contact normal and
            ``normal`` (point targets only).
    """

    contact: str
    position: np.ndarray
    rotation: np.ndarray | None = None
    normal: np.ndarray = field(default_factory=lambda: np.array([0.0, 0.0, 1.0]))
    max_tilt: float = np.pi / 4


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
            boundary, positive inside [m].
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

    @property
    def balanced(self) -> bool:
        """CoM strictly inside the support polygon and the balance LP strictly feasible."""
        return self.com_margin > 0 and self.force_margin > 0


# ------------------------------------------------------------------ helpers
def _robot(robot) -> RobotModel:
    if isinstance(robot, RobotModel):
        return robot
    if isinstance(robot, str):
        return load(robot)
    raise InputError(f"robot: expected a RobotModel or a model name, got {type(robot).__name__}")


def _planar(robot: RobotModel) -> bool:
    return robot.base == "planar"


def _rot_y(a: float) -> np.ndarray:
    return base_rotation(0.0, 0.0, a)


def _frame_from_normal(n: np.ndarray) -> np.ndarray:
    """Rotation with columns (t1, t2, n)."""
    n = n / np.linalg.norm(n)
    a = np.array([1.0, 0, 0]) if abs(n[0]) < 0.9 else np.array([0, 1.0, 0])
    t1 = np.cross(a, n)
    t1 /= np.linalg.norm(t1)
    return np.column_stack([t1, np.cross(n, t1), n])


class _Kin:
    """Kinematic quantities at one q, computed once (SLSQP asks fun and jac separately)."""

    def __init__(self, robot: RobotModel):
        self.robot = robot
        self.model = robot.model
        self.data = robot.model.createData()
        self.key = None

    def at(self, q: np.ndarray) -> _Kin:
        k = q.tobytes()
        if k != self.key:
            pin.computeJointJacobians(self.model, self.data, q)
            pin.updateFramePlacements(self.model, self.data)
            self.com = pin.centerOfMass(self.model, self.data, q, False).copy()
            self.Jcom = pin.jacobianCenterOfMass(self.model, self.data, q, False).copy()
            self._J = {}
            self.key = k
        return self

    def frame(self, name: str) -> tuple[pin.SE3, np.ndarray]:
        fid = self.robot.frame_id(name)
        if fid not in self._J:
            self._J[fid] = pin.getFrameJacobian(self.model, self.data, fid, _LWA)
        return self.data.oMf[fid], self._J[fid]

    def point(self, name: str, p_local: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        M, J = self.frame(name)
        r = M.rotation @ p_local
        return M.translation + r, J[:3] - skew(r) @ J[3:]


# --------------------------------------------------------------- the solver
class _Problem:
    def __init__(self, robot: RobotModel, targets: list[Target], q_ref: np.ndarray,
                 weights: np.ndarray, margin: float, clearance: float,
                 com_x: float | None, limit_margin: float = 0.0,
                 closed_form_cones: bool = False, torque_fraction: float | None = None):
        self.robot, self.targets, self.q_ref, self.w = robot, targets, q_ref, weights
        self.limit_margin = limit_margin
        self.torque_fraction = torque_fraction
        self._tk = _Kin(robot)  # separate cache: torque finite differences move q
        self._ineq_cache: tuple = (None, None)
        self.kin = _Kin(robot)
        self.planar = _planar(robot)
        self.margin, self.clearance, self.com_x = margin, clearance, com_x
        pts = []
        for t in targets:
            c = robot.contact(t.contact)
            if abs(t.normal[2]) > 0.99:  # horizontal surfaces support the weight vertically
                pts.append(self.target_points(t, c.points))
        if not pts:
            raise InputError("targets: no contact on a horizontal surface; no support polygon")
        self.polygon, self.A, self.b = _support_polygon(np.vstack(pts), self.planar)
        self.pairs = [] if self.planar else list(robot.collision_pairs)
        self.cf_rows = None
        self.force_map = None
        if closed_form_cones:
            self.cf_rows = self._closed_form_rows()

    def stance(self) -> tuple[np.ndarray, np.ndarray]:
        """Target contact points (k, 3) [m] and their surface normals (k, 3)."""
        P, N = [], []
        for t in self.targets:
            pts = self.target_points(t, self.robot.contact(t.contact).points)
            P.append(pts)
            N.append(np.repeat(np.asarray(t.normal, float)[None], len(pts), 0))
        return np.vstack(P), np.vstack(N)

    def _closed_form_rows(self) -> tuple[np.ndarray, np.ndarray]:
        """(G0, Gc): the closed-form forces' cone slacks are G0 + Gc · c_xy (>= 0 required).

        For a fixed stance the paper's forces are F = K · D2 (K constant) and at
        rest D2 is the weight's wrench, affine in the CoM: every force component,
        hence every facet slack of an inner 8-facet pyramid (2D: the exact cone
        |F_t| <= μ F_n) and F_n - fmin, is affine in the CoM.
        """
        P, N = self.stance()
        W = self.robot.total_mass * G
        mu = self.robot.mu if self.robot.mu is not None else DEFAULT_MU
        if self.planar:
            K = _closed_form_map(P, N, mu, planar=True)            # (2k, 3)
            # D2 = [My, Fx, Fz] = [W c_x, 0, -W]
            F0 = (K @ np.array([0.0, 0.0, -W])).reshape(-1, 2)
            Fc = (K @ np.array([W, 0.0, 0.0])).reshape(-1, 2)   # per unit c_x
            T = np.array([[n[2], 0.0, -n[0]] for n in N])      # world tangents of _frame_2d
            Nn = N / np.linalg.norm(N, axis=1, keepdims=True)
            self.force_map = (F0[:, :1] * T + F0[:, 1:] * Nn,
                              (Fc[:, :1] * T + Fc[:, 1:] * Nn)[:, :, None])
            rows0, rowsc = [], []
            for f0, fc in zip(F0, Fc, strict=True):
                rows0 += [f0[1] - FMIN, mu * f0[1] - f0[0], mu * f0[1] + f0[0]]
                rowsc += [fc[1], mu * fc[1] - fc[0], mu * fc[1] + fc[0]]
            return np.array(rows0), np.array(rowsc)
        K = _closed_form_map(P, N, mu, planar=False)               # (3k, 6)
        # D2 = [c x (-W z); -W z] = [-W c_y, W c_x, 0, 0, 0, -W]
        F0 = (K @ np.array([0, 0, 0, 0, 0, -W])).reshape(-1, 3)
        Fcx = (K @ np.array([0, W, 0, 0, 0, 0.0])).reshape(-1, 3)
        Fcy = (K @ np.array([-W, 0, 0, 0, 0, 0.0])).reshape(-1, 3)
        Rs = np.array([_contact_api()[0].frame_from_normal(n) for n in N])
        self.force_map = (np.einsum("kab,kb->ka", Rs, F0),
                          np.stack([np.einsum("kab,kb->ka", Rs, Fcx),
                                    np.einsum("kab,kb->ka", Rs, Fcy)], axis=2))
        ang = np.arange(8) * np.pi / 4
        dirs = np.column_stack([np.cos(ang), np.sin(ang)])
        c8 = mu * np.cos(np.pi / 8)  # apothem of the octagon inscribed in the cone
        rows0, rowsc = [], []
        for f0, fx, fy in zip(F0, Fcx, Fcy, strict=True):
            rows0.append(f0[2] - FMIN)
            rowsc.append([fx[2], fy[2]])
            for d in dirs:
                rows0.append(c8 * f0[2] - d @ f0[:2])
                rowsc.append([c8 * fx[2] - d @ fx[:2], c8 * fy[2] - d @ fy[:2]])
        return np.array(rows0), np.array(rowsc)

    @staticmethod
    def target_points(t: Target, local: np.ndarray) -> np.ndarray:
        if t.rotation is None:
            return np.atleast_2d(t.position)
        return local @ t.rotation.T + t.position

    # equality residuals and Jacobian
    def eq(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        k = self.kin.at(q)
        rs, Js = [], []
        for t in self.targets:
            c = self.robot.contact(t.contact)
            if t.rotation is not None:
                M, J = k.frame(c.frame)
                if self.planar:
                    R = M.rotation
                    pitch = np.arctan2(R[0, 2], R[0, 0])
                    pitch_t = np.arctan2(t.rotation[0, 2], t.rotation[0, 0])
                    dp = M.translation - t.position
                    rs.append([dp[0], dp[2], np.arctan2(np.sin(pitch - pitch_t),
                                                        np.cos(pitch - pitch_t))])
                    Js.append(J[[0, 2, 4]])
                else:
                    Re = M.rotation @ t.rotation.T
                    e = pin.log3(Re)
                    rs.append(np.concatenate([M.translation - t.position, e]))
                    Jr = pin.Jlog3(Re) @ Re.T @ J[3:]
                    Js.append(np.vstack([J[:3], Jr]))
            else:
                p, Jp = k.point(c.frame, c.points[0])
                d = p - t.position
                if self.planar:
                    rs.append(d[[0, 2]])
                    Js.append(Jp[[0, 2]])
                else:
                    rs.append(d)
                    Js.append(Jp)
        if self.com_x is not None:
            rs.append([k.com[0] - self.com_x])
            Js.append(k.Jcom[:1])
        return np.concatenate([np.atleast_1d(r) for r in rs]), np.vstack(Js)

    def contact_forces(self, com: np.ndarray) -> np.ndarray:
        """World closed-form static forces (k, 3) [N] of the stance for a CoM [m]."""
        F0, Fc = self.force_map
        cv = com[[0]] if self.planar else com[[0, 1]]
        return F0 + Fc @ cv

    def static_torque(self, q: np.ndarray, forces: np.ndarray | None = None) -> np.ndarray:
        """τ = g(q) − Σ J_iᵀ f_i [N·m, N] with the closed-form forces (or ``forces``)."""
        k = self._tk.at(q)
        F = self.contact_forces(k.com) if forces is None else forces
        tau = pin.computeGeneralizedGravity(self.robot.model, k.data, q).copy()
        i = 0
        for t in self.targets:
            c = self.robot.contact(t.contact)
            pts = c.points if t.rotation is not None else c.points[:1]
            for pl in pts:
                _, Jp = k.point(c.frame, pl)
                tau -= Jp.T @ F[i]
                i += 1
        return tau

    def torque_rows(self, q: np.ndarray, jacobian: bool = True
                    ) -> tuple[np.ndarray, np.ndarray]:
        """frac·τ_max ∓ τ_actuated >= 0 and its Jacobian (forward differences, h = 1e-7)."""
        nb = self.robot.n_base
        # solved 1e-4 inside the stated fraction, so SLSQP's ~1e-6 tolerance cannot exceed it
        lim = (self.torque_fraction - 1e-4) * self.robot.torque_limit
        t0 = self.static_torque(q)[nb:]
        h = 1e-7
        J = np.zeros((len(t0), len(q)))
        for j in range(len(q) if jacobian else 0):
            dq = q.copy()
            dq[j] += h
            J[:, j] = (self.static_torque(dq)[nb:] - t0) / h
        return np.concatenate([lim - t0, lim + t0]), np.vstack([-J, J])

    # inequality constraints g(q) >= 0 and Jacobian
    def ineq(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        key = q.tobytes()
        if self._ineq_cache[0] != key:
            self._ineq_cache = (key, self._ineq(q))
        return self._ineq_cache[1]

    def ineq_value(self, q: np.ndarray) -> np.ndarray:
        """Values only (no finite differences): for SLSQP's line search."""
        key = q.tobytes()
        if self._ineq_cache[0] == key:
            return self._ineq_cache[1][0]
        return self._ineq(q, jacobian=False)[0]

    def _ineq(self, q: np.ndarray, jacobian: bool = True) -> tuple[np.ndarray, np.ndarray]:
        k = self.kin.at(q)
        gs, Js = [], []
        # CoM in the support polygon: b - A c_xy - margin >= 0
        cxy = k.com[[0, 1]]
        gs.append(self.b - self.A @ cxy - self.margin)
        Js.append(-self.A @ k.Jcom[[0, 1]])
        # the paper's closed-form static forces inside their friction cones
        if self.cf_rows is not None:
            G0, Gc = self.cf_rows
            if self.planar:
                gs.append(G0 + Gc * k.com[0])
                Js.append(Gc[:, None] * k.Jcom[0][None, :])
            else:
                gs.append(G0 + Gc @ cxy)
                Js.append(Gc @ k.Jcom[[0, 1]])
        if self.cf_rows is not None and self.torque_fraction is not None:
            self.n_before_torque = sum(len(np.atleast_1d(x)) for x in gs)
            g, J = self.torque_rows(q, jacobian)
            gs.append(g)
            Js.append(J)
        # hand normals within max_tilt of the surface normal
        for t in self.targets:
            if t.rotation is None:
                c = self.robot.contact(t.contact)
                M, J = k.frame(c.frame)
                nz = M.rotation @ c.normal
                gs.append([nz @ t.normal - np.cos(t.max_tilt)])
                Js.append(np.cross(nz, t.normal)[None, :] @ J[3:])
        # sphere clearances
        if self.pairs:
            centres = {}
            for f, spheres in self.robot.collision_spheres.items():
                centres[f] = [(*k.point(f, np.asarray(c, float)), r) for c, r in spheres]
            for a, b in self.pairs:
                for ca, Ja, ra in centres[a]:
                    for cb, Jb, rb in centres[b]:
                        d = ca - cb
                        nd = np.linalg.norm(d)
                        u = d / nd
                        gs.append([nd - ra - rb - self.clearance])
                        Js.append(u[None, :] @ (Ja - Jb))
        return np.concatenate([np.atleast_1d(g) for g in gs]), np.vstack(Js)

    def cost(self, q):
        d = q - self.q_ref
        return float(np.sum(self.w * d * d)), 2.0 * self.w * d

    def bounds(self):
        """Joint limits shrunk by ``limit_margin`` (never excluding q_ref); base free."""
        r = self.robot
        nb = r.n_base
        m = self.limit_margin
        ref = self.q_ref[nb:]
        lo = np.concatenate([np.full(nb, -np.inf), np.minimum(r.lower + m, ref)])
        up = np.concatenate([np.full(nb, np.inf), np.maximum(r.upper - m, ref)])
        lo[nb:] = np.maximum(lo[nb:], r.lower)
        up[nb:] = np.minimum(up[nb:], r.upper)
        if not self.planar:  # keep the base angles away from the roll singularity
            lo[4], up[4] = -1.2, 1.2
        return lo, up


def _support_polygon(points: np.ndarray, planar: bool):
    """(vertices, A, b) with A the unit outward edge normals: inside <=> A c <= b."""
    if planar:
        xmin, xmax = points[:, 0].min(), points[:, 0].max()
        if xmax - xmin < 1e-9:
            raise InputError("targets: support interval has zero length")
        A = np.array([[1.0, 0.0], [-1.0, 0.0]])
        b = np.array([xmax, -xmin])
        return np.array([[xmin, 0.0], [xmax, 0.0]]), A, b
    xy = points[:, :2]
    hull = ConvexHull(xy)
    eq = hull.equations  # a x + b y + c <= 0 inside, (a, b) unit
    return xy[hull.vertices], eq[:, :2], -eq[:, 2]


def _polish(prob: _Problem, q: np.ndarray, lo: np.ndarray, up: np.ndarray,
            iters: int = 20) -> np.ndarray:
    """Gauss–Newton on the equality residuals, free variables only."""
    for _ in range(iters):
        r, J = prob.eq(q)
        if np.abs(r).max() < 1e-13:
            break
        free = (q > lo + 1e-12) & (q < up - 1e-12)
        dq = np.zeros_like(q)
        dq[free] = -np.linalg.lstsq(J[:, free], r, rcond=None)[0]
        q = np.clip(q + dq, lo, up)
    return q


def solve(robot: RobotModel | str, targets: list[Target], q_ref=None, weights=None,
          margin: float = 0.02, clearance: float = 0.005, com_x: float | None = None,
          limit_margin: float = LIMIT_MARGIN, closed_form_cones: bool | None = None,
          torque_fraction: float | None = TORQUE_FRACTION, name: str = "custom",
          params: dict | None = None, maxiter: int = 300) -> Posture:
    """Solve a posture for ``targets`` (see the module docstring).

    Args:
        robot: a RobotModel or a model name.
        targets: the contact targets.
        q_ref: reference posture the cost pulls towards (default ``robot.q0``).
        weights: (nq,) cost weights (default 1, base translations 10).
        margin: required distance of the CoM projection inside the polygon [m].
        clearance: required distance between collision spheres [m] (3D).
        com_x: optional equality on the CoM x coordinate [m].
        limit_margin: distance kept from the joint position limits [rad] (a key
            posture at a limit would leave a motion no room; a bound is never
            tightened past ``q_ref``).
        closed_form_cones: also require the paper's closed-form static forces
            (Eq. 9, β = α = 1) inside their friction cones (inner 8-facet pyramid,
            exact in 2D) with F_n >= 1e-3 N; default: True when ``repro.contact``
            is available.
        torque_fraction: with the closed-form forces, require the static joint
            torques within this fraction of the torque limits (headroom for the
            motion's dynamics); None: not required (always reported).
        name, params: recorded in the result.
        maxiter: SLSQP iteration limit.

    Raises:
        SolverError: SLSQP fails, or the checked result misses a target by more
            than 1e-6 m, leaves the limits, the polygon margin or static balance.
    """
    robot = _robot(robot)
    if not targets:
        raise InputError("targets: at least one contact target is needed")
    for t in targets:
        robot.contact(t.contact)  # NotFoundError listing the valid contacts
    q_ref = robot.q0.copy() if q_ref is None else np.asarray(q_ref, dtype=float)
    if weights is None:
        weights = np.ones(robot.nq)
        weights[: (2 if _planar(robot) else 3)] = 10.0
    if not (0.0 <= limit_margin < 0.5):
        raise InputError(f"limit_margin: expected in [0, 0.5) rad, got {limit_margin}")
    if closed_form_cones is None:
        closed_form_cones = _contact_api() is not None
    if torque_fraction is not None and not (0.0 < torque_fraction <= 1.0):
        raise InputError(f"torque_fraction: expected in (0, 1], got {torque_fraction}")
    prob = _Problem(robot, targets, q_ref, np.asarray(weights, float), margin, clearance, com_x,
                    limit_margin, bool(closed_form_cones), torque_fraction)
    lo, up = prob.bounds()
    x0 = np.clip(q_ref, lo, up)
    cons = [
        {"type": "eq", "fun": lambda q: prob.eq(q)[0], "jac": lambda q: prob.eq(q)[1]},
        {"type": "ineq", "fun": prob.ineq_value, "jac": lambda q: prob.ineq(q)[1]},
    ]
    res = minimize(lambda q: prob.cost(q), x0, jac=True, method="SLSQP",
                   bounds=list(zip(lo, up, strict=True)), constraints=cons,
                   options={"maxiter": maxiter, "ftol": 1e-12})
    q = _polish(prob, np.clip(res.x, lo, up), lo, up)
    posture = _evaluate(robot, prob, q, name, params or {}, res.nit, str(res.message))
    g = prob.ineq_value(q)
    if prob.cf_rows is not None and prob.torque_fraction is not None:
        g = g[np.r_[0:prob.n_before_torque, prob.n_before_torque + 2 * robot.n_actuated:len(g)]]
    problems = []
    if not res.success and posture.residual > TARGET_TOL:
        problems.append(f"SLSQP: {res.message}")
    if posture.residual > TARGET_TOL:
        problems.append(f"target residual {posture.residual:.3g} m > {TARGET_TOL:g} m")
    if g.min() < -1e-7:
        problems.append(f"inequality violated by {-g.min():.3g}")
    if not robot.in_limits(q, tol=1e-12):
        problems.append("joint limits violated")
    if torque_fraction is not None and prob.cf_rows is not None \
            and posture.torque_ratio > torque_fraction + 1e-9:
        problems.append(f"static torque at {posture.torque_ratio:.4f} of the limits "
                        f"> {torque_fraction}")
    if posture.force_margin <= 0:
        problems.append(f"no balancing forces inside the friction cones "
                        f"(LP margin {posture.force_margin:.3g} N)")
    if problems:
        raise SolverError(f"posture {name!r} on {robot.name}: " + "; ".join(problems),
                          status=str(res.message))
    return posture


# ----------------------------------------------------------- static balance
def balance_lp(points: np.ndarray, normals: np.ndarray, com: np.ndarray, mass: float,
               mu: float, planar: bool = False) -> tuple[float, np.ndarray]:
    """Largest s such that forces inside inner friction pyramids balance the weight.

    Variables: one world force per point (3D) or (f_x, f_z) per point (2D).
    Constraints: Σ f_i = m g ẑ, Σ p_i × f_i = c × m g ẑ; per point
    n·f >= s and (μ/√2) n·f ± t_k·f >= s (4-facet inner pyramid: inside it
    means inside the exact Coulomb cone); s <= m g.

    Args:
        points: (k, 3) contact points [m]; normals: (k, 3) unit surface normals.
        com: (3,) [m]; mass: [kg]; mu: friction coefficient.
        planar: sagittal problem (forces and moments in the x-z plane).

    Returns:
        (s [N], forces (k, 3) [N] world).  s <= 0: not strictly balanceable.

    Raises:
        SolverError: the LP solver fails (not for infeasibility: s is returned).
    """
    k = len(points)
    dims = [0, 2] if planar else [0, 1, 2]
    nd = len(dims)
    nvar = k * nd + 1
    W = mass * G
    Aeq, beq = [], []
    for ax in dims:  # force balance
        row = np.zeros(nvar)
        row[[i * nd + dims.index(ax) for i in range(k)]] = 1.0
        Aeq.append(row)
        beq.append(W if ax == 2 else 0.0)
    moment_axes = [1] if planar else [0, 1, 2]
    m_w = np.cross(com, [0.0, 0.0, W])
    for ax in moment_axes:
        row = np.zeros(nvar)
        for i, p in enumerate(points):
            S = skew(p)[ax]  # (p × f)_ax = S · f
            row[i * nd:(i + 1) * nd] = S[dims]
        Aeq.append(row)
        beq.append(m_w[ax])
    Aub, bub = [], []
    c = mu / np.sqrt(2.0) if not planar else mu
    for i, n in enumerate(normals):
        R = _frame_from_normal(np.asarray(n, float))
        n_ = R[:, 2][dims]
        tangents = [R[:, 0], R[:, 1]] if not planar else [np.cross([0.0, 1.0, 0.0], R[:, 2])]
        rows = [n_] + [c * n_ + sgn * t[dims] for t in tangents for sgn in (1.0, -1.0)]
        for r in rows:  # -(r·f) + s <= 0
            a = np.zeros(nvar)
            a[i * nd:(i + 1) * nd] = -r
            a[-1] = 1.0
            Aub.append(a)
            bub.append(0.0)
    cost = np.zeros(nvar)
    cost[-1] = -1.0
    bounds = [(None, None)] * (nvar - 1) + [(None, W)]
    res = linprog(cost, A_ub=np.array(Aub), b_ub=np.array(bub), A_eq=np.array(Aeq),
                  b_eq=np.array(beq), bounds=bounds, method="highs")
    if res.status == 2:  # infeasible even with s free: cannot happen (s -> -inf) but be safe
        return -np.inf, np.zeros((k, 3))
    if res.status != 0:
        raise SolverError("balance LP failed", status=res.message)
    f = np.zeros((k, 3))
    f[:, dims] = res.x[:-1].reshape(k, nd)
    return float(res.x[-1]), f


def _contact_api():
    """repro.contact's closed form, or None if that package is not installed."""
    try:
        from repro import contact
        from repro.contact import planar
    except ImportError:
        return None
    return contact, planar


def _closed_form_map(points, normals, mu, planar: bool) -> np.ndarray:
    api = _contact_api()
    if api is None:
        raise InputError("closed_form_cones: repro.contact is not available")
    contact, pl = api
    if planar:
        cs = [pl.Contact2D(position=p[[0, 2]], rotation=_frame_2d(n), mu=mu)
              for p, n in zip(points, normals, strict=True)]
        return pl.closed_form_map_2d(cs)
    cs = [contact.Contact(position=np.asarray(p, float),
                          rotation=contact.frame_from_normal(n), mu=mu)
          for p, n in zip(points, normals, strict=True)]
    return contact.closed_form_map(cs)


def _frame_2d(n: np.ndarray) -> np.ndarray:
    """Planar frame (columns t, n) in (x, z) coordinates for a world normal n."""
    nn = np.array([n[0], n[2]], dtype=float)
    nn /= np.linalg.norm(nn)
    t = np.array([nn[1], -nn[0]])  # t = n rotated by -90°: for n = +z, t = +x
    return np.column_stack([t, nn])


def _closed_form(points, normals, com, mass, mu, planar: bool):
    """Paper's closed-form static forces (β = α = 1) and their cone violation [N].

    Returns ``(forces (k, 3) local (t1, t2, n) — 2D: (t, 0, n) —, violation)``
    or ``(None, None)`` without ``repro.contact``.
    """
    if _contact_api() is None:
        return None, None
    W = mass * G
    K = _closed_form_map(points, normals, mu, planar)
    if planar:
        F2 = (K @ np.array([W * com[0], 0.0, -W])).reshape(-1, 2)
        F = np.column_stack([F2[:, 0], np.zeros(len(F2)), F2[:, 1]])
    else:
        d2 = np.concatenate([np.cross(com, [0.0, 0.0, -W]), [0.0, 0.0, -W]])
        F = (K @ d2).reshape(-1, 3)
    viol = np.maximum(np.linalg.norm(F[:, :2], axis=1) - mu * F[:, 2], 0.0)
    viol = np.maximum(viol, -F[:, 2])
    return F, float(viol.max())


def _evaluate(robot: RobotModel, prob: _Problem, q: np.ndarray, name: str, params: dict,
              nit: int, status: str) -> Posture:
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
    margin = float((prob.b - prob.A @ cxy).min())
    mu = robot.mu if robot.mu is not None else DEFAULT_MU
    pts = np.vstack([reached[k] for k in reached])
    nrm = np.vstack([np.repeat(normals[k][None], len(reached[k]), 0) for k in reached])
    s, f = balance_lp(pts, nrm, com, robot.total_mass, mu, planar=prob.planar)
    split = np.cumsum([len(reached[k]) for k in reached])[:-1]
    lp_forces = dict(zip(reached, np.split(f, split), strict=True))
    cf, cv = _closed_form(pts, nrm, com, robot.total_mass, mu, prob.planar)
    cff = None if cf is None else dict(zip(reached, np.split(cf, split), strict=True))
    dmin = None
    if prob.pairs:
        g, _ = prob.ineq(q)
        dmin = float(g[-sum(len(robot.collision_spheres[a]) * len(robot.collision_spheres[b])
                            for a, b in prob.pairs):].min() + prob.clearance)
    if prob.cf_rows is not None:
        tau, which = prob.static_torque(q), "closed_form"
    else:
        tau, which = prob.static_torque(q, forces=f), "lp"
    ratio = float(np.max(np.abs(tau[robot.n_base:]) / robot.torque_limit))
    return Posture(name=name, robot=robot.name, params=params, q=q.copy(), targets=targets,
                   reached=reached, normals=normals, residual=residual, com=com,
                   support_polygon=prob.polygon, com_margin=margin, force_margin=s,
                   lp_forces=lp_forces, closed_form_forces=cff, closed_form_cone_violation=cv,
                   min_collision_distance=dmin, mu=mu, iterations=int(nit), status=status,
                   static_torque=tau, torque_ratio=ratio, torque_forces=which)


def closed_form_feasible_com(robot: RobotModel | str, targets: list[Target]) -> float:
    """Best closed-form cone slack over all CoM positions for the stance of ``targets``.

    Solves max_{c, s} s subject to every facet slack of the closed-form static
    forces (:meth:`_Problem._closed_form_rows`) >= s, with c_xy free: a
    negative value [N] means no CoM position lets the paper's closed form (β =
    α = 1) keep the static forces in their cones for this stance.
    """
    robot = _robot(robot)
    prob = _Problem(robot, targets, robot.q0, np.ones(robot.nq), 0.0, 0.0, None, 0.0, True)
    G0, Gc = prob.cf_rows
    Gc = Gc.reshape(len(G0), -1)
    nc = Gc.shape[1]
    # variables (c, s): -Gc c + s <= G0; maximise s (bounded by the weight)
    A = np.hstack([-Gc, np.ones((len(G0), 1))])
    W = robot.total_mass * G
    res = linprog(np.r_[np.zeros(nc), -1.0], A_ub=A, b_ub=G0,
                  bounds=[(-2.0, 2.0)] * nc + [(None, W)], method="highs")
    if res.status != 0:
        raise SolverError("closed-form CoM LP failed", status=res.message)
    return float(res.x[-1])


def targets_of(robot: RobotModel | str, posture: Posture) -> list[Target]:
    """The contact targets a posture reached (placements of multi-point contacts,
    positions of single-point ones), e.g. to rebuild its stance."""
    robot = _robot(robot)
    out = []
    for k, pts in posture.targets.items():
        if len(pts) == 1 and len(robot.contact(k).points) == 1:
            out.append(Target(k, pts[0], None, posture.normals[k]))
        else:
            M = robot.frame_placement(posture.q, robot.contact(k).frame)
            out.append(Target(k, M.translation.copy(), M.rotation.copy(), posture.normals[k]))
    return out


# ----------------------------------------------------------------- postures
def _feet_targets(robot: RobotModel, q: np.ndarray) -> list[Target]:
    """Feet flat on the floor (z = 0) where they are in ``q`` (x, y and yaw kept)."""
    out = []
    for name in (("sole",) if _planar(robot) else ("r_sole", "l_sole")):
        c = robot.contact(name)
        M = robot.frame_placement(q, c.frame)
        if _planar(robot):
            R = np.eye(3)
        else:
            yaw = np.arctan2(M.rotation[1, 0], M.rotation[0, 0])
            R = base_rotation(yaw, 0.0, 0.0)
        out.append(Target(name, np.array([M.translation[0], M.translation[1], 0.0]), R))
    return out


def _feet_center(targets: list[Target]) -> np.ndarray:
    return np.mean([t.position for t in targets], axis=0)


#: Shoulder joints (right, left) whose distance is the default hand spacing.
SHOULDER_JOINTS = {"hrp2": ("rsp", "lsp"), "talos": ("arm_right_2_joint", "arm_left_2_joint")}


def _shoulder_width(robot: RobotModel, q: np.ndarray) -> float:
    """y distance between the shoulder joints at q [m] (hands under the shoulders)."""
    if robot.name not in SHOULDER_JOINTS:
        raise InputError(f"hand_width: no default for robot {robot.name!r}; pass it")
    data = robot.model.createData()
    pin.forwardKinematics(robot.model, data, q)
    r, l = (data.oMi[robot.model.getJointId(j)].translation[1] for j in
            SHOULDER_JOINTS[robot.name])
    return float(l - r)


def half_sitting(robot: RobotModel | str, margin: float = 0.02) -> Posture:
    """The published reference posture with both feet flat on the floor (z = 0).

    The joint angles stay those of ``robot.q0`` up to the least change that
    puts the soles exactly on the floor (for ``hrp2`` the public base height
    0.648702 m leaves the soles 4 µm above it).
    """
    robot = _robot(robot)
    feet = _feet_targets(robot, robot.q0)
    return solve(robot, feet, margin=margin, name="half_sitting", params={"margin": margin})


#: Default table / wall parameters per robot [m] (stated choices, not public data).
TABLE_DEFAULTS = {"hrp2": (0.60, 0.45), "hrp2_2d": (0.60, 0.45), "talos": (0.68, 0.51)}

#: Shoulder-pitch and elbow joints per robot, for the arm-forward reference of hands_on_wall.
_ARM_JOINTS = {"hrp2": (("rsp", "lsp"), ("re", "le")),
               "hrp2_2d": (("shoulder",), ("elbow",)),
               "talos": ((), ("arm_right_4_joint", "arm_left_4_joint"))}

#: Default wall (distance from the soles' midpoint, hand height) per robot [m] (stated choices).
WALL_DEFAULTS = {"hrp2": (0.45, 1.0), "hrp2_2d": (0.45, 1.0), "talos": (0.50, 1.1)}


def hands_on_table(robot: RobotModel | str, height: float | None = None,
                   distance: float | None = None, hand_width: float | None = None,
                   margin: float = 0.02, com_x: float | None = None,
                   max_tilt: float = np.pi / 4) -> Posture:
    """Feet at their half-sitting places, both hands on a horizontal table in front.

    Args:
        robot: RobotModel or name.
        height: table surface height above the floor [m] (default per robot,
            :data:`TABLE_DEFAULTS`).
        distance: x of the hand contact points from the midpoint of the soles [m].
        hand_width: y distance between the two hand points [m] (default: the
            distance between the shoulder joints; ignored in 2D).
        margin: CoM margin inside the support polygon (feet + hands) [m].
        com_x: optional CoM x position to impose [m] (e.g. to lean on the hands).
        max_tilt: max angle between hand normal and table normal [rad].
    """
    robot = _robot(robot)
    dh, dd = TABLE_DEFAULTS.get(robot.name, (0.45 * 1.54, 0.4))
    height = dh if height is None else float(height)
    distance = dd if distance is None else float(distance)
    if not (0.0 < height < 2.0):
        raise InputError(f"height: table height {height} m out of (0, 2)")
    if distance <= 0.0:
        raise InputError(f"distance: must be > 0, got {distance}")
    hs = half_sitting(robot)
    feet = _feet_targets(robot, hs.q)
    c = _feet_center(feet)
    up = np.array([0.0, 0.0, 1.0])
    if _planar(robot):
        hands = [Target("hand", np.array([c[0] + distance, 0.0, height]), None, up, max_tilt)]
    else:
        if hand_width is None:
            hand_width = _shoulder_width(robot, hs.q)
        hands = [Target(n, np.array([c[0] + distance, c[1] + s * hand_width / 2, height]),
                        None, up, max_tilt) for n, s in (("r_hand", -1.0), ("l_hand", 1.0))]
    params = {"height": height, "distance": distance, "hand_width": hand_width,
              "margin": margin, "com_x": com_x, "max_tilt": max_tilt}
    return solve(robot, feet + hands, q_ref=hs.q, margin=margin, com_x=com_x,
                 name="hands_on_table", params=params)


def hands_on_wall(robot: RobotModel | str, distance: float | None = None,
                  height: float | None = None,
                  hand_width: float | None = None, margin: float = 0.02,
                  max_tilt: float = np.pi / 4, closed_form_cones: bool = False) -> Posture:
    """Feet at their half-sitting places, both hands on a vertical wall in front.

    Args:
        distance: wall plane x from the midpoint of the soles [m] (default per
            robot, :data:`WALL_DEFAULTS`).
        height: hand contact height [m] (default per robot).
        hand_width: y distance between the hand points [m] (3D; default: the
            distance between the shoulder joints).
        margin: CoM margin inside the feet polygon [m] (the robot can stand
            without pushing; the wall forces are checked by the balance LP).
        closed_form_cones: default False: with β = α = 1 the paper's
            closed form loads the wall contacts with a share of the weight that
            is tangential to the wall, outside μ = 0.3 cones for every CoM
            position (see :func:`closed_form_feasible_com`); the posture is
            statically balanced (LP) but not with the closed-form forces.
    """
    robot = _robot(robot)
    dd, dh = WALL_DEFAULTS.get(robot.name, (0.45, 1.0))
    distance = dd if distance is None else float(distance)
    height = dh if height is None else float(height)
    if distance <= 0.0 or height <= 0.0:
        raise InputError(f"distance, height: must be > 0, got {distance}, {height}")
    hs = half_sitting(robot)
    feet = _feet_targets(robot, hs.q)
    c = _feet_center(feet)
    n = np.array([-1.0, 0.0, 0.0])
    if _planar(robot):
        hands = [Target("hand", np.array([c[0] + distance, 0.0, height]), None, n, max_tilt)]
    else:
        if hand_width is None:
            hand_width = _shoulder_width(robot, hs.q)
        hands = [Target(k, np.array([c[0] + distance, c[1] + s * hand_width / 2, height]),
                        None, n, max_tilt) for k, s in (("r_hand", -1.0), ("l_hand", 1.0))]
    params = {"distance": distance, "height": height, "hand_width": hand_width,
              "margin": margin, "max_tilt": max_tilt}
    # reference: half-sitting with the arms raised forward (a wall push, not a crouch)
    q_ref = hs.q.copy()
    if robot.name in _ARM_JOINTS:
        sh, el = _ARM_JOINTS[robot.name]
        for j in sh:
            q_ref[robot.q_index(j)] = -1.3
        for j in el:
            q_ref[robot.q_index(j)] = -0.6 if robot.name != "talos" else -1.2
    return solve(robot, feet + hands, q_ref=q_ref, margin=margin, name="hands_on_wall",
                 params=params, closed_form_cones=closed_form_cones)


def sitting_on_chair(robot: RobotModel | str = "hrp2_2d", seat_height: float = 0.32,
                     seat_x: float = -0.30, feet_x: float = 0.0,
                     margin: float = 0.02) -> Posture:
    """2D: pelvis on a seat, feet flat on the floor.

    Args:
        robot: a planar model (``hrp2_2d``).
        seat_height: seat surface height [m].
        seat_x: x of the seat frame (the waist frame: hip axis above the seat
            contact points) [m].
        feet_x: x of the sole frame (below the ankle) [m].
        margin: CoM margin inside the support interval (heel to seat rear) [m].
    """
    robot = _robot(robot)
    if not _planar(robot):
        raise InputError(f"robot: sitting_on_chair is a 2D posture; {robot.name!r} is 3D")
    if not (0.05 < seat_height < 1.0):
        raise InputError(f"seat_height: {seat_height} m out of (0.05, 1)")
    q_ref = robot.q0.copy()
    # a sitting-like reference: hips and knees flexed, base lowered
    q_ref[robot.q_index("hip")] = -1.45
    q_ref[robot.q_index("knee")] = 1.45
    q_ref[0] = seat_x
    # the seat frame is the waist (hip axis); its contact points lie below it
    seat_pts = robot.contact("seat").points
    frame_z = seat_height - float(seat_pts[:, 2].mean())
    q_ref[1] = frame_z
    targets = [Target("sole", np.array([feet_x, 0.0, 0.0]), np.eye(3)),
               Target("seat", np.array([seat_x, 0.0, frame_z]), np.eye(3))]
    params = {"seat_height": seat_height, "seat_x": seat_x, "feet_x": feet_x, "margin": margin}
    return solve(robot, targets, q_ref=q_ref, margin=margin, name="sitting_on_chair",
                 params=params)


_POSTURES: dict[str, Callable[..., Posture]] = {
    "half_sitting": half_sitting,
    "hands_on_table": hands_on_table,
    "hands_on_wall": hands_on_wall,
    "sitting_on_chair": sitting_on_chair,
}


def names() -> list[str]:
    """Names of the available postures."""
    return sorted(_POSTURES)


def get(name: str, robot: RobotModel | str, **params) -> Posture:
    """Posture ``name`` for ``robot`` with ``params``; NotFoundError lists the valid names."""
    if name not in _POSTURES:
        raise NotFoundError("posture", name, _POSTURES)
    return _POSTURES[name](robot, **params)
