"""Shared by the ablation experiments: where their tables go, how their sweeps are run.

Every ablation writes its table to ``<out>/paper_results/ablations/<short>.csv``
(``ablations_quick`` for quick runs; resumable sweep files, see
:mod:`repro.sweeps`) with a markdown twin, its figure to
``figures/ablations_<short>.png``; ``run.json`` stays where the registry puts it
(``paper_results/ablation_<short>/``) with the configuration and the sweep counts.
"""

from __future__ import annotations

import functools
from pathlib import Path

from repro.studies import RunContext


def table_path(ctx: RunContext, short: str) -> Path:
    """``<out>/paper_results/ablations[_quick]/<short>.csv``."""
    d = ctx.results_dir.parent / ("ablations_quick" if ctx.quick else "ablations")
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
