"""Each discrepancy of paper_results/contact_forces/errata.md, shown numerically.

The paper's Eqs. 10-15 are implemented here literally (as printed) and
compared with Eq. 9 solved independently (scipy's KKT solve) and with the
corrected closed form.
"""

import numpy as np
import scipy.linalg
import scipy.optimize

from repro.contact import (
    closed_form,
    grasp_matrix,
    in_cone,
    newton_euler_residual,
    solve_qp,
    solve_socp,
    stance_arrays,
)
from repro.contact.cones import printed_eq8
from repro.contact.contact import skew
from tests.helpers.contact_fixtures import double_support, flexing, static_wrench


def _blocks(cs):
    pos, rot, _, w = stance_arrays(cs)
    return pos, rot, w


def _gamma(w):
    return 1.0 / w      # γ_i: 1/(β α) tangential, 1/β normal (local frame)


def _printed_chain(cs, d2, literal_row=False):
    """Eqs. 12-15 as printed: Ω λ = -D2, λ = -Ω⁻¹ D2, F_i = -γ_i [P̂_i A_i  A_i] λ.

    ``literal_row=True`` uses the printed 3×6 block [P̂_i A_i  A_i] in Eq. 12 and
    on the right of Eq. 13 (no transposes); otherwise the transpose G_iᵀ.
    """
    pos, rot, w = _blocks(cs)
    Gs = [np.vstack([skew(p) @ A, A]) for p, A in zip(pos, rot, strict=True)]
    rows = [np.hstack([skew(p) @ A, A]) if literal_row else G.T
            for p, A, G in zip(pos, rot, Gs, strict=True)]
    om = sum(G @ np.diag(g) @ r for G, g, r in zip(Gs, _gamma(w), rows, strict=True))
    lam = -np.linalg.solve(om, d2)                                      # Eq. 15
    F = np.array([-(g * (r @ lam)) for g, r in zip(_gamma(w), rows, strict=True)])   # Eq. 12
    return F, om


def test_errata_eq13_sign():
    """Printed Eqs. 12-15 return -F: the forces pull the robot (Σ G F = +D2)."""
    cs = flexing(beta_hands=2.0, alpha=3.0)
    d2 = static_wrench()
    F_printed, _ = _printed_chain(cs, d2)
    F = closed_form(cs, d2)
    assert np.abs(F_printed + F).max() <= 1e-9 * np.abs(F).max()
    G = grasp_matrix(cs)
    assert np.linalg.norm(G @ F_printed.ravel() - d2) <= 1e-9 * np.linalg.norm(d2)
    assert newton_euler_residual(cs, F_printed, d2) > 1.9 * np.linalg.norm(d2[3:])
    assert F_printed[:, 2].sum() < 0 < F[:, 2].sum()                     # pulling vs pushing


def test_errata_eq12_transpose():
    """Eq. 12's 3×6 block must be G_iᵀ = [(P̂_i A_i)ᵀ  A_iᵀ], not [P̂_i A_i  A_i]."""
    cs = flexing(beta_hands=2.0, alpha=3.0, tilt=0.3)
    d2 = static_wrench()
    F_lit, om_lit = _printed_chain(cs, d2, literal_row=True)
    _, om = _printed_chain(cs, d2)
    assert np.abs(om - om.T).max() <= 1e-12 * np.abs(om).max()          # Ω symmetric
    assert np.abs(om_lit - om_lit.T).max() > 1e-2 * np.abs(om_lit).max()  # printed: not
    # the literal reading (sign of Eq. 13 fixed) still balances D2 (any invertible
    # Ω = Σ G γ R does), but it is not the minimiser of Eq. 9: it costs more
    res = grasp_matrix(cs) @ (-F_lit.ravel()) + d2
    assert np.linalg.norm(res) <= 1e-9 * np.linalg.norm(d2)
    _, _, w = _blocks(cs)
    F = closed_form(cs, d2)
    cost = lambda f: 0.5 * np.sum(w * f ** 2)
    assert cost(F_lit) > (1 + 1e-3) * cost(F)
    assert np.abs(F_lit + F).max() > 1.0                                 # [N]


def test_errata_eq10_missing_half():
    """Eq. 10 drops the 1/2 of Eq. 9: its stationarity gives F = -(1/2) γ Gᵀ λ; the
    forces are unchanged once λ is eliminated, but λ doubles and Eq. 12 (no 1/2)
    belongs to the Lagrangian WITH the 1/2."""
    cs = flexing(beta_hands=2.0, alpha=3.0)
    d2 = static_wrench()
    _, _, w = _blocks(cs)
    G = grasp_matrix(cs)
    n = G.shape[1]
    Wd = np.diag(w.ravel())
    z = np.zeros((6, 6))
    # ∂/∂F of  Σ Fᵀ W F + λᵀ (G F + D2)  (Eq. 10)   -> 2 W F + Gᵀ λ = 0
    s10 = scipy.linalg.solve(np.block([[2 * Wd, G.T], [G, z]]), np.r_[np.zeros(n), -d2])
    # ∂/∂F of  1/2 Σ Fᵀ W F + λᵀ (G F + D2)  (Eq. 9) -> W F + Gᵀ λ = 0
    s9 = scipy.linalg.solve(np.block([[Wd, G.T], [G, z]]), np.r_[np.zeros(n), -d2])
    F = closed_form(cs, d2).ravel()
    assert np.abs(s10[:n] - F).max() <= 1e-9 * np.abs(F).max()
    assert np.abs(s9[:n] - F).max() <= 1e-9 * np.abs(F).max()
    assert np.allclose(s10[n:], 2 * s9[n:], rtol=1e-9)
    # Eq. 12 without the 1/2 holds for the λ of Eq. 9's Lagrangian, not for Eq. 10's
    g = _gamma(w).ravel()
    assert np.abs(-g * (G.T @ s9[n:]) - F).max() <= 1e-9 * np.abs(F).max()
    assert np.abs(-g * (G.T @ s10[n:]) - 2 * F).max() <= 1e-9 * np.abs(F).max()


def test_errata_eq8_mu_square():
    """Printed Eq. 8 (|F_t|² ≤ μ F_n²) is the cone of coefficient √μ, not μ."""
    mu = 0.3
    F = np.array([[0.5, 0.0, 1.0], [np.sqrt(mu) * 0.999, 0.0, 1.0], [0.29, 0.0, 1.0]])
    assert printed_eq8(F, mu).tolist() == [True, True, True]
    assert in_cone(F, mu).tolist() == [False, False, True]
    # the printed condition accepts 83 % more tangential force at μ = 0.3
    assert np.sqrt(mu) / mu > 1.8


def test_errata_eq8_strict_unilaterality():
    """F_n > 0 is an open constraint: with F_n ≥ 0 the optimum sits on F_n = 0, so the
    strict problem has no minimiser; an implementation needs F_n ≥ fmin > 0."""
    cs = double_support(mu=0.5)
    d2 = static_wrench(com=(0.13, 0.13, 0.7))       # CoM near the left toe, inside the
    #                                                   support polygon: one heel unloads
    F = closed_form(cs, d2)
    assert F[:, 2].min() < 0                         # closed form pulls on a heel
    s = solve_socp(cs, d2)
    assert s.forces[:, 2].min() < 1e-6 * np.abs(s.forces).max()         # lands on F_n = 0
    for fmin in (1e-3, 5.0):
        q = solve_qp(cs, d2, solver="quadprog", fmin=fmin)
        assert q.forces[:, 2].min() >= fmin - 1e-9
        assert q.objective > s.objective


def test_errata_gamma_weights_in_local_frame():
    """γ_i weights the local components (t1, t2, n); weighting world x, y, z instead
    ('F_∘, ∘ = {x, y, z}') changes the forces on tilted contacts and is not Eq. 9."""
    cs = flexing(beta_hands=1.0, alpha=10.0, tilt=0.5)
    d2 = static_wrench()
    F = closed_form(cs, d2)
    pos, rot, w = _blocks(cs)
    # world-axis weighting: diag(βα, βα, β) applied to world components
    Gw = np.hstack([np.vstack([skew(p), np.eye(3)]) for p in pos])
    Ww = w.ravel()
    x = -(Gw.T / Ww[:, None]).T @ np.linalg.solve((Gw / Ww) @ Gw.T, d2) if False else \
        -(1 / Ww) * (Gw.T @ np.linalg.solve((Gw / Ww) @ Gw.T, d2))
    Fw_local = np.einsum("nji,nj->ni", rot, x.reshape(-1, 3))
    assert np.abs(Fw_local - F).max() > 1.0                              # [N]
    # the local weighting is the one minimising Eq. 9's cost (SLSQP, independent)
    cost = lambda f: 0.5 * np.sum(w.ravel() * f ** 2)
    G = grasp_matrix(cs)
    r = scipy.optimize.minimize(cost, Fw_local.ravel(), method="SLSQP",
                                constraints={"type": "eq", "fun": lambda f: G @ f + d2},
                                options={"ftol": 1e-14, "maxiter": 500})
    assert cost(F.ravel()) <= r.fun * (1 + 1e-8) < cost(Fw_local.ravel())
