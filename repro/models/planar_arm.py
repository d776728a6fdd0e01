"""A planar n-link arm under gravity: inverse dynamics written with ``repro.scalars.taylor``.

A small test model for the continuous-constraint experiments (the full
dynamics of the suite live in :mod:`repro.dynamics`).  Revolute joints about
the z axis, links of length l_i [m] along the local x axis, centre of mass at
c_i [m] on that axis, mass m_i [kg], inertia I_i [kg·m²] about the z axis at
the centre of mass; gravity g [m/s²] along -y of the base frame; zero angles
put every link along +x.

The recursive Newton-Euler algorithm is specialised to the plane (absolute
angles θ_i = Σ_{j<=i} q_j): only ``+ - *``, ``sin``, ``cos`` and ``stack``
are used, so the same code runs on floats, arrays, Taylor jets (numeric,
CasADi) and interval jets.  Validated against Pinocchio's RNEA in
``tests/models/test_planar_arm.py`` (:meth:`PlanarArm.to_pinocchio` builds the same arm).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from repro.errors import InputError
from repro.scalars import taylor as tl
from repro.units import GRAVITY

__all__ = ["PlanarArm", "two_link", "three_link"]


@dataclass(frozen=True)
class PlanarArm:
    """Planar serial arm (uniform-rod defaults in :func:`two_link`, :func:`three_link`).

    Attributes:
        lengths: link lengths l_i [m].
        masses: link masses m_i [kg].
        coms: centre-of-mass offsets c_i along each link [m].
        inertias: inertia about z at the centre of mass I_i [kg·m²].
        gravity: gravitational acceleration g [m/s²] (along -y).
    """

    lengths: tuple[float, ...]
    masses: tuple[float, ...]
    coms: tuple[float, ...]
    inertias: tuple[float, ...]
    gravity: float = GRAVITY

    def __post_init__(self):
        n = len(self.lengths)
        if n < 1:
            raise InputError("lengths must list at least one link")
        for name in ("masses", "coms", "inertias"):
            if len(getattr(self, name)) != n:
                raise InputError(f"{name} must have {n} entries like lengths")
        if any(m <= 0 for m in self.masses) or any(i < 0 for i in self.inertias):
            raise InputError("masses must be > 0 [kg] and inertias >= 0 [kg·m²]")

    @property
    def n_joints(self) -> int:
        """Number of joints (= links)."""
        return len(self.lengths)

    def inverse_dynamics(self, q, qd, qdd):
        """Joint torques τ [N·m] from q [rad], qd [rad/s] and qdd [rad/s²] (RNEA in the plane).

        Args:
            q: positions [rad], an array or jets with the joints on the last axis
                (shape ``(..., n_joints)``).
            qd: velocities [rad/s], same layout.
            qdd: accelerations [rad/s²], same layout.

        Returns:
            τ with the shape of ``q`` (joints on the last axis) [N·m].
        """
        n = self.n_joints
        qs = [q[..., i] for i in range(n)]
        vs = [qd[..., i] for i in range(n)]
        accs = [qdd[..., i] for i in range(n)]
        # forward pass: absolute angle, angular velocity/acceleration, link kinematics
        theta, omega, alpha = 0.0, 0.0, 0.0
        ax, ay = 0.0, self.gravity          # base acceleration (gravity trick: +g along y)
        links = []
        for i in range(n):
            theta = theta + qs[i]
            omega = omega + vs[i]
            alpha = alpha + accs[i]
            cth, sth = tl.cos(theta), tl.sin(theta)
            w2 = omega * omega
            c, ln = self.coms[i], self.lengths[i]
            # a_com = a_joint + alpha x r_c - omega^2 r_c, r_c = c (cos, sin)
            acx = ax - alpha * (c * sth) - w2 * (c * cth)
            acy = ay + alpha * (c * cth) - w2 * (c * sth)
            links.append((cth, sth, alpha, acx, acy))
            ax = ax - alpha * (ln * sth) - w2 * (ln * cth)
            ay = ay + alpha * (ln * cth) - w2 * (ln * sth)
        # backward pass: force f_i on link i from link i-1, moment n_i about joint i
        fx, fy, mz = 0.0, 0.0, 0.0
        taus = [None] * n
        for i in reversed(range(n)):
            cth, sth, alpha, acx, acy = links[i]
            m, c, ln = self.masses[i], self.coms[i], self.lengths[i]
            fix, fiy = m * acx, m * acy
            # moment about joint i: I alpha + r_c x (m a_c) + r_l x f_{i+1} + n_{i+1}
            mz = (self.inertias[i] * alpha + c * (cth * fiy - sth * fix)
                  + ln * (cth * fy - sth * fx) + mz)
            fx, fy = fix + fx, fiy + fy
            taus[i] = mz
        return tl.stack(taus, axis=-1)

    def to_pinocchio(self):
        """The same arm as a ``pinocchio.Model`` (revolute z joints, gravity -y)."""
        import pinocchio as pin

        model = pin.Model()
        model.gravity.linear = np.array([0.0, -self.gravity, 0.0])
        parent = 0
        placement = pin.SE3.Identity()
        for i in range(self.n_joints):
            jid = model.addJoint(parent, pin.JointModelRZ(), placement, f"joint{i + 1}")
            inertia_c = np.diag([0.0, self.inertias[i], self.inertias[i]])
            model.appendBodyToJoint(jid, pin.Inertia(self.masses[i],
                                                     np.array([self.coms[i], 0.0, 0.0]),
                                                     inertia_c), pin.SE3.Identity())
            parent = jid
            placement = pin.SE3(np.eye(3), np.array([self.lengths[i], 0.0, 0.0]))
        return model


def _rods(lengths, masses) -> PlanarArm:
    return PlanarArm(lengths=tuple(lengths), masses=tuple(masses),
                     coms=tuple(0.5 * x for x in lengths),
                     inertias=tuple(m * x * x / 12.0 for m, x in zip(masses, lengths, strict=True)))


def two_link() -> PlanarArm:
    """Two uniform rods: l = (0.5, 0.4) m, m = (2.0, 1.5) kg."""
    return _rods((0.5, 0.4), (2.0, 1.5))


def three_link() -> PlanarArm:
    """Three uniform rods: l = (0.5, 0.4, 0.3) m, m = (2.0, 1.5, 1.0) kg."""
    return _rods((0.5, 0.4, 0.3), (2.0, 1.5, 1.0))
