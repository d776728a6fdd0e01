"""Motion generation (the problem of the paper, Eq. 1): ONE transcription for planar,
spatial and fixed-base robots.

Data flow (one module per step, imports go down this list only):

* :mod:`~repro.motion.scenario` — a motion declared as data (TOML) -> ``Scenario``;
* :mod:`~repro.motion.problem` — ``build(scenario)`` -> an inspectable ``Problem``: the
  robot and its contact model (:mod:`repro.contact.models`: the dimension lives there),
  the B-spline, the intervals, the contacts and their closed-form stance maps, the
  per-interval polynomial evaluators (:mod:`repro.dynamics`);
* :mod:`~repro.motion.families` — each limit as a row family (values, Jacobian pattern,
  bounds, scaling, labels);
* :mod:`~repro.motion.transcription` — the families stacked into one sparse scaled NLP,
  its cost and its Gauss–Newton Hessian;
* :mod:`~repro.motion.ipopt` — the one IPOPT driver (callbacks, options, ``Solution``,
  the success rule);
* :mod:`~repro.motion.solve` — the outer loops (continuation, exchange, the taylor_model
  margin loop, multi-start) and the recovery stages after a failed direct solve;
* :mod:`~repro.motion.diagnosis` — why a solve failed: the elastic (ℓ1 slack per row
  group) variant of the transcription, the least violation per family / interval /
  output in physical units, feasible-from-there vs looks-infeasible, key-posture checks;
* :mod:`~repro.motion.guesses` — initial guesses that satisfy the contacts (IK with
  static balance at the Greville abscissae);
* :mod:`~repro.motion.pipeline` — build -> solve -> trajectory file
  (:mod:`repro.trajectory`) -> verification (:mod:`repro.verification`).

:func:`repro.motion.pipeline.run_scenario` does the whole chain.
"""

import importlib as _importlib

#: The public modules of the package, in data-flow order (loaded on first access, so that
#: ``import repro.motion`` stays cheap and the lower layers' lazy imports see no cycle).
__all__ = ["scenario", "problem", "families", "transcription", "ipopt", "solve", "pipeline",
           "margins", "weights", "qp_forces"]


def __getattr__(name: str):
    """``repro.motion.<module>`` for the modules of :data:`__all__` (PEP 562)."""
    if name in __all__:
        return _importlib.import_module(f"{__name__}.{name}")
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
