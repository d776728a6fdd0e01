"""Closed form of Eq. 9: identities, batched / map / jet versions, planar variant, errors."""

import casadi as ca
import numpy as np
import pytest

from repro.contact import (
    Contact,
    Contact2D,
    apply_map,
    closed_form,
    closed_form_2d,
    closed_form_batch,
    closed_form_map,
    closed_form_map_2d,
    grasp_matrix,
    grasp_matrix_2d,
    newton_euler_residual,
    planar_to_3d,
    stance_arrays,
    wrench_of_forces,
    wrench_of_forces_2d,
)
from repro.errors import DegenerateContactError, InputError
from repro.scalars.taylor import Jet, sx_jet
from tests.helpers.contact_fixtures import double_support, flexing, random_stance, static_wrench


def test_pseudo_inverse_identity_matches_lstsq_min_norm():
    """β = α = 1: the closed form is the minimum-norm solution of G F = -D2 (numpy lstsq)."""
    rng = np.random.default_rng(1)
    for cs in (flexing(), double_support(), random_stance(rng)):
        for c in cs:
            c.beta = c.alpha = 1.0
        d2 = np.concatenate([rng.normal(0, 30, 3), rng.normal(0, 100, 3)])
        x = np.linalg.lstsq(grasp_matrix(cs), -d2, rcond=None)[0]
        F = closed_form(cs, d2)
        assert np.abs(F.ravel() - x).max() <= 1e-10 * np.abs(x).max()
        # uniform β (any value) gives the same forces
        for c in cs:
            c.beta = 7.3
        assert np.abs(closed_form(cs, d2).ravel() - x).max() <= 1e-10 * np.abs(x).max()


def test_weighted_closed_form_is_the_kkt_minimiser():
    """With weights, compare with the KKT system of Eq. 9 solved by scipy (dense LU)."""
    import scipy.linalg
    rng = np.random.default_rng(2)
    cs = random_stance(rng)
    _, _, _, w = stance_arrays(cs)
    G = grasp_matrix(cs)
    d2 = rng.normal(0, 100, 6)
    n = G.shape[1]
    kkt = np.block([[np.diag(w.ravel()), G.T], [G, np.zeros((6, 6))]])
    sol = scipy.linalg.solve(kkt, np.concatenate([np.zeros(n), -d2]))
    F = closed_form(cs, d2)
    assert np.abs(F.ravel() - sol[:n]).max() <= 1e-9 * np.abs(sol[:n]).max()
    assert newton_euler_residual(cs, F, d2) <= 1e-9 * np.linalg.norm(d2)
    # any other force balancing D2 costs more: add null-space directions
    N = scipy.linalg.null_space(G)
    cost = 0.5 * np.sum(w.ravel() * F.ravel() ** 2)
    for _ in range(20):
        Fo = F.ravel() + N @ rng.normal(0, 10, N.shape[1])
        assert 0.5 * np.sum(w.ravel() * Fo ** 2) > cost


def test_closed_form_does_not_depend_on_world_origin():
    rng = np.random.default_rng(3)
    cs = random_stance(rng, offset=(0, 0, 0))
    d2 = rng.normal(0, 50, 6)
    F = closed_form(cs, d2)
    shift = np.array([120.0, -40.0, 7.0])
    moved = [Contact(c.position + shift, c.rotation, c.mu, c.beta, c.alpha) for c in cs]
    d2m = d2.copy()
    d2m[:3] += np.cross(shift, d2[3:])            # same physical wrench, new origin
    Fm = closed_form(moved, d2m)
    assert np.abs(F - Fm).max() <= 1e-8 * np.abs(F).max()


def test_static_double_support_carries_the_weight():
    cs = double_support()
    d2 = static_wrench(com=(0.05, 0.0, 0.7))        # CoM above the middle of the feet
    F = closed_form(cs, d2)
    assert F[:, 2].sum() == pytest.approx(58.0 * 9.81, rel=1e-12)
    assert np.allclose(F[:, 2], 58.0 * 9.81 / 8, rtol=1e-12)   # symmetric: equal shares
    assert np.abs(F[:, :2]).max() < 1e-9


def test_batched_map_and_jet_equal_the_scalar_version():
    rng = np.random.default_rng(4)
    N = 300
    stances = [random_stance(rng) for _ in range(N)]
    pos = np.array([stance_arrays(s)[0] for s in stances])
    rot = np.array([stance_arrays(s)[1] for s in stances])
    beta = np.array([[c.beta for c in s] for s in stances])
    alpha = np.array([[c.alpha for c in s] for s in stances])
    W = rng.normal(0, 100, (N, 6))
    Fb = closed_form_batch(pos, rot, W, beta, alpha, chunk=64)
    for i in range(0, N, 7):
        F = closed_form(stances[i], W[i])
        assert np.abs(Fb[i] - F).max() <= 1e-10 * np.abs(F).max()
    # alpha = 1 everywhere takes the isotropic shortcut
    Fb1 = closed_form_batch(pos, rot, W, beta, 1.0)
    for i in range(0, N, 11):
        s = [Contact(c.position, c.rotation, c.mu, c.beta, 1.0) for c in stances[i]]
        F = closed_form(s, W[i])
        assert np.abs(Fb1[i] - F).max() <= 1e-10 * np.abs(F).max()
    # fixed stance broadcast + map
    cs = flexing(beta_hands=3.0, alpha=2.0, tilt=0.3)
    p, r, _, w = stance_arrays(cs)
    K = closed_form_map(cs)
    Fm = apply_map(K, W)
    Fb2 = closed_form_batch(p, r, W, [c.beta for c in cs], [c.alpha for c in cs])
    for i in range(0, N, 13):
        F = closed_form(cs, W[i])
        assert np.abs(Fm[i] - F).max() <= 1e-10 * np.abs(F).max()
        assert np.abs(Fb2[i] - F).max() <= 1e-10 * np.abs(F).max()
    # numeric jet: coefficient k of the force jet is the closed form of coefficient k
    J = Jet(rng.normal(0, 50, (5, 6)))
    FJ = apply_map(K, J)
    assert isinstance(FJ, Jet) and FJ.shape == (len(cs), 3)
    for k in range(5):
        F = closed_form(cs, J.coefficients[k])
        assert np.abs(FJ.coefficients[k] - F).max() <= 1e-10 * np.abs(F).max()
    # batched jets (intervals x wrench)
    JB = Jet(rng.normal(0, 50, (3, 4, 6)))
    assert apply_map(K, JB).shape == (4, len(cs), 3)
    # interval coefficients: the enclosure contains the float result
    from repro.scalars.intervals import Interval
    c = rng.normal(0, 50, (3, 6))
    FI = apply_map(K, Jet(Interval(c - 1e-6, c + 1e-6)))
    assert FI.shape == (len(cs), 3)
    assert np.all(FI.coefficients.contains(apply_map(K, c)))


def test_casadi_jet_map_is_exact_and_differentiable():
    cs = flexing(beta_hands=2.0)
    K = closed_form_map(cs)
    J = sx_jet(ca.SX.sym("p", 18), 2, (6,))
    FJ = apply_map(K, J)
    flat = ca.vertcat(*[FJ.coefficients[k, i, j] for k in range(3)
                        for i in range(len(cs)) for j in range(3)])
    x = ca.vertcat(*[J.coefficients[k, m] for k in range(3) for m in range(6)])
    jac = ca.Function("dfdx", [x], [ca.jacobian(flat, x)])(np.zeros(18)).full()
    # the Jacobian of every coefficient's forces with respect to that coefficient's D2 is K
    for k in range(3):
        blk = jac[k * 3 * len(cs):(k + 1) * 3 * len(cs), 6 * k:6 * k + 6]
        assert np.abs(blk - K).max() < 1e-12


def test_planar_closed_form_equals_3d_section_and_min_norm():
    cs = [Contact2D.from_normal([-0.06, 0.0], [0, 1], 0.5),
          Contact2D.from_normal([0.16, 0.0], [0, 1], 0.5, alpha=3.0),
          Contact2D.from_normal([0.45, 0.8], [-0.2, 1.0], 0.5, beta=0.4)]
    d2 = np.array([40.0, 30.0, -58 * 9.81])
    F = closed_form_2d(cs, d2)
    assert np.abs(wrench_of_forces_2d(cs, F) + d2).max() < 1e-9
    # symmetric 3D section: same local forces, zero lateral components
    c3 = [planar_to_3d(c) for c in cs]
    d3 = np.array([0.0, d2[0], 0.0, d2[1], 0.0, d2[2]])
    F3 = closed_form(c3, d3)
    assert np.abs(F3[:, [0, 2]] - F).max() < 1e-9 and np.abs(F3[:, 1]).max() < 1e-9
    assert np.abs(wrench_of_forces(c3, F3) + d3).max() < 1e-9
    # β = α = 1: lstsq min-norm of the planar grasp matrix
    cs1 = [Contact2D(c.position, c.rotation, 0.5) for c in cs]
    x = np.linalg.lstsq(grasp_matrix_2d(cs1), -d2, rcond=None)[0]
    assert np.abs(closed_form_2d(cs1, d2).ravel() - x).max() < 1e-9
    K = closed_form_map_2d(cs)
    assert np.abs((K @ d2).reshape(-1, 2) - F).max() < 1e-10


@pytest.mark.parametrize("case", ["single", "coincident", "collinear"])
def test_degenerate_stances_raise_with_reason(case):
    n = (0, 0, 1)
    if case == "single":
        cs = [Contact.from_normal([0.1, 0.2, 0.0], n, 0.5)]
        why = "single contact point"
    elif case == "coincident":
        cs = [Contact.from_normal([0.1, 0.2, 0.0], n, 0.5) for _ in range(3)]
        why = "single contact point"
    else:
        cs = [Contact.from_normal([x, 2 * x + 1, 0.5 * x], n, 0.5) for x in (0.0, 0.1, 0.3)]
        why = "one line"
    d2 = static_wrench()
    for f in (lambda: closed_form(cs, d2), lambda: closed_form_map(cs)):
        with pytest.raises(DegenerateContactError, match=why):
            f()
    p, r, _, _ = stance_arrays(cs)
    good = double_support()
    pg, rg, _, _ = stance_arrays(good)
    if len(cs) == len(good):   # never: keep shapes consistent below
        raise AssertionError
    with pytest.raises(DegenerateContactError, match="sample 0"):
        closed_form_batch(p, r, d2)
    with pytest.raises(DegenerateContactError):
        closed_form_2d([Contact2D.from_normal([0.1, 0.0], [0, 1], 0.5)], [0.0, 0.0, -10.0])


def test_zero_weight_and_bad_inputs_raise():
    with pytest.raises(DegenerateContactError, match="beta"):
        Contact.from_normal([0, 0, 0], [0, 0, 1], 0.5, beta=0.0)
    with pytest.raises(DegenerateContactError, match="alpha"):
        Contact.from_normal([0, 0, 0], [0, 0, 1], 0.5, alpha=0.0)
    cs = double_support()
    p, r, _, _ = stance_arrays(cs)
    with pytest.raises(DegenerateContactError):
        closed_form_batch(p, r, np.zeros(6), beta=0.0)
    with pytest.raises(InputError, match="NaN"):
        closed_form(cs, [0, 0, 0, 0, 0, np.nan])
    with pytest.raises(InputError, match="shape"):
        closed_form(cs, np.zeros(5))
    with pytest.raises(InputError):
        closed_form_batch(p, r, np.zeros((3, 6)), beta=np.ones((2, 8)))
    with pytest.raises(InputError):
        closed_form_batch(p[None].repeat(2, 0), r[None].repeat(3, 0), np.zeros((2, 6)))
    with pytest.raises(InputError):
        closed_form_batch(p, r, np.full((4, 6), np.nan))
    with pytest.raises(InputError, match="rotation"):
        Contact([0, 0, 0], np.diag([1.0, 1.0, -1.0]), 0.5)
    with pytest.raises(InputError, match="position"):
        Contact([0, np.nan, 0], np.eye(3), 0.5)
    with pytest.raises(InputError):
        closed_form([], np.zeros(6))
    with pytest.raises(InputError):
        apply_map(np.zeros((5, 6)), np.zeros(6))
    with pytest.raises(ValueError):           # InputError is a ValueError
        closed_form_2d([Contact2D.from_normal([0, 0], [0, 1], 0.5)] * 2, np.zeros(4))


def test_stances_from_models_match_their_contact_points():
    import repro.models as models
    from repro.contact.stances import planar_stance_from_model, stance_from_model
    r = models.load("hrp2")
    cs = stance_from_model(r, r.q0, ["l_sole", "r_sole", "l_hand"], 0.3, {"l_sole": 1.0,
                           "r_sole": 1.0, "l_hand": 2.0}, 1.5, world_normal=(0, 0, 1))
    pts = np.vstack([r.contact_points(r.q0, n) for n in ("l_sole", "r_sole", "l_hand")])
    assert np.allclose([c.position for c in cs], pts)
    assert [c.beta for c in cs] == [1.0] * 8 + [2.0] and all(c.alpha == 1.5 for c in cs)
    assert np.allclose([c.normal for c in cs], [0, 0, 1])
    # sole frames' own normals at half-sitting are the floor's
    cs2 = stance_from_model(r, r.q0, ["l_sole"], 0.3)
    assert np.allclose([c.normal for c in cs2], [0, 0, 1], atol=1e-4)
    r2 = models.load("hrp2_2d")
    pc = planar_stance_from_model(r2, r2.q0, ["sole"], 0.3)
    p3 = r2.contact_points(r2.q0, "sole")
    assert np.allclose([c.position for c in pc], p3[:, [0, 2]])
    # the robot standing still: the closed form carries its weight on the soles
    from repro.contact import weight_wrench
    F = closed_form(cs2 + stance_from_model(r, r.q0, ["r_sole"], 0.3),
                    weight_wrench(r.total_mass, r.com(r.q0)))
    assert F[:, 2].sum() == pytest.approx(r.total_mass * 9.81, rel=1e-6)
