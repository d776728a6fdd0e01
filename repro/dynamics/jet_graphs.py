"""The Taylor-jet graphs of the motion's quantities, keyed for the compiled-code cache.

Each is a :class:`~repro.dynamics.jet_functions.JetFunction`:

* :func:`free_dynamics`: [Γ_free ; D2] = :func:`repro.dynamics.split` of jets (q, q̇, q̈)
  (n_act + 6 outputs; Eq. 7 without contact forces and the free-dynamics wrench of Eq. 9);
* :func:`contact_term`: Σ_p J_p(q)ᵀ F_p, actuated rows, for the points p of one joint
  (a sole's corners, a hand) and world force jets F (3 per point): the term Eq. 7 subtracts
  for the contact forces;
* :func:`configuration_map`: any function of q alone (contact pose residuals, sphere-pair
  distances: :func:`distances`).

Every graph depends only on the model, the order, and (contact term) the points — not on
the force maps, the stance or the spline — so one compiled library serves every contact
phase and every scenario of a robot.  The cache key (see :mod:`repro.dynamics.codegen`):
:func:`model_fingerprint` of the model, the points in their joint frames, the order, and
the source text of the code that builds the graphs (:func:`graph_sources`).
"""

from __future__ import annotations

import hashlib
import json
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

from repro.dynamics.compiled import compiled
from repro.dynamics.jet_functions import CHUNK_INSTRUCTIONS, JetFunction
from repro.errors import InputError

_LOADED: dict[str, JetFunction] = {}


def graph_sources() -> list[Any]:
    """The modules and functions whose source builds the jet graphs.

    Part of every cache key: the generic scalars and recursions, and the graph builders of
    this module and of :class:`~repro.dynamics.jet_functions.JetFunction` (not their
    evaluation code).
    """
    import repro.dynamics._backend
    import repro.dynamics.compiled
    import repro.dynamics.kinematics
    import repro.dynamics.rnea
    import repro.dynamics.spatial
    import repro.dynamics.torques
    from repro.dynamics import collision
    from repro.scalars import arithmetic, arrays, coefficients, elementary, jet, linalg, taylor

    return [coefficients, jet, arrays, arithmetic, elementary, linalg, taylor,
            repro.dynamics._backend, repro.dynamics.spatial,
            repro.dynamics.compiled, repro.dynamics.rnea, repro.dynamics.kinematics,
            repro.dynamics.torques, collision.distances, collision._unique_spheres,
            collision._check_pairs, JetFunction._symbols, JetFunction._outputs,
            JetFunction._build, JetFunction._build_curvature, JetFunction._targets,
            JetFunction.curvature_estimate, _concat, free_dynamics, point_groups, contact_term,
            configuration_map, distances]


_SOURCE: list[str] = []


def source_fingerprint() -> str:
    """sha256 of the source of :func:`graph_sources` (computed once per process)."""
    if not _SOURCE:
        from repro.dynamics.codegen import source_fingerprint as fp

        _SOURCE.append(fp(graph_sources()))
    return _SOURCE[0]


def model_fingerprint(robot) -> str:
    """sha256 of everything the generic recursions read from a model.

    The elementary joints (kind, axis, parent, placement, index ranges, mass, centre of
    mass, inertia), the gravity and the sizes.
    """
    c = compiled(robot)
    h = hashlib.sha256()
    h.update(json.dumps([c.nq, c.nv, c.n_base]).encode())
    h.update(np.asarray(c.gravity, dtype=float).tobytes())
    for e in c.elems:
        h.update(json.dumps([e.kind, e.axis_kind, e.parent, e.iq, e.iv, e.nv,
                             bool(e.R0_identity), list(e.ancestors)]).encode())
        for a in (e.axis if e.axis is not None else np.zeros(0), e.R0, e.p0, [e.mass],
                  e.lever, e.inertia):
            h.update(np.ascontiguousarray(np.asarray(a, dtype=float)).tobytes())
    return h.hexdigest()


def _cached(key_doc: dict[str, Any], make: Callable[[], JetFunction]) -> JetFunction:
    """One JetFunction per graph, backend and cache directory in a process."""
    from repro.dynamics.codegen import cache_dir

    doc = {**key_doc, "cache": str(cache_dir())}
    key = hashlib.sha256(json.dumps(doc, sort_keys=True, default=str).encode()).hexdigest()
    if key not in _LOADED:
        _LOADED[key] = make()
    return _LOADED[key]


def _concat(*jets):
    from repro.scalars.taylor import Jet

    return Jet(np.concatenate([np.asarray(j.coefficients) for j in jets], axis=-1))


def free_dynamics(robot, order: int, backend: str = "compiled",
                  chunk_instructions: int = CHUNK_INSTRUCTIONS) -> JetFunction:
    """[Γ_free ; D2] jets from (q, q̇, q̈) jets (inputs ``q``, ``v``, ``a``; nq == nv).

    Args:
        robot: ``RobotModel`` or ``pinocchio.Model`` with nq == nv (composite base).
        order: jet order n.
        backend: ``"compiled"`` or ``"vm"`` (:mod:`repro.dynamics.codegen`).
        chunk_instructions: largest SX operation count of one compiled block
            (:data:`repro.dynamics.jet_functions.CHUNK_INSTRUCTIONS`).
    """
    from repro.dynamics.rnea import split

    c = compiled(robot)
    if c.nq != c.nv:
        raise InputError("robot: the jet graphs need nq == nv (composite base)")
    na = c.nv - c.n_base

    def fn(j):
        g, w = split(robot, j[0], j[1], j[2])
        return _concat(g, w)

    desc = {"graph": "free-dynamics", "model": model_fingerprint(robot),
            "source": source_fingerprint()}
    return _cached({**desc, "order": order, "backend": backend, "chunk": chunk_instructions},
                   lambda: JetFunction("free dynamics", fn, [("q", c.nq), ("v", c.nv),
                                                             ("a", c.nv)],
                                       na + 6, order, desc, backend=backend,
                                       chunk_instructions=chunk_instructions))


def point_groups(robot, points) -> list[tuple[int, list[int], list[Any]]]:
    """The points grouped by the elementary joint carrying them.

    Returns:
        (joint, indices into :func:`repro.dynamics.kinematics.flat_points` of the points,
        the points) per joint, in order of first appearance.
    """
    from repro.dynamics.kinematics import _as_points, flat_points

    c = compiled(robot)
    flat = flat_points(points)
    groups: dict[int, tuple[list[int], list[Any]]] = {}
    for i, pt in enumerate(flat):
        (_, ej, _), = _as_points(c, [pt])
        if ej < 0:
            raise InputError("points: a contact point is attached to the world frame")
        groups.setdefault(ej, ([], []))
        groups[ej][0].append(i)
        groups[ej][1].append(pt)
    return [(ej, idx, pts) for ej, (idx, pts) in groups.items()]


def contact_term(robot, order: int, points: Sequence[Any], backend: str = "compiled",
                 chunk_instructions: int = CHUNK_INSTRUCTIONS) -> JetFunction:
    """Σ_p J_p(q)ᵀ F_p (actuated rows, n_act outputs) on jets.

    Inputs: jets of q (``q``) and of the world forces at the k points (``F``, 3 k
    entries: point-major, x y z).

    Args:
        robot: ``RobotModel`` or ``pinocchio.Model`` with nq == nv.
        order: jet order n.
        points: contact points (:class:`~repro.dynamics.ContactPoint` or
            ``(frame, point)``), all carried by one joint (see :func:`point_groups`).
        backend: ``"compiled"`` or ``"vm"``.
        chunk_instructions: largest SX operation count of one compiled block
            (:data:`repro.dynamics.jet_functions.CHUNK_INSTRUCTIONS`).
    """
    from repro.dynamics._backend import stack
    from repro.dynamics.kinematics import _as_points
    from repro.dynamics.torques import _gcf
    from repro.scalars.taylor import Jet

    c = compiled(robot)
    if c.nq != c.nv:
        raise InputError("robot: the jet graphs need nq == nv (composite base)")
    pts = list(points)
    norm = _as_points(c, pts)
    k = len(pts)
    nb = c.n_base

    def fn(j):
        F = j[1]
        Fj = Jet(np.asarray(F.coefficients).reshape(order + 1, k, 3))
        return stack(_gcf(c, j[0], pts, Fj)[nb:], j[0][..., 0])

    desc = {"graph": "contact-term", "model": model_fingerprint(robot),
            "points": [[int(e), [float(v) for v in p]] for _, e, p in norm],
            "source": source_fingerprint()}
    return _cached({**desc, "order": order, "backend": backend, "chunk": chunk_instructions},
                   lambda: JetFunction(f"contact term {k} points", fn,
                                       [("q", c.nq), ("F", 3 * k)], c.nv - nb, order, desc,
                                       backend=backend,
                                       chunk_instructions=chunk_instructions))


def configuration_map(robot, order: int, name: str, fn: Callable[[Any], Any], n_out: int,
                      description: dict[str, Any], backend: str = "compiled",
                      chunk_instructions: int = CHUNK_INSTRUCTIONS) -> JetFunction:
    """A function of q alone on jets (input ``q``), e.g. pose residuals.

    Args:
        robot: ``RobotModel`` or ``pinocchio.Model`` with nq == nv.
        order: jet order n.
        name: label of the graph.
        fn: q jet (nq,) -> jet (n_out,).
        n_out: number of outputs.
        description: JSON-able, what besides the model determines ``fn`` (targets, rows,
            pairs); the model fingerprint and the source fingerprint are added.
        backend: ``"compiled"`` or ``"vm"``.
        chunk_instructions: largest SX operation count of one compiled block
            (:data:`repro.dynamics.jet_functions.CHUNK_INSTRUCTIONS`).
    """
    c = compiled(robot)
    desc = {"graph": name, "model": model_fingerprint(robot), "fn": description,
            "source": source_fingerprint()}
    return _cached({**desc, "order": order, "backend": backend, "chunk": chunk_instructions},
                   lambda: JetFunction(name, lambda j: fn(j[0]), [("q", c.nq)], n_out, order,
                                       desc, backend=backend,
                                       chunk_instructions=chunk_instructions))


def distances(robot, order: int, pairs, backend: str = "compiled",
              chunk_instructions: int = CHUNK_INSTRUCTIONS) -> JetFunction:
    """Sphere-pair signed distances (:func:`repro.dynamics.collision.distances`) on jets."""
    from repro.dynamics.collision import distances as dist

    pairs = list(pairs)
    desc = {"pairs": [[p.frame_a, list(p.center_a), p.radius_a, p.frame_b, list(p.center_b),
                       p.radius_b] for p in pairs]}
    return configuration_map(robot, order, "sphere distances",
                             lambda q: dist(robot, q, pairs), len(pairs), desc, backend,
                             chunk_instructions)


def spline_chain(D: np.ndarray, a: np.ndarray) -> np.ndarray:
    """Jacobian blocks w.r.t. a window of B-spline control points.

    For outputs whose inputs are jets of q and its derivatives.

    Args:
        D: (N, n + 1, n_out, S nq): jets of the first derivatives (lag l) with respect to
            S jets of nq entries each (e.g. q, q̇, q̈: S = 3), input by input.
        a: (N, S, n + 1, d + 1): coefficient m of input jet s is Σ_c a[i, s, m, c] P_w[c]
            (entry by entry, the same map for every coordinate).

    Returns:
        (N, n + 1, n_out, d + 1, nq): ∂y_k/∂P_w[c, j] = Σ_{m <= k} Σ_s D[k - m][:, s j]
        a[s, m, c].
    """
    N, n1, no, snq = D.shape
    S = a.shape[1]
    nq = snq // S
    d1 = a.shape[-1]
    # one batched product with the block-Toeplitz map At[k, l] = a[k - l] (l <= k)
    At = np.zeros((N, n1, n1, S, d1))
    for k in range(n1):
        for lag in range(k + 1):
            At[:, k, lag] = a[:, :, k - lag]
    Dr = D.reshape(N, n1, no, S, nq).transpose(0, 2, 4, 1, 3).reshape(N, no * nq, n1 * S)
    Ar = At.reshape(N, n1, n1 * S, d1).transpose(0, 2, 1, 3).reshape(N, n1 * S, n1 * d1)
    out = np.matmul(Dr, Ar).reshape(N, no, nq, n1, d1).transpose(0, 3, 1, 4, 2)
    return np.ascontiguousarray(out)


def spline_inputs(T: np.ndarray, W: np.ndarray, order: int, kinds: int = 3
                  ) -> tuple[np.ndarray, np.ndarray]:
    """Jets of q (and q̇, q̈) on every interval from the interval Taylor maps.

    Args:
        T: (N, n + 3, d + 1) interval Taylor maps
            (:func:`repro.dynamics.paths.interval_taylor_maps`).
        W: (N, d + 1, nq) control-point windows.
        order: jet order n.
        kinds: 1 (q) or 3 (q, q̇, q̈).

    Returns:
        (X (N, kinds (n + 1) nq) in the input layout of :mod:`repro.dynamics.jet_functions`,
        a (N, kinds, n + 1, d + 1) its linear map from the window, for :func:`spline_chain`).
    """
    n1 = order + 1
    k = np.arange(n1, dtype=float)
    fac = [np.ones(n1), k + 1, (k + 1) * (k + 2)][:kinds]
    a = np.stack([f[None, :, None] * T[:, s:s + n1] for s, f in enumerate(fac)], axis=1)
    X = np.einsum("ismc,icj->ismj", a, W).reshape(W.shape[0], -1)
    return X, a


def window_hessian(a: np.ndarray, H: np.ndarray, per: int = 1) -> np.ndarray:
    """∇²_{P_w} of a function of jets x_s (s = 1..S) of nq entries each.

    Every jet is linear in the window entry by entry: x_{s, m, j} = Σ_c a[i, s, m, c]
    P_w[c, j].

    Args:
        a: (N, S, n + 1, d + 1) the jets' maps (:func:`spline_inputs`).
        H: (N, n + 1, S nq, S nq): H_σ, the Hessian blocks of the coefficient pairs
            (m, m'), m + m' = σ, with respect to the jets' entries (input by input)
            (:meth:`repro.dynamics.jet_functions.JetFunction.shifted_hessians`).
        per: consecutive instances summed into one output (e.g. the Chebyshev nodes of
            an interval); N must be a multiple.

    Returns:
        (N / per, (d + 1) nq, (d + 1) nq), index ``c nq + j``:
        Σ_{σ, s, s'} Σ_{m + m' = σ} a[s, m, c] a[s', m', c'] H_σ[(s, j), (s', j')] summed
        over each group of ``per`` instances — one batched matrix product over
        (instance, σ, s, s').
    """
    N, S, n1, d1 = a.shape
    nq = H.shape[-1] // S
    G = N // per
    coef = np.zeros((N, d1, d1, n1, S, S))
    for m in range(n1):
        for m2 in range(n1 - m):
            coef[:, :, :, m + m2] += np.einsum("isc,itd->icdst", a[:, :, m], a[:, :, m2])
    coef = coef.reshape(G, per, d1 * d1, n1 * S * S).transpose(0, 2, 1, 3).reshape(
        G, d1 * d1, per * n1 * S * S)
    Hs = H.reshape(N, n1, S, nq, S, nq).transpose(0, 1, 2, 4, 3, 5).reshape(
        G, per * n1 * S * S, nq * nq)
    out = np.matmul(coef, Hs)
    return out.reshape(G, d1, d1, nq, nq).transpose(0, 1, 3, 2, 4).reshape(G, d1 * nq, d1 * nq)


__all__ = ["configuration_map", "contact_term", "distances", "free_dynamics",
           "graph_sources", "model_fingerprint", "point_groups", "source_fingerprint",
           "spline_chain", "spline_inputs", "window_hessian"]
