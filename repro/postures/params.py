"""Declared parameters of the postures: names, kinds, units — validated before any solve.

Each posture of :mod:`repro.postures.registry` declares its parameters as
:class:`Param` rows; :func:`validate` checks a parameter table against them (unknown
key, wrong type, out of range) and raises :class:`repro.errors.InputError` naming the
key, so that a scenario can report ``postures.<key>.params.<name>`` at load time.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

from repro.errors import InputError

#: Kinds of parameter values.
KINDS = ("number", "optional_number", "bool", "optional_str", "targets", "joints", "reference")


@dataclass(frozen=True)
class Param:
    """One posture parameter.

    Attributes:
        name: key in the parameter table.
        kind: one of :data:`KINDS` (``optional_*``: None allowed, meaning "the
            robot's default").
        unit: physical unit ("m", "rad", "-").
        doc: one line.
        low, high: admissible open interval of a number (None: unbounded).
    """

    name: str
    kind: str
    unit: str
    doc: str
    low: float | None = None
    high: float | None = None


class Frozen(dict):
    """A hashable dict.

    A hashable dict: nested posture parameters key the posture caches (treat it as
    read-only: its hash follows its items).
    """

    def __hash__(self) -> int:  # type: ignore[override]
        return hash(tuple(sorted(self.items())))


def freeze(v: Any) -> Any:
    """Nested dicts -> :class:`Frozen`, lists -> tuples (hashable, comparable)."""
    if isinstance(v, dict):
        return Frozen({k: freeze(x) for k, x in v.items()})
    if isinstance(v, (list, tuple)):
        return tuple(freeze(x) for x in v)
    return v


def thaw(v: Any) -> Any:
    """Inverse of :func:`freeze`: plain dicts and lists (for TOML / JSON output)."""
    if isinstance(v, dict):
        return {k: thaw(x) for k, x in v.items()}
    if isinstance(v, tuple):
        return [thaw(x) for x in v]
    return v


def number(v: Any, where: str, low: float | None = None, high: float | None = None) -> float:
    """A finite real number in (low, high); InputError naming ``where`` otherwise."""
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        raise InputError(f"{where}: expected a number, got {v!r}")
    x = float(v)
    if not math.isfinite(x):
        raise InputError(f"{where}: must be finite, got {v!r}")
    if (low is not None and x <= low) or (high is not None and x >= high):
        lo = "-inf" if low is None else f"{low:g}"
        hi = "inf" if high is None else f"{high:g}"
        raise InputError(f"{where}: {x:g} outside ({lo}, {hi})")
    return x


def vector(v: Any, where: str, sizes: tuple[int, ...]) -> tuple[float, ...]:
    """A list of numbers whose length is one of ``sizes``."""
    if not isinstance(v, (list, tuple)) or len(v) not in sizes:
        raise InputError(f"{where}: expected a list of {' or '.join(map(str, sizes))} numbers, "
                         f"got {v!r}")
    return tuple(number(x, f"{where}[{i}]") for i, x in enumerate(v))


def validate(posture: str, schema: tuple[Param, ...], params: dict[str, Any],
             where: str = "params") -> dict[str, Any]:
    """Check ``params`` against ``schema``; return them with numbers as floats.

    Structured kinds (``targets``, ``joints``, ``reference``) are checked by
    :mod:`repro.postures.generic` (their contents depend on the robot).

    Raises:
        InputError: an unknown key (the message lists the known ones), a wrong type
            or a number outside its interval; the message starts with
            ``<where>.<key>``.
    """
    if not isinstance(params, dict):
        raise InputError(f"{where}: expected a table of parameters, got {params!r}")
    known = {p.name: p for p in schema}
    out: dict[str, Any] = {}
    for k, v in params.items():
        if k not in known:
            raise InputError(f"{where}.{k}: unknown parameter of posture {posture!r} "
                             f"(known: {', '.join(known) or '(none)'})")
        p = known[k]
        w = f"{where}.{k}"
        if p.kind == "number":
            out[k] = number(v, w, p.low, p.high)
        elif p.kind == "optional_number":
            out[k] = None if v is None else number(v, w, p.low, p.high)
        elif p.kind == "bool":
            if not isinstance(v, bool):
                raise InputError(f"{w}: expected true or false, got {v!r}")
            out[k] = v
        elif p.kind == "optional_str":
            if v is not None and not isinstance(v, str):
                raise InputError(f"{w}: expected a string, got {v!r}")
            out[k] = v
        else:
            out[k] = v
    return out
