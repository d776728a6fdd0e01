"""§3 / Fig. 1 with every method (``make paper``), and the tractability table.

Taylor, chebyshev, grid and taylor_model on HRP-2 and the paper's method on
Talos, plus the tractability table (issue 9 §2), on the coarse scenario
variant as :mod:`repro.studies.flexing`.  Outputs under
``paper_results/flexing_full/`` and ``figures/flexing_full_*.png``.
"""

from __future__ import annotations

from repro.studies import flexing

NAME = "flexing-full"
DESCRIPTION = ("§3 / Fig. 1, every method: hrp2 taylor / chebyshev / grid / taylor_model "
               "and talos taylor, verified; tractability table (long)")
DEFAULT_SEED = 0


def run(ctx) -> dict:
    """Solve, verify and draw every configuration (quick: those of the flexing quick run)."""
    if ctx.quick:
        return flexing.run_tier(ctx, flexing.QUICK_CONFIGURATIONS, coarse=True,
                                prefix="flexing_full", tractable=False)
    return flexing.run_tier(ctx, flexing.FULL_CONFIGURATIONS, coarse=True,
                            prefix="flexing_full", tractable=True)
