"""Per-interval polynomials of a configuration function f(q) along a B-spline.

With their sparse Jacobian w.r.t. the control points (the Chebyshev
derivative path).

Setting as in :mod:`repro.dynamics.paths`: every coordinate of q is a B-spline
q(t) = Σ_c P[c] B_c(t) (nq == nv), ``edges`` refine the knot spans, and on
interval i = [e_i, e_{i+1}] (length h_i) each output is approximated by

    y(e_i + τ) ≈ Σ_k C[i, k] τ^k,     τ ∈ [0, h_i] [s],  C[i, k] in [unit / s^k],

the polynomial of degree ``order`` interpolating y at ``order + 1`` Chebyshev
nodes of the interval (error O(h^{order+1}), like the Taylor polynomial's, with a
smaller constant; not a rigorous bound — the rigorous route is jets of the
generic kinematics through :mod:`repro.bounds`).  Values and Jacobians at
the nodes come from a numeric callback (e.g. Pinocchio); the Jacobian of the
coefficients is exact for the interpolant by the chain rule through the linear
B-spline basis.

Layout (that of :class:`repro.dynamics.TorquePolynomials`): values
(N, order + 1, n_out); sparse Jacobian (N (order + 1) n_out, n_ctrl nq), row
``(i (order + 1) + k) n_out + r``, column ``c nq + j`` for ``P[c, j]``;
columns restricted to an optional ``support`` (n_out, nq) mask of the
coordinates each output depends on.
"""

from __future__ import annotations

import time
from collections.abc import Callable

import numpy as np
import scipy.sparse as sps

from repro.errors import InputError

#: f(q, jacobian) -> (y (n_out,), J (n_out, nq) or None when jacobian is False)
Evaluator = Callable[[np.ndarray, bool], tuple[np.ndarray, np.ndarray | None]]


class ConfigurationPolynomials:
    """Chebyshev interpolants of f(q(t)) per interval and their Jacobian.

    Args:
        spline: :class:`repro.curves.bspline.BSpline` of all coordinates.
        edges: interval edges (N + 1,) [s] refining the knot spans.
        order: polynomial order n >= 0.
        nq: number of coordinates.
        n_out: number of outputs of ``fn``.
        fn: the numeric function and its Jacobian (see :data:`Evaluator`).
        support: optional (n_out, nq) bool mask; Jacobian entries outside it are
            structurally zero (the caller guarantees it).

    Attributes:
        edges, first_ctrl (N,), n_intervals, n_params, shape (Jacobian), nodes
        (order + 1,) in [0, 1], build_time [s].
    """

    def __init__(self, spline, edges, order: int, nq: int, n_out: int, fn: Evaluator,
                 support: np.ndarray | None = None):
        from repro.dynamics.paths import interval_taylor_maps

        t0 = time.perf_counter()
        if not isinstance(order, (int, np.integer)) or isinstance(order, bool) or order < 0:
            raise InputError(f"order: expected an integer >= 0, got {order!r}")
        if n_out < 1 or nq < 1:
            raise InputError(f"n_out, nq: must be >= 1, got {n_out}, {nq}")
        self.spline = spline
        self.order = int(order)
        self.nq, self.n_out, self.fn = int(nq), int(n_out), fn
        self.edges, self.first_ctrl, _ = interval_taylor_maps(spline, edges, self.order)
        self.n_intervals = len(self.edges) - 1
        self.n_params = spline.n_ctrl * self.nq
        self.degree = spline.degree
        n, d = self.order, self.degree
        j = np.arange(n + 1)
        s = 0.5 * (1.0 - np.cos((2 * j + 1) * np.pi / (2 * (n + 1))))
        self.nodes = s
        V = s[:, None] ** np.arange(n + 1)[None, :]
        h = np.diff(self.edges)
        self._W = np.linalg.inv(V)[None] / h[:, None, None] ** np.arange(n + 1)[None, :, None]
        t = (self.edges[:-1, None] + h[:, None] * s[None, :]).ravel()
        idx = self.first_ctrl[:, None] + np.arange(d + 1)[None, :]
        B = np.asarray(spline.basis(t, 0)).reshape(self.n_intervals, n + 1, -1)
        self._B = np.take_along_axis(B, idx[:, None, :], axis=2)  # (N, n+1, d+1)
        if support is None:
            support = np.ones((self.n_out, self.nq), dtype=bool)
        support = np.asarray(support, dtype=bool)
        if support.shape != (self.n_out, self.nq):
            raise InputError(f"support: expected shape ({self.n_out}, {self.nq}), "
                             f"got {support.shape}")
        self.support = support
        self._sr, self._sq = np.nonzero(support)
        ii, kk, mm, cc = np.meshgrid(np.arange(self.n_intervals), np.arange(n + 1),
                                     np.arange(self._sr.size), np.arange(d + 1), indexing="ij")
        rows = ((ii * (n + 1) + kk) * self.n_out + self._sr[mm]).ravel()
        cols = ((self.first_ctrl[ii] + cc) * self.nq + self._sq[mm]).ravel()
        self.shape = (self.n_intervals * (n + 1) * self.n_out, self.n_params)
        self._perm = np.lexsort((cols, rows))
        self._indices = cols[self._perm].astype(np.int32)
        self._indptr = np.searchsorted(rows[self._perm], np.arange(self.shape[0] + 1)).astype(
            np.int32)
        self.build_time = time.perf_counter() - t0

    def check_P(self, P) -> np.ndarray:
        """Control points as (n_ctrl, nq) floats (accepts the flattened vector)."""
        P = np.asarray(P, dtype=float)
        if P.shape == (self.n_params,):
            P = P.reshape(self.spline.n_ctrl, self.nq)
        if P.shape != (self.spline.n_ctrl, self.nq):
            raise InputError(f"P: expected shape ({self.spline.n_ctrl}, {self.nq}) or "
                             f"({self.n_params},), got {P.shape}")
        if not np.all(np.isfinite(P)):
            raise InputError("P: contains NaN or infinite values")
        return P

    def node_configurations(self, P) -> np.ndarray:
        """Configurations at the Chebyshev nodes of each interval (N, order + 1, nq) [m, rad]."""
        P = self.check_P(P)
        W = P[self.first_ctrl[:, None] + np.arange(self.degree + 1)[None, :]]
        return np.einsum("ijc,icq->ijq", self._B, W)

    def _nodes(self, Q: np.ndarray, jacobian: bool) -> tuple[np.ndarray, np.ndarray | None]:
        """Values Y (N, k, n_out) and Jacobians JY (N, k, n_out, nq) at node configurations.

        Uses the evaluator's batched form ``fn.batch(Q (M, nq), jacobian)`` when it has one;
        JY is None without ``jacobian``.
        """
        S, k = Q.shape[:2]
        batch = getattr(self.fn, "batch", None)
        if batch is not None:
            Y, J = batch(Q.reshape(-1, self.nq), jacobian)
            return (Y.reshape(S, k, self.n_out),
                    None if J is None else J.reshape(S, k, self.n_out, self.nq))
        Y = np.empty((S, k, self.n_out))
        JY = np.empty((S, k, self.n_out, self.nq)) if jacobian else None
        for i in range(S):
            for j in range(k):
                y, J = self.fn(Q[i, j], jacobian)
                Y[i, j] = y
                if jacobian:
                    JY[i, j] = J
        return Y, JY

    def values(self, P) -> np.ndarray:
        """Coefficients (N, order + 1, n_out) [unit / s^k]."""
        Y, _ = self._nodes(self.node_configurations(P), False)
        return np.einsum("ikj,ijr->ikr", self._W, Y)

    @property
    def support_entries(self) -> tuple[np.ndarray, np.ndarray]:
        """The (output, coordinate) index pairs of the ``support`` mask.

        In the order of the ``S`` axis of :meth:`jacobian_blocks`.
        """
        return self._sr, self._sq

    def jacobian_blocks(self, P) -> tuple[np.ndarray, np.ndarray]:
        """Coefficients and the dense Jacobian blocks (N, order + 1, S, degree + 1).

        Entry ``[i, k, s, c]`` is d C[i, k, r_s] / d P[first_ctrl[i] + c, j_s] with
        ``(r_s, j_s) = support_entries[s]``; every other entry is structurally zero.
        """
        Y, JY = self._nodes(self.node_configurations(P), True)
        C = np.einsum("ikj,ijr->ikr", self._W, Y)
        blocks = np.einsum("ikj,ijm,ijc->ikmc", self._W, JY[:, :, self._sr, self._sq], self._B)
        return C, blocks

    def jacobian(self, P) -> tuple[np.ndarray, sps.csr_array]:
        """Coefficients and their sparse Jacobian w.r.t. the flattened control points."""
        C, blocks = self.jacobian_blocks(P)
        J = sps.csr_array((blocks.ravel()[self._perm], self._indices, self._indptr),
                          shape=self.shape)
        return C, J

    def evaluate(self, C: np.ndarray, t) -> np.ndarray:
        """Polynomials ``C`` at times t (M,) [s] -> (M, n_out)."""
        t = np.atleast_1d(np.asarray(t, dtype=float))
        i = np.clip(np.searchsorted(self.edges, t, side="right") - 1, 0, self.n_intervals - 1)
        tau = t - self.edges[i]
        pw = tau[:, None] ** np.arange(C.shape[1])[None, :]
        return np.einsum("mk,mkr->mr", pw, C[i])


    def curvature(self, P, mu, jet) -> np.ndarray:
        """Exact curvature of the interpolants, per interval.

        ∇²_{P_w} Σ_{k,r} μ[i, k, r] C[i, k, r] = Σ_j B_jᵀ ∇²_q(ν_j · y)(q_j) B_j with
        ν_j = Σ_k μ_k W_kj, the node Hessians ∇²_q from ``jet`` (compiled; no per-node
        Python loop).

        Args:
            P: control points (n_ctrl, nq) or flattened.
            mu: (N, order + 1, n_out) weights of the coefficients.
            jet: an order-0 :class:`repro.dynamics.jet_functions.JetFunction` of y (input q
                only), e.g. :func:`repro.dynamics.jet_graphs.distances` (robot, 0, pairs) or
                :func:`repro.dynamics.jet_graphs.configuration_map` of the pose residuals.

        Returns:
            (N, (degree + 1) nq, (degree + 1) nq), index ``c nq + j``.
        """
        from repro.dynamics.jet_graphs import window_hessian

        mu = np.asarray(mu, dtype=float)
        N, n1 = self.n_intervals, self._W.shape[1]
        if mu.shape != (N, n1, self.n_out) or not np.all(np.isfinite(mu)):
            raise InputError(f"mu: expected finite weights of shape {(N, n1, self.n_out)}, "
                             f"got {mu.shape}")
        if jet.order != 0 or jet.n_out != self.n_out or jet.n_in != self.nq:
            raise InputError(f"jet: expected an order-0 graph of q ({self.nq}) with "
                             f"{self.n_out} outputs")
        Q = self.node_configurations(P).reshape(-1, self.nq)
        nu = np.einsum("ikr,ikj->ijr", mu, self._W).reshape(-1, 1, self.n_out)
        H = jet.hessians(Q, nu)[:, None]  # (N n1, 1, nq, nq)
        return window_hessian(self._B.reshape(-1, 1, 1, self._B.shape[-1]), H,
                              per=self._B.shape[1])


__all__ = ["ConfigurationPolynomials", "Evaluator"]
