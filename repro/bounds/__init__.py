"""Continuous-constraint evaluators (grid, Taylor-Bernstein, Chebyshev-Bernstein, ...).

All share one interface (see :mod:`repro.bounds.evaluators`):
``bounds(f, duration) -> (lo, hi)`` of shape ``(n_intervals, dim)`` and
``constraint_values(f, duration, lower, upper) -> g`` (g <= 0), with ``f``
called once on a batch of times (array ``(m,)`` or time jet ``(m,)``) and
returning ``(m, dim)`` or ``(m,)``.  ``make_evaluator(method, **params)``
builds one by name from ``EVALUATORS``; ``register(name, cls)`` adds a method.
"""

# ruff: noqa: F401
from repro.bounds.evaluators import (
    ChebyshevBernstein,
    Evaluator,
    GridSampling,
    TaylorBernstein,
    make_edges,
)
from repro.bounds.registry import EVALUATORS, make_evaluator, register
from repro.bounds.taylor_model import (
    TaylorModel,
    certificate_summary,
    certified_margin_loop,
    certify,
    margin_constraint_values,
    remainder_margin,
    tightened_limits,
)

register("taylor_model", TaylorModel)  # rigorous: Taylor polynomial + Lagrange remainder
