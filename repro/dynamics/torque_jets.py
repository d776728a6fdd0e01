"""[Γ ; D2] on Taylor jets with contact phases: values, Jacobian blocks, exact curvature.

From the jet graphs of :mod:`repro.dynamics.jet_graphs`.

On an instance (an interval of a Taylor polynomial, or a Chebyshev node: order 0) the
outputs are

    y = [Γ_free(x) - Σ_g E_g(q, K_g D2(x)) ;  D2(x)],     x = (q, q̇, q̈) jets,

with [Γ_free ; D2] the free dynamics (:func:`~repro.dynamics.jet_graphs.free_dynamics`) and,
for an instance of a contact phase, one contact term E_g = Σ_p J_p(q)ᵀ F_p per joint g
carrying contact points (:func:`~repro.dynamics.jet_graphs.contact_term`), whose world
forces F = K_g D2 come from the phase's force map (F = force_map · D2, Eq. 9-15).  The
jets x are linear in the window P_w of control points: x_{s, m} = Σ_c a[s, m, c] P_w[c]
(s = q, q̇, q̈; :func:`~repro.dynamics.jet_graphs.spline_inputs`).

Derivatives by the chain rule through that decomposition, with the Toeplitz structure of
jet maps (:mod:`repro.dynamics.jet_functions`):

* Jacobian: ∂y/∂P_w = ∂[Γ_free ; D2]/∂P_w - Σ_g (∂E_g/∂q ∂q/∂P_w + ∂E_g/∂F K_g ∂D2/∂P_w);
* curvature of L = Σ_k μ_k · y_k (μ = [μ_Γ ; μ_D]): with Φ_g = Σ_k μ_Γ,k · E_g,k and
  z = (q, F) its inputs,

      ∇²_{P_w} L = ∇²_{P_w} Σ_k [μ_Γ,k · Γ_free,k + (μ_D,k - Σ_g w_g,k) · D2_k]
                   - Σ_g Zᵀ ∇²_z Φ_g Z,

  w_g,j = K_gᵀ ∂Φ_g/∂F_j (the contact term's sensitivity to the forces moves weight onto
  D2), Z = ∂z/∂P_w.  Every Hessian is a Toeplitz Hessian of one jet graph
  (:meth:`~repro.dynamics.jet_functions.JetFunction.shifted_hessians`).
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from typing import Any

import numpy as np

from repro.dynamics import jet_graphs as jg
from repro.dynamics.jet_functions import toeplitz_chain


class TorqueJets:
    """The jet graphs of one robot at one order, with the contact phases' force maps.

    Args:
        robot: ``RobotModel`` or ``pinocchio.Model`` with nq == nv.
        order: jet order n (0 for Chebyshev nodes).
        phases: the :class:`~repro.dynamics.paths.ContactPhase` objects (points and force
            maps; their intervals are the caller's business).
        backend: ``"compiled"`` or ``"vm"`` (:mod:`repro.dynamics.codegen`).

    Attributes:
        free: the free-dynamics :class:`~repro.dynamics.jet_functions.JetFunction`;
        contacts: per phase, [(contact-term JetFunction, force-map rows K_g (3k, 6))];
        backend: ``"compiled"`` if every graph is compiled code, else ``"vm"``;
        load_time [s]; nq, n_act, n_out, order.
    """

    def __init__(self, robot, order: int, phases: Sequence[Any], backend: str = "compiled"):
        from repro.dynamics.compiled import compiled

        t0 = time.perf_counter()
        c = compiled(robot)
        self.nq, self.n_act = c.nq, c.nv - c.n_base
        self.n_out = self.n_act + 6
        self.order = int(order)
        self.free = jg.free_dynamics(robot, self.order, backend)
        self.contacts: list[list[tuple[Any, np.ndarray]]] = []
        for ph in phases:
            Kw = np.asarray(ph.force_map, dtype=float)
            terms = []
            for _, idx, pts in jg.point_groups(robot, ph.points):
                rows = (3 * np.asarray(idx)[:, None] + np.arange(3)[None, :]).ravel()
                terms.append((jg.contact_term(robot, self.order, pts, backend), Kw[rows]))
            self.contacts.append(terms)
        fns = self.functions()
        self.backend = "compiled" if all(f.backend == "compiled" for f in fns) else "vm"
        self.load_time = time.perf_counter() - t0

    def functions(self) -> list[Any]:
        """Every distinct JetFunction.

        Free dynamics first; a contact joint shared by several phases has one.
        """
        out: dict[int, Any] = {id(self.free): self.free}
        for t in self.contacts:
            for f, _ in t:
                out.setdefault(id(f), f)
        return list(out.values())

    def set_threads(self, threads: int) -> None:
        """Threads of CasADi's map over instances (1: serial; same numbers either way)."""
        for f in self.functions():
            f.threads = int(threads)

    def _contact_inputs(self, X: np.ndarray, idx: np.ndarray, F: np.ndarray) -> np.ndarray:
        nq1 = (self.order + 1) * self.nq
        return np.concatenate([X[idx, :nq1], F.reshape(idx.size, -1)], axis=1)

    def values(self, X: np.ndarray, phase: np.ndarray) -> np.ndarray:
        """Coefficients (M, n + 1, n_out) at M instances.

        Args:
            X: (M, 3 (n + 1) nq) jets of q, q̇, q̈ per instance.
            phase: (M,) phase of each instance (-1: no contact).
        """
        Y = self.free.values(X)
        na = self.n_act
        for p, terms in enumerate(self.contacts):
            idx = np.flatnonzero(phase == p)
            if idx.size == 0:
                continue
            for f, K in terms:
                F = np.matmul(Y[idx, :, na:], K.T)  # world force jets (m, n + 1, 3k)
                Y[idx, :, :na] -= f.values(self._contact_inputs(X, idx, F))
        return Y

    def jacobian(self, X: np.ndarray, a: np.ndarray, phase: np.ndarray
                 ) -> tuple[np.ndarray, np.ndarray]:
        """Coefficients and Jacobian blocks (M, n + 1, n_out, d + 1, nq) w.r.t. the window.

        Args:
            X: (M, 3 (n + 1) nq) jets of q, q̇, q̈ per instance.
            a: (M, 3, n + 1, d + 1) the jets' map from the window.
            phase: (M,) phase of each instance (-1: no contact).
        """
        Y, D = self.free.derivatives(X)
        B = jg.spline_chain(D, a)
        na, nq, n1 = self.n_act, self.nq, self.order + 1
        d1 = a.shape[-1]
        C = Y.copy()
        for p, terms in enumerate(self.contacts):
            idx = np.flatnonzero(phase == p)
            if idx.size == 0:
                continue
            dD2 = B[idx, :, na:].reshape(idx.size, n1, 6, d1 * nq)
            dG = np.zeros((idx.size, n1, na, d1 * nq))
            for f, K in terms:
                F = np.matmul(Y[idx, :, na:], K.T)
                E, DE = f.derivatives(self._contact_inputs(X, idx, F))
                C[idx, :, :na] -= E
                dG += jg.spline_chain(DE[..., :nq], a[idx, :1]).reshape(dG.shape)
                dG += toeplitz_chain(DE[..., nq:], np.matmul(K[None, None], dD2))
            B[idx, :, :na] -= dG.reshape(idx.size, n1, na, d1, nq)
        return C, B

    def curvature(self, X: np.ndarray, a: np.ndarray, phase: np.ndarray, mu: np.ndarray,
                  per: int = 1) -> np.ndarray:
        """∇²_{P_w} Σ_{k,r} μ[i, k, r] y[i, k, r] summed over groups of instances.

        Args:
            X: (M, 3 (n + 1) nq) jets of q, q̇, q̈ per instance.
            a: (M, 3, n + 1, d + 1) the jets' map from the window.
            phase: (M,) phase of each instance (-1: no contact).
            mu: (M, n + 1, n_out) weights of the output coefficients.
            per: instances per group (the nodes of an interval; a group must not
                straddle a phase change).

        Returns:
            (M / per, (d+1) nq, (d+1) nq) (module docstring; index ``c nq + j``).

        Raises:
            GraphTooLargeError: a Hessian graph would exceed its size limit.
        """
        M, n1 = X.shape[0], self.order + 1
        na, nq = self.n_act, self.nq
        d1 = a.shape[-1]
        W = d1 * nq
        for f in self.functions():
            f.enable_curvature()  # refuse early, before any evaluation
        Y, D = self.free.derivatives(X)
        B = jg.spline_chain(D, a)
        nu = np.array(mu, dtype=float)
        out = np.zeros((M // per, W, W))
        for p, terms in enumerate(self.contacts):
            idx = np.flatnonzero(phase == p)
            if idx.size == 0:
                continue
            m = idx.size
            dD2 = B[idx, :, na:].reshape(m, n1, 6, W)
            muG = nu[idx, :, :na].copy()
            for f, K in terms:
                F = np.matmul(Y[idx, :, na:], K.T)
                Xg = self._contact_inputs(X, idx, F)
                _, DE = f.derivatives(Xg)
                gF = np.zeros((m, n1, K.shape[0]))  # ∂Φ/∂F_j = Σ_l μ_Γ,j+l [E_F]_l
                for j in range(n1):
                    for l in range(n1 - j):
                        gF[:, j] += np.einsum("ir,irf->if", muG[:, j + l], DE[:, l, :, nq:])
                nu[idx, :, na:] -= np.matmul(gF, K)
                HE = f.shifted_hessians(Xg, muG)  # (m, n + 1, nq + 3k, nq + 3k)
                out[idx[::per] // per] -= _contact_hessian(
                    a[idx, :1], np.matmul(K[None, None], dD2), HE, nq, per)
        out += jg.window_hessian(a, self.free.shifted_hessians(X, nu), per)
        return out


def _contact_hessian(aq: np.ndarray, ZF: np.ndarray, H: np.ndarray, nq: int, per: int
                     ) -> np.ndarray:
    """Zᵀ ∇²_z Φ Z for z = (q, F), summed over groups of ``per`` instances.

    q jets are linear in the window entry by entry (``aq`` (N, 1, n + 1, d + 1)), F jets
    dense in it (``ZF`` (N, n + 1, 3k, W)); H the shifted Hessians (N, n + 1, nq + 3k,
    nq + 3k).  Σ_{m + m' <= n} over the blocks qq (structured), qF + Fq and FF (dense,
    small).
    """
    N, n1, k3, W = ZF.shape
    d1 = aq.shape[-1]
    G = N // per
    out = jg.window_hessian(aq, H[:, :, :nq, :nq], per)
    cross = np.zeros((G, d1, nq, W))  # Σ_{m,m'} a[m, c] (H_qF,m+m' ZF_m')[j, w]
    for m in range(n1):
        ZT = np.swapaxes(ZF[:, m].reshape(G, per * k3, W), 1, 2)  # (G, W, per 3k)
        am = aq[:, 0, m].reshape(G, per, d1)
        for m2 in range(n1 - m):
            Xm = (H[:, m + m2, :nq, nq:] @ ZF[:, m2]).reshape(G, per, nq * W)
            cross += np.matmul(np.swapaxes(am, 1, 2), Xm).reshape(G, d1, nq, W)
            out += ZT @ (H[:, m + m2, nq:, nq:] @ ZF[:, m2]).reshape(G, per * k3, W)
    cross = cross.reshape(G, d1 * nq, W)
    return out + cross + np.swapaxes(cross, 1, 2)


__all__ = ["TorqueJets"]
