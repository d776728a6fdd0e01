"""Figures contact-forces (paper §2, Eqs. 8-15, and §3 Fig. 1): closed-form contact forces.

Claim: the contact forces are the analytical minimiser of Eq. 9 and must satisfy
Eq. 8 along the motion.  Writes figures/contact_forces_{motion,violations,weights}.png
and paper_results/contact_forces/{results,summary,violations,weights}.{csv,md},
run.json: forces along a flexing-like HRP-2 motion (closed form, QP, SOCP, with
μF_n), closed-form Eq. 8 violations vs μ and β/α on the bench-contact test set,
and how β/α move load between feet and hands.
"""

import sys

from repro.app.cli import main

sys.exit(main(["run", "contact-forces", *sys.argv[1:]]))
