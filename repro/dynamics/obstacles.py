"""Obstacles of the world and the signed distances of robot spheres to them.

Obstacles of the world — planes, spheres and boxes — and the signed distances of a
robot's collision spheres to them.

Geometry (world frame, [m]):

* :class:`Plane` (point p, unit normal n): the solid side is n·(x − p) <= 0;
* :class:`Sphere` (centre c_o, radius r_o);
* :class:`Box` (centre c_B, edge lengths s, rotation R whose columns are the box axes):
  the convex set |R_aᵀ (x − c_B)| <= s_a / 2 (a = x, y, z).  Its faces are named
  ``+x -x +y -y +z -z`` in the box's own axes (``top`` = ``+z``, ``bottom`` = ``-z``);
  face f has the outward unit normal n_f = ±R_a and the offset o_f = n_f·c_B + s_a / 2.

Signed distance of a collision sphere (centre c, radius r), positive when clear [m]:

* plane: n·(c − p) − r — exact and smooth;
* sphere: ‖c − c_o‖ − r − r_o — exact, smooth wherever c ≠ c_o;
* box: d_B(c) − r with d_B the Euclidean signed distance to the box
  (:func:`signed_distance`, exact on floats) — continuous but **not smooth** (its
  gradient jumps between the regions of the faces, edges and corners and inside).  The
  smooth substitute used by the motion rows is the distance to a *supporting plane*

      g_n(c) = n·c − h_B(n) − r,   h_B(n) = n·c_B + Σ_a (s_a / 2) |n·R_a|,

  linear in c, for a fixed unit direction n (:meth:`Box.halfspaces`: the 6 face
  normals, the 12 edge bisectors, the 8 corner diagonals).  As the box lies in every
  supporting half-space {x : n·x <= h_B(n)}, d_B(c) >= n·c − h_B(n): a sphere on the
  free side of any one supporting plane is clear of the box by at least g_n
  (conservative).  The best face equals d_B − r inside the box and wherever the nearest
  box point lies inside a face; near an edge the best bisector is within a factor
  cos 22.5° of it (faces alone would prove nothing there: a sphere clear of an edge by
  4 cm can have every face row negative, measured on the flexing table).  Which plane
  separates a sphere from a box on an interval is chosen by the motion's exchange
  rounds (:mod:`repro.dynamics.environment`).

A planar robot moves in the world x-z plane (y = 0): its obstacles are given in (x, z)
coordinates (:func:`from_planar`): planes and spheres (discs) with y = 0, boxes rotated
about y only and :data:`PLANAR_WIDTH` wide across the plane (a drawing width: the faces
±y never separate a sphere in y = 0 and are left out, ``faces(planar=True)``).

Every function here runs on floats; :func:`face_rows` on generic scalars (numpy jets,
CasADi jets, interval jets: the obstacle rows of the motion and of a certificate).
Obstacles are written into the trajectory file as plain dicts (:meth:`to_dict`; read
back with :func:`from_dict`): ``{"kind": "plane", "name", "point", "normal", "margin",
"frames"}``, ``{"kind": "sphere", ..., "center", "radius"}``, ``{"kind": "box", ...,
"center", "size", "rotation"}`` (rotation: three rows).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from repro.errors import InputError, NotFoundError

#: Kinds of obstacle.
KINDS = ("plane", "sphere", "box")
#: Face names of a box (outward normal along ± its own axes) and their aliases.
FACES = ("+x", "-x", "+y", "-y", "+z", "-z")
FACE_ALIASES = {"top": "+z", "bottom": "-z"}
#: Width across the plane of motion of a planar robot's boxes [m] (drawing only).
PLANAR_WIDTH = 1.0

_I3 = ((1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0))


def _vec3(v: Any, what: str) -> tuple[float, float, float]:
    a = np.asarray(v, dtype=float).ravel()
    if a.shape != (3,) or not np.all(np.isfinite(a)):
        raise InputError(f"{what}: expected 3 finite numbers, got {v!r}")
    return (float(a[0]), float(a[1]), float(a[2]))


@dataclass(frozen=True)
class Face:
    """A flat face of an obstacle.

    A flat face: outward unit normal ``normal`` (3,), offset n·x = ``offset`` [m] on it,
    centre (3,) [m], in-plane unit axes ``axes`` (2, 3) and half extents ``half`` (2,) [m]
    along them (inf: unbounded, a plane).
    """

    obstacle: str
    name: str
    normal: tuple[float, float, float]
    offset: float
    center: tuple[float, float, float]
    axes: tuple[tuple[float, float, float], tuple[float, float, float]]
    half: tuple[float, float]

    @property
    def label(self) -> str:
        """``obstacle.face`` (``obstacle`` for a plane)."""
        return f"{self.obstacle}.{self.name}" if self.name else self.obstacle

    def outside(self, points: np.ndarray) -> np.ndarray:
        """Distance of points from the face [m].

        Distance [m] of each point (k, 3) from the face: off its plane, or beyond its
        edges within the plane (0 on the face).
        """
        p = np.atleast_2d(np.asarray(points, dtype=float))
        n = np.asarray(self.normal)
        off = np.abs(p @ n - self.offset)
        loc = (p - np.asarray(self.center)) @ np.asarray(self.axes).T  # (k, 2)
        beyond = np.maximum(np.abs(loc) - np.asarray(self.half), 0.0)
        return np.sqrt(off ** 2 + np.sum(beyond ** 2, axis=1))


@dataclass(frozen=True)
class _Obstacle:
    """Common fields of the obstacles.

    Common fields: ``name``; ``margin`` [m] (rows d >= margin); ``frames``: the robot
    collision-sphere frames kept away from it (None: the default rule of
    :func:`repro.dynamics.environment.default_frames`).
    """

    name: str
    margin: float = 0.0
    frames: tuple[str, ...] | None = None

    kind = ""

    def _common(self) -> dict[str, Any]:
        d: dict[str, Any] = {"kind": self.kind, "name": self.name, "margin": float(self.margin)}
        if self.frames is not None:
            d["frames"] = list(self.frames)
        return d

    def faces(self, planar: bool = False) -> list[Face]:  # pragma: no cover - abstract
        """The flat faces whose half-spaces contain the obstacle."""
        raise NotImplementedError

    def face(self, name: str, planar: bool = False) -> Face:
        """A face by name (box: ``+x`` ... ``-z``, ``top``, ``bottom``; plane: ``""``).

        Raises:
            NotFoundError: no such face (the message lists the faces).
        """
        key = FACE_ALIASES.get(name, name)
        fs = {f.name: f for f in self.faces(planar)}
        if key not in fs:
            raise NotFoundError(f"face of {self.kind} {self.name!r}", name,
                                [f.name or "(the plane itself)" for f in fs.values()])
        return fs[key]


@dataclass(frozen=True)
class Plane(_Obstacle):
    """The plane through ``point`` (3,) [m] with unit ``normal`` (3,) towards the free side."""

    point: tuple[float, float, float] = (0.0, 0.0, 0.0)
    normal: tuple[float, float, float] = (0.0, 0.0, 1.0)

    kind = "plane"

    def __post_init__(self):
        n = np.asarray(_vec3(self.normal, f"{self.name}.normal"))
        if np.linalg.norm(n) == 0:
            raise InputError(f"{self.name}.normal: must be non-zero")
        nn = float(np.linalg.norm(n))
        if abs(nn - 1.0) > 1e-14:  # (idempotent: a file's unit normal reads back as is)
            n = n / nn
        object.__setattr__(self, "normal", tuple(float(x) for x in n))
        object.__setattr__(self, "point", _vec3(self.point, f"{self.name}.point"))

    def faces(self, planar: bool = False) -> list[Face]:
        """The face of the plane itself (unbounded)."""
        n = np.asarray(self.normal)
        u = np.cross(n, [0.0, 1.0, 0.0] if abs(n[1]) < 0.9 else [1.0, 0.0, 0.0])
        u /= np.linalg.norm(u)
        v = np.cross(n, u)
        return [Face(self.name, "", self.normal, float(n @ np.asarray(self.point)), self.point,
                     (tuple(u), tuple(v)), (math.inf, math.inf))]

    def to_dict(self) -> dict[str, Any]:
        """The file dict (:func:`from_dict` reads it back)."""
        return {**self._common(), "point": list(self.point), "normal": list(self.normal)}

    def halfspaces(self, planar: bool = False) -> list[tuple[str, tuple, float]]:
        """The plane's own half-space ``[("", n, n·p)]`` (the solid side n·x <= n·p)."""
        return [("", self.normal, float(np.dot(self.normal, self.point)))]


@dataclass(frozen=True)
class Sphere(_Obstacle):
    """A ball of ``center`` (3,) [m] and ``radius`` [m]."""

    center: tuple[float, float, float] = (0.0, 0.0, 0.0)
    radius: float = 0.0

    kind = "sphere"

    def __post_init__(self):
        object.__setattr__(self, "center", _vec3(self.center, f"{self.name}.center"))
        if not (math.isfinite(self.radius) and self.radius > 0):
            raise InputError(f"{self.name}.radius: must be > 0, got {self.radius!r}")

    def faces(self, planar: bool = False) -> list[Face]:
        """None: a sphere has no flat face."""
        return []

    def to_dict(self) -> dict[str, Any]:
        """The file dict (:func:`from_dict` reads it back)."""
        return {**self._common(), "center": list(self.center), "radius": float(self.radius)}


@dataclass(frozen=True)
class Box(_Obstacle):
    """A box of given centre, edge lengths and rotation.

    A box of ``center`` (3,) [m], edge lengths ``size`` (3,) [m] along the columns of
    ``rotation`` (3, 3, rows given).
    """

    center: tuple[float, float, float] = (0.0, 0.0, 0.0)
    size: tuple[float, float, float] = (1.0, 1.0, 1.0)
    rotation: tuple[tuple[float, float, float], ...] = _I3

    kind = "box"

    def __post_init__(self):
        object.__setattr__(self, "center", _vec3(self.center, f"{self.name}.center"))
        s = _vec3(self.size, f"{self.name}.size")
        if min(s) <= 0:
            raise InputError(f"{self.name}.size: every edge length must be > 0, got {s}")
        object.__setattr__(self, "size", s)
        R = np.asarray(self.rotation, dtype=float)
        if R.shape != (3, 3) or not np.all(np.isfinite(R)) or \
                np.max(np.abs(R.T @ R - np.eye(3))) > 1e-9 or np.linalg.det(R) < 0:
            raise InputError(f"{self.name}.rotation: expected a rotation matrix (3 rows)")
        object.__setattr__(self, "rotation", tuple(tuple(float(x) for x in r) for r in R))

    @property
    def R(self) -> np.ndarray:
        """(3, 3) rotation, columns the box axes."""
        return np.asarray(self.rotation, dtype=float)

    def faces(self, planar: bool = False) -> list[Face]:
        """The six faces (four without ±y for a planar robot)."""
        R, c, s = self.R, np.asarray(self.center), np.asarray(self.size)
        out = []
        for a, ax in enumerate("xyz"):
            if planar and ax == "y":
                continue
            others = [b for b in range(3) if b != a]
            for sign, lab in ((1.0, "+"), (-1.0, "-")):
                n = sign * R[:, a]
                fc = c + 0.5 * s[a] * n
                out.append(Face(self.name, f"{lab}{ax}", tuple(float(x) for x in n),
                                float(n @ c + 0.5 * s[a]), tuple(float(x) for x in fc),
                                tuple(tuple(float(x) for x in R[:, b]) for b in others),
                                tuple(0.5 * float(s[b]) for b in others)))
        return out

    def to_dict(self) -> dict[str, Any]:
        """The file dict (:func:`from_dict` reads it back)."""
        return {**self._common(), "center": list(self.center), "size": list(self.size),
                "rotation": [list(r) for r in self.rotation]}

    def halfspaces(self, planar: bool = False) -> list[tuple[str, tuple, float]]:
        """The supporting half-spaces {x : n·x <= h_B(n)} of the separating rows.

        ``(name, n, h_B(n))`` for the 6 faces (n = ±R_a, in :meth:`faces` order), the 12
        edge bisectors (n = (±R_a ± R_b) / √2, named like ``+x+z``) and the 8 corner
        diagonals (n = (±R_x ± R_y ± R_z) / √3); a planar robot's: the 4 faces and the 4
        edges of the x-z section.  h_B(n) = n·c_B + Σ_a (s_a / 2) |n·R_a| is the box's
        support function: every such plane supports the box, so n·c − h_B(n) is a lower
        bound of its Euclidean distance, exact for the best face in a face region, within
        a factor cos 22.5° = 0.92 of it in an edge region for the best bisector.
        """
        R, c, h = self.R, np.asarray(self.center), 0.5 * np.asarray(self.size)
        axes = [0, 2] if planar else [0, 1, 2]
        out = []
        for k in (1, 2) if planar else (1, 2, 3):
            for sub in _combinations(axes, k):
                for signs in _sign_patterns(k):
                    n = sum(sg * R[:, a] for sg, a in zip(signs, sub, strict=True)) / math.sqrt(k)
                    name = "".join(f"{'+' if sg > 0 else '-'}{'xyz'[a]}"
                                   for sg, a in zip(signs, sub, strict=True))
                    off = float(n @ c + np.sum(h * np.abs(R.T @ n)))
                    out.append((name, tuple(float(x) for x in n), off))
        return out


Obstacle = Plane | Sphere | Box


def _combinations(axes: list[int], k: int) -> list[tuple[int, ...]]:
    from itertools import combinations

    return list(combinations(axes, k))


def _sign_patterns(k: int) -> list[tuple[float, ...]]:
    from itertools import product

    return list(product((1.0, -1.0), repeat=k))


def rotation_rpy(rpy: Sequence[float]) -> np.ndarray:
    """Rotation matrix of roll, pitch, yaw.

    R = Rz(yaw) Ry(pitch) Rx(roll) of ``rpy = (roll, pitch, yaw)`` [rad] (the URDF
    convention).
    """
    r, p, y = (float(x) for x in rpy)
    cr, sr, cp, sp, cy, sy = (math.cos(r), math.sin(r), math.cos(p), math.sin(p),
                              math.cos(y), math.sin(y))
    Rx = np.array([[1, 0, 0], [0, cr, -sr], [0, sr, cr]])
    Ry = np.array([[cp, 0, sp], [0, 1, 0], [-sp, 0, cp]])
    Rz = np.array([[cy, -sy, 0], [sy, cy, 0], [0, 0, 1]])
    return Rz @ Ry @ Rx


def from_dict(d: dict[str, Any]) -> Obstacle:
    """An obstacle from its file dict (:meth:`to_dict` layout).

    Raises:
        InputError: unknown kind, missing or malformed field (named).
    """
    if not isinstance(d, dict):
        raise InputError(f"obstacle: expected a dict, got {type(d).__name__}")
    kind, name = d.get("kind"), d.get("name")
    if kind not in KINDS:
        raise InputError(f"obstacle {name!r}.kind: {kind!r}; expected one of {', '.join(KINDS)}")
    need = {"plane": ("point", "normal"), "sphere": ("center", "radius"),
            "box": ("center", "size")}[kind]
    for k in ("name", *need):
        if k not in d:
            raise InputError(f"obstacle {name!r}.{k}: missing")
    fr = d.get("frames")
    common = {"name": str(name), "margin": float(d.get("margin", 0.0)),
              "frames": None if fr is None else tuple(str(f) for f in fr)}
    if kind == "plane":
        return Plane(**common, point=d["point"], normal=d["normal"])
    if kind == "sphere":
        return Sphere(**common, center=d["center"], radius=float(d["radius"]))
    return Box(**common, center=d["center"], size=d["size"],
               rotation=d.get("rotation", _I3))


def from_planar(kind: str, name: str, margin: float = 0.0, frames=None, *,
                point=None, normal=None, center=None, radius=None, size=None,
                pitch: float = 0.0) -> Obstacle:
    """An obstacle of a planar robot.

    An obstacle of a planar robot from (x, z) coordinates [m] (module docstring):
    ``point``, ``normal``, ``center`` (2,), ``size`` (2,) = (length along x, height along
    z), ``pitch`` [rad] the rotation of a box about y.
    """
    def lift(v, what):
        a = np.asarray(v, dtype=float).ravel()
        if a.shape != (2,):
            raise InputError(f"{name}.{what}: a planar robot's obstacle takes (x, z), got {v!r}")
        return (float(a[0]), 0.0, float(a[1]))

    common = {"name": name, "margin": margin, "frames": frames}
    if kind == "plane":
        return Plane(**common, point=lift(point, "point"), normal=lift(normal, "normal"))
    if kind == "sphere":
        return Sphere(**common, center=lift(center, "center"), radius=float(radius))
    if kind == "box":
        sx, _, sz = lift(size, "size")
        return Box(**common, center=lift(center, "center"), size=(sx, PLANAR_WIDTH, sz),
                   rotation=tuple(map(tuple, rotation_rpy((0.0, pitch, 0.0)))))
    raise NotFoundError("obstacle kind", kind, KINDS)


# --------------------------------------------------------------------------- distances
def signed_distance(ob: Obstacle, C: Any, radius: Any) -> np.ndarray:
    """Exact signed distances of spheres to an obstacle [m].

    Exact signed distance [m] of spheres (centres C (..., 3) [m], radii (...) [m]) to
    an obstacle, positive when clear; floats only (a box's is not smooth).

    Box: ‖max(|x_loc| − s/2, 0)‖ outside, max_a(|x_loc,a| − s_a/2) (minus the depth)
    inside, with x_loc = Rᵀ(c − c_B); minus the radius.
    """
    C = np.asarray(C, dtype=float)
    r = np.asarray(radius, dtype=float)
    if isinstance(ob, Plane):
        return (C - np.asarray(ob.point)) @ np.asarray(ob.normal) - r
    if isinstance(ob, Sphere):
        return np.linalg.norm(C - np.asarray(ob.center), axis=-1) - ob.radius - r
    if isinstance(ob, Box):
        loc = (C - np.asarray(ob.center)) @ ob.R  # (..., 3) = Rᵀ (c - c_B)
        e = np.abs(loc) - 0.5 * np.asarray(ob.size)
        out = np.linalg.norm(np.maximum(e, 0.0), axis=-1)
        inside = np.minimum(np.max(e, axis=-1), 0.0)
        return out + inside - r
    raise InputError(f"obstacle: expected a Plane, Sphere or Box, got {type(ob).__name__}")


def face_rows(ob: Obstacle, C: Any, radius: Any, planar: bool = False) -> list[Any]:
    """The smooth rows of a sphere against an obstacle.

    The smooth rows of a sphere against an obstacle, generic scalars (module
    docstring): plane ``[n·(c − p) − r]``, sphere ``[‖c − c_o‖ − r − r_o]``, box the face
    distances ``[n_f·c − o_f − r for f in faces(planar)]`` [m].

    Args:
        ob: the obstacle.
        C: (..., 3) sphere centres (floats or a jet).
        radius: sphere radius [m] (a float, or (...,) floats).
        planar: leave out a box's ±y faces (a planar robot).

    Returns:
        One (...) entry per row (floats or jets like C).
    """
    from repro.scalars import taylor

    x, y, z = C[..., 0], C[..., 1], C[..., 2]
    if isinstance(ob, Sphere):
        diff = C - np.asarray(ob.center)
        nrm = taylor.norm(diff, axis=-1) if taylor.is_jet(diff) else \
            np.linalg.norm(diff, axis=-1)
        return [nrm - (ob.radius + radius)]
    out = []
    for _, n, off in ob.halfspaces(planar):
        acc = None
        for comp, nv in ((x, n[0]), (y, n[1]), (z, n[2])):
            if nv != 0.0:
                acc = comp * nv if acc is None else acc + comp * nv
        out.append(acc - (off + radius))
    return out


def n_rows(ob: Obstacle, planar: bool = False) -> int:
    """Number of :func:`face_rows` of one sphere against ``ob``."""
    return 1 if isinstance(ob, Sphere) else len(ob.halfspaces(planar))


@dataclass(frozen=True)
class Surfaces:
    """Every flat contact surface of a list of obstacles: label -> :class:`Face`."""

    faces: dict[str, Face] = field(default_factory=dict)

    @classmethod
    def of(cls, obstacles: Sequence[Obstacle], planar: bool = False) -> Surfaces:
        """Every face of ``obstacles`` by label (boxes also under ``top``, ``bottom``)."""
        out = {}
        for ob in obstacles:
            for f in ob.faces(planar):
                out[f.label] = f
                if isinstance(ob, Box):
                    for alias, key in FACE_ALIASES.items():
                        if key == f.name:
                            out[f"{ob.name}.{alias}"] = f
        return cls(out)

    def get(self, label: str) -> Face:
        """A face by ``obstacle.face`` label (``obstacle`` for a plane).

        Raises:
            NotFoundError: listing the surfaces that exist.
        """
        if label not in self.faces:
            raise NotFoundError("contact surface", label, sorted(self.faces))
        return self.faces[label]


__all__ = ["FACES", "FACE_ALIASES", "KINDS", "PLANAR_WIDTH", "Box", "Face", "Obstacle", "Plane",
           "Sphere", "Surfaces", "face_rows", "from_dict", "from_planar", "n_rows",
           "rotation_rpy", "signed_distance"]
