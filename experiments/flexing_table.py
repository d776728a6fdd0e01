"""Flexing with the table as an obstacle (issue 18 item 3): distance rows vs none.

Writes paper_results/flexing_table/{results,clearance}.{csv,md}, the trajectories of
both modes (paper_results/flexing_table/{exchange,none}/trajectory.json), run.json and
figures/flexing_table_clearance.png.  Claim exercised: with the robot–environment
distance rows a body that enters the table without them stays out of it.
"""

import sys

from repro.app.cli import main

sys.exit(main(["run", "flexing-table", *sys.argv[1:]]))
