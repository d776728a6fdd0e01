"""2D case study `2d-sit-to-stand` (a reconstruction of the Humanoids 2010 companion paper's case).

Writes paper_results/2d_sit_to_stand/{results,violations,families}.{csv,md}, trajectory.{json,npz},
run.json and figures/2d_sit_to_stand_{snapshots,joints,torques,forces}.png.  Claim exercised:
a dynamic multi-contact motion is generated with continuous torque limits (Eqs. 2-5)
and closed-form contact forces (Eqs. 9-15) within their friction cones (Eq. 8).
"""

import sys

from repro.app.cli import main

sys.exit(main(["run", "2d-sit-to-stand", *sys.argv[1:]]))
