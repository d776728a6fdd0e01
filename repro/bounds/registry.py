"""The continuous-constraint methods, by name: the one list the motion and the studies share.

:data:`METHODS` maps each method name to a :class:`Method` record (its
evaluator class, a short description, whether its bounds are a guarantee).
The names are those of a scenario's ``[constraints] method`` and of every
results table: ``taylor`` (the paper), ``grid`` (the baseline), ``chebyshev``
and ``taylor_model`` (beyond the paper).
``make_evaluator("taylor", order=4, intervals=16)`` builds one; an unknown
name raises :class:`repro.errors.NotFoundError` listing the methods.  A new
method is added with :func:`register`.
"""

from __future__ import annotations

from collections.abc import Iterator, Mapping
from dataclasses import dataclass
from typing import Any

from repro.bounds.evaluators import ChebyshevBernstein, Evaluator, GridSampling, TaylorBernstein
from repro.bounds.taylor_model import TaylorModel
from repro.errors import InputError, NotFoundError

__all__ = ["EVALUATORS", "METHODS", "Method", "make_evaluator", "register"]


@dataclass(frozen=True)
class Method:
    """A continuous-constraint method.

    Attributes:
        name: the method's name in scenarios, tables and :func:`make_evaluator`.
        evaluator: its evaluator class (interface of :mod:`repro.bounds.evaluators`).
        description: one line: what is bounded, and where it comes from.
        rigorous: True if ``bounds`` contains the range of f on every interval
            (rounding included); False if it bounds an approximation of f.
    """

    name: str
    evaluator: type[Evaluator]
    description: str
    rigorous: bool


#: Every method by name, in the order of the comparison tables.
METHODS: dict[str, Method] = {m.name: m for m in (
    Method("taylor", TaylorBernstein,
           "the paper's method (Eqs. 2-5): Bernstein enclosure of the order-n Taylor "
           "polynomial on each interval; bounds the polynomial, not f (remainder dropped)",
           rigorous=False),
    Method("grid", GridSampling,
           "the baseline: f at n_samples uniform times; misses what happens between samples",
           rigorous=False),
    Method("chebyshev", ChebyshevBernstein,
           "beyond the paper: Bernstein enclosure of the interpolant at order + 1 Chebyshev "
           "nodes per interval (values only, no jets); interpolation error not included",
           rigorous=False),
    Method("taylor_model", TaylorModel,
           "beyond the paper (issue 4): Taylor polynomial + Lagrange remainder in interval "
           "arithmetic; contains the range of f (rounding included)",
           rigorous=True),
)}


class _EvaluatorClasses(Mapping[str, type[Evaluator]]):
    """Read-only view ``name -> evaluator class`` of :data:`METHODS`."""

    def __getitem__(self, name: str) -> type[Evaluator]:
        return METHODS[name].evaluator

    def __iter__(self) -> Iterator[str]:
        return iter(METHODS)

    def __len__(self) -> int:
        return len(METHODS)


#: ``name -> evaluator class``, a view of :data:`METHODS` (follows :func:`register`).
EVALUATORS: Mapping[str, type[Evaluator]] = _EvaluatorClasses()


def register(method: str, cls: type[Evaluator], description: str = "",
             rigorous: bool = False) -> Method:
    """Add (or replace) a method under the name ``method``.

    Args:
        method: its name (scenarios, tables, :func:`make_evaluator`).
        cls: its evaluator class.
        description: one line for the method lists.
        rigorous: whether its bounds contain the range of f.

    Returns:
        The registered :class:`Method`.

    Raises:
        InputError: an empty name, or a class that is not an :class:`Evaluator`.
    """
    if not isinstance(method, str) or not method:
        raise InputError(f"method must be a non-empty string, got {method!r}")
    if not (isinstance(cls, type) and issubclass(cls, Evaluator)):
        raise InputError(f"cls must be an Evaluator subclass, got {cls!r}")
    METHODS[method] = Method(method, cls, description, bool(rigorous))
    return METHODS[method]


def make_evaluator(method: str, **params: Any) -> Evaluator:
    """Build the evaluator ``method`` with its parameters.

    Args:
        method: one of :data:`METHODS` ("taylor", "grid", "chebyshev", "taylor_model", ...).
        **params: keyword arguments of the evaluator's constructor, e.g.
            ``n_samples`` (grid) or ``order``, ``intervals``, ``expansion``.

    Raises:
        NotFoundError: unknown method (the message lists the available ones).
        InputError: bad parameters (wrong names or values).
    """
    if method not in METHODS:
        raise NotFoundError("continuous evaluator", method, METHODS)
    try:
        return METHODS[method].evaluator(**params)
    except TypeError as exc:
        raise InputError(f"bad parameters for evaluator {method!r}: {exc}") from exc
