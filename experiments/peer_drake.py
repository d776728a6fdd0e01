"""Issue 11: side by side with Drake's KinematicTrajectoryOptimization.

Paper claim (§1): torque limits enforced through Taylor-Bernstein enclosures
hold along the whole motion, unlike limits imposed at sample times.  Drake
imposes effort bounds at N normalised times (AddEffortBoundsAtNormalizedTimes);
repro uses the paper's rows (taylor) and their rigorous version (taylor_model).
Writes paper_results/peer_drake/{results,summary}.{csv,md}, run.json and
figures/peer_drake_{torques,sweep}.png.  Needs the optional group: pip install -e '.[peers]'.
"""

import sys

from repro.app.cli import main

sys.exit(main(["run", "peer-drake", *sys.argv[1:]]))
