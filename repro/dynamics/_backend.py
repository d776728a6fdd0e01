"""Generic helpers: inputs -> per-coordinate components, components -> stacked outputs.

The dynamics accept numpy float arrays (any leading batch shape, last axis the
coordinate), Python sequences, and :class:`repro.scalars.taylor.Jet` objects (numpy,
CasADi or interval coefficients) whose last axis is the coordinate.  Internally
every quantity is a tuple of per-coordinate components (see
:mod:`repro.dynamics.spatial`).  ``sin``/``cos`` and ``stack`` come from
:mod:`repro.scalars.taylor`, which accepts floats, arrays and jets alike.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from repro.errors import InputError
from repro.scalars import taylor
from repro.scalars.jet import Jet


def is_jet(x: Any) -> bool:
    """Whether ``x`` is a truncated Taylor series (a :class:`repro.scalars.jet.Jet`)."""
    return isinstance(x, Jet)


def sin(x: Any) -> Any:
    """``sin`` of a float array or a jet."""
    if is_jet(x):
        return taylor.sin(x)
    return np.sin(x)


def cos(x: Any) -> Any:
    """``cos`` of a float array or a jet."""
    if is_jet(x):
        return taylor.cos(x)
    return np.cos(x)


def _check_numeric_finite(arr: np.ndarray, name: str) -> None:
    if arr.dtype != object and not np.all(np.isfinite(arr)):
        raise InputError(f"{name}: contains NaN or infinite values")


def as_input(x: Any, size: int, name: str) -> tuple[Any, tuple[int, ...], bool]:
    """Validate an input vector (or batch of vectors) of length ``size``.

    Returns:
        (value, batch_shape, is_jet): ``value`` is a float array or the jet itself.
    """
    if is_jet(x):
        shape = tuple(x.shape)
        if len(shape) == 0 or shape[-1] != size:
            raise InputError(f"{name}: expected a jet with last axis {size}, got shape {shape}")
        coef = x.coefficients
        if isinstance(coef, np.ndarray):
            _check_numeric_finite(coef, name)
        return x, shape[:-1], True
    try:
        arr = np.asarray(x, dtype=float)
    except (TypeError, ValueError) as err:
        raise InputError(f"{name}: expected an array of floats of length {size}: {err}") from err
    if arr.ndim == 0 or arr.shape[-1] != size:
        raise InputError(f"{name}: expected last axis of length {size}, got shape {arr.shape}")
    _check_numeric_finite(arr, name)
    return arr, arr.shape[:-1], False


def components(x: Any, n: int) -> list[Any]:
    """Per-coordinate components ``x[..., j]`` of an array or a jet."""
    return [x[..., j] for j in range(n)]


def materialise(comps: list[Any], ref: Any) -> list[Any]:
    """Replace build-time exact zeros (Python numbers) by ``ref * 0`` so all share a shape."""
    out = []
    zero = None
    for c in comps:
        if isinstance(c, (int, float)):
            if zero is None:
                zero = ref * 0.0
            out.append(zero + float(c) if c != 0 else zero)
        else:
            out.append(c)
    return out


def stack(comps: list[Any], ref: Any) -> Any:
    """Stack components on a new last axis (arrays or jets)."""
    comps = materialise(comps, ref)
    if any(is_jet(c) for c in comps):
        return taylor.stack(comps, axis=-1)
    return np.stack([np.asarray(c, dtype=float) if not isinstance(c, np.ndarray) or
                     c.dtype != object else c for c in comps], axis=-1)
