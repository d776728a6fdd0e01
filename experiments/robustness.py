"""Robustness study (issue 17): the shipped cases under a user's perturbations (obstacle
height and distance ±15 cm, duration x0.7-x1.5, mu 0.2-0.8), solved with the paper's
method and the solver's recovery stages, verified, every failure diagnosed.

Writes paper_results/robustness/robustness.{csv,md}, run.json and figures/robustness.png
(resumable: an interrupted run continues; ``--fresh`` starts over).  Options:
  --jobs N   worker processes (default 1)
  --fresh    remove the results file first
the rest goes to ``repro run`` (e.g. --quick, --out DIR).
"""

import argparse
import os
import sys
from pathlib import Path

from repro.app.cli import main

p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
p.add_argument("--jobs", type=int, default=1)
p.add_argument("--fresh", action="store_true")
args, rest = p.parse_known_args()
os.environ["REPRO_JOBS"] = str(args.jobs)
if args.fresh:
    out = Path(rest[rest.index("--out") + 1]) if "--out" in rest else Path(".")
    sub = "robustness_quick" if "--quick" in rest else "robustness"
    (out / "paper_results" / sub / "robustness.csv").unlink(missing_ok=True)
sys.exit(main(["run", "robustness", *rest]))
