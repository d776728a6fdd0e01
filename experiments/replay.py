"""Issue 19 items 3-4: the committed motions executed in MuJoCo (``make replay``).

Writes paper_results/replay/{results,contacts,check}.{csv,md}, results.md (the item-4
verdict from the numbers), run.json and figures/replay_*.{png,pdf}.  Claim tested
physically: motions whose limits hold at every instant (the paper's continuous
constraints, Eq. 8 for all t) are executable, where motions constrained only at
samples may slip or fall.
"""

import sys

from repro.app.cli import main

sys.exit(main(["run", "replay", *sys.argv[1:]]))
