"""Closed-form contact forces versus forces as decision variables on the 2D cases.

Writes paper_results/forces_2d/results.{csv,md} (per case and force model: status,
solve time, iterations, cost, the closed-form verification, the verification of the
optimiser's forces: balance residual, cones, torques with the re-balanced forces and
their certificate), the trajectories and force files, run.json,
figures/forces_2d_comparison.png and figures/forces_2d_flexing_forces.png.  Paper claim
concerned: the contact forces are computed in closed form from the stance and D2
(Eqs. 9-15) instead of being decision variables; the forces-as-variables NLP
(issue 8 §1) is an extension, no number in the paper.
"""

import sys

from repro.app.cli import main

sys.exit(main(["run", "forces-2d", *sys.argv[1:]]))
