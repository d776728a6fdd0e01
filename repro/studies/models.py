"""Experiment ``models``: the robot models in their key postures, and their parameter tables.

The tables give the source of every value.

Writes ``figures/models_<robot>.png`` (each key posture in side, front and top
views: links as segments from joint to joint, sole rectangles, contact points,
collision spheres, CoM and its projection in the support polygon, table / wall
/ seat), ``paper_results/models/<robot>_parameters.csv`` (+ ``.md``),
``postures.csv`` (every key posture with its checks) and ``results.csv`` (one
summary row per robot).
"""

from __future__ import annotations

import time

import numpy as np
import pandas as pd
import pinocchio as pin

from repro import models, postures
from repro.results.plotting import plt, savefig
from repro.results.tables import write_table
from repro.studies import RunContext

NAME = "models"
DESCRIPTION = "robot models (hrp2, hrp2_2d, talos) in their key postures; parameter tables"
DEFAULT_SEED = 0

KEY_POSTURES = {
    "hrp2": ["half_sitting", "hands_on_table", "hands_on_wall"],
    "hrp2_2d": ["half_sitting", "hands_on_table", "hands_on_wall", "sitting_on_chair"],
    "talos": ["half_sitting", "hands_on_table", "hands_on_wall"],
}
PUBLISHED = {  # (mass [kg], height [m], source)
    "hrp2": (58.0, 1.54, "Kaneko et al., ICRA 2004"),
    "hrp2_2d": (58.0, 1.54, "Kaneko et al., ICRA 2004"),
    "talos": (95.0, 1.75, "PAL Robotics' TALOS description (as commonly cited; not a file "
              "of this environment)"),
}


def _segments(robot: models.RobotModel, q: np.ndarray) -> list[tuple[np.ndarray, np.ndarray]]:
    """Link segments: parent joint -> child joint, and joint -> end frames [m]."""
    m = robot.model
    d = m.createData()
    pin.framesForwardKinematics(m, d, q)
    segs = []
    for i in range(2, m.njoints):
        a, b = d.oMi[m.parents[i]].translation, d.oMi[i].translation
        if np.linalg.norm(a - b) > 1e-9:
            segs.append((a.copy(), b.copy()))
    ends = [c.frame for c in robot.contact_frames.values()]
    if m.existFrame("head_top"):
        ends.append("head_top")
    for f in ends:
        fid = m.getFrameId(f)
        a = d.oMi[m.frames[fid].parentJoint].translation
        b = d.oMf[fid].translation
        if np.linalg.norm(a - b) > 1e-9:
            segs.append((a.copy(), b.copy()))
    return segs


def _height(robot: models.RobotModel) -> tuple[float, str]:
    """Standing height [m] with all joints at zero, and how it was measured."""
    q = robot.make_q(np.zeros(robot.n_actuated), base=np.zeros(robot.n_base))
    sole_frame = robot.contact("sole" if robot.base == "planar" else "r_sole").frame
    sole = robot.frame_placement(q, sole_frame).translation[2]
    if robot.model.existFrame("head_top"):
        return float(robot.frame_placement(q, "head_top").translation[2] - sole), \
            "head_top frame - sole, all joints 0"
    top = max(c[2] + r for f, c, r in robot.sphere_centers(q) if "head" in f)
    return float(top - sole), "top of the head collision sphere - sole, all joints 0"


def _environment(ax, p: postures.Posture, view: str):
    """Table top, wall or seat of the posture (lines in the side/front views)."""
    hands = [k for k in p.targets if "hand" in k]
    kw = {"color": "saddlebrown", "lw": 2.5, "alpha": 0.7}
    for k in hands:
        x, y, z = p.targets[k][0]
        n = p.normals[k]
        if abs(n[2]) > 0.9:  # table
            if view == "side":
                ax.plot([x - 0.15, x + 0.25], [z, z], **kw)
                ax.plot([x + 0.2, x + 0.2], [0, z], color="saddlebrown", lw=1, alpha=0.5)
            elif view == "front":
                ax.plot([y - 0.12, y + 0.12], [z, z], **kw)
        else:  # wall
            if view == "side":
                ax.plot([x, x], [0, z + 0.3], **kw)
            elif view == "top":
                ax.plot([x, x], [y - 0.15, y + 0.15], **kw)
    if "seat" in p.targets:
        z = p.targets["seat"][0, 2]
        xs = p.targets["seat"][:, 0]
        ax.plot([xs.min() - 0.1, xs.max() + 0.05], [z, z], **kw)
        ax.plot([xs.min() - 0.05, xs.min() - 0.05], [0, z], color="saddlebrown", lw=1, alpha=0.5)


def _draw(ax, robot: models.RobotModel, p: postures.Posture, view: str):
    ix, iy = {"side": (0, 2), "front": (1, 2), "top": (0, 1)}[view]
    for a, b in _segments(robot, p.q):
        ax.plot([a[ix], b[ix]], [a[iy], b[iy]], "-", color="0.15", lw=1.6,
                solid_capstyle="round")
    for _f, c, r in robot.sphere_centers(p.q):
        ax.add_patch(plt.Circle((c[ix], c[iy]), r, color="tab:blue", alpha=0.08, lw=0))
    for k, pts in p.reached.items():
        if "sole" in k and len(pts) == 4:
            poly = np.vstack([pts, pts[:1]])
            ax.plot(poly[:, ix], poly[:, iy], "-", color="tab:green", lw=1.2)
        ax.plot(pts[:, ix], pts[:, iy], "o", ms=3.5, color="tab:red", zorder=5)
    ax.plot(p.com[ix], p.com[iy], "*", ms=10, color="tab:orange", zorder=6)
    if view == "top":
        poly = np.vstack([p.support_polygon, p.support_polygon[:1]])
        ax.plot(poly[:, 0], poly[:, 1], "--", color="tab:orange", lw=1)
    else:
        ax.axhline(0.0, color="0.5", lw=0.8)
        ax.plot([p.com[ix], p.com[ix]], [0, p.com[iy]], ":", color="tab:orange", lw=1)
    _environment(ax, p, view)
    ax.set_aspect("equal")
    ax.set_xlabel({"side": "x [m]", "front": "y [m]", "top": "x [m]"}[view])
    ax.set_ylabel({"side": "z [m]", "front": "z [m]", "top": "y [m]"}[view])


def _figure(robot: models.RobotModel, solved: dict[str, postures.Posture], path):
    names = list(solved)
    if robot.base == "planar":
        fig, axes = plt.subplots(1, len(names), figsize=(3.2 * len(names), 4.2), squeeze=False)
        for j, n in enumerate(names):
            ax = axes[0, j]
            _draw(ax, robot, solved[n], "side")
            ax.set_title(f"{n}\nCoM margin {solved[n].com_margin * 100:.1f} cm", fontsize=8)
            ax.set_xlim(-0.55, 0.75)
            ax.set_ylim(-0.05, 1.65)
    else:
        fig, axes = plt.subplots(len(names), 3, figsize=(10, 3.9 * len(names)), squeeze=False,
                                 gridspec_kw={"width_ratios": [1.2, 1.2, 1.0]})
        top = 1.95 if robot.name == "talos" else 1.65
        for i, n in enumerate(names):
            for j, view in enumerate(("side", "front", "top")):
                ax = axes[i, j]
                _draw(ax, robot, solved[n], view)
                if view == "side":
                    ax.set_xlim(-0.5, 0.8)
                    ax.set_ylim(-0.05, top)
                elif view == "front":
                    ax.set_xlim(-0.6, 0.6)
                    ax.set_ylim(-0.05, top)
                else:
                    ax.set_xlim(-0.3, 0.7)
                    ax.set_ylim(-0.6, 0.6)
                ax.set_title(f"{n} — {view}" + (
                    f" (CoM margin {solved[n].com_margin * 100:.1f} cm)" if view == "top"
                    else ""), fontsize=8)
    fig.suptitle(f"{robot.name}: key postures (segments joint to joint, red: contact points, "
                 "green: soles, blue: collision spheres, orange: CoM and support polygon)",
                 fontsize=9)
    fig.tight_layout()
    savefig(fig, path)


def run(ctx: RunContext) -> dict:
    """Draw every robot in its key postures and write the parameter tables."""
    robots = ["hrp2", "hrp2_2d"] if ctx.quick else ["hrp2", "hrp2_2d", "talos"]
    key = {r: (KEY_POSTURES[r][:2] if ctx.quick else KEY_POSTURES[r]) for r in robots}
    ctx.config.update({"robots": robots, "postures": key,
                       "table_defaults": {r: models.load(r).posture_defaults.table
                                          for r in KEY_POSTURES},
                       "wall_defaults": {r: models.load(r).posture_defaults.wall
                                         for r in KEY_POSTURES},
                       "posture_margin_m": 0.02, "collision_clearance_m": 0.005,
                       "posture_limit_margin_rad": postures.LIMIT_MARGIN,
                       "posture_torque_fraction": postures.TORQUE_FRACTION,
                       "posture_fmin_N": postures.FMIN,
                       "mu_default": postures.DEFAULT_MU})
    summary_rows, posture_rows = [], []
    out = {}
    for rname in robots:
        t0 = time.perf_counter()
        robot = models.load(rname)
        t_load = time.perf_counter() - t0
        solved = {}
        for pname in key[rname]:
            t1 = time.perf_counter()
            p = postures.get(pname, robot)
            dt = time.perf_counter() - t1
            solved[pname] = p
            posture_rows.append({
                "robot": rname, "posture": pname,
                "params": "; ".join(f"{k}={v:.4g}" if isinstance(v, float) else f"{k}={v}"
                                    for k, v in p.params.items() if v is not None),
                "target_residual_m": p.residual, "com_margin_m": p.com_margin,
                "force_lp_margin_N": p.force_margin,
                "closed_form_cone_violation_N": (np.nan if p.closed_form_cone_violation is None
                                                 else p.closed_form_cone_violation),
                "closed_form_best_slack_N": postures.closed_form_feasible_com(
                    robot, postures.targets_of(robot, p)),
                "min_sphere_distance_m": (np.nan if p.min_collision_distance is None
                                          else p.min_collision_distance),
                "static_torque_ratio": p.torque_ratio, "torque_forces": p.torque_forces,
                "min_joint_limit_distance_rad": float(np.min(np.minimum(
                    robot.actuated(p.q) - robot.lower, robot.upper - robot.actuated(p.q)))),
                "com_x_m": p.com[0], "com_z_m": p.com[2], "mu": p.mu,
                "iterations": p.iterations, "solve_time_s": dt,
            })
        _figure(robot, solved, ctx.figure(f"models_{rname}.png"))
        write_table(robot.parameters, ctx.results_dir / f"{rname}_parameters.csv",
                    title=f"{rname}: parameters and their sources",
                    note="One row per parameter; `source` says 'public: <citation>' or "
                         "'estimate: <method>'.  Generated from the model's data tables.")
        h, how = _height(robot)
        pm, ph, psrc = PUBLISHED[rname]
        n_est = int(robot.parameters["source"].str.contains("estimate").sum())
        summary_rows.append({
            "robot": rname, "n_actuated": robot.n_actuated, "nq": robot.nq, "nv": robot.nv,
            "base": "+".join(robot.base_coordinates), "total_mass_kg": robot.total_mass,
            "published_mass_kg": pm, "height_m": h, "published_height_m": ph,
            "height_measured_as": how, "published_source": psrc,
            "n_contact_frames": len(robot.contact_frames),
            "n_collision_spheres": sum(len(v) for v in robot.collision_spheres.values()),
            "n_parameters": len(robot.parameters), "n_estimated_parameters": n_est,
            "load_time_s": t_load,
            "sources": " | ".join(f"{k}: {v}" for k, v in robot.sources.items()),
        })
        out[rname] = {"mass_kg": robot.total_mass, "height_m": h,
                      "max_target_residual_m": max(p.residual for p in solved.values()),
                      "min_com_margin_m": min(p.com_margin for p in solved.values())}
    write_table(pd.DataFrame(summary_rows), ctx.results_dir / "results.csv",
                title="Robot models: summary",
                note="Masses are sums of the models' link masses; heights are measured on the "
                     "model (method in `height_measured_as`).  The Talos URDF of "
                     "example-robot-data sums to 90.27 kg, less than the 95 kg usually "
                     "published for the robot; the package does not say why.  For hrp2 the "
                     "height matches by construction (the head-box top is the one free "
                     "estimate that sets it).")
    write_table(pd.DataFrame(posture_rows), ctx.results_dir / "postures.csv",
                title="Key postures and their checks",
                note="Every posture: targets reached (residual), CoM margin inside the support "
                     "polygon, force_lp_margin > 0 = some forces inside the friction cones "
                     "balance the weight (HiGHS LP); closed_form_cone_violation = the paper's "
                     "closed-form forces (Eq. 9, beta = alpha = 1) outside their cones [N]; "
                     "closed_form_best_slack_N = the best cone slack of the closed-form "
                     "static forces over all CoM positions for the posture's stance "
                     "(negative: no CoM position makes them admissible; postures require "
                     "them in the cones except hands_on_wall, where it is impossible); "
                     "static_torque_ratio = max |g(q) - J^T F| / torque limit with the forces "
                     "named in torque_forces (required <= 0.8 with the closed form).")
    return out
