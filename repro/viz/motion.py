"""The scene of a motion over the frames of an animation (:func:`build_scene`).

Robot, environment, forces, cones, CoM and support polygon: the one
description every renderer draws (:mod:`repro.viz.html`,
:mod:`repro.viz.raster`).
"""

from __future__ import annotations

import numpy as np

from repro.trajectory import Trajectory
from repro.viz import environment, overlays, robot, samples
from repro.viz.scene import Scene

#: Node groups of a motion scene, in drawing order.
GROUPS = ("floor", "support", "environment", "robot", "com", "forces", "cones")


def build_scene(traj: Trajectory, fps: float = 25.0, *, meshes: bool | None = None,
                mesh_budget: int | None = robot.MESH_BUDGET,
                force_scale: float = overlays.FORCE_SCALE,
                env: environment.Environment | None = None,
                mf: samples.MotionFrames | None = None) -> Scene:
    """The :class:`repro.viz.scene.Scene` of a motion at ``fps`` frames per second.

    Args:
        traj: the trajectory file (:func:`repro.trajectory.load`).
        fps: frames per second of motion time [Hz].
        meshes: draw meshes (see :func:`repro.viz.robot.robot_nodes`).
        mesh_budget: total triangles of the decimated meshes (the same).
        force_scale: arrow length per newton [m/N].
        env: the environment (default: derived from the contacts,
            :func:`repro.viz.environment.from_trajectory`).
        mf: the motion frames, if already computed (:func:`repro.viz.samples.frames`).
    """
    mf = samples.frames(traj, fps) if mf is None else mf
    env = environment.from_trajectory(traj) if env is None else env
    nodes = environment.environment_nodes(env, mf.n)
    nodes += overlays.support_nodes(mf)
    nodes += robot.robot_nodes(mf.robot, mf.q, meshes, mesh_budget)
    nodes += overlays.com_nodes(mf)
    nodes += overlays.force_nodes(mf, force_scale)
    nodes += overlays.cone_nodes(mf)
    info = mf.info
    title = (f"{info['scenario'] or info['robot']}: {info['robot']}, method "
             f"{info['method'] or '?'}, {mf.duration:g} s")
    legend = [
        f"forces of the environment on the robot (red): closed form (Eq. 9) recomputed by "
        f"the verification's sampler, {force_scale * 1000:.2g} mm per N; one arrow per contact "
        "at its centre of pressure",
        f"friction cones (blue): μ = {mf.mu:g} of the file, at the active contacts",
        "centre of mass (orange) and its floor projection; support polygon (green): "
        "convex hull of the floor contacts' targets",
        "table / wall (brown): derived from the contact targets and normals, not obstacles "
        "the motion was planned against",
    ]
    sc = Scene(mf.t.copy(), nodes, np.zeros(3), 1.0, title, legend)
    lo = np.full(3, np.inf)
    hi = np.full(3, -np.inf)
    for k in range(0, mf.n, max(1, mf.n // 8)):
        b = sc.bounds(k, ("robot", "environment"))
        lo, hi = np.minimum(lo, b[0]), np.maximum(hi, b[1])
    sc.target = 0.5 * (lo + hi)
    sc.extent = float(np.linalg.norm(hi - lo))
    return sc


__all__ = ["GROUPS", "build_scene"]
