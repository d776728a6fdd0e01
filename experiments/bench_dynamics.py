"""Benchmark bench-dynamics (issue 6): inverse dynamics over generic scalars and jets,
and the derivative paths the optimiser needs (paper Eq. 2 and Eq. 7: Taylor
polynomials of the torques and of the free-dynamics wrench D2 per interval).

Writes paper_results/bench_dynamics/results.{csv,md}, run.json and
figures/bench_dynamics_times.png: generic RNEA versus pin.rnea, numpy-jet RNEA of
order 2/4/6 on all intervals, and for each derivative path (chebyshev from
Pinocchio, CasADi jets in the VM, numpy jets) the time of values and of
values + Jacobian, the build time and the peak memory, against the targets
20 ms, 2 min and 4 GB.  The paper gives no timing for its C++ model function.
"""

import sys

from repro.app.cli import main

sys.exit(main(["run", "bench-dynamics", *sys.argv[1:]]))
