"""Central finite differences: the independent reference of the suite's Jacobian tests.

One rule for every derivative test: ``(f(x + h d) − f(x − h d)) / 2h``, whose
truncation error is O(h² ‖f'''‖) and whose rounding error is O(ε_mach ‖f‖ / h); with
h = 1e-6 both are about 1e-12 relative for the smooth functions tested here, so the
tests' tolerances (1e-6 … 1e-8 relative) sit far above both.

``x`` may have any shape (a control-point matrix ``P``, a joint vector ``q``); the
perturbation direction has the shape of ``x``, and ``f``'s value is flattened, so a
Jacobian column is always a vector.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable

import numpy as np


def directional(f: Callable[[np.ndarray], object], x: np.ndarray, d: np.ndarray,
                h: float = 1e-6) -> np.ndarray:
    """(f(x + h d) − f(x − h d)) / 2h, flattened: the derivative of f at x along d."""
    x = np.asarray(x, dtype=float)
    d = np.asarray(d, dtype=float).reshape(x.shape)
    fp = np.asarray(f(x + h * d), dtype=float).reshape(-1)
    fm = np.asarray(f(x - h * d), dtype=float).reshape(-1)
    return (fp - fm) / (2.0 * h)


def jacobian(f: Callable[[np.ndarray], object], x: np.ndarray, h: float = 1e-6,
             columns: Iterable[int] | None = None) -> np.ndarray:
    """Central-difference Jacobian of f at x: shape (size of f(x), number of columns).

    ``columns`` are flat indices into ``x`` (all of them when None); column k of the
    result is the derivative along the unit vector of ``columns[k]``.
    """
    x = np.asarray(x, dtype=float)
    cols = range(x.size) if columns is None else list(columns)
    out = []
    for c in cols:
        e = np.zeros(x.size)
        e[c] = 1.0
        out.append(directional(f, x, e.reshape(x.shape), h))
    return np.array(out).T
