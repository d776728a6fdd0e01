"""Planar arm inverse dynamics (repro.models.planar_arm) against Pinocchio and jets."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from repro.errors import InputError
from repro.models.planar_arm import PlanarArm, three_link, two_link
from repro.scalars import taylor as tl


@pytest.mark.parametrize("make", [two_link, three_link])
def test_rnea_matches_pinocchio(make):
    arm = make()
    model = arm.to_pinocchio()
    data = model.createData()
    rng = np.random.default_rng(4)
    q, v, a = rng.normal(size=(3, 50, arm.n_joints)) * np.array([2.0, 3.0, 10.0])[:, None, None]
    tau = arm.inverse_dynamics(q, v, a)
    ref = np.stack([pin.rnea(model, data, q[i], v[i], a[i]) for i in range(50)])
    assert np.abs(tau - ref).max() < 1e-12 * max(1.0, np.abs(ref).max())
    assert tau.shape == (50, arm.n_joints)


def test_gravity_of_horizontal_chain():
    arm = two_link()
    tau = arm.inverse_dynamics(np.zeros(2), np.zeros(2), np.zeros(2))
    g = arm.gravity
    m1, m2 = arm.masses
    l1, _ = arm.lengths
    c1, c2 = arm.coms
    assert tau[1] == pytest.approx(m2 * g * c2, rel=1e-14)
    assert tau[0] == pytest.approx(m1 * g * c1 + m2 * g * (l1 + c2), rel=1e-14)


def test_jets_match_finite_differences():
    arm = three_link()
    t0 = np.array([0.2, 0.9])
    order = 3

    def traj(t):
        return tl.stack([0.5 * tl.sin(2.0 * t), tl.cos(3.0 * t) - 0.2, 0.3 * t * t], axis=-1)

    def dtraj(t):
        return tl.stack([1.0 * tl.cos(2.0 * t), -3.0 * tl.sin(3.0 * t), 0.6 * t], axis=-1)

    def ddtraj(t):
        return tl.stack([-2.0 * tl.sin(2.0 * t), -9.0 * tl.cos(3.0 * t), 0.6 + 0.0 * t], axis=-1)

    t = tl.Jet.variable(t0, order)
    tau = arm.inverse_dynamics(traj(t), dtraj(t), ddtraj(t)).coefficients

    def num(s):
        return arm.inverse_dynamics(traj(s), dtraj(s), ddtraj(s))

    assert np.allclose(tau[0], num(t0), atol=1e-13)
    h = 1e-4
    d1 = (num(t0 + h) - num(t0 - h)) / (2 * h)           # O(h^2) ~ 1e-8 truncation
    assert np.allclose(tau[1], d1, rtol=1e-6, atol=1e-6)
    h = 1e-3
    d2 = (num(t0 + h) - 2 * num(t0) + num(t0 - h)) / h**2
    assert np.allclose(2 * tau[2], d2, rtol=1e-4, atol=1e-3)


def test_bad_arm_raises():
    with pytest.raises(InputError):
        PlanarArm(lengths=(1.0,), masses=(1.0, 2.0), coms=(0.5,), inertias=(0.1,))
    with pytest.raises(InputError):
        PlanarArm(lengths=(1.0,), masses=(-1.0,), coms=(0.5,), inertias=(0.1,))
