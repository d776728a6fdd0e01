"""Scenario files: a motion declared as data (TOML) -> a validated :class:`Scenario`.

A scenario file fixes every physical parameter before any solve (robot,
duration [s], friction coefficient μ, contact surfaces, phase times [s]) and
the numerical choices (B-spline degree and size, constraint method and its
parameters, cost, solver options).  Layout (every table optional unless
marked *required*; defaults in :data:`DEFAULTS`)::

    name = "2d-flexing"                  # required
    description = "..."
    robot = "hrp2_2d"                    # required: a repro.models name, or a [robot] table
                                         # (URDF + contacts, ...: repro.models.spec)
    duration = 3.0                       # required [s]

    [spline]       degree = 3; n_ctrl = 12
    [physics]      mu = 0.3; beta = 1.0; alpha = 1.0; fmin = 1.0   # fmin [N]
    [postures.<key>]                     # key postures (repro.postures)
        posture = "half_sitting"; time = 0.0; params = { ... }  # a named posture, or
        # a target list (repro.postures.generic): time = 1.0; reference = "<key>" or a
        # robot reference configuration; targets = [{ contact = "r_hand", position = [...],
        # normal = [...] }, ...]; joints = { ... }; balance = true; margin = 0.02
    [boundary]     start = "<key>"; end = "<key>"; rest = true   # or "velocity", false
    [contacts.<key>]                     # a contact: robot contact frame + where
        frame = "sole"; posture = "<key>"          # points where the posture puts them
        # or: points = [[x, z], ...] explicit world points [m] (2D) / [[x, y, z], ...] (3D)
        normal = [0.0, 1.0]              # surface normal (x, z) (2D) or (x, y, z) (3D)
        # or: surface = "table.top"      # a face of an [[environment]] obstacle: the
        #                                # normal from the geometry (explicit points must
        #                                # lie on the face; a posture's targets within 1 mm)
        beta = 3.0                       # optional: this contact's β in Eq. 9
    [[phases]]     start = 0.0; end = 1.0; contacts = ["feet"]
    [[environment]]                      # obstacles of the world (repro.dynamics.obstacles)
        name = "table"; kind = "box"     # kind: plane | sphere | box
        center = [0.52, 0.0, 0.30]       # box, sphere ([x, z] for a planar robot) [m]
        size = [0.60, 1.20, 0.60]        # box edge lengths ([length, height] planar) [m]
        rpy = [0.0, 0.0, 0.0]            # box orientation [rad] (planar: pitch = θ)
        # radius = 0.1 (sphere); point = [...], normal = [...] (plane)
        margin = 0.01                    # [m]: distance rows d >= margin
        frames = ["rhp_link", ...]       # collision-sphere frames kept away; default: all
        # but the frames carried by the joints of the contacts touching the obstacle
        # (surface naming it, or every target point within 1 mm of its surface)
    [constraints]  method = "taylor"; order = 4; intervals_per_span = 2; ...
        # forces = "closed_form" (Eq. 9, one constant map per phase) or "qp_forces"
        # (force polynomials per interval as decision variables, repro.dynamics.forced;
        # methods taylor / taylor_model); force_regularization = w_F [m²]: the cost
        # gains w_F ∫ Σ_i ‖F_i‖² dt (qp_forces only)
        # expansion = "start" (the paper: Taylor about each interval's start) or "mid"
        # (about its midpoint; method taylor)
        # derivative_path = "auto" (by method: CasADi jets for taylor / taylor_model,
        # Pinocchio for chebyshev / grid), "casadi" or "pinocchio" (chebyshev and grid
        # have both, Taylor polynomials CasADi only)
        # exchange = ["torque", "force"]: those rows enter the NLP only when they come
        # within exchange_activation (scaled row units: 0.1 = 10 % of a torque limit, 0.1 m g
        # of a force row) of a bound at the current iterate, re-solved until no row outside
        # the set is violated (like the collision rows' exchange); [] imposes them all
        # environment = "exchange" | "all" | "none": the robot-environment distance rows
        # (repro.dynamics.environment) with the exchange rounds of the self-collision rows
        # (collision_activation, collision_rounds), all rows from the start, or none (the
        # obstacles are still written into the trajectory file and verified);
        # environment_switch [m]: an imposed box row changes its separating plane (a face,
        # edge bisector or corner diagonal) only when another proves that much more clearance
        # contact = "bernstein" (drift bounds on the coefficients) | "edges" (equalities
        # at the interval edges) | "eq6" (the paper's Eq. 6 literally: over-determined,
        # refused at build with the numbers) | "none"
    [cost]         kind = "torque" | "acceleration"
    [solver]       max_iter = 300; tol = 1e-6; hessian = "gauss-newton"; ...
        # hessian = "gauss-newton" (the cost's Gauss-Newton Hessian plus the exact
        # curvature of the contact and collision rows), "exact" (the Lagrangian's, through
        # the compiled curvature graphs of every evaluator: where they are small enough,
        # e.g. hrp2_2d, fixed-base arms, any robot with method chebyshev; refused with the
        # reason otherwise) or "limited-memory" (L-BFGS)
        # IPOPT's derivative checker: derivative_test = "first-order" | "second-order" |
        # "only-second-order"; derivative_test_perturbation (relative step h),
        # derivative_test_tol, derivative_test_radius (IPOPT's point_perturbation_radius
        # [m, rad]: 0 = test at the start point; IPOPT's own default 10 tests at a random
        # point up to 10 m / 10 rad away, inside the bounds), derivative_test_print_all
        # casadi_backend = "compiled" (the Taylor jets' graphs generated to C, compiled
        # once and cached on disk, repro.dynamics.codegen; the CasADi VM when no compiler
        # is found) | "jets" (the same graphs in the VM) | "vm" (one interval's full graph)
        # casadi_parallel = "serial" | "thread": the CasADi torque jets mapped over the
        # intervals on one thread per CPU (1.8x faster Jacobian on 2 idle cores; keep
        # "serial" when several solves share the machine, e.g. JOBS=2 sweeps)
        # guess = "interpolate" (key postures interpolated in time) | "contacts" (IK with
        # static balance through the phases at the Greville abscissae, repro.motion.guesses)
        # recovery = ["elastic", "contacts", "slow"]: stages tried in order when the direct
        # solve fails (the elastic diagnosis, warm start from it when it reaches zero slack;
        # the contact guess; the motion slow_factor (1.5) times slower first, its control
        # points then the start of the requested duration); [] reports the failure only
        # row_budget = 200000: largest estimated number of polynomial rows (torque,
        # friction, unilaterality coefficients: intervals x (order + 1) x rows per
        # instant); a larger problem is refused at build time with the estimate, before
        # it takes the machine's memory (constraints.order is at most MAX_ORDER = 10)
    [verify]       rate = 1000.0; socp_every = 1; certify_order = 6; certify_max_depth = 6
    [tolerances]   torque = 1e-3; friction = 5e-3; ...   # verdict tolerances per family
        # (repro.trajectory.tolerances: defaults and why; position, velocity, torque,
        # unilaterality, friction, collision, environment), written into the trajectory
        # file; the drift tolerance is constraints.drift_tolerance
    [quick]        # overrides applied by load(..., quick=True), same keys

Invalid files raise :class:`repro.errors.ScenarioError` whose message names
the offending field (dotted path, e.g. ``constraints.order``).
"""

from __future__ import annotations

import copy
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from repro.dynamics import obstacles as _obstacles
from repro.errors import InputError, NotFoundError, ScenarioError

#: Constraint evaluators for the torque (and force / drift) families.
METHODS = ("taylor", "grid", "chebyshev", "taylor_model")
#: How contact equalities are imposed (see :mod:`repro.motion.problem`).
CONTACT_MODES = ("bernstein", "edges", "eq6", "none")
CONTACT_COORDINATES = ("pose", "points")
FORCE_MODES = ("closed_form", "qp_forces")
COSTS = ("torque", "acceleration")
HESSIANS = ("exact", "limited-memory", "gauss-newton")
#: Initial guesses (:mod:`repro.motion.guesses`).
GUESSES = ("interpolate", "contacts")
#: Recovery stages after a failed direct solve (:mod:`repro.motion.solve`).
RECOVERY = ("elastic", "contacts", "slow")
#: Self-collision rows (:mod:`repro.motion.families`, exchange: :mod:`repro.motion.solve`).
COLLISION_MODES = ("none", "all", "exchange")
#: Robot-environment rows (:mod:`repro.dynamics.environment`), the same modes.
ENVIRONMENT_MODES = COLLISION_MODES
#: Fields of an ``[[environment]]`` entry per kind (besides name, kind, margin, frames).
OBSTACLE_FIELDS = {"plane": ("point", "normal"), "sphere": ("center", "radius"),
                   "box": ("center", "size", "rpy", "pitch")}
#: Distance [m] within which a posture's contact targets count as on a surface.
SURFACE_TOLERANCE = 1e-3
#: Row families the exchange method may manage besides the collision rows
#: (``constraints.exchange``; :mod:`repro.motion.solve`).
EXCHANGE_FAMILIES = ("torque", "force")
#: Derivative path of the torque polynomials (:data:`repro.motion.problem.METHOD_PATHS`).
DERIVATIVE_PATHS = ("auto", "casadi", "pinocchio")
DERIVATIVE_TESTS = ("none", "first-order", "second-order", "only-second-order")

#: Largest Taylor / Chebyshev order of a motion's polynomial rows (``constraints.order``);
#: see :func:`_validate_settings` for the measurements behind it.
MAX_ORDER = 10

DEFAULTS: dict[str, Any] = {
    "description": "",
    "spline": {"degree": 3, "n_ctrl": 12},
    "physics": {"mu": None, "beta": 1.0, "alpha": 1.0, "fmin": 1.0},
    "boundary": {"start": None, "end": None, "rest": True},
    "constraints": {
        "method": "taylor", "order": 4, "intervals_per_span": 2, "expansion": "start",
        "kinematic_polynomial": "auto",
        "grid_samples": 61, "position_limits": True, "velocity_limits": True,
        "torque_limits": True, "friction": True, "forces": "closed_form",
        "force_regularization": 1e-4,
        "contact": "bernstein", "contact_coordinates": "pose", "drift_tolerance": 1e-5,
        "margin_rounds": 5, "margin_inflate": 1.25, "certify_order": 6,
        "certify_max_depth": 6, "collision": "exchange", "collision_activation": 0.05,
        "collision_margin": 0.0, "collision_rounds": 4, "drift_continuation": [],
        "environment": "exchange", "environment_switch": 0.02,
        "exchange": [], "exchange_activation": 0.1,
        "derivative_path": "auto",
    },
    "cost": {"kind": "torque"},
    "solver": {"max_iter": 300, "tol": 1e-6, "acceptable_tol": 1e-4, "hessian": "gauss-newton",
               "derivative_test": "none", "derivative_test_tol": 1e-4,
               "derivative_test_perturbation": 1e-8, "derivative_test_radius": 0.0,
               "derivative_test_print_all": False, "linear_solver": "mumps", "multistart": 0,
               "multistart_scale": 0.05, "print_level": 5, "expand": True,
               "gauss_newton_damping": 1e-2, "casadi_parallel": "serial",
               "casadi_backend": "compiled", "guess": "interpolate",
               "recovery": ["elastic", "contacts", "slow"], "slow_factor": 1.5,
               "row_budget": 200_000},
    "verify": {"rate": 1000.0, "socp_every": 1, "certify_order": 6, "certify_max_depth": 6},
    # overrides of repro.trajectory.tolerances.DEFAULTS, family -> tolerance (validated by
    # _tolerances: any family but drift, which is constraints.drift_tolerance)
    "tolerances": {},
}


@dataclass(frozen=True)
class KeyPosture:
    """A key posture of :mod:`repro.postures` at a time [s] (initial guess, boundary)."""

    key: str
    posture: str
    time: float
    params: dict[str, Any]


@dataclass(frozen=True)
class ContactSpec:
    """A contact: a robot contact frame on a surface.

    Attributes:
        key: name used by the phases.
        frame: contact-frame name of the robot (``robot.contact_frames``).
        posture: key posture whose contact points define the targets (or None).
        points: explicit world points [m] (or None).
        normal: surface normal (into the robot), world (x, z) in 2D / (x, y, z) in 3D.
        beta: weight β of this contact's forces in Eq. 9 (None: ``physics.beta``);
            a larger β gives the contact a smaller share of the load.
        alpha: weight α of its tangential forces (None: ``physics.alpha``); a larger α
            keeps its force closer to the normal.
        ramp: [s] length of the β ramp at this contact's switches
            (:mod:`repro.trajectory.ramps`; 0: constant β, the paper's).
        surface: ``obstacle.face`` label of the environment face it lies on (or None);
            the normal is then that face's outward normal.
    """

    key: str
    frame: str
    posture: str | None
    points: tuple[tuple[float, ...], ...] | None
    normal: tuple[float, ...]
    beta: float | None = None
    alpha: float | None = None
    ramp: float = 0.0
    surface: str | None = None


@dataclass(frozen=True)
class Phase:
    """A time span [s] with the set of active contacts (keys of ``contacts``)."""

    start: float
    end: float
    contacts: tuple[str, ...]


@dataclass
class Scenario:
    """A validated scenario (see the module docstring for the file layout).

    Attributes mirror the file; ``settings`` holds the merged tables
    ``spline, physics, boundary, constraints, cost, solver, verify`` (dicts) and
    ``source`` the file path (or None).  ``robot`` is always a registered model name;
    when the file gives a ``[robot]`` table, ``robot_table`` holds it (paths resolved)
    and the model is registered under that name by :func:`from_dict`.  ``environment``:
    the obstacles (:mod:`repro.dynamics.obstacles`, world frame; ``frames`` None where
    the default rule applies, resolved by :func:`repro.motion.problem.build`) and
    ``environment_tables`` the validated ``[[environment]]`` tables they came from.
    """

    name: str
    description: str
    robot: str
    duration: float
    postures: dict[str, KeyPosture]
    contacts: dict[str, ContactSpec]
    phases: list[Phase]
    settings: dict[str, dict[str, Any]] = field(default_factory=dict)
    source: str | None = None
    quick: bool = False
    robot_table: dict[str, Any] | None = None
    environment: tuple = ()
    environment_tables: tuple = ()

    @property
    def spline(self) -> dict[str, Any]:
        return self.settings["spline"]

    @property
    def physics(self) -> dict[str, Any]:
        return self.settings["physics"]

    @property
    def constraints(self) -> dict[str, Any]:
        return self.settings["constraints"]

    @property
    def cost(self) -> dict[str, Any]:
        return self.settings["cost"]

    @property
    def solver(self) -> dict[str, Any]:
        return self.settings["solver"]

    @property
    def boundary(self) -> dict[str, Any]:
        return self.settings["boundary"]

    @property
    def verify(self) -> dict[str, Any]:
        return self.settings["verify"]

    @property
    def tolerances(self) -> dict[str, float]:
        """The ``[tolerances]`` overrides (family -> tolerance), as
        :meth:`repro.trajectory.tolerances.Tolerances.from_dict` takes them; the drift
        tolerance is ``constraints.drift_tolerance``."""
        return self.settings["tolerances"]

    def with_overrides(self, **tables: dict[str, Any]) -> Scenario:
        """A copy with some settings replaced, validated again, e.g.
        ``sc.with_overrides(constraints={"method": "grid", "grid_samples": 31})``."""
        raw = self.to_dict()
        for t, vals in tables.items():
            if t not in DEFAULTS or not isinstance(DEFAULTS[t], dict):
                tables_ = sorted(k for k, v in DEFAULTS.items() if isinstance(v, dict))
                raise ScenarioError(f"{t}: not an overridable table (one of {tables_})")
            raw.setdefault(t, {}).update(vals)
        return from_dict(raw, source=self.source)

    def to_dict(self) -> dict[str, Any]:
        """The scenario as a plain dict (the TOML layout, quick overrides applied)."""
        from repro.postures.params import thaw

        d: dict[str, Any] = {"name": self.name, "description": self.description,
                             "robot": (copy.deepcopy(self.robot_table) if self.robot_table
                                       is not None else self.robot),
                             "duration": self.duration}
        d["postures"] = {k: {"posture": p.posture, "time": p.time, "params": thaw(p.params)}
                         for k, p in self.postures.items()}
        cs = {}
        for k, c in self.contacts.items():
            e: dict[str, Any] = {"frame": c.frame, "normal": list(c.normal)}
            if c.posture is not None:
                e["posture"] = c.posture
            if c.points is not None:
                e["points"] = [list(p) for p in c.points]
            if c.beta is not None:
                e["beta"] = c.beta
            if c.alpha is not None:
                e["alpha"] = c.alpha
            if c.ramp:
                e["ramp"] = c.ramp
            if c.surface is not None:  # the normal comes from the surface
                del e["normal"]
                e["surface"] = c.surface
            cs[k] = e
        d["contacts"] = cs
        d["phases"] = [{"start": p.start, "end": p.end, "contacts": list(p.contacts)}
                       for p in self.phases]
        if self.environment_tables:
            d["environment"] = copy.deepcopy(list(self.environment_tables))
        for t, v in self.settings.items():
            d[t] = copy.deepcopy(v)
        return d


# --------------------------------------------------------------------------- validation
def _num(v: Any, where: str, *, positive: bool = False, nonneg: bool = False) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        raise ScenarioError(f"{where}: expected a number, got {v!r}")
    x = float(v)
    if x != x or x in (float("inf"), float("-inf")):
        raise ScenarioError(f"{where}: must be finite, got {v!r}")
    if positive and x <= 0:
        raise ScenarioError(f"{where}: must be > 0, got {v!r}")
    if nonneg and x < 0:
        raise ScenarioError(f"{where}: must be >= 0, got {v!r}")
    return x


def _int(v: Any, where: str, minimum: int) -> int:
    if isinstance(v, bool) or not isinstance(v, int):
        raise ScenarioError(f"{where}: expected an integer, got {v!r}")
    if v < minimum:
        raise ScenarioError(f"{where}: must be >= {minimum}, got {v!r}")
    return int(v)


def _choice(v: Any, where: str, options: tuple[str, ...]) -> str:
    if v not in options:
        raise ScenarioError(f"{where}: must be one of {', '.join(options)}; got {v!r}")
    return v


def _bool(v: Any, where: str) -> bool:
    if not isinstance(v, bool):
        raise ScenarioError(f"{where}: expected true or false, got {v!r}")
    return v


def _table(raw: dict, key: str) -> dict:
    v = raw.get(key, {})
    if not isinstance(v, dict):
        raise ScenarioError(f"{key}: expected a table, got {type(v).__name__}")
    return v


def _merge(raw: dict, key: str) -> dict:
    t = _table(raw, key)
    unknown = set(t) - set(DEFAULTS[key])
    if unknown:
        raise ScenarioError(f"{key}.{sorted(unknown)[0]}: unknown field "
                            f"(known: {', '.join(sorted(DEFAULTS[key]))})")
    out = copy.deepcopy(DEFAULTS[key])
    out.update(t)
    return out


def _tolerances(t: dict) -> dict[str, float]:
    """The ``[tolerances]`` table: family -> tolerance >= 0 (units of
    :data:`repro.trajectory.tolerances.UNITS`)."""
    from repro.trajectory.tolerances import FAMILIES

    allowed = [f for f in FAMILIES if f != "drift"]
    if "drift" in t:
        raise ScenarioError("tolerances.drift: the drift tolerance is "
                            "constraints.drift_tolerance (the NLP's band and the verdict's)")
    unknown = sorted(set(t) - set(allowed))
    if unknown:
        raise ScenarioError(f"tolerances.{unknown[0]}: unknown family "
                            f"(known: {', '.join(allowed)})")
    return {k: _num(t[k], f"tolerances.{k}", nonneg=True) for k in allowed if k in t}


def _validate_settings(raw: dict, duration: float) -> dict[str, dict]:
    s = {k: _merge(raw, k) for k in ("spline", "physics", "boundary", "constraints", "cost",
                                     "solver", "verify")}
    s["tolerances"] = _tolerances(_table(raw, "tolerances"))
    sp = s["spline"]
    sp["degree"] = _int(sp["degree"], "spline.degree", 3)
    sp["n_ctrl"] = _int(sp["n_ctrl"], "spline.n_ctrl", sp["degree"] + 1)
    ph = s["physics"]
    if ph["mu"] is not None:
        ph["mu"] = _num(ph["mu"], "physics.mu", nonneg=True)
    for k in ("beta", "alpha"):
        ph[k] = _num(ph[k], f"physics.{k}", positive=True)
    ph["fmin"] = _num(ph["fmin"], "physics.fmin", nonneg=True)
    b = s["boundary"]
    if b["rest"] not in (True, False, "velocity"):
        raise ScenarioError(f"boundary.rest: expected true (q̇ = q̈ = 0 at both ends), "
                            f"\"velocity\" (q̇ = 0 only) or false, got {b['rest']!r}")
    c = s["constraints"]
    c["method"] = _choice(c["method"], "constraints.method", METHODS)
    c["order"] = _int(c["order"], "constraints.order", 1)
    if c["order"] > MAX_ORDER:
        raise ScenarioError(f"constraints.order: {c['order']} is above the largest supported "
                            f"order {MAX_ORDER} (the Taylor-jet graphs grow as (n + 1)²: "
                            f"order 50 took 176 s to build on the planar robot and was killed "
                            f"at 22.8 GB on HRP-2; no shipped study uses more than 6)")
    c["intervals_per_span"] = _int(c["intervals_per_span"], "constraints.intervals_per_span", 1)
    c["expansion"] = _choice(c["expansion"], "constraints.expansion", ("start", "mid"))
    c["kinematic_polynomial"] = _choice(c["kinematic_polynomial"],
                                        "constraints.kinematic_polynomial",
                                        ("auto", "taylor", "chebyshev"))
    c["grid_samples"] = _int(c["grid_samples"], "constraints.grid_samples", 2)
    for k in ("position_limits", "velocity_limits", "torque_limits", "friction"):
        c[k] = _bool(c[k], f"constraints.{k}")
    c["forces"] = _choice(c["forces"], "constraints.forces", FORCE_MODES)
    c["force_regularization"] = _num(c["force_regularization"],
                                     "constraints.force_regularization", nonneg=True)
    c["contact"] = _choice(c["contact"], "constraints.contact", CONTACT_MODES)
    c["contact_coordinates"] = _choice(c["contact_coordinates"],
                                       "constraints.contact_coordinates", CONTACT_COORDINATES)
    c["drift_tolerance"] = _num(c["drift_tolerance"], "constraints.drift_tolerance",
                                positive=True)
    c["margin_rounds"] = _int(c["margin_rounds"], "constraints.margin_rounds", 1)
    c["margin_inflate"] = _num(c["margin_inflate"], "constraints.margin_inflate", positive=True)
    if c["margin_inflate"] < 1:
        raise ScenarioError("constraints.margin_inflate: must be >= 1")
    c["certify_order"] = _int(c["certify_order"], "constraints.certify_order", 1)
    c["certify_max_depth"] = _int(c["certify_max_depth"], "constraints.certify_max_depth", 0)
    c["collision"] = _choice(c["collision"], "constraints.collision", COLLISION_MODES)
    c["derivative_path"] = _choice(c["derivative_path"], "constraints.derivative_path",
                                   DERIVATIVE_PATHS)
    c["collision_activation"] = _num(c["collision_activation"], "constraints.collision_activation",
                                     nonneg=True)
    c["collision_margin"] = _num(c["collision_margin"], "constraints.collision_margin",
                                 nonneg=True)
    c["collision_rounds"] = _int(c["collision_rounds"], "constraints.collision_rounds", 1)
    c["environment"] = _choice(c["environment"], "constraints.environment", ENVIRONMENT_MODES)
    c["environment_switch"] = _num(c["environment_switch"], "constraints.environment_switch",
                                   nonneg=True)
    ex = c["exchange"]
    if not isinstance(ex, list | tuple) or any(e not in EXCHANGE_FAMILIES for e in ex):
        raise ScenarioError(f"constraints.exchange: expected a list of row families among "
                            f"{', '.join(EXCHANGE_FAMILIES)}, got {ex!r}")
    c["exchange"] = list(dict.fromkeys(ex))
    c["exchange_activation"] = _num(c["exchange_activation"], "constraints.exchange_activation",
                                    positive=True)
    dc = c["drift_continuation"]
    if not isinstance(dc, (list, tuple)):
        raise ScenarioError(f"constraints.drift_continuation: expected a list of tolerances "
                            f"[m], got {dc!r}")
    c["drift_continuation"] = [_num(x, f"constraints.drift_continuation[{i}]", positive=True)
                               for i, x in enumerate(dc)]
    if any(x <= c["drift_tolerance"] for x in c["drift_continuation"]):
        raise ScenarioError("constraints.drift_continuation: every stage must be looser than "
                            "drift_tolerance")
    s["cost"]["kind"] = _choice(s["cost"]["kind"], "cost.kind", COSTS)
    so = s["solver"]
    so["max_iter"] = _int(so["max_iter"], "solver.max_iter", 1)
    so["tol"] = _num(so["tol"], "solver.tol", positive=True)
    so["acceptable_tol"] = _num(so["acceptable_tol"], "solver.acceptable_tol", positive=True)
    so["hessian"] = _choice(so["hessian"], "solver.hessian", HESSIANS)
    so["casadi_parallel"] = _choice(so["casadi_parallel"], "solver.casadi_parallel",
                                    ("serial", "thread"))
    so["casadi_backend"] = _choice(so["casadi_backend"], "solver.casadi_backend",
                                   ("compiled", "jets", "vm"))
    so["guess"] = _choice(so["guess"], "solver.guess", GUESSES)
    rec = so["recovery"]
    if not isinstance(rec, list | tuple) or any(r not in RECOVERY for r in rec):
        raise ScenarioError(f"solver.recovery: expected a list of stages among "
                            f"{', '.join(RECOVERY)} (or []), got {rec!r}")
    so["recovery"] = list(rec)
    so["slow_factor"] = _num(so["slow_factor"], "solver.slow_factor", positive=True)
    so["row_budget"] = _int(so["row_budget"], "solver.row_budget", 1)
    if so["slow_factor"] <= 1.0:
        raise ScenarioError(f"solver.slow_factor: expected > 1 (the slower motion the "
                            f"'slow' stage solves first), got {so['slow_factor']!r}")
    so["derivative_test"] = _choice(so["derivative_test"], "solver.derivative_test",
                                    DERIVATIVE_TESTS)
    so["derivative_test_tol"] = _num(so["derivative_test_tol"], "solver.derivative_test_tol",
                                     positive=True)
    so["derivative_test_perturbation"] = _num(so["derivative_test_perturbation"],
                                              "solver.derivative_test_perturbation",
                                              positive=True)
    so["derivative_test_radius"] = _num(so["derivative_test_radius"],
                                        "solver.derivative_test_radius", nonneg=True)
    so["derivative_test_print_all"] = _bool(so["derivative_test_print_all"],
                                            "solver.derivative_test_print_all")
    so["expand"] = _bool(so.get("expand", True), "solver.expand")
    so["gauss_newton_damping"] = _num(so["gauss_newton_damping"], "solver.gauss_newton_damping",
                                      nonneg=True)
    if not isinstance(so["linear_solver"], str):
        raise ScenarioError("solver.linear_solver: expected a string")
    so["multistart"] = _int(so["multistart"], "solver.multistart", 0)
    so["multistart_scale"] = _num(so["multistart_scale"], "solver.multistart_scale",
                                  nonneg=True)
    so["print_level"] = _int(so["print_level"], "solver.print_level", 0)
    v = s["verify"]
    v["rate"] = _num(v["rate"], "verify.rate", positive=True)
    if v["rate"] < 1000.0:
        raise ScenarioError("verify.rate: dense verification samples at >= 1000 Hz")
    v["socp_every"] = _int(v["socp_every"], "verify.socp_every", 1)
    v["certify_order"] = _int(v["certify_order"], "verify.certify_order", 1)
    v["certify_max_depth"] = _int(v["certify_max_depth"], "verify.certify_max_depth", 0)
    return s


def from_dict(raw: dict[str, Any], source: str | None = None, quick: bool = False) -> Scenario:
    """Validate a parsed scenario (the TOML layout) into a :class:`Scenario`.

    With ``quick=True`` the ``[quick]`` table's sub-tables override the
    corresponding fields (e.g. ``[quick.spline] n_ctrl = 6``); without it the
    ``[quick]`` variant is validated too (its error prefixed ``quick:``).

    Raises:
        ScenarioError: naming the offending field.
    """
    if not isinstance(raw, dict):
        raise ScenarioError("scenario: expected a table at the top level")
    sc = _from_dict(raw, source, quick)
    if not quick and isinstance(raw.get("quick"), dict):
        # the [quick] variant is validated with the full one (a typo in it must not wait
        # for the first `--quick` run to surface)
        try:
            _from_dict(raw, source, True)
        except ScenarioError as exc:
            raise ScenarioError(f"quick: the [quick] variant is invalid: {exc}") from None
    return sc


def _from_dict(raw: dict[str, Any], source: str | None, quick: bool) -> Scenario:
    raw = copy.deepcopy(raw)
    q = raw.pop("quick", None)
    if quick and q is not None:
        if not isinstance(q, dict):
            raise ScenarioError("quick: expected a table of overrides")
        for k, v in q.items():
            if isinstance(v, dict) and isinstance(raw.get(k), dict):
                raw[k].update(v)
            else:
                raw[k] = v
    known = {"name", "description", "robot", "duration", "postures", "contacts", "phases",
             "environment", *[k for k, v in DEFAULTS.items() if isinstance(v, dict)]}
    unknown = set(raw) - known
    if unknown:
        raise ScenarioError(f"{sorted(unknown)[0]}: unknown top-level field "
                            f"(known: {', '.join(sorted(known))})")
    for k in ("name", "robot", "duration"):
        if k not in raw:
            raise ScenarioError(f"{k}: required field missing")
    name = raw["name"]
    if not isinstance(name, str) or not name:
        raise ScenarioError(f"name: expected a non-empty string, got {name!r}")
    from repro import models

    robot, robot_table = _robot(raw["robot"], source)
    duration = _num(raw["duration"], "duration", positive=True)
    desc = raw.get("description", "")
    if not isinstance(desc, str):
        raise ScenarioError("description: expected a string")
    settings = _validate_settings(raw, duration)

    # key postures
    rm = models.load(robot)
    post = _postures(_table(raw, "postures"), rm, duration)
    b = settings["boundary"]
    for side in ("start", "end"):
        if b[side] is not None and b[side] not in post:
            raise ScenarioError(f"boundary.{side}: unknown key posture {b[side]!r}; "
                                f"defined: {', '.join(post) or '(none)'}")

    # environment
    dim = 2 if rm.base == "planar" else 3
    env_tables, env = _environment(raw.get("environment", []), rm)
    surfaces = _obstacles.Surfaces.of(env, planar=dim == 2)

    # contacts
    cons: dict[str, ContactSpec] = {}
    for k, c in _table(raw, "contacts").items():
        where = f"contacts.{k}"
        if not isinstance(c, dict):
            raise ScenarioError(f"{where}: expected a table")
        bad = set(c) - {"frame", "posture", "points", "normal", "beta", "alpha", "ramp",
                        "surface"}
        if bad:
            raise ScenarioError(f"{where}.{sorted(bad)[0]}: unknown field "
                                f"(frame, posture, points, normal, surface, beta, alpha, ramp)")
        ramp_c = _num(c.get("ramp", 0.0), f"{where}.ramp", nonneg=True)
        alpha_c = c.get("alpha")
        if alpha_c is not None:
            alpha_c = _num(alpha_c, f"{where}.alpha", positive=True)
        beta_c = c.get("beta")
        if beta_c is not None:
            beta_c = _num(beta_c, f"{where}.beta", positive=True)
        fr = c.get("frame")
        if fr not in rm.contact_frames:
            raise ScenarioError(f"{where}.frame: {fr!r} is not a contact frame of {robot}; "
                                f"available: {', '.join(rm.contact_frames)}")
        pk = c.get("posture")
        pts = c.get("points")
        if (pk is None) == (pts is None):
            raise ScenarioError(f"{where}: give exactly one of 'posture' or 'points'")
        if pk is not None and pk not in post:
            raise ScenarioError(f"{where}.posture: unknown key posture {pk!r}")
        if pts is not None:
            if not isinstance(pts, list) or not pts:
                raise ScenarioError(f"{where}.points: expected a list of points")
            n_pts = len(rm.contact_frames[fr].points)
            if len(pts) != n_pts:
                raise ScenarioError(f"{where}.points: frame {fr} has {n_pts} points, "
                                    f"got {len(pts)}")
            pts = tuple(tuple(_num(x, f"{where}.points") for x in pt) for pt in pts)
            if any(len(pt) != dim for pt in pts):
                raise ScenarioError(f"{where}.points: each point needs {dim} coordinates")
        surf = c.get("surface")
        if surf is not None:
            nrm_t = _surface_normal(surfaces, surf, c.get("normal"), pts, where, dim)
        else:
            nrm = c.get("normal")
            if not isinstance(nrm, list) or len(nrm) != dim:
                raise ScenarioError(f"{where}.normal: expected a list of {dim} numbers (or "
                                    f"a surface = \"obstacle.face\")")
            nrm_t = tuple(_num(x, f"{where}.normal") for x in nrm)
            if sum(x * x for x in nrm_t) == 0:
                raise ScenarioError(f"{where}.normal: must be non-zero")
        cons[k] = ContactSpec(k, fr, pk, pts, nrm_t, beta_c, alpha_c, ramp_c, surf)

    # phases
    phases_raw = raw.get("phases")
    fixed = rm.base == "fixed"
    if fixed and phases_raw is None:  # an arm bolted to the world: one phase, no contact
        phases_raw = [{"start": 0.0, "end": duration, "contacts": []}]
    if not isinstance(phases_raw, list) or not phases_raw:
        raise ScenarioError("phases: expected a non-empty array of tables [[phases]]")
    phases: list[Phase] = []
    prev_end = 0.0
    for i, p in enumerate(phases_raw):
        where = f"phases[{i}]"
        if not isinstance(p, dict):
            raise ScenarioError(f"{where}: expected a table")
        bad = set(p) - {"start", "end", "contacts"}
        if bad:
            raise ScenarioError(f"{where}.{sorted(bad)[0]}: unknown field (start, end, contacts)")
        s0 = _num(p.get("start"), f"{where}.start")
        s1 = _num(p.get("end"), f"{where}.end")
        if abs(s0 - prev_end) > 1e-12 * duration:
            raise ScenarioError(f"{where}.start: phases must be contiguous from 0; "
                                f"expected {prev_end}, got {s0}")
        if s1 <= s0:
            raise ScenarioError(f"{where}.end: must be > start ({s0}), got {s1}")
        cl = p.get("contacts")
        if fixed:
            if cl not in (None, []):
                raise ScenarioError(f"{where}.contacts: {robot} has a fixed base: no contact "
                                    f"forces balance it (contacts must be empty)")
            cl = []
        elif not isinstance(cl, list) or not cl:
            raise ScenarioError(f"{where}.contacts: a multi-contact motion has at least one "
                                f"contact in every phase (no flying phase)")
        for ck in cl:
            if ck not in cons:
                raise ScenarioError(f"{where}.contacts: unknown contact {ck!r}; defined: "
                                    f"{', '.join(cons) or '(none)'}")
        if len(set(cl)) != len(cl):
            raise ScenarioError(f"{where}.contacts: duplicate contact")
        phases.append(Phase(s0, s1, tuple(cl)))
        prev_end = s1
    if abs(prev_end - duration) > 1e-12 * duration:
        raise ScenarioError(f"phases[{len(phases) - 1}].end: the last phase must end at the "
                            f"duration {duration}, got {prev_end}")
    if settings["physics"]["mu"] is None:
        if fixed:
            settings["physics"]["mu"] = 0.0  # no contact: the friction coefficient is unused
        elif rm.mu is None:
            raise ScenarioError("physics.mu: required (the robot states no friction coefficient)")
        else:
            settings["physics"]["mu"] = float(rm.mu)
    return Scenario(name, desc, robot, duration, post, cons, phases, settings, source, quick,
                    robot_table, env, env_tables)


def _environment(tables: Any, rm) -> tuple[tuple, tuple]:
    """Validate the ``[[environment]]`` tables: (normalised tables, obstacles).

    Raises:
        ScenarioError: naming the entry and the field (unknown kind or field, missing or
            malformed geometry, duplicate name, a frame without collision spheres).
    """
    if not isinstance(tables, list):
        raise ScenarioError("environment: expected an array of tables [[environment]]")
    planar = rm.base == "planar"
    dim = 2 if planar else 3
    spheres = getattr(rm, "collision_spheres", None) or {}
    names: set[str] = set()
    out_t, out_o = [], []
    for i, t in enumerate(tables):
        where = f"environment[{i}]"
        if not isinstance(t, dict):
            raise ScenarioError(f"{where}: expected a table")
        name = t.get("name")
        if not isinstance(name, str) or not name or "." in name or "~" in name:
            raise ScenarioError(f"{where}.name: expected a non-empty name without '.' or '~', "
                                f"got {name!r}")
        if name in names:
            raise ScenarioError(f"{where}.name: duplicate obstacle name {name!r}")
        names.add(name)
        where = f"environment.{name}"
        kind = t.get("kind")
        if kind not in OBSTACLE_FIELDS:
            raise ScenarioError(f"{where}.kind: must be one of {', '.join(OBSTACLE_FIELDS)}; "
                                f"got {kind!r}")
        allowed = {"name", "kind", "margin", "frames", *OBSTACLE_FIELDS[kind]}
        if kind == "box":
            allowed.discard("pitch" if not planar else "rpy")
        bad = set(t) - allowed
        if bad:
            raise ScenarioError(f"{where}.{sorted(bad)[0]}: unknown field of a {kind} "
                                f"(known: {', '.join(sorted(allowed))})")
        margin = _num(t.get("margin", 0.0), f"{where}.margin", nonneg=True)
        frames = t.get("frames")
        if frames is not None:
            if not isinstance(frames, list) or not frames or \
                    not all(isinstance(f, str) for f in frames):
                raise ScenarioError(f"{where}.frames: expected a non-empty list of "
                                    f"collision-sphere frames")
            for f in frames:
                if f not in spheres:
                    raise ScenarioError(f"{where}.frames: {f!r} has no collision spheres on "
                                        f"{rm.name}; available: {', '.join(spheres) or '(none)'}")
            frames = tuple(dict.fromkeys(frames))

        def vec(key, n=dim, positive=False, t=t, where=where, kind=kind):
            return _vector(t, key, where, kind, n, positive)

        geo: dict[str, Any] = {}
        if kind == "plane":
            geo = {"point": vec("point"), "normal": vec("normal")}
            if not any(geo["normal"]):
                raise ScenarioError(f"{where}.normal: must be non-zero")
        elif kind == "sphere":
            geo = {"center": vec("center"),
                   "radius": _num(t.get("radius"), f"{where}.radius", positive=True)}
        else:
            geo = {"center": vec("center"), "size": vec("size", positive=True)}
            if planar:
                geo["pitch"] = _num(t.get("pitch", 0.0), f"{where}.pitch")
            else:
                geo["rpy"] = vec("rpy") if "rpy" in t else [0.0, 0.0, 0.0]
        try:
            if planar:
                ob = _obstacles.from_planar(kind, name, margin, frames, **geo)
            elif kind == "box":
                R = _obstacles.rotation_rpy(geo["rpy"])
                ob = _obstacles.Box(name, margin, frames, tuple(geo["center"]),
                                    tuple(geo["size"]), tuple(map(tuple, R)))
            elif kind == "sphere":
                ob = _obstacles.Sphere(name, margin, frames, tuple(geo["center"]),
                                       geo["radius"])
            else:
                ob = _obstacles.Plane(name, margin, frames, tuple(geo["point"]),
                                      tuple(geo["normal"]))
        except InputError as exc:
            raise ScenarioError(f"{where}: {exc}") from None
        tab = {"name": name, "kind": kind, **geo, "margin": margin}
        if frames is not None:
            tab["frames"] = list(frames)
        out_t.append(tab)
        out_o.append(ob)
    return tuple(out_t), tuple(out_o)


def _vector(t: dict, key: str, where: str, kind: str, n: int, positive: bool) -> list[float]:
    v = t.get(key)
    if v is None:
        raise ScenarioError(f"{where}.{key}: required for a {kind}")
    if not isinstance(v, list) or len(v) != n:
        raise ScenarioError(f"{where}.{key}: expected a list of {n} numbers")
    return [_num(x, f"{where}.{key}", positive=positive) for x in v]


def _surface_normal(surfaces, label: Any, normal: Any, pts, where: str, dim: int
                    ) -> tuple[float, ...]:
    """The outward normal of the environment face a contact names (in the scenario's
    coordinates: (x, z) for a planar robot); explicit points must lie on the face.

    Raises:
        ScenarioError: an unknown surface (listing them), a normal given too, a point off
            the face (with its distance).
    """
    if not isinstance(label, str):
        raise ScenarioError(f"{where}.surface: expected \"obstacle.face\", got {label!r}")
    if normal is not None:
        raise ScenarioError(f"{where}: give either normal or surface (the surface's normal "
                            "comes from the geometry)")
    try:
        face = surfaces.get(label)
    except NotFoundError as exc:
        raise ScenarioError(f"{where}.surface: {exc}") from None
    if pts is not None:
        P3 = np.array([[p[0], 0.0, p[1]] if dim == 2 else list(p) for p in pts])
        off = face.outside(P3)
        if off.max() > 1e-6:
            j = int(np.argmax(off))
            raise ScenarioError(f"{where}.points[{j}]: {off[j]:.3g} m off the surface "
                                f"{label} (explicit points must lie on the face)")
    n = face.normal
    return (n[0], n[2]) if dim == 2 else tuple(n)


def _robot(v: Any, source: str | None) -> tuple[str, dict[str, Any] | None]:
    """The scenario's robot: a registered name, or a ``[robot]`` table (URDF: parsed,
    registered under its name; relative paths from the scenario file's directory).
    Returns ``(name, resolved table or None)``."""
    from repro import models
    from repro.models import spec as _spec

    if isinstance(v, str):
        if v not in models.names():
            raise ScenarioError(f"robot: unknown model {v!r}; available: "
                                f"{', '.join(models.names())} (or give a [robot] table "
                                f"with a urdf)")
        return v, None
    if not isinstance(v, dict):
        raise ScenarioError(f"robot: expected a model name or a [robot] table, got {v!r}")
    base_dir = Path(source).resolve().parent if source else None
    sp = _spec.parse(v, base_dir, "robot")
    name = models.register_spec(sp, "robot")
    try:
        models.load(name)  # build now: a bad URDF / frame / joint is a load-time error
    except ScenarioError:
        models.unregister(name)
        raise
    return name, sp.raw


def _posture_params(rm, k: str, name: str, params: dict[str, Any], resolve) -> dict[str, Any]:
    from repro import postures as _postures
    from repro.errors import InputError, NotFoundError
    from repro.postures.params import freeze

    where = f"postures.{k}.params" if name != "targets" else f"postures.{k}"
    try:
        return freeze(_postures.validate_params(name, params, rm, where=where, resolve=resolve))
    except NotFoundError as exc:
        raise ScenarioError(f"{where}: {exc}") from None
    except InputError as exc:
        raise ScenarioError(str(exc)) from None


def _postures(tables: dict[str, Any], rm, duration: float) -> dict[str, KeyPosture]:
    """Validate the ``[postures.*]`` tables: named postures (``posture`` + ``params``,
    declared parameters) or target lists (``targets``, ``reference``, ``joints``,
    ``balance``, ``margin``, ``com_x``, ``clearance``: repro.postures.generic).  A
    ``reference`` naming another key is replaced by that posture's definition."""
    from repro import postures as _postures

    generic = ("targets", "reference", "joints", "balance", "margin", "com_x", "clearance")
    raw: dict[str, dict[str, Any]] = {}
    for k, p in tables.items():
        where = f"postures.{k}"
        if not isinstance(p, dict):
            raise ScenarioError(f"{where}: expected a table")
        if "targets" in p:
            bad = set(p) - {"time", "posture", *generic}
            if bad:
                raise ScenarioError(f"{where}.{sorted(bad)[0]}: unknown field of a target-list "
                                    f"posture (time, {', '.join(generic)})")
            if p.get("posture", "targets") != "targets":
                raise ScenarioError(f"{where}: give either posture = \"<name>\" with params, "
                                    f"or targets = [...]")
            raw[k] = {"posture": "targets", "time": p.get("time", 0.0),
                      "params": {f: p[f] for f in generic if f in p}}
        else:
            bad = set(p) - {"posture", "time", "params"}
            if bad:
                raise ScenarioError(f"{where}.{sorted(bad)[0]}: unknown field (posture, time, "
                                    f"params; or targets, {', '.join(generic[1:])})")
            pn = p.get("posture")
            if pn not in _postures.names():
                raise ScenarioError(f"{where}.posture: unknown posture {pn!r}; available: "
                                    f"{', '.join(_postures.names())} (or give targets)")
            params = p.get("params", {})
            if not isinstance(params, dict):
                raise ScenarioError(f"{where}.params: expected a table")
            raw[k] = {"posture": pn, "time": p.get("time", 0.0), "params": dict(params)}
    done: dict[str, dict[str, Any]] = {}

    def resolve(k: str, chain: tuple[str, ...] = ()) -> dict[str, Any]:
        if k in done:
            return {"posture": raw[k]["posture"], "params": done[k]}
        if k not in raw:
            raise ScenarioError(f"postures.{chain[-1]}.reference: {k!r} is neither a reference "
                                f"configuration of {rm.name} ({', '.join(rm.references)}) nor "
                                f"a posture key ({', '.join(raw)})")
        if k in chain:
            raise ScenarioError(f"postures.{k}.reference: circular references "
                                f"({' -> '.join((*chain, k))})")
        done[k] = _posture_params(rm, k, raw[k]["posture"], raw[k]["params"],
                                  lambda r: resolve(r, (*chain, k)))
        return {"posture": raw[k]["posture"], "params": done[k]}

    post: dict[str, KeyPosture] = {}
    for k, p in raw.items():
        resolve(k)
        t = _num(p["time"], f"postures.{k}.time")
        if not 0.0 <= t <= duration:
            raise ScenarioError(f"postures.{k}.time: {t} s outside [0, duration = {duration}]")
        post[k] = KeyPosture(k, p["posture"], t, done[k])
    return post


def load(path: str | Path, quick: bool = False) -> Scenario:
    """Read and validate a scenario TOML file (``quick``: apply its ``[quick]`` overrides).

    Raises:
        ScenarioError: unreadable file, TOML syntax error, or an invalid field
            (the message names it).
    """
    p = Path(path)
    try:
        raw = tomllib.loads(p.read_text())
    except FileNotFoundError:
        raise ScenarioError(f"scenario file {str(p)!r} not found") from None
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioError(f"{p.name}: TOML syntax error: {exc}") from None
    return from_dict(raw, source=str(p), quick=quick)


def scenario_dir() -> Path:
    """Directory of the shipped scenario files (``experiments/scenarios``)."""
    return Path(__file__).resolve().parents[2] / "experiments" / "scenarios"


def shipped(name: str, quick: bool = False) -> Scenario:
    """A shipped scenario by file stem (e.g. ``"2d-flexing"``)."""
    from repro.errors import NotFoundError

    d = scenario_dir()
    files = {f.stem: f for f in d.glob("*.toml")}
    if name not in files:
        raise NotFoundError("scenario", name, files)
    return load(files[name], quick=quick)
