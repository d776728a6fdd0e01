"""Benchmark bench-contact (paper §2, Eqs. 8-15): closed form vs QP vs SOCP.

Claim: the contact forces are the analytical minimiser of Eq. 9 and must then
satisfy Eq. 8.  Writes paper_results/bench_contact/{results,coverage,rates,
continuous}.{csv,md}, rows.csv, REPORT.md and run.json: per-method success rate,
true-cone violation, Newton-Euler residual, distance to the SOCP optimum and
runtime on a test set of HRP-2/Talos/2D stances; the CoM region usable by the
closed form; soundness of the continuous Eq. 8 certificates; solve rates.
"""

import sys

from repro.app.cli import main

sys.exit(main(["run", "bench-contact", *sys.argv[1:]]))
