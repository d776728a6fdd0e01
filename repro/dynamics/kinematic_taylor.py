"""Taylor polynomials of a configuration function y(q(t)) per interval.

The paper's approximation (Eq. 2) for the kinematic rows, with Jacobian blocks and exact
curvature.

Setting of :mod:`repro.dynamics.kinematic_polynomials`: every coordinate of q is a
B-spline, ``edges`` refine the knot spans; on interval i = [e_i, e_{i+1}]

    y(e_i + τ) ≈ Σ_k C[i, k] τ^k,     τ ∈ [0, h_i] [s],  C[i, k] in [unit / s^k],

the order-n Taylor polynomial of y about the interval start (``expansion="start"``, the
paper) or about its midpoint (``"mid"``, re-expressed about the start: the same layout),
from Taylor jets of y (contact pose residuals, :func:`repro.contact.pose.pose_residuals`;
sphere-pair distances, :func:`repro.dynamics.collision.distances`) through the spline's
interval Taylor maps, compiled (:mod:`repro.dynamics.jet_graphs`).  The Chebyshev
interpolant of :class:`~repro.dynamics.kinematic_polynomials.ConfigurationPolynomials`
has the same layout:

* values (N, order + 1, n_out);
* Jacobian blocks (N, order + 1, S, degree + 1), entry ``[i, k, s, c]`` =
  ∂C[i, k, r_s] / ∂P[first_ctrl[i] + c, j_s] with ``(r_s, j_s) = support_entries[s]``;
* sparse Jacobian (N (order + 1) n_out, n_ctrl nq), row ``(i (order + 1) + k) n_out + r``;
* curvature blocks (N, (d + 1) nq, (d + 1) nq): ∇²_{P_w} Σ_{k,r} μ[i, k, r] C[i, k, r]
  over the window P_w of interval i (index ``c nq + j`` for P[first_ctrl[i] + c, j]).
"""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import Any

import numpy as np

from repro.dynamics import jet_graphs as jg
from repro.dynamics.kinematic_polynomials import ConfigurationPolynomials
from repro.errors import InputError


class KinematicTaylorPolynomials(ConfigurationPolynomials):
    """Order-n Taylor polynomials of y(q(t)) per interval and their derivatives.

    The layout (windows, support, sparse pattern, :meth:`jacobian`, :meth:`evaluate`,
    :meth:`check_P`) is that of the Chebyshev evaluator it derives from; values, blocks and
    curvature come from the jet graph.

    Args:
        robot: ``RobotModel`` (or ``pinocchio.Model``) with nq == nv.
        spline: the B-spline of all coordinates.
        edges: interval edges refining the knot spans [s].
        order: polynomial order n.
        function: q jet (nq,) -> jet (n_out,), written with :mod:`repro.scalars.taylor`
            and the generic kinematics (e.g. ``lambda q: pose_residuals(robot, q, t)``).
        n_out: number of outputs.
        support: (n_out, nq) bool, the coordinates each output depends on (Jacobian
            entries outside are structurally zero; the caller guarantees it).
        description: JSON-able, what determines ``function`` besides the model (the
            compiled-code cache key, :func:`repro.dynamics.jet_graphs.configuration_map`).
        name: label of the graph.
        backend: ``"compiled"`` (C, cached) or ``"vm"``.
        expansion: ``"start"`` or ``"mid"`` (:data:`repro.dynamics.paths.EXPANSIONS`).

    Attributes:
        jet: the :class:`~repro.dynamics.jet_functions.JetFunction`; taylor_maps
        (N, n + 3, d + 1); expansion; and those of the Chebyshev evaluator.
    """

    def __init__(self, robot, spline, edges, order: int, function: Callable[[Any], Any],
                 n_out: int, support: np.ndarray, description: dict[str, Any],
                 name: str = "configuration map", backend: str = "compiled",
                 expansion: str = "start"):
        from repro.dynamics.compiled import compiled
        from repro.dynamics.paths import interval_taylor_maps, shift_to_start

        t0 = time.perf_counter()
        c = compiled(robot)
        if c.nq != c.nv:
            raise InputError("robot: the spline paths need nq == nv (composite base)")
        super().__init__(spline, edges, order, c.nq, n_out, _no_numeric, support)
        self.robot, self.expansion = robot, expansion
        _, _, self.taylor_maps = interval_taylor_maps(spline, edges, self.order, expansion)
        self._shift = None if expansion == "start" else shift_to_start(np.diff(self.edges),
                                                                       self.order)
        self.jet = jg.configuration_map(robot, self.order, name, function, self.n_out,
                                        description, backend)
        self.build_time = time.perf_counter() - t0

    @classmethod
    def for_distances(cls, robot, spline, edges, order: int = 4, pairs=None,
                      backend: str = "compiled", expansion: str = "start"
                      ) -> KinematicTaylorPolynomials:
        """Sphere-pair distances (outputs and support of :class:`DistancePolynomials`).

        Args:
            robot: ``RobotModel`` with collision spheres.
            spline: the B-spline of all coordinates.
            edges: interval edges refining the knot spans [s].
            order: polynomial order n.
            pairs: :class:`repro.dynamics.collision.SpherePair` list (default: every pair
                of ``robot.collision_pairs``).
            backend: ``"compiled"`` or ``"vm"``.
            expansion: ``"start"`` or ``"mid"``.
        """
        from repro.dynamics.collision import _NumericKinematics, distances, sphere_pairs

        pairs = list(sphere_pairs(robot) if pairs is None else pairs)
        support = _NumericKinematics(robot, pairs).support
        desc = {"pairs": [[p.frame_a, list(p.center_a), p.radius_a, p.frame_b,
                           list(p.center_b), p.radius_b] for p in pairs]}
        obj = cls(robot, spline, edges, order, lambda q: distances(robot, q, pairs), len(pairs),
                  support, desc, "sphere distances", backend, expansion)
        obj.pairs = pairs
        obj.n_pairs = len(pairs)
        return obj

    def _inputs(self, P) -> tuple[np.ndarray, np.ndarray]:
        P = self.check_P(P)
        W = P[self.first_ctrl[:, None] + np.arange(self.degree + 1)[None, :]]
        return jg.spline_inputs(self.taylor_maps, W, self.order, kinds=1)

    def _to_start(self, C: np.ndarray) -> np.ndarray:
        if self._shift is None:
            return C
        return np.matmul(self._shift, C.reshape(C.shape[0], C.shape[1], -1)).reshape(C.shape)

    def values(self, P) -> np.ndarray:
        """Coefficients (N, order + 1, n_out) [unit / s^k]."""
        X, _ = self._inputs(P)
        return self._to_start(self.jet.values(X))

    def jacobian_blocks(self, P) -> tuple[np.ndarray, np.ndarray]:
        """Coefficients and the dense Jacobian blocks (N, order + 1, S, degree + 1)."""
        X, a = self._inputs(P)
        Y, D = self.jet.derivatives(X)
        B = jg.spline_chain(D, a)  # (N, n + 1, n_out, d + 1, nq)
        blocks = B[:, :, self._sr, :, self._sq]  # (S, N, n + 1, d + 1): advanced axes first
        blocks = np.ascontiguousarray(np.moveaxis(blocks, 0, 2))
        return self._to_start(Y), self._to_start(blocks)

    def curvature(self, P, mu, jet=None) -> np.ndarray:
        """∇²_{P_w} Σ_{k,r} μ[i, k, r] C[i, k, r] per interval (N, (d+1) nq, (d+1) nq).

        Args:
            P: control points (n_ctrl, nq) or flattened.
            mu: (N, order + 1, n_out) weights of the coefficients (e.g. the
                transcription's multipliers mapped to the coefficients).
            jet: unused (the Taylor polynomials' own graph gives the curvature; the
                argument keeps the signature of the Chebyshev evaluator's method).
        """
        mu = np.asarray(mu, dtype=float)
        want = (self.n_intervals, self.order + 1, self.n_out)
        if mu.shape != want or not np.all(np.isfinite(mu)):
            raise InputError(f"mu: expected finite weights of shape {want}, got {mu.shape}")
        X, a = self._inputs(P)
        if self._shift is not None:  # Σ μ·(S C_mid) = Σ (Sᵀ μ)·C_mid
            mu = np.matmul(np.swapaxes(self._shift, 1, 2), mu)
        return jg.window_hessian(a, self.jet.shifted_hessians(X, mu))


def _no_numeric(q, jacobian):
    raise InputError("KinematicTaylorPolynomials: values come from the jet graph "
                     "(no numeric node evaluator)")


__all__ = ["KinematicTaylorPolynomials"]
