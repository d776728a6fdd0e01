"""Issue 19 (reduced size, part of ``make all``): the committed motions in MuJoCo with
nominal physics and no sweeps; paper_results/replay_nominal/, figures/replay_nominal_*."""

import sys

from repro.app.cli import main

sys.exit(main(["run", "replay-nominal", *sys.argv[1:]]))
