"""Command-line face of the suite: ``repro list``, ``repro run NAME``."""

from __future__ import annotations

import argparse
import json
import sys

from repro import studies
from repro.errors import ReproError


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="repro", description=__doc__)
    sub = p.add_subparsers(dest="command", required=True)
    sub.add_parser("list", help="list all experiments")
    r = sub.add_parser("run", help="run one experiment")
    r.add_argument("name", help="experiment name (see `repro list`)")
    r.add_argument("--quick", action="store_true",
                   help="reduced configuration for tests and CI (whole path, small sizes)")
    r.add_argument("--out", default=".",
                   help="root directory: tables go to OUT/paper_results, figures to OUT/figures")
    r.add_argument("--seed", type=int, default=None, help="seed (default: the experiment's)")
    r.add_argument("--no-progress", action="store_true", help="hide progress bars")
    return p


def main(argv: list[str] | None = None) -> int:
    """Entry point of the ``repro`` console script."""
    args = _parser().parse_args(argv)
    try:
        if args.command == "list":
            for name, desc in studies.describe().items():
                print(f"{name:22s} {desc}")
            return 0
        if args.command == "run":
            summary = studies.run(args.name, out=args.out, quick=args.quick, seed=args.seed,
                                  show_progress=False if args.no_progress else None)
            print(json.dumps(summary, indent=2, default=str))
            return 0
    except ReproError as exc:
        print(f"repro: error: {exc}", file=sys.stderr)
        return 2
    return 1


if __name__ == "__main__":
    sys.exit(main())
