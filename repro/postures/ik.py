"""The posture problem: inverse kinematics with static balance, solved by SLSQP.

A posture is the solution of

    min_q  Σ_i w_i (q_i - q_ref,i)²
    s.t.   contact targets reached exactly (placements: full pose of the contact
           frame; point targets: position of the contact point),
           point-contact normals within ``max_tilt`` of the surface normal,
           joint position limits (kept ``limit_margin`` inside),
           and, when balance is required:
           CoM projection inside the support polygon with a margin [m],
           the paper's closed-form static forces inside their friction cones,
           static torques within a fraction of the limits,
           self-collision spheres of ``robot.collision_pairs`` apart (3D),

solved with SciPy's SLSQP on Pinocchio's analytic Jacobians (the composite
base makes ∂/∂q equal Pinocchio's ∂/∂v), then polished by Gauss–Newton steps
on the equality residuals so that every target is reached to ~1e-12 m.
:func:`solve` checks the result (targets within 1e-6 m, limits, CoM margin, static
balance by an independent friction-cone LP) and raises :class:`PostureError` naming
every cause when the posture is inadmissible.

:class:`IKProblem` is the inspectable problem (build it, read its rows, then solve).
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pinocchio as pin
from scipy.optimize import linprog, minimize

from repro.errors import InputError, SolverError
from repro.models import RobotModel, load
from repro.postures.balance import (
    DEFAULT_MU,
    FMIN,
    G,
    closed_form_map,
    contact_api,
    support_polygon,
)
from repro.postures.kinematics import Kinematics
from repro.postures.result import Posture, evaluate
from repro.postures.targets import FREE_TILT, Target

TARGET_TOL = 1e-6        # [m] every posture reaches its targets within this distance
LIMIT_MARGIN = 0.05      # [rad] key postures keep this distance from the joint limits
TORQUE_FRACTION = 0.8    # static torques of key postures within this fraction of the limits


class PostureError(SolverError):
    """A posture is inadmissible.

    A posture is inadmissible; ``causes`` lists why (IK residual, static balance
    margin, limits, torques, clearances), each with its number.
    """

    def __init__(self, name: str, robot: str, causes: list[str], status: str | None = None):
        self.posture = name
        self.robot = robot
        self.causes = list(causes)
        super().__init__(f"posture {name!r} on {robot}: inadmissible: " + "; ".join(causes),
                         status=status)


def as_robot(robot) -> RobotModel:
    """A :class:`RobotModel` from a model or a registered model name."""
    if isinstance(robot, RobotModel):
        return robot
    if isinstance(robot, str):
        return load(robot)
    raise InputError(f"robot: expected a RobotModel or a model name, got {type(robot).__name__}")


class IKProblem:
    """The posture problem of one robot and target list (see the module docstring).

    Attributes:
        robot, targets, q_ref, w: inputs; ``w`` the (nq,) cost weights.
        balance: whether the balance rows (CoM polygon, closed-form cones, torques)
            are imposed.
        polygon, A, b: support polygon of the supporting targets (A c <= b inside),
            or None when no supporting target lies on a horizontal surface.
        pairs: collision sphere pairs imposed (3D).
        cf_rows: (G0, Gc) of the closed-form cone slacks, or None.
        families: after an :meth:`ineq` evaluation, family -> slice of its rows.
    """

    def __init__(self, robot: RobotModel, targets: list[Target], q_ref: np.ndarray,
                 weights: np.ndarray, margin: float, clearance: float,
                 com_x: float | None, limit_margin: float = 0.0,
                 closed_form_cones: bool = False, torque_fraction: float | None = None,
                 balance: bool = True):
        self.robot, self.targets, self.q_ref, self.w = robot, targets, q_ref, weights
        self.limit_margin = limit_margin
        self.torque_fraction = torque_fraction
        self.balance = bool(balance)
        self._tk = Kinematics(robot)  # separate cache: torque finite differences move q
        self._ineq_cache: tuple = (None, None)
        self.kin = Kinematics(robot)
        self.planar = robot.base == "planar"
        self.margin, self.clearance, self.com_x = margin, clearance, com_x
        self.families: dict[str, slice] = {}
        pts = []
        for t in self.supports:
            c = robot.contact(t.contact)
            if abs(t.normal[2]) > 0.99:  # horizontal surfaces support the weight vertically
                pts.append(self.target_points(t, c.points))
        self.polygon = self.A = self.b = None
        if pts:
            self.polygon, self.A, self.b = support_polygon(np.vstack(pts), self.planar)
        elif self.balance:
            raise InputError("targets: no supporting contact on a horizontal surface; no "
                             "support polygon (set balance = false to place the robot only)")
        self.pairs = [] if self.planar else list(robot.collision_pairs)
        self.cf_rows = None
        self.force_map = None
        if closed_form_cones and self.balance:
            self.cf_rows = self._closed_form_rows()

    @property
    def supports(self) -> list[Target]:
        """The targets that carry load (``Target.support``)."""
        return [t for t in self.targets if t.support]

    def stance(self) -> tuple[np.ndarray, np.ndarray]:
        """Supporting contact points (k, 3) [m] and their surface normals (k, 3)."""
        P, N = [], []
        for t in self.supports:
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
            K = closed_form_map(P, N, mu, planar=True)            # (2k, 3)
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
        K = closed_form_map(P, N, mu, planar=False)               # (3k, 6)
        # D2 = [c x (-W z); -W z] = [-W c_y, W c_x, 0, 0, 0, -W]
        F0 = (K @ np.array([0, 0, 0, 0, 0, -W])).reshape(-1, 3)
        Fcx = (K @ np.array([0, W, 0, 0, 0, 0.0])).reshape(-1, 3)
        Fcy = (K @ np.array([-W, 0, 0, 0, 0, 0.0])).reshape(-1, 3)
        Rs = np.array([contact_api()[0].frame_from_normal(n) for n in N])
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

    @staticmethod
    def target_points(t: Target, local: np.ndarray) -> np.ndarray:
        """World target positions of a target's points [m] ((1, 3) for a point target)."""
        if t.rotation is None:
            return np.atleast_2d(t.position)
        return local @ t.rotation.T + t.position

    def eq(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Equality residuals (target placements / points, optional CoM x) and Jacobian."""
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
        for t in self.supports:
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

    def ineq(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Inequality rows g(q) >= 0 and their Jacobian (cached for the last q)."""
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
        gs, Js, fam = [], [], []

        def add(family: str, g, J):
            g = np.atleast_1d(np.asarray(g, dtype=float))
            gs.append(g)
            Js.append(np.atleast_2d(J))
            fam.append((family, len(g)))

        cxy = k.com[[0, 1]]
        if self.balance:
            # CoM in the support polygon: b - A c_xy - margin >= 0
            add("com_margin", self.b - self.A @ cxy - self.margin, -self.A @ k.Jcom[[0, 1]])
        # the paper's closed-form static forces inside their friction cones
        if self.cf_rows is not None:
            G0, Gc = self.cf_rows
            if self.planar:
                add("closed_form_cones", G0 + Gc * k.com[0], Gc[:, None] * k.Jcom[0][None, :])
            else:
                add("closed_form_cones", G0 + Gc @ cxy, Gc @ k.Jcom[[0, 1]])
        if self.cf_rows is not None and self.torque_fraction is not None:
            g, J = self.torque_rows(q, jacobian)
            add("static_torque", g, J)
        # point-contact normals within max_tilt of the surface normal
        for t in self.targets:
            if t.rotation is None and t.max_tilt < FREE_TILT:
                c = self.robot.contact(t.contact)
                M, J = k.frame(c.frame)
                nz = M.rotation @ c.normal
                add("tilt", [nz @ t.normal - np.cos(t.max_tilt)],
                    np.cross(nz, t.normal)[None, :] @ J[3:])
        # sphere clearances
        if self.pairs:
            centres = {}
            for f, spheres in self.robot.collision_spheres.items():
                centres[f] = [(*k.point(f, np.asarray(c, float)), r) for c, r in spheres]
            for a, b in self.pairs:
                for ca, Ja, ra in centres[a]:
                    for cb, Jb, rb in centres[b]:
                        d = ca - cb
                        nd = max(float(np.linalg.norm(d)), 1e-12)
                        u = d / nd
                        add("clearance", [nd - ra - rb - self.clearance],
                            u[None, :] @ (Ja - Jb))
        i = 0
        self.families = {}
        for f, n in fam:
            s = self.families.get(f)
            self.families[f] = slice(s.start if s else i, i + n)
            i += n
        if not gs:
            return np.zeros(0), np.zeros((0, len(q)))
        return np.concatenate(gs), np.vstack(Js)

    def family_minima(self, q: np.ndarray) -> dict[str, float]:
        """Smallest slack of each inequality family at q (negative: violated)."""
        g = self.ineq_value(q)
        return {f: float(g[s].min()) for f, s in self.families.items() if s.stop > s.start}

    def cost(self, q):
        """Cost Σ w (q - q_ref)² and its gradient."""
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
        if r.base == "spatial":  # keep the base angles away from the roll singularity
            lo[4], up[4] = -1.2, 1.2
        return lo, up


def polish(prob: IKProblem, q: np.ndarray, lo: np.ndarray, up: np.ndarray,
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


def build(robot: RobotModel | str, targets: list[Target], q_ref=None, weights=None,
          margin: float = 0.02, clearance: float = 0.005, com_x: float | None = None,
          limit_margin: float = LIMIT_MARGIN, closed_form_cones: bool | None = None,
          torque_fraction: float | None = TORQUE_FRACTION, balance: bool = True) -> IKProblem:
    """The :class:`IKProblem` of :func:`solve` (same arguments), not solved."""
    robot = as_robot(robot)
    if not targets:
        raise InputError("targets: at least one contact target is needed")
    for t in targets:
        robot.contact(t.contact)  # NotFoundError listing the valid contacts
    q_ref = robot.q0.copy() if q_ref is None else np.asarray(q_ref, dtype=float)
    if q_ref.shape != (robot.nq,):
        raise InputError(f"q_ref: expected shape ({robot.nq},), got {q_ref.shape}")
    if weights is None:
        weights = np.ones(robot.nq)
        weights[: {"spatial": 3, "planar": 2}.get(robot.base, 0)] = 10.0
    if not (0.0 <= limit_margin < 0.5):
        raise InputError(f"limit_margin: expected in [0, 0.5) rad, got {limit_margin}")
    if closed_form_cones is None:
        closed_form_cones = contact_api() is not None
    if torque_fraction is not None and not (0.0 < torque_fraction <= 1.0):
        raise InputError(f"torque_fraction: expected in (0, 1], got {torque_fraction}")
    return IKProblem(robot, targets, q_ref, np.asarray(weights, float), margin, clearance, com_x,
                     limit_margin, bool(closed_form_cones), torque_fraction, balance)


def solve(robot: RobotModel | str, targets: list[Target], q_ref=None, weights=None,
          margin: float = 0.02, clearance: float = 0.005, com_x: float | None = None,
          limit_margin: float = LIMIT_MARGIN, closed_form_cones: bool | None = None,
          torque_fraction: float | None = TORQUE_FRACTION, name: str = "custom",
          params: dict | None = None, maxiter: int = 300, balance: bool = True) -> Posture:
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
        name: recorded in the result.
        params: recorded in the result.
        maxiter: SLSQP iteration limit.
        balance: require static balance (CoM margin, closed-form cones, torques and
            the LP check); False: only place the contacts (balance still reported).

    Raises:
        PostureError: (a :class:`repro.errors.SolverError`) the checked result misses
            a target by more than 1e-6 m, leaves the limits, or (balance) the polygon
            margin, the cones, the torque fraction or static balance; every cause is
            named with its number.
    """
    prob = build(robot, targets, q_ref, weights, margin, clearance, com_x, limit_margin,
                 closed_form_cones, torque_fraction, balance)
    robot = prob.robot
    lo, up = prob.bounds()
    x0 = np.clip(prob.q_ref, lo, up)
    cons: list[dict[str, Any]] = [
        {"type": "eq", "fun": lambda q: prob.eq(q)[0], "jac": lambda q: prob.eq(q)[1]}]
    if prob.ineq_value(x0).size:
        cons.append({"type": "ineq", "fun": prob.ineq_value, "jac": lambda q: prob.ineq(q)[1]})
    res = minimize(lambda q: prob.cost(q), x0, jac=True, method="SLSQP",
                   bounds=list(zip(lo, up, strict=True)), constraints=cons,
                   options={"maxiter": maxiter, "ftol": 1e-12})
    q = polish(prob, np.clip(res.x, lo, up), lo, up)
    posture = evaluate(robot, prob, q, name, params or {}, res.nit, str(res.message))
    problems = []
    if not res.success and posture.residual > TARGET_TOL:
        problems.append(f"SLSQP: {res.message}")
    if posture.residual > TARGET_TOL:
        problems.append(f"IK residual {posture.residual:.3g} m > {TARGET_TOL:g} m")
    names = {"com_margin": f"static balance margin: CoM {{:.3g}} m inside the support "
             f"polygon, required {margin} m",
             "closed_form_cones": "closed-form forces outside their friction cones by {:.3g} N",
             "clearance": f"collision spheres {{:.3g}} m closer than the {clearance} m clearance",
             "tilt": "a point contact's normal beyond its max_tilt (cosine short by {:.3g})"}
    for f, gmin in prob.family_minima(q).items():
        if f == "static_torque" or gmin >= -1e-7:
            continue
        if f == "com_margin":
            problems.append(names[f].format(gmin + margin))
        else:
            problems.append(names[f].format(-gmin))
    if not robot.in_limits(q, tol=1e-12):
        a = robot.actuated(q)
        over = np.maximum(robot.lower - a, a - robot.upper)
        j = int(np.argmax(over))
        problems.append(f"joint limits: {robot.joint_names[j]} outside by {over[j]:.3g} rad")
    if balance and torque_fraction is not None and prob.cf_rows is not None \
            and posture.torque_ratio > torque_fraction + 1e-9:
        problems.append(f"static torque at {posture.torque_ratio:.4f} of the limits "
                        f"> {torque_fraction}")
    if balance and posture.force_margin <= 0:
        problems.append(f"static balance: no forces inside the friction cones balance the "
                        f"weight (LP margin {posture.force_margin:.3g} N)")
    if problems:
        raise PostureError(name, robot.name, problems, status=str(res.message))
    return posture


def closed_form_feasible_com(robot: RobotModel | str, targets: list[Target]) -> float:
    """Best closed-form cone slack over all CoM positions for the stance of ``targets``.

    Solves max_{c, s} s subject to every facet slack of the closed-form static
    forces (:meth:`IKProblem._closed_form_rows`) >= s, with c_xy free: a
    negative value [N] means no CoM position lets the paper's closed form (β =
    α = 1) keep the static forces in their cones for this stance.
    """
    robot = as_robot(robot)
    prob = IKProblem(robot, targets, robot.q0, np.ones(robot.nq), 0.0, 0.0, None, 0.0, True)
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
