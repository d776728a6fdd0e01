"""Per-interval polynomials of the torques and of D2, and their Jacobians w.r.t. the
B-spline control points: the derivative paths the optimiser needs.

Setting: every coordinate of q (floating base included, nq == nv) is a
B-spline q(t) = Σ_c P[c] B_c(t) of one :class:`repro.bspline.BSpline`;
``edges`` are interval edges [s] that refine the knot spans (each interval
lies inside one span, so q, q̇, q̈ are exact polynomials on it).  On interval
i = [e_i, e_{i+1}] (length h_i), every output is a polynomial of degree
``order`` in the local time τ = t - e_i ∈ [0, h_i] [s]:

    y(e_i + τ) ≈ Σ_k C[i, k] τ^k,    y = [Γ_free (n_act) ; D2 (6)]

with Γ_free the actuated rows of :func:`repro.dynamics.split` [N·m] and D2
= [Mx, My, Mz, Fx, Fy, Fz] [N·m, N] (world frame, moments about the origin,
Eq. 9 sign).  ``C[i, k]`` is in [unit / s^k].

Layout (all paths):
    * values: ``PolyValues.coefficients`` of shape (N, order + 1, n_out),
      n_out = n_act + 6; ``.gamma`` = [..., :n_act], ``.wrench`` = [..., n_act:].
    * parameters: ``P`` of shape (n_ctrl, nq), flattened in C order
      (``P.reshape(-1)[c * nq + j] == P[c, j]``, the convention of
      :mod:`repro.bspline`).
    * Jacobian: ``scipy.sparse.csr_array`` of shape
      (N * (order + 1) * n_out, n_ctrl * nq), row ``(i * (order + 1) + k) * n_out + r``;
      or, from :meth:`TorquePolynomials.jacobian_blocks`, dense blocks
      (N, order + 1, n_out, degree + 1, nq) with ``first_ctrl[i]`` the first of
      the ``degree + 1`` control points interval i depends on.

Paths:
    * ``"numpy"``: Taylor jets with numpy coefficients through the generic
      RNEA (the paper's Taylor coefficients, about each interval start); values only.
    * ``"casadi"``: the same Taylor jets with CasADi SX coefficients: one
      interval's graph (symbolic window control points and a numeric Taylor
      map as a second input) built once, ``Function.map`` over intervals,
      Jacobian by CasADi (symbolic ``jacobian`` of the single-interval function,
      mapped).  Values equal the numpy path's to rounding.
    * ``"chebyshev"``: interpolation of Γ_free and D2 at ``order + 1`` Chebyshev
      nodes per interval, values from Pinocchio (``computeRNEADerivatives``,
      ``getCentroidalDynamicsDerivatives``, C++) and the exact Jacobian of the
      interpolant by the chain rule through the (linear) B-spline basis.  Not
      the Taylor polynomial: it interpolates the true function at the nodes
      (error O(h^{order+1}) like Taylor's, smaller constant).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from typing import Any

import numpy as np
import pinocchio as pin
import scipy.sparse as sps

from repro.dynamics.compiled import compiled, expanded_model
from repro.dynamics.rnea import split
from repro.errors import InputError, NotFoundError

PATHS = ("numpy", "casadi", "chebyshev")


# ----------------------------------------------------------------------------
# intervals and per-interval jets of the spline
# ----------------------------------------------------------------------------


def check_edges(spline, edges) -> tuple[np.ndarray, np.ndarray]:
    """Validate interval edges that refine the knot spans.

    Args:
        spline: a :class:`repro.bspline.BSpline`.
        edges: increasing times (N + 1,) from 0 to ``spline.duration`` [s]
            containing every breakpoint of the spline.

    Returns:
        (edges as floats, span index of each interval (N,)).
    """
    e = np.asarray(edges, dtype=float)
    if e.ndim != 1 or e.size < 2 or not np.all(np.isfinite(e)):
        raise InputError("edges: expected a 1-D array of at least 2 finite times [s]")
    if np.any(np.diff(e) <= 0):
        raise InputError("edges: must be strictly increasing")
    T = spline.duration
    tol = 1e-9 * T
    if abs(e[0]) > tol or abs(e[-1] - T) > tol:
        raise InputError(f"edges: must start at 0 and end at the duration {T} s")
    e[0], e[-1] = 0.0, T
    bp = np.asarray(spline.breakpoints, dtype=float)
    for b in bp:
        if np.min(np.abs(e - b)) > tol:
            raise InputError(f"edges: must refine the knot spans; breakpoint {b} s is missing")
    mid = 0.5 * (e[:-1] + e[1:])
    span = np.asarray(spline.span_index(mid), dtype=int)
    return e, span


def interval_taylor_maps(spline, edges, order: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Local Taylor maps of q on each interval, restricted to the interval's window.

    Returns:
        (edges (N + 1,), first_ctrl (N,), T (N, order + 3, degree + 1)) with
        q^{(k)}(e_i) / k! = T[i, k] @ P[first_ctrl[i] : first_ctrl[i] + degree + 1]
        (k up to order + 2, enough for exact order-``order`` jets of q̈).
    """
    e, span = check_edges(spline, edges)
    d = spline.degree
    M = spline.taylor_map(e[:-1], order + 2)  # (N, order + 3, n_ctrl)
    first = span.copy()  # clamped spline: span s uses control points s .. s + d
    idx = first[:, None] + np.arange(d + 1)[None, :]
    T = np.take_along_axis(M, idx[:, None, :], axis=2)
    # everything outside the window must vanish (sanity check of the span logic)
    mask = np.ones(M.shape, dtype=bool)
    np.put_along_axis(mask, idx[:, None, :], False, axis=2)
    if np.max(np.abs(M[mask]), initial=0.0) > 1e-9 * max(1.0, np.max(np.abs(M))):
        raise InputError("edges: an interval straddles a knot span")
    return e, first, T


def spline_jets(spline, P, edges, order: int):
    """Per-interval Taylor jets of q, q̇, q̈ about every interval start, all at once.

    Args:
        spline: :class:`repro.bspline.BSpline` of the trajectory.
        P: control points (n_ctrl, dim) [m, rad].
        edges: interval edges refining the knot spans (N + 1,) [s].
        order: jet order n.

    Returns:
        (q, qd, qdd): :class:`repro.taylor.Jet` of shape (N, dim) and order n,
        exact on each interval (q is a polynomial of the spline degree there).
        Units [m, rad], [·/s], [·/s²]; coefficient k in [· / s^k].
    """
    from repro.taylor import Jet

    P = spline.check_control_points(P)
    if P.ndim == 1:
        P = P[:, None]
    _, first, T = interval_taylor_maps(spline, edges, order)
    d = spline.degree
    win = P[first[:, None] + np.arange(d + 1)[None, :]]  # (N, d + 1, dim)
    Q = np.einsum("ikc,icj->kij", T, win)  # (order + 3, N, dim)
    k = np.arange(order + 1, dtype=float)[:, None, None]
    return (Jet(Q[: order + 1]), Jet((k + 1) * Q[1: order + 2]),
            Jet((k + 1) * (k + 2) * Q[2: order + 3]))


# ----------------------------------------------------------------------------
# the interface
# ----------------------------------------------------------------------------


@dataclass
class PolyValues:
    """Per-interval power-basis coefficients of [Γ_free ; D2].

    Attributes:
        coefficients: (N, order + 1, n_act + 6), coefficient k in [unit / s^k]
            of the local time τ ∈ [0, h_i] [s].
        n_act: number of actuated rows.
    """

    coefficients: np.ndarray
    n_act: int

    @property
    def gamma(self) -> np.ndarray:
        """(N, order + 1, n_act) [N·m / s^k]."""
        return self.coefficients[..., : self.n_act]

    @property
    def wrench(self) -> np.ndarray:
        """(N, order + 1, 6): D2 = [Mx, My, Mz, Fx, Fy, Fz] [N·m / s^k, N / s^k]."""
        return self.coefficients[..., self.n_act:]

    def evaluate(self, edges: np.ndarray, t) -> np.ndarray:
        """The polynomials at times ``t`` (M,) [s] -> (M, n_out)."""
        t = np.atleast_1d(np.asarray(t, dtype=float))
        i = np.clip(np.searchsorted(edges, t, side="right") - 1, 0, len(edges) - 2)
        tau = t - edges[i]
        C = self.coefficients[i]  # (M, n+1, n_out)
        pw = tau[:, None] ** np.arange(C.shape[1])[None, :]
        return np.einsum("mk,mkr->mr", pw, C)


class TorquePolynomials:
    """Γ_free and D2 polynomials per interval and their Jacobian w.r.t. control points.

    Args:
        robot: ``pinocchio.Model`` or ``RobotModel`` with nq == nv (composite base).
        spline: :class:`repro.bspline.BSpline` shared by all coordinates.
        edges: interval edges (N + 1,) [s] refining the knot spans.
        order: polynomial order n (n + 1 coefficients per interval).
        path: ``"chebyshev"`` (default), ``"casadi"`` or ``"numpy"``.
        casadi_parallel: ``Function.map`` parallelisation (``"serial"``, ``"thread"``).
        casadi_jacobian: ``"symbolic"`` (SX jacobian of one interval, mapped) or
            ``"lazy"`` (CasADi's own Jacobian of the mapped MX function, built by
            its AD on demand).

    Attributes:
        build_time: seconds spent in the constructor [s].
        n_intervals, order, n_act, n_out, n_params: sizes.
        first_ctrl: (N,) first control point of each interval's window.
    """

    def __init__(self, robot, spline, edges, order: int = 4, path: str = "chebyshev",
                 casadi_parallel: str = "serial", casadi_jacobian: str = "symbolic"):
        t0 = time.perf_counter()
        if path not in PATHS:
            raise NotFoundError("derivative path", path, PATHS)
        if not isinstance(order, (int, np.integer)) or order < 0:
            raise InputError(f"order: expected an integer >= 0, got {order!r}")
        self.robot = robot
        self.c = compiled(robot)
        if self.c.nq != self.c.nv:
            raise InputError("robot: the spline paths need nq == nv (composite base)")
        self.spline = spline
        self.order = int(order)
        self.path = path
        self.edges, self.first_ctrl, self.taylor_maps = interval_taylor_maps(
            spline, edges, self.order)
        self.n_intervals = len(self.edges) - 1
        self.n_act = self.c.nv - self.c.n_base
        self.n_out = self.n_act + 6
        self.nq = self.c.nq
        self.n_params = spline.n_ctrl * self.nq
        self.degree = spline.degree
        self._csr_pattern: tuple[Any, np.ndarray] | None = None
        if path == "chebyshev":
            self._init_chebyshev()
        elif path == "casadi":
            self._init_casadi(casadi_parallel, casadi_jacobian)
        self.build_time = time.perf_counter() - t0

    # -------------------------------------------------------------- common
    def _check_P(self, P) -> np.ndarray:
        P = np.asarray(P, dtype=float)
        if P.shape == (self.n_params,):
            P = P.reshape(self.spline.n_ctrl, self.nq)
        if P.shape != (self.spline.n_ctrl, self.nq):
            raise InputError(
                f"P: expected shape ({self.spline.n_ctrl}, {self.nq}) or ({self.n_params},),"
                f" got {P.shape}")
        if not np.all(np.isfinite(P)):
            raise InputError("P: contains NaN or infinite values")
        return P

    def _windows(self, P: np.ndarray) -> np.ndarray:
        d = self.degree
        return P[self.first_ctrl[:, None] + np.arange(d + 1)[None, :]]  # (N, d+1, nq)

    def values(self, P) -> PolyValues:
        """Per-interval coefficients of [Γ_free ; D2] for control points ``P`` (n_ctrl, nq)."""
        P = self._check_P(P)
        if self.path == "numpy":
            return self._values_numpy(P)
        if self.path == "casadi":
            return self._values_casadi(P)
        return self._values_chebyshev(P)

    def jacobian_blocks(self, P) -> tuple[PolyValues, np.ndarray]:
        """Values and dense per-interval Jacobian blocks (N, n+1, n_out, degree+1, nq)."""
        P = self._check_P(P)
        if self.path == "numpy":
            raise InputError("path: 'numpy' gives values only; use 'chebyshev' or 'casadi'")
        if self.path == "casadi":
            return self._jacobian_casadi(P)
        return self._jacobian_chebyshev(P)

    def jacobian(self, P) -> tuple[PolyValues, sps.csr_array]:
        """Values and the sparse Jacobian (N (n+1) n_out, n_ctrl nq) (layout: module doc)."""
        vals, blocks = self.jacobian_blocks(P)
        return vals, self.blocks_to_csr(blocks)

    def blocks_to_csr(self, blocks: np.ndarray) -> sps.csr_array:
        """Scatter dense blocks into the sparse Jacobian (pattern computed once)."""
        if self._csr_pattern is None:
            N, n1, r, d1, nq = blocks.shape
            i, k, rr, c, j = np.meshgrid(np.arange(N), np.arange(n1), np.arange(r),
                                         np.arange(d1), np.arange(nq), indexing="ij")
            rows = ((i * n1 + k) * r + rr).ravel()
            cols = ((self.first_ctrl[i] + c) * nq + j).ravel()
            shape = (N * n1 * r, self.n_params)
            order = np.lexsort((cols, rows))
            indptr = np.searchsorted(rows[order], np.arange(shape[0] + 1))
            self._csr_pattern = ((cols[order].astype(np.int32), indptr.astype(np.int32),
                                  shape), order)
        (indices, indptr, shape), order = self._csr_pattern
        return sps.csr_array((blocks.ravel()[order], indices, indptr), shape=shape)

    # --------------------------------------------------------------- numpy
    def _values_numpy(self, P: np.ndarray) -> PolyValues:
        qj, vj, aj = spline_jets(self.spline, P, self.edges, self.order)
        g, w = split(self.robot, qj, vj, aj)
        C = np.concatenate([np.asarray(g.coefficients), np.asarray(w.coefficients)], axis=-1)
        return PolyValues(np.moveaxis(C, 0, 1).copy(), self.n_act)

    # ----------------------------------------------------------- chebyshev
    def _init_chebyshev(self) -> None:
        n = self.order
        self.pin_model = expanded_model(self.robot)
        self.pin_data = self.pin_model.createData()
        j = np.arange(n + 1)
        s = 0.5 * (1.0 - np.cos((2 * j + 1) * np.pi / (2 * (n + 1))))  # nodes in [0, 1]
        self.cheb_nodes = s
        V = s[:, None] ** np.arange(n + 1)[None, :]
        h = np.diff(self.edges)
        # C[i, k] = sum_j (Vinv[k, j] / h_i^k) y(e_i + h_i s_j)
        self.cheb_W = np.linalg.inv(V)[None, :, :] / h[:, None, None] ** np.arange(n + 1)[
            None, :, None]  # (N, n+1, n+1)
        t = (self.edges[:-1, None] + h[:, None] * s[None, :]).ravel()
        d = self.degree
        idx = (self.first_ctrl[:, None] + np.arange(d + 1)[None, :])  # (N, d+1)
        self.cheb_B = []
        for r in range(3):
            B = np.asarray(self.spline.basis(t, r)).reshape(self.n_intervals, n + 1, -1)
            self.cheb_B.append(np.take_along_axis(B, idx[:, None, :], axis=2))  # (N,n+1,d+1)
        self._cheb_B_stack = np.stack(self.cheb_B)  # (3, N, n+1, d+1)
        self.mass = self.c.total_mass
        self.g = self.c.gravity

    def _cheb_states(self, P):
        W = self._windows(P)  # (N, d+1, nq)
        return [np.einsum("ijc,icq->ijq", B, W).reshape(-1, self.nq) for B in self.cheb_B]

    def _wrench_from_centroidal(self, dhg: np.ndarray, com: np.ndarray, out: np.ndarray
                                ) -> np.ndarray:
        """D2 from the centroidal momentum rate; writes ``out`` (6,), returns F (3,)."""
        F = dhg[:3] - self.mass * self.g
        L = dhg[3:]
        out[0] = -(L[0] + com[1] * F[2] - com[2] * F[1])
        out[1] = -(L[1] + com[2] * F[0] - com[0] * F[2])
        out[2] = -(L[2] + com[0] * F[1] - com[1] * F[0])
        out[3:] = -F
        return F

    def _values_chebyshev(self, P: np.ndarray) -> PolyValues:
        Q, V, A = self._cheb_states(P)
        m, d = self.pin_model, self.pin_data
        nb, na = self.c.n_base, self.n_act
        Y = np.empty((Q.shape[0], self.n_out))
        for j in range(Q.shape[0]):
            Y[j, :na] = pin.rnea(m, d, Q[j], V[j], A[j])[nb:]
            pin.computeCentroidalMomentumTimeVariation(m, d, Q[j], V[j], A[j])
            self._wrench_from_centroidal(d.dhg.vector, d.com[0], Y[j, na:])
        Y = Y.reshape(self.n_intervals, self.order + 1, self.n_out)
        return PolyValues(np.einsum("ikj,ijr->ikr", self.cheb_W, Y), self.n_act)

    def _jacobian_chebyshev(self, P: np.ndarray) -> tuple[PolyValues, np.ndarray]:
        Q, V, A = self._cheb_states(P)
        m, d = self.pin_model, self.pin_data
        nb, na, nv = self.c.n_base, self.n_act, self.c.nv
        M = Q.shape[0]
        Y = np.empty((M, self.n_out))
        D = np.empty((3, M, self.n_out, nv))  # d y / d(q, v, a) at every node
        cx = np.zeros((3, 3))
        Fx = np.zeros((3, 3))
        inv_mass = 1.0 / self.mass
        rnea_d = pin.computeRNEADerivatives
        cent_d = pin.getCentroidalDynamicsDerivatives
        for j in range(M):
            dq, dv, da = rnea_d(m, d, Q[j], V[j], A[j])
            Y[j, :na] = d.tau[nb:]
            D[0, j, :na] = dq[nb:]
            D[1, j, :na] = dv[nb:]
            D[2, j, :na] = da[nb:]
            _, hq, hv, ha = cent_d(m, d)
            c = d.com[0]
            F = self._wrench_from_centroidal(d.dhg.vector, c, Y[j, na:])
            cx[0, 1], cx[0, 2], cx[1, 2] = -c[2], c[1], -c[0]
            cx[1, 0], cx[2, 0], cx[2, 1] = c[2], -c[1], c[0]
            Fx[0, 1], Fx[0, 2], Fx[1, 2] = -F[2], F[1], -F[0]
            Fx[1, 0], Fx[2, 0], Fx[2, 1] = F[2], -F[1], F[0]
            # D2 = -[L' + c x F ; F]: dD2 = -[dL' + c^ dF - F^ dc ; dF], dc = Jcom dq
            for k, H in enumerate((hq, hv, ha)):
                D[k, j, na + 3:] = -H[:3]
                D[k, j, na:na + 3] = -(H[3:] + cx @ H[:3])
            D[0, j, na:na + 3] += Fx @ (ha[:3] * inv_mass)
        N, n1 = self.n_intervals, self.order + 1
        Y = Y.reshape(N, n1, self.n_out)
        D = D.reshape(3, N, n1, self.n_out, nv)
        # dC[i, k, r, c, q] = sum_{s, j} W[i, k, j] D[s, i, j, r, q] B_s[i, j, c]
        WB = np.einsum("ikj,sijc->sikjc", self.cheb_W, self._cheb_B_stack)  # small
        dC = np.zeros((N, n1, self.n_out, self.degree + 1, nv))
        for s_ in range(3):
            dC += np.matmul(WB[s_].transpose(0, 1, 3, 2).reshape(N, n1 * (self.degree + 1), n1),
                            D[s_].reshape(N, n1, -1)).reshape(
                N, n1, self.degree + 1, self.n_out, nv).transpose(0, 1, 3, 2, 4)
        C = np.einsum("ikj,ijr->ikr", self.cheb_W, Y)
        return PolyValues(C, self.n_act), dC

    # -------------------------------------------------------------- casadi
    def _init_casadi(self, parallel: str, jac_mode: str) -> None:
        import casadi as ca

        from repro.taylor import Jet

        if parallel not in ("serial", "thread", "openmp"):
            raise InputError(f"casadi_parallel: expected serial/thread/openmp, got {parallel!r}")
        if jac_mode not in ("symbolic", "lazy"):
            raise InputError(f"casadi_jacobian: expected symbolic/lazy, got {jac_mode!r}")
        n, d, nq = self.order, self.degree, self.nq
        Pw = ca.SX.sym("P", (d + 1) * nq)
        Tw = ca.SX.sym("T", (n + 3) * (d + 1))
        Pm = ca.reshape(Pw, nq, d + 1).T  # Pm[c, j] = Pw[c nq + j]
        Tm = ca.reshape(Tw, d + 1, n + 3).T  # Tm[k, c] = Tw[k (d+1) + c]
        Qc = ca.mtimes(Tm, Pm)  # (n + 3, nq)

        def obj(rows: list[int], fac) -> np.ndarray:
            arr = np.empty((len(rows), nq), dtype=object)
            for a, k in enumerate(rows):
                for j in range(nq):
                    arr[a, j] = Qc[k, j] * float(fac(a))
            return arr

        t0 = time.perf_counter()
        qj = Jet(obj(list(range(n + 1)), lambda k: 1.0))
        vj = Jet(obj(list(range(1, n + 2)), lambda k: k + 1))
        aj = Jet(obj(list(range(2, n + 3)), lambda k: (k + 1) * (k + 2)))
        g, w = split(self.robot, qj, vj, aj)
        out = []
        for k in range(n + 1):
            out.extend(g.coefficients[k, r] for r in range(self.n_act))
            out.extend(w.coefficients[k, r] for r in range(6))
        y = ca.vertcat(*out)
        self.casadi_graph_time = time.perf_counter() - t0
        t0 = time.perf_counter()
        f = ca.Function("dyn_interval", [Pw, Tw], [y])
        self.casadi_f = f
        self.casadi_nodes = int(f.n_instructions())
        self.casadi_map = f.map(self.n_intervals, parallel)
        if jac_mode == "symbolic":
            J = ca.jacobian(y, Pw)
            fj = ca.Function("dyn_interval_jac", [Pw, Tw], [y, J])
            self.casadi_jac_nodes = int(fj.n_instructions())
            self.casadi_jac_map = fj.map(self.n_intervals, parallel)
        else:  # lazy: CasADi derives the mapped MX function's Jacobian itself
            Pall = ca.MX.sym("Pall", (d + 1) * nq, self.n_intervals)
            Tall = ca.MX.sym("Tall", (n + 3) * (d + 1), self.n_intervals)
            Ymap = self.casadi_map(Pall, Tall)
            Jmap = ca.jacobian(ca.vec(Ymap), ca.vec(Pall))
            fj = ca.Function("dyn_jac_all", [Pall, Tall], [Ymap, Jmap])
            self.casadi_jac_nodes = -1  # an MX graph: no SX instruction count
            self.casadi_jac_map = fj
        self.casadi_jac_mode = jac_mode
        self.casadi_function_time = time.perf_counter() - t0
        N = self.n_intervals
        self._casadi_T = self.taylor_maps.reshape(N, -1).T.copy()  # ((n+3)(d+1), N)

    def _casadi_inputs(self, P: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        W = self._windows(P).reshape(self.n_intervals, -1)  # (N, (d+1) nq), row-major
        return W.T.copy(), self._casadi_T

    def _values_casadi(self, P: np.ndarray) -> PolyValues:
        W, T = self._casadi_inputs(P)
        Y = np.asarray(self.casadi_map(W, T))  # (n_rows, N)
        C = Y.T.reshape(self.n_intervals, self.order + 1, self.n_out)
        return PolyValues(C, self.n_act)

    def _jacobian_casadi(self, P: np.ndarray) -> tuple[PolyValues, np.ndarray]:
        W, T = self._casadi_inputs(P)
        Y, J = self.casadi_jac_map(W, T)
        N, n1, r = self.n_intervals, self.order + 1, self.n_out
        d1, nq = self.degree + 1, self.nq
        C = np.asarray(Y).T.reshape(N, n1, r)
        if self.casadi_jac_mode == "symbolic":
            J = np.asarray(J)  # (rows, N * cols): block i in columns i*cols:(i+1)*cols
            blocks = J.reshape(n1 * r, N, d1 * nq).transpose(1, 0, 2)
        else:
            Jd = ca_dense(J)  # block diagonal; vec() is column-major
            rows = n1 * r
            cols = d1 * nq
            blocks = np.stack([Jd[i * rows:(i + 1) * rows, i * cols:(i + 1) * cols]
                               for i in range(N)])
        return PolyValues(C, self.n_act), blocks.reshape(N, n1, r, d1, nq)


def ca_dense(x) -> np.ndarray:
    """A CasADi DM (possibly sparse) as a dense numpy array."""
    import casadi as ca

    return np.asarray(ca.DM(x).full())


def order_factorials(order: int) -> np.ndarray:
    """k! for k = 0..order (to convert Taylor coefficients to derivatives)."""
    return np.array([math.factorial(k) for k in range(order + 1)], dtype=float)


__all__ = ["PATHS", "PolyValues", "TorquePolynomials", "check_edges", "interval_taylor_maps",
           "spline_jets"]
