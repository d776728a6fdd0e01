"""Fig. 1 of the paper at publication quality: snapshots of the flexing motion.

A row of snapshots rendered from the 3D scene of the animations
(:mod:`repro.viz`: primitives or meshes, the table, force arrows, friction
cones, CoM, support polygon), a three-quarter view above and an orthographic
side view with a metric scale bar below; PNG (200 dpi) and PDF.

Kept apart from :mod:`repro.studies.flexing` (which calls :func:`fig1`) so that the study
and the figure can change independently.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from repro.results.plotting import plt, savefig
from repro.trajectory import Trajectory
from repro.viz import motion, raster

#: Snapshots per figure (evenly spaced over the motion, both ends included).
N_SNAPSHOTS = 7
DPI = 200
SCALE_BAR = 0.5  # [m]


def _phase_text(traj: Trajectory, t: float) -> str:
    T = float(traj.duration)
    for ph in traj.phases:
        if ph["start"] - 1e-9 <= t < ph["end"] - 1e-9 or (t >= T - 1e-9 and ph["end"] >= T - 1e-9):
            keys = [c["key"] for c in ph["contacts"]]
            feet = [k for k in keys if "foot" in k or "sole" in k or k == "feet"]
            rest = [k.replace("_", " ") for k in keys if k not in feet]
            return "feet" + (" + " + ", ".join(rest) if rest else "")
    return ""


def fig1(traj: Trajectory, path: str | Path, label: str = "", n: int = N_SNAPSHOTS) -> dict:
    """Write Fig. 1 of ``traj`` to ``path`` (PNG, 200 dpi) and its PDF beside it.

    Args:
        traj: the flexing motion (any 3D or planar trajectory file works).
        path: the PNG path; the PDF is ``path`` with suffix ``.pdf``.
        label: what the motion is (method, verification), printed under the title.
        n: number of snapshots.

    Returns:
        ``times`` of the snapshots [s], ``pdf`` path, ``robot_boxes`` per panel (image
        coordinates of the robot, for tests).
    """
    T = float(traj.duration)
    sc = motion.build_scene(traj, (n - 1) / T)
    ts = sc.t
    # one camera per row for every snapshot: frame the union of the snapshots
    lo = np.min([sc.bounds(k, ("robot", "environment"))[0] for k in range(sc.n)], axis=0)
    hi = np.max([sc.bounds(k, ("robot", "environment"))[1] for k in range(sc.n)], axis=0)
    sc.target = 0.5 * (lo + hi)
    sc.extent = float(np.linalg.norm(hi - lo))
    aspect = 0.62
    rb_lo = np.min([sc.bounds(k)[0] for k in range(sc.n)], axis=0)
    rb_hi = np.max([sc.bounds(k)[1] for k in range(sc.n)], axis=0)
    persp = raster.Camera.orbit(0.5 * (rb_lo + rb_hi), 0.0, -62.0, 12.0, 28.0)
    dist = 0.5 * (rb_hi[2] - rb_lo[2]) * 1.15 / np.tan(np.radians(14.0))
    persp = raster.Camera.orbit(0.5 * (rb_lo + rb_hi), dist, -62.0, 12.0, 28.0)
    half_h = 0.5 * (hi[2] - 0.0) * 1.12
    side = raster.Camera.orbit([sc.target[0], sc.target[1], 0.5 * hi[2]], 10.0, -90.0, 0.0,
                               ortho_half_height=half_h)
    fig, axes = plt.subplots(2, n, figsize=(1.75 * n, 6.2), gridspec_kw={"hspace": 0.04,
                                                                       "wspace": 0.0})
    boxes = []
    for k in range(n):
        f = raster.draw(axes[0, k], sc, k, persp, rasterized=True, aspect=aspect, detail=20)
        boxes.append(f["robot_box"])
        raster.draw(axes[1, k], sc, k, side, rasterized=True, aspect=aspect, detail=20,
                    grid=False)
        axes[0, k].set_title(f"t = {ts[k]:.2f} s\n{_phase_text(traj, ts[k])}", fontsize=8)
    # scale bar in the side views (orthographic: exact at every depth)
    ax = axes[1, -1]
    s = SCALE_BAR / half_h
    x0, y0 = aspect - 0.1 - s, 0.80
    ax.plot([x0, x0 + s], [y0, y0], color="k", lw=2.0, solid_capstyle="butt")
    ax.text(x0 + s / 2, y0 + 0.03, f"{SCALE_BAR:g} m", ha="center", va="bottom", fontsize=8)
    axes[0, 0].text(-aspect + 0.05, -0.98, f"floor grid {raster.GRID_STEP:g} m", fontsize=7,
                    ha="left", va="bottom", color="0.3")
    fig.suptitle(f"{traj.scenario or traj.robot}: lean both hands on a table and come back "
                 f"(paper Fig. 1){chr(10) + label if label else ''}", fontsize=9, y=0.995)
    fig.text(0.5, 0.005, "top: three-quarter view; bottom: side view (orthographic, scale bar). "
             "Red: contact forces (closed form, Eq. 9, "
             f"{1000 * 0.3 / 500:.2g} mm/N); blue: friction cones (μ = "
             f"{traj.contact_model['mu']:g}); orange: CoM and its floor projection; green: "
             "support polygon; brown: table (from the hand targets)", ha="center",
             va="bottom", fontsize=7)
    path = Path(path)
    pdf = path.with_suffix(".pdf")
    with plt.rc_context({"savefig.dpi": DPI}):
        fig.savefig(pdf, bbox_inches="tight", metadata={"Creator": None, "Producer": None,
                                                         "CreationDate": None})
        savefig(fig, path)
    return {"times": ts, "pdf": pdf, "robot_boxes": boxes}


__all__ = ["N_SNAPSHOTS", "fig1"]
