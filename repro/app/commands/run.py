"""``repro run NAME``: one experiment (tables, figures, run.json)."""

from __future__ import annotations

import argparse
import json

HELP = "run one experiment"


def add_arguments(r: argparse.ArgumentParser) -> None:
    """The arguments of ``repro run`` (run an experiment)."""
    r.add_argument("name", help="experiment name (see `repro list`)")
    r.add_argument("--quick", action="store_true",
                   help="reduced configuration for tests and CI (whole path, small sizes)")
    r.add_argument("--out", default=".",
                   help="root directory: tables go to OUT/paper_results, figures to OUT/figures")
    r.add_argument("--seed", type=int, default=None, help="seed (default: the experiment's)")
    r.add_argument("--no-progress", action="store_true", help="hide progress bars")


def run(args: argparse.Namespace) -> int:
    """Run ``repro run``; returns the exit code."""
    from repro import studies

    summary = studies.run(args.name, out=args.out, quick=args.quick, seed=args.seed,
                          show_progress=False if args.no_progress else None)
    print(json.dumps(summary, indent=2, default=str))
    return 0
