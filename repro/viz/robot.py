"""The robot in the scene: one node per body (Pinocchio joint), meshes or primitives.

Each node is posed by forward kinematics at every frame.

**Meshes** where the model has them (:data:`MESH_SOURCES`: Talos, the visual meshes
of the installed example-robot-data URDF, loaded by Pinocchio's URDF geometry parser,
nothing downloaded).  The meshes are decimated (quadric edge collapse,
``fast-simplification``) to a total triangle budget (``mesh_budget``, default
:data:`MESH_BUDGET`) so that a self-contained HTML page stays small; each mesh keeps at
least :data:`MIN_MESH_TRIANGLES` triangles.  Without ``fast-simplification`` (or with
``mesh_budget=None``) the meshes are kept whole.

**Primitives** otherwise (the HRP-2 reconstruction ``hrp2`` and its sagittal reduction
``hrp2_2d``, whose masses and shapes are not public): drawing choices, not model
parameters:

* a capsule along every link segment, from a joint origin to each child joint origin
  and to the contact frames and ``head_top`` attached to the joint, of radius
  :data:`RADIUS_FACTOR` × the largest collision sphere of that body
  (``robot.collision_spheres``, the model's own estimates of the segment's girth), or
  :data:`DEFAULT_RADIUS` for a body without spheres;
* a sole box for every contact frame with several points: its points' extent in the
  frame's x-y plane (a planar robot's points lie on a line: width
  :data:`PLANAR_SOLE_WIDTH`), :data:`SOLE_THICKNESS` thick on the robot's side of the
  contact plane (along the frame's contact normal);
* a sphere of :data:`HAND_RADIUS` for every single-point contact, touching the contact
  point from the robot's side.

A planar robot (``base == "planar"``) is drawn in the plane y = 0, its lumped left and
right limbs as one chain, as the model is.
"""

from __future__ import annotations

from collections.abc import Callable
from functools import cache
from pathlib import Path

import numpy as np
import pinocchio as pin

from repro import models
from repro.viz.scene import Box, Capsule, Cylinder, Mesh, Node, Sphere, placement, z_to

#: Capsule radius = this × the body's largest collision sphere radius (drawing choice).
RADIUS_FACTOR = 0.75
#: Capsule radius of a body without collision spheres [m].
DEFAULT_RADIUS = 0.03
#: Sole box thickness [m]; sphere radius of single-point contacts [m].
SOLE_THICKNESS = 0.02
HAND_RADIUS = 0.03
#: Width of the sole box of a planar robot [m]: the HRP-2 sole (0.138 m, jrl-walkgen
#: HRP2Specificities.xml via repro/models/data/hrp2_geometry.csv).
PLANAR_SOLE_WIDTH = 0.138
#: Total triangles of a decimated mesh robot; minimum per mesh.
MESH_BUDGET = 12000
MIN_MESH_TRIANGLES = 60

ROBOT_COLOR = (0.55, 0.60, 0.70)
SOLE_COLOR = (0.20, 0.55, 0.25)
HAND_COLOR = (0.80, 0.25, 0.20)


def _talos_source() -> tuple[Path, list[Path]]:
    from repro.models import talos

    return talos.urdf_path(), [talos.data_dir().parent.parent]


#: Robot name -> () -> (URDF path, package directories) of robots drawn with meshes.
MESH_SOURCES: dict[str, Callable[[], tuple[Path, list[Path]]]] = {"talos": _talos_source}


def _bvh_arrays(geo) -> tuple[np.ndarray, np.ndarray]:
    V = np.asarray(geo.vertices(), dtype=float)
    F = np.array([[tr[0], tr[1], tr[2]] for tr in (geo.tri_indices(i)
                                                   for i in range(geo.num_tris))],
                 dtype=np.int64).reshape(-1, 3)
    return V, F


def _decimate(V: np.ndarray, F: np.ndarray, target: int) -> tuple[np.ndarray, np.ndarray]:
    if len(F) <= target:
        return V, F
    try:
        import fast_simplification as fs
    except ImportError:  # optional: keep the full mesh
        return V, F
    V2, F2 = fs.simplify(V.astype(np.float32), F.astype(np.int32),
                         target_reduction=1.0 - target / len(F))
    return np.asarray(V2, dtype=float), np.asarray(F2, dtype=np.int64)


@cache
def mesh_shapes(name: str, mesh_budget: int | None = MESH_BUDGET
                ) -> dict[int, list[tuple[object, np.ndarray]]]:
    """Joint id -> (shape, placement in the joint frame) of robot ``name``'s URDF visuals.

    Decimated to ``mesh_budget`` triangles in total (None: full).
    """
    robot = models.load(name)
    urdf, pkgs = MESH_SOURCES[name]()
    g = pin.buildGeomFromUrdf(robot.model, str(urdf), pin.GeometryType.VISUAL,
                              package_dirs=[str(p) for p in pkgs])
    raw = []
    for o in g.geometryObjects:
        geo = o.geometry
        col = tuple(float(c) for c in np.asarray(o.meshColor)[:3])
        P = np.asarray(o.placement.homogeneous)
        kind = type(geo).__name__
        if hasattr(geo, "num_tris"):
            V, F = _bvh_arrays(geo)
            raw.append((o.parentJoint, "mesh", (V * np.asarray(o.meshScale), F), col, P,
                        o.name))
        elif kind == "Cylinder":  # coal: along z, centred
            shp = Cylinder(col, 1.0, float(geo.radius), float(geo.radius),
                           2 * float(geo.halfLength))
            raw.append((o.parentJoint, "shape", shp, col,
                        P @ placement(None, [0, 0, -float(geo.halfLength)]), o.name))
        elif kind == "Box":
            raw.append((o.parentJoint, "shape", Box(col, 1.0, tuple(2 * np.asarray(
                geo.halfSide, dtype=float))), col, P, o.name))
        elif kind == "Sphere":
            raw.append((o.parentJoint, "shape", Sphere(col, 1.0, float(geo.radius)), col, P,
                        o.name))
    total = sum(len(r[2][1]) for r in raw if r[1] == "mesh")
    out: dict[int, list[tuple[object, np.ndarray]]] = {}
    for jid, kind, obj, col, P, nm in raw:
        if kind == "mesh":
            V, F = obj
            if mesh_budget is not None and total > mesh_budget:
                V, F = _decimate(V, F, max(MIN_MESH_TRIANGLES,
                                           int(mesh_budget * len(F) / total)))
            obj = Mesh(col, 1.0, V, F, nm)
        out.setdefault(int(jid), []).append((obj, P))
    return out


def _body_radius(robot: models.RobotModel, jid: int) -> float:
    m = robot.model
    r = [rad for f, spheres in robot.collision_spheres.items() if m.existFrame(f)
         and m.frames[m.getFrameId(f)].parentJoint == jid for _, rad in spheres]
    return RADIUS_FACTOR * max(r) if r else DEFAULT_RADIUS


def _capsule_to(p: np.ndarray, radius: float) -> tuple[Capsule, np.ndarray]:
    L = float(np.linalg.norm(p))
    return Capsule(ROBOT_COLOR, 1.0, radius, L), placement(z_to(p), None)


def primitive_shapes(robot: models.RobotModel) -> dict[int, list[tuple[object, np.ndarray]]]:
    """Joint id -> (shape, placement in the joint frame) of the primitives (module docstring)."""
    m = robot.model
    out: dict[int, list[tuple[object, np.ndarray]]] = {}
    for j in range(2, m.njoints):
        p = m.parents[j]
        if p < 1:
            continue
        d = np.asarray(m.jointPlacements[j].translation, dtype=float)
        if np.linalg.norm(d) > 1e-9:
            out.setdefault(p, []).append(_capsule_to(d, _body_radius(robot, p)))
    ends = [c.frame for c in robot.contact_frames.values()]
    if m.existFrame("head_top"):
        ends.append("head_top")
    for f in ends:
        fr = m.frames[m.getFrameId(f)]
        d = np.asarray(fr.placement.translation, dtype=float)
        if np.linalg.norm(d) > 1e-9:
            out.setdefault(fr.parentJoint, []).append(
                _capsule_to(d, _body_radius(robot, fr.parentJoint)))
    out_c = contact_shapes(robot)
    for j, lst in out_c.items():
        out.setdefault(j, []).extend(lst)
    return out


def contact_shapes(robot: models.RobotModel) -> dict[int, list[tuple[object, np.ndarray]]]:
    """Joint id -> sole boxes and contact spheres (module docstring)."""
    m = robot.model
    out: dict[int, list[tuple[object, np.ndarray]]] = {}
    for cf in robot.contact_frames.values():
        fr = m.frames[cf.frame_id]
        Mf = np.asarray(fr.placement.homogeneous)
        pts = np.atleast_2d(cf.points)
        n = np.asarray(cf.normal, dtype=float)
        n = n / np.linalg.norm(n)
        R = z_to(n)
        if len(pts) == 1:
            shp = Sphere(HAND_COLOR, 1.0, HAND_RADIUS)
            out.setdefault(fr.parentJoint, []).append(
                (shp, Mf @ placement(None, pts[0] + HAND_RADIUS * n)))
            continue
        loc = (pts - pts.mean(0)) @ R  # in the contact plane (x', y') and along n
        lo, hi = loc.min(0), loc.max(0)
        size = hi - lo
        if robot.base == "planar" and size[1] < 1e-9:
            size[1] = PLANAR_SOLE_WIDTH
        size[2] = SOLE_THICKNESS
        c = pts.mean(0) + R @ np.array([0.5 * (lo[0] + hi[0]), 0.5 * (lo[1] + hi[1]), 0.0]) + \
            0.5 * SOLE_THICKNESS * n
        out.setdefault(fr.parentJoint, []).append(
            (Box(SOLE_COLOR, 1.0, tuple(float(x) for x in size)), Mf @ placement(R, c)))
    return out


def robot_nodes(robot: models.RobotModel, Q: np.ndarray, meshes: bool | None = None,
                mesh_budget: int | None = MESH_BUDGET) -> list[Node]:
    """One :class:`Node` per body of ``robot`` posed at the configurations Q (n, nq).

    Args:
        robot: the robot model.
        Q: configurations (n, nq) [m, rad].
        meshes: draw the URDF meshes (default: when the robot has a mesh source);
            contact boxes/spheres are added to meshes too (they show the contact
            geometry the motion uses).
        mesh_budget: total triangles of the decimated meshes (None: full meshes).
    """
    Q = np.atleast_2d(np.asarray(Q, dtype=float))
    use_mesh = (robot.name in MESH_SOURCES) if meshes is None else bool(meshes)
    if use_mesh:
        shapes = {j: list(v) for j, v in mesh_shapes(robot.name, mesh_budget).items()}
        for j, lst in contact_shapes(robot).items():
            shapes.setdefault(j, []).extend(lst)
    else:
        shapes = primitive_shapes(robot)
    m = robot.model
    data = m.createData()
    poses = np.empty((len(Q), m.njoints, 4, 4))
    for k, q in enumerate(Q):
        pin.forwardKinematics(m, data, q)
        for j in range(1, m.njoints):
            poses[k, j] = data.oMi[j].homogeneous
    return [Node(f"robot/{m.names[j]}", shapes[j], poses[:, j].copy(), group="robot")
            for j in sorted(shapes) if shapes[j]]


__all__ = ["DEFAULT_RADIUS", "HAND_RADIUS", "MESH_BUDGET", "MESH_SOURCES",
           "PLANAR_SOLE_WIDTH", "RADIUS_FACTOR", "SOLE_THICKNESS", "contact_shapes",
           "mesh_shapes", "primitive_shapes", "robot_nodes"]
