"""A renderer-independent 3D scene: nodes carrying shapes, posed at every frame.

The HTML page (:mod:`repro.viz.html`, meshcat/three.js) and the raster images (GIF,
Fig. 1; :mod:`repro.viz.raster`) draw the same :class:`Scene`.  A :class:`Node` has
shapes with constant placements in the node frame and, per frame, a world pose, a
scale along the node's axes (applied first: world = pose · diag(scale) · local) and a
visibility.  Shapes use z as their axis (capsules, cylinders, cones); every shape can
give its triangles (:meth:`Shape.triangles`), which is what the raster renderer draws
and what meshes are sent as.

Units: metres; colours are RGB in [0, 1].
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from repro.errors import InputError

Color = tuple[float, float, float]


def _ring(n: int) -> tuple[np.ndarray, np.ndarray]:
    a = np.linspace(0.0, 2 * np.pi, n, endpoint=False)
    return np.cos(a), np.sin(a)


def _surface_of_revolution(profile: np.ndarray, n: int) -> tuple[np.ndarray, np.ndarray]:
    """Triangles of the surface swept by a (m, 2) profile (radius, z) about z.

    From the first to the last profile point; points of radius 0 are poles.
    Outward normals for a profile going up (counter-clockwise seen from outside).
    """
    c, s = _ring(n)
    V, F = [], []
    rows = []
    for r, z in profile:
        if r <= 1e-12:
            rows.append([len(V)])
            V.append([0.0, 0.0, z])
        else:
            rows.append(list(range(len(V), len(V) + n)))
            V.extend(np.column_stack([r * c, r * s, np.full(n, z)]).tolist())
    for lo, hi in zip(rows[:-1], rows[1:], strict=True):
        for k in range(n):
            k1 = (k + 1) % n
            if len(lo) == 1 and len(hi) == 1:
                continue
            if len(lo) == 1:
                F.append([lo[0], hi[k], hi[k1]])
            elif len(hi) == 1:
                F.append([lo[k], hi[0], lo[k1]])
            else:
                F.append([lo[k], hi[k], hi[k1]])
                F.append([lo[k], hi[k1], lo[k1]])
    Fa = np.array(F, dtype=np.int64)
    Fa = Fa[:, [0, 2, 1]]  # counter-clockwise seen from outside
    return np.array(V, dtype=float), Fa


@dataclass(frozen=True)
class Shape:
    """Base of the shapes; ``color`` RGB, ``opacity`` in (0, 1]."""

    color: Color = (0.6, 0.6, 0.6)
    opacity: float = 1.0

    def triangles(self, detail: int = 16) -> tuple[np.ndarray, np.ndarray]:
        """The triangles of the shape: (vertices (v, 3) [m], faces (f, 3) int).

        Counter-clockwise seen from outside for closed shapes; ``detail`` is the
        number of segments around an axis.
        """
        raise NotImplementedError

    @property
    def closed(self) -> bool:
        """Whether the triangles bound a volume with outward winding (back faces may be culled)."""
        return True


@dataclass(frozen=True)
class Box(Shape):
    """A box of edge lengths ``size`` (3,) [m], centred at the node origin."""

    size: tuple[float, float, float] = (1.0, 1.0, 1.0)

    def triangles(self, detail: int = 16):
        """The triangles of the shape (see :meth:`Shape.triangles`)."""
        h = 0.5 * np.asarray(self.size, dtype=float)
        V = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)],
                     dtype=float) * h
        # vertex index = 4 ix + 2 iy + iz
        quads = [(0, 1, 3, 2), (4, 6, 7, 5), (0, 4, 5, 1), (2, 3, 7, 6), (0, 2, 6, 4),
                 (1, 5, 7, 3)]
        F = []
        for a, b, c, d in quads:
            F += [[a, b, c], [a, c, d]]
        return V, np.array(F)


@dataclass(frozen=True)
class Sphere(Shape):
    """A sphere of ``radius`` [m] at the node origin."""

    radius: float = 0.05

    def triangles(self, detail: int = 16):
        """The triangles of the shape (see :meth:`Shape.triangles`)."""
        m = max(3, detail // 2)
        th = np.linspace(-np.pi / 2, np.pi / 2, m + 1)
        prof = np.column_stack([self.radius * np.cos(th), self.radius * np.sin(th)])
        prof[0, 0] = prof[-1, 0] = 0.0
        return _surface_of_revolution(prof, detail)


@dataclass(frozen=True)
class Capsule(Shape):
    """A capsule of ``radius`` [m] around the segment from the origin to ``length`` [m] on +z."""

    radius: float = 0.05
    length: float = 0.3

    def triangles(self, detail: int = 16):
        """The triangles of the shape (see :meth:`Shape.triangles`)."""
        m = max(2, detail // 4)
        th = np.linspace(-np.pi / 2, 0.0, m + 1)
        lo = np.column_stack([self.radius * np.cos(th), self.radius * np.sin(th)])
        hi = lo[::-1].copy()
        hi[:, 1] = -hi[:, 1] + self.length
        prof = np.vstack([lo, hi])
        prof[0, 0] = prof[-1, 0] = 0.0
        return _surface_of_revolution(prof, detail)


@dataclass(frozen=True)
class Cylinder(Shape):
    """A closed cylinder (or cone frustum) along +z from z = 0 to ``length`` [m].

    Radius ``radius_bottom`` at z = 0 and ``radius_top`` at the top [m].
    """

    radius_bottom: float = 0.05
    radius_top: float = 0.05
    length: float = 0.3

    def triangles(self, detail: int = 16):
        """The triangles of the shape (see :meth:`Shape.triangles`)."""
        prof = np.array([[0.0, 0.0], [self.radius_bottom, 0.0], [self.radius_top, self.length],
                         [0.0, self.length]])
        prof = prof[[i for i in range(4) if i in (0, 3) or prof[i, 0] > 1e-12]]
        return _surface_of_revolution(prof, detail)


@dataclass(frozen=True)
class Cone(Shape):
    """An open cone (no base) with its apex at the node origin opening along +z.

    ``height`` [m], base ``radius`` [m] (a friction cone: radius = μ · height).
    """

    radius: float = 0.05
    height: float = 0.2

    def triangles(self, detail: int = 16):
        """The triangles of the shape (see :meth:`Shape.triangles`)."""
        return _surface_of_revolution(np.array([[0.0, 0.0], [self.radius, self.height]]),
                                      detail)

    @property
    def closed(self) -> bool:
        """Whether the triangles bound a volume (see :attr:`Shape.closed`)."""
        return False


@dataclass(frozen=True)
class Polygon(Shape):
    """A flat convex polygon (k, 3) of vertices [m] in the node frame (a fan)."""

    vertices: tuple[tuple[float, float, float], ...] = ()

    def triangles(self, detail: int = 16):
        """The triangles of the shape (see :meth:`Shape.triangles`)."""
        V = np.asarray(self.vertices, dtype=float)
        if V.shape[0] < 3:
            raise InputError("vertices: a polygon needs at least 3 points")
        F = np.array([[0, i, i + 1] for i in range(1, len(V) - 1)])
        return V, F

    @property
    def closed(self) -> bool:
        """Whether the triangles bound a volume (see :attr:`Shape.closed`)."""
        return False


@dataclass(frozen=True, eq=False)
class Mesh(Shape):
    """A triangle mesh: ``vertices`` (v, 3) [m], ``faces`` (f, 3), in the node frame."""

    vertices: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))
    faces: np.ndarray = field(default_factory=lambda: np.zeros((0, 3), dtype=int))
    name: str = ""

    def triangles(self, detail: int = 16):
        """The triangles of the shape (see :meth:`Shape.triangles`)."""
        return np.asarray(self.vertices, dtype=float), np.asarray(self.faces, dtype=np.int64)

    @property
    def closed(self) -> bool:
        """Whether the triangles bound a volume (see :attr:`Shape.closed`)."""
        return False  # winding of imported meshes is not checked


@dataclass
class Node:
    """Shapes moving together.

    Attributes:
        name: unique path-like name (``robot/rk``, ``forces/r_sole/shaft``).
        shapes: (shape, placement (4, 4) in the node frame) pairs.
        poses: (n, 4, 4) world pose per frame, or None for the identity at every frame.
        scale: (n, 3) scale along the node axes per frame, or None for 1.
        visible: (n,) per frame, or None for always.
        group: what it belongs to (``robot``, ``environment``, ``forces``, ``cones``,
            ``com``, ``support``): renderers may leave groups out.
    """

    name: str
    shapes: list[tuple[Shape, np.ndarray]]
    poses: np.ndarray | None = None
    scale: np.ndarray | None = None
    visible: np.ndarray | None = None
    group: str = ""

    def pose(self, k: int) -> np.ndarray:
        """World pose · diag(scale) of frame k (4, 4)."""
        M = np.eye(4) if self.poses is None else self.poses[k].copy()
        if self.scale is not None:
            M[:3, :3] = M[:3, :3] * self.scale[k][None, :]
        return M

    def shown(self, k: int) -> bool:
        """Whether the node is visible at frame k."""
        return True if self.visible is None else bool(self.visible[k])


@dataclass
class Scene:
    """Nodes over frames at times ``t`` [s], with a camera hint and a caption.

    Attributes:
        t: (n,) frame times [s].
        nodes: every :class:`Node`.
        target: (3,) point the cameras look at [m]; extent: size of the region to frame [m].
        title: one line; legend: lines explaining colours and scales.
        floor_z: height of the floor [m] (0).
    """

    t: np.ndarray
    nodes: list[Node]
    target: np.ndarray
    extent: float
    title: str = ""
    legend: list[str] = field(default_factory=list)
    floor_z: float = 0.0

    @property
    def n(self) -> int:
        """Number of frames."""
        return int(self.t.size)

    def groups(self) -> list[str]:
        """The node groups present, in order of first appearance."""
        out: list[str] = []
        for nd in self.nodes:
            if nd.group not in out:
                out.append(nd.group)
        return out

    def without(self, *groups: str) -> Scene:
        """The same scene without the nodes of ``groups`` (e.g. an empty-scene check)."""
        return Scene(self.t, [nd for nd in self.nodes if nd.group not in groups], self.target,
                     self.extent, self.title, list(self.legend), self.floor_z)

    def bounds(self, k: int, groups: tuple[str, ...] = ("robot",)) -> np.ndarray:
        """(2, 3) axis-aligned box [m] of the nodes of ``groups`` at frame k."""
        pts = []
        for nd in self.nodes:
            if nd.group in groups and nd.shown(k):
                M = nd.pose(k)
                for shape, P in nd.shapes:
                    pts.append(world_triangles(nd, shape, M @ P, 8)[0])
        if not pts:
            raise InputError(f"groups: no visible node of {groups} at frame {k}")
        allp = np.vstack(pts)
        return np.stack([allp.min(0), allp.max(0)])


def world_triangles(node: Node, shape: Shape, M: np.ndarray, detail: int = 16
                    ) -> tuple[np.ndarray, np.ndarray]:
    """Vertices of ``shape`` mapped by the (4, 4) matrix M, and its faces."""
    V, F = shape.triangles(detail)
    return V @ M[:3, :3].T + M[:3, 3], F


def translation(p) -> np.ndarray:
    """(4, 4) homogeneous translation by p (3,) [m]."""
    M = np.eye(4)
    M[:3, 3] = np.asarray(p, dtype=float)
    return M


def z_to(direction) -> np.ndarray:
    """The (3, 3) rotation taking +z to the unit ``direction``.

    The shortest rotation; a half turn about x for -z.
    """
    d = np.asarray(direction, dtype=float)
    n = np.linalg.norm(d)
    if not np.isfinite(n) or n == 0:
        return np.eye(3)
    d = d / n
    z = np.array([0.0, 0.0, 1.0])
    v = np.cross(z, d)
    c = float(d @ z)
    if c < -1 + 1e-12:
        return np.diag([1.0, -1.0, -1.0])
    K = np.array([[0, -v[2], v[1]], [v[2], 0, -v[0]], [-v[1], v[0], 0]])
    return np.eye(3) + K + K @ K / (1 + c)


def placement(R=None, p=None) -> np.ndarray:
    """(4, 4) from a rotation (3, 3) and a translation (3,)."""
    M = np.eye(4)
    if R is not None:
        M[:3, :3] = R
    if p is not None:
        M[:3, 3] = p
    return M


__all__ = ["Box", "Capsule", "Color", "Cone", "Cylinder", "Mesh", "Node", "Polygon", "Scene",
           "Shape", "Sphere", "placement", "translation", "world_triangles", "z_to"]
