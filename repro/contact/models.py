"""Contact models: the dimension of a contact lives here, not in the transcription.

One motion transcription (:mod:`repro.motion`) serves planar, spatial and fixed-base
robots; what differs between them is carried by a :class:`ContactModel` chosen by the
robot's base (Crocoddyl's pattern: the contact model carries the dimension):

=========== ================== ============ ====================== ===================
model       wrench subspace    force / pt   cone rows per point    pose rows
=========== ================== ============ ====================== ===================
``planar``  (My, Fx, Fz)       (F_t, F_n)   μF_n ∓ F_t >= 0 (the   flat: x, z, θ_y;
                                            exact planar cone),    point: x, z
                                            F_n >= fmin
``spatial`` (Mx, My, Mz,       (F_t1, F_t2, inscribed 4-facet      flat: x, y, z and
            Fx, Fy, Fz)        F_n)         pyramid (sound for the the rotation error;
                                            exact cone), F_n >=    point: x, y, z
                                            fmin
``fixed``   none               none         none                   none
=========== ================== ============ ====================== ===================

D2 = [Mx, My, Mz, Fx, Fy, Fz] [N·m, N] is the free-dynamics wrench (world frame, moments
about the world origin, the sign of Eq. 9: Σ_i [P̂_i A_i; A_i] F_i + D2 = 0).  A model
keeps the rows ``wrench_rows`` of it (the planar robot moves in the x-z plane: its
out-of-plane rows vanish identically), solves the paper's closed form (Eqs. 9-15) on that
subspace — the 3 × 3 Ω of :mod:`repro.contact.planar` or the 6 × 6 Ω of
:mod:`repro.contact.closed_form` — and maps the result back to world forces at the
contact points, ``F_world = K_world · D2`` (3 per point, zero out of the plane).

The pose rows select components of the generic minimal-coordinate residual of
:func:`repro.contact.pose.pose_residuals` (placement: position error [m] then the
orientation error [-] = sin of the rotation angle times its axis; point: position error
[m]): for a planar robot the rows that vary in its plane.  Their tolerance is the drift
tolerance ε for positions and ε / L for orientation rows (L the largest distance of a
contact point from the frame origin, so a corner moves by at most ~ε).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from repro.contact.closed_form import closed_form_map
from repro.contact.cones import pyramid_facets
from repro.contact.contact import Contact, grasp_matrix
from repro.contact.planar import Contact2D, closed_form_map_2d, grasp_matrix_2d
from repro.errors import InputError, NotFoundError, ScenarioError


@dataclass(frozen=True)
class StanceMap:
    """The closed form of one stance (Eqs. 9-15) in a contact model's wrench subspace.

    Attributes:
        K_local: (c k, n_w) local force components (per point, ``components`` order) from
            the reduced wrench D2[wrench_rows] [N per unit of D2].
        K_world: (3 k, 6) world forces at the k points from the full D2 [N per unit].
        rotations: (k, 3, 3) contact frames in the world (columns t1, t2, n; planar:
            t, n × t, n with t, n in the x-z plane, so the planar tangent is column 0).
        W: (n_w, c k) reduced wrench (moments about the world origin) of local forces at
            the targets: W · F + D2[wrench_rows] = 0 is Eq. 9's balance and W K_local = −I.
        contacts: the stance as :class:`repro.contact.Contact` / ``Contact2D`` objects.
    """

    K_local: np.ndarray
    K_world: np.ndarray
    rotations: np.ndarray
    W: np.ndarray
    contacts: tuple


class ContactModel:
    """Base class: the dimension-dependent part of a multi-contact motion.

    Attributes:
        name: ``"planar"``, ``"spatial"`` or ``"fixed"``.
        wrench_rows: indices of D2 = [Mx, My, Mz, Fx, Fy, Fz] the model keeps.
        components: names of the local force components of one contact point.
        component_columns: the columns of a contact frame (t1, t2, n) that are the
            directions of those components in the world.
        cone: one line saying which cone the rows impose.
    """

    name: str = ""
    wrench_rows: tuple[int, ...] = ()
    components: tuple[str, ...] = ()
    component_columns: tuple[int, ...] = ()
    cone: str = ""

    @property
    def n_wrench(self) -> int:
        """Size of the reduced wrench."""
        return len(self.wrench_rows)

    @property
    def n_components(self) -> int:
        """Force components per contact point."""
        return len(self.components)

    def stance(self, targets: np.ndarray, normal: Sequence[np.ndarray], mu: float,
               beta: Sequence[float], alpha: Sequence[float],
               names: Sequence[str]) -> StanceMap:  # pragma: no cover - abstract
        """The closed form of a stance (Eqs. 9-15) in the model's wrench subspace.

        Args:
            targets: (k, 3) world positions of the k contact points [m].
            normal: (k, 3) unit world normals (into the robot).
            mu: friction coefficient [-].
            beta: Eq. 9 weight β per point.
            alpha: Eq. 9 tangential weight α per point.
            names: a label per point.
        """
        raise NotImplementedError

    def cone_rows(self, K_local: np.ndarray, mu: float, fmin: float
                  ) -> tuple[np.ndarray, np.ndarray]:  # pragma: no cover - abstract
        """Cone rows of a stance on the reduced wrench.

        Returns rows A (r, n_w) and lower bounds lb (r,) with A · D2_red >= lb ⇔ every
        point's force F = K_local · D2_red is in the model's cone and F_n >= fmin [N];
        per point: the cone facets, then F_n.
        """
        raise NotImplementedError

    def cone_rows_on_forces(self, k: int, mu: float, fmin: float
                            ) -> tuple[np.ndarray, np.ndarray]:
        """The cone rows on the local forces (c k,) themselves (forces as variables).

        Returns A (r, c k) and lb (r,).
        """
        return self.cone_rows(np.eye(self.n_components * k), mu, fmin)

    def pose_rows(self, kind: str) -> tuple[int, ...]:  # pragma: no cover - abstract
        """Rows of the generic pose residual (6 for ``placement``, 3 for ``point``) kept."""
        raise NotImplementedError

    def pose_scales(self, kind: str, length: float) -> np.ndarray:
        """Tolerance multiplier of each kept pose row.

        1 for position rows [m], 1 / L for orientation rows [-], L = ``length`` [m].
        """
        rows = self.pose_rows(kind)
        return np.array([1.0 if (kind == "point" or r < 3) else 1.0 / length for r in rows])


class PlanarContacts(ContactModel):
    """Sagittal-plane contacts of a planar robot (base x, z, pitch)."""

    name = "planar"
    wrench_rows = (1, 3, 5)
    components = ("t", "n")
    component_columns = (0, 2)
    cone = "exact planar Coulomb cone μF_n ∓ F_t >= 0"

    def stance(self, targets, normal, mu, beta, alpha, names) -> StanceMap:
        """See :meth:`ContactModel.stance`."""
        targets = np.atleast_2d(np.asarray(targets, dtype=float))
        k = targets.shape[0]
        cs, rots = [], []
        for j in range(k):
            n3 = np.asarray(normal[j], dtype=float)
            if abs(n3[1]) > 1e-12:
                raise ScenarioError(f"{names[j]}: a planar contact's normal has no y "
                                    f"component, got {n3.tolist()}")
            if abs(targets[j, 1]) > 1e-9:
                raise ScenarioError(f"{names[j]}: a planar contact lies in the x-z plane "
                                    f"(y = 0), got y = {targets[j, 1]}")
            c = Contact2D.from_normal(targets[j, [0, 2]], n3[[0, 2]], mu, beta[j], alpha[j],
                                      names[j])
            cs.append(c)
            t = np.array([c.rotation[0, 0], 0.0, c.rotation[1, 0]])
            nn = np.array([c.rotation[0, 1], 0.0, c.rotation[1, 1]])
            rots.append(np.column_stack([t, np.cross(nn, t), nn]))
        K = closed_form_map_2d(cs)  # (2k, 3) on [My, Fx, Fz]
        R = np.stack(rots)
        Kw = np.zeros((3 * k, 6))
        for j in range(k):
            # world force = t F_t + n F_n (t, n in the x-z plane)
            Kw[3 * j:3 * j + 3][:, list(self.wrench_rows)] = (
                R[j][:, [0, 2]] @ K[2 * j:2 * j + 2])
        return StanceMap(K, Kw, R, grasp_matrix_2d(cs), tuple(cs))

    def cone_rows(self, K_local, mu, fmin):
        """See :meth:`ContactModel.cone_rows`."""
        K = np.asarray(K_local, dtype=float)
        if K.ndim != 2 or K.shape[0] % 2:
            raise InputError(f"K_local: expected (2k, n), got {K.shape}")
        A, lb = [], []
        for j in range(K.shape[0] // 2):
            ft, fn = K[2 * j], K[2 * j + 1]
            A += [mu * fn - ft, mu * fn + ft, fn]
            lb += [0.0, 0.0, float(fmin)]
        return np.array(A), np.array(lb)

    def pose_rows(self, kind):
        """See :meth:`ContactModel.pose_rows`."""
        return (0, 2, 4) if kind == "placement" else (0, 2)


class SpatialContacts(ContactModel):
    """3D contacts of a spatial robot (composite free-floating base).

    Args:
        facets: facets of the inscribed friction pyramid of the NLP rows (4: sound for
            the exact cone; the verification checks the exact cone).
    """

    name = "spatial"
    wrench_rows = (0, 1, 2, 3, 4, 5)
    components = ("t1", "t2", "n")
    component_columns = (0, 1, 2)

    def __init__(self, facets: int = 4):
        self.facets = int(facets)
        self.cone = f"inscribed {self.facets}-facet pyramid (inside the exact Coulomb cone)"

    def stance(self, targets, normal, mu, beta, alpha, names) -> StanceMap:
        """See :meth:`ContactModel.stance`."""
        targets = np.atleast_2d(np.asarray(targets, dtype=float))
        cs = tuple(Contact.from_normal(targets[j], normal[j], mu, beta[j], alpha[j],
                                       name=names[j]) for j in range(targets.shape[0]))
        K = closed_form_map(cs)  # (3k, 6)
        R = np.stack([c.rotation for c in cs])
        Kw = np.einsum("nab,nbk->nak", R, K.reshape(len(cs), 3, 6)).reshape(-1, 6)
        return StanceMap(K, Kw, R, grasp_matrix(cs), cs)

    def cone_rows(self, K_local, mu, fmin):
        """See :meth:`ContactModel.cone_rows`."""
        K = np.asarray(K_local, dtype=float)
        if K.ndim != 2 or K.shape[0] % 3:
            raise InputError(f"K_local: expected (3k, n), got {K.shape}")
        nrm, c = pyramid_facets(self.facets, inner=True)
        A, lb = [], []
        for j in range(K.shape[0] // 3):
            t1, t2, fn = K[3 * j], K[3 * j + 1], K[3 * j + 2]
            for f in range(len(nrm)):
                A.append(c * mu * fn - (nrm[f, 0] * t1 + nrm[f, 1] * t2))
                lb.append(0.0)
            A.append(fn)
            lb.append(float(fmin))
        return np.array(A), np.array(lb)

    def pose_rows(self, kind):
        """See :meth:`ContactModel.pose_rows`."""
        return (0, 1, 2, 3, 4, 5) if kind == "placement" else (0, 1, 2)


class FixedBase(ContactModel):
    """A robot bolted to the world: no base wrench, no contact forces."""

    name = "fixed"
    cone = "none"

    def stance(self, targets, normal, mu, beta, alpha, names) -> StanceMap:
        """See :meth:`ContactModel.stance`."""
        raise ScenarioError("contacts: a fixed-base robot has no floating base whose "
                            "balance contact forces would keep")

    def cone_rows(self, K_local, mu, fmin):
        """See :meth:`ContactModel.cone_rows`."""
        return np.zeros((0, 0)), np.zeros(0)

    def pose_rows(self, kind):
        """See :meth:`ContactModel.pose_rows`."""
        return ()


#: Contact model of each robot base kind (``RobotModel.base``).
MODELS: dict[str, type[ContactModel]] = {"planar": PlanarContacts, "spatial": SpatialContacts,
                                        "fixed": FixedBase}


def for_base(base: str) -> ContactModel:
    """The contact model of a robot base kind.

    Raises:
        NotFoundError: an unknown base kind (lists the known ones).
    """
    if base not in MODELS:
        raise NotFoundError("robot base kind", base, MODELS)
    return MODELS[base]()


__all__ = ["MODELS", "ContactModel", "FixedBase", "PlanarContacts", "SpatialContacts",
           "StanceMap", "for_base"]
