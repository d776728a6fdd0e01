"""Component 1 (paper §1, first paragraph): B-spline convex-hull joint limits.

Claim: bounding the control points of q and of q̇ by the joint limits
guarantees the position and velocity limits along the whole motion.
Writes paper_results/bspline_hull/{results,refinement}.{csv,md}, run.json and
figures/bspline_hull_{trajectory,violation,refinement}.png: limits on the
control points (paper), after k = 1, 2, 3 knot-insertion levels (extension) and
at N sampled times (baseline), with true violations from the exact range.
"""

import sys

from repro.app.cli import main

sys.exit(main(["run", "bspline-hull", *sys.argv[1:]]))
