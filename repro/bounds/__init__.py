"""Continuous constraints: bounds of a function of time on intervals, enclosures, certificates.

Modules, in dependency order (each imports only those before it, and
:mod:`repro.scalars` / :mod:`repro.curves` below):

* :mod:`repro.bounds.arguments`: durations, interval edges, orders, limits;
* :mod:`repro.bounds.bernstein`: power <-> Bernstein conversion, enclosures (Eqs. 3-6);
* :mod:`repro.bounds.functions`: :class:`TimeFunction`, the contract of the
  bounded quantities (floats, time jets, interval time jets);
* :mod:`repro.bounds.evaluators`: the interface (:class:`Evaluator`) and the
  grid, Taylor-Bernstein (the paper) and Chebyshev-Bernstein methods;
* :mod:`repro.bounds.enclosure`: Taylor-model enclosures (:func:`enclose`);
* :mod:`repro.bounds.taylor_model`: the rigorous evaluator :class:`TaylorModel`;
* :mod:`repro.bounds.certificate`: :func:`certify`, :func:`certificate_summary`;
* :mod:`repro.bounds.margins`: remainder margins and the certified margin loop;
* :mod:`repro.bounds.splines`: a B-spline as a function of (interval) time jets;
* :mod:`repro.bounds.registry`: the methods by name (:data:`METHODS`,
  :func:`make_evaluator`, :func:`register`).

Every evaluator has ``bounds(f, duration) -> (lo, hi)`` of shape
``(n_intervals, dim)`` and ``constraint_values(f, duration, lower, upper) ->
g`` (g <= 0), with ``f`` called once on a batch of times (array ``(m,)`` or
time jet ``(m,)``) and returning ``(m, dim)`` or ``(m,)``.
"""

from repro.bounds.arguments import make_edges
from repro.bounds.certificate import VERDICTS, certificate_summary, certify
from repro.bounds.enclosure import TaylorModelEnclosure, enclose
from repro.bounds.evaluators import ChebyshevBernstein, Evaluator, GridSampling, TaylorBernstein
from repro.bounds.functions import TimeFunction
from repro.bounds.margins import (
    MarginLoopResult,
    certified_margin_loop,
    margin_constraint_values,
    remainder_margin,
    tightened_limits,
)
from repro.bounds.registry import EVALUATORS, METHODS, Method, make_evaluator, register
from repro.bounds.splines import spline_of_time
from repro.bounds.taylor_model import TaylorModel

__all__ = [
    "EVALUATORS",
    "METHODS",
    "VERDICTS",
    "ChebyshevBernstein",
    "Evaluator",
    "GridSampling",
    "MarginLoopResult",
    "Method",
    "TaylorBernstein",
    "TaylorModel",
    "TaylorModelEnclosure",
    "TimeFunction",
    "certificate_summary",
    "certified_margin_loop",
    "certify",
    "enclose",
    "make_edges",
    "make_evaluator",
    "margin_constraint_values",
    "register",
    "remainder_margin",
    "spline_of_time",
    "tightened_limits",
]
