"""The environment of a motion: the floor and the surfaces the robot touches.

A small list of dataclasses (:class:`Floor`, :class:`Block`) so that a scenario-level
``[[environment]]`` list (issue 18: boxes, planes) can replace or extend what is
derived here.  Until then the environment is **derived from the trajectory file's
contacts** (:func:`from_trajectory`), which is all the file states about the world:

* contacts whose normal is +z with their targets at z = 0 are on the floor;
* every other contact surface is a plane (normal n, offset n·p): contacts of all phases
  on the same plane (normals within 1e-6, offsets within 1 mm) share one block.  The
  block's contact face contains the targets' bounding rectangle in the plane, padded
  by ``pad`` (default :data:`PAD`) on every side (a planar robot's targets lie on a line:
  the face is ``2 pad`` wide across the plane of motion);
* a block under an upward face (n_z > 0.7: a table, a seat, an armrest) stands on the
  floor (from z = 0 to the face); any other block (a wall) is :data:`WALL_THICKNESS`
  thick behind its face and rises from the floor to :data:`WALL_MARGIN` above the
  highest target.

These blocks are drawings of where the file says the contacts are, not collision
geometry: the motion was not planned against them (the robot's other bodies may cross
them).

When the file states its obstacles (the ``environment`` list of a trajectory v2 file,
:mod:`repro.dynamics.obstacles` dicts: the scenario's ``[[environment]]``, against which
the motion's distance rows were imposed), :func:`from_trajectory` draws them instead
(:func:`from_obstacles`: a box as a :class:`Block`, a sphere as a :class:`Ball`, a plane
z = h facing up as the floor, any other plane as a :data:`WALL_THICKNESS` slab) and
derives blocks only for the contact surfaces that lie on none of them.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from repro.trajectory import Trajectory
from repro.viz.scene import Box, Node, Polygon, Sphere, placement, z_to

#: Padding of a contact face around its targets [m]; wall thickness [m]; height of a
#: wall above its highest target [m]; size of the floor drawn [m].
PAD = 0.15
WALL_THICKNESS = 0.05
WALL_MARGIN = 0.5
FLOOR_SIZE = 4.0
FLOOR_TOL = 1e-3

TABLE_COLOR = (0.80, 0.62, 0.40)
FLOOR_COLOR = (0.86, 0.86, 0.84)


@dataclass(frozen=True)
class Floor:
    """The plane z = ``height`` [m].

    Drawn as a square of side ``size`` [m] centred on ``center`` (x, y) [m].
    """

    height: float = 0.0
    size: float = FLOOR_SIZE
    center: tuple[float, float] = (0.0, 0.0)


@dataclass(frozen=True)
class Block:
    """A box: ``center`` (3,) [m], edge lengths ``size`` (3,) [m], ``rotation`` (3, 3).

    The edges lie along the columns of ``rotation``; ``source`` says how the
    box was obtained.
    """

    name: str
    center: tuple[float, float, float]
    size: tuple[float, float, float]
    rotation: tuple[tuple[float, float, float], ...] = ((1.0, 0.0, 0.0), (0.0, 1.0, 0.0),
                                                         (0.0, 0.0, 1.0))
    source: str = ""
    color: tuple[float, float, float] = TABLE_COLOR


@dataclass(frozen=True)
class Ball:
    """A sphere obstacle: ``center`` (3,) [m], ``radius`` [m]."""

    name: str
    center: tuple[float, float, float]
    radius: float
    source: str = ""
    color: tuple[float, float, float] = TABLE_COLOR


Environment = list[Floor | Block | Ball]


def from_obstacles(obstacles: list[dict], center: tuple[float, float] = (0.0, 0.0),
                   extent: float = FLOOR_SIZE) -> Environment:
    """Drawings of a file's obstacles (module docstring).

    Planes are drawn ``extent`` [m] wide about ``center`` (x, y) [m].
    """
    from repro.dynamics import obstacles as obs

    env: Environment = []
    for d in obstacles:
        ob = obs.from_dict(d)
        src = f"file: environment {ob.kind} {ob.name!r}"
        if isinstance(ob, obs.Box):
            env.append(Block(ob.name, ob.center, ob.size, ob.rotation, src))
        elif isinstance(ob, obs.Sphere):
            env.append(Ball(ob.name, ob.center, ob.radius, src))
        else:
            n = np.asarray(ob.normal)
            if n[2] > 1 - 1e-9:
                env.append(Floor(float(ob.point[2]), extent, center))
                continue
            R = z_to(n)
            p = np.asarray(ob.point)
            c = np.array([center[0], center[1], p[2]])
            c = c - ((c - p) @ n) * n - 0.5 * WALL_THICKNESS * n  # on the plane, behind it
            env.append(Block(ob.name, tuple(float(x) for x in c),
                             (extent, extent, WALL_THICKNESS),
                             tuple(tuple(float(x) for x in row) for row in R), src))
    return env


def _surfaces(traj: Trajectory) -> list[tuple[np.ndarray, float, np.ndarray, list[str]]]:
    """(normal, offset, targets (k, 3), contact keys) of every non-floor contact plane."""
    out: list[tuple[np.ndarray, float, list[np.ndarray], list[str]]] = []
    for ph in traj.phases:
        for c in ph["contacts"]:
            n = np.asarray(c["normal"], dtype=float)
            n = n / np.linalg.norm(n)
            tg = np.atleast_2d(np.asarray(c["targets"], dtype=float))
            if n[2] > 1 - 1e-6 and np.all(np.abs(tg[:, 2]) < FLOOR_TOL):
                continue
            off = float(np.mean(tg @ n))
            for s in out:
                if np.max(np.abs(s[0] - n)) < 1e-6 and abs(s[1] - off) < 1e-3:
                    s[2].append(tg)
                    if c["key"] not in s[3]:
                        s[3].append(c["key"])
                    break
            else:
                out.append((n, off, [tg], [str(c["key"])]))
    return [(n, off, np.unique(np.vstack(tgs).round(9), axis=0), keys)
            for n, off, tgs, keys in out]


def from_trajectory(traj: Trajectory, pad: float = PAD) -> Environment:
    """The floor, the file's obstacles and one block per other contact plane of ``traj``.

    See the module docstring.
    """
    from repro.dynamics import obstacles as obs

    env: Environment = []
    allt = np.vstack([np.atleast_2d(np.asarray(c["targets"], dtype=float))
                      for ph in traj.phases for c in ph["contacts"]])
    ctr = allt[:, :2].mean(0)
    stated = list(getattr(traj, "environment", None) or [])
    drawn = from_obstacles(stated, (float(ctr[0]), float(ctr[1])))
    if not any(isinstance(e, Floor) for e in drawn):
        env.append(Floor(0.0, FLOOR_SIZE, (float(ctr[0]), float(ctr[1]))))
    env += drawn
    faces = [f for d in stated for f in obs.from_dict(d).faces()]
    for n, off, tg, keys in _surfaces(traj):
        if any(np.max(f.outside(tg)) <= FLOOR_TOL for f in faces):
            continue  # on a stated obstacle's face: drawn with it
        R = z_to(n)  # columns: in-plane u, v, and n
        loc = tg @ R
        lo, hi = loc.min(0) - pad, loc.max(0) + pad
        upward = n[2] > 0.7
        if upward:  # stands on the floor: from z = 0 to the face
            depth = off / max(n[2], 1e-9)
            src = (f"derived: face of the contacts {', '.join(keys)} (normal "
                   f"{np.round(n, 3).tolist()}, {len(tg)} targets, padded {pad} m), "
                   "standing on the floor")
        else:
            depth = WALL_THICKNESS
            src = (f"derived: face of the contacts {', '.join(keys)} (normal "
                   f"{np.round(n, 3).tolist()}, {len(tg)} targets, padded {pad} m), "
                   f"{WALL_THICKNESS} m thick")
        if not upward:  # a wall: along its most vertical in-plane axis, floor to top
            k = int(np.argmax(np.abs(R[2, :2])))
            o = 1 - k
            if abs(R[2, k]) > 1e-6:
                base = R[2, o] * 0.5 * (lo[o] + hi[o]) + R[2, 2] * off
                top = float(tg[:, 2].max()) + WALL_MARGIN
                a0, a1 = (0.0 - base) / R[2, k], (top - base) / R[2, k]
                lo[k], hi[k] = min(a0, a1), max(a0, a1)
        c_face = R @ np.array([0.5 * (lo[0] + hi[0]), 0.5 * (lo[1] + hi[1]), off])
        size = np.array([hi[0] - lo[0], hi[1] - lo[1], depth])
        center = c_face - 0.5 * depth * n
        env.append(Block(f"surface_{len(env)}", tuple(float(x) for x in center),
                         tuple(float(x) for x in size),
                         tuple(tuple(float(x) for x in row) for row in R), src))
    return env


def environment_nodes(env: Environment, n_frames: int) -> list[Node]:
    """Static :class:`Node` s of an environment (floor: a thin box under z = 0)."""
    nodes = []
    for i, e in enumerate(env):
        if isinstance(e, Floor):
            cx, cy = e.center
            h = e.size / 2
            z = e.height
            poly = Polygon(FLOOR_COLOR, 1.0, ((cx - h, cy - h, z), (cx + h, cy - h, z),
                                              (cx + h, cy + h, z), (cx - h, cy + h, z)))
            nodes.append(Node("environment/floor", [(poly, np.eye(4))], group="floor"))
        elif isinstance(e, Ball):
            nodes.append(Node(f"environment/{e.name or i}",
                              [(Sphere(e.color, 1.0, e.radius), placement(None, e.center))],
                              group="environment"))
        else:
            R = np.asarray(e.rotation, dtype=float)
            nodes.append(Node(f"environment/{e.name or i}",
                              [(Box(e.color, 1.0, e.size), placement(R, e.center))],
                              group="environment"))
    return nodes


__all__ = ["Ball", "Block", "Environment", "Floor", "PAD", "environment_nodes", "from_obstacles",
           "from_trajectory"]
