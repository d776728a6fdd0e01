"""The independent verification of a motion file: one verification for every robot.

* :mod:`~repro.verification.verify`: :func:`verify` (the entry point) and the names the
  pipeline and studies import;
* :mod:`~repro.verification.sampler`: the dense Pinocchio sampler (>= 1 kHz, knots, both
  sides of every force discontinuity);
* :mod:`~repro.verification.families`: one dense check and one certificate per family
  (position, velocity, torque, unilaterality, friction, drift, collision, environment);
* :mod:`~repro.verification.provenance`: the solve record, the model fingerprint and
  limits, the comparison with a scenario;
* :mod:`~repro.verification.result`: :class:`Verification`, the one verdict and its table;
* :mod:`~repro.verification.balance`: SOCP balance check, CoP margins (diagnostics);
* :mod:`~repro.verification.forces`: the optimiser's forces of a ``qp_forces`` motion;
* :mod:`~repro.verification.dynamic`: what makes a motion dynamic;
* :mod:`~repro.verification.spatial`: the former 3D names (views of the above).
"""
