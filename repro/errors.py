"""Exception hierarchy of the suite.

Every failure the suite raises on purpose derives from :class:`ReproError`, so
a user can catch the suite's own failures with one ``except`` clause.  Errors
about bad arguments also derive from :class:`ValueError` so that generic code
(and ``pytest.raises(ValueError)``) keeps working.
"""

from __future__ import annotations

from collections.abc import Iterable


class ReproError(Exception):
    """Base class of every error raised on purpose by ``repro``."""


class InputError(ReproError, ValueError):
    """An argument has the wrong shape, type, value or domain."""


class NotFoundError(ReproError, KeyError):
    """A named thing (experiment, model, frame, posture...) does not exist.

    The message lists the names that do exist.
    """

    def __init__(self, kind: str, name: str, available: Iterable[str]):
        self.kind = kind
        self.name = name
        self.available = sorted(available)
        super().__init__(
            f"unknown {kind} {name!r}; available: {', '.join(self.available) or '(none)'}"
        )

    def __str__(self) -> str:  # KeyError would add quotes around the message
        return self.args[0]


class DomainError(ReproError, ValueError):
    """A mathematical function was evaluated outside its domain.

    E.g. the log of a non-positive number, a division by a jet whose constant
    term is zero.
    """


class DegenerateContactError(ReproError, ValueError):
    """A contact stance cannot determine its forces (singular Ω)."""


class InfeasibleContactError(ReproError):
    """No admissible contact force balances the wrench; carries the solver status."""

    def __init__(self, message: str, status: str | None = None):
        self.status = status
        super().__init__(message if status is None else f"{message} (status: {status})")


class SolverError(ReproError):
    """A numerical solver failed (infeasible, iteration limit, ...)."""

    def __init__(self, message: str, status: str | None = None):
        self.status = status
        super().__init__(message if status is None else f"{message} (status: {status})")


class ScenarioError(ReproError, ValueError):
    """A scenario file is invalid; the message names the offending field."""


class OverdeterminedError(ScenarioError):
    """A motion problem has more (or redundant) equality constraints than its freedoms.

    The message gives the counts and the rank.
    """


class GraphTooLargeError(ReproError):
    """A symbolic graph would exceed a size limit; it is refused before it is built.

    E.g. an exact Hessian of the whole-body dynamics.  The message gives the estimate,
    the limit and the argument that raises it.

    Attributes:
        estimate: estimated size (e.g. SX operations).
        limit: the limit.
    """

    def __init__(self, message: str, estimate: int | None = None, limit: int | None = None):
        self.estimate = estimate
        self.limit = limit
        super().__init__(message)
