"""§3 comparison on the 2D cases (reconstructions of the Humanoids 2010 cases).

Writes paper_results/motion_2d/results.{csv,md} (tidy: scenario, constraint_method,
parameters, solve time, iterations, cost, status, verified violations, certificate,
drift, dynamic-ness), run.json and figures/motion_2d_comparison.png.  Claim tested:
continuous constraints (Taylor + Bernstein, Eqs. 2-5) versus sampled ones: the grid
misses violations between samples, Taylor-Bernstein only by its remainder, Taylor
models never (certified).
"""

import sys

from repro.app.cli import main

sys.exit(main(["run", "motion-2d", *sys.argv[1:]]))
