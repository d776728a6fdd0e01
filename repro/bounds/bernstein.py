"""Power <-> Bernstein conversion and polynomial enclosures (Eqs. 3-6 of the paper).

A polynomial of local time τ [s] on an interval ``[lo, hi]`` of local time,

    f(τ) = a_0 + a_1 τ + ... + a_n τ^n = a @ [1, τ, ..., τ^n],

is rewritten in the Bernstein basis of that interval (Eq. 3),

    f(τ) = Σ_i p_i b_i(τ),   b_i(τ) = C(n, i) u^i (1 - u)^(n - i),   u = (τ - lo) / (hi - lo),

and the convex-hull property of the basis gives min_i p_i <= f(τ) <= max_i p_i
for every τ in [lo, hi] (Eq. 5), with equality at the endpoints (p_0 = f(lo),
p_n = f(hi)).  The paper's interval is [0, dt]; a Taylor expansion at the
interval midpoint needs [-dt/2, dt/2]: every function takes ``interval=(lo, hi)``
to say so (it overrides ``dt``).

Array convention: **the coefficients are on the last axis** of ``a`` (shape
``(..., n + 1)``, degree increasing); all leading axes are batch axes (intervals,
dimensions, trajectories) and the output keeps them.  :class:`repro.scalars.taylor.Jet`
stores its coefficients with the degree on axis 0 (``(n + 1, *shape)``); use
:func:`from_jet` (``np.moveaxis(c, 0, -1)``) to pass them here.

Numerical stability: ``p = a B^-1`` (Eq. 4) is never computed with an explicit
inverse of ``B`` (``B`` is triangular with entries growing like binomials and
powers of dt; its inverse loses digits quickly with the order).  The conversion
is done in closed form: the change of variable τ = lo + w u (w = hi - lo; a
Taylor shift, exact binomial formula) followed by the classical
power-to-Bernstein formula on [0, 1],

    p_i = Σ_{j <= i} C(i, j) / C(n, j) b_j,

whose weights are all positive and <= 1.  The inverse (Bernstein -> power on
[0, 1]) is b_j = C(n, j) Σ_{i <= j} (-1)^(j - i) C(j, i) p_i.  Writing
lo = α w, the combined matrix is diag(w^k) N(α) with N(α) a matrix of
rationals in α, computed once per (order, α) in exact rational arithmetic
(the Taylor shift alternates in sign for α < 0, e.g. α = -1/2 for a midpoint
expansion) and rounded once: ``p = a @ M`` is then backward stable.  It is
applied as a matrix product, so object arrays (e.g. ``casadi.SX`` entries) go
through unchanged when the interval is a plain float.
"""

from __future__ import annotations

from fractions import Fraction
from functools import lru_cache
from math import comb
from typing import Any

import numpy as np

from repro.bounds.arguments import check_order
from repro.errors import InputError

__all__ = [
    "bernstein_gram",
    "bernstein_matrix",
    "power_to_bernstein",
    "bernstein_to_power",
    "conversion_matrix",
    "enclosure",
    "from_jet",
    "de_casteljau_split",
    "subdivide",
    "elevate_degree",
    "control_points",
    "evaluate_bernstein",
    "eq6_residuals",
]


# --------------------------------------------------------------------------- helpers

def _resolve_interval(dt: Any, interval: Any) -> tuple[np.ndarray, np.ndarray]:
    """(lo, hi) of local time [s] from ``dt`` or ``interval``; arrays allowed (batch)."""
    if interval is None:
        if dt is None:
            raise InputError("give dt (interval [0, dt]) or interval=(lo, hi)")
        dt_arr = np.asarray(dt, dtype=float)
        lo = np.zeros_like(dt_arr)
        hi = dt_arr
    else:
        try:
            lo, hi = interval
        except (TypeError, ValueError) as exc:
            raise InputError(f"interval must be a pair (lo, hi), got {interval!r}") from exc
        lo = np.asarray(lo, dtype=float)
        hi = np.asarray(hi, dtype=float)
    if not (np.all(np.isfinite(lo)) and np.all(np.isfinite(hi))):
        raise InputError("interval bounds (dt or interval=(lo, hi)) must be finite")
    if np.any(hi - lo <= 0):
        raise InputError("interval must have positive length: dt > 0, "
                         "or hi > lo in interval=(lo, hi)")
    return lo, hi


@lru_cache(maxsize=256)
def _exact_unit_matrices(order: int, alpha: float) -> tuple[np.ndarray, np.ndarray]:
    """(N, Ninv) for an interval [lo, hi] with lo = alpha * w, w = hi - lo, in exact arithmetic.

    With K = diag(w^k):  B^-1 = K @ N  and  B = Ninv @ K^-1, where
    N[k, i] = Σ_j C(k, j) alpha^(k-j) C(i, j) / C(n, j)   (Taylor shift, then [0, 1] formula),
    Ninv[i, k] = Σ_j U[i, j] C(j, k) (-alpha)^(j-k)        (U: Bernstein -> power on [0, 1]).
    The sums alternate in sign when alpha < 0 (midpoint expansions); they are evaluated
    with :class:`fractions.Fraction` (alpha is converted exactly from its float value),
    so every entry is correctly rounded once.
    """
    n = order
    al = Fraction(alpha)
    t = [[Fraction(comb(i, j), comb(n, j)) if j <= i else Fraction(0) for i in range(n + 1)]
         for j in range(n + 1)]
    u = [[Fraction(comb(n, j) * comb(j, i) * (-1) ** (j - i)) if i <= j else Fraction(0)
          for j in range(n + 1)] for i in range(n + 1)]
    N = np.empty((n + 1, n + 1))
    Ninv = np.empty((n + 1, n + 1))
    for k in range(n + 1):
        for i in range(n + 1):
            N[k, i] = float(sum(comb(k, j) * al ** (k - j) * t[j][i] for j in range(k + 1)))
    for i in range(n + 1):
        for k in range(n + 1):
            Ninv[i, k] = float(sum(u[i][j] * comb(j, k) * (-al) ** (j - k)
                                   for j in range(k, n + 1)))
    N.setflags(write=False)
    Ninv.setflags(write=False)
    return N, Ninv


def _scaled_matrix(order: int, lo: Any, hi: Any, inverse: bool) -> np.ndarray:
    """B^-1 (or B with ``inverse``) for intervals [lo, hi] (arrays broadcast: batch)."""
    lo, hi = np.broadcast_arrays(np.asarray(lo, dtype=float), np.asarray(hi, dtype=float))
    w = hi - lo
    alpha = lo / w
    k = np.arange(order + 1)
    uniq, inv = np.unique(alpha.reshape(-1), return_inverse=True)
    mats = np.stack([_exact_unit_matrices(order, float(al))[1 if inverse else 0] for al in uniq])
    base = mats[inv].reshape(alpha.shape + (order + 1, order + 1))
    if inverse:
        return base * np.power(w[..., None, None], -k[None, :])
    return np.power(w[..., None, None], k[:, None]) * base


def conversion_matrix(order: int, dt: Any = None, *, interval: Any = None) -> np.ndarray:
    """The matrix ``M = B^-1`` of Eq. 4 in closed form (power to Bernstein: ``p = a @ M``).

    Args:
        order: polynomial degree n.
        dt: interval length [s] (local time τ in [0, dt]); scalar or array (batch).
        interval: (lo, hi) of local time [s], overrides ``dt``.

    Returns:
        Array of shape ``(*batch, n + 1, n + 1)``.
    """
    n = check_order(order)
    lo, hi = _resolve_interval(dt, interval)
    return _scaled_matrix(n, lo, hi, inverse=False)


def bernstein_matrix(order: int, dt: Any = None, *, interval: Any = None) -> np.ndarray:
    """The matrix B of Eq. 3: f(τ) = p @ B @ [1, τ, ..., τ^n] on τ in [0, dt].

    Row i holds the power coefficients (in τ [s]) of the Bernstein basis
    function b_i of the interval, computed in closed form (not by inversion).

    Args:
        order: polynomial degree n.
        dt: interval length [s]; scalar or array.
        interval: (lo, hi) of local time [s], overrides ``dt``.

    Returns:
        Array of shape ``(*batch, n + 1, n + 1)``.
    """
    n = check_order(order)
    lo, hi = _resolve_interval(dt, interval)
    return _scaled_matrix(n, lo, hi, inverse=True)


def _as_coefficients(a: Any, name: str = "a") -> np.ndarray:
    if isinstance(a, np.ndarray) and a.dtype == object:
        arr = a
    else:
        try:
            arr = np.asarray(a, dtype=float)
        except (TypeError, ValueError) as exc:
            raise InputError(f"{name} must be an array of coefficients, "
                             f"got {type(a).__name__}") from exc
    if arr.ndim == 0:
        raise InputError(f"{name} must have the coefficients on its last axis (got a scalar)")
    if arr.dtype != object and not np.all(np.isfinite(arr)):
        raise InputError(f"{name} contains non-finite coefficients")
    return arr


def _apply(a: np.ndarray, m: np.ndarray) -> np.ndarray:
    """a[..., k] @ m[..., k, j] with broadcasting of batch axes (object-safe)."""
    if m.ndim == 2:
        return a @ m
    return (a[..., None, :] @ m)[..., 0, :]


def power_to_bernstein(a: Any, dt: Any = None, *, interval: Any = None) -> np.ndarray:
    """Bernstein coefficients p = a B^-1 (Eq. 4) of a polynomial in local time τ [s].

    Args:
        a: power coefficients, shape ``(..., n + 1)`` (degree on the last axis),
            in the units of f per s^k.
        dt: interval length [s] (τ in [0, dt]); scalar or an array broadcasting
            against ``a.shape[:-1]``.
        interval: (lo, hi) local time [s] (e.g. ``(-dt/2, dt/2)`` for a
            midpoint expansion), overrides ``dt``.

    Returns:
        p with the shape of ``a`` (units of f).
    """
    a = _as_coefficients(a)
    return _apply(a, conversion_matrix(a.shape[-1] - 1, dt, interval=interval))


def bernstein_to_power(p: Any, dt: Any = None, *, interval: Any = None) -> np.ndarray:
    """Inverse of :func:`power_to_bernstein`: power coefficients in τ [s] from p."""
    p = _as_coefficients(p, "p")
    return _apply(p, bernstein_matrix(p.shape[-1] - 1, dt, interval=interval))


def from_jet(coefficients: Any) -> np.ndarray:
    """Glue for :class:`repro.scalars.taylor.Jet`: move the degree axis 0 to the last axis.

    Accepts a ``Jet`` (uses ``.coefficients``) or a coefficient array of shape
    ``(n + 1, *shape)``; returns shape ``(*shape, n + 1)``.
    """
    c = getattr(coefficients, "coefficients", coefficients)
    c = np.asarray(c) if not isinstance(c, np.ndarray) else c
    return np.moveaxis(c, 0, -1)


# --------------------------------------------------------------------------- Bernstein-side tools

def de_casteljau_split(p: Any, s: float = 0.5) -> tuple[np.ndarray, np.ndarray]:
    """Split Bernstein coefficients at the fraction ``s`` of the interval (de Casteljau).

    Args:
        p: Bernstein coefficients, shape ``(..., n + 1)``.
        s: split point as a fraction of the interval, 0 < s < 1.

    Returns:
        (left, right): Bernstein coefficients of the same polynomial on the
        sub-intervals [lo, lo + s w] and [lo + s w, hi], each of the shape of ``p``.
    """
    p = _as_coefficients(p, "p")
    if not 0.0 < float(s) < 1.0:
        raise InputError(f"split fraction s must be in (0, 1), got {s!r}")
    n = p.shape[-1] - 1
    work = np.array(p, dtype=p.dtype, copy=True)
    left = [work[..., 0].copy()]
    right = [work[..., n].copy()]
    for _ in range(n):
        work = (1.0 - s) * work[..., :-1] + s * work[..., 1:]
        left.append(work[..., 0])
        right.append(work[..., -1])
    return np.stack(left, axis=-1), np.stack(right[::-1], axis=-1)


def subdivide(p: Any, pieces: int) -> np.ndarray:
    """Bernstein coefficients on ``pieces`` equal sub-intervals (repeated de Casteljau).

    Returns:
        Array of shape ``(pieces, ..., n + 1)`` (sub-interval on axis 0).
    """
    if isinstance(pieces, bool) or not isinstance(pieces, (int, np.integer)) or pieces < 1:
        raise InputError(f"subdivisions must be a positive integer, got {pieces!r}")
    p = _as_coefficients(p, "p")
    out = []
    rest = p
    for k in range(int(pieces), 1, -1):
        left, rest = de_casteljau_split(rest, 1.0 / k)
        out.append(left)
    out.append(rest)
    return np.stack(out, axis=0)


def elevate_degree(p: Any, r: int = 1) -> np.ndarray:
    """Degree elevation by ``r``: the same polynomial in the degree n + r Bernstein basis.

    p'_i = Σ_j C(n, j) C(r, i - j) / C(n + r, i) p_j.  The new coefficients are
    convex combinations of the old ones, so the enclosure can only tighten.
    """
    if isinstance(r, bool) or not isinstance(r, (int, np.integer)) or r < 0:
        raise InputError(f"elevate must be a non-negative integer, got {r!r}")
    p = _as_coefficients(p, "p")
    if r == 0:
        return p
    n = p.shape[-1] - 1
    e = np.zeros((n + 1, n + r + 1))
    for i in range(n + r + 1):
        for j in range(max(0, i - r), min(n, i) + 1):
            e[j, i] = comb(n, j) * comb(r, i - j) / comb(n + r, i)
    return p @ e


def control_points(p: Any, dt: Any = None, *,
                   interval: Any = None) -> tuple[np.ndarray, np.ndarray]:
    """Control polygon (τ_i, p_i) with τ_i = lo + i w / n [s] (for plots)."""
    p = _as_coefficients(p, "p")
    lo, hi = _resolve_interval(dt, interval)
    n = p.shape[-1] - 1
    frac = np.arange(n + 1) / max(n, 1)
    tau = lo[..., None] + (hi - lo)[..., None] * frac
    return tau, p


def evaluate_bernstein(p: Any, tau: Any, dt: Any = None, *,
                       interval: Any = None) -> np.ndarray:
    """Value of the Bernstein form at local times ``tau`` [s] (de Casteljau, stable).

    ``p`` has shape ``(..., n + 1)``; ``tau`` broadcasts against ``p.shape[:-1]``.
    """
    p = _as_coefficients(p, "p")
    lo, hi = _resolve_interval(dt, interval)
    u = (np.asarray(tau, dtype=float) - lo) / (hi - lo)
    work = np.broadcast_to(p, np.broadcast_shapes(p.shape, u.shape + (p.shape[-1],))).astype(float)
    u = u[..., None]
    while work.shape[-1] > 1:
        work = (1.0 - u) * work[..., :-1] + u * work[..., 1:]
    return work[..., 0]


def enclosure(a: Any, dt: Any = None, *, interval: Any = None, subdivisions: int = 1,
              elevate: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """Bounds of a polynomial over a local-time interval (Eq. 5), optionally tightened.

    min_i p_i <= f(τ) <= max_i p_i for all τ in the interval.  The bounds are
    exact when the extremum is at an endpoint and over-estimate an interior
    extremum by O(w^2) (w the interval length).  Beyond the paper:
    ``subdivisions=k`` bounds each of k equal sub-intervals (de Casteljau) and
    returns the min/max over them (excess / k^2); ``elevate=r`` raises the
    degree by r first (excess roughly / (1 + r/n)).  Both keep containment.

    Args:
        a: power coefficients in τ [s], shape ``(..., n + 1)``.
        dt: interval length [s] (τ in [0, dt]).
        interval: (lo, hi) of local time [s], overrides ``dt``.
        subdivisions: number of equal sub-intervals (>= 1).
        elevate: degree elevation (>= 0).

    Returns:
        (lo, hi), each of shape ``a.shape[:-1]`` (units of f).
    """
    p = power_to_bernstein(a, dt, interval=interval)
    if p.dtype == object:
        raise InputError("enclosure needs numeric coefficients; use power_to_bernstein for symbols")
    p = elevate_degree(p, elevate)
    if subdivisions != 1:
        p = subdivide(p, subdivisions)
        return p.min(axis=(0, -1)), p.max(axis=(0, -1))
    return p.min(axis=-1), p.max(axis=-1)


# --------------------------------------------------------------------------- Eq. 6

def eq6_residuals(a: Any, value: Any, n_e: int | None = None,
                  dt: float | None = None) -> np.ndarray:
    """Residuals of the equality constraints of Eq. 6: a_0 - C and a_i for 1 <= i <= N_e.

    A quantity (e.g. a contact point's coordinate) is constant on an interval
    if its Taylor polynomial has a_0 = C and a_i = 0 for i >= 1.  The returned
    residuals are zero exactly when these hold.

    Why a motion problem cannot impose them literally (issue 8): pinned on every
    Taylor coefficient of every contact coordinate on every interval, they are
    (order + 1) x (coordinates) x (intervals) equalities, more than the B-spline
    control points offer; IPOPT then stops with Not_Enough_Degrees_Of_Freedom
    or the motion freezes.  Many of them are also dependent (a rigid body's
    sole corners are not independent coordinates; a polynomial identically
    constant on consecutive intervals repeats the same condition at each edge).
    The motion code therefore imposes a minimal independent subset (the contact
    body's pose at the interval edges, or a Bernstein bound |drift| <= ε) and
    reports the drift; this helper gives the residuals to check or to select from.

    Args:
        a: power coefficients, shape ``(..., n + 1)`` (degree on the last axis),
            a_k in units of f per s^k.
        value: the constant C (units of f), broadcasting against ``a.shape[:-1]``.
        n_e: highest constrained degree N_e (default n).
        dt: if given, a_k is multiplied by dt^k [s^k] so every residual is in the
            units of f (the contribution of a_k over the interval), which makes
            the residuals comparable and well scaled for a solver.

    Returns:
        Array of shape ``(..., N_e + 1)``: [a_0 - C, a_1 (dt), ..., a_N_e (dt^N_e)].
    """
    a = _as_coefficients(a)
    n = a.shape[-1] - 1
    if n_e is None:
        n_e = n
    if isinstance(n_e, bool) or not isinstance(n_e, (int, np.integer)) or not 0 <= n_e <= n:
        raise InputError(f"n_e must be an integer in [0, {n}], got {n_e!r}")
    res = a[..., : n_e + 1]
    if dt is not None:
        if not np.isfinite(dt) or dt <= 0:
            raise InputError(f"dt must be a positive finite time [s], got {dt!r}")
        res = res * (float(dt) ** np.arange(n_e + 1))
    first = res[..., :1] - np.asarray(value)[..., None]
    return np.concatenate([first, res[..., 1:]], axis=-1)


def bernstein_gram(order: int, h: float) -> np.ndarray:
    """Gram matrix ∫_0^h b_i(τ) b_j(τ) dτ of the degree-n Bernstein basis on [0, h] [s].

    Closed form h·C(n, i)·C(n, j) / ((2n + 1)·C(2n, i + j)) (exact; the integral of the
    square of a polynomial given by its Bernstein coefficients p is pᵀ G p).
    """
    import math

    n = int(order)
    i = np.arange(n + 1)
    Cn = np.array([math.comb(n, k) for k in i], dtype=float)
    C2 = np.array([[math.comb(2 * n, a + b) for b in i] for a in i], dtype=float)
    return float(h) * np.outer(Cn, Cn) / ((2 * n + 1) * C2)
