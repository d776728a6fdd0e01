"""Fig. 1 and §3 with every constraint method (part of `make paper`, long).

Writes paper_results/flexing_full/ (results table, one trajectory per configuration,
tractability.csv: rows, Jacobian size and time per IPOPT iteration of the exchange
method vs every collision row, fewer longer intervals, L-BFGS) and
figures/flexing_full_*.png.  Claim tested: §3 (see experiments/flexing.py).
"""

import sys

from repro.app.cli import main

sys.exit(main(["run", "flexing-full", *sys.argv[1:]]))
