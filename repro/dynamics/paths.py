"""Per-interval polynomials of the torques and of D2, and their Jacobians w.r.t. the
B-spline control points: the derivative paths the optimiser needs.

Setting: every coordinate of q (floating base included, nq == nv) is a
B-spline q(t) = Σ_c P[c] B_c(t) of one :class:`repro.curves.bspline.BSpline`;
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
      :mod:`repro.curves.bspline`).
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
    * ``"casadi"`` with ``polynomial="chebyshev"``: the same Chebyshev interpolant,
      values and Jacobian at the nodes by CasADi (one node's SX graph of the generic
      RNEA with order-0 jets, its ``jacobian``, mapped over every node): the second
      derivative path of the same polynomial, for the derivative-path ablation.
      Equal to the Pinocchio path to rounding (``tests/dynamics/test_dynamics_jets.py``).
"""

from __future__ import annotations

import math
import os
import time
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import pinocchio as pin
import scipy.sparse as sps

from repro.dynamics.compiled import compiled, expanded_model
from repro.dynamics.rnea import split
from repro.errors import InputError, NotFoundError

PATHS = ("numpy", "casadi", "chebyshev")
#: Polynomial of each interval: the order-n Taylor polynomial about the interval start
#: (the paper, Eq. 2), or the interpolant at n + 1 Chebyshev nodes.
POLYNOMIALS = ("taylor", "chebyshev")
#: The polynomials each path can give: Pinocchio ("chebyshev" path: values and analytic
#: derivatives at the nodes) has no Taylor coefficients of order > 2; CasADi gives both.
PATH_POLYNOMIALS = {"numpy": ("taylor",), "casadi": ("taylor", "chebyshev"),
                    "chebyshev": ("chebyshev",)}
#: Evaluation of the ``"casadi"`` path's Taylor polynomials (see :class:`TorquePolynomials`).
CASADI_BACKENDS = ("vm", "jets", "compiled")


# ----------------------------------------------------------------------------
# intervals and per-interval jets of the spline
# ----------------------------------------------------------------------------


def check_edges(spline, edges) -> tuple[np.ndarray, np.ndarray]:
    """Validate interval edges that refine the knot spans.

    Args:
        spline: a :class:`repro.curves.bspline.BSpline`.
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


#: Expansion point of the Taylor polynomial on each interval: its start (the paper) or
#: its midpoint (half the distance to the farthest point: a remainder about 2^(n+1)
#: smaller for the same order).
EXPANSIONS = ("start", "mid")


def _expansion_points(e: np.ndarray, expansion: str) -> np.ndarray:
    if expansion not in EXPANSIONS:
        raise NotFoundError("expansion point", expansion, EXPANSIONS)
    return e[:-1] if expansion == "start" else 0.5 * (e[:-1] + e[1:])


def shift_to_start(h: np.ndarray, order: int) -> np.ndarray:
    """S (N, n + 1, n + 1): power coefficients about an interval's midpoint -> about its
    start, c_start = S c_mid, so that Σ_k c_mid,k (τ − h/2)^k = Σ_j c_start,j τ^j for the
    local time τ ∈ [0, h] [s] (binomial expansion; exact)."""
    h = np.asarray(h, dtype=float)
    n1 = order + 1
    S = np.zeros((h.size, n1, n1))
    for k in range(n1):
        for j in range(k + 1):
            S[:, j, k] = math.comb(k, j) * (-0.5 * h) ** (k - j)
    return S


def interval_taylor_maps(spline, edges, order: int, expansion: str = "start"
                         ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Local Taylor maps of q on each interval, restricted to the interval's window.

    Args:
        expansion: ``"start"`` (about e_i, the paper) or ``"mid"`` (about the midpoint).

    Returns:
        (edges (N + 1,), first_ctrl (N,), T (N, order + 3, degree + 1)) with
        q^{(k)}(t_i) / k! = T[i, k] @ P[first_ctrl[i] : first_ctrl[i] + degree + 1]
        at the expansion point t_i (k up to order + 2, enough for exact order-``order``
        jets of q̈).
    """
    e, span = check_edges(spline, edges)
    d = spline.degree
    M = spline.taylor_map(_expansion_points(e, expansion), order + 2)  # (N, order+3, n_ctrl)
    first = span.copy()  # clamped spline: span s uses control points s .. s + d
    idx = first[:, None] + np.arange(d + 1)[None, :]
    T = np.take_along_axis(M, idx[:, None, :], axis=2)
    # everything outside the window must vanish (sanity check of the span logic)
    mask = np.ones(M.shape, dtype=bool)
    np.put_along_axis(mask, idx[:, None, :], False, axis=2)
    if np.max(np.abs(M[mask]), initial=0.0) > 1e-9 * max(1.0, np.max(np.abs(M))):
        raise InputError("edges: an interval straddles a knot span")
    return e, first, T


def spline_jets(spline, P, edges, order: int, expansion: str = "start"):
    """Per-interval Taylor jets of q, q̇, q̈ about every interval start (or midpoint),
    all at once.

    Args:
        spline: :class:`repro.curves.bspline.BSpline` of the trajectory.
        P: control points (n_ctrl, dim) [m, rad].
        edges: interval edges refining the knot spans (N + 1,) [s].
        order: jet order n.
        expansion: ``"start"`` or ``"mid"`` (:data:`EXPANSIONS`).

    Returns:
        (q, qd, qdd): :class:`repro.scalars.taylor.Jet` of shape (N, dim) and order n,
        exact on each interval (q is a polynomial of the spline degree there).
        Units [m, rad], [·/s], [·/s²]; coefficient k in [· / s^k].
    """
    from repro.scalars.taylor import Jet

    P = spline.check_control_points(P)
    if P.ndim == 1:
        P = P[:, None]
    _, first, T = interval_taylor_maps(spline, edges, order, expansion)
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
class ContactPhase:
    """Contacts held on a set of intervals, with forces linear in D2.

    Attributes:
        points: the contact points (:class:`~repro.dynamics.ContactPoint`,
            ``(frame, point_in_frame [m])`` pairs or ``repro.models`` ``ContactFrame``
            objects, which stand for all their points), n_points in total.
        force_map: (3 n_points, 6) world-frame map F = force_map · D2: the
            forces [N] the environment exerts on the robot at the points, e.g.
            :func:`world_force_map` of the closed form's ``K`` (Eq. 9-15).
        intervals: indices of the intervals of the phase.
    """

    points: Sequence[Any]
    force_map: np.ndarray
    intervals: Sequence[int]


def world_force_map(K: np.ndarray, rotations: np.ndarray) -> np.ndarray:
    """World-frame force map from a local one.

    Args:
        K: (3 n, 6) map from D2 to the forces in each contact's frame (t1, t2, n),
            as ``repro.contact.closed_form_map`` returns.
        rotations: (n, 3, 3) contact frames (columns t1, t2, n) in the world.

    Returns:
        (3 n, 6): F_world = blockdiag(A_i) K D2.
    """
    K = np.asarray(K, dtype=float)
    A = np.asarray(rotations, dtype=float)
    n = A.shape[0]
    if A.shape != (n, 3, 3) or K.shape != (3 * n, 6):
        raise InputError(f"K, rotations: expected (3n, 6) and (n, 3, 3), got {K.shape}, "
                         f"{A.shape}")
    return np.einsum("nab,nbk->nak", A, K.reshape(n, 3, 6)).reshape(3 * n, 6)


def closed_form_phase(robot, q, contacts: Sequence[str], intervals: Sequence[int], mu: float,
                      beta: float = 1.0, alpha: float = 1.0) -> ContactPhase:
    """A :class:`ContactPhase` with the paper's closed-form forces (Eqs. 9-15).

    The contact points are the points of ``robot.contact_frames[name]``; their
    world positions and normals are taken at configuration ``q`` (the stance
    of the phase) and held fixed; the force map is ``repro.contact``'s constant
    closed-form map K turned to the world frame (F = force_map · D2).

    Args:
        robot: a ``RobotModel`` (needs ``contact_frames``).
        q: configuration (nq,) [m, rad] at which the stance is taken.
        contacts: contact names, e.g. ``["r_sole", "l_sole"]``.
        intervals: indices of the intervals of the phase.
        mu: friction coefficient [-]; beta, alpha: weights of Eq. 9 [-].
    """
    from repro.contact import Contact, closed_form_map
    from repro.dynamics.kinematics import contact_point_positions, frame_placement

    frames = []
    for n in contacts:
        if n not in robot.contact_frames:
            raise NotFoundError("contact", n, robot.contact_frames)
        frames.append(robot.contact_frames[n])
    q = np.asarray(q, dtype=float)
    cs = []
    for cf in frames:
        R, _ = frame_placement(robot, q, cf.frame)
        normal = R @ np.asarray(cf.normal, dtype=float)
        for p in contact_point_positions(robot, q, [cf]):
            cs.append(Contact.from_normal(p, normal, mu, beta, alpha, name=cf.name))
    K = closed_form_map(cs)
    Kw = world_force_map(K, np.stack([c.rotation for c in cs]))
    return ContactPhase(points=frames, force_map=Kw, intervals=list(intervals))


def _jet_outputs(robot, qj, vj, aj, phase: ContactPhase | None):
    """(Γ, D2) jets: Γ_free, or Γ with the phase's contact forces applied."""
    from repro.dynamics.torques import _gcf
    from repro.scalars.taylor import Jet

    g, w = split(robot, qj, vj, aj)
    if phase is None:
        return g, w
    c = compiled(robot)
    Kw = np.asarray(phase.force_map, dtype=float)
    wc = w.coefficients  # (n + 1, ..., 6)
    Fc = np.matmul(wc, Kw.T)  # (n + 1, ..., 3 n_points)  (object arrays too)
    Fj = Jet(Fc.reshape(*Fc.shape[:-1], Kw.shape[0] // 3, 3))
    ext = _gcf(c, qj, phase.points, Fj)[c.n_base:]
    from repro.dynamics import spatial as sp
    from repro.dynamics._backend import stack

    comps = [g[..., r] for r in range(g.shape[-1])]
    return stack([sp.sub(a, b) for a, b in zip(comps, ext, strict=True)], comps[0]), w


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
    """Γ and D2 polynomials per interval and their Jacobian w.r.t. the control points.

    Γ is Γ_free (the actuated rows of :func:`~repro.dynamics.split`) on intervals
    without a contact phase, and Γ with the phase's contact forces applied,
    Γ = Γ_free - [Σ_i J_i(q)ᵀ F_i]_actuated with F = force_map · D2 (Eq. 7, first
    row, forces of the environment on the robot), on the intervals of a
    :class:`ContactPhase`.  Γ depends on q through J_i, so it is *not* a linear
    function of the Γ_free and D2 polynomials; it is computed on every path.

    Args:
        robot: ``pinocchio.Model`` or ``RobotModel`` with nq == nv (composite base).
        spline: :class:`repro.curves.bspline.BSpline` shared by all coordinates.
        edges: interval edges (N + 1,) [s] refining the knot spans.
        order: polynomial order n (n + 1 coefficients per interval).
        path: ``"chebyshev"`` (default), ``"casadi"`` or ``"numpy"``.
        phases: optional contact phases (disjoint sets of intervals).
        casadi_parallel: ``Function.map`` parallelisation (``"serial"``, or ``"thread"``
            with one thread per CPU).
        casadi_jacobian: ``"symbolic"`` (SX jacobian of one interval, mapped) or
            ``"lazy"`` (CasADi's own Jacobian of the mapped MX function, built by
            its AD on demand).
        casadi_backend: Taylor polynomials of the ``"casadi"`` path (:data:`CASADI_BACKENDS`):
            ``"vm"`` (one graph per contact phase and its Jacobian with respect to the
            window, in CasADi's virtual machine: the path as measured in issue 20),
            ``"jets"`` (the jet graphs of :mod:`repro.dynamics.jet_graphs` — free
            dynamics once, the contact term once per contact joint, Jacobians from
            their top coefficient rows — in the virtual machine) or ``"compiled"``
            (the same graphs compiled to C and cached on disk,
            :mod:`repro.dynamics.codegen`; the virtual machine with a logged warning
            when no C compiler works).  Same numbers to rounding on every backend.

    Attributes:
        build_time: seconds spent in the constructor [s].
        n_intervals, order, n_act, n_out, n_params: sizes.
        first_ctrl: (N,) first control point of each interval's window.
        interval_phase: (N,) index of each interval's phase, -1 for none.
    """

    def __init__(self, robot, spline, edges, order: int = 4, path: str = "chebyshev",
                 phases: Sequence[ContactPhase] | None = None,
                 casadi_parallel: str = "serial", casadi_jacobian: str = "symbolic",
                 polynomial: str | None = None, expansion: str = "start",
                 casadi_backend: str = "vm"):
        t0 = time.perf_counter()
        if path not in PATHS:
            raise NotFoundError("derivative path", path, PATHS)
        if polynomial is None:
            polynomial = "chebyshev" if path == "chebyshev" else "taylor"
        if polynomial not in POLYNOMIALS:
            raise NotFoundError("polynomial", polynomial, POLYNOMIALS)
        if expansion not in EXPANSIONS:
            raise NotFoundError("expansion point", expansion, EXPANSIONS)
        if expansion != "start" and polynomial != "taylor":
            raise InputError(f"expansion {expansion!r}: an expansion point is a property of "
                             "the Taylor polynomial (the Chebyshev interpolant has none)")
        if polynomial not in PATH_POLYNOMIALS[path]:
            raise InputError(f"polynomial {polynomial!r}: the {path!r} path gives "
                             f"{' / '.join(PATH_POLYNOMIALS[path])} polynomials only "
                             "(Pinocchio has no Taylor coefficients beyond the second "
                             "derivatives; the numpy path is values-only Taylor jets)")
        if not isinstance(order, (int, np.integer)) or isinstance(order, bool) or order < 0:
            raise InputError(f"order: expected an integer >= 0, got {order!r}")
        if casadi_backend not in CASADI_BACKENDS:
            raise NotFoundError("casadi backend", casadi_backend, CASADI_BACKENDS)
        if casadi_backend != "vm" and (path != "casadi" or polynomial != "taylor"):
            raise InputError(f"casadi_backend {casadi_backend!r}: for the Taylor polynomials "
                             "of the 'casadi' path only")
        self.robot = robot
        self.c = compiled(robot)
        if self.c.nq != self.c.nv:
            raise InputError("robot: the spline paths need nq == nv (composite base)")
        self.spline = spline
        self.order = int(order)
        self.path = path
        self.polynomial = polynomial
        self.expansion = expansion
        self.casadi_parallel = casadi_parallel
        self.casadi_backend = casadi_backend
        self.edges, self.first_ctrl, self.taylor_maps = interval_taylor_maps(
            spline, edges, self.order, expansion)
        # mid expansion: the coefficients are computed about the midpoint and returned
        # about the start (one exact linear map per interval), the layout of every path
        self._shift = (None if expansion == "start"
                       else shift_to_start(np.diff(self.edges), self.order))
        self.n_intervals = len(self.edges) - 1
        self.n_act = self.c.nv - self.c.n_base
        self.n_out = self.n_act + 6
        self.nq = self.c.nq
        self.n_params = spline.n_ctrl * self.nq
        self.degree = spline.degree
        self.phases = list(phases or [])
        self.interval_phase = self._check_phases()
        self._groups = [(None if p < 0 else self.phases[p],
                         np.flatnonzero(self.interval_phase == p))
                        for p in range(-1, len(self.phases))]
        self._groups = [(ph, idx) for ph, idx in self._groups if idx.size]
        self._csr_pattern: tuple[Any, np.ndarray] | None = None
        self.jets: Any = None  # the jet graphs (casadi_backend "jets" / "compiled")
        self.jet_backend: str | None = None
        self._curvature_jets: dict[tuple[str, bool], Any] = {}
        if polynomial == "chebyshev":
            self._init_cheb_nodes()
        if path == "chebyshev":
            self._init_chebyshev()
        elif path == "casadi" and polynomial == "chebyshev":
            self._init_casadi_nodes(casadi_parallel)
        elif path == "casadi" and casadi_backend != "vm":
            self._init_jets("compiled" if casadi_backend == "compiled" else "vm")
        elif path == "casadi":
            self._init_casadi(casadi_parallel, casadi_jacobian)
        if path != "numpy":  # sparsity pattern of the Jacobian, once
            self.blocks_to_csr(np.zeros((self.n_intervals, self.order + 1, self.n_out,
                                         self.degree + 1, self.nq)))
        self.build_time = time.perf_counter() - t0

    # -------------------------------------------------------------- common
    def _check_phases(self) -> np.ndarray:
        from repro.dynamics.kinematics import _as_points

        owner = np.full(self.n_intervals, -1, dtype=int)
        for p, ph in enumerate(self.phases):
            if not isinstance(ph, ContactPhase):
                raise InputError(f"phases[{p}]: expected a ContactPhase, got {type(ph).__name__}")
            pts = _as_points(self.c, ph.points)
            K = np.asarray(ph.force_map, dtype=float)
            if K.shape != (3 * len(pts), 6) or not np.all(np.isfinite(K)):
                raise InputError(f"phases[{p}].force_map: expected finite ({3 * len(pts)}, 6),"
                                 f" got {K.shape}")
            idx = np.asarray(ph.intervals, dtype=int).ravel()
            if idx.size == 0 or idx.min() < 0 or idx.max() >= self.n_intervals:
                raise InputError(f"phases[{p}].intervals: indices must be in [0, "
                                 f"{self.n_intervals})")
            if np.any(owner[idx] >= 0):
                raise InputError(f"phases[{p}].intervals: overlap another phase")
            owner[idx] = p
        return owner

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
        """Per-interval coefficients of [Γ ; D2] for control points ``P`` (n_ctrl, nq)."""
        P = self._check_P(P)
        if self.path == "numpy":
            return self._values_numpy(P)
        if self.path == "casadi":
            if self.polynomial == "chebyshev":
                return self._values_casadi_nodes(P)
            return self._values_casadi(P) if self.casadi_backend == "vm" else self._values_jets(P)
        return self._values_chebyshev(P)

    def jacobian_blocks(self, P) -> tuple[PolyValues, np.ndarray]:
        """Values and dense per-interval Jacobian blocks (N, n+1, n_out, degree+1, nq)."""
        P = self._check_P(P)
        if self.path == "numpy":
            raise InputError("path: 'numpy' gives values only; use 'chebyshev' or 'casadi'")
        if self.path == "casadi":
            if self.polynomial == "chebyshev":
                return self._jacobian_casadi_nodes(P)
            return (self._jacobian_casadi(P) if self.casadi_backend == "vm"
                    else self._jacobian_jets(P))
        return self._jacobian_chebyshev(P)

    def jacobian(self, P) -> tuple[PolyValues, sps.csr_array]:
        """Values and the sparse Jacobian (N (n+1) n_out, n_ctrl nq) (layout: module doc)."""
        vals, blocks = self.jacobian_blocks(P)
        return vals, self.blocks_to_csr(blocks)

    def curvature(self, P, mu, backend: str | None = None) -> np.ndarray:
        """Exact curvature of the coefficients: per interval the Hessian
        ∇²_{P_w} Σ_{k,r} μ[i, k, r] C[i, k, r] over its window P_w of control points.

        For the Taylor polynomials (paths ``"numpy"``, ``"casadi"``) through the order-n
        jet graphs; for the Chebyshev interpolant (C = W · y(nodes), W constant) through
        the order-0 graphs at the nodes: Σ_j (Σ_k μ_k W_kj) · y(q_j, q̇_j, q̈_j).  Contact
        phases included (:mod:`repro.dynamics.torque_jets`).

        Args:
            P: control points (n_ctrl, nq) or flattened.
            mu: (N, order + 1, n_act + 6) weights of the coefficients [1 / unit].
            backend: ``"compiled"`` or ``"vm"`` for the Hessian graphs (default: that of
                the jet graphs in use, else ``"compiled"``).

        Returns:
            (N, (degree + 1) nq, (degree + 1) nq), index ``c nq + j`` for
            P[first_ctrl[i] + c, j].

        Raises:
            GraphTooLargeError: a Hessian graph would exceed its size limit
                (:data:`repro.dynamics.jet_functions.MAX_CURVATURE_INSTRUCTIONS`; whole-body
                Hessians of the 3D humanoids).
        """
        from repro.dynamics.torque_jets import TorqueJets

        P = self._check_P(P)
        mu = np.asarray(mu, dtype=float)
        N, n1 = self.n_intervals, self.order + 1
        if mu.shape != (N, n1, self.n_out) or not np.all(np.isfinite(mu)):
            raise InputError(f"mu: expected finite weights of shape {(N, n1, self.n_out)}, "
                             f"got {mu.shape}")
        if backend is None:
            backend = self.jet_backend or "compiled"
        cheb = self.polynomial == "chebyshev"
        key = (backend, cheb)
        if key not in self._curvature_jets:
            own = self.jets
            self._curvature_jets[key] = (
                own if own is not None and not cheb and own.backend == backend
                else TorqueJets(self.robot, 0 if cheb else self.order, self.phases, backend))
        jets = self._curvature_jets[key]
        if not cheb:
            X, a = self._jet_inputs(P)
            if self._shift is not None:  # Σ μ·(S C_mid) = Σ (Sᵀ μ)·C_mid
                mu = np.matmul(np.swapaxes(self._shift, 1, 2), mu)
            return jets.curvature(X, a, self.interval_phase, mu)
        X = np.concatenate(self._cheb_states(P), axis=1)  # (N n1, 3 nq) node states
        a = np.stack([B.reshape(N * n1, -1) for B in self.cheb_B], axis=1)[:, :, None]
        nu = np.einsum("ikr,ikj->ijr", mu, self.cheb_W).reshape(N * n1, 1, self.n_out)
        return jets.curvature(X, a, np.repeat(self.interval_phase, n1), nu, per=n1)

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
            identity = bool(np.array_equal(order, np.arange(order.size)))
            self._csr_pattern = ((cols[order].astype(np.int32), indptr.astype(np.int32),
                                  shape), None if identity else order)
        (indices, indptr, shape), order = self._csr_pattern
        data = blocks.ravel() if order is None else blocks.ravel()[order]
        return sps.csr_array((data, indices, indptr), shape=shape)

    # --------------------------------------------------------------- numpy
    def _values_numpy(self, P: np.ndarray) -> PolyValues:
        qj, vj, aj = spline_jets(self.spline, P, self.edges, self.order, self.expansion)
        C = np.empty((self.n_intervals, self.order + 1, self.n_out))
        for ph, idx in self._groups:
            sub = (qj, vj, aj) if idx.size == self.n_intervals else (qj[idx], vj[idx], aj[idx])
            g, w = _jet_outputs(self.robot, *sub, ph)
            Cg = np.concatenate([np.asarray(g.coefficients), np.asarray(w.coefficients)], -1)
            C[idx] = np.moveaxis(Cg, 0, 1)
        return PolyValues(self._to_start(C), self.n_act)

    # ----------------------------------------------------------- chebyshev
    def _init_cheb_nodes(self) -> None:
        """Chebyshev nodes, the values -> coefficients matrices and the node bases
        (shared by the Pinocchio and the CasADi Chebyshev paths)."""
        n = self.order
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
        # WB[i, (k, c), (j, s)] = W[i, k, j] B_s[i, j, c]
        Bs = np.stack(self.cheb_B, axis=-1)  # (N, n+1 (j), d+1 (c), 3 (s))
        self._cheb_WB = np.einsum("ikj,ijcs->ikcjs", self.cheb_W, Bs).reshape(
            self.n_intervals, (n + 1) * (d + 1), (n + 1) * 3)

    def _init_chebyshev(self) -> None:
        from repro.dynamics.kinematics import _as_points

        n = self.order
        self.pin_model = expanded_model(self.robot)
        self.pin_data = self.pin_model.createData()
        self.mass = self.c.total_mass
        self.g = self.c.gravity
        # contact points of each phase on the expanded model: (joint id, point in joint frame)
        self._cheb_points = []
        for ph in self.phases:
            pts = _as_points(self.c, ph.points)
            if any(e < 0 for _, e, _ in pts):
                raise InputError("phases: a contact point is attached to the world frame")
            Kw = np.asarray(ph.force_map, dtype=float).reshape(len(pts), 3, 6)
            jids = sorted({e + 1 for _, e, _ in pts})
            jmap = np.array([jids.index(e + 1) for _, e, _ in pts])
            Asum = np.zeros((len(jids), len(pts)))
            Asum[jmap, np.arange(len(pts))] = 1.0
            masks = np.zeros((len(jids), self.c.nv))
            for a, jid in enumerate(jids):
                for ei in self.c.elems[jid - 1].ancestors:
                    e = self.c.elems[ei]
                    masks[a, e.iv:e.iv + e.nv] = 1.0
            pj = np.array([x for _, _, x in pts])
            self._cheb_points.append((jids, masks, jmap, pj, Kw, Asum,
                                      np.einsum("jk,kab->jab", Asum, Kw)))
        self._node_phase = np.repeat(self.interval_phase, n + 1)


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

    def _contact_batch(self, p: int, Jd: np.ndarray, Rs: np.ndarray, ts: np.ndarray,
                       D2: np.ndarray, with_derivative: bool):
        """Contact terms of phase ``p`` at a batch of M nodes.

        Args:
            Jd: (M, 6, nv) Pinocchio's ``data.J`` (world motion subspace columns
                about the origin) at each node.
            Rs, ts: (M, n_j, 3, 3), (M, n_j, 3) placements of the contact joints.
            D2: (M, 6) free-dynamics wrench at each node.

        Returns:
            (G, H): G (M, nv, 6) = Σ_i J_iᵀ K_i with J_i the world Jacobian of
            point i (so Σ_i J_iᵀ F_i = G D2); and (if asked) H (M, nv, nv) =
            ∂(Σ_i J_i(q)ᵀ F_i)/∂q at fixed world forces, the Hessian of
            Σ_i F_i·p_i(q): ∂J_k/∂q_m = ω_min(k,m) × J_max(k,m) for dofs on the
            point's path (indices in topological order; ω the angular Jacobian
            columns, zero for prismatic and translation dofs).
        """
        jids, masks, jmap, pj, Kb, Asum, SK = self._cheb_points[p]
        M_ = Jd.shape[0]
        nk = pj.shape[0]
        pw = ts[:, jmap] + np.matmul(Rs[:, jmap], pj[None, :, :, None])[..., 0]  # (M, k, 3)
        Jl, Ja = Jd[:, :3], Jd[:, 3:]
        # J_i = (J_lin - [p_i]x J_ang) on the joint's supporting dofs
        # G = Σ_j mask_j ⊙ (J_linᵀ ΣK_j + J_angᵀ Σ_i [p_i]x K_i)
        T = pw[:, :, :, None, None] * Kb[None, :, None, :, :]  # (M, k, 3, 3, 6)
        Ck = T[:, :, _I1, _I2] - T[:, :, _I2, _I1]  # (M, k, 3, 6): [p_i]x K_i
        C = (Asum @ Ck.reshape(M_, nk, 18)).reshape(M_, -1, 3, 6)  # (M, n_j, 3, 6)
        JlT = np.swapaxes(Jl, 1, 2)[:, None]  # (M, 1, nv, 3)
        JaT = np.swapaxes(Ja, 1, 2)[:, None]
        A = np.matmul(JlT, SK[None]) + np.matmul(JaT, C)  # (M, n_j, nv, 6)
        G = (A * masks[None, :, :, None]).sum(axis=1)
        if not with_derivative:
            return G, None
        F = np.matmul(Kb[None], D2[:, None, :, None])[..., 0]  # (M, k, 3) world forces
        Fs = Asum @ F  # (M, n_j, 3)
        MM = (Asum @ (pw[..., :, None] * F[..., None, :]).reshape(M_, nk, 9)).reshape(
            M_, -1, 3, 3)
        MM -= (Asum @ (F * pw).sum(axis=2)[..., None])[..., None] * _EYE3
        # X_j = -J_angᵀ [Fs_j]x J_lin + J_angᵀ M_j J_ang
        Sx = np.zeros(Fs.shape + (3,))
        Sx[..., 0, 1], Sx[..., 0, 2], Sx[..., 1, 2] = -Fs[..., 2], Fs[..., 1], -Fs[..., 0]
        Sx[..., 1, 0], Sx[..., 2, 0], Sx[..., 2, 1] = Fs[..., 2], -Fs[..., 1], Fs[..., 0]
        inner = np.matmul(MM, Ja[:, None]) - np.matmul(Sx, Jl[:, None])  # (M, n_j, 3, nv)
        Xj = np.matmul(JaT, inner)  # (M, n_j, nv, nv)
        X = (Xj * (masks[:, :, None] * masks[:, None, :])[None]).sum(axis=1)
        upper = np.triu(np.ones(X.shape[1:], dtype=bool))
        return G, np.where(upper[None], X, np.swapaxes(X, 1, 2))

    def _node_store(self, nodes: np.ndarray):
        """Buffers for data.J and the contact joints' placements at phase nodes."""
        M = nodes.size
        nj = max((len(cp[0]) for cp in self._cheb_points), default=0)
        return (np.empty((M, 6, self.c.nv)), np.zeros((M, max(nj, 1), 3, 3)),
                np.zeros((M, max(nj, 1), 3)))

    def _record(self, store, slot: int, p: int) -> None:
        d = self.pin_data
        Jd, Rs, ts = store
        Jd[slot] = d.J
        for a, jid in enumerate(self._cheb_points[p][0]):
            Mi = d.oMi[jid]
            Rs[slot, a] = Mi.rotation
            ts[slot, a] = Mi.translation

    def _apply_contacts(self, store, nodes, Y, D=None) -> None:
        """Subtract the contact terms from Γ (and its derivatives) at the phase nodes."""
        nb, na = self.c.n_base, self.n_act
        Jd, Rs, ts = store
        phase = self._node_phase[nodes]
        for p in range(len(self.phases)):
            sel = np.flatnonzero(phase == p)
            if sel.size == 0:
                continue
            nj = len(self._cheb_points[p][0])
            rows = nodes[sel]
            D2 = Y[rows, na:]
            G, H = self._contact_batch(p, Jd[sel], Rs[sel, :nj], ts[sel, :nj], D2, D is not None)
            Ga = G[:, nb:]
            Y[rows, :na] -= np.matmul(Ga, D2[:, :, None])[..., 0]
            if D is not None:
                D[rows, 0, :na] -= H[:, nb:] + np.matmul(Ga, D[rows, 0, na:])
                D[rows, 1, :na] -= np.matmul(Ga, D[rows, 1, na:])
                D[rows, 2, :na] -= np.matmul(Ga, D[rows, 2, na:])

    def _values_chebyshev(self, P: np.ndarray) -> PolyValues:
        Q, V, A = self._cheb_states(P)
        m, d = self.pin_model, self.pin_data
        nb, na = self.c.n_base, self.n_act
        Y = np.empty((Q.shape[0], self.n_out))
        nodes = np.flatnonzero(self._node_phase >= 0)
        store = self._node_store(nodes)
        slot = 0
        for j in range(Q.shape[0]):
            Y[j, :na] = pin.rnea(m, d, Q[j], V[j], A[j])[nb:]
            pin.computeCentroidalMomentumTimeVariation(m, d, Q[j], V[j], A[j])
            self._wrench_from_centroidal(d.dhg.vector, d.com[0], Y[j, na:])
            p = self._node_phase[j]
            if p >= 0:
                pin.computeJointJacobians(m, d, Q[j])
                self._record(store, slot, p)
                slot += 1
        if nodes.size:
            self._apply_contacts(store, nodes, Y)
        Y = Y.reshape(self.n_intervals, self.order + 1, self.n_out)
        return PolyValues(np.einsum("ikj,ijr->ikr", self.cheb_W, Y), self.n_act)

    def _jacobian_chebyshev(self, P: np.ndarray) -> tuple[PolyValues, np.ndarray]:
        Q, V, A = self._cheb_states(P)
        m, d = self.pin_model, self.pin_data
        nb, na, nv = self.c.n_base, self.n_act, self.c.nv
        M = Q.shape[0]
        Y = np.empty((M, self.n_out))
        D = np.empty((M, 3, self.n_out, nv))  # d y / d(q, v, a) at every node
        Hc = np.empty((3, M, 6, nv))  # centroidal momentum-rate derivatives [lin; ang]
        com = np.empty((M, 3))
        dhg = np.empty((M, 6))
        rnea_d = pin.computeRNEADerivatives
        cent_d = pin.getCentroidalDynamicsDerivatives
        nodes = np.flatnonzero(self._node_phase >= 0)
        store = self._node_store(nodes)
        slot = 0
        for j in range(M):
            dq, dv, da = rnea_d(m, d, Q[j], V[j], A[j])
            Dj = D[j]
            Dj[0, :na] = dq[nb:]
            Dj[1, :na] = dv[nb:]
            Dj[2, :na] = da[nb:]
            Y[j, :na] = d.tau[nb:]
            _, Hc[0, j], Hc[1, j], Hc[2, j] = cent_d(m, d)
            com[j] = d.com[0]
            dhg[j] = d.dhg.vector
            if self._node_phase[j] >= 0:
                self._record(store, slot, self._node_phase[j])
                slot += 1
        # D2 = -[L' + c x F ; F], F = m c'' - m g: dD2 = -[dL' + c^ dF - F^ dc ; dF],
        # dc = Jcom dq = (dh'/da)_lin / m dq
        F = dhg[:, :3] - self.mass * self.g
        Y[:, na:na + 3] = -(dhg[:, 3:] + np.cross(com, F))
        Y[:, na + 3:] = -F
        cx = _skew_batch(com)
        for k in range(3):
            D[:, k, na + 3:] = -Hc[k, :, :3]
            D[:, k, na:na + 3] = -(Hc[k, :, 3:] + np.matmul(cx, Hc[k, :, :3]))
        D[:, 0, na:na + 3] += np.matmul(_skew_batch(F), Hc[2, :, :3]) / self.mass
        if nodes.size:
            self._apply_contacts(store, nodes, Y, D)
        N, n1 = self.n_intervals, self.order + 1
        Y = Y.reshape(N, n1, self.n_out)
        # dC[i, k, r, c, q] = sum_{j, s} W[i, k, j] B_s[i, j, c] D[i, j, s, r, q]:
        # one batched matmul over m = (j, s), then one copy into the documented layout
        d1 = self.degree + 1
        prod = np.matmul(self._cheb_WB, D.reshape(N, n1 * 3, self.n_out * nv))
        dC = np.ascontiguousarray(
            prod.reshape(N, n1, d1, self.n_out, nv).transpose(0, 1, 3, 2, 4))
        C = np.einsum("ikj,ijr->ikr", self.cheb_W, Y)
        return PolyValues(C, self.n_act), dC

    # -------------------------------------------------------------- casadi
    def _init_casadi(self, parallel: str, jac_mode: str) -> None:
        import casadi as ca

        from repro.scalars.taylor import Jet

        mapargs = _map_args(parallel)
        if jac_mode not in ("symbolic", "lazy"):
            raise InputError(f"casadi_jacobian: expected symbolic/lazy, got {jac_mode!r}")
        n, d, nq = self.order, self.degree, self.nq
        self.casadi_graph_time = 0.0
        self.casadi_function_time = 0.0
        self.casadi_jac_mode = jac_mode
        self._casadi_groups = []
        for ph, idx in self._groups:
            t0 = time.perf_counter()
            Pw = ca.SX.sym("P", (d + 1) * nq)
            Tw = ca.SX.sym("T", (n + 3) * (d + 1))
            Pm = ca.reshape(Pw, nq, d + 1).T  # Pm[c, j] = Pw[c nq + j]
            Tm = ca.reshape(Tw, d + 1, n + 3).T  # Tm[k, c] = Tw[k (d+1) + c]
            Qc = ca.mtimes(Tm, Pm)  # (n + 3, nq)

            def obj(first: int, fac, Qc=Qc) -> np.ndarray:
                arr = np.empty((n + 1, nq), dtype=object)
                for k in range(n + 1):
                    for jj in range(nq):
                        arr[k, jj] = Qc[first + k, jj] * float(fac(k))
                return arr

            qj = Jet(obj(0, lambda k: 1.0))
            vj = Jet(obj(1, lambda k: k + 1))
            aj = Jet(obj(2, lambda k: (k + 1) * (k + 2)))
            g, w = _jet_outputs(self.robot, qj, vj, aj, ph)
            out = []
            for k in range(n + 1):
                out.extend(g.coefficients[k, r] for r in range(self.n_act))
                out.extend(w.coefficients[k, r] for r in range(6))
            y = ca.vertcat(*out)
            self.casadi_graph_time += time.perf_counter() - t0
            t0 = time.perf_counter()
            f = ca.Function("dyn_interval", [Pw, Tw], [y])
            fmap = f.map(int(idx.size), *mapargs)
            if jac_mode == "symbolic":
                J = ca.jacobian(y, Pw)
                fj = ca.Function("dyn_interval_jac", [Pw, Tw], [y, J])
                jac_nodes = int(fj.n_instructions())
                fjmap = fj.map(int(idx.size), *mapargs)
            else:  # lazy: CasADi derives the mapped MX function's Jacobian itself
                Pall = ca.MX.sym("Pall", (d + 1) * nq, int(idx.size))
                Tall = ca.MX.sym("Tall", (n + 3) * (d + 1), int(idx.size))
                Ymap = fmap(Pall, Tall)
                fjmap = ca.Function("dyn_jac_all", [Pall, Tall],
                                    [Ymap, ca.jacobian(ca.vec(Ymap), ca.vec(Pall))])
                jac_nodes = -1  # an MX graph: no SX instruction count
            self.casadi_function_time += time.perf_counter() - t0
            T = self.taylor_maps[idx].reshape(idx.size, -1).T.copy()  # ((n+3)(d+1), n_i)
            self._casadi_groups.append(dict(idx=idx, f=f, map=fmap, jac=fjmap, T=T,
                                            nodes=int(f.n_instructions()), jac_nodes=jac_nodes))
        self.casadi_nodes = max(gr["nodes"] for gr in self._casadi_groups)
        self.casadi_jac_nodes = max(gr["jac_nodes"] for gr in self._casadi_groups)

    def _init_casadi_nodes(self, parallel: str) -> None:
        """CasADi functions of one Chebyshev node: (Γ, D2) of the generic RNEA at the
        node's (q, v̇, q̈) = B_s · P_w (s = 0, 1, 2), and their Jacobian w.r.t. the
        window P_w (SX, mapped over the nodes of every interval of a phase group)."""
        import casadi as ca

        from repro.scalars.taylor import Jet

        mapargs = _map_args(parallel)
        n1, d1, nq = self.order + 1, self.degree + 1, self.nq
        self.casadi_graph_time = 0.0
        self.casadi_function_time = 0.0
        self._casadi_node_groups = []
        for ph, idx in self._groups:
            t0 = time.perf_counter()
            Pw = ca.SX.sym("P", d1 * nq)
            Bw = ca.SX.sym("B", 3 * d1)
            Pm = ca.reshape(Pw, nq, d1).T  # Pm[c, j] = Pw[c nq + j]
            Bm = ca.reshape(Bw, d1, 3).T  # Bm[s, c] = Bw[s d1 + c]
            X = ca.mtimes(Bm, Pm)  # (3, nq): q, q̇, q̈ at the node

            def jet(s: int, X=X) -> Jet:
                arr = np.empty((1, nq), dtype=object)
                for jj in range(nq):
                    arr[0, jj] = X[s, jj]
                return Jet(arr)

            g, w = _jet_outputs(self.robot, jet(0), jet(1), jet(2), ph)
            y = ca.vertcat(*[g.coefficients[0, r] for r in range(self.n_act)],
                           *[w.coefficients[0, r] for r in range(6)])
            self.casadi_graph_time += time.perf_counter() - t0
            t0 = time.perf_counter()
            f = ca.Function("dyn_node", [Pw, Bw], [y])
            fj = ca.Function("dyn_node_jac", [Pw, Bw], [y, ca.jacobian(y, Pw)])
            M = int(idx.size) * n1
            B = np.stack([self.cheb_B[s][idx] for s in range(3)], axis=2)  # (n_i, n1, 3, d1)
            self.casadi_function_time += time.perf_counter() - t0
            self._casadi_node_groups.append(dict(
                idx=idx, map=f.map(M, *mapargs), jac=fj.map(M, *mapargs),
                B=B.reshape(M, 3 * d1).T.copy(), nodes=int(f.n_instructions()),
                jac_nodes=int(fj.n_instructions())))
        self.casadi_nodes = max(gr["nodes"] for gr in self._casadi_node_groups)
        self.casadi_jac_nodes = max(gr["jac_nodes"] for gr in self._casadi_node_groups)

    def _node_windows(self, P: np.ndarray, idx: np.ndarray) -> np.ndarray:
        """((d+1) nq, n_i (n+1)): the window of each node's interval, one column per node."""
        W = self._windows(P)[idx].reshape(idx.size, -1)
        return np.repeat(W, self.order + 1, axis=0).T

    def _values_casadi_nodes(self, P: np.ndarray) -> PolyValues:
        N, n1, r = self.n_intervals, self.order + 1, self.n_out
        C = np.empty((N, n1, r))
        for gr in self._casadi_node_groups:
            idx = gr["idx"]
            Y = np.asarray(gr["map"](self._node_windows(P, idx), gr["B"])).T
            C[idx] = np.einsum("ikj,ijr->ikr", self.cheb_W[idx], Y.reshape(idx.size, n1, r))
        return PolyValues(C, self.n_act)

    def _jacobian_casadi_nodes(self, P: np.ndarray) -> tuple[PolyValues, np.ndarray]:
        N, n1, r = self.n_intervals, self.order + 1, self.n_out
        d1, nq = self.degree + 1, self.nq
        C = np.empty((N, n1, r))
        dC = np.empty((N, n1, r, d1 * nq))
        for gr in self._casadi_node_groups:
            idx = gr["idx"]
            Y, J = gr["jac"](self._node_windows(P, idx), gr["B"])
            Y = np.asarray(Y).T.reshape(idx.size, n1, r)
            J = np.asarray(J).reshape(r, idx.size, n1, d1 * nq).transpose(1, 2, 0, 3)
            W = self.cheb_W[idx]
            C[idx] = np.einsum("ikj,ijr->ikr", W, Y)
            dC[idx] = np.matmul(W, J.reshape(idx.size, n1, -1)).reshape(idx.size, n1, r, -1)
        return PolyValues(C, self.n_act), dC.reshape(N, n1, r, d1, nq)

    def _values_casadi(self, P: np.ndarray) -> PolyValues:
        W = self._windows(P).reshape(self.n_intervals, -1)  # (N, (d+1) nq), row-major
        C = np.empty((self.n_intervals, self.order + 1, self.n_out))
        for gr in self._casadi_groups:
            idx = gr["idx"]
            Y = np.asarray(gr["map"](W[idx].T, gr["T"]))  # (rows, n_i)
            C[idx] = Y.T.reshape(idx.size, self.order + 1, self.n_out)
        return PolyValues(self._to_start(C), self.n_act)

    def _jacobian_casadi(self, P: np.ndarray) -> tuple[PolyValues, np.ndarray]:
        W = self._windows(P).reshape(self.n_intervals, -1)
        N, n1, r = self.n_intervals, self.order + 1, self.n_out
        d1, nq = self.degree + 1, self.nq
        rows, cols = n1 * r, d1 * nq
        C = np.empty((N, n1, r))
        blocks = np.empty((N, rows, cols))
        for gr in self._casadi_groups:
            idx = gr["idx"]
            Y, J = gr["jac"](W[idx].T, gr["T"])
            C[idx] = np.asarray(Y).T.reshape(idx.size, n1, r)
            if self.casadi_jac_mode == "symbolic":
                # (rows, n_i * cols): block i in columns i*cols:(i+1)*cols
                blocks[idx] = np.asarray(J).reshape(rows, idx.size, cols).transpose(1, 0, 2)
            else:
                Jd = ca_dense(J)  # block diagonal; vec() is column-major
                blocks[idx] = np.stack([Jd[i * rows:(i + 1) * rows, i * cols:(i + 1) * cols]
                                        for i in range(idx.size)])
        return (PolyValues(self._to_start(C), self.n_act),
                self._to_start(blocks.reshape(N, n1, r, d1, nq)))

    # ------------------------------------------------------------------ jets
    def _init_jets(self, backend: str) -> None:
        """The jet graphs (:class:`repro.dynamics.torque_jets.TorqueJets`), loaded from the
        compiled-code cache or built."""
        from repro.dynamics.torque_jets import TorqueJets

        self.jets = TorqueJets(self.robot, self.order, self.phases, backend)
        self.jets.set_threads(_map_args(self.casadi_parallel)[-1]
                              if self.casadi_parallel == "thread" else 1)
        self.jet_backend = self.jets.backend
        info = self.jets.free.info
        self.casadi_nodes = int(info["values_instructions"])
        self.casadi_jac_nodes = int(info["jacobian_instructions"])
        libs = [f.library for f in self.jets.functions()]
        self.casadi_graph_time = sum(lib.build_s for lib in libs)
        self.casadi_function_time = sum(lib.compile_s for lib in libs if lib.source == "built")

    def _jet_inputs(self, P: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        from repro.dynamics.jet_graphs import spline_inputs

        return spline_inputs(self.taylor_maps, self._windows(P), self.order)

    def _values_jets(self, P: np.ndarray) -> PolyValues:
        X, _ = self._jet_inputs(P)
        return PolyValues(self._to_start(self.jets.values(X, self.interval_phase)), self.n_act)

    def _jacobian_jets(self, P: np.ndarray) -> tuple[PolyValues, np.ndarray]:
        X, a = self._jet_inputs(P)
        C, B = self.jets.jacobian(X, a, self.interval_phase)
        return PolyValues(self._to_start(C), self.n_act), self._to_start(B)

    def _to_start(self, C: np.ndarray) -> np.ndarray:
        """Coefficients (N, n + 1, ...) about the expansion point -> about the interval
        start (values, or Jacobian blocks: the shift is linear in the coefficients)."""
        if self._shift is None:
            return C
        return np.matmul(self._shift, C.reshape(C.shape[0], C.shape[1], -1)).reshape(C.shape)


def _map_args(parallel: str) -> tuple:
    """Arguments of CasADi's ``Function.map`` after the count (one thread per CPU)."""
    if parallel not in ("serial", "thread", "openmp"):
        raise InputError(f"casadi_parallel: expected serial/thread/openmp, got {parallel!r}")
    return (parallel, max(1, os.cpu_count() or 1)) if parallel == "thread" else (parallel,)


def _skew(p: np.ndarray) -> np.ndarray:
    return np.array([[0.0, -p[2], p[1]], [p[2], 0.0, -p[0]], [-p[1], p[0], 0.0]])


_EYE3 = np.eye(3)
_I1 = np.array([1, 2, 0])
_I2 = np.array([2, 0, 1])


def _sum_cross(r: np.ndarray, K: np.ndarray) -> np.ndarray:
    """Σ_i [r_i]x K_i for r (k, 3) and K (k, 3, m) -> (3, m)."""
    k, _, mm = K.shape
    T = (r.T @ K.reshape(k, 3 * mm)).reshape(3, 3, mm)
    return T[_I1, _I2] - T[_I2, _I1]


def _skew_batch(p: np.ndarray) -> np.ndarray:
    """(k, 3, 3) cross-product matrices of the rows of ``p`` (k, 3)."""
    S = np.zeros((p.shape[0], 3, 3))
    S[:, 0, 1], S[:, 0, 2], S[:, 1, 2] = -p[:, 2], p[:, 1], -p[:, 0]
    S[:, 1, 0], S[:, 2, 0], S[:, 2, 1] = p[:, 2], -p[:, 1], p[:, 0]
    return S


def ca_dense(x) -> np.ndarray:
    """A CasADi DM (possibly sparse) as a dense numpy array."""
    import casadi as ca

    return np.asarray(ca.DM(x).full())


def order_factorials(order: int) -> np.ndarray:
    """k! for k = 0..order (to convert Taylor coefficients to derivatives)."""
    return np.array([math.factorial(k) for k in range(order + 1)], dtype=float)


__all__ = ["CASADI_BACKENDS", "EXPANSIONS", "PATHS", "PATH_POLYNOMIALS", "POLYNOMIALS",
           "ContactPhase", "PolyValues", "TorquePolynomials", "check_edges",
           "closed_form_phase", "interval_taylor_maps", "shift_to_start", "spline_jets",
           "world_force_map"]
