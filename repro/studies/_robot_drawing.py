"""Snapshots of a 3D humanoid motion (the paper's Fig. 1).

Links as segments, soles as rectangles, hand contact points, the table; a
side view and perspective views.

Used by the flexing experiment (issue 9) on optimised trajectories; anything
giving configurations ``Q (M, nq)`` at times ``t (M,)`` [s] can be drawn.
:func:`key_posture_interpolation` builds a *kinematic interpolation* between key
postures (quintic time-scaling, rest at every key posture) to illustrate and
test the drawing before any optimised motion exists; it is not an optimised
motion, satisfies no dynamics or contact constraint between its keys, and every
figure drawn from it must say so (``label``).

The link segments are those of the ``models`` experiment
(:func:`repro.studies.models._segments`: parent joint to child joint, and joint
to the contact and head frames), so both figures draw the same skeleton.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from repro.errors import InputError
from repro.results.plotting import plt, savefig
from repro.studies.models import _segments

SOLES = ("r_sole", "l_sole")
HANDS = ("r_hand", "l_hand")


@dataclass(frozen=True)
class Table:
    """A horizontal table top (a box from the floor to ``height``).

    Attributes:
        height: top surface height above the floor [m].
        x: (near, far) edges along x [m] (near: the robot's side).
        y: (right, left) edges along y [m].
    """

    height: float
    x: tuple[float, float]
    y: tuple[float, float]

    @classmethod
    def around_hands(cls, hands: np.ndarray, near: float = 0.10, far: float = 0.30,
                     side: float = 0.15) -> Table:
        """The table under hand contact points ``hands`` (k, 3) [m].

        Its top at their height, ``near`` [m] of top in front of the robot before
        them, ``far`` [m] beyond them, ``side`` [m] beyond them sideways (drawing
        choices).
        """
        h = np.atleast_2d(np.asarray(hands, dtype=float))
        if h.shape[-1] != 3 or not np.all(np.isfinite(h)):
            raise InputError("hands: expected finite (k, 3) points [m]")
        z = float(h[:, 2].mean())
        if z <= 0:
            raise InputError(f"hands: table height must be > 0, got {z}")
        return cls(z, (float(h[:, 0].min() - near), float(h[:, 0].max() + far)),
                   (float(h[:, 1].min() - side), float(h[:, 1].max() + side)))


def key_posture_interpolation(times: Sequence[float], qs: np.ndarray, t) -> np.ndarray:
    """Configurations between key postures with a quintic time-scaling.

    A kinematic interpolation, not an optimised motion.

    Between consecutive keys (t_k, q_k), (t_{k+1}, q_{k+1}):
    q = q_k + s(u) (q_{k+1} - q_k), u = (t - t_k) / (t_{k+1} - t_k),
    s(u) = 10u³ - 15u⁴ + 6u⁵ (zero velocity and acceleration at every key).

    Args:
        times: increasing key times (K,) [s].
        qs: key configurations (K, nq) [m, rad].
        t: query times (M,) [s], clipped to [times[0], times[-1]].

    Returns:
        (M, nq) [m, rad].
    """
    tk = np.asarray(times, dtype=float)
    Q = np.asarray(qs, dtype=float)
    if tk.ndim != 1 or tk.size < 2 or np.any(np.diff(tk) < 0):
        raise InputError("times: expected at least 2 non-decreasing key times [s]")
    if Q.shape[0] != tk.size or Q.ndim != 2:
        raise InputError(f"qs: expected ({tk.size}, nq), got {Q.shape}")
    t = np.clip(np.atleast_1d(np.asarray(t, dtype=float)), tk[0], tk[-1])
    k = np.clip(np.searchsorted(tk, t, side="right") - 1, 0, tk.size - 2)
    span = tk[k + 1] - tk[k]
    u = np.where(span > 0, (t - tk[k]) / np.where(span > 0, span, 1.0), 1.0)
    s = 10 * u**3 - 15 * u**4 + 6 * u**5
    return Q[k] + s[:, None] * (Q[k + 1] - Q[k])


def _contact_points(robot, q: np.ndarray) -> dict[str, np.ndarray]:
    return {c: robot.contact_points(q, c) for c in robot.contact_frames}


def _table_faces(tb: Table) -> list[np.ndarray]:
    (x0, x1), (y0, y1), z = tb.x, tb.y, tb.height
    top = np.array([[x0, y0, z], [x1, y0, z], [x1, y1, z], [x0, y1, z]])
    front = np.array([[x0, y0, 0], [x0, y1, 0], [x0, y1, z], [x0, y0, z]])
    side_r = np.array([[x0, y0, 0], [x1, y0, 0], [x1, y0, z], [x0, y0, z]])
    return [top, front, side_r]


def draw_robot_3d(ax, robot, q: np.ndarray, color="0.15", lw: float = 1.6,
                  alpha: float = 1.0) -> None:
    """Draw the robot at q on a matplotlib 3D axis: segments, soles, hand points."""
    for a, b in _segments(robot, q):
        ax.plot([a[0], b[0]], [a[1], b[1]], [a[2], b[2]], "-", color=color, lw=lw,
                alpha=alpha, solid_capstyle="round")
    pts = _contact_points(robot, q)
    for p in pts.values():
        if len(p) == 4:  # sole rectangle
            poly = np.vstack([p, p[:1]])
            ax.plot(poly[:, 0], poly[:, 1], poly[:, 2], "-", color="tab:green", lw=1.2,
                    alpha=alpha)
        else:
            ax.scatter(p[:, 0], p[:, 1], p[:, 2], s=10, color="tab:red", alpha=alpha,
                       depthshade=False)


def draw_table_3d(ax, tb: Table) -> None:
    """The table as a translucent box on a 3D axis."""
    from mpl_toolkits.mplot3d.art3d import Poly3DCollection

    ax.add_collection3d(Poly3DCollection(_table_faces(tb), facecolor="burlywood",
                                         edgecolor="saddlebrown", alpha=0.35, lw=0.8))


def draw_robot_side(ax, robot, q: np.ndarray, dx: float = 0.0, color="0.15", lw: float = 1.8,
                    alpha: float = 1.0) -> None:
    """Side view (x-z) of the robot at q, shifted by ``dx`` [m] along x."""
    for a, b in _segments(robot, q):
        ax.plot([a[0] + dx, b[0] + dx], [a[2], b[2]], "-", color=color, lw=lw, alpha=alpha,
                solid_capstyle="round")
    for _k, p in _contact_points(robot, q).items():
        if len(p) == 4:
            xs = p[:, 0] + dx
            ax.plot([xs.min(), xs.max()], [p[:, 2].mean()] * 2, "-", color="tab:green", lw=2.5,
                    alpha=alpha)
        else:
            ax.plot(p[:, 0] + dx, p[:, 2], "o", ms=3.5, color="tab:red", alpha=alpha)


def draw_table_side(ax, tb: Table, dx: float = 0.0) -> None:
    """Side view (x-z) of the table, shifted by ``dx`` [m]."""
    x0, x1 = tb.x[0] + dx, tb.x[1] + dx
    ax.fill([x0, x1, x1, x0], [0, 0, tb.height, tb.height], color="burlywood", alpha=0.35,
            lw=0)
    ax.plot([x0, x1], [tb.height, tb.height], color="saddlebrown", lw=2.5, alpha=0.8)


def snapshots_figure(robot, t: np.ndarray, Q: np.ndarray, path: Path | str, *,
                     table: Table | None = None, phase_labels: Sequence[str] | None = None,
                     title: str, label: str, shift: float | None = None,
                     elev: float = 18.0, azim: float = -60.0) -> dict[str, float]:
    """Fig. 1-style figure: perspective views (top row) and side views of the same instants.

    One perspective view per instant on the top row, the side views side by
    side on the bottom row, each with the table.

    Args:
        robot: a 3D ``RobotModel``.
        t: instants (M,) [s].
        Q: configurations (M, nq) [m, rad].
        path: output PNG.
        table: the table to draw (None: no table).
        phase_labels: (M,) text under each instant (e.g. the active contacts).
        title: figure title.
        label: what the motion is (e.g. "kinematic interpolation of key
            postures, NOT optimised" or "optimised, taylor order 4"); printed in
            the title line.
        shift: x offset between side-view snapshots [m] (default: the body's x
            extent plus a gap).
        elev: elevation of the perspective views [deg].
        azim: azimuth of the perspective views [deg].

    Returns:
        Drawing facts for tests: ``n_snapshots``, ``shift_m``, and the lowest
        sole point over the snapshots ``min_sole_z_m`` [m].
    """
    t = np.atleast_1d(np.asarray(t, dtype=float))
    Q = np.atleast_2d(np.asarray(Q, dtype=float))
    if robot.base != "spatial":
        raise InputError(f"robot: snapshots_figure draws 3D robots; {robot.name} is planar")
    if Q.shape != (t.size, robot.nq):
        raise InputError(f"Q: expected ({t.size}, {robot.nq}), got {Q.shape}")
    if phase_labels is not None and len(phase_labels) != t.size:
        raise InputError("phase_labels: one label per instant")
    M = t.size
    segs = [_segments(robot, q) for q in Q]
    allp = np.array([p for s in segs for a_b in s for p in a_b])
    lo, hi = allp.min(0), allp.max(0)
    if table is not None:
        lo = np.minimum(lo, [table.x[0], table.y[0], 0.0])
        hi = np.maximum(hi, [table.x[1], table.y[1], table.height])
    if shift is None:
        shift = float(hi[0] - lo[0]) + 0.15
    fig = plt.figure(figsize=(2.4 * M + 0.6, 7.4))
    gs = fig.add_gridspec(2, M, height_ratios=[1.5, 1.0], hspace=0.02, wspace=0.0)
    ext = np.maximum(hi - lo, 0.3) + 0.1
    mid = 0.5 * (hi + lo)
    cmap = plt.get_cmap("viridis")
    for i in range(M):
        ax = fig.add_subplot(gs[0, i], projection="3d")
        if table is not None:
            draw_table_3d(ax, table)
        draw_robot_3d(ax, robot, Q[i], color=cmap(i / max(M - 1, 1)))
        ax.set_xlim(mid[0] - ext[0] / 2, mid[0] + ext[0] / 2)
        ax.set_ylim(mid[1] - ext[1] / 2, mid[1] + ext[1] / 2)
        ax.set_zlim(0.0, hi[2] + 0.05)
        ax.set_box_aspect((ext[0], ext[1], hi[2] + 0.05), zoom=1.25)
        ax.view_init(elev=elev, azim=azim)
        for setter, a, b in ((ax.set_xticks, *ax.get_xlim()), (ax.set_yticks, *ax.get_ylim()),
                             (ax.set_zticks, *ax.get_zlim())):
            setter(np.arange(np.ceil(a / 0.2) * 0.2, b + 1e-9, 0.2))
        ax.set_xticklabels([])
        ax.set_yticklabels([])
        ax.set_zticklabels([])
        ax.set_title(f"t = {t[i]:.2f} s" + (f"\n{phase_labels[i]}" if phase_labels else ""),
                     fontsize=7)
    ax = fig.add_subplot(gs[1, :])
    for i in range(M):
        dx = i * shift
        if table is not None:
            draw_table_side(ax, table, dx)
        draw_robot_side(ax, robot, Q[i], dx, color=cmap(i / max(M - 1, 1)))
        ax.text(dx + 0.5 * (lo[0] + hi[0]), -0.06, f"t = {t[i]:.2f} s", ha="center", va="top",
                fontsize=7)
    ax.axhline(0.0, color="k", lw=1)
    ax.set_aspect("equal")
    ax.set_ylim(-0.2, hi[2] + 0.08)
    ax.set_xlabel(f"x [m] (side view; snapshots shifted by {shift:.2f} m)")
    ax.set_ylabel("z [m]")
    fig.suptitle(f"{title}\n{label}\nperspective views (top; grid 0.2 m), side views (bottom): "
                 "segments joint to joint, green: soles, red: hand contact points, "
                 "brown: table", fontsize=9)
    fig.subplots_adjust(left=0.04, right=0.99, top=0.88, bottom=0.07)
    savefig(fig, path)
    min_sole = min(float(robot.contact_points(q, s)[:, 2].min()) for q in Q for s in SOLES
                   if s in robot.contact_frames)
    return {"n_snapshots": M, "shift_m": shift, "min_sole_z_m": min_sole}


__all__ = ["Table", "draw_robot_3d", "draw_robot_side", "draw_table_3d", "draw_table_side",
           "key_posture_interpolation", "snapshots_figure"]
