"""Side-by-side comparisons with peer tools (issue 11): problems, export, verification.

``repro.peers`` never imports a peer tool at import time: :mod:`repro.peers.drake`
imports ``pydrake`` (optional dependency group ``peers``) inside its functions,
and :func:`repro.peers.drake.available` says whether it is installed.

Modules: :mod:`~repro.peers.problems` (the fixed-base problems, defined once),
:mod:`~repro.peers.urdf` (URDF writer from the Pinocchio model repro uses),
:mod:`~repro.peers.verify` (one independent
verification for every solution: Pinocchio on a dense grid, certificate),
:mod:`~repro.peers.drake` (Drake's ``KinematicTrajectoryOptimization``).
The ``repro`` side is the one motion core (:mod:`repro.motion`) on a fixed-base scenario
of the problem
(:mod:`repro.studies._peer_core`).
"""

from repro.peers.problems import PeerProblem, ankle_rooted_chain, get, names
from repro.peers.solution import PeerSolution

__all__ = ["PeerProblem", "PeerSolution", "ankle_rooted_chain", "get", "names"]
