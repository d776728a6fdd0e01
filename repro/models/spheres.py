"""Collision spheres that enclose a link's collision geometry (the rule, stated once).

The self-collision rows of the suite are sphere-pair distances
(:mod:`repro.dynamics.collision`); a URDF describes its collision geometry with
spheres, boxes, cylinders, capsules and meshes.  This module turns any of them into a
few spheres that **enclose** it, so that a positive sphere distance proves the
geometries apart (the distances are lower bounds, never optimistic):

* sphere: itself;
* capsule (radius r, segment of length L): spheres of radius √(r² + (d/2)²) centred
  on k + 1 evenly spaced segment points, spacing d = L / k (k = ⌈L / r⌉, at most
  ``max_spheres`` - 1): every capsule point is within r of a segment point and
  within d/2 of a centre along the segment;
* box, cylinder, mesh: the convex hull H of its vertices (a cylinder's two end
  circles replaced by circumscribed 16-gons, whose hull contains it) is cut along
  its principal axis into k equal slabs (k = the elongation L / W rounded, 1 ≤ k ≤
  ``max_spheres``; L the extent along the axis, W the largest extent across it);
  each slab's part of H is the convex hull of the vertices inside the slab and of
  the points where H's edges cross the slab's planes, and the sphere centred on
  the bounding box of those points, with radius their largest distance, encloses it.

The result is conservative by construction; the over-estimate is the price of a
sphere representation.  Meshes are read through Pinocchio's geometry loader
(``pin.buildGeomFromUrdf``, coal/assimp).  That loader returns COLLADA vertices as
stored, ignoring the file's ``<up_axis>``; URDF viewers apply it (a ``Y_UP`` file is
turned by +90° about x: (x, y, z) -> (x, -z, y)), and so does :func:`mesh_vertices`
(checked on iCub's collision meshes: without the turn the shank lies across the
leg).  A COLLADA ``<unit>`` other than 1 m is refused (its handling by the loader is
not verified).
"""

from __future__ import annotations

import math
import re
from pathlib import Path

import numpy as np
from scipy.spatial import ConvexHull, QhullError

#: Default maximum number of spheres per collision geometry.
MAX_SPHERES = 4


def _ball(points: np.ndarray) -> tuple[np.ndarray, float]:
    lo, hi = points.min(axis=0), points.max(axis=0)
    c = 0.5 * (lo + hi)
    return c, float(np.linalg.norm(points - c, axis=1).max())


def hull_spheres(points: np.ndarray, max_spheres: int = MAX_SPHERES
                 ) -> list[tuple[np.ndarray, float]]:
    """Spheres enclosing the convex hull of a point set.

    Spheres enclosing the convex hull of ``points`` (n, 3) [m] (the slab rule of the
    module docstring); [(center (3,), radius)].
    """
    P = np.asarray(points, dtype=float).reshape(-1, 3)
    if len(P) == 0:
        return []
    c0 = P.mean(axis=0)
    X = P - c0
    try:
        _, _, Vt = np.linalg.svd(X, full_matrices=False)
    except np.linalg.LinAlgError:
        return [_ball(P)]
    axis = Vt[0]
    t = X @ axis
    L = float(t.max() - t.min())
    across = X - np.outer(t, axis)
    W = float(2.0 * np.linalg.norm(across, axis=1).max()) if len(P) > 1 else 0.0
    k = 1 if W <= 0 else int(min(max_spheres, max(1, round(L / W))))
    if k == 1 or len(P) < 4:
        return [_ball(P)]
    try:
        hull = ConvexHull(P)
    except QhullError:  # flat or degenerate: one ball holds every vertex, hence the hull
        return [_ball(P)]
    V = P[hull.vertices]
    tv = (V - c0) @ axis
    edges = set()
    for s in hull.simplices:
        for a, b in ((s[0], s[1]), (s[1], s[2]), (s[0], s[2])):
            edges.add((min(a, b), max(a, b)))
    E = np.array(sorted(edges))
    pa, pb = P[E[:, 0]], P[E[:, 1]]
    ta, tb = (pa - c0) @ axis, (pb - c0) @ axis
    cuts = t.min() + L * np.arange(k + 1) / k
    out = []
    for i in range(k):
        lo, hi = cuts[i], cuts[i + 1]
        pts = [V[(tv >= lo - 1e-12) & (tv <= hi + 1e-12)]]
        for plane in (lo, hi):
            cross = (ta - plane) * (tb - plane) < 0
            if np.any(cross):
                s = ((plane - ta[cross]) / (tb[cross] - ta[cross]))[:, None]
                pts.append(pa[cross] + s * (pb[cross] - pa[cross]))
        Q = np.vstack([p for p in pts if len(p)])
        out.append(_ball(Q))
    return out


def capsule_spheres(a, b, radius: float, max_spheres: int = MAX_SPHERES
                    ) -> list[tuple[np.ndarray, float]]:
    """Spheres enclosing the capsule of segment [a, b] [m] and ``radius`` [m]."""
    a, b = np.asarray(a, float), np.asarray(b, float)
    L = float(np.linalg.norm(b - a))
    if L < 1e-12:
        return [(a.copy(), float(radius))]
    k = int(min(max(max_spheres - 1, 1), max(1, math.ceil(L / radius))))
    d = L / k
    r = math.sqrt(radius ** 2 + (d / 2) ** 2)
    return [(a + (b - a) * j / k, r) for j in range(k + 1)]


def cylinder_points(radius: float, half_length: float, n: int = 16) -> np.ndarray:
    """Vertices of a prism whose hull contains a cylinder.

    Vertices (2n, 3) of a prism about z whose hull contains the cylinder (circumscribed
    n-gons at z = ±half_length) [m].
    """
    R = radius / math.cos(math.pi / n)
    ang = 2 * math.pi * np.arange(n) / n
    ring = np.column_stack([R * np.cos(ang), R * np.sin(ang)])
    return np.vstack([np.column_stack([ring, np.full(n, z)]) for z in (-half_length,
                                                                        half_length)])


def box_points(half: np.ndarray) -> np.ndarray:
    """The 8 corners of a box of half-sides ``half`` (3,) centred at the origin [m]."""
    h = np.asarray(half, float)
    s = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)], float)
    return s * h


def collada_axes(path: str | Path) -> np.ndarray:
    """The rotation that takes a COLLADA file's vertices to Z-up.

    The rotation that takes a COLLADA file's vertices to Z-up (identity for other
    files or ``Z_UP``).

    Raises:
        TypeError: a COLLADA ``<unit>`` other than 1 m.
    """
    p = Path(path)
    if p.suffix.lower() != ".dae" or not p.is_file():
        return np.eye(3)
    head = p.read_text(errors="replace")[:20000]
    m = re.search(r"<unit[^>]*meter=\"([^\"]+)\"", head)
    if m and abs(float(m.group(1)) - 1.0) > 1e-12:
        raise TypeError(f"{p.name}: COLLADA unit {m.group(1)} m (only 1 m is handled)")
    ax = re.search(r"<up_axis>\s*([XYZ]_UP)\s*</up_axis>", head)
    up = ax.group(1) if ax else "Y_UP"  # the COLLADA default
    if up == "Y_UP":
        return np.array([[1.0, 0, 0], [0, 0, -1.0], [0, 1.0, 0]])
    if up == "X_UP":
        return np.array([[0, -1.0, 0], [1.0, 0, 0], [0, 0, 1.0]])
    return np.eye(3)


def geometry_spheres(geometry, placement, max_spheres: int = MAX_SPHERES,
                     mesh_path: str | None = None) -> list[tuple[np.ndarray, float]]:
    """Enclosing spheres of one collision geometry.

    Enclosing spheres of one coal/hpp-fcl collision geometry, in the coordinates
    ``placement`` maps it to (a ``pin.SE3``: geometry frame -> link frame);
    ``mesh_path``: the mesh file (for the COLLADA axes of :func:`collada_axes`).

    Raises:
        TypeError: an unsupported geometry type or mesh unit (the message names it).
    """
    kind = type(geometry).__name__
    R, p = np.asarray(placement.rotation), np.asarray(placement.translation)
    if kind == "Sphere":
        return [(p.copy(), float(geometry.radius))]
    if kind == "Capsule":
        h = float(geometry.halfLength)
        return capsule_spheres(p - h * R[:, 2], p + h * R[:, 2], float(geometry.radius),
                               max_spheres)
    if kind == "Box":
        V = box_points(np.asarray(geometry.halfSide))
    elif kind == "Cylinder":
        V = cylinder_points(float(geometry.radius), float(geometry.halfLength))
    elif hasattr(geometry, "vertices"):
        V = np.asarray(geometry.vertices(), dtype=float)
        if mesh_path:
            V = V @ collada_axes(mesh_path).T
    elif hasattr(geometry, "points"):
        V = np.asarray(geometry.points(), dtype=float)
        if mesh_path:
            V = V @ collada_axes(mesh_path).T
    else:
        raise TypeError(f"collision geometry of type {kind} is not supported; give the "
                        f"link's spheres explicitly")
    return hull_spheres(V @ R.T + p, max_spheres)
