"""Per-interval Taylor polynomials of the joint torques with the contact forces as inputs.

The forces are decision variables of the NLP (``qp_forces``); the Jacobian is w.r.t. the
control points and the force coefficients.

On interval i = [e_i, e_{i+1}] (length h_i, local time τ ∈ [0, h_i] [s]) the forces of
the interval's contact points are polynomials of degree n given by their Bernstein
coefficients ``F[i, j, p, c]`` (j = 0..n, point p, local component c of the contact
model: (t, n) planar, (t1, t2, n) spatial) [N]; the world force of point p is
``A_p · F_p(τ)`` with ``A_p`` (3, c) the columns of its contact frame.  With q, q̇, q̈ the
exact Taylor jets of the spline on the interval (CasADi SX, as the ``"casadi"`` path of
:class:`repro.dynamics.TorquePolynomials`):

    Γ(τ) = Γ_free(τ) − [Σ_p J_p(q(τ))ᵀ A_p F_p(τ)]_actuated            (Eq. 7, first row)

returned as power coefficients about the interval start, either truncated at order n
(``full_product=False``: the order-n Taylor polynomial of Γ, whose remainder a rigorous
certificate measures) or with the product J·F kept exact (``full_product=True``: degree
2n, Γ_free's order-n Taylor polynomial minus the exact product of the order-n Taylor
polynomial of the contact Jacobians with the force polynomial — the truncation would drop
J_k F_j τ^(k+j), k + j > n, terms the optimiser controls through the forces' high
coefficients), and D2 (order n, as TorquePolynomials; it does not depend on the forces).

Layout: values ``gamma`` (N, k_g, n_act) (k_g = n + 1 or 2n + 1), ``wrench`` (N, n + 1,
6); Jacobian blocks w.r.t. the window ``(N, k_g, n_act, degree + 1, nq)`` and w.r.t. the
interval's force coefficients ``(N, k_g, n_act, n + 1, k_max, c)`` (k_max the largest
number of points of an interval; zero-padded).
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from repro.bounds.bernstein import bernstein_matrix
from repro.dynamics.compiled import compiled
from repro.dynamics.paths import interval_taylor_maps
from repro.errors import InputError


@dataclass
class ForcedPhase:
    """Contact points held on a set of intervals, with their forces as inputs.

    Attributes:
        points: the contact points (``ContactFrame`` objects standing for all their
            points, or (frame, point) pairs), k in total.
        axes: (k, 3, c) world directions of the c local force components of each point.
        intervals: indices of the intervals.
    """

    points: Sequence
    axes: np.ndarray
    intervals: Sequence[int]


class ForcedTorquePolynomials:
    """Γ (with input forces) and D2 Taylor polynomials per interval (module docstring).

    Args:
        robot: ``RobotModel`` or ``pinocchio.Model`` (nq == nv).
        spline, edges, order: as :class:`repro.dynamics.TorquePolynomials`.
        phases: :class:`ForcedPhase` list covering the intervals with contacts.
        components: force components per point c.
        full_product: keep the product J·F at degree 2n (see the module docstring).
    """

    def __init__(self, robot, spline, edges, order: int, phases: Sequence[ForcedPhase],
                 components: int, full_product: bool = False):
        import casadi as ca

        from repro.dynamics import contact_jacobians
        from repro.dynamics.rnea import split
        from repro.dynamics.torques import generalized_contact_forces
        from repro.scalars.taylor import Jet

        t0 = time.perf_counter()
        self.c = compiled(robot)
        self.robot = robot
        self.spline, self.order, self.full_product = spline, int(order), bool(full_product)
        self.edges, self.first_ctrl, self.taylor_maps = interval_taylor_maps(spline, edges,
                                                                             self.order)
        N = self.n_intervals = len(self.edges) - 1
        self.nq, self.degree = self.c.nq, spline.degree
        nb = self.c.n_base
        self.n_act = self.c.nv - nb
        self.n_comp = int(components)
        n, d, nq, c = self.order, self.degree, self.nq, self.n_comp
        self.k_gamma = 2 * n + 1 if full_product else n + 1
        owner = np.full(N, -1)
        for p, ph in enumerate(phases):
            idx = np.asarray(ph.intervals, dtype=int)
            if np.any(owner[idx] >= 0):
                raise InputError(f"phases[{p}].intervals: overlap another phase")
            owner[idx] = p
        self.interval_phase = owner
        self.phases = list(phases)
        self.n_points = np.zeros(N, dtype=int)
        self.k_max = 0
        self._groups = []
        h = np.diff(self.edges)
        self._Bmat = bernstein_matrix(n, h)  # (N, n+1 j, n+1 k): power coeffs of Bernstein j
        for p in range(-1, len(self.phases)):
            idx = np.flatnonzero(owner == p)
            if idx.size == 0:
                continue
            ph = None if p < 0 else self.phases[p]
            from repro.dynamics.kinematics import _as_points

            pts = [] if ph is None else _as_points(self.c, ph.points)
            k = len(pts)
            self.n_points[idx] = k
            self.k_max = max(self.k_max, k)
            Pw = ca.SX.sym("P", (d + 1) * nq)
            Tw = ca.SX.sym("T", (n + 3) * (d + 1))
            Fw = ca.SX.sym("F", max((n + 1) * k * c, 1))
            Bw = ca.SX.sym("B", (n + 1) * (n + 1))
            Pm = ca.reshape(Pw, nq, d + 1).T
            Tm = ca.reshape(Tw, d + 1, n + 3).T
            Bm = ca.reshape(Bw, n + 1, n + 1).T  # Bm[j, kk] = Bw[j (n+1) + kk]
            Qc = ca.mtimes(Tm, Pm)  # (n + 3, nq)

            def obj(first: int, fac, Qc=Qc) -> np.ndarray:
                arr = np.empty((n + 1, nq), dtype=object)
                for kk in range(n + 1):
                    for jj in range(nq):
                        arr[kk, jj] = Qc[first + kk, jj] * float(fac(kk))
                return arr

            qj = Jet(obj(0, lambda kk: 1.0))
            vj = Jet(obj(1, lambda kk: kk + 1))
            aj = Jet(obj(2, lambda kk: (kk + 1) * (kk + 2)))
            g, w = split(robot, qj, vj, aj)
            gam = np.empty((self.k_gamma, self.n_act), dtype=object)
            for kk in range(self.k_gamma):
                for r in range(self.n_act):
                    gam[kk, r] = g.coefficients[kk, r] if kk <= n else ca.SX(0.0)
            if k:
                # Taylor coefficients of the local forces: a[kk] = Σ_j F[j] B[j, kk]
                Fb = np.empty((n + 1, k, c), dtype=object)
                for j in range(n + 1):
                    for pp in range(k):
                        for cc in range(c):
                            Fb[j, pp, cc] = Fw[(j * k + pp) * c + cc]
                A = np.asarray(ph.axes, dtype=float)
                fw = np.empty((n + 1, k, 3), dtype=object)
                for kk in range(n + 1):
                    for pp in range(k):
                        loc = [sum((Fb[j, pp, cc] * Bm[j, kk] for j in range(n + 1)),
                                   ca.SX(0.0)) for cc in range(c)]
                        for a in range(3):
                            fw[kk, pp, a] = sum((A[pp, a, cc] * loc[cc] for cc in range(c)),
                                                ca.SX(0.0))
                if full_product:
                    Jc = np.asarray(contact_jacobians(robot, qj, self._points(ph)).coefficients)
                    for pp in range(k):
                        for kk in range(n + 1):
                            for j in range(n + 1):
                                for r in range(self.n_act):
                                    v = nb + r
                                    gam[kk + j, r] = gam[kk + j, r] - sum(
                                        (Jc[kk, pp, a, v] * fw[j, pp, a] for a in range(3)),
                                        ca.SX(0.0))
                else:
                    ext = generalized_contact_forces(robot, qj, self._points(ph), Jet(fw))
                    ec = np.asarray(ext.coefficients)
                    for kk in range(n + 1):
                        for r in range(self.n_act):
                            gam[kk, r] = gam[kk, r] - ec[kk, nb + r]
            y = ca.vertcat(*gam.reshape(-1), *np.asarray(w.coefficients).reshape(-1))
            f = ca.Function("forced_interval", [Pw, Tw, Fw, Bw], [y])
            fj = ca.Function("forced_interval_jac", [Pw, Tw, Fw, Bw],
                             [y, ca.jacobian(y, Pw), ca.jacobian(y, Fw)])
            T = self.taylor_maps[idx].reshape(idx.size, -1).T.copy()
            B = self._Bmat[idx].reshape(idx.size, -1).T.copy()
            self._groups.append(dict(idx=idx, k=k, map=f.map(int(idx.size)),
                                     jac=fj.map(int(idx.size)), T=T, B=B))
        self.build_time = time.perf_counter() - t0

    @staticmethod
    def _points(ph: ForcedPhase):
        return list(ph.points)

    def _inputs(self, P: np.ndarray, F: np.ndarray, gr: dict) -> tuple[np.ndarray, np.ndarray]:
        d = self.degree
        idx, k = gr["idx"], gr["k"]
        W = P[self.first_ctrl[idx, None] + np.arange(d + 1)[None, :]].reshape(idx.size, -1)
        if k:
            Fi = F[idx][:, :, :k, :].reshape(idx.size, -1)
        else:
            Fi = np.zeros((idx.size, 1))
        return W.T, Fi.T

    def values(self, P: np.ndarray, F: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Coefficients of Γ (N, k_g, n_act) [N·m / s^k] and of D2 (N, n + 1, 6).

        Args:
            P: control points (n_ctrl, nq) [m, rad].
            F: force Bernstein coefficients (N, n + 1, k_max, c) [N].
        """
        N, n = self.n_intervals, self.order
        G = np.empty((N, self.k_gamma, self.n_act))
        Wr = np.empty((N, n + 1, 6))
        for gr in self._groups:
            W, Fi = self._inputs(P, F, gr)
            Y = np.asarray(gr["map"](W, gr["T"], Fi, gr["B"])).T
            ng = self.k_gamma * self.n_act
            G[gr["idx"]] = Y[:, :ng].reshape(-1, self.k_gamma, self.n_act)
            Wr[gr["idx"]] = Y[:, ng:].reshape(-1, n + 1, 6)
        return G, Wr

    def jacobian_blocks(self, P: np.ndarray, F: np.ndarray):
        """Values and Jacobian blocks (module docstring).

        Returns Γ and D2 coefficients, their blocks w.r.t. the window (N, k, r, degree + 1,
        nq), and the blocks of Γ w.r.t. the forces (N, k_g, n_act, n + 1, k_max, c).
        """
        N, n, c = self.n_intervals, self.order, self.n_comp
        d1, nq = self.degree + 1, self.nq
        kg, na = self.k_gamma, self.n_act
        rows = kg * na + (n + 1) * 6
        G = np.empty((N, kg, na))
        Wr = np.empty((N, n + 1, 6))
        BP = np.empty((N, rows, d1 * nq))
        BF = np.zeros((N, kg * na, (n + 1), max(self.k_max, 1), c))
        for gr in self._groups:
            idx, k = gr["idx"], gr["k"]
            W, Fi = self._inputs(P, F, gr)
            Y, JP, JF = gr["jac"](W, gr["T"], Fi, gr["B"])
            Y = np.asarray(Y).T
            G[idx] = Y[:, :kg * na].reshape(-1, kg, na)
            Wr[idx] = Y[:, kg * na:].reshape(-1, n + 1, 6)
            BP[idx] = np.asarray(JP).reshape(rows, idx.size, d1 * nq).transpose(1, 0, 2)
            if k:
                nf = (n + 1) * k * c
                jf = np.asarray(JF).reshape(rows, idx.size, nf).transpose(1, 0, 2)
                BF[idx, :, :, :k, :] = jf[:, :kg * na].reshape(idx.size, kg * na, n + 1, k, c)
        BPg = BP[:, :kg * na].reshape(N, kg, na, d1, nq)
        BPw = BP[:, kg * na:].reshape(N, n + 1, 6, d1, nq)
        return G, Wr, BPg, BPw, BF.reshape(N, kg, na, n + 1, max(self.k_max, 1), c)


__all__ = ["ForcedPhase", "ForcedTorquePolynomials"]
