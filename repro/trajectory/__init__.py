"""The trajectory layer: the motion file and the exact functions of a motion.

Below the motion and the verification (both read and write it):

* :mod:`~repro.trajectory.file`: :class:`Trajectory`, :func:`load`, :func:`from_solution`
  (format version 2, JSON Schema ``schema.json`` checked by
  :mod:`~repro.trajectory.schema`; version 1 files still read);
* :mod:`~repro.trajectory.tolerances`: the tolerances of the verdict, stated once;
* :mod:`~repro.trajectory.contacts`: the contacts of a file per phase (closed-form maps,
  frames, minimal coordinates), :mod:`~repro.trajectory.ramps`: the β-ramp rule;
* :mod:`~repro.trajectory.forces`: the optimiser's force polynomials (``forces.json``);
* :mod:`~repro.trajectory.functions`: Γ(t), F(t), drift(t), distances(t), q(t), q̇(t) of
  a motion on floats, numpy jets and interval jets (certificates, margin loops).
"""

from repro.trajectory.file import (
    BASE_COORDINATES,
    BASE_DESCRIPTIONS,
    FORMAT,
    VERSION,
    Trajectory,
    from_solution,
    load,
    robot_record,
)

__all__ = ["BASE_COORDINATES", "BASE_DESCRIPTIONS", "FORMAT", "VERSION", "Trajectory",
           "from_solution", "load", "robot_record"]
