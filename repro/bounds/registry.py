"""Registry of the continuous-constraint evaluators, by method name.

``make_evaluator("taylor", order=4, intervals=16)`` builds one; an unknown name
raises :class:`repro.errors.NotFoundError` listing the methods.  A new method
is added with :func:`register` (e.g. ``register("taylor_model", TaylorModel)``).
"""

from __future__ import annotations

from repro.bounds.evaluators import ChebyshevBernstein, Evaluator, GridSampling, TaylorBernstein
from repro.errors import InputError, NotFoundError

EVALUATORS: dict[str, type] = {
    "grid": GridSampling,
    "taylor": TaylorBernstein,
    "chebyshev": ChebyshevBernstein,
}


def register(method: str, cls: type) -> None:
    """Add (or replace) an evaluator class under ``method``."""
    if not isinstance(method, str) or not method:
        raise InputError(f"method must be a non-empty string, got {method!r}")
    EVALUATORS[method] = cls


def make_evaluator(method: str, **params) -> Evaluator:
    """Build the evaluator ``method`` with its parameters.

    Args:
        method: one of ``EVALUATORS`` ("grid", "taylor", "chebyshev", ...).
        **params: keyword arguments of the evaluator's constructor, e.g.
            ``n_samples`` (grid) or ``order``, ``intervals``, ``expansion``.

    Raises:
        NotFoundError: unknown method (the message lists the available ones).
        InputError: bad parameters (wrong names or values).
    """
    if method not in EVALUATORS:
        raise NotFoundError("continuous evaluator", method, EVALUATORS)
    try:
        return EVALUATORS[method](**params)
    except TypeError as exc:
        raise InputError(f"bad parameters for evaluator {method!r}: {exc}") from exc
