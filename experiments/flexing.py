"""Fig. 1 and §3 of the paper: the humanoid leans both hands on a table and comes back.

Writes paper_results/flexing/results.{csv,md} (tidy: robot, constraint_method,
parameters, solve time, iterations, time per iteration split into function
evaluations and linear algebra, cost, status, verified violations, certificate,
drift, dynamic-ness, peak memory), one trajectory per configuration
(paper_results/flexing/<robot>_<method>/trajectory.json, re-verifiable with
`repro verify`), run.json, and figures/flexing_*.png (snapshots as in Fig. 1,
joints, torques with per-interval bounds, contact forces closed form / QP / SOCP,
comparison).  Claim tested (§3): a dynamic multi-contact motion of this kind can be
generated with continuous constraints and closed-form contact forces on the
full-body model.
"""

import sys

from repro.app.cli import main

sys.exit(main(["run", "flexing", *sys.argv[1:]]))
