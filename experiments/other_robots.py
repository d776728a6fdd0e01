"""Beyond the paper: flexing on g1 and icub, a quadruped step on go2 (issue 18).

Writes paper_results/other_robots/results.{csv,md} (scenario, robot, status,
status_class, verdict, iterations, cost, verified violations, certificate), one
trajectory per scenario (paper_results/other_robots/<scenario>/trajectory.json,
re-verifiable with `repro verify`), run.json, and figures/other_robots_joints.png.
Claim exercised: the method (continuous constraints, closed-form contact forces) is
not specific to HRP-2 or to humanoids.
"""

import sys

from repro.app.cli import main

sys.exit(main(["run", "other-robots", *sys.argv[1:]]))
