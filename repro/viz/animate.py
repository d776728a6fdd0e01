"""Animate a trajectory file: its HTML page and its GIF.

What ``repro animate`` and ``make animations`` run.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from pathlib import Path

from repro import trajectory
from repro.errors import InputError
from repro.viz import html, motion, raster

#: Default frames per second of the HTML page and of the GIF [Hz] (motion time).
HTML_FPS = 25.0
GIF_FPS = 12.5
GIF_SIZE = (480, 360)


@dataclass
class AnimationResult:
    """What was written: paths, sizes [bytes], frame counts and times [s]."""

    source: Path
    html: Path | None = None
    gif: Path | None = None
    sizes: dict[str, int] = field(default_factory=dict)
    frames: dict[str, int] = field(default_factory=dict)
    times: dict[str, float] = field(default_factory=dict)

    def to_dict(self) -> dict:
        """The record as JSON-ready data (paths as strings, times rounded to ms)."""
        return {"source": str(self.source), "html": None if self.html is None else str(self.html),
                "gif": None if self.gif is None else str(self.gif), "bytes": dict(self.sizes),
                "frames": dict(self.frames), "times_s": {k: round(v, 3) for k, v in
                                                         self.times.items()}}


def animate(path: str | Path, html_out: str | Path | None = None,
            gif_out: str | Path | None = None, fps: float | None = None,
            gif_fps: float | None = None, gif_size: tuple[int, int] = GIF_SIZE,
            meshes: bool | None = None) -> AnimationResult:
    """Write the HTML page and/or the GIF of the trajectory file ``path``.

    Args:
        path: ``trajectory.json`` / ``.npz`` or their directory.
        html_out: the HTML page to write (or None).
        gif_out: the GIF to write (or None; at least one of the two).
        fps: frames per second of the HTML animation (default :data:`HTML_FPS`) and, if
            ``gif_fps`` is not given, of the GIF.
        gif_fps: frames per second of the GIF (default :data:`GIF_FPS`, or ``fps``).
        gif_size: (width, height) of the GIF [px].
        meshes: draw meshes (default: when the robot has them).

    Raises:
        InputError: nothing to write, a bad rate or size, a bad file (named field).
        NotFoundError: the file names an unknown robot.
    """
    if html_out is None and gif_out is None:
        raise InputError("html_out, gif_out: give at least one output file")
    w, h = (int(x) for x in gif_size)
    if not (16 <= w <= 4000 and 16 <= h <= 4000):
        raise InputError(f"gif_size: expected 16..4000 px, got {gif_size!r}")
    hf = HTML_FPS if fps is None else float(fps)
    gf = (GIF_FPS if fps is None else float(fps)) if gif_fps is None else float(gif_fps)
    res = AnimationResult(Path(path))
    tr = trajectory.load(path)
    if html_out is not None:
        t0 = time.perf_counter()
        sc = motion.build_scene(tr, hf, meshes=meshes)
        out = html.write_html(sc, html_out, hf)
        res.html, res.sizes["html"], res.frames["html"] = Path(html_out), out["bytes"], sc.n
        res.times["html"] = time.perf_counter() - t0
    if gif_out is not None:
        t0 = time.perf_counter()
        sc = motion.build_scene(tr, gf, meshes=meshes)
        out = raster.write_gif(sc, gif_out, width=w, height=h)
        res.gif, res.sizes["gif"], res.frames["gif"] = Path(gif_out), out["bytes"], out["frames"]
        res.times["gif"] = time.perf_counter() - t0
    return res


__all__ = ["AnimationResult", "GIF_FPS", "GIF_SIZE", "HTML_FPS", "animate"]
