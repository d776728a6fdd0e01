"""``repro animate FILE``: a self-contained HTML animation and/or a GIF of a saved motion."""

from __future__ import annotations

import argparse
import json

HELP = "animate a saved motion: self-contained HTML page (meshcat) and/or GIF"


def add_arguments(a: argparse.ArgumentParser) -> None:
    """The arguments of ``repro animate`` (animate a trajectory file)."""
    a.add_argument("file", help="trajectory.json, trajectory.npz or their directory")
    a.add_argument("--html", default=None, help="output HTML page (self-contained)")
    a.add_argument("--gif", default=None, help="output GIF")
    a.add_argument("--fps", type=float, default=None,
                   help="frames per second of motion time (default: 25 for the page, "
                        "12.5 for the GIF)")
    a.add_argument("--size", default="480x360", help="GIF size WIDTHxHEIGHT [px]")
    a.add_argument("--primitives", action="store_true",
                   help="draw capsules and boxes even for robots with meshes")


def run(args: argparse.Namespace) -> int:
    """Run ``repro animate``; returns the exit code."""
    from repro.errors import InputError
    from repro.viz import animate

    html, gif = args.html, args.gif
    if html is None and gif is None:
        raise InputError("--html, --gif: give at least one output file")
    try:
        w, h = (int(x) for x in str(args.size).lower().split("x"))
    except ValueError:
        raise InputError(f"--size: expected WIDTHxHEIGHT, got {args.size!r}") from None
    res = animate.animate(args.file, html, gif, fps=args.fps, gif_size=(w, h),
                          meshes=False if args.primitives else None)
    print(json.dumps(res.to_dict(), indent=2))
    return 0
