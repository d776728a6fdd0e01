"""The margin loop's bound of |f − p| per interval (repro.motion.margins.polynomial_margin):
rigorous at every subdivision depth (dense samples of f − p, computed here with numpy, lie
inside) and never looser with more pieces."""

from __future__ import annotations

import numpy as np
import pytest

from repro.errors import InputError
from repro.motion.margins import polynomial_margin
from repro.scalars import taylor as T

EDGES = np.linspace(0.0, 1.2, 5)


def _f(t):
    return T.stack([T.sin(3.0 * t) * T.exp(t), T.cos(2.0 * t)], axis=-1)


def _f_np(t):
    return np.stack([np.sin(3.0 * t) * np.exp(t), np.cos(2.0 * t)], axis=-1)


def _taylor2(a):
    """Degree-2 Taylor coefficients of the two outputs about a (by hand: d/dt, d²/dt²/2)."""
    ea = np.exp(a)
    return np.array([[np.sin(3 * a) * ea, np.cos(2 * a)],
                     [ea * (3 * np.cos(3 * a) + np.sin(3 * a)), -2 * np.sin(2 * a)],
                     [ea * (6 * np.cos(3 * a) - 8 * np.sin(3 * a)) / 2, -2 * np.cos(2 * a)]])


@pytest.mark.parametrize("depth", [0, 1, 3])
def test_bounds_contain_the_sampled_error(depth):
    C = np.array([_taylor2(a) for a in EDGES[:-1]])          # (N, 3, 2)
    lo, hi = polynomial_margin(_f, EDGES, C, 4, depth=depth)
    assert lo.shape == hi.shape == (4, 2) and np.all(lo <= 0) and np.all(hi >= 0)
    for i in range(4):
        t = np.linspace(EDGES[i], EDGES[i + 1], 4001)
        tau = t - EDGES[i]
        r = _f_np(t) - sum(C[i, j][None, :] * tau[:, None] ** j for j in range(3))
        assert np.all(r.min(axis=0) >= lo[i]) and np.all(r.max(axis=0) <= hi[i])


def test_subdivision_tightens_and_is_close_to_the_true_error():
    C = np.array([_taylor2(a) for a in EDGES[:-1]])
    lo0, hi0 = polynomial_margin(_f, EDGES, C, 4, depth=0)
    lo3, hi3 = polynomial_margin(_f, EDGES, C, 4, depth=3)
    assert np.all(hi3 <= hi0) and np.all(lo3 >= lo0)
    assert np.any(hi3 < 0.5 * hi0)
    # the depth-3 bound is within 5 % (+1e-6) of the sampled extreme error
    for i in range(4):
        t = np.linspace(EDGES[i], EDGES[i + 1], 4001)
        tau = t - EDGES[i]
        r = _f_np(t) - sum(C[i, j][None, :] * tau[:, None] ** j for j in range(3))
        assert np.all(hi3[i] <= 1.05 * np.maximum(r.max(axis=0), 0) + 1e-6)
        assert np.all(lo3[i] >= 1.05 * np.minimum(r.min(axis=0), 0) - 1e-6)


def test_negative_depth_is_refused():
    C = np.array([_taylor2(a) for a in EDGES[:-1]])
    with pytest.raises(InputError, match="depth"):
        polynomial_margin(_f, EDGES, C, 4, depth=-1)
