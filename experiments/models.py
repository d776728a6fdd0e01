"""Robot models in their key postures (figures/models_<robot>.png) and their
parameter tables with sources (paper_results/models/).

Paper claim supported: §3 / Fig. 1 use HRP-2 (floating base + 30 joints); the
paper publishes no model parameters, so this experiment documents the
reconstruction that every later experiment runs on.
"""

import sys

from repro.app.cli import main

sys.exit(main(["run", "models", *sys.argv[1:]]))
