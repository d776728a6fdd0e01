"""Eq. 8 over an interval: the certificates are sound (never certify a violating curve)."""

import casadi as ca
import numpy as np
import pytest

from repro.contact import (
    apply_map,
    certify_hull,
    certify_scalar,
    closed_form,
    closed_form_map,
    friction_polynomial,
    hull_margins,
    sampled_margin,
    scalar_margins,
)
from repro.errors import InputError
from repro.scalars.taylor import Jet


def _random_curves(rng, n, degree=4, dt=0.2):
    """Random force polynomials (n, 3, d + 1) in τ ∈ [0, dt], many near the cone boundary."""
    a = rng.normal(0, 1, (n, 3, degree + 1)) / dt ** np.arange(degree + 1)
    a[:, 2, 0] += rng.uniform(0.5, 3.0, n)
    a[:, :2] *= rng.uniform(0.05, 0.6, (n, 1, 1))
    return a * 100.0                                          # [N]


@pytest.mark.parametrize("mu", [0.3, 0.8])
def test_certificates_never_certify_a_violating_curve(mu):
    rng = np.random.default_rng(11)
    dt = 0.2
    a = _random_curves(rng, 1500, dt=dt)
    cm, nm = sampled_margin(a, mu, dt)
    fmin = 1.0
    truth = (cm >= 0) & (nm >= fmin)
    assert 0.2 < truth.mean() < 0.9                           # the test set is not trivial
    cert = {
        "hull": certify_hull(a, mu, dt, fmin=fmin),
        "hull_sub4": certify_hull(a, mu, dt, fmin=fmin, subdivisions=4),
        "inner8": certify_hull(a, mu, dt, cone="pyramid", facets=8, fmin=fmin),
        "scalar": certify_scalar(a, mu, dt, fmin=fmin),
        "scalar_sub4_elev2": certify_scalar(a, mu, dt, fmin=fmin, subdivisions=4, elevate=2),
    }
    for name, c in cert.items():
        assert not np.any(c & ~truth), name                   # soundness
        assert c.sum() > 0.3 * truth.sum(), name              # and not vacuous
    assert cert["hull_sub4"].sum() >= cert["hull"].sum()
    # the outer pyramid is NOT sound for the exact cone (it is a superset)
    outer = certify_hull(a, mu, dt, cone="pyramid", facets=4, inner=False, fmin=fmin)
    assert np.any(outer & ~truth)


def test_scalar_form_alone_admits_pulling_forces():
    a = np.zeros((3, 3))
    a[2] = [-100.0, 0.0, 0.0]                                  # F_n = -100 N: pulling
    a[0] = [10.0, 0.0, 0.0]
    g, fn = scalar_margins(a, 0.5, 0.1)
    assert g.min() > 0 and fn.max() < 0                        # g >= 0 alone would certify
    assert not certify_scalar(a, 0.5, 0.1)


def test_truncated_jet_square_is_not_sound_but_full_product_is():
    # F_t(τ) = 30 τ³/dt³ grows at the end; an order-2 truncation drops its square
    dt = 1.0
    a = np.zeros((3, 4))
    a[2, 0] = 40.0
    a[0, 3] = 60.0
    mu = 0.5
    g = friction_polynomial(a, mu)                             # degree 6, exact
    cm, _ = sampled_margin(a, mu, dt)
    assert cm < 0                                               # the curve leaves the cone
    trunc = g[:4]                                               # what order-3 jets keep
    from repro.bounds.bernstein import power_to_bernstein
    assert power_to_bernstein(trunc, dt).min() >= 0            # truncated: "certified"
    assert not certify_scalar(a, mu, dt)                       # full product: rejected
    tau = np.linspace(0, dt, 101)
    F = np.array([np.polynomial.polynomial.polyval(tau, a[k]) for k in range(3)])
    assert np.allclose(np.polynomial.polynomial.polyval(tau, g),
                       mu ** 2 * F[2] ** 2 - F[0] ** 2 - F[1] ** 2, rtol=1e-12, atol=1e-9)


def test_sampled_margin_refinement_finds_interior_minimum():
    # μF_n − |F_t| with F_t = 0, F_n = 1 + (τ − 0.3137)² : min at an off-grid τ
    t0 = 0.3137
    a = np.zeros((1, 3, 3))
    a[0, 2] = [1 + t0 ** 2, -2 * t0, 1.0]
    cm, nm = sampled_margin(a, 1.0, 1.0, samples=11)
    assert nm[0] == pytest.approx(1.0, abs=1e-12)
    assert cm[0] == pytest.approx(1.0, abs=1e-12)


def test_margins_on_jets_and_casadi_symbols():
    rng = np.random.default_rng(5)
    from tests.helpers.contact_fixtures import flexing
    cs = flexing(mu=0.5)
    K = closed_form_map(cs)
    J = Jet(np.concatenate([[[0, 40, 0, 0, 0, -569]], rng.normal(0, 20, (3, 6))]))
    FJ = apply_map(K, J)                                       # (n, 3) force jet
    cm, nm = hull_margins(FJ, 0.5, 0.1, squared=True)
    assert cm.shape == (len(cs), 4) and nm.shape == (len(cs), 4)
    # the end control points are the forces at τ = 0 and τ = dt
    F0 = closed_form(cs, J.coefficients[0])
    assert np.allclose(nm[:, 0], F0[:, 2]) and np.allclose(
        cm[:, 0], 0.25 * F0[:, 2] ** 2 - F0[:, 0] ** 2 - F0[:, 1] ** 2)
    # symbolic coefficients: same margins, linear in the coefficients for the pyramid
    x = ca.SX.sym("x", 3 * 3)
    sym = np.array([[x[3 * i + k] for k in range(3)] for i in range(3)], dtype=object)
    num = rng.normal(0, 1, (3, 3))
    cms, nms = hull_margins(sym, 0.5, 0.1, cone="pyramid", facets=4)
    f = ca.Function("m", [x], [ca.vertcat(*cms.ravel().tolist(), *nms.ravel().tolist())])
    val = np.array(f(num.ravel()).full()).ravel()
    cmn, nmn = hull_margins(num, 0.5, 0.1, cone="pyramid", facets=4)
    assert np.allclose(val, np.concatenate([cmn.ravel(), nmn.ravel()]), rtol=1e-12)
    jac = ca.Function("dm", [x], [ca.jacobian(ca.vertcat(*cms.ravel().tolist()), x)])
    assert np.allclose(jac(num.ravel()).full(), jac(2 * num.ravel()).full())   # linear
    gs, _ = scalar_margins(sym, 0.5, 0.1)
    assert gs.shape == (5,)
    with pytest.raises(InputError):
        hull_margins(sym, 0.5, 0.1)                            # sqrt of symbols: use squared


def test_bad_inputs_raise():
    with pytest.raises(InputError):
        certify_hull(np.zeros((2, 4)), 0.5, 0.1)
    with pytest.raises(InputError):
        certify_hull(np.full((3, 4), np.nan), 0.5, 0.1)
    with pytest.raises(InputError):
        certify_hull(np.zeros((3, 4)), -0.5, 0.1)
    with pytest.raises(InputError):
        certify_hull(np.zeros((3, 4)), 0.5, 0.1, cone="ball")
    with pytest.raises(InputError):
        sampled_margin(np.zeros((3, 4)), 0.5)
