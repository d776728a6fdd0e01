"""Self-collision distances between the collision spheres of a robot.

They are smooth functions of the configuration, on every scalar backend.

Each link listed in ``RobotModel.collision_spheres`` carries a few spheres
(centre in the link frame [m], radius [m]); ``RobotModel.collision_pairs``
names the pairs of links whose spheres must stay apart (arms against trunk and
legs).  For two spheres (c_a, r_a), (c_b, r_b) the signed distance is

    d(q) = ‖c_a(q) - c_b(q)‖ - r_a - r_b      [m]

positive when apart, negative when they interpenetrate (minus the penetration
depth).  It is smooth wherever c_a ≠ c_b, which holds for any two spheres on
different links of a humanoid in a reachable configuration (the centres would
have to coincide); the constraint a motion imposes is d(q(t)) ≥ 0 for all t.

Three ways to evaluate it:

* :func:`distances`: written once with :mod:`repro.dynamics` kinematics and
  :mod:`repro.scalars.taylor` functions, so it runs on float arrays (any batch shape),
  numpy jets, CasADi jets and interval jets (the Taylor coefficients of d along
  a trajectory, or rigorous enclosures of them);
* :func:`distance_jacobian`: numeric values and ∂d/∂q from Pinocchio's joint
  Jacobians (on :func:`repro.dynamics.expanded_model`, whose elementary joints
  are safe for derivative algorithms), for optimisers;
* :class:`DistancePolynomials`: per-interval polynomials of d along a B-spline
  and their sparse Jacobian w.r.t. the control points, in the layout of
  :class:`repro.dynamics.TorquePolynomials` (paths ``"chebyshev"``, values and
  Jacobian from Pinocchio at Chebyshev nodes; ``"numpy"``, the Taylor
  coefficients from numpy jets, values only).

``q`` follows the layout of :class:`repro.models.RobotModel` (nq == nv, so
∂d/∂q is the velocity Jacobian).  A bottom component: imports no
``repro.motion``.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import pinocchio as pin
import scipy.sparse as sps

from repro.dynamics.compiled import compiled, expanded_model
from repro.dynamics.kinematics import ContactPoint, _as_points, contact_point_positions
from repro.errors import InputError, NotFoundError
from repro.scalars import taylor

PATHS = ("chebyshev", "numpy")
_LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED


@dataclass(frozen=True)
class SpherePair:
    """Two collision spheres that must not intersect.

    Attributes:
        frame_a, frame_b: link frame names (keys of ``robot.collision_spheres``).
        center_a, center_b: (3,) centres in those frames [m].
        radius_a, radius_b: radii [m].
    """

    frame_a: str
    center_a: tuple[float, float, float]
    radius_a: float
    frame_b: str
    center_b: tuple[float, float, float]
    radius_b: float

    @property
    def label(self) -> str:
        """``frame_a[i]~frame_b[j]``-like readable name (centres in mm)."""
        ca = ",".join(f"{1000 * x:.0f}" for x in self.center_a)
        cb = ",".join(f"{1000 * x:.0f}" for x in self.center_b)
        return f"{self.frame_a}({ca})~{self.frame_b}({cb})"


def sphere_pairs(robot, pairs: Sequence[tuple[str, str]] | None = None) -> list[SpherePair]:
    """Every sphere pair of the robot's collision link pairs.

    Args:
        robot: a ``repro.models.RobotModel``.
        pairs: link pairs (default ``robot.collision_pairs``); every link must
            have collision spheres.

    Returns:
        One :class:`SpherePair` per (sphere of link a, sphere of link b), in the
        order of ``pairs`` then of the spheres.
    """
    spheres = getattr(robot, "collision_spheres", None)
    if spheres is None:
        raise InputError("robot: expected a RobotModel with collision_spheres")
    pairs = list(robot.collision_pairs if pairs is None else pairs)
    out = []
    for k, pr in enumerate(pairs):
        if len(pr) != 2:
            raise InputError(f"pairs[{k}]: expected (frame_a, frame_b), got {pr!r}")
        a, b = pr
        for f in (a, b):
            if f not in spheres:
                raise NotFoundError("collision link", f, spheres)
        if a == b:
            raise InputError(f"pairs[{k}]: a link against itself ({a!r})")
        for ca, ra in spheres[a]:
            for cb, rb in spheres[b]:
                out.append(SpherePair(a, tuple(float(x) for x in ca), float(ra),
                                      b, tuple(float(x) for x in cb), float(rb)))
    if not out:
        raise InputError("pairs: no sphere pair (empty collision_pairs)")
    return out


def _unique_spheres(pairs: Sequence[SpherePair]) -> tuple[list[ContactPoint], np.ndarray,
                                                          np.ndarray]:
    """Distinct sphere centres as ContactPoints, and the indices of a and b per pair."""
    key_to_i: dict[tuple, int] = {}
    pts: list[ContactPoint] = []
    ia, ib = [], []
    for p in pairs:
        for frame, c, idx in ((p.frame_a, p.center_a, ia), (p.frame_b, p.center_b, ib)):
            key = (frame, c)
            if key not in key_to_i:
                key_to_i[key] = len(pts)
                pts.append(ContactPoint(frame, np.array(c, dtype=float)))
            idx.append(key_to_i[key])
    return pts, np.array(ia), np.array(ib)


def _check_pairs(pairs) -> list[SpherePair]:
    pairs = list(pairs)
    if not pairs or not all(isinstance(p, SpherePair) for p in pairs):
        raise InputError("pairs: expected a non-empty sequence of SpherePair "
                         "(see sphere_pairs(robot))")
    return pairs


def distances(model, q, pairs: Sequence[SpherePair]) -> Any:
    """Signed sphere-pair distances d = ‖c_a - c_b‖ - r_a - r_b [m], generic scalars.

    Args:
        model: ``RobotModel`` or ``pinocchio.Model`` holding the link frames.
        q: configuration (..., nq) [m, rad]: a float array or a
            :class:`repro.scalars.taylor.Jet` (numpy, CasADi or interval coefficients).
        pairs: from :func:`sphere_pairs`.

    Returns:
        (..., n_pairs) [m], a float array or a jet like ``q``.

    Raises:
        DomainError: (jets) a pair whose centres coincide, where d is not smooth.
    """
    pairs = _check_pairs(pairs)
    pts, ia, ib = _unique_spheres(pairs)
    C = contact_point_positions(model, q, pts)  # (..., S, 3)
    rsum = np.array([p.radius_a + p.radius_b for p in pairs])
    if taylor.is_jet(C):
        diff = C[..., ia, :] - C[..., ib, :]
        return taylor.norm(diff, axis=-1) - rsum
    diff = C[..., ia, :] - C[..., ib, :]
    return np.sqrt(np.sum(diff * diff, axis=-1)) - rsum


class _NumericKinematics:
    """Sphere centres and their Jacobians from Pinocchio on the expanded model."""

    def __init__(self, model, pairs: Sequence[SpherePair]):
        self.c = compiled(model)
        if self.c.nq != self.c.nv:
            raise InputError("model: distance Jacobians need nq == nv (composite base)")
        self.m = expanded_model(model)
        self.d = self.m.createData()
        self.pairs = _check_pairs(pairs)
        pts, self.ia, self.ib = _unique_spheres(self.pairs)
        res = _as_points(self.c, pts)
        if any(e < 0 for _, e, _ in res):
            raise InputError("pairs: a sphere is attached to the world frame")
        self.jid = np.array([e + 1 for _, e, _ in res])  # elementary joint ids (expanded)
        self.local = np.array([p for _, _, p in res])  # centres in the joint frames
        self.rsum = np.array([p.radius_a + p.radius_b for p in self.pairs])
        # ∂d/∂q_j can be non-zero only for the dofs moving one sphere and not the other:
        # a dof on both chains (the base, the trunk) moves the pair rigidly.
        elems = [e for _, e, _ in res]
        self.support = np.zeros((len(self.pairs), self.c.nv), dtype=bool)
        for r, (a, b) in enumerate(zip(self.ia, self.ib, strict=True)):
            anc = set(self.c.elems[elems[a]].ancestors) ^ set(self.c.elems[elems[b]].ancestors)
            for i in anc:
                e = self.c.elems[i]
                self.support[r, e.iv:e.iv + e.nv] = True

    def evaluate(self, q: np.ndarray, jacobian: bool) -> tuple[np.ndarray, np.ndarray | None]:
        m, d = self.m, self.d
        if jacobian:
            pin.computeJointJacobians(m, d, q)
        else:
            pin.forwardKinematics(m, d, q)
        C = np.empty((len(self.jid), 3))
        Jc = np.empty((len(self.jid), 3, m.nv)) if jacobian else None
        cache = {}
        for s, (j, pl) in enumerate(zip(self.jid, self.local, strict=True)):
            M = d.oMi[int(j)]
            C[s] = M.rotation @ pl + M.translation
            if jacobian:
                if j not in cache:
                    cache[j] = pin.getJointJacobian(m, d, int(j), _LWA)
                J6 = cache[j]
                r = C[s] - M.translation
                # v_point = v_origin + ω × r = J_lin - [r]x J_ang
                Jc[s] = J6[:3] - np.cross(r[:, None], J6[3:], axis=0)
        diff = C[self.ia] - C[self.ib]
        nrm = np.linalg.norm(diff, axis=1)
        dist = nrm - self.rsum
        if not jacobian:
            return dist, None
        if np.any(nrm < 1e-12):
            raise InputError("q: two sphere centres coincide; the distance is not smooth there")
        u = diff / nrm[:, None]
        J = np.einsum("pa,pav->pv", u, Jc[self.ia] - Jc[self.ib])
        return dist, J

    def evaluate_batch(self, Q: np.ndarray, jacobian: bool
                       ) -> tuple[np.ndarray, np.ndarray | None]:
        """Distances (M, n_pairs) and Jacobians (M, n_pairs, nv) at M configurations.

        Pinocchio runs per configuration (:func:`sphere_centres_batch`), the distance
        algebra is vectorised.
        """
        C, Jc = sphere_centres_batch(self.m, self.d, self.jid, self.local, Q, jacobian)
        diff = C[:, self.ia] - C[:, self.ib]
        nrm = np.linalg.norm(diff, axis=-1)
        dist = nrm - self.rsum
        if not jacobian:
            return dist, None
        if np.any(nrm < 1e-12):
            raise InputError("q: two sphere centres coincide; the distance is not smooth there")
        u = diff / nrm[..., None]
        Jd = np.einsum("mpa,mpav->mpv", u, Jc[:, self.ia] - Jc[:, self.ib])
        return dist, Jd


def sphere_centres_batch(m: pin.Model, d: pin.Data, jid: np.ndarray, local: np.ndarray,
                         Q: np.ndarray, jacobian: bool
                         ) -> tuple[np.ndarray, np.ndarray | None]:
    """World points and their Jacobians at M configurations (Pinocchio, batched algebra).

    Args:
        m: an expanded model (:func:`repro.dynamics.expanded_model`).
        d: its data.
        jid: (n,) joint index of each point in ``m``.
        local: (n, 3) the points in their joint frames [m].
        Q: (M, nq) configurations [m, rad].
        jacobian: also the Jacobians.

    Returns:
        (C (M, n, 3) [m], Jc (M, n, 3, nv) ∂C/∂q or None).
    """
    M = Q.shape[0]
    jids = np.unique(jid)
    col = {int(j): a for a, j in enumerate(jids)}
    sj = np.array([col[int(j)] for j in jid])
    Rj = np.empty((M, jids.size, 3, 3))
    pj = np.empty((M, jids.size, 3))
    J6 = np.empty((M, jids.size, 6, m.nv)) if jacobian else None
    for s in range(M):
        if jacobian:
            pin.computeJointJacobians(m, d, Q[s])
        else:
            pin.forwardKinematics(m, d, Q[s])
        for j, a in col.items():
            Mi = d.oMi[j]
            Rj[s, a] = Mi.rotation
            pj[s, a] = Mi.translation
            if jacobian:
                J6[s, a] = pin.getJointJacobian(m, d, j, _LWA)
    r = np.einsum("msab,sb->msa", Rj[:, sj], local)  # (M, n, 3)
    C = r + pj[:, sj]
    if not jacobian:
        return C, None
    Jl, Ja = J6[:, sj, :3], J6[:, sj, 3:]
    # v_point = v_origin + ω × r = J_lin - [r]x J_ang  (r × ω = -ω × r)
    return C, Jl + np.cross(Ja, r[..., None], axis=2)


def distance_jacobian(model, q, pairs: Sequence[SpherePair]) -> tuple[np.ndarray, np.ndarray]:
    """Signed distances and their Jacobian ∂d/∂q from Pinocchio.

    Args:
        model: ``RobotModel`` or ``pinocchio.Model`` with nq == nv.
        q: configuration (nq,) [m, rad].
        pairs: from :func:`sphere_pairs`.

    Returns:
        (d (n_pairs,) [m], J (n_pairs, nq) [m per unit of q]).
    """
    kin = _NumericKinematics(model, pairs)
    q = np.asarray(q, dtype=float)
    if q.shape != (kin.c.nq,) or not np.all(np.isfinite(q)):
        raise InputError(f"q: expected {kin.c.nq} finite floats, got shape {q.shape}")
    d, J = kin.evaluate(q, jacobian=True)
    return d, J


class DistancePolynomials:
    """Per-interval polynomials of the sphere-pair distances along a B-spline.

    On interval i = [e_i, e_{i+1}] of length h_i, ``d(e_i + τ) ≈ Σ_k C[i, k] τ^k``,
    τ ∈ [0, h_i] [s], C[i, k] in [m / s^k]: the same layout as
    :class:`repro.dynamics.TorquePolynomials` (values (N, order + 1, n_pairs);
    sparse Jacobian (N (order + 1) n_pairs, n_ctrl nq), row
    ``(i (order + 1) + k) n_pairs + r``, column ``c nq + j`` for ``P[c, j]``).

    Args:
        robot: ``RobotModel`` (or ``pinocchio.Model``) with nq == nv.
        spline: :class:`repro.curves.bspline.BSpline` of all coordinates.
        edges: interval edges (N + 1,) [s] refining the knot spans.
        order: polynomial order n.
        pairs: from :func:`sphere_pairs` (default: all of ``robot.collision_pairs``).
        path: ``"chebyshev"`` (interpolation at n + 1 Chebyshev nodes per
            interval from Pinocchio values and Jacobians; values and Jacobian)
            or ``"numpy"`` (the Taylor coefficients about each interval start,
            from numpy jets through :func:`distances`; values only).

    Attributes:
        build_time [s], n_intervals, n_pairs, n_params, first_ctrl (N,).
        support: (n_pairs, nq) bool, the coordinates each distance depends on (those
            moving one sphere of the pair and not the other; the Jacobian's columns
            are restricted to them).
    """

    def __init__(self, robot, spline, edges, order: int = 4,
                 pairs: Sequence[SpherePair] | None = None, path: str = "chebyshev"):
        from repro.dynamics.kinematic_polynomials import ConfigurationPolynomials

        t0 = time.perf_counter()
        if path not in PATHS:
            raise NotFoundError("distance path", path, PATHS)
        self.robot = robot
        self.pairs = _check_pairs(sphere_pairs(robot) if pairs is None else pairs)
        self.path = path
        self.n_pairs = len(self.pairs)
        self.kin = _NumericKinematics(robot, self.pairs)
        self.nq = self.kin.c.nq
        self.support = self.kin.support

        def ev(q, jacobian, _k=self.kin):
            return _k.evaluate(q, jacobian)

        ev.batch = self.kin.evaluate_batch
        self._cheb = ConfigurationPolynomials(spline, edges, order, self.nq, self.n_pairs,
                                              ev, self.support)
        self.spline, self.order = spline, self._cheb.order
        self.edges, self.first_ctrl = self._cheb.edges, self._cheb.first_ctrl
        self.n_intervals, self.n_params = self._cheb.n_intervals, self._cheb.n_params
        self.shape = self._cheb.shape
        self.build_time = time.perf_counter() - t0

    def values(self, P) -> np.ndarray:
        """Coefficients (N, order + 1, n_pairs) [m / s^k] for control points P (n_ctrl, nq)."""
        P = self._cheb.check_P(P)
        if self.path == "numpy":
            from repro.dynamics.paths import spline_jets

            qj, _, _ = spline_jets(self.spline, P, self.edges, self.order)
            dj = distances(self.robot, qj, self.pairs)
            return np.moveaxis(np.asarray(dj.coefficients), 0, 1).copy()
        return self._cheb.values(P)

    def jacobian(self, P) -> tuple[np.ndarray, sps.csr_array]:
        """Values and the sparse Jacobian w.r.t. the flattened control points."""
        if self.path != "chebyshev":
            raise InputError("path: 'numpy' gives values only; use 'chebyshev'")
        return self._cheb.jacobian(P)

    def jacobian_blocks(self, P) -> tuple[np.ndarray, np.ndarray]:
        """Values and dense Jacobian blocks.

        Layout of
        :meth:`repro.dynamics.kinematic_polynomials.ConfigurationPolynomials.jacobian_blocks`;
        ``support_entries`` gives the (pair, coordinate) of each block column.
        """
        if self.path != "chebyshev":
            raise InputError("path: 'numpy' gives values only; use 'chebyshev'")
        return self._cheb.jacobian_blocks(P)

    @property
    def support_entries(self) -> tuple[np.ndarray, np.ndarray]:
        """(pair, coordinate) index pairs of the Jacobian blocks' S axis."""
        return self._cheb.support_entries

    def curvature(self, P, mu) -> np.ndarray:
        """Exact curvature ∇²_{P_w} Σ μ[i, k, r] C[i, k, r] per interval.

        Returns (N, (d+1) nq, (d+1) nq) blocks of the inner evaluator's polynomials
        (Taylor jets' own graph, or the compiled node Hessians of the Chebyshev
        interpolant / the samples).
        """
        from repro.dynamics.kinematic_taylor import KinematicTaylorPolynomials

        if isinstance(self._cheb, KinematicTaylorPolynomials):
            return self._cheb.curvature(P, mu)
        if not hasattr(self, "_jet0"):
            from repro.dynamics import jet_graphs as jg

            self._jet0 = jg.distances(self.robot, 0, self.pairs)
        return self._cheb.curvature(P, mu, self._jet0)

    def evaluate(self, C: np.ndarray, t) -> np.ndarray:
        """The polynomials ``C`` (from :meth:`values`) at times t (M,) [s] -> (M, n_pairs) [m]."""
        return self._cheb.evaluate(C, t)


def minimum_distance(robot, q, pairs: Sequence[SpherePair] | None = None
                     ) -> tuple[float, SpherePair]:
    """Smallest signed sphere-pair distance at q [m] and the pair reaching it."""
    pairs = sphere_pairs(robot) if pairs is None else _check_pairs(pairs)
    d = np.asarray(distances(robot, np.asarray(q, dtype=float), pairs))
    k = int(np.argmin(d))
    return float(d[k]), pairs[k]


__all__ = ["PATHS", "DistancePolynomials", "SpherePair", "distance_jacobian", "distances",
           "minimum_distance", "sphere_centres_batch", "sphere_pairs"]
