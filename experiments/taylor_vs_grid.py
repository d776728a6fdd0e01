"""Component 2 (paper §1, Eqs. 2-6): Taylor polynomial bounds versus time-grid sampling.

Claim: approximating a quantity on each interval by its n-order Taylor
polynomial (Eq. 2), converting it to the Bernstein basis (Eqs. 3-4) and taking
the min/max of the coefficients (Eq. 5) gives conservative bounds of the
quantity over the whole interval.  Measured against grid sampling,
Chebyshev-Bernstein and (if present) rigorous Taylor models on analytic
functions and planar-arm torques: under-/over-estimation, cost, miss rate over
random trajectories, convergence slopes.
Writes paper_results/taylor_vs_grid/{results,missrate,convergence}.{csv,md},
findings.md, run.json and figures/taylor_vs_grid_{interval,pareto,missrate,convergence}.png.
"""

import sys

from repro.app.cli import main

sys.exit(main(["run", "taylor-vs-grid", *sys.argv[1:]]))
