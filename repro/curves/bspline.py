"""Component 1: clamped uniform B-spline trajectories and convex-hull limits.

A joint trajectory is q(t) = Σ_i P_i B_i(t), t ∈ [0, T] [s], with B_i the
B-spline basis of degree ``k`` on the clamped uniform knot vector
(k + 1 knots at 0 and at T, uniform interior knots).  The paper (§1, first
paragraph; details in Lengagne et al., IROS 2010) bounds joint positions and
velocities along the whole motion by bounding the control points: the basis is
non-negative and sums to one on [0, T], so q(t) lies in the convex hull of the
control points, and q̇ is again a B-spline whose control points are scaled
differences of the P_i.

This module gives the spline (values, derivatives, basis matrices, the exact
quadratic form of ∫ (d^r q/dt^r)² dt, local Taylor coefficients), the
conservative hull bounds and the *exact* range (critical points of the
piecewise polynomial, never sampling), the linear inequalities A·vec(P) <= b
that guarantee limits for every t, and knot insertion to tighten the hull.

Conventions:
    * Time in seconds [s]; P in the joint unit ([rad] or [m]); the r-th
      derivative in [unit/s^r].
    * Control points ``P`` have shape ``(n_ctrl,)`` or ``(n_ctrl, dim)``;
      flattened in C order, ``P.reshape(-1)[i * dim + j] == P[i, j]``.
    * At an interior knot, piecewise quantities (derivatives of order >= the
      continuity, Taylor coefficients) are those of the span on the *right*;
      at t = T, those of the last span (scipy's convention).
    * ``t`` outside [0, T] raises :class:`~repro.errors.InputError`, except for a
      tolerance of a few ulps (``8 * eps * T``) at the ends, which is clipped.

The basis values come from :meth:`scipy.interpolate.BSpline.design_matrix`
(sparse, compiled); derivatives from the exact difference matrices of the
derivative spline; knot insertion from :meth:`scipy.interpolate.BSpline.insert_knot`
(Boehm's algorithm).  Tests check every quantity against scipy's independent
de Boor evaluation and against mpmath.
"""

from __future__ import annotations

import math
from collections import OrderedDict
from functools import cached_property

import numpy as np
import scipy.sparse as sp
from scipy.interpolate import BSpline as _ScipyBSpline

from repro.errors import InputError

__all__ = ["BSpline", "clamped_uniform_knots"]

_BASIS_CACHE_SIZE = 64          # entries per spline object
_BASIS_CACHE_MAX_POINTS = 200_000


def clamped_uniform_knots(degree: int, n_ctrl: int, duration: float) -> np.ndarray:
    """Clamped uniform knot vector of ``n_ctrl + degree + 1`` knots on [0, duration] [s].

    ``degree + 1`` knots at 0 and at ``duration``, ``n_ctrl - degree - 1``
    uniformly spaced interior knots.  Arguments are validated as in
    :class:`BSpline` (``degree`` 0 allowed here).
    """
    _check_int(degree, "degree", 0)
    _check_int(n_ctrl, "n_ctrl", degree + 1)
    duration = _check_duration(duration)
    breaks = np.linspace(0.0, duration, n_ctrl - degree + 1)
    breaks[-1] = duration
    return np.concatenate([np.zeros(degree), breaks, np.full(degree, duration)])


def _check_int(value, name: str, minimum: int) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)):
        raise InputError(f"{name} must be an integer, got {value!r}")
    if value < minimum:
        raise InputError(f"{name} must be >= {minimum}, got {value}")
    return int(value)


def _check_duration(duration) -> float:
    try:
        d = float(duration)
    except (TypeError, ValueError):
        raise InputError(
            f"duration must be a positive finite number [s], got {duration!r}") from None
    if not math.isfinite(d) or d <= 0.0:
        raise InputError(f"duration must be a positive finite number [s], got {duration!r}")
    return d


def _as_float_array(x, name: str) -> np.ndarray:
    try:
        a = np.asarray(x, dtype=float)
    except (TypeError, ValueError):
        raise InputError(f"{name} must be a real numeric array, got {type(x).__name__}") from None
    return a


class BSpline:
    """Clamped uniform B-spline space: ``degree``, ``n_ctrl`` control points, [0, duration] [s].

    The object holds the knot vector and caches (basis matrices at given
    times, derivative matrices, Gram matrices, refinement matrices); control
    points are passed to each method, so one object serves many trajectories
    (and every joint at once).

    Args:
        degree: polynomial degree k >= 1 (k = 3 gives a C² trajectory, i.e. a
            continuous acceleration).
        n_ctrl: number of control points, >= degree + 1
            (``n_ctrl - degree`` knot spans).
        duration: T > 0, finite [s].

    Raises:
        InputError: on any invalid argument (the message names it).
    """

    def __init__(self, degree: int, n_ctrl: int, duration: float):
        _check_int(degree, "degree", 1)
        self._setup(degree, n_ctrl, duration)

    @classmethod
    def _any_degree(cls, degree: int, n_ctrl: int, duration: float) -> BSpline:
        """Like the constructor but allows degree 0 (derivative splines)."""
        obj = cls.__new__(cls)
        obj._setup(degree, n_ctrl, duration)
        return obj

    def _setup(self, degree: int, n_ctrl: int, duration: float) -> None:
        self.degree = _check_int(degree, "degree", 0)
        self.n_ctrl = _check_int(n_ctrl, "n_ctrl", self.degree + 1)
        self.duration = _check_duration(duration)
        knots = clamped_uniform_knots(self.degree, self.n_ctrl, self.duration)
        knots.flags.writeable = False
        self._knots = knots
        self._basis_cache: OrderedDict = OrderedDict()
        self._deriv_mats: dict[int, sp.csr_array] = {}
        self._steps: dict[int, sp.csr_array] = {}
        self._gram_cache: dict[int, np.ndarray] = {}
        self._refine_cache: dict[int, tuple[BSpline, sp.csr_array]] = {}

    # ------------------------------------------------------------------ knots
    @property
    def knots(self) -> np.ndarray:
        """Knot vector [s], shape ``(n_ctrl + degree + 1,)`` (read-only)."""
        return self._knots

    @property
    def n_spans(self) -> int:
        """Number of non-empty knot spans, ``n_ctrl - degree``."""
        return self.n_ctrl - self.degree

    @property
    def span_length(self) -> float:
        """Length h of every knot span [s]."""
        return self.duration / self.n_spans

    @property
    def breakpoints(self) -> np.ndarray:
        """The distinct knots 0 = x_0 < x_1 < ... < x_S = T [s] (span edges), read-only."""
        return self._knots[self.degree:self.n_ctrl + 1]

    span_edges = breakpoints

    @cached_property
    def greville(self) -> np.ndarray:
        """Greville abscissae [s]: where each control point is drawn.

        Greville abscissae [s] (knot averages), where control point i is drawn in a
        control-polygon plot.  Shape ``(n_ctrl,)`` (degree 0: the span midpoints).
        """
        k = self.degree
        if k == 0:
            b = self.breakpoints
            return 0.5 * (b[:-1] + b[1:])
        t = self._knots
        idx = np.arange(self.n_ctrl)[:, None] + np.arange(1, k + 1)[None, :]
        return t[idx].mean(axis=1)

    def __repr__(self) -> str:
        return f"BSpline(degree={self.degree}, n_ctrl={self.n_ctrl}, duration={self.duration!r})"

    def __eq__(self, other) -> bool:
        return (isinstance(other, BSpline) and self.degree == other.degree
                and self.n_ctrl == other.n_ctrl and self.duration == other.duration)

    def __hash__(self) -> int:
        return hash((self.degree, self.n_ctrl, self.duration))

    # ------------------------------------------------------------- validation
    def check_times(self, t) -> np.ndarray:
        """Validate times ``t`` [s]: a scalar or 1-D array inside [0, duration].

        Values within ``8 * eps * duration`` outside the interval are clipped to it.

        Returns:
            1-D float array of times.

        Raises:
            InputError: if ``t`` is not real, not 1-D, not finite, or outside [0, duration].
        """
        a = np.atleast_1d(_as_float_array(t, "t"))
        if a.ndim != 1:
            raise InputError(f"t must be a scalar or a 1-D array of times [s], got shape {a.shape}")
        if not np.all(np.isfinite(a)):
            raise InputError("t must be finite")
        tol = 8.0 * np.finfo(float).eps * self.duration
        if a.size and (a.min() < -tol or a.max() > self.duration + tol):
            bad = a[(a < -tol) | (a > self.duration + tol)]
            raise InputError(
                f"t outside [0, duration] = [0, {self.duration}] s (e.g. t = {bad[0]!r}); "
                "B-splines are not extrapolated")
        if a.size and (a.min() < 0.0 or a.max() > self.duration):
            a = np.clip(a, 0.0, self.duration)
        return a

    def check_control_points(self, P, name: str = "P") -> np.ndarray:
        """Validate control points: shape ``(n_ctrl,)`` or ``(n_ctrl, dim)``, finite.

        Returns:
            The float array (not copied when already float).

        Raises:
            InputError: wrong shape, non-numeric, NaN or inf.
        """
        a = _as_float_array(P, name)
        if a.ndim not in (1, 2) or a.shape[0] != self.n_ctrl:
            raise InputError(
                f"{name} must have shape ({self.n_ctrl},) or ({self.n_ctrl}, dim), got {a.shape}")
        if not np.all(np.isfinite(a)):
            raise InputError(f"{name} contains NaN or inf")
        return a

    def _check_derivative(self, derivative, name: str = "derivative",
                          at_most_degree: bool = False) -> int:
        r = _check_int(derivative, name, 0)
        if at_most_degree and r > self.degree:
            raise InputError(
                f"{name} must be <= degree = {self.degree} (the derivative of order {r} is "
                f"identically zero and has no control points), got {r}")
        return r

    # ------------------------------------------------------- derivative maps
    def derivative_matrix(self, order: int = 1) -> sp.csr_array:
        """Sparse matrix D (n_ctrl - order, n_ctrl) with derivative control points Q = D @ P.

        d^r q/dt^r is the B-spline of degree ``degree - order`` on the knots
        ``knots[order:-order]`` with control points Q [unit/s^order]
        (``Q_i = (k / (t_{i+k+1} - t_{i+1})) (P_{i+1} - P_i)`` applied ``order`` times).

        Args:
            order: derivative order, 0 <= order <= degree.
        """
        r = self._check_derivative(order, "order", at_most_degree=True)
        if r not in self._deriv_mats:
            D = sp.identity(self.n_ctrl, format="csr")
            for j in range(1, r + 1):
                D = self._diff_step(j) @ D
            D = sp.csr_array(D)
            D.sort_indices()
            self._deriv_mats[r] = D
        return self._deriv_mats[r]

    def _diff_step(self, j: int) -> sp.csr_array:
        """Sparse map from the control points of the degree-j spline to its derivative's.

        Sparse (n_ctrl - j, n_ctrl - j + 1) map from the control points of the
        (j-1)-th derivative to those of the j-th.
        """
        if j not in self._steps:
            t = self._knots
            kj = self.degree - j + 1                # degree before this differentiation
            m = self.n_ctrl - j                     # number of new control points
            i = np.arange(m)
            scale = kj / (t[i + kj + j] - t[i + j])
            self._steps[j] = sp.csr_array(
                (np.concatenate([-scale, scale]),
                 (np.concatenate([i, i]), np.concatenate([i, i + 1]))), shape=(m, m + 1))
        return self._steps[j]

    def _diff(self, P: np.ndarray, r: int) -> np.ndarray:
        """Derivative control points by successive scaled differences.

        Derivative control points by successive scaled differences (exact zeros for
        constant control points, unlike the composed matrix).
        """
        Q = P
        for j in range(1, r + 1):
            Q = self._diff_step(j) @ Q
        return Q

    def derivative_spline(self, order: int = 1) -> BSpline:
        """The B-spline space of the order-th derivative.

        The B-spline space of d^order q/dt^order: degree ``degree - order``,
        ``n_ctrl - order`` control points, same breakpoints (degree 0 is allowed here).
        """
        r = self._check_derivative(order, "order", at_most_degree=True)
        return BSpline._any_degree(self.degree - r, self.n_ctrl - r, self.duration)

    def derivative_control_points(self, P, order: int = 1) -> np.ndarray:
        """Control points of d^order q/dt^order [unit/s^order], shape ``(n_ctrl - order, ...)``.

        The derivative is a B-spline of the space :meth:`derivative_spline`.
        """
        P = self.check_control_points(P)
        r = self._check_derivative(order, "order", at_most_degree=True)
        return self._diff(P, r)

    # ------------------------------------------------------------------ basis
    def basis_sparse(self, t, derivative: int = 0) -> sp.csr_array:
        """Sparse basis matrix (len(t), n_ctrl): row l holds d^r B_i/dt^r (t_l) [1/s^r].

        At most ``degree + 1`` non-zeros per row.  Not cached; prefer it for
        very many times.  ``derivative > degree`` gives the zero matrix.
        """
        r = self._check_derivative(derivative)
        t = self.check_times(t)
        return self._basis_sparse(t, r)

    def _basis_sparse(self, t: np.ndarray, r: int) -> sp.csr_array:
        if r > self.degree:
            return sp.csr_array((t.size, self.n_ctrl))
        k = self.degree - r
        knots = self._knots[r:self._knots.size - r] if r else self._knots
        B = _ScipyBSpline.design_matrix(t, knots, k, extrapolate=False)
        if r:
            B = B @ self.derivative_matrix(r)
        return sp.csr_array(B)

    def _reduced_basis(self, t: np.ndarray, r: int) -> np.ndarray:
        """Cached dense basis of the r-th derivative *spline* (degree - r) at checked times."""
        def build() -> np.ndarray:
            knots = self._knots[r:self._knots.size - r] if r else self._knots
            return _ScipyBSpline.design_matrix(t, knots, self.degree - r,
                                               extrapolate=False).toarray()

        return self._cached(("reduced", r), t, build)

    def _cached(self, tag: tuple, t: np.ndarray, build) -> np.ndarray:
        """Read-only dense matrix ``build()`` for times ``t``, kept in a small LRU cache."""
        key = (*tag, t.size, t.tobytes()) if t.size <= _BASIS_CACHE_MAX_POINTS else None
        if key is not None and key in self._basis_cache:
            self._basis_cache.move_to_end(key)
            return self._basis_cache[key]
        B = build()
        B.flags.writeable = False
        if key is not None:
            self._basis_cache[key] = B
            if len(self._basis_cache) > _BASIS_CACHE_SIZE:
                self._basis_cache.popitem(last=False)
        return B

    def basis(self, t, derivative: int = 0) -> np.ndarray:
        """Dense basis matrix (len(t), n_ctrl) of d^r B_i/dt^r at times ``t`` [s], in [1/s^r].

        ``basis(t, r) @ P`` is d^r q/dt^r (t).  Results are cached per
        (times, derivative) and returned **read-only** (copy before writing).
        ``derivative > degree`` gives zeros.

        Args:
            t: scalar or 1-D array of times in [0, duration] [s].
            derivative: order r >= 0.
        """
        r = self._check_derivative(derivative)
        t = self.check_times(t)
        return self._cached((r,), t, lambda: self._basis_sparse(t, r).toarray())

    def evaluate(self, P, t, derivative: int = 0) -> np.ndarray:
        """d^r q/dt^r at times ``t`` [unit/s^r]: shape ``(len(t),) + P.shape[1:]``.

        Args:
            P: control points ``(n_ctrl,)`` or ``(n_ctrl, dim)``.
            t: scalar or 1-D array of times in [0, duration] [s].
            derivative: order r >= 0.
        """
        P = self.check_control_points(P)
        r = self._check_derivative(derivative)
        t = self.check_times(t)
        if r > self.degree:
            return np.zeros((t.size,) + P.shape[1:])
        return self._reduced_basis(t, r) @ self._diff(P, r)

    def taylor_map(self, t0, order: int) -> np.ndarray:
        """Linear map from control points to local Taylor coefficients at ``t0``.

        Returns M of shape (len(t0), order + 1, n_ctrl) with
        ``M[l, j, :] @ P = q^{(j)}(t0_l) / j!`` [unit/s^j], so that
        q(t0_l + τ) = Σ_j (M[l, j] @ P) τ^j exactly for t0_l + τ in the knot
        span containing t0_l (the span on the right at an interior knot; the
        last span at t0 = duration).  Coefficients of order > degree are zero.

        Args:
            t0: scalar or 1-D array of expansion times [s].
            order: highest coefficient order >= 0.
        """
        n = _check_int(order, "order", 0)
        t0 = self.check_times(t0)
        M = np.empty((t0.size, n + 1, self.n_ctrl))
        for j in range(n + 1):
            M[:, j, :] = self.basis(t0, j) / math.factorial(j)
        return M

    def span_index(self, t) -> np.ndarray:
        """Index of the knot span containing each time.

        Index of the knot span containing each time (the right one at an interior
        knot, the last one at t = duration); integer array like ``t``.
        """
        t = self.check_times(t)
        idx = np.searchsorted(self.breakpoints, t, side="right") - 1
        return np.clip(idx, 0, self.n_spans - 1)

    def span_polynomials(self, P, derivative: int = 0) -> np.ndarray:
        """Power-basis coefficients of d^r q/dt^r on every knot span in local time.

        Returns C of shape ``(n_spans, degree - r + 1) + P.shape[1:]`` with
        d^r q/dt^r (x_s + τ) = Σ_j C[s, j] τ^j for τ ∈ [0, h] (x_s the span start).
        """
        P = self.check_control_points(P)
        r = self._check_derivative(derivative, at_most_degree=True)
        starts = np.ascontiguousarray(self.breakpoints[:-1])
        m = self.degree - r
        C = np.empty((starts.size, m + 1) + P.shape[1:])
        for j in range(m + 1):
            C[:, j] = self._reduced_basis(starts, r + j) @ self._diff(P, r + j) / math.factorial(j)
        return C

    # ---------------------------------------------------------------- bounds
    def hull_bounds(self, P, derivative: int = 0) -> tuple[np.ndarray, np.ndarray]:
        """Conservative bounds from the convex-hull property [unit/s^r].

        Per dimension min and max of the control points of d^r q/dt^r; for every
        t ∈ [0, T]: lo <= d^r q/dt^r (t) <= hi.  Shapes ``P.shape[1:]``.

        Args:
            P: control points ``(n_ctrl,)`` or ``(n_ctrl, dim)``.
            derivative: 0 <= r <= degree.
        """
        r = self._check_derivative(derivative, at_most_degree=True)
        Q = self.derivative_control_points(P, r)
        return Q.min(axis=0), Q.max(axis=0)

    def exact_bounds(self, P, derivative: int = 0) -> tuple[np.ndarray, np.ndarray]:
        """True min and max of d^r q/dt^r over [0, T] [unit/s^r], without sampling.

        On every knot span the derivative is a polynomial; its extrema are at
        the span ends or at real roots of its own derivative in the span
        (computed with :func:`numpy.roots` in the normalised local variable
        s = τ/h ∈ [0, 1]; every candidate is clipped into the span, so the
        result is always attained by the curve and exact up to rounding).
        For r = degree (piecewise constant) the bounds are the control-point
        extrema; at discontinuities both one-sided limits count.  Candidate
        values are evaluated on the spline itself and intersected with the hull
        (which contains the true range), so the result always lies inside
        :meth:`hull_bounds`, also in floating point.

        Args:
            P: control points ``(n_ctrl,)`` or ``(n_ctrl, dim)``.
            derivative: 0 <= r <= degree.

        Returns:
            (lo, hi), each of shape ``P.shape[1:]``.
        """
        P = self.check_control_points(P)
        r = self._check_derivative(derivative, at_most_degree=True)
        Q = self._diff(P, r)
        if r == self.degree:            # piecewise constant: the values are the control points
            return Q.min(axis=0), Q.max(axis=0)
        C = self.span_polynomials(P, r)                       # (S, m+1, ...)
        C2 = C if C.ndim == 3 else C[:, :, None]
        S, m1, dim = C2.shape
        h = self.span_length
        starts = self.breakpoints[:-1]
        Cs = C2 * (h ** np.arange(m1))[None, :, None]         # coefficients in s ∈ [0, 1]
        cand = [self.breakpoints]                             # continuous for r < degree
        if m1 >= 3:                                           # interior critical points
            dC = Cs[:, 1:, :] * np.arange(1, m1)[None, :, None]
            for s_i in range(S):
                for d in range(dim):
                    c = dC[s_i, :, d]
                    scale = np.abs(c).max()
                    if scale == 0.0:
                        continue
                    nz = np.flatnonzero(np.abs(c) > 1e-14 * scale)  # trim negligible terms
                    top = nz[-1]
                    if top == 0:
                        continue
                    roots = np.roots(c[:top + 1][::-1])
                    cand.append(starts[s_i] + h * np.clip(roots.real, 0.0, 1.0))
        # Every candidate is a time in [0, T]: the curve attains each value, so the
        # extrema of the candidate values never overestimate the range.  Values are
        # taken from the B-spline itself (exact at the clamped ends).
        tc = np.clip(np.unique(np.concatenate(cand)), 0.0, self.duration)
        V = self._reduced_basis(tc, r) @ Q
        # The true range lies in the hull; clipping removes last-ulp rounding only.
        lo = np.maximum(V.min(axis=0), Q.min(axis=0))
        hi = np.minimum(V.max(axis=0), Q.max(axis=0))
        return lo, hi

    # ----------------------------------------------------------- constraints
    def limit_constraints(self, lower, upper, derivative: int = 0,
                          dim: int | None = None) -> tuple[sp.csr_array, np.ndarray]:
        """Linear inequalities A @ P.reshape(-1) <= b guaranteeing the limits for all t.

        The rows bound every control point of d^r q/dt^r:
        lower_j <= Q_ij <= upper_j, which by the convex-hull property implies
        lower_j <= d^r q_j/dt^r (t) <= upper_j for every t ∈ [0, T] (sufficient,
        not necessary: the hull is conservative; see :meth:`refine`).
        Rows with an infinite bound are omitted.

        Args:
            lower: lower limits [unit/s^r], scalar or shape (dim,); -inf allowed.
            upper: upper limits [unit/s^r], scalar or shape (dim,); +inf allowed.
            derivative: 0 <= r <= degree (0: position, 1: velocity, ...).
            dim: number of joints when both limits are scalars (default 1).

        Returns:
            (A, b): A sparse CSR of shape (n_rows, n_ctrl * dim) acting on P in C
            order, b of shape (n_rows,).  Upper-limit rows first (ordered by
            control point then joint), then lower-limit rows.

        Raises:
            InputError: NaN limits, shape mismatch, lower > upper, bad derivative.
        """
        r = self._check_derivative(derivative, at_most_degree=True)
        lo = _as_float_array(lower, "lower")
        up = _as_float_array(upper, "upper")
        if lo.ndim > 1 or up.ndim > 1:
            raise InputError("lower and upper must be scalars or 1-D arrays (one limit per joint)")
        sizes = {a.size for a in (lo, up) if a.ndim == 1}
        if len(sizes) > 1:
            raise InputError(f"lower and upper have different lengths: {lo.shape} vs {up.shape}")
        n_dim = next(iter(sizes)) if sizes else 1
        if dim is not None:
            d = _check_int(dim, "dim", 1)
            if sizes and d != n_dim:
                raise InputError(f"dim = {d} does not match the limits' length {n_dim}")
            n_dim = d
        lo = np.broadcast_to(lo, (n_dim,)).astype(float)
        up = np.broadcast_to(up, (n_dim,)).astype(float)
        if np.isnan(lo).any() or np.isnan(up).any():
            raise InputError("lower and upper must not be NaN")
        if (lo == np.inf).any() or (up == -np.inf).any():
            raise InputError("lower must not be +inf and upper must not be -inf")
        if (lo > up).any():
            j = int(np.argmax(lo > up))
            raise InputError(f"lower > upper for joint {j}: {lo[j]} > {up[j]}")
        D = self.derivative_matrix(r) if r else sp.identity(self.n_ctrl, format="csr")
        K = sp.kron(D, sp.identity(n_dim, format="csr"), format="csr")
        m = D.shape[0]
        b_up = np.tile(up, m)
        b_lo = np.tile(-lo, m)
        keep_up = np.isfinite(b_up)
        keep_lo = np.isfinite(b_lo)
        A = sp.vstack([K[keep_up], -K[keep_lo]], format="csr")
        b = np.concatenate([b_up[keep_up], b_lo[keep_lo]])
        return sp.csr_array(A), b

    # ------------------------------------------------------------- objective
    def gram(self, derivative: int = 2) -> np.ndarray:
        """Exact Gram matrix G (n_ctrl, n_ctrl) of the r-th derivative basis [1/s^(2r-1)].

        ∫_0^T (d^r q/dt^r)² dt = P^T G P for a 1-D spline (summed over joints:
        P.reshape(-1) @ kron(G, I_dim) @ P.reshape(-1)).  Computed by
        Gauss-Legendre quadrature with ``degree - r + 1`` nodes per span, exact
        for the polynomial integrand of degree 2 (degree - r).  Cached; read-only.
        """
        r = self._check_derivative(derivative)
        if r not in self._gram_cache:
            if r > self.degree:
                G = np.zeros((self.n_ctrl, self.n_ctrl))
            else:
                nq = self.degree - r + 1
                x, w = np.polynomial.legendre.leggauss(nq)
                h = self.span_length
                starts = self.breakpoints[:-1]
                tq = (starts[:, None] + 0.5 * h * (x[None, :] + 1.0)).ravel()
                wq = np.tile(0.5 * h * w, starts.size)
                B = self._basis_sparse(np.clip(tq, 0.0, self.duration), r)
                G = (B.T @ (B * wq[:, None])).toarray()
                G = 0.5 * (G + G.T)
            G.flags.writeable = False
            self._gram_cache[r] = G
        return self._gram_cache[r]

    # ----------------------------------------------------------- refinement
    def refinement_matrix(self, levels: int) -> tuple[BSpline, sp.csr_array]:
        """Knot insertion as a linear map: the refined space and R with P' = R @ P.

        Each level inserts the midpoint of every knot span (Boehm's algorithm,
        :meth:`scipy.interpolate.BSpline.insert_knot`), so ``levels`` levels give
        a clamped uniform spline of the same degree with ``n_spans * 2**levels``
        spans describing exactly the same curve.  R (sparse, non-negative rows
        summing to one) is cached.

        Args:
            levels: number of midpoint-insertion levels >= 0.
        """
        L = _check_int(levels, "levels", 0)
        if L not in self._refine_cache:
            if L == 0:
                R = sp.identity(self.n_ctrl, format="csr")
                fine = self
            else:
                prev, R_prev = self.refinement_matrix(L - 1)
                spl = _ScipyBSpline(prev.knots.copy(), np.eye(prev.n_ctrl), prev.degree,
                                    extrapolate=False)
                b = prev.breakpoints
                for x in 0.5 * (b[:-1] + b[1:]):
                    spl = spl.insert_knot(x)
                step = spl.c.copy()
                step[np.abs(step) < 1e-15] = 0.0
                fine = BSpline._any_degree(prev.degree, prev.n_spans * 2 + prev.degree,
                                           prev.duration)
                R = sp.csr_array(step) @ R_prev
            R = sp.csr_array(R)
            self._refine_cache[L] = (fine, R)
        return self._refine_cache[L]

    def refine(self, P, levels: int = 1) -> tuple[BSpline, np.ndarray]:
        """The same curve on a finer knot vector (``levels`` midpoint insertions).

        The refined control points lie in the convex hull of the original ones
        and converge to the curve, so the hull bounds tighten (the gap shrinks
        like O(h²) in the knot spacing h for smooth curves).

        Returns:
            (refined BSpline, refined control points of shape (n_ctrl', ...)).
        """
        P = self.check_control_points(P)
        fine, R = self.refinement_matrix(levels)
        return fine, R @ P
