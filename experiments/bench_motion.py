"""Benchmark bench-motion (issue 20): where a motion solve spends its time.

Per case (2D quick/full, HRP-2 quick with taylor / chebyshev / taylor_model, HRP-2 at the
scenario's resolution with taylor_model and taylor): status, iterations, wall times,
per-iteration split (function evaluations, linear algebra, callbacks), factorisations,
rows imposed vs total, the verdict, one evaluation's split per evaluator, and the ratio to
the pre-core motion stacks (revision e8b79ab, extracted from the repository's history and
run in the same session).  Writes paper_results/bench_motion/{results,split,ratios}.csv.
"""

import sys

from repro.app.cli import main

sys.exit(main(["run", "bench-motion", *sys.argv[1:]]))
