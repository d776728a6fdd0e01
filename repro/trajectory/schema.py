"""Validation of a trajectory file against its JSON Schema.

Validation of a trajectory file against its JSON Schema (``schema.json``, shipped with
the package), with errors that name the field.

The schema (JSON Schema draft 2020-12) is the exchange contract: any language can
validate a ``trajectory.json`` with it.  It is checked here with the reference
``jsonschema`` implementation (a core dependency: the same validator other tools use,
so what this package accepts is what the schema says, no home-made subset).

:func:`validate` raises :class:`repro.errors.InputError` whose message starts with the
path of the offending field, e.g. ``phases[0].contacts[1].targets: missing`` or
``contact_model.mu: expected a number, got 'high'``.
"""

from __future__ import annotations

import json
from functools import cache
from importlib import resources
from typing import Any

from repro.errors import InputError

__all__ = ["field_path", "schema", "validate"]


@cache
def schema() -> dict[str, Any]:
    """The JSON Schema of the trajectory file (a dict; cached)."""
    text = resources.files("repro.trajectory").joinpath("schema.json").read_text("utf-8")
    return json.loads(text)


@cache
def _validator() -> Any:
    import jsonschema

    s = schema()
    jsonschema.Draft202012Validator.check_schema(s)
    return jsonschema.Draft202012Validator(s)


def field_path(parts: Any) -> str:
    """``["phases", 0, "contacts", 1, "targets"]`` -> ``"phases[0].contacts[1].targets"``."""
    out = ""
    for p in parts:
        if isinstance(p, int):
            out += f"[{p}]"
        else:
            out += f".{p}" if out else str(p)
    return out


_TYPES = {"number": "a number", "integer": "an integer", "string": "a string",
          "array": "a list", "object": "a table (JSON object)", "boolean": "true or false",
          "null": "null"}


def _message(err: Any) -> str:
    path = field_path(err.absolute_path)
    v = err.validator
    if v == "required":
        missing = next((p for p in err.validator_value if isinstance(err.instance, dict)
                        and p not in err.instance), None)
        where = field_path([*err.absolute_path, missing]) if missing else path
        return f"{where}: missing"
    if v == "type":
        want = err.validator_value
        want = [want] if isinstance(want, str) else list(want)
        return (f"{path or 'file'}: expected {' or '.join(_TYPES.get(w, w) for w in want)}, "
                f"got {err.instance!r:.60}")
    if v == "minItems" and err.instance == []:
        return f"{path}: must not be empty"
    if v == "additionalProperties":
        return f"{path or 'file'}: {err.message}"
    if v in ("oneOf", "anyOf") and err.context:
        best = min(err.context, key=lambda e: len(list(e.absolute_path)))
        return _message(best) if list(best.absolute_path) else f"{path}: {err.message}"
    return f"{path or 'file'}: {err.message}"


def validate(doc: Any, where: str = "") -> None:
    """Check a parsed ``trajectory.json`` against the schema.

    Args:
        doc: the parsed JSON.
        where: prefix for the message (e.g. the file name).

    Raises:
        InputError: the first (most specific) violation, its field named.
    """
    import jsonschema

    if not isinstance(doc, dict):
        raise InputError(f"{where}file: expected a JSON object, got {type(doc).__name__}")
    errors = list(_validator().iter_errors(doc))
    if not errors:
        return
    err = jsonschema.exceptions.best_match(errors)
    raise InputError(f"{where}{_message(err)}")
