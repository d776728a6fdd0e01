"""Shared by the ablation experiments: where their tables go, how their sweeps are run.

Every ablation writes its table to ``<out>/paper_results/ablations/<short>.csv``
(``ablations_quick`` for quick runs; resumable sweep files, see
:mod:`repro.results.sweeps`) with a markdown twin, its run record ``<short>.run.json``
(configuration, seed, sweep counts) beside them, its figure to
``figures/ablations_<short>.png``.  An ablation module declares
``RESULTS_DIR = RESULTS_DIR`` and ``RUN_JSON = run_json("<short>")``
(:func:`repro.studies.run_json_path`).
"""

from __future__ import annotations

import functools
from pathlib import Path

from repro.studies import RunContext

#: the results directory every ablation shares (``paper_results/ablations[_quick]``)
RESULTS_DIR = "ablations"


def run_json(short: str) -> str:
    """File name of an ablation's run record in :data:`RESULTS_DIR`."""
    return f"{short}.run.json"


def table_path(ctx: RunContext, short: str) -> Path:
    """``<out>/paper_results/ablations[_quick]/<short>.csv``."""
    d = ctx.results_dir
    if d.name != RESULTS_DIR + ("_quick" if ctx.quick else ""):
        raise RuntimeError(f"{ctx.name}: an ablation module must set RESULTS_DIR = "
                           f"{RESULTS_DIR!r} (its results directory is {d})")
    d.mkdir(parents=True, exist_ok=True)
    return d / f"{short}.csv"


def figure_path(ctx: RunContext, short: str) -> Path:
    """``figures/ablations_<short>[_quick].png``."""
    return ctx.figure(f"ablations_{short}.png")


def contact_test_set(quick: bool, seed: int):
    """The bench-contact test set (cached per process: the postures are IK solves)."""
    return _contact_test_set(bool(quick), int(seed))


@functools.lru_cache(maxsize=4)
def _contact_test_set(quick: bool, seed: int):
    import numpy as np

    from repro.studies.bench_contact import build_test_set

    problems, info = build_test_set(quick, np.random.default_rng(seed))
    return problems, info


def with_weights(problem, mu: float, beta_hands: float, alpha: float) -> list:
    """The contacts of a test-set problem with another μ, β of the hand contacts and α.

    Hand contacts: 3D contacts whose name contains ``hand``; in the planar
    ``2d_feet_hand`` stance, the last contact (the hand point on the table).
    """
    from dataclasses import replace

    out = []
    n = len(problem.contacts)
    for i, c in enumerate(problem.contacts):
        hand = ("hand" in c.name) if not problem.planar else (
            problem.stance == "2d_feet_hand" and i == n - 1)
        out.append(replace(c, mu=float(mu), beta=float(beta_hands) if hand else 1.0,
                           alpha=float(alpha)))
    return out
