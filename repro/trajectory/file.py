"""The trajectory file: a motion anyone can re-verify without the optimiser.

A saved motion is two files side by side (format version 2):

``trajectory.npz`` (numpy, no pickle):
    ``control_points`` (n_ctrl, nq) [m, rad]: B-spline control points of every
    coordinate of q, base first; ``knots`` (n_ctrl + degree + 1,) [s]: the
    clamped knot vector.

``trajectory.json`` (the sidecar, UTF-8 JSON, self-contained: it repeats the arrays as
lists so that any language can read the motion from it alone; its JSON Schema is
``repro/trajectory/schema.json``, :mod:`repro.trajectory.schema`)::

    {"format": "repro-trajectory", "version": 2,
     "robot": "hrp2_2d",
     "base": {"convention": "planar", "coordinates": ["x", "z", "pitch"], "description": ...},
     "model": {"fingerprint": {"algorithm": "sha256", "sha256": ..., "parts": {...}}},
     "limits": {"joint_names": [...], "lower": [...], "upper": [...],     # [rad]
                "velocity": [...], "torque": [...]},                     # [rad/s], [N·m]
     "coordinates": ["x", "z", "pitch", "hip", ...], "joint_names": [...],
     "degree": 3, "knots": [...], "control_points": [[...]], "duration": 3.0,
     "contact_model": {"mu": 0.3, "beta": 1.0, "alpha": 1.0, "fmin": 1.0,
                       "forces": "closed_form"},           # or "qp_forces" + "forces_file"
     "tolerances": {"position": 1e-7, ..., "drift": 2e-5, ...},   # repro.trajectory.tolerances
     "phases": [{"start": 0.0, "end": 1.0,
                 "contacts": [{"key": "feet", "frame": "sole",
                               "points_local": [[x, y, z], ...],   # in the frame [m]
                               "targets": [[x, y, z], ...],        # world [m]
                               "normal": [nx, ny, nz], "beta": 1.0, "alpha": 1.0,
                               "ramp": 0.0}]}, ...],  # ramp: repro.trajectory.ramps
     "edges": [...],          # interval edges of the constraints [s]
     "environment": [],       # obstacles (below); the environment family is absent when empty
     "scenario": "...", "method": "...",
     "solve": {"status": "Solve_Succeeded", "success": true, "iterations": 77,
               "cost": 12517.8, "solve_time_s": 15.0}}      # null: no solve recorded

The ``environment`` hook (the robot–environment distance family; issue 18): a list of
obstacles, each ``{"kind": "plane", "name": "table", "point": [x, y, z], "normal": [nx,
ny, nz]}`` (world [m]; the normal points out of the obstacle, towards the free side) or
``{"kind": "sphere", "name": "ball", "center": [x, y, z], "radius": r}`` [m], with
optional ``"margin": d_min`` [m] (default 0) and ``"frames": [...]`` (the robot frames
whose collision spheres are checked; default every frame with spheres).  For every
sphere (centre c, radius r) of those frames the verified distance is ``n·(c − p) − r``
(plane, ``n`` normalised) or ``‖c − c_o‖ − r − r_o`` (sphere), and the family requires
``distance >= margin`` (tolerance ``tolerances.environment``) at every t.  A box is
``{"kind": "box", "name", "center": [x, y, z], "size": [sx, sy, sz], "rotation": [[...],
[...], [...]]}`` (edge lengths [m] along the columns of the rotation, given as three
rows, orthonormal within 1e-9, default identity; :class:`repro.dynamics.obstacles.Box`);
its verified distance is the exact Euclidean signed distance of the sphere centre to the
box minus r (:func:`repro.dynamics.obstacles.signed_distance`; certified through the
box's supporting planes, :mod:`repro.verification.families`).  Schema:
``$defs/obstacle`` of ``schema.json``; distances:
:meth:`repro.trajectory.functions.MotionFunctions.environment_distances`.

Base conventions (``base.convention``; nq == nv for every one, velocities are the
coordinate rates, :mod:`repro.models.base`): ``spatial`` — composite (x, y, z, yaw ψ,
roll φ, pitch θ), orientation Rz(ψ) Rx(φ) Ry(θ), base origin velocity in the world
frame; ``planar`` — (x, z, pitch θ) in the world x-z plane; ``fixed`` — no base
coordinates (the coordinates are the joints).

q(t) = Σ_c P[c] B_c(t) with the B-spline basis of ``degree`` on ``knots``
(e.g. ``scipy.interpolate.BSpline(knots, control_points, degree)``); velocities and
accelerations are its derivatives.  The contact forces of a phase are the closed form of
Eq. 9 (weights β, α) at the target points with the wrench D2 of the motion
(:mod:`repro.trajectory.contacts`), or the optimiser's force polynomials of the
``forces_file`` (:mod:`repro.trajectory.forces`).

Version 1 files (no base, model, limits, tolerances; free-form solve) are read as they
are: their missing records are None and the verification says so.  Every file is
validated on save and on load (schema, then the consistency of the arrays), and every
problem is an :class:`repro.errors.InputError` naming the field.
"""

from __future__ import annotations

import json
import math
import zipfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from repro.curves.bspline import BSpline
from repro.errors import InputError

__all__ = ["BASE_DESCRIPTIONS", "FORMAT", "VERSION", "Trajectory", "check_environment",
           "check_phases", "from_solution", "load", "robot_record"]

FORMAT = "repro-trajectory"
VERSION = 2
#: What each base convention means (written into the file).
BASE_DESCRIPTIONS = {
    "spatial": "composite (x, y, z, yaw, roll, pitch), R = Rz(yaw) Rx(roll) Ry(pitch); "
               "nq == nv; velocities are the coordinate rates (base origin velocity in the "
               "world frame)",
    "planar": "(x, z, pitch) in the world x-z plane (prismatic x, prismatic z, revolute "
              "about y); nq == nv",
    "fixed": "no base coordinates (fixed base): the coordinates are the joints",
}
#: Names of the base coordinates of each convention.
BASE_COORDINATES = {"spatial": ["x", "y", "z", "yaw", "roll", "pitch"],
                    "planar": ["x", "z", "pitch"], "fixed": []}


@dataclass
class Trajectory:
    """A motion (see the module docstring for the meaning of every field).

    Attributes added by version 2 (None when read from a version 1 file): ``base``
    (convention name), ``model`` (``{"fingerprint": ...}``), ``limits`` (lists per
    joint), ``tolerances`` (family -> tolerance).  ``solve`` is None or {} when no
    solve is recorded.  ``version`` is the version the motion was read from; ``path``
    the sidecar it was read from or saved to (not written).
    """

    robot: str
    coordinates: list[str]
    joint_names: list[str]
    degree: int
    knots: np.ndarray
    control_points: np.ndarray
    duration: float
    phases: list[dict[str, Any]]
    contact_model: dict[str, Any]
    edges: np.ndarray | None = None
    scenario: str = ""
    method: str = ""
    solve: dict[str, Any] | None = field(default_factory=dict)
    base: str | None = None
    model: dict[str, Any] | None = None
    limits: dict[str, Any] | None = None
    tolerances: dict[str, float] | None = None
    environment: list[dict[str, Any]] = field(default_factory=list)
    version: int = VERSION
    path: Path | None = None

    def spline(self) -> BSpline:
        """The :class:`repro.curves.bspline.BSpline` of this motion (checks the knots)."""
        n_ctrl = self.control_points.shape[0]
        sp = BSpline(self.degree, n_ctrl, self.duration)
        if sp.knots.shape != self.knots.shape or np.max(np.abs(sp.knots - self.knots)) > \
                1e-12 * self.duration:
            raise InputError("knots: repro writes clamped uniform knot vectors; this file's "
                             "knots differ")
        return sp

    @property
    def directory(self) -> Path | None:
        """The directory of the file (where a forces file is looked up), or None."""
        return None if self.path is None else Path(self.path).parent

    def complete(self, robot: Any = None) -> Trajectory:
        """Fill the version-2 records a motion built in code may lack; returns self.

        Fill the version-2 records a motion built in code may lack (base convention,
        model fingerprint and limits of ``robot`` — default ``repro.models.load(robot)`` —,
        default tolerances); returns self.
        """
        from repro.trajectory.tolerances import DEFAULTS

        if self.base is None or self.model is None or self.limits is None:
            if robot is None:
                from repro import models

                robot = models.load(self.robot)
            rec = robot_record(robot)
            self.base = self.base or rec["base"]
            self.model = self.model or rec["model"]
            self.limits = self.limits or rec["limits"]
        if self.tolerances is None:
            self.tolerances = DEFAULTS.to_dict()
        return self

    def to_json(self) -> dict[str, Any]:
        """The version-2 JSON document (a dict; :meth:`complete` fills missing records)."""
        base = self.base
        if base is None:
            raise InputError("base: unknown (a version 1 motion); set it (e.g. from the "
                             "robot model) before writing version 2")
        return {"format": FORMAT, "version": VERSION, "robot": self.robot,
                "base": {"convention": base, "coordinates": BASE_COORDINATES[base],
                         "description": BASE_DESCRIPTIONS[base]},
                "model": self.model, "limits": self.limits,
                "coordinates": list(self.coordinates), "joint_names": list(self.joint_names),
                "degree": int(self.degree), "knots": np.asarray(self.knots).tolist(),
                "control_points": np.asarray(self.control_points).tolist(),
                "duration": float(self.duration), "contact_model": dict(self.contact_model),
                "tolerances": dict(self.tolerances or {}),
                "phases": self.phases,
                "edges": None if self.edges is None else np.asarray(self.edges).tolist(),
                "environment": list(self.environment),
                "scenario": self.scenario, "method": self.method,
                "solve": _clean_solve(self.solve)}

    def save(self, directory: str | Path) -> Path:
        """Validate, then write the motion as version 2 into ``directory``.

        Validate, then write ``trajectory.npz`` and ``trajectory.json`` (version 2) into
        ``directory``; returns the JSON path (also stored in :attr:`path`).  Records a
        motion lacks are filled in the file by :meth:`complete` (the registry's robot
        model); the object itself is not changed.

        Raises:
            InputError: the motion does not satisfy the schema / consistency checks
                (nothing is written), or ``directory`` is a file.
        """
        from repro.trajectory.schema import validate

        d = Path(directory)
        if d.exists() and not d.is_dir():
            raise InputError(f"directory: {str(d)!r} is a file")
        from dataclasses import replace

        doc = json.loads(json.dumps(replace(self).complete().to_json(), default=_default))
        validate(doc)
        _check_consistency(doc)
        d.mkdir(parents=True, exist_ok=True)
        np.savez(d / "trajectory.npz", control_points=self.control_points, knots=self.knots)
        p = d / "trajectory.json"
        p.write_text(json.dumps(doc, indent=1), encoding="utf-8")
        self.path = p
        return p


def _clean_solve(solve: Any) -> dict[str, Any] | None:
    """The solve record with JSON-safe numbers (non-finite -> None), or None."""
    if not solve:
        return None
    out = {}
    for k, v in dict(solve).items():
        if isinstance(v, float | np.floating) and not math.isfinite(float(v)):
            v = None
        elif isinstance(v, np.generic):
            v = v.item()
        out[k] = v
    if "status" not in out or "success" not in out:
        raise InputError("solve: a solve record needs 'status' and 'success'")
    out["success"] = bool(out["success"])
    if "iterations" in out and out["iterations"] is not None:
        out["iterations"] = int(out["iterations"])
    return out


def _default(o: Any) -> Any:
    if isinstance(o, np.ndarray):
        return o.tolist()
    if isinstance(o, np.generic):
        return o.item()
    raise TypeError(f"not JSON serialisable: {type(o).__name__}")


# --------------------------------------------------------------------------- consistency
def check_phases(phases: Any, duration: float, where: str = "") -> None:
    """Check that phases are contiguous tables from 0 to the duration.

    Phases are tables with start, end and contacts, contiguous from 0 to the duration
    [s] (InputError naming ``phases[i].start/end`` or ``phases[-1].end``).
    """
    T = float(duration)
    tol = 1e-9 * T
    if not isinstance(phases, list) or not phases:
        raise InputError(f"{where}phases: at least one phase is needed")
    prev = 0.0
    for i, ph in enumerate(phases):
        if not isinstance(ph, dict):
            raise InputError(f"{where}phases[{i}]: expected a table")
        for k in ("start", "end", "contacts"):
            if k not in ph:
                raise InputError(f"{where}phases[{i}].{k}: missing")
        s, e = float(ph["start"]), float(ph["end"])
        if abs(s - prev) > tol or not e > s:
            raise InputError(f"{where}phases[{i}].start/end: phases must be contiguous and "
                             f"increasing from 0 s, got [{s}, {e}] after {prev}")
        prev = e
    if abs(prev - T) > tol:
        raise InputError(f"{where}phases[-1].end: the last phase must end at the duration "
                         f"{T} s, got {prev}")


def _check_consistency(d: dict[str, Any], where: str = "") -> None:
    """Checks the schema cannot express: array shapes, knots, phases, edges (InputError)."""
    nq = len(d["coordinates"])
    P = d["control_points"]
    if any(len(row) != nq for row in P):
        raise InputError(f"{where}control_points: every row needs len(coordinates) = {nq} "
                         "numbers")
    deg = int(d["degree"])
    if len(P) < deg + 1:
        raise InputError(f"{where}control_points: a degree-{deg} spline needs >= {deg + 1} "
                         f"control points, got {len(P)}")
    if len(d["knots"]) != len(P) + deg + 1:
        raise InputError(f"{where}knots: expected n_ctrl + degree + 1 = {len(P) + deg + 1} "
                         f"knots, got {len(d['knots'])}")
    if not all(math.isfinite(x) for row in P for x in row):
        raise InputError(f"{where}control_points: must be finite")
    nb = nq - len(d["joint_names"])
    if nb < 0 or list(d["coordinates"][nb:]) != list(d["joint_names"]):
        raise InputError(f"{where}coordinates: must be the base coordinates followed by "
                         "joint_names")
    base = d.get("base")
    if base is not None:
        want = BASE_COORDINATES[base["convention"]]
        if list(base["coordinates"]) != want or list(d["coordinates"][:nb]) != want:
            raise InputError(f"{where}base.coordinates: the {base['convention']!r} convention "
                             f"has base coordinates {want}, the file has "
                             f"{list(d['coordinates'][:nb])}")
    lim = d.get("limits")
    if lim is not None:
        n = len(d["joint_names"])
        for k in ("lower", "upper", "velocity", "torque"):
            if len(lim[k]) != n:
                raise InputError(f"{where}limits.{k}: expected {n} values (one per joint), "
                                 f"got {len(lim[k])}")
        if "joint_names" in lim and list(lim["joint_names"]) != list(d["joint_names"]):
            raise InputError(f"{where}limits.joint_names: differ from joint_names")
    T = float(d["duration"])
    tol = 1e-9 * T
    check_phases(d["phases"], T, where)
    e = d.get("edges")
    if e is not None:
        if any(b <= a for a, b in zip(e[:-1], e[1:], strict=True)) or \
                abs(e[0]) > tol or abs(e[-1] - T) > tol:
            raise InputError(f"{where}edges: expected strictly increasing times from 0 to "
                             f"the duration {T} s")
    check_environment(d.get("environment") or [], where)


def check_environment(obstacles: list[Any], where: str = "") -> None:
    """Checks of the obstacles the schema cannot express (InputError naming the field).

    Names unique; a box's ``rotation`` orthonormal with determinant +1 within 1e-9
    (max |RᵀR − I|); every obstacle readable by :func:`repro.dynamics.obstacles.from_dict`.
    """
    from repro.dynamics import obstacles as obs

    seen: set[str] = set()
    for i, o in enumerate(obstacles):
        at = f"{where}environment[{i}]"
        name = str(o.get("name"))
        if name in seen:
            raise InputError(f"{at}.name: {name!r} is used by an earlier obstacle")
        seen.add(name)
        if o.get("kind") == "box" and "rotation" in o:
            R = np.asarray(o["rotation"], dtype=float)
            err = float(np.max(np.abs(R.T @ R - np.eye(3))))
            if not err <= 1e-9 or np.linalg.det(R) < 0:
                raise InputError(f"{at}.rotation: not a rotation matrix (max |RᵀR − I| = "
                                 f"{err:.3g} > 1e-9, det = {np.linalg.det(R):.6g})")
        try:
            obs.from_dict(o)
        except InputError as exc:
            raise InputError(f"{at} ({name}): {exc}") from None


# --------------------------------------------------------------------------- load
def _resolve(path: str | Path) -> Path:
    p = Path(path)
    if p.is_dir():
        j = p / "trajectory.json"
        if not j.exists():
            files = sorted(x.name for x in p.iterdir())[:10]
            raise InputError(f"path: directory {str(p)!r} has no trajectory.json (files: "
                             f"{', '.join(files) or 'none'})")
        return j
    if p.suffix == ".npz":
        return p.with_suffix(".json")
    return p


def _read_npz(npz: Path) -> tuple[np.ndarray, np.ndarray]:
    try:
        with np.load(npz, allow_pickle=False) as z:
            if not hasattr(z, "files"):
                raise InputError(f"path: {npz.name} is not an npz archive")
            missing = [k for k in ("control_points", "knots") if k not in z.files]
            if missing:
                raise InputError(f"{npz.name}.{missing[0]}: missing (the archive has "
                                 f"{', '.join(z.files) or 'no arrays'})")
            return np.asarray(z["control_points"], dtype=float), np.asarray(z["knots"],
                                                                            dtype=float)
    except InputError:
        raise
    except (OSError, ValueError, zipfile.BadZipFile, EOFError) as exc:
        raise InputError(f"path: {npz.name} is not a readable npz archive "
                         f"({type(exc).__name__})") from None


def load(path: str | Path) -> Trajectory:
    """Read a trajectory from its JSON sidecar, its npz, or their directory.

    The npz arrays are used when present (and must agree with the JSON lists).

    Raises:
        InputError: missing file, not UTF-8, not JSON, wrong format/version, a field
            missing or of the wrong type (named), inconsistent arrays, a bad npz.
    """
    from repro.trajectory.schema import validate

    p = _resolve(path)
    if not p.exists():
        raise InputError(f"path: trajectory sidecar {str(p)!r} not found")
    if p.is_dir():
        raise InputError(f"path: {str(p)!r} is a directory")
    try:
        text = p.read_bytes().decode("utf-8")
    except UnicodeDecodeError as exc:
        raise InputError(f"path: {p.name} is not UTF-8 text (byte {exc.start})") from None
    except OSError as exc:
        raise InputError(f"path: cannot read {p.name} ({exc.strerror})") from None
    try:
        d = json.loads(text)
    except json.JSONDecodeError as exc:
        raise InputError(f"path: {p.name} is not valid JSON: {exc}") from None
    if not isinstance(d, dict) or d.get("format") != FORMAT:
        raise InputError(f"format: {p.name} is not a {FORMAT} file")
    if d.get("version") not in (1, 2):
        raise InputError(f"version: {p.name} has version {d.get('version')!r}; this package "
                         f"reads versions 1 and {VERSION}")
    validate(d, where="")
    _check_consistency(d)
    P = np.asarray(d["control_points"], dtype=float)
    knots = np.asarray(d["knots"], dtype=float)
    npz = p.with_suffix(".npz")
    if npz.exists():
        Pz, kz = _read_npz(npz)
        if Pz.shape != P.shape or np.max(np.abs(Pz - P)) > 1e-12 * max(1.0, np.abs(P).max()):
            raise InputError(f"control_points: {npz.name} and {p.name} disagree")
        if kz.shape != knots.shape or np.max(np.abs(kz - knots)) > 1e-12 * max(1.0, kz.max()):
            raise InputError(f"knots: {npz.name} and {p.name} disagree")
        P, knots = Pz, kz
    edges = None if d.get("edges") is None else np.asarray(d["edges"], dtype=float)
    v2 = d["version"] == 2
    solve = d.get("solve")
    return Trajectory(
        d["robot"], list(d["coordinates"]), list(d["joint_names"]), int(d["degree"]), knots,
        P, float(d["duration"]), d["phases"], d["contact_model"], edges,
        d.get("scenario", ""), d.get("method", ""), solve if solve is not None else {},
        base=d["base"]["convention"] if v2 else None,
        model=d.get("model") if v2 else None,
        limits=d.get("limits") if v2 else None,
        tolerances=d.get("tolerances") if v2 else None,
        environment=list(d.get("environment") or []), version=int(d["version"]), path=p)


# --------------------------------------------------------------------------- from a solve
def robot_record(robot: Any) -> dict[str, Any]:
    """``{"base", "model", "limits"}`` of a robot model, as written into a file."""
    from repro.models.fingerprint import fingerprint

    return {"base": getattr(robot, "base", "fixed"),
            "model": {"fingerprint": fingerprint(robot)},
            "limits": {"joint_names": [str(n) for n in robot.joint_names],
                       "lower": np.asarray(robot.lower, dtype=float).tolist(),
                       "upper": np.asarray(robot.upper, dtype=float).tolist(),
                       "velocity": np.asarray(robot.velocity_limit, dtype=float).tolist(),
                       "torque": np.asarray(robot.torque_limit, dtype=float).tolist()}}


def from_solution(prob: Any, P: np.ndarray, solve_info: dict | None = None) -> Trajectory:
    """The :class:`Trajectory` of control points ``P`` of a motion problem.

    Reads from ``prob`` (duck-typed, :mod:`repro.motion`): ``scenario`` (``physics``,
    ``constraints`` with ``forces``, ``method`` and ``drift_tolerance``, ``duration``,
    ``name``; optional ``tolerances`` table), ``robot``, ``phases`` (start, end,
    contacts), ``contacts`` (frame, point_index, targets, normal, beta, alpha, ramp),
    ``points`` (local), ``coordinate_names``, ``spline``, ``nq``, ``edges``.  The
    tolerances are the defaults overridden by the scenario's table, with the drift
    tolerance the scenario's ``constraints.drift_tolerance``.
    """
    from repro.trajectory.tolerances import Tolerances

    sc = prob.scenario
    phases = []
    for ph in prob.phases:
        cs = []
        for k in ph.contacts:
            cd = prob.contacts[k]
            cs.append({"key": k, "frame": cd.frame,
                       "points_local": [prob.points[i].local.tolist() for i in cd.point_index],
                       "targets": np.asarray(cd.targets).tolist(),
                       "normal": np.asarray(cd.normal).tolist(),
                       "beta": float(cd.beta), "alpha": float(cd.alpha),
                       "ramp": float(cd.ramp)})
        phases.append({"start": float(ph.start), "end": float(ph.end), "contacts": cs})
    cm = {k: sc.physics[k] for k in ("mu", "beta", "alpha", "fmin")}
    cm["forces"] = sc.constraints["forces"]
    tol = Tolerances.from_dict(getattr(sc, "tolerances", None) or None, "tolerances")
    tol = tol.replace(drift=float(sc.constraints["drift_tolerance"]))
    rec = robot_record(prob.robot)
    return Trajectory(prob.robot.name, list(prob.coordinate_names),
                      list(prob.robot.joint_names), prob.spline.degree,
                      np.asarray(prob.spline.knots, dtype=float).copy(),
                      np.asarray(P, dtype=float).reshape(prob.spline.n_ctrl, prob.nq).copy(),
                      float(sc.duration), phases, cm, np.asarray(prob.edges).copy(), sc.name,
                      sc.constraints["method"], dict(solve_info or {}) or None,
                      base=rec["base"], model=rec["model"], limits=rec["limits"],
                      tolerances=tol.to_dict())
