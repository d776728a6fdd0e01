"""The trajectory file: a motion anyone can re-verify without the optimiser.

A saved motion is two files side by side (format version 1):

``trajectory.npz`` (numpy, no pickle):
    ``control_points`` (n_ctrl, nq) [m, rad]: B-spline control points of every
    coordinate of q, base first; ``knots`` (n_ctrl + degree + 1,) [s]: the
    clamped knot vector.

``trajectory.json`` (the sidecar, UTF-8 JSON, self-contained: it repeats the
arrays as lists so that any language can read the motion from it alone)::

    {"format": "repro-trajectory", "version": 1,
     "robot": "hrp2_2d", "coordinates": ["x", "z", "pitch", "hip", ...],
     "joint_names": [...], "degree": 3, "knots": [...], "control_points": [[...]],
     "duration": 3.0,
     "contact_model": {"mu": 0.3, "beta": 1.0, "alpha": 1.0, "fmin": 1.0,
                       "forces": "closed_form"},
     "phases": [{"start": 0.0, "end": 1.0,
                 "contacts": [{"key": "feet", "frame": "sole",
                               "points_local": [[x, y, z], ...],   # in the frame [m]
                               "targets": [[x, y, z], ...],        # world [m]
                               "normal": [nx, ny, nz], "beta": 1.0, "alpha": 1.0,
                               "ramp": 0.0}]}, ...],    # ramp: repro.motion.weights
     "edges": [...],          # interval edges of the constraints [s]
     "scenario": "...", "method": "...", "solve": {...}}   # provenance (free form)

q(t) = Σ_c P[c] B_c(t) with the B-spline basis of ``degree`` on ``knots``
(e.g. ``scipy.interpolate.BSpline(knots, control_points, degree)``);
velocities and accelerations are its derivatives.  The contact forces of a
phase are the closed form of Eq. 9 (weights β, α) at the target points with
the wrench D2 of the motion.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from repro.curves.bspline import BSpline
from repro.errors import InputError

FORMAT = "repro-trajectory"
VERSION = 1


@dataclass
class Trajectory:
    """A motion (see the module docstring for the meaning of every field)."""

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
    solve: dict[str, Any] = field(default_factory=dict)

    def spline(self) -> BSpline:
        """The :class:`repro.curves.bspline.BSpline` of this motion (checks the knots)."""
        n_ctrl = self.control_points.shape[0]
        sp = BSpline(self.degree, n_ctrl, self.duration)
        if sp.knots.shape != self.knots.shape or np.max(np.abs(sp.knots - self.knots)) > \
                1e-12 * self.duration:
            raise InputError("knots: repro.motion writes clamped uniform knot vectors; "
                             "this file's knots differ")
        return sp

    def to_json(self) -> dict[str, Any]:
        return {"format": FORMAT, "version": VERSION, "robot": self.robot,
                "coordinates": list(self.coordinates), "joint_names": list(self.joint_names),
                "degree": int(self.degree), "knots": self.knots.tolist(),
                "control_points": self.control_points.tolist(),
                "duration": float(self.duration), "contact_model": dict(self.contact_model),
                "phases": self.phases,
                "edges": None if self.edges is None else np.asarray(self.edges).tolist(),
                "scenario": self.scenario, "method": self.method, "solve": self.solve}

    def save(self, directory: str | Path) -> Path:
        """Write ``trajectory.npz`` and ``trajectory.json`` into ``directory``; returns
        the JSON path."""
        d = Path(directory)
        d.mkdir(parents=True, exist_ok=True)
        np.savez(d / "trajectory.npz", control_points=self.control_points, knots=self.knots)
        p = d / "trajectory.json"
        p.write_text(json.dumps(self.to_json(), indent=1, default=_default))
        return p


def _default(o: Any) -> Any:
    if isinstance(o, np.ndarray):
        return o.tolist()
    if isinstance(o, np.generic):
        return o.item()
    raise TypeError(f"not JSON serialisable: {type(o).__name__}")


def load(path: str | Path) -> Trajectory:
    """Read a trajectory from its JSON sidecar, its npz, or their directory.

    The npz arrays are used when present (and must agree with the JSON lists).

    Raises:
        InputError: missing file, wrong format/version, inconsistent arrays.
    """
    p = Path(path)
    if p.is_dir():
        p = p / "trajectory.json"
    if p.suffix == ".npz":
        p = p.with_suffix(".json")
    if not p.exists():
        raise InputError(f"path: trajectory sidecar {str(p)!r} not found")
    try:
        d = json.loads(p.read_text())
    except json.JSONDecodeError as exc:
        raise InputError(f"path: {p.name} is not valid JSON: {exc}") from None
    if d.get("format") != FORMAT or d.get("version") != VERSION:
        raise InputError(f"path: {p.name} is not a {FORMAT} v{VERSION} file")
    for k in ("robot", "coordinates", "joint_names", "degree", "knots", "control_points",
              "duration", "phases", "contact_model"):
        if k not in d:
            raise InputError(f"path: {p.name} lacks the field {k!r}")
    P = np.asarray(d["control_points"], dtype=float)
    knots = np.asarray(d["knots"], dtype=float)
    npz = p.with_suffix(".npz")
    if npz.exists():
        with np.load(npz, allow_pickle=False) as z:
            Pz, kz = np.asarray(z["control_points"]), np.asarray(z["knots"])
        if Pz.shape != P.shape or np.max(np.abs(Pz - P)) > 1e-12 * max(1.0, np.abs(P).max()):
            raise InputError(f"path: {npz.name} and {p.name} disagree on the control points")
        P, knots = Pz, kz
    if P.ndim != 2 or P.shape[1] != len(d["coordinates"]):
        raise InputError("control_points: expected shape (n_ctrl, len(coordinates))")
    edges = None if d.get("edges") is None else np.asarray(d["edges"], dtype=float)
    return Trajectory(d["robot"], list(d["coordinates"]), list(d["joint_names"]),
                      int(d["degree"]), knots, P, float(d["duration"]), d["phases"],
                      d["contact_model"], edges, d.get("scenario", ""), d.get("method", ""),
                      d.get("solve", {}))


def from_solution(prob, P: np.ndarray, solve_info: dict | None = None) -> Trajectory:
    """The :class:`Trajectory` of control points ``P`` of a problem."""
    sc = prob.scenario
    phases = []
    for ph in prob.phases:
        cs = []
        for k in ph.contacts:
            cd = prob.contacts[k]
            cs.append({"key": k, "frame": cd.frame,
                       "points_local": [prob.points[i].local.tolist() for i in cd.point_index],
                       "targets": cd.targets.tolist(), "normal": cd.normal.tolist(),
                       "beta": float(cd.beta), "alpha": float(cd.alpha),
                       "ramp": float(cd.ramp)})
        phases.append({"start": float(ph.start), "end": float(ph.end), "contacts": cs})
    cm = {k: sc.physics[k] for k in ("mu", "beta", "alpha", "fmin")}
    cm["forces"] = sc.constraints["forces"]
    return Trajectory(prob.robot.name, prob.coordinate_names, list(prob.robot.joint_names),
                      prob.spline.degree, np.asarray(prob.spline.knots, dtype=float).copy(),
                      np.asarray(P, dtype=float).reshape(prob.spline.n_ctrl, prob.nq).copy(),
                      float(sc.duration), phases, cm, prob.edges.copy(), sc.name,
                      sc.constraints["method"], dict(solve_info or {}))


__all__ = ["FORMAT", "VERSION", "Trajectory", "from_solution", "load"]
