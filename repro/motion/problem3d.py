"""Build the 3D motion problem (Eq. 1) of a scenario: an inspectable :class:`Problem3D`.

The 3D counterpart of :mod:`repro.motion.problem` for the spatial robots
(``hrp2``, ``talos``: composite base q[:6] = (x, y, z, yaw, roll, pitch),
nq == nv).  ``build3d(scenario)`` resolves, once:

* the robot, the key postures (``repro.postures``), ONE set of breakpoints
  (clamped uniform knots, each span split into ``intervals_per_span`` equal
  intervals; every contact switch must be an interval edge);
* the variables: control points ``P`` (n_ctrl, nq) of every coordinate, the
  floating base included (not actuated); rest at both ends fixes the first and
  last three control points (``fixed``); joint position limits are bounds on
  the control points (convex hull, component 1);
* per phase the stance (one :class:`repro.contact.Contact` per contact point,
  at the point's world target, with the scenario's normal, μ, β, α) and the
  constant closed-form map (Eqs. 9-15) in world axes, ``F = K_world · D2``;
* the per-interval polynomial evaluators the NLP differentiates (derivative
  path chosen by the constraint method, :data:`PATHS`, unless the scenario's
  ``constraints.derivative_path`` names one: the Chebyshev interpolant of
  ``chebyshev`` / ``grid`` can also be differentiated by CasADi, :func:`torque_path`):

  - torques and D2: :class:`repro.dynamics.TorquePolynomials` with the
    phases' force maps (Γ = Γ_free − Jᵀ F);
  - contact drift on minimal coordinates: :class:`repro.contact.pose.PosePolynomials`
    (a sole: 6 rows, its frame's position [m] and orientation error [-]; a
    hand: 3 rows [m]); the rows of a contact count on the intervals of the
    phases where it is active;
  - self-collision: :class:`repro.dynamics.collision.DistancePolynomials` of the
    robot's sphere pairs (arms against torso and legs) [m].

Which constraint method uses which polynomials:

=============== ============================ =====================================
method          polynomial per interval      rows
=============== ============================ =====================================
``taylor``      Taylor about the interval     Bernstein coefficients (Eqs. 2-5)
                start (CasADi jets, the paper;
                ``expansion = "mid"``: about
                its midpoint)
``chebyshev``   Chebyshev interpolant of      Bernstein coefficients
                Pinocchio values
``grid``        Chebyshev interpolant         its values at its own n + 1 nodes =
                                              Pinocchio's values there (sampling)
``taylor_model`` Taylor (as ``taylor``)       Bernstein rows tightened by rigorous
                                              remainder margins (outer loop)
=============== ============================ =====================================

Contact drift and collision rows always use the Chebyshev interpolants
(Pinocchio kinematics; their Taylor polynomials would need the generic
kinematics on CasADi jets as well, not wired here).  The drift rows are
|Bernstein coefficient| <= ε (``drift_tolerance`` [m]; for a sole's
orientation rows ε / L with L its largest corner distance, so a corner
moves by at most ~ε); not Eq. 6 literally (over-determined, see
:mod:`repro.motion.problem`).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
import pandas as pd

from repro import models
from repro.curves.bspline import BSpline
from repro.errors import InputError, ScenarioError
from repro.motion.problem import (
    ProblemSizes,
    RobotPoint,
    make_edges,
    solve_posture,
    spline_variables,
)
from repro.motion.scenario import Scenario

#: Derivative path of the torque polynomials per constraint method
#: (``constraints.derivative_path = "auto"``).
PATHS = {"taylor": "casadi", "taylor_model": "casadi", "chebyshev": "chebyshev",
         "grid": "chebyshev"}
#: Polynomial of the torque rows per constraint method.
POLYNOMIAL = {"taylor": "taylor", "taylor_model": "taylor", "chebyshev": "chebyshev",
              "grid": "chebyshev"}


def torque_path(method: str, derivative_path: str) -> tuple[str, str]:
    """(TorquePolynomials path, polynomial) of a constraint method and a scenario's
    ``constraints.derivative_path`` (``auto`` / ``casadi`` / ``pinocchio``).

    Raises:
        ScenarioError: ``pinocchio`` with a Taylor method (Pinocchio gives no Taylor
            coefficients of order > 2).
    """
    poly = POLYNOMIAL[method]
    if derivative_path == "auto":
        return PATHS[method], poly
    if derivative_path == "pinocchio":
        if poly != "chebyshev":
            raise ScenarioError(
                f"constraints.derivative_path: 'pinocchio' gives the Chebyshev interpolant "
                f"only (methods chebyshev, grid); method {method!r} needs Taylor "
                "coefficients: use 'casadi' or 'auto'")
        return "chebyshev", poly
    return "casadi", poly


@dataclass
class Contact3D:
    """A resolved scenario contact (fields read by :func:`repro.trajectory.from_solution`).

    Attributes:
        key: scenario key; frame: robot contact frame (``robot.contact_frames``).
        point_index: indices into :attr:`Problem3D.points`.
        targets: (k, 3) world target points [m]; normal: (3,) world normal (into the robot).
        beta, alpha: Eq. 9 weights; ramp: β ramp [s] (0: none; 3D ramps are not supported).
        pose_target: :class:`repro.contact.pose.PoseTarget` of its minimal coordinates.
        length: largest distance of a point from the frame origin [m].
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


@dataclass
class Phase3D:
    """A contact phase: [start, end] [s], its contacts, stance and closed-form maps.

    Attributes:
        K: (3 n, 6) map D2 -> local forces (t1, t2, n) of its n points [N per unit];
        K_world: (3 n, 6) the same in world axes; rotations: (n, 3, 3) contact frames;
        stance: the :class:`repro.contact.Contact` list; intervals: interval indices.
    """

    start: float
    end: float
    contacts: tuple[str, ...]
    K: np.ndarray
    K_world: np.ndarray
    rotations: np.ndarray
    stance: list
    intervals: np.ndarray


@dataclass
class Problem3D(ProblemSizes):
    """Everything the 3D NLP needs (inspect :meth:`summary`).

    Attributes:
        scenario, robot, spline, edges (N + 1,) [s], interval_phase (N,).
        points: every contact point of the scenario's contacts (trajectory layout).
        contacts: key -> :class:`Contact3D`; phases: :class:`Phase3D` list.
        postures: key -> solved key posture.
        x0, lbx, ubx: initial guess and bounds (n_ctrl, nq) [m, rad]; fixed: bool mask.
        torque: :class:`repro.dynamics.TorquePolynomials`; pose: PosePolynomials of
        every contact's minimal coordinates; pose_rows: per pose row its contact key;
        pose_active: (N, n_pose_rows) bool, rows imposed on each interval;
        pose_unit: (n_pose_rows,) tolerance of each row for ε = 1 [m or -];
        distances: DistancePolynomials (None without collision rows).
        build_times: seconds per part.
    """

    scenario: Scenario
    robot: models.RobotModel
    spline: BSpline
    edges: np.ndarray
    interval_phase: np.ndarray
    points: list[RobotPoint]
    contacts: dict[str, Contact3D]
    phases: list[Phase3D]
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
    build_times: dict[str, float] = field(default_factory=dict)

    @property
    def method(self) -> str:
        return self.scenario.constraints["method"]

    @property
    def dof(self) -> int:
        """Free variables (control points not fixed by the boundary postures)."""
        return int((~self.fixed).sum())

    def summary(self) -> pd.DataFrame:
        """Sizes of the problem (one row per quantity)."""
        rows = [("intervals", self.n_intervals, "-"), ("order", self.order, "-"),
                ("variables", self.n_params, "control points x nq"),
                ("free variables", self.dof, "-"),
                ("torque outputs", self.torque.n_out, "n_act + 6 (D2)"),
                ("pose rows", len(self.pose_rows), "minimal contact coordinates"),
                ("sphere pairs", 0 if self.distances is None else self.distances.n_pairs, "-")]
        return pd.DataFrame(rows, columns=["quantity", "value", "note"])


def _hold_guess(x0: np.ndarray, spline: BSpline, scenario: Scenario, post: dict,
                fixed: np.ndarray) -> np.ndarray:
    """Initial guess: control points acting inside a phase that starts and ends at the
    same key posture (e.g. both hands on the table from 1 s to 2 s) hold that posture,
    so the guess keeps that phase's contacts exactly; others interpolate linearly."""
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


def build3d(scenario: Scenario) -> Problem3D:
    """Resolve a scenario on a 3D robot into a :class:`Problem3D`.

    Raises:
        InputError: a planar robot (use :func:`repro.motion.problem.build`).
        ScenarioError: a switch off the interval edges, an unbalanced key posture,
            two active contacts on one frame, a degenerate stance, β ramps (not
            supported in 3D), a boundary posture outside the joint limits.
    """
    import time

    from repro.contact import Contact, closed_form_map
    from repro.contact import pose as contact3d
    from repro.dynamics import ContactPhase, TorquePolynomials, collision, world_force_map
    from repro.errors import DegenerateContactError

    times: dict[str, float] = {}
    t_all = time.perf_counter()
    robot = models.load(scenario.robot)
    if getattr(robot, "base", None) != "spatial":
        raise InputError(f"robot: {scenario.robot!r} is not a 3D robot; use "
                         f"repro.motion.problem.build")
    sc = scenario.spline
    spline = BSpline(sc["degree"], sc["n_ctrl"], scenario.duration)
    cons = scenario.constraints
    if cons["forces"] != "closed_form":
        raise ScenarioError("constraints.forces: the 3D transcription has the closed-form "
                            "forces only (qp_forces is planar)")
    if cons["contact"] != "bernstein" or cons["contact_coordinates"] != "pose":
        raise ScenarioError("constraints.contact / contact_coordinates: the 3D transcription "
                            "imposes contacts as Bernstein drift bounds on the pose "
                            "('bernstein', 'pose')")
    edges = make_edges(spline, cons["intervals_per_span"])
    N = len(edges) - 1
    tol = 1e-9 * scenario.duration
    for i, ph in enumerate(scenario.phases):
        for side in ("start", "end"):
            t = getattr(ph, side)
            if np.min(np.abs(edges - t)) > tol:
                raise ScenarioError(
                    f"phases[{i}].{side}: contact switch at {t} s is not an interval edge "
                    f"(edges every {edges[1] - edges[0]:.6g} s)")
    t0 = time.perf_counter()
    post = {k: solve_posture(p.posture, robot.name, p.params)
            for k, p in scenario.postures.items()}
    for k, p in post.items():
        if not p.balanced:
            raise ScenarioError(f"postures.{k}: the key posture is not statically balanced")
    times["postures"] = time.perf_counter() - t0

    mu = scenario.physics["mu"]
    points: list[RobotPoint] = []
    contacts: dict[str, Contact3D] = {}
    for k, c in scenario.contacts.items():
        if c.posture is None:
            raise ScenarioError(f"contacts.{k}: 3D contacts are placed by a key posture "
                                f"(contacts.{k}.posture)")
        if c.ramp:
            raise ScenarioError(f"contacts.{k}.ramp: β ramps are planar only")
        cf = robot.contact(c.frame)
        q = post[c.posture].q
        local = np.atleast_2d(cf.points)
        world = np.asarray(robot.contact_points(q, c.frame), dtype=float)
        idx = []
        for lp in local:
            idx.append(len(points))
            points.append(RobotPoint(c.frame, cf.frame, np.asarray(lp, dtype=float)))
        n3 = np.asarray(c.normal, dtype=float)
        if n3.shape != (3,):
            raise ScenarioError(f"contacts.{k}.normal: expected a 3D normal")
        n3 = n3 / np.linalg.norm(n3)
        pt, = contact3d.targets_at(robot, q, [c.frame])
        contacts[k] = Contact3D(k, c.frame, idx, world, n3,
                                scenario.physics["beta"] if c.beta is None else c.beta,
                                scenario.physics["alpha"] if c.alpha is None else c.alpha,
                                0.0, pt, float(max(np.linalg.norm(local, axis=1).max(), 1e-3)))

    mids = 0.5 * (edges[:-1] + edges[1:])
    interval_phase = np.full(N, -1)
    phases: list[Phase3D] = []
    cphases = []
    for i, ph in enumerate(scenario.phases):
        frames = [contacts[k].frame for k in ph.contacts]
        if len(set(frames)) != len(frames):
            raise ScenarioError(f"phases[{i}].contacts: two active contacts on one frame")
        stance = []
        for k in ph.contacts:
            cd = contacts[k]
            for j in range(len(cd.point_index)):
                stance.append(Contact.from_normal(cd.targets[j], cd.normal, mu, cd.beta,
                                                  cd.alpha, name=f"{k}[{j}]"))
        try:
            K = closed_form_map(stance)
        except DegenerateContactError as exc:
            raise ScenarioError(f"phases[{i}].contacts: degenerate stance: {exc}") from None
        R = np.stack([c.rotation for c in stance])
        Kw = world_force_map(K, R)
        ivs = np.flatnonzero((mids > ph.start) & (mids < ph.end))
        interval_phase[ivs] = i
        phases.append(Phase3D(ph.start, ph.end, tuple(ph.contacts), K, Kw, R, stance, ivs))
        cphases.append(ContactPhase(points=[robot.contact(contacts[k].frame)
                                            for k in ph.contacts],
                                    force_map=Kw, intervals=list(ivs)))
    if np.any(interval_phase < 0):
        raise ScenarioError("phases: every interval must belong to a phase (phases must "
                            "cover [0, duration])")

    t0 = time.perf_counter()
    order = cons["order"]
    path, poly = torque_path(cons["method"], cons["derivative_path"])
    if cons["expansion"] != "start" and cons["method"] != "taylor":
        raise ScenarioError(f"constraints.expansion: {cons['expansion']!r} is offered for "
                            f"method 'taylor' only (method {cons['method']!r}: the Chebyshev "
                            "interpolant has no expansion point; taylor_model's margins are "
                            "about the start)")
    torque = TorquePolynomials(robot, spline, edges, order, path=path, phases=cphases,
                               polynomial=poly, expansion=cons["expansion"],
                               casadi_parallel=scenario.solver["casadi_parallel"])
    times["torque"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    keys = list(contacts)
    targets = [contacts[k].pose_target for k in keys]
    pose = contact3d.PosePolynomials(robot, spline, edges, order, targets)
    pose_rows, unit = [], []
    for k in keys:
        t = contacts[k].pose_target
        pose_rows += [k] * t.n_rows
        unit += [1.0, 1.0, 1.0] + ([1.0 / contacts[k].length] * 3 if t.n_rows == 6 else [])
    pose_active = np.zeros((N, len(pose_rows)), dtype=bool)
    for p in phases:
        for r, k in enumerate(pose_rows):
            if k in p.contacts:
                pose_active[p.intervals, r] = True
    times["pose"] = time.perf_counter() - t0
    dist = None
    if cons["collision"] != "none":
        t0 = time.perf_counter()
        dist = collision.DistancePolynomials(robot, spline, edges, order)
        times["collision"] = time.perf_counter() - t0

    x0, lbx, ubx, fixed = spline_variables(
        scenario, robot, spline, post,
        adjust=lambda x, fx: _hold_guess(x, spline, scenario, post, fx))
    times["total"] = time.perf_counter() - t_all
    return Problem3D(scenario, robot, spline, edges, interval_phase, points, contacts, phases,
                     post, x0, lbx, ubx, fixed, torque, pose, pose_rows, pose_active,
                     np.array(unit), dist, times)


__all__ = ["PATHS", "Contact3D", "Phase3D", "Problem3D", "build3d"]
