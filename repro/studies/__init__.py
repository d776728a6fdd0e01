"""Registry of the experiments (one module per figure/table/ablation).

Each module of this package defines ``NAME`` (the name used by ``repro run``
and by the make target), ``DESCRIPTION`` (one line), ``DEFAULT_SEED`` and
``run(ctx: RunContext) -> dict`` (a summary of measured numbers, recorded in
``run.json``).  The registry finds the modules by themselves: adding an
experiment is adding a module, nothing else to edit.
"""

from __future__ import annotations

import importlib
import logging
import pkgutil
import time
from dataclasses import dataclass, field
from pathlib import Path
from types import ModuleType
from typing import Any

from repro.errors import NotFoundError
from repro.results import fingerprint
from repro.results.progress import interactive
from repro.results.runinfo import write_run_json
from repro.results.threads import pin_threads

log = logging.getLogger(__name__)


@dataclass
class RunContext:
    """What an experiment receives.

    Attributes:
        name: experiment name.
        results_dir: directory of its tables (``<out>/paper_results/<slug>``).
        figures_dir: directory of its figures (``<out>/figures``).
        quick: reduced configuration for tests and CI (whole path, small sizes).
        seed: seed of every random generator of the run.
        show_progress: whether progress bars are shown.
        config: filled by the experiment with every setting that changes results.
    """

    name: str
    results_dir: Path
    figures_dir: Path
    quick: bool = False
    seed: int = 0
    show_progress: bool = False
    config: dict[str, Any] = field(default_factory=dict)

    def figure(self, filename: str) -> Path:
        """Path of a figure; quick runs get a ``_quick`` suffix."""
        p = Path(filename)
        if self.quick:
            p = p.with_name(p.stem + "_quick" + p.suffix)
        return self.figures_dir / p


def _modules() -> dict[str, ModuleType]:
    found = {}
    for info in pkgutil.iter_modules(__path__):
        if info.name.startswith("_"):
            continue
        mod = importlib.import_module(f"{__name__}.{info.name}")
        if hasattr(mod, "NAME") and hasattr(mod, "run"):
            found[mod.NAME] = mod
    return found


def names() -> list[str]:
    """Names of all registered experiments, sorted."""
    return sorted(_modules())


def describe() -> dict[str, str]:
    """Name -> one-line description of every experiment."""
    return {n: m.DESCRIPTION for n, m in sorted(_modules().items())}


def get(name: str) -> ModuleType:
    """The module of experiment ``name``; raises :class:`NotFoundError` listing the valid ones."""
    mods = _modules()
    if name not in mods:
        raise NotFoundError("experiment", name, mods)
    return mods[name]


def slug(name: str) -> str:
    """Directory name of an experiment's results: ``bspline-hull`` -> ``bspline_hull``."""
    return name.replace("-", "_")


def script_path(name: str) -> Path:
    """The thin script of experiment ``name`` (``experiments/<slug>.py``; may not exist)."""
    return fingerprint.ROOT / "experiments" / f"{slug(name)}.py"


def run_json_path(name: str, out: Path | str = ".", quick: bool = False) -> Path:
    """Where experiment ``name`` writes its ``run.json``.

    By default ``<out>/paper_results/<slug>[_quick]/run.json``; a module may set
    ``RESULTS_DIR`` (a shared directory, e.g. ``"ablations"``) and ``RUN_JSON`` (the
    file name there, e.g. ``"motion_2d.run.json"``) so that several experiments share
    one results directory without their run records colliding.
    """
    mod = get(name)
    sub = getattr(mod, "RESULTS_DIR", slug(name)) + ("_quick" if quick else "")
    return Path(out) / "paper_results" / sub / getattr(mod, "RUN_JSON", "run.json")


def run(name: str, out: Path | str = ".", quick: bool = False, seed: int | None = None,
        show_progress: bool | None = None) -> dict[str, Any]:
    """Run experiment ``name`` writing under ``out`` and return its summary.

    Tables go to ``out/paper_results/<slug>/`` (``<slug>_quick`` for quick runs,
    so a quick run never overwrites the committed full results; or the module's
    ``RESULTS_DIR``), figures to ``out/figures/``, and ``run.json`` next to the tables
    (:func:`run_json_path`), with the fingerprints of the code, scenarios and data
    the run started from (:mod:`repro.results.fingerprint`) and the thread counts,
    fixed here (:func:`repro.results.threads.pin_threads`).
    """
    mod = get(name)
    pin_threads()
    prints = fingerprint.record(mod.__name__, script_path(name))
    out = Path(out)
    seed = getattr(mod, "DEFAULT_SEED", 0) if seed is None else int(seed)
    record = run_json_path(name, out, quick)
    results_dir = record.parent
    ctx = RunContext(name=name, results_dir=results_dir, figures_dir=out / "figures",
                     quick=quick, seed=seed,
                     show_progress=interactive() if show_progress is None else show_progress)
    results_dir.mkdir(parents=True, exist_ok=True)
    ctx.figures_dir.mkdir(parents=True, exist_ok=True)
    started = time.time()
    log.info("running %s%s (seed %d): tables to %s, figures to %s", name,
             " (quick)" if quick else "", seed, results_dir, ctx.figures_dir)
    summary = mod.run(ctx) or {}
    path = write_run_json(results_dir, name, {"quick": quick, **ctx.config}, seed, started,
                          summary, filename=record.name, fingerprints=prints)
    log.info("%s done in %.1f s: %s", name, time.time() - started, path)
    return summary
