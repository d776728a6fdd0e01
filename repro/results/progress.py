r"""Progress shown to a person: bars for loops, a live line for long solves.

Both show on a terminal and stay quiet in CI and in pipes (:func:`interactive`);
what they would show still reaches the log (``logging``, logger ``repro``), so
``repro --log-file run.log`` keeps a record either way.

Loops: :func:`progress` wraps an iterable in a tqdm bar.

Solves: :class:`SolveProgress` is the live line of an iterative solver.  Its API,
for the IPOPT driver (or any solver with an iteration callback)::

    live = SolveProgress("flexing-hrp2 taylor", log_file=ipopt_log_path)
    live.start()                     # one line: what is solved, where the IPOPT log is
    ...                              # in the solver's iteration callback:
    live.on_iteration(it, objective, inf_pr, inf_du, elapsed)
    ...
    live.finish(status)              # the final line (kept on screen), and to the log

``on_iteration`` takes the iteration number, the objective value, the primal and
dual infeasibilities (IPOPT's ``inf_pr`` / ``inf_du``) and the elapsed wall time
[s] since the solve started (``None``: measured from :meth:`SolveProgress.start`);
it rewrites one terminal line (``\r``) at most :attr:`SolveProgress.min_interval`
seconds apart, and logs every :attr:`SolveProgress.log_every`-th iteration at
DEBUG level.  It never raises on odd values (NaN, None) — a progress display must
not break a solve.  With CasADi, call it from an ``iteration_callback``
(``casadi.Callback`` whose ``eval`` receives ``f``, ``g`` ...) or parse
``inf_pr`` / ``inf_du`` from ``nlpsol.stats()["iterations"]``.
"""

from __future__ import annotations

import logging
import math
import os
import sys
import time
from collections.abc import Iterable
from pathlib import Path
from typing import IO, TypeVar

from tqdm.auto import tqdm

T = TypeVar("T")

log = logging.getLogger("repro.progress")


def interactive() -> bool:
    """True when progress should be shown: stderr is a terminal and not in CI."""
    return sys.stderr.isatty() and not os.environ.get("CI")


def progress(iterable: Iterable[T], desc: str = "", total: int | None = None,
             enabled: bool | None = None) -> Iterable[T]:
    """Wrap ``iterable`` in a tqdm bar when :func:`interactive` (or ``enabled``)."""
    show = interactive() if enabled is None else enabled
    return tqdm(iterable, desc=desc, total=total, disable=not show, leave=False)


def _num(x: float | None, fmt: str) -> str:
    try:
        v = float(x)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        return "-"
    return format(v, fmt) if math.isfinite(v) else str(v)


class SolveProgress:
    """The live line of one iterative solve (see the module docstring for the API).

    Args:
        label: what is solved (scenario and method), shown at the start of the line.
        log_file: where the solver's own log goes (IPOPT's ``output_file``), announced
            by :meth:`start` so a person knows where the details are.
        enabled: show the live line (default: :func:`interactive`).
        stream: where the line is written (default: ``sys.stderr``).
        min_interval: minimum time between two redraws [s].
        log_every: log every n-th iteration at DEBUG level (0: none).
    """

    def __init__(self, label: str, log_file: Path | str | None = None,
                 enabled: bool | None = None, stream: IO[str] | None = None,
                 min_interval: float = 0.2, log_every: int = 10):
        self.label = label
        self.log_file = None if log_file is None else Path(log_file)
        self.enabled = interactive() if enabled is None else bool(enabled)
        self.stream = stream
        self.min_interval = float(min_interval)
        self.log_every = int(log_every)
        self.t0: float | None = None
        self.iterations = 0
        self.last: tuple[int, float | None, float | None, float | None, float] | None = None
        self._drawn = 0.0
        self._width = 0

    @property
    def _out(self) -> IO[str]:
        return self.stream if self.stream is not None else sys.stderr

    def start(self) -> SolveProgress:
        """Begin the solve: note the time, announce what is solved and where the log is."""
        self.t0 = time.perf_counter()
        where = f" (IPOPT log: {self.log_file})" if self.log_file else ""
        log.info("solving %s%s", self.label, where)
        if self.enabled:
            self._out.write(f"solving {self.label}{where}\n")
            self._out.flush()
        return self

    def line(self, it: int, objective: float | None, inf_pr: float | None,
             inf_du: float | None, elapsed: float) -> str:
        """The text of the live line for these values."""
        return (f"{self.label}: iter {it:4d}  objective {_num(objective, '.6g')}  "
                f"inf_pr {_num(inf_pr, '.2e')}  inf_du {_num(inf_du, '.2e')}  "
                f"{elapsed:7.1f} s")

    def on_iteration(self, it: int, objective: float | None = None,
                     inf_pr: float | None = None, inf_du: float | None = None,
                     elapsed: float | None = None) -> bool:
        """Report one iteration; returns True (a CasADi iteration callback's "continue")."""
        if self.t0 is None:
            self.start()
        now = time.perf_counter()
        el = (now - self.t0) if elapsed is None else float(elapsed)  # type: ignore[operator]
        self.iterations = int(it)
        self.last = (int(it), objective, inf_pr, inf_du, el)
        text = self.line(int(it), objective, inf_pr, inf_du, el)
        if self.log_every and int(it) % self.log_every == 0:
            log.debug("%s", text)
        if self.enabled and now - self._drawn >= self.min_interval:
            self._draw(text)
            self._drawn = now
        return True

    def _draw(self, text: str) -> None:
        pad = max(0, self._width - len(text))
        self._out.write("\r" + text + " " * pad)
        self._out.flush()
        self._width = len(text)

    def finish(self, status: str = "") -> str:
        """End the solve: the final line (kept on screen and logged at INFO)."""
        el = time.perf_counter() - self.t0 if self.t0 is not None else 0.0
        if self.last is not None:
            it, obj, pr, du, _ = self.last
            text = self.line(it, obj, pr, du, el)
        else:
            text = f"{self.label}: no iteration reported  {el:7.1f} s"
        if status:
            text += f"  {status}"
        if self.enabled:
            self._draw(text)
            self._out.write("\n")
            self._out.flush()
        log.info("%s", text)
        return text

    def __enter__(self) -> SolveProgress:
        return self.start()

    def __exit__(self, exc_type, exc, tb) -> None:
        self.finish("interrupted" if exc_type is not None else "")
