"""The closed form of Eq. 9 in the sagittal plane (the 2D case studies), with a 3×3 Ω.

Sign convention: the plane is world (x, z); the out-of-plane axis is world y.
A planar contact is a point ``(x, z)`` [m] with a frame whose columns are the
tangent ``t`` and the normal ``n`` (2D, in (x, z) coordinates); forces are
``F = (F_t, F_n)`` [N], ``F_n > 0`` pushing.  The planar wrench is
``D2 = [My, Fx, Fz]`` ([N·m], [N]): the y moment about the world origin, with
the same right-hand rule as in 3D, ``My = Σ (z f_x − x f_z)`` (the y component
of ``r × f``), so that a 3D stance symmetric about the plane y = 0 with
``Mx = Mz = Fy = 0`` gives the same forces as its planar section.  Balance:
``Σ_i G_i F_i + D2 = 0`` with ``G_i = [r_i ×_y A_i; A_i]`` (3×2).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import scipy.linalg

from repro.contact.closed_form import PIVOT_TOL
from repro.errors import DegenerateContactError, InputError


@dataclass
class Contact2D:
    """A planar point contact.

    Attributes:
        position: (2,) = (x, z) [m].
        rotation: (2, 2) columns t, n in (x, z) coordinates; ``n`` into the robot.
        mu, beta, alpha: as in :class:`repro.contact.Contact` [-].
        name: optional label.
    """

    position: np.ndarray
    rotation: np.ndarray
    mu: float
    beta: float = 1.0
    alpha: float = 1.0
    name: str = ""

    def __post_init__(self) -> None:
        self.position = np.array(self.position, dtype=float)
        self.rotation = np.array(self.rotation, dtype=float)
        if self.position.shape != (2,) or not np.all(np.isfinite(self.position)):
            raise InputError(f"Contact2D.position must be a finite (2,) = (x, z), "
                             f"got {self.position!r}")
        R = self.rotation
        if R.shape != (2, 2) or not np.all(np.isfinite(R)) \
                or np.abs(R.T @ R - np.eye(2)).max() > 1e-8:
            raise InputError("Contact2D.rotation must be an orthonormal (2, 2) (columns t, n)")
        for nm in ("mu", "beta", "alpha"):
            v = float(getattr(self, nm))
            if not np.isfinite(v) or v < 0:
                raise InputError(f"Contact2D.{nm} must be finite and >= 0, got {v}")
            setattr(self, nm, v)
        if self.beta == 0 or self.alpha == 0:
            raise DegenerateContactError("Contact2D: beta and alpha must be > 0 "
                                         "(a zero weight leaves the forces undetermined)")

    @classmethod
    def from_normal(cls, position, normal, mu: float, beta: float = 1.0, alpha: float = 1.0,
                    name: str = "") -> Contact2D:
        """Contact at ``position`` (x, z) [m] with normal ``normal`` (x, z).

        The tangent is ``t = (n_z, −n_x)`` (for a floor, n = (0, 1) gives
        t = (1, 0) = +x).
        """
        n = np.asarray(normal, dtype=float)
        if n.shape != (2,) or not np.all(np.isfinite(n)) or np.linalg.norm(n) == 0:
            raise InputError(f"normal must be a finite non-zero (x, z) vector, got {normal!r}")
        n = n / np.linalg.norm(n)
        return cls(position, np.column_stack([[n[1], -n[0]], n]), mu, beta, alpha, name)


def _arrays(contacts: Sequence[Contact2D]):
    cs = list(contacts) if not isinstance(contacts, Contact2D) else [contacts]
    if not cs or not all(isinstance(c, Contact2D) for c in cs):
        raise InputError("contacts must be a non-empty sequence of Contact2D")
    pos = np.array([c.position for c in cs])
    rot = np.array([c.rotation for c in cs])
    w = np.array([[c.beta * c.alpha, c.beta] for c in cs])
    mu = np.array([c.mu for c in cs])
    return pos, rot, mu, w


def _blocks(pos: np.ndarray, rot: np.ndarray) -> np.ndarray:
    """G_i (n, 3, 2): rows My, Fx, Fz of the local force components (t, n)."""
    x, z = pos[:, 0], pos[:, 1]
    my = z[:, None] * rot[:, 0, :] - x[:, None] * rot[:, 1, :]
    return np.concatenate([my[:, None, :], rot], axis=1)


def grasp_matrix_2d(contacts: Sequence[Contact2D]) -> np.ndarray:
    """Planar grasp matrix (3, 2n): ``G @ F.ravel()`` = [My, Fx, Fz] of local forces (n, 2)."""
    pos, rot, _, _ = _arrays(contacts)
    return np.concatenate(list(_blocks(pos, rot)), axis=1)


def _check_wrench2(wrench) -> np.ndarray:
    w = np.asarray(wrench, dtype=float)
    if w.shape != (3,) or not np.all(np.isfinite(w)):
        raise InputError(f"wrench must be a finite (3,) = [My, Fx, Fz], got {wrench!r}")
    return w


def _solve_map(contacts):
    pos, rot, _, w = _arrays(contacts)
    c = pos.mean(0)
    G = _blocks(pos - c, rot)
    om = np.einsum("nak,nk,nbk->ab", G, 1.0 / w, G)
    d = np.diag(om).copy()
    p = pos - c
    rank = np.linalg.matrix_rank(p, tol=1e-9 * max(1.0, np.abs(pos).max())) if len(p) > 1 else 0
    reason = ("a single contact point: no moment about it can be produced, Ω (3×3) is singular"
              if rank == 0 else "Ω (3×3) is numerically singular for these contacts")
    try:
        cf = scipy.linalg.cho_factor(om, lower=True)
    except np.linalg.LinAlgError:
        raise DegenerateContactError(reason) from None
    if np.any(np.diag(cf[0]) ** 2 <= PIVOT_TOL * np.maximum(d, np.finfo(float).tiny)):
        raise DegenerateContactError(reason)
    T = np.eye(3)
    # My about c = My - (c_z Fx - c_x Fz)
    T[0, 1], T[0, 2] = -c[1], c[0]
    lam = scipy.linalg.cho_solve(cf, T)
    K = -np.einsum("nak,ab->nkb", G, lam) / w[:, :, None]
    return K.reshape(-1, 3)


def closed_form_map_2d(contacts: Sequence[Contact2D]) -> np.ndarray:
    """Constant map K (2n, 3) with forces ``(K @ D2).reshape(n, 2)`` (t, n) [N]."""
    return _solve_map(contacts)


def closed_form_2d(contacts: Sequence[Contact2D], wrench) -> np.ndarray:
    """Planar closed form of Eq. 9: local forces (n, 2) = (F_t, F_n) [N].

    A planar stance needs two distinct contact points (Ω is 3×3): one
    point cannot produce a moment about itself.
    """
    return (_solve_map(contacts) @ _check_wrench2(wrench)).reshape(-1, 2)


def wrench_of_forces_2d(contacts: Sequence[Contact2D], forces) -> np.ndarray:
    """[My, Fx, Fz] of local forces (n, 2) [N]."""
    pos, rot, _, _ = _arrays(contacts)
    F = np.asarray(forces, dtype=float)
    if F.shape != (len(pos), 2):
        raise InputError(f"forces must have shape ({len(pos)}, 2), got {F.shape}")
    return np.einsum("nak,nk->a", _blocks(pos, rot), F)


def planar_to_3d(contact: Contact2D, y: float = 0.0):
    """The 3D :class:`repro.contact.Contact` of a planar one at lateral offset ``y`` [m].

    Local axes: ``t1 = (t_x, 0, t_z)``, ``t2 = n × t1`` (= ∓y), ``n = (n_x, 0, n_z)``.
    """
    from repro.contact.contact import Contact
    t = np.array([contact.rotation[0, 0], 0.0, contact.rotation[1, 0]])
    n = np.array([contact.rotation[0, 1], 0.0, contact.rotation[1, 1]])
    R = np.column_stack([t, np.cross(n, t), n])
    return Contact([contact.position[0], y, contact.position[1]], R, contact.mu,
                   contact.beta, contact.alpha, contact.name)


def solve_qp_2d(contacts: Sequence[Contact2D], wrench, solver: str = "quadprog",
                fmin: float = 0.0, **options):
    """Eq. 9's cost with the planar Coulomb cone ``|F_t| ≤ μ F_n`` (exact: it is linear in 2D).

    Args:
        contacts: planar stance.
        wrench: [My, Fx, Fz] [N·m, N].
        solver: a qpsolvers backend.
        fmin: lower bound on F_n [N].
        **options: solver settings.

    Returns:
        :class:`repro.contact.ContactSolution` with forces (n, 2) = (F_t, F_n) [N].

    Raises:
        InfeasibleContactError: no admissible force balances the wrench (status attached).
    """
    import time

    import qpsolvers

    from repro.contact.qp import DEFAULT_OPTIONS, _check_solver
    from repro.contact.solution import ContactSolution
    from repro.errors import InfeasibleContactError

    t0 = time.perf_counter()
    _check_solver(solver)
    if solver not in qpsolvers.available_solvers:
        raise InputError(f"solve_qp_2d needs a qpsolvers backend, got {solver!r}")
    pos, rot, mu, w = _arrays(contacts)
    d2 = _check_wrench2(wrench)
    n = len(pos)
    c = pos.mean(0)
    L = float(max(np.sqrt(((pos - c) ** 2).sum(1).mean()), 1e-3))
    G = _blocks(pos - c, rot)
    G[:, 0, :] /= L
    A = np.concatenate(list(G), axis=1)
    rhs = -np.array([(d2[0] - (c[1] * d2[1] - c[0] * d2[2])) / L, d2[1], d2[2]])
    s = float(max(np.linalg.norm(rhs), 1e-9))
    P = np.diag(w.ravel() / w.mean())
    Gin = np.zeros((3 * n, 2 * n))
    h = np.zeros(3 * n)
    for i in range(n):
        Gin[3 * i:3 * i + 3, 2 * i:2 * i + 2] = [[1.0, -mu[i]], [-1.0, -mu[i]], [0.0, -1.0]]
        h[3 * i + 2] = -fmin / s
    build = time.perf_counter() - t0
    t1 = time.perf_counter()
    sol = qpsolvers.solve_qp(P, np.zeros(2 * n), Gin, h, A, rhs / s, solver=solver,
                             **{**DEFAULT_OPTIONS.get(solver, {}), **options})
    solve = time.perf_counter() - t1
    if sol is None or not np.all(np.isfinite(sol)):
        raise InfeasibleContactError(f"{solver}: no planar force inside the cones balances "
                                     f"D2={d2}", "not found")
    F = (sol * s).reshape(n, 2)
    res = np.einsum("nak,nk->a", _blocks(pos - c, rot), F) - rhs * np.array([L, 1, 1])
    return ContactSolution(
        forces=F, found=True, status="solved", objective=0.5 * float(np.sum(w * F ** 2)),
        newton_euler_residual=float(np.linalg.norm(res)),
        cone_violation=float(max(0.0, np.max(np.abs(F[:, 0]) - mu * F[:, 1]))),
        unilaterality_violation=float(max(0.0, np.max(fmin - F[:, 1]))),
        build_time=build, solve_time=solve, solver=solver)
