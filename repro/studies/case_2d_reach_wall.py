"""The 2D case study `2d-reach-wall`: one solve with the paper's method, verified.

A reconstruction of the Humanoids 2010 companion paper's case (its text is
not public): one solve of experiments/scenarios/2d-reach-wall.toml with the
paper's method (Taylor order 4), verified; figures of the motion, joint
angles, torques with per-interval bounds and contact forces.
"""

from __future__ import annotations

from repro.studies._motion_cases import run_case

NAME = "2d-reach-wall"
DESCRIPTION = "2D case study reach-wall on hrp2_2d: solve, verify, figures (reconstruction)"
DEFAULT_SEED = 0


def run(ctx) -> dict:
    """Solve, verify and draw the case; returns the summary."""
    return run_case(ctx, NAME)
