"""What the motion's physics looks like, as scene nodes.

Contact forces, friction cones, the centre of mass and the support polygon,
over the frames of a :class:`repro.viz.samples.MotionFrames`.

* **Force arrows**, one per active contact: the resultant of the contact's point forces
  (the environment's force on the robot, closed form of Eq. 9 recomputed by the
  verification's sampler), drawn from its application point (the centre of pressure of
  a multi-point contact) along the force, ``force_scale`` m per N
  (default :data:`FORCE_SCALE`: 0.3 m per 500 N).
* **Friction cones**, one per active contact at the same point: apex on the contact,
  axis the contact normal, half-angle atan μ (μ of the file), height
  :data:`CONE_HEIGHT`.  A resultant inside the cone is necessary, not sufficient, for
  every point force to be inside it (the verification checks each point).
* **Centre of mass** (sphere), its vertical projection on the floor (disc) and the line
  between them.
* **Support polygon**: in each phase, the convex hull of the targets of the floor
  contacts (the planned stance; a planar robot's collinear soles get the width
  :data:`repro.viz.robot.PLANAR_SOLE_WIDTH` across the plane), on the floor.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial import ConvexHull, QhullError

from repro.viz.robot import PLANAR_SOLE_WIDTH
from repro.viz.samples import MotionFrames
from repro.viz.scene import Cone, Cylinder, Node, Polygon, Sphere, placement, z_to

FORCE_SCALE = 0.3 / 500.0  # [m/N]
CONE_HEIGHT = 0.12  # [m]
SHAFT_RADIUS = 0.010
HEAD_RADIUS = 0.025
HEAD_LENGTH = 0.05
COM_RADIUS = 0.03

FORCE_COLOR = (0.85, 0.15, 0.10)
CONE_COLOR = (0.20, 0.45, 0.90)
COM_COLOR = (1.00, 0.65, 0.00)
SUPPORT_COLOR = (0.15, 0.65, 0.30)


def force_nodes(mf: MotionFrames, force_scale: float = FORCE_SCALE) -> list[Node]:
    """Shaft and head nodes of the force arrow of every contact that is ever active."""
    nodes = []
    for c in mf.contacts:
        if not c.active.any():
            continue
        F = c.resultant
        p = c.application_point
        mag = np.linalg.norm(F, axis=1)
        vis = c.active & (mag > 1e-6)
        L = mag * force_scale
        R = np.array([z_to(f) for f in F])
        shaft = np.maximum(L - HEAD_LENGTH, 1e-6)  # a short force: the head alone, shrunk
        hs = np.clip(L / HEAD_LENGTH, 1e-6, 1.0)
        poses = np.array([placement(R[k], p[k]) for k in range(mf.n)])
        head = np.array([placement(R[k], p[k] + R[k][:, 2] * (L[k] - hs[k] * HEAD_LENGTH))
                         for k in range(mf.n)])
        sc = np.ones((mf.n, 3))
        sc[:, 2] = shaft
        nodes.append(Node(f"forces/{c.key}/shaft",
                          [(Cylinder(FORCE_COLOR, 1.0, SHAFT_RADIUS, SHAFT_RADIUS, 1.0),
                            np.eye(4))], poses, sc, vis, group="forces"))
        nodes.append(Node(f"forces/{c.key}/head",
                          [(Cylinder(FORCE_COLOR, 1.0, HEAD_RADIUS, 0.0, HEAD_LENGTH),
                            np.eye(4))], head, np.repeat(hs[:, None], 3, axis=1), vis.copy(),
                          group="forces"))
    return nodes


def cone_nodes(mf: MotionFrames, height: float = CONE_HEIGHT) -> list[Node]:
    """A friction cone (half-angle atan μ) at every contact that is ever active."""
    nodes = []
    for c in mf.contacts:
        if not c.active.any():
            continue
        p = c.application_point
        nrm = np.where(np.isfinite(c.normals), c.normals, [0.0, 0.0, 1.0])
        poses = np.array([placement(z_to(nrm[k]), p[k]) for k in range(mf.n)])
        nodes.append(Node(f"cones/{c.key}", [(Cone(CONE_COLOR, 0.30, mf.mu * height, height),
                                               np.eye(4))], poses, None, c.active.copy(),
                          group="cones"))
    return nodes


def com_nodes(mf: MotionFrames) -> list[Node]:
    """The CoM sphere, its floor projection and the vertical line between them."""
    c = mf.com
    poses = np.array([placement(None, x) for x in c])
    ground = np.array([placement(None, [x[0], x[1], 0.002]) for x in c])
    sc = np.ones((mf.n, 3))
    sc[:, 2] = np.maximum(c[:, 2] - 0.002, 1e-4)
    return [
        Node("com/point", [(Sphere(COM_COLOR, 1.0, COM_RADIUS), np.eye(4))], poses,
             group="com"),
        Node("com/projection", [(Cylinder(COM_COLOR, 1.0, 0.025, 0.025, 0.003), np.eye(4))],
             ground, group="com"),
        Node("com/line", [(Cylinder(COM_COLOR, 0.8, 0.004, 0.004, 1.0), np.eye(4))], ground,
             sc, group="com"),
    ]


def support_polygon(points: np.ndarray, planar: bool) -> np.ndarray | None:
    """Counter-clockwise vertices (k, 2) [m] of the convex hull of floor points (m, 2).

    None when there are none; collinear points of a planar robot are widened
    across the plane by :data:`PLANAR_SOLE_WIDTH`.
    """
    P = np.asarray(points, dtype=float).reshape(-1, 2)
    if len(P) == 0:
        return None
    if planar:
        h = 0.5 * PLANAR_SOLE_WIDTH
        P = np.vstack([P + [0.0, h], P - [0.0, h]])
    try:
        hull = ConvexHull(P)
    except (QhullError, ValueError):
        return None
    return P[hull.vertices]


def support_nodes(mf: MotionFrames) -> list[Node]:
    """One support polygon per phase with floor contacts, shown during that phase."""
    nodes = []
    planar = mf.robot.base == "planar"
    for k, pts in enumerate(mf.floor_polygons):
        poly = support_polygon(pts, planar)
        if poly is None:
            continue
        V = tuple((float(x), float(y), 0.003) for x, y in poly)
        nodes.append(Node(f"support/phase{k}", [(Polygon(SUPPORT_COLOR, 0.45, V), np.eye(4))],
                          None, None, mf.phase == k, group="support"))
    return nodes


__all__ = ["CONE_HEIGHT", "FORCE_SCALE", "com_nodes", "cone_nodes", "force_nodes",
           "support_nodes", "support_polygon"]
