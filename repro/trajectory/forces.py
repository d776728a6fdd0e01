"""The optimiser's contact forces of a ``qp_forces`` motion and their file.

The optimiser's contact forces of a ``qp_forces`` motion: the force polynomials and
their file ``forces.json`` (next to ``trajectory.json``, named in its
``contact_model.forces_file``).

With ``constraints.forces = "qp_forces"`` the NLP gives every contact point a polynomial
force per interval of the constraint grid (Bernstein coefficients of its local
components (F_t, F_n) [N], of the Taylor order n of the torque evaluator).  The file
(UTF-8 JSON, format ``repro-forces`` version 1)::

    {"format": "repro-forces", "version": 1, "robot": "hrp2_2d",
     "edges": [...],                     # interval edges [s] (the trajectory's)
     "order": 4,                         # polynomial degree n
     "basis": "bernstein",               # on each interval [e_i, e_i+1]
     "points": [{"contact_frame": "sole", "frame": "...", "local": [x, y, z]}, ...],
     "active": [[true, false, ...], ...],            # (N, n_points)
     "coefficients": [[[[F_t, F_n], ...], ...], ...]}  # (N, n + 1, n_points, 2) [N]

F_p(t) = Σ_j c[i, j, p] C(n, j) s^j (1 − s)^(n − j), s = (t − e_i)/(e_{i+1} − e_i), local
components in the contact frame (t, n) of the point (the trajectory's surface normal;
planar robots).  The forces that balance the motion exactly and their verification are
in :mod:`repro.verification.forces`; a solve's polynomials are written by
:func:`repro.motion.qp_forces.from_solution` (every contact point of the robot, zeros and
inactive where no contact of the scenario is).
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from repro.bounds import bernstein
from repro.errors import InputError

__all__ = ["FORMAT", "VERSION", "ForcePolynomials", "load"]

FORMAT = "repro-forces"
VERSION = 1


# --------------------------------------------------------------------------- the polynomials
@dataclass
class ForcePolynomials:
    """Piecewise-polynomial local contact forces of a motion (see the module docstring).

    Attributes:
        robot: model name; edges: (N + 1,) interval edges [s]; order: degree n.
        coefficients: (N, n + 1, n_points, 2) Bernstein coefficients of (F_t, F_n) [N].
        active: (N, n_points) bool, the points in contact on each interval.
        points: per robot contact point: contact frame, Pinocchio frame, local point [m].
    """

    robot: str
    edges: np.ndarray
    order: int
    coefficients: np.ndarray
    active: np.ndarray
    points: list[dict[str, Any]]

    def __post_init__(self):
        self.edges = np.asarray(self.edges, dtype=float)
        self.coefficients = np.asarray(self.coefficients, dtype=float)
        self.active = np.asarray(self.active, dtype=bool)
        N = self.edges.size - 1
        shape = (N, self.order + 1, len(self.points), 2)
        if self.coefficients.shape != shape:
            raise InputError(f"coefficients: expected shape {shape}, got "
                             f"{self.coefficients.shape}")
        if self.active.shape != (N, len(self.points)):
            raise InputError(f"active: expected shape {(N, len(self.points))}")
        if np.any(np.diff(self.edges) <= 0):
            raise InputError("edges: must increase strictly")

    @property
    def n_intervals(self) -> int:
        """Number of intervals N."""
        return self.edges.size - 1

    @property
    def n_points(self) -> int:
        """Number of contact points."""
        return len(self.points)

    def taylor(self) -> np.ndarray:
        """Power coefficients of the force polynomials in the local time.

        (N, n + 1, n_points, 2) power coefficients in the local time τ = t − e_i [s]
        (Eq. 3: a = p @ B) [N/s^k].
        """
        h = np.diff(self.edges)
        B = bernstein.bernstein_matrix(self.order, h)  # (N, n+1, n+1): a_k = Σ_j p_j B[j, k]
        return np.einsum("ijk,ijpc->ikpc", B, self.coefficients)

    def interval_of(self, t: np.ndarray) -> np.ndarray:
        """Interval index of times t [s] (the right one at an edge, the last at the end)."""
        return np.clip(np.searchsorted(self.edges, np.asarray(t, dtype=float), side="right")
                       - 1, 0, self.n_intervals - 1)

    def __call__(self, t: np.ndarray, intervals: np.ndarray | None = None) -> np.ndarray:
        """Forces (m, n_points, 2) [N] at times t [s].

        On the given intervals (default:
        :meth:`interval_of`; at a switch pass the left interval for the left side).
        """
        t = np.atleast_1d(np.asarray(t, dtype=float))
        i = self.interval_of(t) if intervals is None else np.asarray(intervals, dtype=int)
        h = np.diff(self.edges)[i]
        s = np.clip((t - self.edges[i]) / h, 0.0, 1.0)
        n = self.order
        j = np.arange(n + 1)
        binom = np.array([math.comb(n, k) for k in j], dtype=float)
        basis = binom * s[:, None] ** j * (1.0 - s[:, None]) ** (n - j)  # (m, n+1)
        return np.einsum("mj,mjpc->mpc", basis, self.coefficients[i])

    def to_json(self) -> dict[str, Any]:
        """The ``repro-forces`` JSON document (a dict)."""
        return {"format": FORMAT, "version": VERSION, "robot": self.robot,
                "edges": self.edges.tolist(), "order": int(self.order), "basis": "bernstein",
                "points": self.points, "active": self.active.tolist(),
                "coefficients": self.coefficients.tolist()}

    def save(self, directory: str | Path) -> Path:
        """Write ``forces.json`` into ``directory``; returns its path."""
        d = Path(directory)
        d.mkdir(parents=True, exist_ok=True)
        p = d / "forces.json"
        p.write_text(json.dumps(self.to_json()))
        return p


def load(path: str | Path) -> ForcePolynomials:
    """Read a forces file (or ``forces.json`` in a directory).

    Raises:
        InputError: missing file, wrong format or version, inconsistent arrays.
    """
    p = Path(path)
    if p.is_dir():
        p = p / "forces.json"
    if not p.exists():
        raise InputError(f"path: forces file {str(p)!r} not found")
    try:
        d = json.loads(p.read_bytes().decode("utf-8"))
    except UnicodeDecodeError:
        raise InputError(f"path: {p.name} is not UTF-8 text") from None
    except json.JSONDecodeError as exc:
        raise InputError(f"path: {p.name} is not valid JSON: {exc}") from None
    if not isinstance(d, dict) or d.get("format") != FORMAT or d.get("version") != VERSION:
        raise InputError(f"path: {p.name} is not a {FORMAT} v{VERSION} file")
    if d.get("basis") != "bernstein":
        raise InputError(f"basis: {p.name}: {d.get('basis')!r}, expected 'bernstein'")
    for k in ("robot", "edges", "order", "coefficients", "active", "points"):
        if k not in d:
            raise InputError(f"{k}: missing in {p.name}")
    try:
        return ForcePolynomials(str(d["robot"]), d["edges"], int(d["order"]),
                                d["coefficients"], d["active"], d["points"])
    except (TypeError, ValueError) as exc:
        if isinstance(exc, InputError):
            raise
        raise InputError(f"coefficients: {p.name} has malformed arrays ({exc})") from None
