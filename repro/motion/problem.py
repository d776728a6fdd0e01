"""Build the motion problem (Eq. 1) of a scenario: one inspectable :class:`Problem` for
planar, spatial and fixed-base robots.

``build(scenario)`` resolves, once, everything the transcription needs:

* the robot (``repro.models``) and its **contact model** (:mod:`repro.contact.models`,
  chosen by ``robot.base``): the wrench subspace, the force components per contact
  point, the cone rows and the pose rows — the only place where the dimension enters;
* the key postures (``repro.postures``), each checked for static balance;
* ONE set of breakpoints: the clamped uniform B-spline knots, each knot span split into
  ``intervals_per_span`` equal intervals; every contact switch must be an interval edge
  (else ScenarioError naming the phase);
* the variables: control points ``P`` (n_ctrl, nq) of every coordinate, floating base
  included (not actuated: its motion is whatever the contacts allow); joint position
  limits are bounds on the control points (convex hull, paper §1); start/end key
  postures fix the first/last control point (three with rest, q̇ = q̈ = 0); the initial
  guess interpolates the key postures and holds a posture over a phase that starts and
  ends with it;
* the contacts: world targets (where a key posture puts the contact, or explicit
  points), the minimal-coordinate pose target (:mod:`repro.contact.pose`) and, per
  interval, the closed-form stance map of the active contacts (Eqs. 9-15, β ramps of
  :mod:`repro.trajectory.ramps` included): ``F_world = K_world · D2``;
* the per-interval polynomial evaluators the transcription differentiates (their
  derivative path is chosen by the constraint method, :data:`METHOD_PATHS`, unless
  ``constraints.derivative_path`` names one):

  - torques and D2: :class:`repro.dynamics.TorquePolynomials` with the interval force
    maps (Γ = Γ_free − Jᵀ F);
  - contact drift: :class:`repro.contact.pose.PosePolynomials` of every contact's pose
    residual, restricted to the contact model's rows; a contact's rows count on the
    intervals of the phases where it is active;
  - self-collision: :class:`repro.dynamics.collision.DistancePolynomials` of the robot's
    sphere pairs (when it has any and ``constraints.collision != "none"``);
  - robot–environment: :class:`repro.dynamics.environment.EnvironmentPolynomials` of the
    scenario's obstacles (when it has any and ``constraints.environment != "none"``),
    each obstacle's ``frames`` resolved (:func:`resolve_obstacles`).

The row families themselves (:mod:`repro.motion.families`) are built by the
transcription (:mod:`repro.motion.transcription`) from this problem; ``summary()``
lists sizes, ``Transcription(problem).summary()`` the families with their row counts.

Which polynomial each method uses for the torque and force rows:

=============== ================================= ====================================
method          polynomial per interval           rows
=============== ================================= ====================================
``taylor``      Taylor about the interval start   Bernstein coefficients (Eqs. 2-5)
                (CasADi jets: the paper's; with
                ``expansion = "mid"`` about its
                midpoint)
``chebyshev``   Chebyshev interpolant of the true Bernstein coefficients
                values (Pinocchio)
``taylor_model`` Taylor (as ``taylor``; the        Bernstein rows tightened by rigorous
                Chebyshev interpolant with        margins (outer loop) until every
                ``derivative_path = "pinocchio"``) family is certified
``grid``        none: the true values at           the values themselves (sampling)
                ``grid_samples`` uniform times
=============== ================================= ====================================

The kinematic rows (drift, collision, environment) by default
(``constraints.kinematic_polynomial = "auto"``): the Taylor polynomials of the generic
kinematics (CasADi jets, :mod:`repro.dynamics.kinematic_taylor`) for the paper's
``taylor`` — the paper approximates every quantity by its Taylor polynomial (§1, Eq. 2),
as the planar stack before the one core did — the Chebyshev interpolants of the Pinocchio
kinematics for ``chebyshev`` and ``taylor_model``, the sampled values for ``grid``.
Why Chebyshev for ``taylor_model``: its margin loop tightens each row by a rigorous bound
of |true − polynomial|, and the order-4 Taylor polynomial of a hand's pose residual is off
by 1.47 mm on the quick Fig. 1 motion (:mod:`repro.motion.escape`), more than the 0.3 mm
band (20 µm at the scenario's resolution): the loop ended ``margin_infeasible`` on the
full-resolution HRP-2 flexing (3 solves, 117 iterations, measured when this default was
chosen); the Chebyshev interpolant of the same residuals is ~100× closer.
``kinematic_polynomial = "chebyshev"`` takes the Chebyshev interpolants for any
polynomial method (the 3D stack's choice before the one core: its quick Fig. 1 motion
drifted 0.83 mm at a sole corner against 1.91 mm with the Taylor rows); ``"taylor"``
forces the Taylor polynomials.
"""

from __future__ import annotations

import json
import time
from dataclasses import dataclass, field, replace
from functools import lru_cache
from typing import Any

import numpy as np
import pandas as pd

from repro import models
from repro.contact.models import ContactModel, StanceMap, for_base
from repro.curves.bspline import BSpline
from repro.errors import DegenerateContactError, InputError, ScenarioError
from repro.motion.scenario import Scenario

#: Derivative path of the torque polynomials per constraint method
#: (``constraints.derivative_path = "auto"``): (TorquePolynomials path, polynomial).
METHOD_PATHS = {"taylor": ("casadi", "taylor"), "taylor_model": ("casadi", "taylor"),
                "chebyshev": ("chebyshev", "chebyshev"), "grid": ("chebyshev", "samples")}


def torque_path(method: str, derivative_path: str) -> tuple[str, str]:
    """(TorquePolynomials path, polynomial) of a constraint method and a scenario's
    ``constraints.derivative_path`` (``auto`` / ``casadi`` / ``pinocchio``).

    ``taylor_model`` with ``pinocchio`` imposes its rows on the Chebyshev interpolant of
    Pinocchio's values instead of the Taylor polynomial: its margins
    (:mod:`repro.motion.margins`) are those of whichever polynomial the rows use.

    Raises:
        ScenarioError: ``pinocchio`` with the paper's ``taylor`` (Pinocchio gives no
            Taylor coefficients of order > 2).
    """
    path, poly = METHOD_PATHS[method]
    if derivative_path == "auto":
        return path, poly
    if derivative_path == "pinocchio" and method == "taylor_model":
        # the rigorous margins hold for any polynomial: the Chebyshev interpolant of
        # Pinocchio's values (fast), certified by the same Taylor-model margin loop
        return "chebyshev", "chebyshev"
    if derivative_path == "pinocchio":
        if poly == "taylor":
            raise ScenarioError(
                f"constraints.derivative_path: 'pinocchio' gives values and first "
                f"derivatives only (the Chebyshev interpolant, methods chebyshev and grid); "
                f"method {method!r} needs Taylor coefficients of order > 2: use 'casadi' or "
                "'auto'")
        return "chebyshev", poly
    return "casadi", poly


def kinematic_polynomial(poly: str, choice: str, method: str = "taylor") -> str:
    """The polynomial of the kinematic rows (drift, collision).

    From the torque rows' polynomial ``poly`` (``taylor`` / ``chebyshev`` / ``samples``)
    and the scenario's ``constraints.kinematic_polynomial`` (module docstring).

    Raises:
        ScenarioError: a polynomial for the kinematic rows of ``grid`` (sampled values).
    """
    if choice == "auto":
        return "chebyshev" if method == "taylor_model" and poly == "taylor" else poly
    if poly == "samples":
        raise ScenarioError(
            f"constraints.kinematic_polynomial = {choice!r}: the grid method imposes sampled "
            "values, no polynomial (use 'auto')")
    return choice


@dataclass
class RobotPoint:
    """One contact point of the motion: (robot contact name, Pinocchio frame, point in
    the frame [m])."""

    contact_frame: str
    frame: str
    local: np.ndarray


@dataclass
class Contact:
    """A resolved scenario contact.

    Attributes:
        key: scenario key; frame: robot contact name (``robot.contact_frames``).
        point_index: indices into :attr:`Problem.points`.
        targets: (k, 3) world target points [m]; normal: (3,) unit world normal (into
            the robot).
        beta, alpha: Eq. 9 weights of its points; ramp: β ramp [s] (0: none).
        pose_target: :class:`repro.contact.pose.PoseTarget` of its minimal coordinates.
        length: largest distance of a point from the frame origin [m] (>= 1 mm).
    """

    key: str
    frame: str
    point_index: list[int]
    targets: np.ndarray
    normal: np.ndarray
    beta: float
    alpha: float
    ramp: float
    pose_target: Any
    length: float

    @property
    def flat(self) -> bool:
        """A multi-point (surface) contact: its pose target is a placement."""
        return len(self.point_index) > 1


@dataclass
class Phase:
    """A contact phase: [start, end] [s], its contacts and its intervals.

    Attributes:
        stance: the closed-form map of the phase at the nominal β (no ramp); None for a
            phase without contact (fixed-base robots).
        point_index: the motion points (:attr:`Problem.points`) of its stance, in order.
    """

    start: float
    end: float
    contacts: tuple[str, ...]
    intervals: np.ndarray
    point_index: list[int]
    stance: StanceMap | None


@dataclass
class Problem:
    """Everything the transcription needs (inspect :meth:`summary`).

    Attributes:
        scenario, robot, contact_model, spline: the inputs.
        edges: (N + 1,) interval edges [s]; interval_phase: (N,) phase of each interval.
        points: every contact point of the scenario's contacts (trajectory layout).
        contacts: key -> :class:`Contact`; phases: :class:`Phase` list.
        interval_stance: (N,) the stance map of each interval (β ramps applied).
        postures: key -> solved key posture.
        x0, lbx, ubx: initial guess and bounds (n_ctrl, nq) [m, rad]; fixed: bool mask.
        torque: the torque evaluator (:class:`repro.dynamics.TorquePolynomials`, or the
            sampler of ``grid``); pose: the pose evaluator of every contact's kept rows;
        pose_rows: per pose row its contact key; pose_active: (N, n_pose_rows) rows
            imposed on each interval; pose_unit: (n_pose_rows,) tolerance multiplier of
            each row (1 [m], 1 / L [-]);
        distances: sphere-pair distance evaluator (None without collision rows).
        cost_torque: the evaluator of the cost ∫‖Γ‖² (the Chebyshev interpolant of Γ,
            Pinocchio, on the intervals: the same objective for every method).
        force_phases: the :class:`repro.dynamics.ContactPhase` of every group of
            intervals with one stance map (what the torque evaluators apply).
        forced: with ``constraints.forces = "qp_forces"``, the
            :class:`repro.dynamics.forced.ForcedTorquePolynomials` of Γ with the force
            polynomials as inputs (also ``torque`` and ``cost_torque`` then).
        edge_pose, edge_active: with ``constraints.contact = "edges"``, the pose residual
            rows sampled at the interval edges and which are imposed at each edge.
        build_times: seconds per part.
        obstacles: the scenario's obstacles with their ``frames`` resolved
            (:func:`resolve_obstacles`; written into the trajectory file).
        environment: the robot–environment row evaluator
            (:class:`repro.dynamics.environment.EnvironmentPolynomials`; None without rows).
    """

    scenario: Scenario
    robot: models.RobotModel
    contact_model: ContactModel
    spline: BSpline
    edges: np.ndarray
    interval_phase: np.ndarray
    points: list[RobotPoint]
    contacts: dict[str, Contact]
    phases: list[Phase]
    interval_stance: list[StanceMap | None]
    postures: dict[str, Any]
    x0: np.ndarray
    lbx: np.ndarray
    ubx: np.ndarray
    fixed: np.ndarray
    torque: Any
    pose: Any
    pose_rows: list[str]
    pose_active: np.ndarray
    pose_unit: np.ndarray
    distances: Any = None
    cost_torque: Any = None
    force_phases: list = field(default_factory=list)
    forced: Any = None
    edge_pose: Any = None
    edge_active: np.ndarray | None = None
    build_times: dict[str, float] = field(default_factory=dict)
    obstacles: tuple = ()
    environment: Any = None

    # ------------------------------------------------------------------ sizes
    @property
    def method(self) -> str:
        """The constraint method (``constraints.method``)."""
        return self.scenario.constraints["method"]

    @property
    def n_intervals(self) -> int:
        return len(self.edges) - 1

    @property
    def nq(self) -> int:
        return self.robot.nq

    @property
    def n_params(self) -> int:
        """Number of control-point entries n_ctrl · nq."""
        return self.spline.n_ctrl * self.robot.nq

    @property
    def order(self) -> int:
        return self.scenario.constraints["order"]

    @property
    def dof(self) -> int:
        """Free control-point entries (not fixed by the boundary postures)."""
        return int((~self.fixed).sum())

    @property
    def coordinate_names(self) -> list[str]:
        """Names of the coordinates of q (base first)."""
        return list(self.robot.base_coordinates) + list(self.robot.joint_names)

    def phase_at(self, t) -> np.ndarray:
        """Phase index at times t [s] (the phase on the right at a switch; the last at T)."""
        t = np.atleast_1d(np.asarray(t, dtype=float))
        starts = np.array([p.start for p in self.phases])
        return np.clip(np.searchsorted(starts, t, side="right") - 1, 0, len(self.phases) - 1)

    def summary(self) -> pd.DataFrame:
        """Sizes of the problem (one row per quantity)."""
        rows = [("robot", self.robot.name, f"base {self.robot.base}, contact model "
                 f"{self.contact_model.name}"),
                ("intervals", self.n_intervals, "-"), ("order", self.order, "-"),
                ("variables", self.n_params, "control points x nq"),
                ("free variables", self.dof, "-"),
                ("torque outputs", getattr(self.torque, "n_out", 0), "n_act + 6 (D2)"),
                ("pose rows", len(self.pose_rows), "minimal contact coordinates"),
                ("sphere pairs", 0 if self.distances is None else self.distances.n_pairs,
                 "-"),
                ("environment rows", 0 if self.environment is None else
                 self.environment.n_rows, "obstacle x collision sphere")]
        return pd.DataFrame(rows, columns=["quantity", "value", "note"])


# --------------------------------------------------------------------------- helpers
@lru_cache(maxsize=64)
def _posture(name: str, robot: str, key: str) -> Any:
    from repro import postures

    return postures.get(name, robot, **json.loads(key))


def solve_posture(name: str, robot: str, params: dict) -> Any:
    """A key posture (memoised per name, robot and parameters — target lists included)."""
    return _posture(name, robot, json.dumps(params, sort_keys=True))


def make_edges(spline: BSpline, per_span: int) -> np.ndarray:
    """Knot spans each split into ``per_span`` equal intervals [s]."""
    bp = np.asarray(spline.breakpoints, dtype=float)
    out = [bp[0]]
    for a, b in zip(bp[:-1], bp[1:], strict=True):
        out.extend(a + (b - a) * np.arange(1, per_span + 1) / per_span)
    e = np.array(out)
    e[-1] = spline.duration
    return e


def initial_guess(times: np.ndarray, qs: np.ndarray, spline: BSpline) -> np.ndarray:
    """Control points (n_ctrl, nq) interpolating the key postures piecewise linearly
    in time, sampled at the Greville abscissae [m, rad]."""
    g = np.asarray(spline.greville, dtype=float)
    order = np.argsort(times, kind="stable")
    t, Q = times[order], qs[order]
    return np.column_stack([np.interp(g, t, Q[:, j]) for j in range(Q.shape[1])])


def _hold_guess(x0: np.ndarray, spline: BSpline, scenario: Scenario, post: dict,
                fixed: np.ndarray) -> np.ndarray:
    """Control points acting only inside a phase that starts and ends at the same key
    posture (e.g. both hands on the table from 1 s to 2 s) hold that posture, so the
    guess keeps that phase's contacts exactly; the others interpolate linearly."""
    keys = list(scenario.postures.values())
    for ph in scenario.phases:
        a = [p for p in keys if abs(p.time - ph.start) < 1e-9]
        b = [p for p in keys if abs(p.time - ph.end) < 1e-9]
        if not a or not b or (a[0].posture, a[0].params) != (b[0].posture, b[0].params):
            continue
        t = np.linspace(ph.start, ph.end, 101)[1:-1]
        act = np.flatnonzero(np.abs(np.asarray(spline.basis(t, 0))).max(axis=0) > 0)
        q = post[a[0].key].q
        for c in act:
            if not fixed[c].any():
                x0[c] = q
    return x0


def spline_variables(scenario: Scenario, robot, spline: BSpline, post: dict
                     ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Initial guess, bounds and fixed mask of the control points (n_ctrl, nq) [m, rad].

    The guess interpolates the key postures (:func:`initial_guess`) and holds a posture
    over a phase bounded by it (:func:`_hold_guess`); joint position limits bound every
    control point (convex hull) when ``constraints.position_limits``; the boundary
    postures fix the first/last control point (three with rest).

    Raises:
        ScenarioError: a boundary posture outside the joint position limits.
    """
    nq, nb = robot.nq, robot.n_base
    times = np.array([p.time for p in scenario.postures.values()])
    qs = np.array([post[k].q for k in scenario.postures])
    if len(times) == 0:
        times, qs = np.array([0.0]), robot.q0[None, :]
    x0 = initial_guess(times, qs, spline)
    lbx = np.full((spline.n_ctrl, nq), -np.inf)
    ubx = np.full((spline.n_ctrl, nq), np.inf)
    if scenario.constraints["position_limits"]:
        lbx[:, nb:] = robot.lower
        ubx[:, nb:] = robot.upper
    fixed = np.zeros((spline.n_ctrl, nq), dtype=bool)
    b = scenario.boundary
    # rest: q, q̇, q̈ given at the ends (3 control points of a clamped spline), "velocity":
    # q and q̇ = 0 (2 points), false: q only (1 point)
    n_fix = {True: 3, "velocity": 2, False: 1}[b["rest"]]
    for side, rows in (("start", range(n_fix)), ("end", range(spline.n_ctrl - n_fix,
                                                                spline.n_ctrl))):
        if b[side] is None:
            continue
        q = post[b[side]].q
        for r in rows:
            x0[r] = q
            fixed[r] = True
    x0 = _hold_guess(x0, spline, scenario, post, fixed)
    x0 = np.clip(x0, lbx, ubx)
    for side in ("start", "end"):
        if b[side] is not None and not robot.in_limits(post[b[side]].q, 1e-12):
            raise ScenarioError(f"boundary.{side}: key posture {b[side]!r} violates the "
                                f"joint position limits")
    lbx = np.where(fixed, x0, lbx)
    ubx = np.where(fixed, x0, ubx)
    return x0, lbx, ubx, fixed


def check_free_variables(scenario: Scenario, spline: BSpline, fixed: np.ndarray) -> None:
    """Some control point is free: the boundary postures do not pin them all.

    Raises:
        ScenarioError: ``spline.n_ctrl`` too small for the boundary conditions.
    """
    if fixed.size and fixed.all():
        per_end = int(fixed[:, 0].sum()) // 2 or 1
        raise ScenarioError(
            f"spline.n_ctrl: the boundary conditions (boundary.rest = "
            f"{scenario.boundary['rest']!r}: {per_end} control point(s) at each end) fix "
            f"every one of the {spline.n_ctrl} control points: nothing is left to optimise "
            f"(use n_ctrl >= {2 * per_end + 1})")


def check_row_budget(scenario: Scenario, robot, cm: ContactModel, phases: list[Phase],
                     contacts: dict[str, Contact], n_intervals: int) -> int:
    """Estimate the polynomial rows and refuse a problem above ``solver.row_budget``.

    Estimate: per interval, (order + 1) Bernstein coefficients of every actuated torque
    (when ``constraints.torque_limits``) and of the cone rows of every active contact
    point (the model's facets plus unilaterality).  The pose, collision and environment
    rows come on top; the estimate is a lower bound of the rows the build would make.

    Returns:
        the estimate.

    Raises:
        ScenarioError: the estimate exceeds the budget (naming the fields that set it).
    """
    cons = scenario.constraints
    robot_act = robot.n_actuated
    per_point = {2: 3, 3: 5}.get(cm.n_components, 0)
    n = 0
    for ph in phases:
        pts = sum(len(contacts[k].targets) for k in ph.contacts)
        per_instant = (robot_act if cons["torque_limits"] else 0) + per_point * pts
        n += len(ph.intervals) * (cons["order"] + 1) * per_instant
    budget = scenario.solver["row_budget"]
    if n > budget:
        raise ScenarioError(
            f"constraints.order: the problem would have at least {n:,} polynomial rows "
            f"({n_intervals} intervals = spline.n_ctrl {scenario.spline['n_ctrl']} and "
            f"constraints.intervals_per_span {cons['intervals_per_span']}; order "
            f"{cons['order']}), above solver.row_budget = {budget:,}: lower them (or raise "
            f"the budget knowing the build's memory grows with it)")
    return n


def check_rest_boundaries(scenario: Scenario, robot, cm: ContactModel, post: dict,
                          interval_stance: list, phases: list[Phase],
                          contacts: dict[str, Contact]) -> None:
    """At a rest boundary the contact forces are fixed: they must satisfy the rows.

    With ``boundary.rest = true`` the first (last) three control points are the boundary
    posture, so q is that posture and q̇ = q̈ = 0 at t = 0 (t = T): the free-dynamics
    wrench is the weight at the CoM and the closed-form forces (Eqs. 9-15, the first
    (last) interval's stance map) are known before any solve.  If one violates F_n ≥ fmin
    or the exact Coulomb cone ‖F_t‖ ≤ μ F_n (the NLP's pyramid is inside it), no motion is
    feasible: refuse at build time instead of after the solver's iterations.

    Raises:
        ScenarioError: naming ``physics.fmin`` or ``physics.mu`` and the contact.
    """
    if scenario.boundary["rest"] is not True or scenario.constraints["forces"] != "closed_form":
        return
    from repro.contact.contact import weight_wrench

    mu, fmin = scenario.physics["mu"], scenario.physics["fmin"]
    friction = scenario.constraints["friction"]
    rows = list(cm.wrench_rows)
    nc = cm.n_components
    for side, idx, t in (("start", 0, 0.0), ("end", -1, scenario.duration)):
        key = scenario.boundary[side]
        st = interval_stance[idx] if interval_stance else None
        if key is None or st is None or not nc:
            continue
        q = post[key].q
        d2 = weight_wrench(robot.total_mass, robot.com(q))
        f = (st.K_local @ d2[rows]).reshape(-1, nc)
        ph = phases[0 if idx == 0 else -1]
        names = [k for k in ph.contacts for _ in range(len(contacts[k].targets))]
        fn, ft = f[:, -1], np.linalg.norm(f[:, :-1], axis=1)
        tol = 1e-9 * max(1.0, robot.total_mass * 9.81)
        i = int(np.argmin(fn - fmin))
        if fn[i] < fmin - tol:
            raise ScenarioError(
                f"physics.fmin: at t = {t:g} s the motion is at rest in posture {key!r} "
                f"(boundary.{side}) and the closed-form normal force of contact "
                f"{names[i]!r} is {fn[i]:.4g} N < fmin = {fmin:g} N (weight "
                f"{robot.total_mass * 9.81:.4g} N over {len(fn)} point(s)): no motion "
                f"satisfies the unilaterality rows")
        if friction and mu is not None:
            j = int(np.argmax(ft - mu * fn))
            if ft[j] > mu * fn[j] + tol:
                raise ScenarioError(
                    f"physics.mu: at t = {t:g} s the motion is at rest in posture {key!r} "
                    f"(boundary.{side}) and the closed-form force of contact {names[j]!r} "
                    f"is outside the friction cone: |F_t| = {ft[j]:.4g} N > μ F_n = "
                    f"{mu:g} x {fn[j]:.4g} N: no motion satisfies the friction rows")


def check_switches(scenario: Scenario, edges: np.ndarray) -> None:
    """Every contact switch is an interval edge.

    Raises:
        ScenarioError: naming the phase and the edge spacing.
    """
    tol = 1e-9 * scenario.duration
    for i, ph in enumerate(scenario.phases):
        for side in ("start", "end"):
            t = getattr(ph, side)
            if np.min(np.abs(edges - t)) > tol:
                raise ScenarioError(
                    f"phases[{i}].{side}: contact switch at {t} s is not an interval edge; "
                    f"edges are every {edges[1] - edges[0]:.6g} s (knot spans / "
                    f"intervals_per_span)")


def _contact_targets(robot, scenario: Scenario, post: dict):
    """(points, contacts) of the scenario: world targets and pose targets."""
    from repro.contact.pose import target_from_points, targets_at

    phys = scenario.physics
    points: list[RobotPoint] = []
    contacts: dict[str, Contact] = {}
    planar = robot.base == "planar"
    for k, c in scenario.contacts.items():
        cf = robot.contact(c.frame)
        local = np.atleast_2d(np.asarray(cf.points, dtype=float))
        if c.posture is not None:
            q = post[c.posture].q
            world = np.asarray(robot.contact_points(q, c.frame), dtype=float)
            pt, = targets_at(robot, q, [c.frame])
        else:
            pts = np.array(c.points, dtype=float)
            world = (np.column_stack([pts[:, 0], np.zeros(len(pts)), pts[:, 1]])
                     if pts.shape[1] == 2 else pts)
            try:
                pt = target_from_points(robot, c.frame, world)
            except InputError as exc:
                raise ScenarioError(f"contacts.{k}.points: {exc}") from None
        n3 = np.asarray(c.normal, dtype=float)
        if n3.size == 2:
            n3 = np.array([n3[0], 0.0, n3[1]])
        if planar and abs(n3[1]) > 0:
            raise ScenarioError(f"contacts.{k}.normal: a planar robot's contact normal "
                                f"lies in the x-z plane")
        n3 = n3 / np.linalg.norm(n3)
        idx = []
        for lp in local:
            idx.append(len(points))
            points.append(RobotPoint(c.frame, cf.frame, np.asarray(lp, dtype=float)))
        contacts[k] = Contact(
            k, c.frame, idx, world, n3, phys["beta"] if c.beta is None else c.beta,
            phys["alpha"] if c.alpha is None else c.alpha, c.ramp, pt,
            float(max(np.linalg.norm(local, axis=1).max(), 1e-3)))
    return points, contacts


def _stance(cm: ContactModel, contacts: dict[str, Contact], keys, mu: float,
            factors: dict[str, float] | None = None) -> tuple[StanceMap, list[int]]:
    targets, normals, betas, alphas, names, idx = [], [], [], [], [], []
    for k in keys:
        cd = contacts[k]
        f = 1.0 if factors is None else factors.get(k, 1.0)
        for j, pi in enumerate(cd.point_index):
            targets.append(cd.targets[j])
            normals.append(cd.normal)
            betas.append(cd.beta * f)
            alphas.append(cd.alpha)
            names.append(f"{k}[{j}]")
            idx.append(pi)
    return cm.stance(np.array(targets), normals, mu, betas, alphas, names), idx


# --------------------------------------------------------------------------- build
def build(scenario: Scenario) -> Problem:
    """Resolve a scenario into a :class:`Problem` (any robot base).

    Raises:
        ScenarioError: a contact switch off the interval edges, an unbalanced key
            posture, two active contacts on one robot frame, a degenerate stance, a
            boundary posture outside the joint limits, a feature the robot's contact
            model cannot have (the message says why).
    """
    from repro.contact.pose import PosePolynomials
    from repro.dynamics import ContactPhase, TorquePolynomials
    from repro.trajectory import ramps

    times: dict[str, float] = {}
    t_all = time.perf_counter()
    robot = models.load(scenario.robot)
    cm = for_base(robot.base)
    sc = scenario.spline
    spline = BSpline(sc["degree"], sc["n_ctrl"], scenario.duration)
    cons = scenario.constraints
    method = cons["method"]
    if cons["expansion"] != "start" and method not in ("taylor", "taylor_model"):
        raise ScenarioError(f"constraints.expansion: {cons['expansion']!r} is a property of "
                            f"the Taylor polynomial (methods taylor, taylor_model); method "
                            f"{method!r} has no expansion point")
    edges = make_edges(spline, cons["intervals_per_span"])
    N = len(edges) - 1
    check_switches(scenario, edges)

    t0 = time.perf_counter()
    post = {k: solve_posture(p.posture, robot.name, p.params)
            for k, p in scenario.postures.items()}
    for k, p in post.items():
        if getattr(p, "balance_required", True) and not p.balanced:
            raise ScenarioError(f"postures.{k}: the key posture is not statically balanced "
                                f"(CoM margin {p.com_margin:.3g} m, force margin "
                                f"{p.force_margin:.3g} N)")
    times["postures"] = time.perf_counter() - t0

    mu = scenario.physics["mu"]
    points, contacts = _contact_targets(robot, scenario, post)
    mids = 0.5 * (edges[:-1] + edges[1:])
    interval_phase = np.full(N, -1)
    phases: list[Phase] = []
    for i, ph in enumerate(scenario.phases):
        frames = [contacts[k].frame for k in ph.contacts]
        if len(set(frames)) != len(frames):
            raise ScenarioError(f"phases[{i}].contacts: two active contacts use the same "
                                f"robot frame ({frames})")
        if not ph.contacts:  # a fixed-base robot's phase: no contact, no stance
            st, idx = None, []
        else:
            try:
                st, idx = _stance(cm, contacts, ph.contacts, mu)
            except DegenerateContactError as exc:
                raise ScenarioError(f"phases[{i}].contacts: degenerate stance: {exc}") \
                    from None
        ivs = np.flatnonzero((mids > ph.start) & (mids < ph.end))
        interval_phase[ivs] = i
        phases.append(Phase(ph.start, ph.end, tuple(ph.contacts), ivs, idx, st))
    if np.any(interval_phase < 0):
        raise ScenarioError("phases: every interval must belong to a phase (phases must "
                            "cover [0, duration])")

    # per-interval stance maps (β ramps at the switches, repro.trajectory.ramps)
    facs = ramps.interval_factors(edges, [(p.start, p.end, p.contacts) for p in phases],
                                  {k: c.ramp for k, c in contacts.items()})
    interval_stance: list[StanceMap] = []
    groups: dict[tuple, list[int]] = {}
    cache: dict[tuple, StanceMap] = {}
    for i, f in enumerate(facs):
        p = int(interval_phase[i])
        key = (p, tuple(sorted(f.items())))
        if key not in cache:
            cache[key] = (phases[p].stance if all(v == 1.0 for v in f.values())
                          else _stance(cm, contacts, phases[p].contacts, mu, f)[0])
        interval_stance.append(cache[key])
        groups.setdefault(key, []).append(i)
    cphases = []
    for key, ivs in groups.items():
        ph = phases[key[0]]
        if cache[key] is None:
            continue
        cphases.append(ContactPhase(points=[robot.contact(contacts[k].frame)
                                            for k in ph.contacts],
                                    force_map=cache[key].K_world, intervals=ivs))

    # fail fast, before the evaluators (minutes, gigabytes) are built
    x0, lbx, ubx, fixed = spline_variables(scenario, robot, spline, post)
    check_free_variables(scenario, spline, fixed)
    check_row_budget(scenario, robot, cm, phases, contacts, N)
    check_rest_boundaries(scenario, robot, cm, post, interval_stance, phases, contacts)

    # evaluators
    t0 = time.perf_counter()
    order = cons["order"]
    path, poly = torque_path(method, cons["derivative_path"])
    kpoly = kinematic_polynomial(poly, cons["kinematic_polynomial"], method)
    forced = None
    if cons["forces"] == "qp_forces":
        forced = _forced_evaluator(robot, cm, spline, edges, order, phases, contacts, method,
                                   cons["derivative_path"])
        torque = cost_torque = forced
    elif poly == "samples":
        from repro.dynamics.samples import SampledDynamics

        ts = np.linspace(0.0, scenario.duration, cons["grid_samples"])
        torque = SampledDynamics(robot, spline, edges, ts, phases=cphases)
    else:
        torque = TorquePolynomials(robot, spline, edges, order, path=path, phases=cphases,
                                   polynomial=poly, expansion=cons["expansion"],
                                   casadi_parallel=scenario.solver["casadi_parallel"],
                                   casadi_backend=(scenario.solver["casadi_backend"]
                                                   if (path, poly) == ("casadi", "taylor")
                                                   else "vm"))
    if forced is not None:
        pass
    elif (isinstance(torque, TorquePolynomials) and not isinstance(torque, _sampled())
            and torque.path == "chebyshev"):
        cost_torque = torque
    else:
        cost_torque = TorquePolynomials(robot, spline, edges, order, path="chebyshev",
                                        phases=cphases)
    times["torque"] = time.perf_counter() - t0

    t0 = time.perf_counter()
    keys = list(contacts)
    pose = edge_pose = None
    pose_rows: list[str] = []
    unit: list[float] = []
    row_sel: list[int] = []
    targets = []
    r0 = 0
    for k in keys:
        for t in _pose_targets(robot, contacts[k], cons["contact_coordinates"]):
            kept = cm.pose_rows(t.kind)
            pose_rows += [k] * len(kept)
            unit += list(cm.pose_scales(t.kind, contacts[k].length))
            row_sel += [r0 + r for r in kept]
            r0 += t.n_rows
            targets.append(t)
    if keys:
        if cons["contact"] == "edges":
            from repro.dynamics.samples import SampledKinematics

            edge_pose = SampledKinematics.pose(robot, spline, edges, edges, targets, row_sel)
        if kpoly == "samples":
            from repro.dynamics.samples import SampledKinematics

            pose = SampledKinematics.pose(robot, spline, edges, ts, targets, row_sel)
        else:
            pose = PosePolynomials(robot, spline, edges, order, targets, rows=row_sel,
                                   polynomial=kpoly, backend=scenario.solver["casadi_backend"],
                                   expansion=cons["expansion"])
    pose_active = np.zeros((N, len(pose_rows)), dtype=bool)
    edge_active = np.zeros((N + 1, len(pose_rows)), dtype=bool)
    for p in phases:
        on_edge = (edges >= p.start - 1e-12) & (edges <= p.end + 1e-12)
        for r, k in enumerate(pose_rows):
            if k in p.contacts:
                pose_active[p.intervals, r] = True
                edge_active[on_edge, r] = True
    times["pose"] = time.perf_counter() - t0
    dist = None
    if cons["collision"] != "none" and getattr(robot, "collision_pairs", None):
        from repro.dynamics.collision import DistancePolynomials

        t0 = time.perf_counter()
        if kpoly == "samples":
            from repro.dynamics.samples import SampledKinematics

            dist = SampledKinematics.distances(robot, spline, edges, ts)
        else:
            dist = DistancePolynomials(robot, spline, edges, order)
            if kpoly == "taylor":
                from repro.dynamics.kinematic_taylor import KinematicTaylorPolynomials

                dist._cheb = KinematicTaylorPolynomials.for_distances(
                    robot, spline, edges, order, dist.pairs,
                    backend=_kin_backend(scenario), expansion=cons["expansion"])
        times["collision"] = time.perf_counter() - t0

    obstacles = resolve_obstacles(robot, scenario, contacts)
    env = None
    if obstacles and cons["environment"] != "none":
        from repro.dynamics.environment import EnvironmentPolynomials

        t0 = time.perf_counter()
        rows_of = [ob for ob in obstacles if ob.frames]
        if rows_of:
            env = EnvironmentPolynomials(
                robot, spline, edges, order, rows_of,
                {"samples": "samples", "taylor": "taylor"}.get(kpoly, "chebyshev"),
                ts if kpoly == "samples" else None, _kin_backend(scenario), cons["expansion"])
        times["environment"] = time.perf_counter() - t0

    times["total"] = time.perf_counter() - t_all
    return Problem(scenario, robot, cm, spline, edges, interval_phase, points, contacts,
                   phases, interval_stance, post, x0, lbx, ubx, fixed, torque, pose,
                   pose_rows, pose_active, np.array(unit), dist, cost_torque, cphases, forced,
                   edge_pose, edge_active, times, obstacles, env)


def resolve_obstacles(robot, scenario: Scenario, contacts: dict[str, Contact]) -> tuple:
    """The scenario's obstacles with their ``frames`` resolved, and the contact surfaces
    checked against the resolved targets.

    An obstacle without ``frames`` keeps away every collision-sphere frame except those
    carried by the joint of a contact *touching* it
    (:func:`repro.dynamics.environment.default_frames`): a contact whose ``surface`` names
    one of its faces, or whose every target point lies within
    :data:`repro.motion.scenario.SURFACE_TOLERANCE` of its surface (|signed distance|).

    Raises:
        ScenarioError: a contact on a ``surface`` whose targets (where its posture puts
            them) are off that face by more than the tolerance (with the distance).
    """
    from repro.dynamics import obstacles as obs
    from repro.dynamics.environment import default_frames
    from repro.motion.scenario import SURFACE_TOLERANCE

    env = scenario.environment
    if not env:
        return ()
    planar = robot.base == "planar"
    surfaces = obs.Surfaces.of(env, planar)
    touching: dict[str, list[str]] = {ob.name: [] for ob in env}
    for k, spec in scenario.contacts.items():
        tg = contacts[k].targets
        if spec.surface is not None:
            face = surfaces.get(spec.surface)
            off = face.outside(tg)
            if off.max() > SURFACE_TOLERANCE:
                raise ScenarioError(
                    f"contacts.{k}.surface: the targets are {off.max():.3g} m off "
                    f"{spec.surface} (tolerance {SURFACE_TOLERANCE:g} m): move the "
                    f"obstacle or the posture")
            touching[face.obstacle].append(spec.frame)
        for ob in env:
            if spec.surface is None and np.all(
                    np.abs(obs.signed_distance(ob, tg, 0.0)) <= SURFACE_TOLERANCE):
                touching[ob.name].append(spec.frame)
    out = []
    for ob in env:
        if ob.frames is None:
            ob = replace(ob, frames=default_frames(robot, touching[ob.name]))
        out.append(ob)
    return tuple(out)


def _kin_backend(scenario: Scenario) -> str:
    """Backend of the kinematic jet graphs (``compiled`` or ``vm``)."""
    return "vm" if scenario.solver["casadi_backend"] == "vm" else \
        ("compiled" if scenario.solver["casadi_backend"] == "compiled" else "vm")


def _pose_targets(robot, contact: Contact, coordinates: str) -> list:
    """The pose targets of a contact: its minimal coordinates (``"pose"``: one placement
    or point target), or every contact point as a point target (``"points"``: redundant
    for a rigid multi-point contact, which the equality rank check reports)."""
    from repro.contact.pose import PoseTarget

    if coordinates == "pose" or not contact.flat:
        return [contact.pose_target]
    cf = robot.contact(contact.frame)
    return [PoseTarget(contact.frame, cf.frame, "point", tuple(float(x) for x in tg), None,
                       tuple(float(x) for x in lp))
            for lp, tg in zip(np.atleast_2d(cf.points), contact.targets, strict=True)]


def _forced_evaluator(robot, cm: ContactModel, spline, edges, order, phases, contacts,
                      method: str, derivative_path: str):
    """The Γ evaluator with the contact forces as inputs (``qp_forces``).

    Raises:
        ScenarioError: a method or derivative path without a force input (why), a robot
            without a floating base.
    """
    from repro.dynamics.forced import ForcedPhase, ForcedTorquePolynomials

    if method not in ("taylor", "taylor_model"):
        raise ScenarioError(
            f"constraints.forces: 'qp_forces' (force polynomials per interval as variables) "
            f"is transcribed with the Taylor polynomials of Γ (method = 'taylor' or "
            f"'taylor_model'), whose CasADi graph takes the forces as inputs; method "
            f"{method!r} has none")
    if derivative_path == "pinocchio":
        raise ScenarioError("constraints.derivative_path: 'qp_forces' differentiates the "
                            "CasADi Taylor jets; 'pinocchio' has no force input")
    if cm.n_wrench == 0:
        raise ScenarioError("constraints.forces: a fixed-base robot has no contact forces")
    if cm.n_components != 2:
        # the transcription would solve it, but the motion could not be verified: the
        # force-polynomial file (repro.trajectory.forces) and its verification hold planar
        # (F_t, F_n) forces only; refused before the solve instead of after it
        raise ScenarioError(
            f"constraints.forces: 'qp_forces' on a spatial robot ({cm.n_components} force "
            "components per contact point) is not offered: the force-polynomial file and its "
            "verification hold planar (F_t, F_n) forces only, so the motion could not be "
            "saved and verified (use forces = 'closed_form', the paper's)")
    cols = list(cm.component_columns)
    fph = [ForcedPhase([robot.contact(contacts[k].frame) for k in ph.contacts],
                       ph.stance.rotations[:, :, cols], ph.intervals) for ph in phases]
    return ForcedTorquePolynomials(robot, spline, edges, order, fph, cm.n_components,
                                   full_product=(method == "taylor"))


def _sampled():
    from repro.dynamics.samples import SampledDynamics

    return SampledDynamics


__all__ = ["METHOD_PATHS", "Contact", "Phase", "Problem", "RobotPoint", "build",
           "check_switches", "initial_guess", "make_edges", "resolve_obstacles", "solve_posture",
           "spline_variables", "torque_path"]
