"""``repro export FILE``: a trajectory file's dense samples (q, v, a, τ, forces) as npz/csv.

See :mod:`repro.app.export` for the columns and conventions (free-flyer q with a
quaternion, base velocity in the base frame, torques of inverse dynamics with the
file's contact forces, world contact forces per contact point).
"""

from __future__ import annotations

import argparse

HELP = "sample a trajectory file (q free-flyer, v, a, torques, contact forces) to npz or csv"


def add_arguments(p: argparse.ArgumentParser) -> None:
    """The command's options."""
    p.add_argument("file", help="trajectory.json, trajectory.npz or their directory")
    p.add_argument("--rate", default="1000", help="sampling rate [Hz] (>= 1000; default 1000)")
    p.add_argument("--format", default="npz", dest="fmt", help="npz (default) or csv")
    p.add_argument("--out", default=None,
                   help="output file (default: beside FILE, <stem>_<rate>hz.<format>)")


def run(args: argparse.Namespace) -> int:
    """Run the command; returns its exit code (named errors exit 2 through the CLI)."""
    from repro.app import export

    out = export.export(args.file, rate=args.rate, fmt=args.fmt, out=args.out)
    print(f"wrote {out}")
    return 0
