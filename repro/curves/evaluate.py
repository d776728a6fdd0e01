"""One evaluator of piecewise polynomials (B-spline trajectories).

One evaluator of piecewise polynomials (B-spline trajectories): values, derivatives,
Taylor jets and interval jets at times or over time intervals, and exact ranges.

A trajectory q(t) of degree k on the knot spans of a
:class:`~repro.curves.bspline.BSpline` is, on span i = [e_i, e_{i+1}], the power-basis
polynomial ``q(e_i + τ) = Σ_j C[i, j] τ^j`` (:meth:`BSpline.span_polynomials`).
:class:`PiecewisePolynomial` holds such coefficients on a
:class:`~repro.curves.partition.Partition` and evaluates them with ONE span rule (the
partition's): a time belongs to the span on its right at an interior knot and to the last
span at T; a time *interval* (an interval jet, as a certificate passes) to the span
that contains it (refused with :class:`InputError` if it straddles a knot).

What it evaluates (units of the coefficients per s^r):

* ``p(t)`` on float times (m,) → (m, *shape);
* ``p.jet(t)`` on a time jet :class:`repro.scalars.taylor.Jet` of shape (m,) whose
  coefficients are floats or :class:`repro.scalars.intervals.Interval` arrays (Horner's
  scheme in the local time ``t − e_i``, so the result is rigorous for interval jets:
  this is what :func:`repro.bounds.certify` needs), or on float expansion points with an
  ``order`` (the exact local Taylor coefficients, linear in the coefficients: numpy,
  or CasADi ``SX`` objects when the control points are symbolic);
* ``p.derivative(r)``: the exact derivative, again piecewise polynomial;
* ``p.ranges()``: per span the **exact range** (the attained minimum and maximum, at the
  span ends or at the real roots of p', never sampled) and a **rigorous enclosure** of
  it (interval arithmetic: the mean-value form, bisected until it is within a few ulps
  of the attained extrema), so ``enclosure_lo <= p(t) <= enclosure_hi`` on every span,
  rounding included.

:class:`SplineEvaluator` bundles q, q̇, q̈ of a B-spline trajectory
(``evaluator(t) -> (q, q̇, q̈)`` on floats, float jets or interval jets).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from repro.curves.partition import Partition
from repro.errors import InputError
from repro.scalars.intervals import Interval
from repro.scalars.taylor import Jet

__all__ = ["PiecewisePolynomial", "Ranges", "SplineEvaluator"]


def _is_jet(x: Any) -> bool:
    return isinstance(x, Jet)


def _time_bounds(t: Any) -> tuple[np.ndarray, np.ndarray]:
    """(lo, hi) float arrays of the constant term of a time jet (its interval, if any)."""
    c0 = t.coefficients[0]
    if isinstance(c0, Interval):
        return np.asarray(c0.lo, dtype=float), np.asarray(c0.hi, dtype=float)
    if isinstance(c0, np.ndarray) and c0.dtype == object:
        raise InputError("t: symbolic time jets are not supported (times are numbers)")
    a = np.asarray(c0, dtype=float)
    return a, a


@dataclass
class Ranges:
    """Per piece (and output) the exact range of a :class:`PiecewisePolynomial`.

    Attributes (each (n_pieces, *shape)):
        lo, hi: the attained minimum and maximum (values of p at ``t_lo``, ``t_hi``).
        t_lo, t_hi: where they are attained [s] (a piece end or a root of p').
        enclosure_lo, enclosure_hi: rigorous bounds, ``enclosure_lo <= p(t) <=
            enclosure_hi`` for every t of the piece (outward-rounded interval arithmetic),
            within a few ulps of (lo, hi) unless the bisection depth ran out.
    """

    lo: np.ndarray
    hi: np.ndarray
    t_lo: np.ndarray
    t_hi: np.ndarray
    enclosure_lo: np.ndarray
    enclosure_hi: np.ndarray


class PiecewisePolynomial:
    """``p(t) = Σ_j C[i, j] (t − e_i)^j`` on piece i of a partition (module docstring).

    Args:
        partition: the pieces (a :class:`Partition` or its edges) [s].
        coefficients: (n_pieces, k + 1, *shape): power-basis coefficients in the local
            time of each piece [unit / s^j]; floats, or an object array (e.g. CasADi
            ``SX``) for symbolic coefficients (values and jets at float times only).
    """

    def __init__(self, partition: Partition | Any, coefficients: Any):
        self.partition = partition if isinstance(partition, Partition) else \
            Partition(partition, "breakpoints")
        C = np.asarray(coefficients)
        if C.dtype != object:
            C = C.astype(float)
            if not np.all(np.isfinite(C)):
                raise InputError("coefficients: must be finite")
        if C.ndim < 2 or C.shape[0] != self.partition.n_intervals:
            raise InputError(f"coefficients: expected shape ({self.partition.n_intervals}, "
                             f"k + 1, ...), got {C.shape}")
        self.C = C

    # ------------------------------------------------------------------ construction
    @classmethod
    def from_bspline(cls, spline: Any, P: Any, derivative: int = 0) -> PiecewisePolynomial:
        """The r-th derivative of a B-spline as a piecewise polynomial.

        The r-th derivative of the B-spline ``Σ_c P[c] B_c(t)`` of a
        :class:`~repro.curves.bspline.BSpline` (P (n_ctrl,) or (n_ctrl, dim); floats or
        an object array of CasADi scalars).
        """
        P = np.asarray(P)
        part = Partition(spline.breakpoints, "knots")
        if P.dtype != object:
            return cls(part, spline.span_polynomials(P, derivative))
        S = spline.span_polynomials(np.eye(spline.n_ctrl), derivative)  # (S, k+1, n_ctrl)
        if P.shape[0] != spline.n_ctrl:
            raise InputError(f"P: expected {spline.n_ctrl} control points, got {P.shape[0]}")
        return cls(part, np.tensordot(S, P, axes=([2], [0])))

    @property
    def degree(self) -> int:
        """k, the polynomial degree of the pieces."""
        return self.C.shape[1] - 1

    @property
    def shape(self) -> tuple[int, ...]:
        """Shape of one value (``C.shape[2:]``)."""
        return tuple(self.C.shape[2:])

    def derivative(self, r: int = 1) -> PiecewisePolynomial:
        """The exact r-th derivative (zero polynomial past the degree)."""
        if isinstance(r, bool) or not isinstance(r, int | np.integer) or r < 0:
            raise InputError(f"r: expected an integer >= 0, got {r!r}")
        C = self.C
        for _ in range(int(r)):
            k = C.shape[1] - 1
            if k == 0:
                C = C * 0
                continue
            w = np.arange(1, k + 1, dtype=float).reshape((1, k) + (1,) * (C.ndim - 2))
            C = C[:, 1:] * w
        return PiecewisePolynomial(self.partition, C)

    # ------------------------------------------------------------------ evaluation
    def _local(self, t: Any) -> tuple[np.ndarray, np.ndarray]:
        t = self.partition.clip(t)
        i = self.partition.locate(t)
        return i, t - self.partition.edges[i]

    def __call__(self, t: Any) -> np.ndarray:
        """Values (m, *shape) at float times t (m,) [s] (the span rule at knots)."""
        i, tau = self._local(t)
        Cs = self.C[i]
        tau = tau.reshape((-1,) + (1,) * len(self.shape))
        out = Cs[:, -1]
        for j in range(Cs.shape[1] - 2, -1, -1):
            out = out * tau + Cs[:, j]
        return out

    def taylor_coefficients(self, t0: Any, order: int) -> np.ndarray:
        """Exact Taylor coefficients about float times t0.

        Exact Taylor coefficients about float times t0 (m,): (order + 1, m, *shape),
        ``p(t0 + τ) = Σ_j c_j τ^j`` inside the span of t0 (linear in C: floats or
        objects).
        """
        if isinstance(order, bool) or not isinstance(order, int | np.integer) or order < 0:
            raise InputError(f"order: expected an integer >= 0, got {order!r}")
        i, tau = self._local(t0)
        Cs = self.C[i]  # (m, k+1, *shape)
        k = Cs.shape[1] - 1
        tau = tau.reshape((-1,) + (1,) * len(self.shape))
        out = []
        for j in range(int(order) + 1):
            if j > k:
                out.append(Cs[:, 0] * 0)
                continue
            acc = Cs[:, k] * float(math.comb(k, j))
            for kk in range(k - 1, j - 1, -1):
                acc = acc * tau + Cs[:, kk] * float(math.comb(kk, j))
            out.append(acc)
        return np.stack(out, axis=0)

    def jet(self, t: Any, order: int | None = None) -> Any:
        """A :class:`repro.scalars.taylor.Jet` of p.

        Args:
            t: a time jet of shape (m,) (float or Interval coefficients): p composed with
                it by Horner in the local time, the span that of the jet's constant term
                (its interval must lie in one span); or float times (m,) with ``order``:
                the exact Taylor jet of that order about each time.
            order: required for float times; ignored for jets.
        """
        if not _is_jet(t):
            if order is None:
                raise InputError("order: needed to expand p about float times")
            return Jet(self.taylor_coefficients(t, order))
        if self.C.dtype == object:
            raise InputError("jet: symbolic coefficients take float expansion times")
        lo, hi = _time_bounds(t)
        if lo.ndim != 1:
            raise InputError(f"t: expected a time jet of shape (m,), got {tuple(t.shape)}")
        i = self.partition.locate_interval(lo, hi)
        Cs = self.C[i]
        x = t - self.partition.edges[i]
        for _ in self.shape:
            x = x[..., None]
        v: Any = Cs[:, -1]
        for j in range(Cs.shape[1] - 2, -1, -1):
            v = v * x + Cs[:, j]
        if not _is_jet(v):
            v = Jet.constant(v, t.order)
        return v

    # ------------------------------------------------------------------ exact ranges
    def ranges(self, max_depth: int = 48) -> Ranges:
        """Exact range and its rigorous enclosure on every piece (see :class:`Ranges`).

        The attained extrema are the values at the piece ends and at the real roots of
        p' inside the piece (closed form up to degree 3, ``numpy.roots`` above).  The
        enclosure bisects each piece with the mean-value form
        ``p(I) ⊆ p(m) + p'(I)·(I − m)`` (intersected with Horner's natural interval
        extension) until it lies within ``2^-44`` (relative) of the attained extrema, or
        ``max_depth`` bisections, or 4096 live pieces (the enclosures are rigorous at any
        stop, only less tight).
        """
        if self.C.dtype == object:
            raise InputError("ranges: needs numeric coefficients")
        N = self.partition.n_intervals
        k1 = self.C.shape[1]
        shape = self.shape
        C2 = np.moveaxis(self.C.reshape(N, k1, -1), 2, 1).reshape(-1, k1)  # (N·D, k+1)
        D = int(np.prod(shape)) if shape else 1
        h = np.repeat(self.partition.lengths, D)
        start = np.repeat(self.partition.starts, D)
        lo, hi, tlo, thi = _attained(C2, h)
        elo, ehi = _enclosure(C2, h, lo, hi, int(max_depth))
        out = [x.reshape((N,) + shape) for x in (lo, hi, start + tlo, start + thi, elo, ehi)]
        return Ranges(*out)


def _horner(C: np.ndarray, tau: np.ndarray) -> np.ndarray:
    """Σ_j C[:, j] tau^j (float), C (M, k+1), tau (M,) or (M, c)."""
    if tau.ndim == 2:
        out = np.repeat(C[:, -1:], tau.shape[1], axis=1)
        for j in range(C.shape[1] - 2, -1, -1):
            out = out * tau + C[:, j:j + 1]
        return out
    out = C[:, -1].copy()
    for j in range(C.shape[1] - 2, -1, -1):
        out = out * tau + C[:, j]
    return out


def _critical_points(C: np.ndarray, h: np.ndarray) -> np.ndarray:
    """(M, c) candidate local times: 0, h, the real roots of p' in (0, h) (NaN padded)."""
    M, k1 = C.shape
    k = k1 - 1
    cols = [np.zeros(M), h.copy()]
    if k == 2:
        d0, d1 = C[:, 1], 2.0 * C[:, 2]
        with np.errstate(divide="ignore", invalid="ignore"):
            r = np.where(d1 != 0.0, -d0 / d1, np.nan)
        cols.append(r)
    elif k == 3:
        a, b, c = 3.0 * C[:, 3], 2.0 * C[:, 2], C[:, 1]  # p' = a τ² + b τ + c
        disc = b * b - 4.0 * a * c
        sq = np.sqrt(np.where(disc >= 0, disc, np.nan))
        qq = -0.5 * (b + np.copysign(sq, b))
        with np.errstate(divide="ignore", invalid="ignore"):
            r1 = np.where(a != 0.0, qq / a, np.where(b != 0.0, -c / b, np.nan))
            r2 = np.where((a != 0.0) & (qq != 0.0), c / qq, np.nan)
        cols += [r1, r2]
    elif k > 3:
        dC = C[:, 1:] * np.arange(1, k1)[None, :]
        R = np.full((M, k - 1), np.nan)
        for m in range(M):
            c = dC[m]
            nz = np.flatnonzero(c != 0.0)
            if nz.size == 0 or nz[-1] == 0:
                continue
            rts = np.roots(c[:nz[-1] + 1][::-1])
            rr = rts.real[np.abs(rts.imag) <= 1e-12 * (1.0 + np.abs(rts.real))]
            R[m, :rr.size] = rr
        cols += list(R.T)
    T = np.stack(cols, axis=1)
    inside = (T > 0.0) & (T < h[:, None])
    T = np.where(inside | (np.arange(T.shape[1]) < 2)[None, :], T, np.nan)
    return T


def _attained(C: np.ndarray, h: np.ndarray) -> tuple[np.ndarray, ...]:
    T = _critical_points(C, h)
    V = _horner(C, np.nan_to_num(T, nan=0.0))
    V = np.where(np.isnan(T), np.nan, V)
    ilo, ihi = np.nanargmin(V, axis=1), np.nanargmax(V, axis=1)
    r = np.arange(C.shape[0])
    return V[r, ilo], V[r, ihi], T[r, ilo], T[r, ihi]


def _interval_horner(C: np.ndarray, x: Any) -> Any:
    v = Interval(C[:, -1])
    for j in range(C.shape[1] - 2, -1, -1):
        v = v * x + Interval(C[:, j])
    return v


def _enclosure(C: np.ndarray, h: np.ndarray, lo: np.ndarray, hi: np.ndarray,
               max_depth: int, max_pieces: int = 4096) -> tuple[np.ndarray, np.ndarray]:
    M, k1 = C.shape
    acc_lo, acc_hi = lo.copy(), hi.copy()
    if k1 <= 2:  # constant or linear: the range is the end values (exact floats)
        a = _interval_horner(C, Interval(np.zeros(M)))
        b = _interval_horner(C, Interval(h))
        return np.minimum(a.lo, b.lo), np.maximum(a.hi, b.hi)
    dC = C[:, 1:] * np.arange(1, k1)[None, :]
    scale = np.abs(C).sum(axis=1) * np.maximum(1.0, h) ** (k1 - 1)
    eps = 2.0 ** -44 * np.maximum(scale, np.maximum(np.abs(lo), np.abs(hi)))
    idx = np.arange(M)
    a, b = np.zeros(M), h.copy()
    for depth in range(max_depth + 1):
        I = Interval(a, b)
        mid = 0.5 * (a + b)
        mv = _interval_horner(C[idx], Interval(mid)) + _interval_horner(dC[idx], I) * (
            I - Interval(mid))
        nat = _interval_horner(C[idx], I)
        elo = np.maximum(mv.lo, nat.lo)
        ehi = np.minimum(mv.hi, nat.hi)
        done = (ehi <= hi[idx] + eps[idx]) & (elo >= lo[idx] - eps[idx])
        if depth == max_depth or 2 * int((~done).sum()) > max_pieces:
            done[:] = True  # budget spent: the current enclosures (still rigorous)
        np.minimum.at(acc_lo, idx[done], elo[done])
        np.maximum.at(acc_hi, idx[done], ehi[done])
        keep = ~done
        if not keep.any():
            break
        idx, a, b, mid = idx[keep], a[keep], b[keep], mid[keep]
        idx = np.concatenate([idx, idx])
        a, b = np.concatenate([a, mid]), np.concatenate([mid, b])
    return acc_lo, acc_hi


class SplineEvaluator:
    """q, q̇, q̈ (up to ``derivatives``) of a B-spline trajectory, one span rule.

    Args:
        spline: the :class:`~repro.curves.bspline.BSpline` space.
        P: control points (n_ctrl, dim) [m, rad] (floats or CasADi objects).
        derivatives: highest derivative kept (0 .. degree; default 2).

    ``evaluator(t)`` returns the tuple (q, q̇, ...) at float times (float arrays (m, dim)),
    or as jets for a time jet (float or Interval coefficients); ``evaluator.taylor(t0,
    order)`` the exact jets about float times.
    """

    def __init__(self, spline: Any, P: Any, derivatives: int = 2):
        if isinstance(derivatives, bool) or not isinstance(derivatives, int | np.integer) \
                or not 0 <= derivatives <= spline.degree:
            raise InputError(f"derivatives: expected an integer in [0, {spline.degree}], got "
                             f"{derivatives!r}")
        self.spline = spline
        P = np.asarray(P)
        if P.dtype != object:
            P = spline.check_control_points(P)
        self.pieces = [PiecewisePolynomial.from_bspline(spline, P, r)
                       for r in range(int(derivatives) + 1)]

    @property
    def partition(self) -> Partition:
        """The knot spans."""
        return self.pieces[0].partition

    def values(self, t: Any, derivative: int = 0) -> np.ndarray:
        """d^r q/dt^r at float times (m, dim)."""
        return self.pieces[derivative](t)

    def __call__(self, t: Any) -> tuple[Any, ...]:
        """(q, q̇, ...) at float times or a time jet (float / Interval coefficients)."""
        if _is_jet(t):
            return tuple(p.jet(t) for p in self.pieces)
        return tuple(p(t) for p in self.pieces)

    def taylor(self, t0: Any, order: int) -> tuple[Any, ...]:
        """Exact Taylor jets of order ``order`` of (q, q̇, ...) about float times t0."""
        return tuple(p.jet(np.asarray(t0, dtype=float), order) for p in self.pieces)

    def ranges(self, derivative: int = 0, max_depth: int = 48) -> Ranges:
        """Exact ranges of d^r q/dt^r per knot span (:meth:`PiecewisePolynomial.ranges`)."""
        return self.pieces[derivative].ranges(max_depth)
