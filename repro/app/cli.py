"""Command-line face of the suite: ``repro list``, ``repro run NAME``, ``repro verify FILE``, ...

``repro check`` and the other subcommands of :mod:`repro.app.commands`.

Top-level options (before the subcommand): ``-v`` / ``--verbose`` (debug messages),
``-q`` / ``--quiet`` (warnings and errors only), ``--log-file PATH`` (every message, at
debug level, appended to PATH).  The package logs through :mod:`logging` (logger
``repro``); the commands print their results on stdout, the log goes to stderr.
"""

from __future__ import annotations

from repro.results.threads import pin_threads

pin_threads()   # before numpy / scipy / casadi are loaded: fixed BLAS and OpenMP threads

import argparse  # noqa: E402
import logging  # noqa: E402
import re  # noqa: E402
import sys  # noqa: E402
from pathlib import Path  # noqa: E402

from repro.app import commands  # noqa: E402
from repro.errors import ReproError  # noqa: E402

_ROLE = re.compile(r":[a-z]+:`~?([^`]+)`")
_LITERAL = re.compile(r"``([^`]+)``")


def plain(text: str | None) -> str | None:
    """``text`` without reST markup: ``x`` literals and :role:`x` references become x."""
    if text is None:
        return None
    return _LITERAL.sub(r"\1", _ROLE.sub(r"\1", text))


class _PlainFormatter(argparse.HelpFormatter):
    """Help text rendered without reST markup (docstrings and help strings may use it)."""

    def _format_text(self, text):
        return super()._format_text(plain(text))

    def _expand_help(self, action):
        return plain(super()._expand_help(action))


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="repro", formatter_class=_PlainFormatter,
        description="Reproduction and benchmark suite of Lengagne, Mathieu, "
        "Kheddar, Yoshida (RSJ 2010): multi-contact motion generation with continuous "
        "constraints and contact forces.")
    verb = p.add_mutually_exclusive_group()
    verb.add_argument("-v", "--verbose", action="store_true",
                      help="show debug messages (solver iterations, files written)")
    verb.add_argument("-q", "--quiet", action="store_true",
                      help="show only warnings and errors")
    p.add_argument("--log-file", metavar="PATH", default=None,
                   help="also append every message (debug level) to PATH")
    sub = p.add_subparsers(dest="command", required=True)
    for name in commands.COMMANDS:
        mod = commands.load(name)
        mod.add_arguments(sub.add_parser(name, help=plain(mod.HELP), description=plain(mod.HELP),
                                         formatter_class=_PlainFormatter))
    return p


class _StderrHandler(logging.StreamHandler):
    """A stream handler on whatever ``sys.stderr`` is when a record is emitted.

    ``logging.StreamHandler(sys.stderr)`` keeps the stream of the moment it was made: a
    later ``main()`` call in the same process (tests, notebooks) whose stderr was swapped
    and closed meanwhile would log "I/O operation on closed file" errors.
    """

    @property  # type: ignore[override]
    def stream(self):  # noqa: D102
        return sys.stderr

    @stream.setter
    def stream(self, _value) -> None:
        pass


def configure_logging(verbose: bool = False, quiet: bool = False,
                      log_file: str | Path | None = None) -> logging.Logger:
    """Send the ``repro`` logger to stderr and, with ``log_file``, to that file too.

    stderr gets INFO (DEBUG with ``verbose``, WARNING with ``quiet``); the log
    file every message.
    """
    logger = logging.getLogger("repro")
    for h in list(logger.handlers):
        if getattr(h, "_repro_cli", False):
            logger.removeHandler(h)
            h.close()
    logger.setLevel(logging.DEBUG)
    logger.propagate = False
    console = _StderrHandler()
    console.setLevel(logging.DEBUG if verbose else logging.WARNING if quiet else logging.INFO)
    console.setFormatter(logging.Formatter("%(levelname).1s %(name)s: %(message)s"))
    console._repro_cli = True  # type: ignore[attr-defined]
    logger.addHandler(console)
    if log_file is not None:
        path = Path(log_file)
        if path.is_dir():
            raise ReproError(f"--log-file {path}: is a directory")
        path.parent.mkdir(parents=True, exist_ok=True)
        fh = logging.FileHandler(path, encoding="utf-8")
        fh.setLevel(logging.DEBUG)
        fh.setFormatter(logging.Formatter("%(asctime)s %(levelname)s %(name)s: %(message)s"))
        fh._repro_cli = True  # type: ignore[attr-defined]
        logger.addHandler(fh)
    return logger


def main(argv: list[str] | None = None) -> int:
    """Entry point of the ``repro`` console script.

    Exit code: the command's; 2 for a named error of the suite (e.g. unusable input).
    """
    args = _parser().parse_args(argv)
    try:
        configure_logging(args.verbose, args.quiet, args.log_file)
        return int(commands.load(args.command).run(args))
    except ReproError as exc:
        print(f"repro: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
