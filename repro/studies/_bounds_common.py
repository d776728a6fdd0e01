"""Shared parts of the ``taylor-vs-grid`` and ``bench-bounds`` experiments.

Test functions of time t [s] written once with ``repro.scalars.taylor`` (so the
evaluators can call them on sample arrays and on time jets), random B-spline
trajectories of planar arms, ground truth by dense sampling followed by local
refinement with :func:`scipy.optimize.minimize_scalar` (never by a method under
test), and a timing helper.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from scipy.interpolate import BSpline as ScipyBSpline
from scipy.optimize import minimize_scalar

from repro.curves.bspline import BSpline
from repro.errors import InputError
from repro.models.planar_arm import PlanarArm, three_link, two_link
from repro.scalars import taylor as tl


@dataclass
class TestFunction:
    """A vector function f(t) [unit] on [0, duration] [s], time batch first.

    Attributes:
        name: short name used in tables.
        f: callable on a float array ``(m,)`` or a time jet ``(m,)`` returning ``(m, dim)``.
        duration: time span [s].
        dim: output dimension.
        unit: unit of f.
        interval_multiple: allowed interval counts are multiples of this
            (B-spline trajectories: the number of knot spans, since a jet of a
            spline is exact only inside one span).
        scalar: ``scalar(t, d)`` evaluates component d at one time (refinement).
        breakpoints: times where f is not analytic (knots), for the refinement.
    """

    name: str
    f: Callable
    duration: float
    dim: int
    unit: str
    interval_multiple: int = 1
    scalar: Callable | None = None
    breakpoints: np.ndarray | None = None

    def values(self, t) -> np.ndarray:
        """``f`` at float times ``t`` [s], shape ``(len(t), dim)``."""
        v = np.asarray(self.f(np.asarray(t, dtype=float)), dtype=float)
        return v.reshape(v.shape[0], -1)

    def value_at(self, t: float, d: int) -> float:
        """Component d of f at one time t [s]."""
        if self.scalar is not None:
            return float(self.scalar(t, d))
        return float(self.values(np.array([t]))[0, d])


# ----------------------------------------------------------------- analytic functions

_POLY_ROOTS = (0.15, 0.55, 0.95, 1.35, 1.8)


def _polynomial(t):
    """Degree-6 polynomial on [0, 2] s with interior extrema: 4 (t+0.3) Π (t - r_i)."""
    out = 4.0 * (t + 0.3)
    for r in _POLY_ROOTS:
        out = out * (t - r)
    return tl.stack([out], axis=-1)


_SINES = ((0.8, 2.1, 0.3), (0.5, 5.3, 1.1), (0.3, 11.7, 2.0))


def _sines(t):
    """Σ A_k sin(ω_k t + φ_k) with (A, ω [rad/s], φ [rad]) in ``_SINES``."""
    out = 0.0
    for a, w, p in _SINES:
        out = out + a * tl.sin(w * t + p)
    return tl.stack([out], axis=-1)


def _runge(t):
    """Runge-like 1 / (1 + 25 (t - 1)²) on [0, 2] s (poles at t = 1 ± 0.2 i)."""
    x = t - 1.0
    return tl.stack([1.0 / (1.0 + 25.0 * (x * x))], axis=-1)


def analytic_functions() -> list[TestFunction]:
    """The polynomial, the sum of sines and the Runge-like function (dimensionless)."""
    return [
        TestFunction("polynomial", _polynomial, 2.0, 1, "1"),
        TestFunction("sines", _sines, 2.0, 1, "1"),
        TestFunction("runge", _runge, 2.0, 1, "1"),
    ]


# ----------------------------------------------------------------- arm torques

class ArmTorques:
    """Joint torques τ(t) [N·m] of a planar arm along B-spline trajectories.

    q(t) = Σ P_i B_i(t) [rad] (clamped uniform cubic B-spline of
    :class:`repro.curves.bspline.BSpline`), possibly many trajectories at once
    (``P`` of shape ``(n_ctrl, n_traj, n_joints)``; the output stacks
    trajectories then joints: column ``k * n_joints + j``).  On a time jet the
    jets of q, q̇, q̈ are the exact span polynomials of the spline
    (:meth:`BSpline.span_polynomials`) composed with the jet, valid inside one
    knot span, on any coefficient backend (floats, intervals).
    """

    def __init__(self, arm: PlanarArm, spline: BSpline, P: np.ndarray):
        P = np.asarray(P, dtype=float)
        if P.ndim == 2:
            P = P[:, None, :]
        if P.ndim != 3 or P.shape[0] != spline.n_ctrl or P.shape[2] != arm.n_joints:
            raise InputError(f"P must have shape (n_ctrl, [n_traj,] n_joints) = "
                             f"({spline.n_ctrl}, ., {arm.n_joints}); got {P.shape}")
        self.arm, self.spline, self.P = arm, spline, P
        self.n_traj = P.shape[1]
        self._flat = P.reshape(P.shape[0], -1)
        self._scipy: dict[int, tuple] = {}
        self._polys: dict[int, np.ndarray] = {}

    @property
    def dim(self) -> int:
        """Output dimension n_traj * n_joints."""
        return self.n_traj * self.arm.n_joints

    def _span_polys(self, r: int) -> np.ndarray:
        """(n_spans, degree - r + 1, dim) power coefficients of q^(r) in time from span start."""
        if r not in self._polys:
            self._polys[r] = self.spline.span_polynomials(self._flat, derivative=r)
        return self._polys[r]

    def __call__(self, t):
        if isinstance(t, tl.Jet):
            # q(t) = Σ_j c_j (t - s)^j with the exact polynomial of the knot span holding the
            # jet's constant term (its lower end for an interval backend): valid for any
            # coefficient backend (floats, intervals, symbols) inside one span.
            c0 = t.coefficients[0]
            rep = np.asarray(getattr(c0, "lo", c0), dtype=float).reshape(-1)
            idx = self.spline.span_index(rep)
            x = (t - self.spline.breakpoints[idx])[:, None]
            shape = (rep.size, self.n_traj, self.arm.n_joints)

            def compose(r):
                cc = self._span_polys(r)[idx]                    # (m, deg - r + 1, dim)
                out = cc[:, -1, :]
                for j in range(cc.shape[1] - 2, -1, -1):
                    out = out * x + cc[:, j, :]
                if not isinstance(out, tl.Jet):
                    out = out + 0.0 * x
                return out.reshape(shape)

            tau = self.arm.inverse_dynamics(compose(0), compose(1), compose(2))
            return tau.reshape(rep.size, self.dim)
        t = np.asarray(t, dtype=float)
        shape = (t.size, self.n_traj, self.arm.n_joints)
        q, qd, qdd = (self.spline.evaluate(self._flat, t, r).reshape(shape) for r in range(3))
        return self.arm.inverse_dynamics(q, qd, qdd).reshape(t.size, self.dim)

    def scalar(self, t: float, d: int) -> float:
        """Component d at one time t [s] (scipy splines, for fast refinement)."""
        k, j = divmod(d, self.arm.n_joints)
        if k not in self._scipy:
            s = ScipyBSpline(self.spline.knots, self.P[:, k, :], self.spline.degree)
            self._scipy[k] = (s, s.derivative(1), s.derivative(2))
        s0, s1, s2 = self._scipy[k]
        tau = self.arm.inverse_dynamics(s0(t), s1(t), s2(t))
        return float(tau[j])


def random_control_points(rng: np.random.Generator, n_traj: int, n_ctrl: int,
                          n_joints: int, amplitude: float = 1.2) -> np.ndarray:
    """Seeded random control points [rad], shape ``(n_ctrl, n_traj, n_joints)``.

    Joint 1 around -π/2 (arm hanging) ... uniform offsets in ±amplitude [rad].
    """
    base = np.zeros(n_joints)
    base[0] = -0.5 * np.pi
    return base + rng.uniform(-amplitude, amplitude, size=(n_ctrl, n_traj, n_joints))


def arm_function(name: str, rng: np.random.Generator, n_traj: int = 1, duration: float = 2.0,
                 n_ctrl: int = 7, degree: int = 3, interior: bool = False,
                 max_draws: int = 200) -> TestFunction:
    """Torques of the 2- or 3-link arm (``name`` "arm2" / "arm3") on random trajectories.

    With ``interior=True`` (single trajectory), control points are drawn until
    every joint's maximum lies at least 5 % of the duration away from both
    ends (an extremum at t = 0 or T is caught by every method, since
    all of them evaluate the endpoints exactly); the draws are seeded, so the
    selection is reproducible.
    """
    arm = {"arm2": two_link, "arm3": three_link}[name]()
    spline = BSpline(degree, n_ctrl, duration)
    t = np.linspace(0.0, duration, 1001)
    for _ in range(max_draws):
        P = random_control_points(rng, n_traj, n_ctrl, arm.n_joints)
        f = ArmTorques(arm, spline, P)
        if not interior:
            break
        v = f(t)
        e = t[np.argmax(v, axis=0)]
        if np.all((e > 0.05 * duration) & (e < 0.95 * duration)):
            break
    else:
        raise RuntimeError(f"no trajectory with interior extrema in {max_draws} draws")
    return TestFunction(name, f, duration, f.dim, "N·m", interval_multiple=spline.n_spans,
                        scalar=f.scalar, breakpoints=np.asarray(spline.breakpoints))


# ----------------------------------------------------------------- ground truth

def true_extrema(fn: TestFunction, a: float, b: float, n_dense: int = 2001,
                 dims=None) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """True min and max of each component of f on [a, b] [s].

    Dense sampling (``n_dense`` uniform times plus the breakpoints inside), then
    a bounded scalar minimisation (``scipy.optimize.minimize_scalar``, xatol
    1e-12 s) on the two sample cells around the best sample.

    Returns:
        (min value, argmin [s], max value, argmax [s]), each of shape ``(dim,)``.
    """
    t = np.linspace(a, b, n_dense)
    if fn.breakpoints is not None:
        inner = fn.breakpoints[(fn.breakpoints > a) & (fn.breakpoints < b)]
        t = np.unique(np.concatenate([t, inner]))
    v = fn.values(t)
    dims = range(v.shape[1]) if dims is None else dims
    out = [np.full(v.shape[1], np.nan) for _ in range(4)]
    for d in dims:
        for sign, (val_i, arg_i) in ((1.0, (0, 1)), (-1.0, (2, 3))):
            i = int(np.argmin(sign * v[:, d]))
            lo_t, hi_t = t[max(i - 1, 0)], t[min(i + 1, t.size - 1)]
            best_t, best_v = t[i], v[i, d]
            if hi_t > lo_t:
                res = minimize_scalar(lambda s, d=d, sign=sign: sign * fn.value_at(s, d),
                                      bounds=(lo_t, hi_t), method="bounded",
                                      options={"xatol": 1e-12})
                if res.fun < sign * best_v:
                    best_t, best_v = float(res.x), sign * float(res.fun)
            out[val_i][d], out[arg_i][d] = best_v, best_t
    return out[0], out[1], out[2], out[3]


# ----------------------------------------------------------------- timing

def median_time(fun: Callable[[], object], repeats: int) -> float:
    """Median wall time [s] of ``fun()`` over ``repeats`` calls (after one warm-up)."""
    fun()
    times = []
    for _ in range(max(1, repeats)):
        t0 = time.perf_counter()
        fun()
        times.append(time.perf_counter() - t0)
    return float(np.median(times))


def loglog_slope(h: np.ndarray, e: np.ndarray, floor: float,
                 max_points: int = 5) -> tuple[float, int]:
    """Asymptotic least-squares slope of log e versus log h.

    Uses the ``max_points`` smallest h whose error is finite and above
    ``floor`` (rounding noise); returns (slope, number of points used).  The
    slope is NaN when fewer than 3 points qualify — e.g. an error that is
    exactly 0 at every h — and the caller reports the count.
    """
    h = np.asarray(h, dtype=float)
    e = np.abs(np.asarray(e, dtype=float))
    ok = np.isfinite(e) & (e > floor)
    idx = np.flatnonzero(ok)
    idx = idx[np.argsort(h[idx])][:max_points]
    if idx.size < 3:
        return float("nan"), int(idx.size)
    s = np.polyfit(np.log(h[idx]), np.log(e[idx]), 1)[0]
    return float(s), int(idx.size)
