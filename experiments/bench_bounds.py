"""Benchmark for component 2 (paper §1, Eqs. 2-5): cost of bounds at matched accuracy.

On planar-arm torques along random B-spline trajectories: the grid density
needed to reach the worst-case under-estimation of order-4 Taylor-Bernstein
and Chebyshev-Bernstein, and the ratio of evaluation counts and wall time at
that matched accuracy; the cost of rigorous Taylor-model certificates relative
to the paper's bound (when repro.bounds.TaylorModel exists).
Writes paper_results/bench_bounds/{results,matched}.{csv,md} and run.json.
"""

import sys

from repro.app.cli import main

sys.exit(main(["run", "bench-bounds", *sys.argv[1:]]))
