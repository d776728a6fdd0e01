"""Physical replay of planned motions in a simulator (issue 19 items 3-4).

* :mod:`~repro.replay.plan`: the planned motion at the control rate (the one adapter to
  :mod:`repro.trajectory` and :mod:`repro.verification`);
* :mod:`~repro.replay.environment`: floor and the table / wall boxes from the contacts;
* :mod:`~repro.replay.sim`: the MuJoCo model (robot from URDF, contact geometry, torque
  limits, 1 ms step), its state mapping and its check against Pinocchio;
* :mod:`~repro.replay.executors`: feed-forward, feed-forward + joint PD, whole-body QP;
* :mod:`~repro.replay.rollout`: runs an executor on the simulator and logs the run;
* :mod:`~repro.replay.metrics`: tracking, slip, cone, force, saturation, contact and fall
  metrics of a run against its plan.
"""
