"""Ablations (issue 10): one table and one figure per ablation, resumable sweeps.

Runs the ablation experiments (``repro list``: ablation-*): continuous-bound
settings (Taylor order 2-6 x intervals x expansion point; Taylor-Bernstein, the
paper's Eqs. 2-5, versus Chebyshev-Bernstein versus Taylor models), the QP backend
for the contact-force recomputation, μ and β/α of Eq. 9 on the closed form, and
one-factor ablations of the quick 2D flexing motion (incl. Eq. 6 taken literally).
``--only ablation-flexing``: the HRP-2 grids on the 3D flexing motion (Taylor order x
intervals, derivative path, μ, β; ``make ablations-hrp2``, part of ``make paper``).
Writes paper_results/ablations/<name>.{csv,md} and figures/ablations_<name>.png.

Options (the rest goes to ``repro run``, e.g. --quick, --out DIR):
  --jobs N          worker processes per sweep (default 2)
  --dask ADDRESS    run the sweeps' cases on a Dask cluster (pip install 'repro[cluster]')
  --only NAME ...   some ablations only
  --fresh           recompute: remove the sweeps' results files first (else resume)
"""

import argparse
import os
import sys
from pathlib import Path

from repro.app.cli import main

ABLATIONS = ["ablation-bounds", "ablation-contact-qp", "ablation-contact-weights",
             "ablation-motion-2d"]
#: the HRP-2 grids (3D solves of 2-6 min each): ``--only ablation-flexing``, in make paper
HRP2 = ["ablation-flexing"]
SHORT = {"ablation-bounds": "bounds", "ablation-contact-qp": "contact_qp",
         "ablation-contact-weights": "contact_weights", "ablation-motion-2d": "motion_2d",
         "ablation-flexing": "flexing"}

p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
p.add_argument("--jobs", type=int, default=2)
p.add_argument("--dask", default=None)
p.add_argument("--only", nargs="*", default=None, choices=ABLATIONS + HRP2)
p.add_argument("--fresh", action="store_true")
args, rest = p.parse_known_args()
os.environ["REPRO_JOBS"] = str(args.jobs)
if args.dask:
    os.environ["REPRO_DASK"] = args.dask
out = Path(rest[rest.index("--out") + 1]) if "--out" in rest else Path(".")
rc = 0
for name in args.only or ABLATIONS:
    if args.fresh:
        d = out / "paper_results" / ("ablations_quick" if "--quick" in rest else "ablations")
        for f in (d / f"{SHORT[name]}.csv", d / f"{SHORT[name]}.md"):
            f.unlink(missing_ok=True)
    rc = max(rc, main(["run", name, *rest]))
sys.exit(rc)
