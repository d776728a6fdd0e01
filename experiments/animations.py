"""Issue 19: an HTML page (meshcat, self-contained) and a GIF of every committed motion
(paper_results/**/trajectory.json) in figures/animations/, with figures/animations/index.md.

    python experiments/animations.py [--jobs N] [--only NAME ...]
"""

import argparse
import sys
from pathlib import Path

from repro.errors import ReproError
from repro.viz import collection

ROOT = Path(__file__).resolve().parents[1]

if __name__ == "__main__":
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--jobs", type=int, default=1)
    p.add_argument("--only", nargs="*", default=None, help="animation names (see index.md)")
    a = p.parse_args()
    try:
        recs = collection.run(ROOT / "paper_results", ROOT / "figures" / "animations", a.jobs,
                              a.only)
    except ReproError as exc:
        print(f"animations: error: {exc}", file=sys.stderr)
        sys.exit(2)
    print(f"{len(recs)} animations written to figures/animations/")
