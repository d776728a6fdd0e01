"""repro: reproduction of Lengagne, Mathieu, Kheddar, Yoshida (RSJ 2010),
"Multi-Contact Motion Generation: Continuous Constraints and Contact Forces".

Components (bottom layer, no dependency on the layers above):
``bspline`` (trajectories, convex-hull limits), ``taylor`` / ``bernstein`` /
``intervals`` (polynomial bounds), ``continuous`` (continuous-constraint
evaluators), ``models``, ``dynamics``, ``contact``.  ``motion`` assembles them;
``studies`` and ``cli`` are the face (experiments, reports).
"""

__version__ = "0.1.0"
