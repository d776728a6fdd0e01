"""``repro check``: the CI accuracy checks (quick runs vs committed references)."""

from __future__ import annotations

import argparse

HELP = "CI accuracy checks: quick runs vs committed references"


def add_arguments(c: argparse.ArgumentParser) -> None:
    """The arguments of ``repro check`` (the accuracy checks)."""
    c.add_argument("only", nargs="*", help="check names / experiments to run (default: all)")
    c.add_argument("--write-reference", action="store_true",
                   help="record the current values as the reference (make check-reference)")
    c.add_argument("--reference", default=None, help="reference file (default: the committed one)")
    c.add_argument("--out", default=None, help="keep the quick runs here (default: a temp dir)")
    c.add_argument("--jobs", type=int, default=None, help="parallel quick runs (default: 2)")
    c.add_argument("--list", action="store_true", help="list the checks and exit")
    c.add_argument("--stale-only", action="store_true",
                   help="only compare the committed results' fingerprints with the tree")


def run(args: argparse.Namespace) -> int:
    """Run ``repro check``; returns the exit code."""
    from repro.app import checks

    return checks.main(args.only, args.reference, args.write_reference, args.out,
                       args.jobs, args.list, stale_only=args.stale_only)
