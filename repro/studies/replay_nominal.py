"""``replay-nominal`` (in ``make all``): :mod:`repro.studies.replay` without the sweeps.

Every committed motion, every executor, both surface modes, nominal physics; outputs
under ``paper_results/replay_nominal/`` and ``figures/replay_nominal_*``.  The full
experiment with the sweeps of μ, mass and delay is ``make replay``.
"""

from __future__ import annotations

from repro.studies import replay

NAME = "replay-nominal"
DESCRIPTION = ("issue 19 (reduced, in make all): the committed motions in MuJoCo, "
               "FF / FF+PD / whole-body QP, nominal physics, no sweeps")
DEFAULT_SEED = replay.DEFAULT_SEED


def run(ctx) -> dict:
    """Replay every committed motion nominally; write the tables and figures."""
    return replay.run_config(ctx, replay.QUICK if ctx.quick else replay.NOMINAL)
