"""Build the motion problem (Eq. 1) of a scenario: an inspectable :class:`Problem`.

``build(scenario)`` resolves everything the NLP needs, once:

* the robot (``repro.models``) and the key postures (``repro.postures``);
* ONE set of breakpoints: the clamped uniform B-spline knots, each knot span
  split into ``intervals_per_span`` equal intervals; the intervals of the
  continuous evaluators and of the contact phases are these intervals, and
  every contact switch must be an interval edge (else ScenarioError naming the
  phase);
* the variables: control points ``P`` (n_ctrl, nq) of every coordinate,
  floating base included (not actuated: its motion is whatever the contacts
  allow); start/end key postures with rest (q̇ = q̈ = 0) fix the first/last
  three control points (``fixed``);
* the contacts of each phase: world target points (where the key posture puts
  them, or explicit), planar :class:`repro.contact.Contact2D` and the constant
  closed-form map K (F = K·D2, Eqs. 9-15, :func:`repro.contact.closed_form_map_2d`)
  of each phase, padded to the robot's full list of contact points;
* the constraint families with their row counts (:attr:`Problem.families`)
  and the equality count / rank check against the degrees of freedom: an
  over-determined or redundant set of equalities raises
  :class:`repro.errors.OverdeterminedError` at build time, with the numbers.

Contact equalities (``constraints.contact``), on the contact's *minimal
coordinates* (``contact_coordinates = "pose"``: frame origin (x, z) and sin of
its pitch for a flat multi-point contact, the point (x, z) for a point
contact) or on every contact point (``"points"``, rank-deficient for a flat
contact: its points move rigidly):

* ``"bernstein"`` (default): |coordinate - target| <= ε on every Bernstein
  coefficient of its order-n Taylor polynomial on every interval of the phase
  (inequalities; ε = ``drift_tolerance`` [m], divided by the contact's half
  length for the sine of the pitch);
* ``"edges"``: coordinate = target at every interval edge of the phase
  (equalities, exact values);
* ``"eq6"``: the paper's Eq. 6 literally: a_0 = target and a_k = 0 (k = 1..n)
  for every Taylor coefficient on every interval (over-determined: raises).

Contact forces (``constraints.forces``): ``"closed_form"`` (Eq. 9, the map K of each
phase / interval) or ``"qp_forces"`` (force polynomials as decision variables with the
balance W·F + D2 = 0, :mod:`repro.motion.qp_forces`); with ``qp_forces`` the degrees of
freedom include the force variables and the balance equalities enter the count / rank
check (they are always of full rank: W ⊗ I per interval).

Only planar robots (``hrp2_2d``) are transcribed here; 3D robots raise
InputError (the 3D transcription is issue 9's).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import lru_cache
from typing import Any

import numpy as np
import pandas as pd

from repro import models
from repro.curves.bspline import BSpline
from repro.errors import InputError, OverdeterminedError, ScenarioError
from repro.motion.scenario import Scenario


@dataclass
class RobotPoint:
    """One contact point of the robot: (robot frame key, frame name, local point [m])."""

    contact_frame: str
    frame: str
    local: np.ndarray


@dataclass
class ContactData:
    """A resolved scenario contact.

    Attributes:
        key: scenario contact key; frame: robot contact frame name.
        point_index: indices into :attr:`Problem.points`.
        targets: (k, 3) world target points [m].
        normal: (3,) unit world surface normal (into the robot).
        pose_target: target of the minimal coordinates: (x, z, sin pitch) of the
            frame origin for a multi-point contact, (x, z) of the point otherwise.
        half_length: largest distance of a point from the frame origin [m].
    """

    key: str
    frame: str
    point_index: list[int]
    targets: np.ndarray
    normal: np.ndarray
    pose_target: np.ndarray
    half_length: float
    beta: float = 1.0
    alpha: float = 1.0
    ramp: float = 0.0

    @property
    def flat(self) -> bool:
        """A multi-point (surface) contact: its pose has 3 coordinates."""
        return len(self.point_index) > 1


@dataclass
class PhaseData:
    """A phase with its closed-form map.

    Attributes:
        start, end: [s]; contacts: scenario contact keys.
        K: (2 n_points, 3) map from the planar D2 = [My, Fx, Fz] to the local
            forces (t, n) of every robot point (zero rows for inactive points).
        A: (n_points, 2, 2) local frames (columns t, n in (x, z)) (identity if inactive).
        active: (n_points,) bool.
        intervals: indices of the intervals of the phase.
        W: (3, 2 n_points) wrench [My, Fx, Fz] (moments about the world origin) of
            the local forces (t, n) applied at the contact targets (zero columns for
            inactive points): Eq. 9's balance is W·F + D2 = 0, and W·K = −I.
    """

    start: float
    end: float
    contacts: tuple[str, ...]
    K: np.ndarray
    A: np.ndarray
    active: np.ndarray
    intervals: np.ndarray
    W: np.ndarray | None = None


@dataclass
class Family:
    """A constraint family: name, kind (bounds / linear / equality / inequality),
    number of rows, unit, and what it imposes."""

    name: str
    kind: str
    rows: int
    unit: str
    description: str


class ProblemSizes:
    """Sizes and names shared by the planar :class:`Problem` and the 3D
    :class:`repro.motion.problem3d.Problem3D` (needs ``scenario``, ``robot``,
    ``spline``, ``edges`` attributes)."""

    @property
    def n_intervals(self) -> int:
        return len(self.edges) - 1

    @property
    def nq(self) -> int:
        return self.robot.nq

    @property
    def n_params(self) -> int:
        return self.spline.n_ctrl * self.robot.nq

    @property
    def order(self) -> int:
        return self.scenario.constraints["order"]

    @property
    def coordinate_names(self) -> list[str]:
        """Names of the coordinates of q (base first)."""
        return list(self.robot.base_coordinates) + list(self.robot.joint_names)


@dataclass
class Problem(ProblemSizes):
    """Everything the NLP needs; inspect ``families`` and ``summary()``.

    Attributes:
        scenario, robot, spline: the inputs.
        edges: (N + 1,) interval edges [s]; h: interval length [s].
        interval_phase: (N,) phase index of each interval.
        points: every contact point of the robot (the padded force layout).
        contacts: scenario key -> :class:`ContactData`; phases: :class:`PhaseData`.
        postures: key -> solved :class:`repro.postures.Posture`.
        x0: initial guess (n_ctrl, nq) [m, rad]; lbx, ubx: bounds (n_ctrl, nq).
        fixed: (n_ctrl, nq) bool, control points fixed by the boundary conditions.
        families: constraint families with row counts.
        nlp: the CasADi transcription (:class:`repro.motion.nlp.Transcription`).
        dof: free variables; n_equalities; equality_rank (at x0).
    """

    scenario: Scenario
    robot: models.RobotModel
    spline: BSpline
    edges: np.ndarray
    h: float
    interval_phase: np.ndarray
    points: list[RobotPoint]
    contacts: dict[str, ContactData]
    phases: list[PhaseData]
    postures: dict[str, Any]
    x0: np.ndarray
    lbx: np.ndarray
    ubx: np.ndarray
    fixed: np.ndarray
    interval_K: np.ndarray | None = None
    families: list[Family] = field(default_factory=list)
    nlp: Any = None
    dof: int = 0
    n_equalities: int = 0
    equality_rank: int = 0

    def summary(self) -> pd.DataFrame:
        """Table of the constraint families (name, kind, rows, unit, description)."""
        return pd.DataFrame([f.__dict__ for f in self.families])

    def K_at(self, t, phase) -> np.ndarray:
        """Closed-form maps (m, 2 n_pts, 3) at times t evaluated with phases ``phase``
        (the interval's map, β ramps included)."""
        from repro.motion import weights

        phase = np.asarray(phase, dtype=int)
        first = np.array([self.phases[p].intervals.min() for p in phase])
        last = np.array([self.phases[p].intervals.max() for p in phase])
        return self.interval_K[weights.interval_of(self.edges, t, first, last)]

    def phase_at(self, t) -> np.ndarray:
        """Phase index at times t [s] (the phase on the right at a switch; the last at T)."""
        t = np.atleast_1d(np.asarray(t, dtype=float))
        starts = np.array([p.start for p in self.phases])
        return np.clip(np.searchsorted(starts, t, side="right") - 1, 0, len(self.phases) - 1)


# --------------------------------------------------------------------------- helpers
@lru_cache(maxsize=64)
def _posture(name: str, robot: str, params: tuple) -> Any:
    from repro import postures

    return postures.get(name, robot, **dict(params))


def solve_posture(name: str, robot: str, params: dict) -> Any:
    """A key posture (memoised per name, robot and parameters)."""
    return _posture(name, robot, tuple(sorted(params.items())))


def _frame_from_normal_2d(normal3: np.ndarray) -> np.ndarray:
    n = np.array([normal3[0], normal3[2]])
    n = n / np.linalg.norm(n)
    return np.column_stack([[n[1], -n[0]], n])


def _pose_of(robot: models.RobotModel, q: np.ndarray, frame: str, local: np.ndarray
             ) -> np.ndarray:
    M = robot.frame_placement(q, frame)
    if len(local) > 1:
        return np.array([M.translation[0], M.translation[2], M.rotation[0, 2]])
    p = M.rotation @ local[0] + M.translation
    return np.array([p[0], p[2]])


def _pose_from_points(local: np.ndarray, world: np.ndarray) -> np.ndarray:
    """(x, z, sin θ) of a frame whose points ``local`` (k, 3) sit at ``world`` (k, 3)."""
    lx, wx = local[:, [0, 2]], world[:, [0, 2]]
    lc, wc = lx.mean(0), wx.mean(0)
    H = (lx - lc).T @ (wx - wc)
    th = np.arctan2(H[0, 1] - H[1, 0], H[0, 0] + H[1, 1])  # planar Kabsch, rotation R_y(θ)
    # R_y(θ) in (x, z): [[c, s], [-s, c]]
    R = np.array([[np.cos(th), np.sin(th)], [-np.sin(th), np.cos(th)]])
    o = wc - R @ lc
    return np.array([o[0], o[1], np.sin(th)])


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


def spline_variables(scenario: Scenario, robot, spline: BSpline, post: dict,
                     adjust=None) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Initial guess, bounds and fixed mask of the control points (n_ctrl, nq) [m, rad].

    The guess interpolates the key postures (:func:`initial_guess`); joint position
    limits bound every control point (convex hull) when ``constraints.position_limits``;
    the boundary postures fix the first/last control point (three with rest).
    ``adjust(x0, fixed) -> x0`` may change the free part of the guess before it is
    clipped to the bounds.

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
    n_fix = 3 if b["rest"] else 1
    for side, rows in (("start", range(n_fix)), ("end", range(spline.n_ctrl - n_fix,
                                                                spline.n_ctrl))):
        if b[side] is None:
            continue
        q = post[b[side]].q
        for r in rows:
            x0[r] = q
            fixed[r] = True
    if adjust is not None:
        x0 = adjust(x0, fixed)
    x0 = np.clip(x0, lbx, ubx)
    lbx = np.where(fixed, x0, lbx)
    ubx = np.where(fixed, x0, ubx)
    if np.any(lbx > ubx):
        raise ScenarioError("boundary: a key posture violates the joint position limits")
    return x0, lbx, ubx, fixed


# --------------------------------------------------------------------------- build
def build(scenario: Scenario, check: bool = True) -> Problem:
    """Resolve a scenario into a :class:`Problem` and its CasADi transcription.

    Args:
        scenario: a validated :class:`repro.motion.scenario.Scenario`.
        check: run the equality count / rank check (raises when over-determined).

    Raises:
        ScenarioError: a contact switch not on an interval edge, two active
            contacts on one robot frame, a degenerate stance.
        OverdeterminedError: more equality rows than free variables, or a
            rank-deficient equality Jacobian at the initial guess.
        InputError: a 3D robot (not transcribed here).
    """
    robot = models.load(scenario.robot)
    if robot.base != "planar":
        raise InputError(f"robot: {scenario.robot!r} is 3D; repro.motion transcribes planar "
                         f"robots (hrp2_2d) only")
    from repro.contact import Contact2D, closed_form_map_2d, wrench_of_forces_2d
    from repro.errors import DegenerateContactError

    sc = scenario.spline
    spline = BSpline(sc["degree"], sc["n_ctrl"], scenario.duration)
    cons = scenario.constraints
    if cons["expansion"] != "start":
        raise ScenarioError("constraints.expansion: the planar transcription "
                            "(repro.motion.nlp) expands about the interval start only; "
                            "'mid' exists for 3D robots (method taylor)")
    if cons["derivative_path"] == "pinocchio":
        raise ScenarioError("constraints.derivative_path: the planar transcription "
                            "(repro.motion.nlp) differentiates CasADi jets only; "
                            "use 'casadi' or 'auto' ('pinocchio' exists for 3D robots)")
    edges = make_edges(spline, cons["intervals_per_span"])
    h = float(edges[1] - edges[0])
    tol = 1e-9 * scenario.duration
    for i, ph in enumerate(scenario.phases):
        for side in ("start", "end"):
            t = getattr(ph, side)
            if np.min(np.abs(edges - t)) > tol:
                raise ScenarioError(
                    f"phases[{i}].{side}: contact switch at {t} s is not an interval edge; "
                    f"edges are every {h:.6g} s (knot spans / intervals_per_span)")

    # key postures
    post = {k: solve_posture(p.posture, robot.name, p.params)
            for k, p in scenario.postures.items()}
    for k, p in post.items():
        if not p.balanced:
            raise ScenarioError(f"postures.{k}: the key posture is not statically balanced "
                                f"(CoM margin {p.com_margin:.3g} m, force margin "
                                f"{p.force_margin:.3g} N)")

    # robot points (padded force layout)
    points: list[RobotPoint] = []
    frame_points: dict[str, list[int]] = {}
    for name, cf in robot.contact_frames.items():
        idx = []
        for p in np.atleast_2d(cf.points):
            idx.append(len(points))
            points.append(RobotPoint(name, cf.frame, np.asarray(p, dtype=float)))
        frame_points[name] = idx

    contacts: dict[str, ContactData] = {}
    for k, c in scenario.contacts.items():
        cf = robot.contact(c.frame)
        local = np.atleast_2d(cf.points)
        if c.posture is not None:
            q = post[c.posture].q
            world = robot.contact_points(q, c.frame)
            pose_t = _pose_of(robot, q, cf.frame, local)
        else:
            pts2 = np.array(c.points, dtype=float)
            world = np.column_stack([pts2[:, 0], np.zeros(len(pts2)), pts2[:, 1]])
            pose_t = (_pose_from_points(local, world) if len(local) > 1
                      else np.array([world[0, 0], world[0, 2]]))
        n3 = np.array([c.normal[0], 0.0, c.normal[1]]) if len(c.normal) == 2 \
            else np.array(c.normal, dtype=float)
        n3 = n3 / np.linalg.norm(n3)
        contacts[k] = ContactData(k, c.frame, frame_points[c.frame], world, n3, pose_t,
                                  float(max(np.linalg.norm(local, axis=1).max(), 1e-3)),
                                  scenario.physics["beta"] if c.beta is None else c.beta,
                                  scenario.physics["alpha"] if c.alpha is None else c.alpha,
                                  c.ramp)

    mu = scenario.physics["mu"]
    n_pts = len(points)
    interval_phase = np.zeros(len(edges) - 1, dtype=int)
    mids = 0.5 * (edges[:-1] + edges[1:])
    phases: list[PhaseData] = []
    for i, ph in enumerate(scenario.phases):
        frames = [contacts[k].frame for k in ph.contacts]
        if len(set(frames)) != len(frames):
            raise ScenarioError(f"phases[{i}].contacts: two active contacts use the same "
                                f"robot frame ({frames})")
        c2d, idx = [], []
        A = np.tile(np.eye(2), (n_pts, 1, 1))
        for k in ph.contacts:
            cd = contacts[k]
            R = _frame_from_normal_2d(cd.normal)
            for j, pi in enumerate(cd.point_index):
                c2d.append(Contact2D(cd.targets[j, [0, 2]], R, mu, cd.beta, cd.alpha,
                                     f"{k}[{j}]"))
                idx.append(pi)
                A[pi] = R
        try:
            Kc = closed_form_map_2d(c2d)
        except DegenerateContactError as exc:
            raise ScenarioError(f"phases[{i}].contacts: degenerate stance: {exc}") from None
        K = np.zeros((2 * n_pts, 3))
        W = np.zeros((3, 2 * n_pts))
        unit = np.eye(2 * len(idx)).reshape(-1, len(idx), 2)
        for j, pi in enumerate(idx):
            K[2 * pi:2 * pi + 2] = Kc[2 * j:2 * j + 2]
            for c in range(2):
                W[:, 2 * pi + c] = wrench_of_forces_2d(c2d, unit[2 * j + c])
        active = np.zeros(n_pts, dtype=bool)
        active[idx] = True
        ints = np.flatnonzero((mids > ph.start) & (mids < ph.end))
        interval_phase[ints] = i
        phases.append(PhaseData(ph.start, ph.end, ph.contacts, K, A, active, ints, W))

    # per-interval closed-form maps (β ramps at the switches, repro.motion.weights)
    from repro.motion import weights

    facs = weights.interval_factors(edges, [(p.start, p.end, p.contacts) for p in phases],
                                    {k: c.ramp for k, c in contacts.items()})
    interval_K = np.empty((len(edges) - 1, 2 * n_pts, 3))
    cache_K: dict = {}
    for i, f in enumerate(facs):
        ph = phases[interval_phase[i]]
        key = (interval_phase[i], tuple(sorted(f.items())))
        if key not in cache_K:
            if all(v == 1.0 for v in f.values()):
                cache_K[key] = ph.K
            else:
                c2d, idx = [], []
                for k in ph.contacts:
                    cd = contacts[k]
                    R = _frame_from_normal_2d(cd.normal)
                    for j, pi in enumerate(cd.point_index):
                        c2d.append(Contact2D(cd.targets[j, [0, 2]], R, mu, cd.beta * f[k],
                                             cd.alpha, f"{k}[{j}]"))
                        idx.append(pi)
                Kc = closed_form_map_2d(c2d)
                Kf = np.zeros((2 * n_pts, 3))
                for j, pi in enumerate(idx):
                    Kf[2 * pi:2 * pi + 2] = Kc[2 * j:2 * j + 2]
                cache_K[key] = Kf
        interval_K[i] = cache_K[key]

    # variables, bounds, initial guess
    x0, lbx, ubx, fixed = spline_variables(scenario, robot, spline, post)

    prob = Problem(scenario, robot, spline, edges, h, interval_phase, points, contacts, phases,
                   post, x0, lbx, ubx, fixed, interval_K=interval_K)
    from repro.motion import nlp

    prob.nlp = nlp.transcribe(prob)
    prob.families = prob.nlp.families
    prob.dof = int((~fixed).sum()) + prob.nlp.n_force
    if check:
        check_equalities(prob)
    return prob


def check_equalities(prob: Problem) -> None:
    """Equality rows vs degrees of freedom, and the rank of their Jacobian at x0.

    Raises:
        OverdeterminedError: more equality rows than free variables, or a
            rank-deficient equality Jacobian (redundant or conflicting rows).
    """
    tr = prob.nlp
    n_eq = int(tr.equality_rows.size)
    prob.n_equalities = n_eq
    free = np.concatenate([~prob.fixed.reshape(-1), np.ones(tr.n_force, dtype=bool)])
    dof = int(free.sum())
    x0 = tr.full_x(prob.x0)
    if n_eq == 0:
        prob.equality_rank = 0
        return
    fam = ", ".join(f"{f.name}: {f.rows}" for f in prob.families if f.kind == "equality")
    n_fixed = int(prob.fixed.sum())
    if n_eq > dof:
        forces = f", {tr.n_force} force variables" if tr.n_force else ""
        raise OverdeterminedError(
            f"contact equalities: {n_eq} equality rows ({fam}) for {dof} free variables "
            f"(n_ctrl x nq = {prob.n_params}, {n_fixed} fixed by the boundary "
            f"postures{forces}): over-determined (IPOPT would stop with "
            f"Not_Enough_Degrees_Of_Freedom)."
            f" Impose the contact on minimal coordinates (constraints.contact = 'bernstein' "
            f"or 'edges', contact_coordinates = 'pose')")
    J = tr.equality_jacobian(x0)[:, free]
    # rows that depend on fixed control points only (e.g. a foot's pose at t = 0, fixed
    # by the start posture): satisfied by the boundary postures -> dropped; violated -> error
    const = np.linalg.norm(J, axis=1) == 0.0
    if const.any():
        g0 = np.asarray(tr.functions["g"](x0)).ravel()[tr.equality_rows]
        bad = const & (np.abs(g0 - tr.lbg[tr.equality_rows]) > 1e-6)
        if bad.any():
            raise OverdeterminedError(
                f"contact equalities: {int(bad.sum())} rows depend only on control points "
                f"fixed by the boundary postures and are violated by them: the boundary "
                f"postures do not put the contacts on their targets")
        drop = tr.equality_rows[const]
        tr.lbg[drop], tr.ubg[drop] = -np.inf, np.inf
        tr.equality_rows = tr.equality_rows[~const]
        J = J[~const]
        n_eq = int(tr.equality_rows.size)
        prob.n_equalities = n_eq
    s = np.linalg.svd(J, compute_uv=False)
    rank = int(np.sum(s > 1e-9 * max(s.max(), 1.0)))
    prob.equality_rank = rank
    if rank < n_eq:
        raise OverdeterminedError(
            f"contact equalities: {n_eq} rows ({fam}) but their Jacobian has rank {rank} at "
            f"the initial guess ({dof} free variables): {n_eq - rank} redundant rows "
            f"(e.g. every point of a rigid contact instead of its pose). Use "
            f"constraints.contact_coordinates = 'pose'")


__all__ = ["ContactData", "Family", "PhaseData", "Problem", "ProblemSizes", "RobotPoint", "build",
           "check_equalities", "initial_guess", "make_edges", "solve_posture",
           "spline_variables"]
