"""Command-line face of the suite: ``repro list``, ``repro run NAME``, ``repro verify FILE``,
``repro check`` and the other subcommands of :mod:`repro.app.commands`."""

from __future__ import annotations

from repro.results.threads import pin_threads

pin_threads()   # before numpy / scipy / casadi are loaded: fixed BLAS and OpenMP threads

import argparse  # noqa: E402
import sys  # noqa: E402

from repro.app import commands  # noqa: E402
from repro.errors import ReproError  # noqa: E402


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="repro", description="Reproduction and benchmark suite of Lengagne, Mathieu, "
        "Kheddar, Yoshida (RSJ 2010): multi-contact motion generation with continuous "
        "constraints and contact forces.")
    sub = p.add_subparsers(dest="command", required=True)
    for name in commands.COMMANDS:
        mod = commands.load(name)
        mod.add_arguments(sub.add_parser(name, help=mod.HELP, description=mod.HELP))
    return p


def main(argv: list[str] | None = None) -> int:
    """Entry point of the ``repro`` console script (exit code: the command's; 2 for a
    named error of the suite, e.g. unusable input)."""
    args = _parser().parse_args(argv)
    try:
        return int(commands.load(args.command).run(args))
    except ReproError as exc:
        print(f"repro: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
