"""The argument conventions shared by the bounds: durations, interval edges, orders, limits.

Every evaluator, enclosure, certificate and margin of :mod:`repro.bounds`
takes its time partition, its orders and counts and its limits in the same
form, validated here once:

* a duration [s]: a positive finite float (:func:`check_duration`);
* intervals: an ``int`` k (k uniform intervals of ``[0, duration]``) or an
  increasing array of edges [s] from 0 to the duration
  (:func:`check_intervals`, :func:`make_edges`); the certificates and margins
  take the edges themselves, any increasing finite array (:func:`check_edges`);
* orders and counts: non-negative / positive integers, never ``bool``
  (:func:`check_order`, :func:`check_count`);
* limits: ``None`` (that side absent), a finite scalar or a ``(dim,)`` array in
  the units of the bounded quantity (:func:`limits`).

Bad input raises :class:`repro.errors.InputError` naming the argument.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from repro.errors import InputError

__all__ = [
    "EXPANSIONS",
    "check_count",
    "check_duration",
    "check_edges",
    "check_expansion",
    "check_intervals",
    "check_order",
    "limits",
    "make_edges",
]

#: Expansion points of a Taylor polynomial on an interval [a, b]: a or (a + b) / 2.
EXPANSIONS = ("start", "mid")


def check_duration(duration: Any) -> float:
    """Validate a time span [s]: a positive finite float.

    Raises:
        InputError: not a number, not finite or not positive.
    """
    try:
        d = float(duration)
    except (TypeError, ValueError) as exc:
        raise InputError(f"duration must be a positive time [s], got {duration!r}") from exc
    if not np.isfinite(d) or d <= 0:
        raise InputError(f"duration must be a positive finite time [s], got {duration!r}")
    return d


def check_intervals(intervals: Any) -> int | np.ndarray:
    """Validate ``intervals``: an int >= 1, or increasing finite edges [s] starting at 0.

    Returns:
        The int, or the edges as a float array.

    Raises:
        InputError: a bool, an int < 1, or edges that are not a 1-D strictly
            increasing finite array of at least 2 entries starting at 0.
    """
    if isinstance(intervals, bool):
        raise InputError(f"intervals must be an int or an array of edges, got {intervals!r}")
    if isinstance(intervals, (int, np.integer)):
        if intervals < 1:
            raise InputError(f"intervals must be >= 1, got {intervals!r}")
        return int(intervals)
    try:
        e = np.asarray(intervals, dtype=float)
    except (TypeError, ValueError) as exc:
        raise InputError(f"intervals must be an int or an array of edges [s], "
                         f"got {intervals!r}") from exc
    if e.ndim != 1 or e.size < 2:
        raise InputError("intervals (edges) must be a 1-D array of at least 2 edges [s]")
    if not np.all(np.isfinite(e)):
        raise InputError("intervals (edges) must be finite")
    if np.any(np.diff(e) <= 0):
        raise InputError("intervals (edges) must be strictly increasing")
    if e[0] != 0.0:
        raise InputError(f"intervals (edges) must start at 0, got {e[0]!r}")
    return e


def make_edges(intervals: Any, duration: float) -> np.ndarray:
    """Interval edges [s] from an int (uniform) or explicit edges.

    Raises:
        InputError: explicit edges not starting at 0, not ending at ``duration``
            (relative tolerance 1e-12), not strictly increasing, or a bad count.
    """
    d = check_duration(duration)
    iv = check_intervals(intervals)
    if isinstance(iv, int):
        return np.linspace(0.0, d, iv + 1)
    if abs(iv[-1] - d) > 1e-12 * d:
        raise InputError(f"intervals (edges) must end at duration={d!r}, got {iv[-1]!r}")
    e = iv.copy()
    e[-1] = d
    return e


def check_edges(edges: Any) -> np.ndarray:
    """Validate interval edges [s]: a 1-D finite strictly increasing array of >= 2 times.

    Raises:
        InputError: anything else.
    """
    try:
        e = np.asarray(edges, dtype=float)
    except (TypeError, ValueError) as exc:
        raise InputError(f"edges must be an increasing array of times [s], got {edges!r}") from exc
    if e.ndim != 1 or e.size < 2:
        raise InputError("edges must be a 1-D array of at least 2 times [s]")
    if not np.all(np.isfinite(e)) or np.any(np.diff(e) <= 0):
        raise InputError("edges must be finite and strictly increasing")
    return e


def check_order(order: Any, name: str = "order") -> int:
    """Validate a non-negative integer (a Taylor order, a number of bisections, ...).

    Raises:
        InputError: a bool, not an integer, or negative; the message names ``name``.
    """
    if isinstance(order, bool) or not isinstance(order, (int, np.integer)) or order < 0:
        raise InputError(f"{name} must be a non-negative integer, got {order!r}")
    return int(order)


def check_count(count: Any, name: str, minimum: int = 1) -> int:
    """Validate an integer >= ``minimum`` (a number of pieces, samples, rounds, ...).

    Raises:
        InputError: a bool, not an integer, or below ``minimum``; the message names ``name``.
    """
    if isinstance(count, bool) or not isinstance(count, (int, np.integer)) or count < minimum:
        raise InputError(f"{name} must be an integer >= {minimum}, got {count!r}")
    return int(count)


def check_expansion(expansion: Any) -> str:
    """Validate the expansion point of a Taylor polynomial: ``"start"`` or ``"mid"``.

    Raises:
        InputError: anything else.
    """
    if expansion not in EXPANSIONS:
        raise InputError(f"expansion must be 'start' or 'mid', got {expansion!r}")
    return str(expansion)


def limits(lower: Any, upper: Any, dim: int) -> tuple[np.ndarray | None, np.ndarray | None]:
    """Normalise the limits of a ``dim``-dimensional quantity.

    Args:
        lower: ``None`` (side absent), a finite scalar or a ``(dim,)`` (or
            ``(1,)``) array, in the units of the quantity.
        upper: the same for the upper side.
        dim: number of dimensions of the quantity.

    Returns:
        ``(lo, hi)``, each a ``(dim,)`` float array or ``None``.

    Raises:
        InputError: bad shapes, non-finite limits, both sides absent, or ``lower > upper``.
    """

    def one(x: Any, name: str) -> np.ndarray | None:
        if x is None:
            return None
        arr = np.asarray(x, dtype=float)
        if arr.ndim > 1 or (arr.ndim == 1 and arr.shape[0] not in (1, dim)):
            raise InputError(f"{name} must be a scalar or a ({dim},) array, got shape {arr.shape}")
        if not np.all(np.isfinite(arr)):
            raise InputError(f"{name} must be finite (use None to leave a side unconstrained)")
        return np.broadcast_to(arr, (dim,))

    lo, hi = one(lower, "lower"), one(upper, "upper")
    if lo is None and hi is None:
        raise InputError("give at least one of lower, upper")
    if lo is not None and hi is not None and np.any(lo > hi):
        raise InputError("lower must not exceed upper")
    return lo, hi
