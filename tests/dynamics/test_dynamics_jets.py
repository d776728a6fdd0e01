"""Dynamics on Taylor jets and the derivative paths, against independent references."""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
import pytest

from repro import models
from repro.curves.bspline import BSpline
from repro.dynamics import frame_placement, rnea, split
from repro.dynamics.compiled import expanded_model
from repro.dynamics.paths import TorquePolynomials, spline_jets
from repro.errors import InputError, NotFoundError
from repro.scalars.taylor import Jet
from tests.helpers import finite_differences as fdiff
from tests.helpers.dynamics_models import custom_model, talos_composite

ORDER = 4


def _poly_traj(nq: int, seed: int, q0: np.ndarray | None = None):
    """Cubic polynomial q(t) = Σ_j A_j t^j (coefficients (4, nq)) and its jets at t0."""
    rng = np.random.default_rng(seed)
    A = 0.6 * rng.standard_normal((4, nq))
    if q0 is not None:
        A[0] = q0
    return A


def _poly_eval(A: np.ndarray, t: float, r: int = 0) -> np.ndarray:
    out = np.zeros(A.shape[1])
    for j in range(r, A.shape[0]):
        out += A[j] * math.factorial(j) / math.factorial(j - r) * t ** (j - r)
    return out


def _poly_jets(A: np.ndarray, t0: float, order: int) -> tuple[Jet, Jet, Jet]:
    """Exact jets of q, q̇, q̈ of the polynomial at t0 (coefficients d^k/dt^k / k!)."""
    cs = []
    for r in range(3):
        c = np.array([_poly_eval(A, t0, r + k) / math.factorial(k) for k in range(order + 1)])
        cs.append(Jet(c))
    return tuple(cs)  # type: ignore[return-value]


def _taylor_reference(f, t0: float, order: int, radius: float = 0.04, deg: int = 16):
    """Taylor coefficients of f (vector-valued, float evaluations) at t0, independently:
    a degree-``deg`` Chebyshev least-squares fit on [t0 - r, t0 + r] (64 Chebyshev
    points), converted to the power basis in (t - t0)."""
    x = np.cos(np.pi * (np.arange(64) + 0.5) / 64)
    Y = np.array([f(t0 + radius * xi) for xi in x])
    coefs = []
    for col in Y.T:
        ch = np.polynomial.chebyshev.Chebyshev.fit(x, col, deg, domain=[-1, 1])
        pw = ch.convert(kind=np.polynomial.Polynomial).coef
        pw = np.pad(pw, (0, max(0, order + 1 - pw.size)))[: order + 1]
        coefs.append(pw / radius ** np.arange(order + 1))
    return np.array(coefs).T  # (order + 1, n)


@pytest.mark.parametrize("which", ["hrp2", "custom"])
def test_jet_rnea_coefficients_are_time_derivatives(which, hrp2):
    m = hrp2.model if which == "hrp2" else custom_model(0)
    d = m.createData()
    q0 = hrp2.q0 if which == "hrp2" else None
    A = _poly_traj(m.nq, seed=11, q0=q0)
    t0 = 0.3
    qj, vj, aj = _poly_jets(A, t0, ORDER)
    tau_j = rnea(m, qj, vj, aj)
    assert isinstance(tau_j, Jet) and tau_j.coefficients.shape == (ORDER + 1, m.nv)
    ref = _taylor_reference(
        lambda t: pin.rnea(m, d, _poly_eval(A, t), _poly_eval(A, t, 1), _poly_eval(A, t, 2)),
        t0, ORDER)
    C = tau_j.coefficients
    for k in range(ORDER + 1):
        scale = np.max(np.abs(ref[k]))
        assert scale > 0
        assert np.max(np.abs(C[k] - ref[k])) < 1e-6 * scale, k
    # order 1 against Pinocchio's analytical derivatives (on the expanded model:
    # Pinocchio's derivatives are wrong with composite joints, see expanded_model)
    me = expanded_model(m)
    de = me.createData()
    q, v, a = _poly_eval(A, t0), _poly_eval(A, t0, 1), _poly_eval(A, t0, 2)
    dq, dv, da = pin.computeRNEADerivatives(me, de, q, v, a)
    c1 = dq @ v + dv @ a + da @ _poly_eval(A, t0, 3)
    assert np.max(np.abs(C[1] - c1)) < 1e-9 * np.max(np.abs(c1))
    assert np.max(np.abs(C[0] - pin.rnea(m, d, q, v, a))) < 1e-9 * np.max(np.abs(C[0]))


def test_jet_split_wrench_coefficients_are_time_derivatives():
    m = talos_composite()
    d = m.createData()
    A = _poly_traj(m.nq, seed=12)
    t0 = -0.2
    g, w = split(m, *_poly_jets(A, t0, ORDER))

    def base_wrench(t):
        q = _poly_eval(A, t)
        pin.rnea(m, d, q, _poly_eval(A, t, 1), _poly_eval(A, t, 2))
        pin.forwardKinematics(m, d, q)
        f = d.oMi[1].act(d.f[1])
        return -np.concatenate([f.angular, f.linear])

    ref = _taylor_reference(base_wrench, t0, ORDER)
    for k in range(ORDER + 1):
        assert np.max(np.abs(w.coefficients[k] - ref[k])) < 1e-6 * np.max(np.abs(ref[k])), k


def test_jet_kinematics_and_batched_jets(hrp2):
    m = hrp2.model
    d = m.createData()
    A = _poly_traj(m.nq, seed=13, q0=hrp2.q0)
    A[1:] *= 0.3
    # a batch of 3 expansion times in one jet of shape (3, nq)
    ts = np.array([0.0, 0.2, 0.5])
    jets = [_poly_jets(A, t, ORDER) for t in ts]
    qb = Jet(np.stack([j[0].coefficients for j in jets], axis=1))
    R, p = frame_placement(hrp2, qb, "r_sole")
    assert p.coefficients.shape == (ORDER + 1, 3, 3)
    fid = m.getFrameId("r_sole")

    def pos(t):
        pin.framesForwardKinematics(m, d, _poly_eval(A, t))
        return np.concatenate([d.oMf[fid].translation, d.oMf[fid].rotation.ravel()])

    for b, t in enumerate(ts):
        ref = _taylor_reference(pos, t, ORDER)
        got = np.concatenate([p.coefficients[:, b], R.coefficients[:, b].reshape(ORDER + 1, 9)],
                             axis=1)
        for k in range(ORDER + 1):
            assert np.max(np.abs(got[k] - ref[k])) < 1e-6 * max(np.max(np.abs(ref[k])), 1e-3)


def test_interval_jets_enclose_numpy_jets():
    from repro.scalars.intervals import Interval

    m = custom_model(1)
    A = _poly_traj(m.nq, seed=14)
    qj, vj, aj = _poly_jets(A, 0.1, 3)
    tau = rnea(m, qj, vj, aj)
    widen = lambda j: Jet(Interval(j.coefficients - 1e-9, j.coefficients + 1e-9))  # noqa: E731
    tau_i = rnea(m, widen(qj), widen(vj), widen(aj))
    enc = tau_i.coefficients
    assert np.all(enc.contains(tau.coefficients))
    width = np.asarray(enc.hi - enc.lo)
    assert np.max(width) < 1e-3 * np.max(np.abs(tau.coefficients))  # and not vacuous


# ----------------------------------------------------------------------------
# spline jets and derivative paths
# ----------------------------------------------------------------------------


def _setup(robot, n_ctrl=7, duration=2.0, per_span=2, seed=0, amp=0.15):
    spline = BSpline(3, n_ctrl, duration)
    bp = spline.breakpoints
    edges = np.unique(np.concatenate([np.linspace(bp[i], bp[i + 1], per_span + 1)
                                      for i in range(len(bp) - 1)]))
    rng = np.random.default_rng(seed)
    q0 = robot.q0 if hasattr(robot, "q0") else np.zeros(robot.model.nq)
    P = q0[None, :] + amp * rng.standard_normal((n_ctrl, q0.size))
    return spline, edges, P


def test_spline_jets_are_exact_on_each_interval(hrp2):
    spline, edges, P = _setup(hrp2, per_span=3)
    q, v, a = spline_jets(spline, P, edges, ORDER)
    rng = np.random.default_rng(1)
    for i in range(len(edges) - 1):
        tau = rng.uniform(0, edges[i + 1] - edges[i], 3)
        for r, j in enumerate((q, v, a)):
            got = sum(j.coefficients[k, i][None, :] * tau[:, None] ** k for k in range(ORDER + 1))
            ref = spline.evaluate(P, edges[i] + tau, derivative=r)
            assert np.allclose(got, ref, rtol=1e-12, atol=1e-10)


@pytest.fixture(scope="module")
def hrp2_paths(hrp2):
    spline, edges, P = _setup(hrp2, per_span=2)
    tp = {p: TorquePolynomials(hrp2, spline, edges, ORDER, path=p)
          for p in ("numpy", "chebyshev")}
    return spline, edges, P, tp


def _fd_check(tp, P, cols, eps=1e-5):
    vals, J = tp.jacobian(P)
    Jd = J.toarray()
    flat = P.reshape(-1)
    for c in cols:
        fd = fdiff.jacobian(lambda z: tp.values(z).coefficients, flat, eps, [c])[:, 0]
        # per-row scale: rows of degree k carry the 1/h^k of the interpolation
        scale = np.abs(vals.coefficients).reshape(-1) + np.max(np.abs(fd))
        assert np.all(np.abs(Jd[:, c] - fd) <= 1e-6 * scale + 1e-6 * np.abs(fd)), c
    return vals, J


def test_chebyshev_path_values_jacobian_and_interpolation(hrp2, hrp2_paths):
    spline, edges, P, tp = hrp2_paths
    cheb = tp["chebyshev"]
    rng = np.random.default_rng(2)
    cols = rng.choice(cheb.n_params, 12, replace=False)
    vals, J = _fd_check(cheb, P, cols)
    assert J.shape == (cheb.n_intervals * (ORDER + 1) * cheb.n_out, cheb.n_params)
    # interpolation property: at the Chebyshev nodes the polynomials equal the
    # generic split (independent code: the recursion of repro.dynamics)
    h = np.diff(edges)
    t = (edges[:-1, None] + h[:, None] * cheb.cheb_nodes[None, :]).ravel()
    q, v, a = (spline.evaluate(P, t, r) for r in range(3))
    g, w = split(hrp2, q, v, a)
    got = vals.evaluate(edges, t)
    ref = np.concatenate([g, w], axis=1)
    assert np.max(np.abs(got - ref)) < 1e-8 * np.max(np.abs(ref))
    # values-only call equals the values of the Jacobian call
    diff = np.abs(cheb.values(P).coefficients - vals.coefficients)
    assert np.max(diff) < 1e-10 * np.max(np.abs(vals.coefficients))
    # block layout equals the sparse one
    _, blocks = cheb.jacobian_blocks(P)
    assert np.array_equal(cheb.blocks_to_csr(blocks).toarray(), J.toarray())


def test_chebyshev_and_taylor_approximate_the_true_dynamics(hrp2, hrp2_paths):
    spline, edges, P, tp = hrp2_paths
    tv = tp["numpy"].values(P)
    # exact Taylor coefficient 0 = the dynamics at each interval start
    q, v, a = (spline.evaluate(P, edges[:-1], r) for r in range(3))
    g, w = split(hrp2, q, v, a)
    assert np.allclose(tv.coefficients[:, 0], np.concatenate([g, w], 1), rtol=1e-12, atol=1e-8)
    # both polynomials approximate the true Γ, D2 inside the intervals, with the
    # error of an order-4 approximation: O(h^5), measured by halving h
    rng = np.random.default_rng(3)
    t = rng.uniform(0, spline.duration, 300)
    q, v, a = (spline.evaluate(P, t, r) for r in range(3))
    ref = np.concatenate(split(hrp2, q, v, a), axis=1)
    fine = np.unique(np.concatenate([edges, 0.5 * (edges[:-1] + edges[1:])]))
    err = {}
    for name in ("chebyshev", "numpy"):
        for e in (edges, fine):
            tpp = TorquePolynomials(hrp2, spline, e, ORDER, path=name)
            err[name, e.size] = np.max(np.abs(tpp.values(P).evaluate(e, t) - ref))
    for name in ("chebyshev", "numpy"):
        assert err[name, edges.size] / err[name, fine.size] > 16.0  # 2^5 = 32 asymptotically
    assert err["chebyshev", edges.size] < 1e-3 * np.max(np.abs(ref))
    # interpolation beats the one-point expansion by a wide margin at equal order
    assert err["chebyshev", edges.size] < 0.1 * err["numpy", edges.size]


def test_casadi_path_equals_numpy_and_its_jacobian_matches_fd():
    robot = models.load("hrp2_2d")
    spline, edges, P = _setup(robot, n_ctrl=6, per_span=2, seed=4)
    cas = TorquePolynomials(robot, spline, edges, ORDER, path="casadi")
    num = TorquePolynomials(robot, spline, edges, ORDER, path="numpy")
    vc, vn = cas.values(P), num.values(P)
    assert np.max(np.abs(vc.coefficients - vn.coefficients)) < 1e-10 * np.max(
        np.abs(vn.coefficients))
    rng = np.random.default_rng(5)
    _fd_check(cas, P, rng.choice(cas.n_params, 10, replace=False))
    # lazily built CasADi Jacobian of the mapped function gives the same blocks
    lazy = TorquePolynomials(robot, spline, edges, ORDER, path="casadi",
                             casadi_jacobian="lazy")
    assert np.allclose(lazy.jacobian_blocks(P)[1], cas.jacobian_blocks(P)[1],
                       rtol=1e-10, atol=1e-8)
    # and Chebyshev's Jacobian approaches the Taylor one as intervals shrink? Not
    # asserted: they are Jacobians of different approximants.


@pytest.mark.slow
def test_casadi_jets_on_hrp2_equal_numpy_jets(hrp2):
    spline, edges, P = _setup(hrp2, n_ctrl=4, duration=0.5, per_span=1, seed=6)
    cas = TorquePolynomials(hrp2, spline, edges, 3, path="casadi")
    num = TorquePolynomials(hrp2, spline, edges, 3, path="numpy")
    vc, vn = cas.values(P), num.values(P)
    assert cas.casadi_nodes > 1000
    assert np.max(np.abs(vc.coefficients - vn.coefficients)) < 1e-10 * np.max(
        np.abs(vn.coefficients))


def test_path_bad_inputs(hrp2, hrp2_paths):
    spline, edges, P, tp = hrp2_paths
    with pytest.raises(NotFoundError, match="chebyshev"):
        TorquePolynomials(hrp2, spline, edges, ORDER, path="finite-differences")
    with pytest.raises(InputError, match="edges"):
        TorquePolynomials(hrp2, spline, np.linspace(0, spline.duration, 3), ORDER)
    with pytest.raises(InputError, match="edges"):
        TorquePolynomials(hrp2, spline, edges[::-1], ORDER)
    with pytest.raises(InputError, match="order"):
        TorquePolynomials(hrp2, spline, edges, -1)
    with pytest.raises(InputError, match="P"):
        tp["chebyshev"].values(P[:-1])
    bad = P.copy()
    bad[0, 0] = np.nan
    with pytest.raises(InputError, match="P"):
        tp["chebyshev"].jacobian(bad)
    with pytest.raises(InputError, match="values only"):
        tp["numpy"].jacobian(P)


def _phase_for(robot, spline, P, edges, names, intervals):
    """A contact phase on the robot's contact frames with the min-norm force map
    F = -pinv(G) D2 (numpy; positions taken at the first interval's start)."""
    from repro.dynamics import contact_point_positions
    from repro.dynamics.paths import ContactPhase

    frames = [robot.contact_frames[n] for n in names]
    q0 = spline.evaluate(P, edges[intervals[0]:intervals[0] + 1])[0]
    pos = contact_point_positions(robot, q0, frames)
    G = np.zeros((6, 3 * len(pos)))
    for i, p in enumerate(pos):
        G[:3, 3 * i:3 * i + 3] = np.array([[0, -p[2], p[1]], [p[2], 0, -p[0]],
                                           [-p[1], p[0], 0]])
        G[3:, 3 * i:3 * i + 3] = np.eye(3)
    return ContactPhase(points=frames, force_map=-np.linalg.pinv(G), intervals=intervals)


def test_contact_phase_torques_on_all_paths(hrp2):
    from repro.dynamics import joint_torques

    spline, edges, P = _setup(hrp2, per_span=2, seed=7)
    N = len(edges) - 1
    ph = [_phase_for(hrp2, spline, P, edges, ["r_sole", "l_sole"], list(range(0, N // 2))),
          _phase_for(hrp2, spline, P, edges, ["r_sole", "l_sole", "r_hand", "l_hand"],
                     list(range(N // 2, N - 1)))]
    cheb = TorquePolynomials(hrp2, spline, edges, ORDER, path="chebyshev", phases=ph)
    num = TorquePolynomials(hrp2, spline, edges, ORDER, path="numpy", phases=ph)
    vals, J = _fd_check(cheb, P, np.random.default_rng(8).choice(cheb.n_params, 10,
                                                                  replace=False))
    # at the Chebyshev nodes: Γ = generic joint_torques with F = K D2 (independent code)
    h = np.diff(edges)
    for i in (0, N // 2, N - 1):
        t = edges[i] + h[i] * cheb.cheb_nodes
        q, v, a = (spline.evaluate(P, t, r) for r in range(3))
        _, D2 = split(hrp2, q, v, a)
        p = cheb.interval_phase[i]
        if p < 0:
            ref = split(hrp2, q, v, a)[0]
        else:
            F = (D2 @ ph[p].force_map.T).reshape(len(t), -1, 3)
            ref = joint_torques(hrp2, q, v, a, ph[p].points, F)
            # (the base rows do not vanish here: this random motion moves the
            # contact points, while K was computed at the phase's first positions)
        got = vals.evaluate(edges, t)[:, :cheb.n_act]
        assert np.max(np.abs(got - ref)) < 1e-8 * np.max(np.abs(ref)), i
    # Taylor path: coefficient 0 is the exact value at each interval start
    tv = num.values(P)
    for i in (0, N // 2):
        q, v, a = (spline.evaluate(P, edges[i:i + 1], r) for r in range(3))
        _, D2 = split(hrp2, q, v, a)
        p = num.interval_phase[i]
        F = (D2 @ ph[p].force_map.T).reshape(1, -1, 3)
        ref = joint_torques(hrp2, q, v, a, ph[p].points, F)[0]
        assert np.allclose(tv.gamma[i, 0], ref, rtol=1e-12, atol=1e-9 * np.max(np.abs(ref)))
    # and the phase changes the torques (the test is not vacuous)
    free = TorquePolynomials(hrp2, spline, edges, ORDER, path="chebyshev").values(P)
    assert np.max(np.abs(free.gamma[0] - vals.gamma[0])) > 1.0


def test_casadi_chebyshev_path_equals_the_pinocchio_path(hrp2):
    """The two derivative paths of the Chebyshev interpolant (CasADi AD of the generic
    RNEA at the nodes; Pinocchio's analytic derivatives) agree, contact phases included,
    and the CasADi one's Jacobian matches central differences of its own values."""
    spline, edges, P = _setup(hrp2, per_span=2, seed=11)
    N = len(edges) - 1
    ph = [_phase_for(hrp2, spline, P, edges, ["r_sole", "l_sole", "r_hand", "l_hand"],
                     list(range(2, N - 2)))]
    pin_path = TorquePolynomials(hrp2, spline, edges, ORDER, path="chebyshev", phases=ph)
    cas = TorquePolynomials(hrp2, spline, edges, ORDER, path="casadi", phases=ph,
                            polynomial="chebyshev")
    assert cas.polynomial == pin_path.polynomial == "chebyshev"
    vp, Bp = pin_path.jacobian_blocks(P)
    vc, Bc = cas.jacobian_blocks(P)
    scale = np.max(np.abs(vp.coefficients), axis=(0, 1))  # per output row
    assert np.max(np.abs(vc.coefficients - vp.coefficients) / scale) < 1e-10
    assert np.max(np.abs(cas.values(P).coefficients - vc.coefficients) / scale) < 1e-12
    jscale = np.max(np.abs(Bp)) + 1.0
    assert np.max(np.abs(Bc - Bp)) < 1e-9 * jscale
    # and the Taylor polynomial is a different polynomial (the comparison is not vacuous)
    tay = TorquePolynomials(hrp2, spline, edges, ORDER, path="numpy", phases=ph).values(P)
    assert np.max(np.abs(tay.coefficients - vc.coefficients) / scale) > 1e-6
    _fd_check(cas, P, np.random.default_rng(12).choice(cas.n_params, 6, replace=False))
    with pytest.raises(InputError, match="Taylor coefficients"):
        TorquePolynomials(hrp2, spline, edges, ORDER, path="chebyshev", polynomial="taylor")
    with pytest.raises(NotFoundError, match="taylor"):
        TorquePolynomials(hrp2, spline, edges, ORDER, path="casadi", polynomial="bernstein")


@pytest.mark.slow
def test_mid_expansion_is_the_taylor_polynomial_about_the_midpoint(hrp2):
    """expansion="mid": exact at each interval's midpoint (value of the true dynamics,
    generic joint_torques), the CasADi path equals the numpy path and its Jacobian the
    central differences, and on long intervals it is closer to the true torques than the
    expansion about the start (the remainder shrinks like (h/2)^(n+1))."""
    from repro.dynamics import joint_torques
    from repro.dynamics.paths import shift_to_start

    rng = np.random.default_rng(13)
    S = shift_to_start(np.array([0.3]), 4)[0]
    c_mid = rng.standard_normal(5)
    tau = rng.uniform(0, 0.3, 7)
    assert np.allclose(np.polynomial.polynomial.polyval(tau - 0.15, c_mid),
                       np.polynomial.polynomial.polyval(tau, S @ c_mid), rtol=1e-12)
    spline, edges, P = _setup(hrp2, per_span=1, seed=3, amp=0.05)
    N = len(edges) - 1
    ph = [_phase_for(hrp2, spline, P, edges, ["r_sole", "l_sole"], list(range(N)))]
    tp = {e: TorquePolynomials(hrp2, spline, edges, ORDER, path="numpy", phases=ph,
                               expansion=e) for e in ("start", "mid")}
    mid = 0.5 * (edges[:-1] + edges[1:])

    def truth(t):
        q, v, a = (spline.evaluate(P, t, r) for r in range(3))
        _, D2 = split(hrp2, q, v, a)
        F = (D2 @ ph[0].force_map.T).reshape(len(t), -1, 3)
        return joint_torques(hrp2, q, v, a, ph[0].points, F)

    vm = tp["mid"].values(P)
    ref = truth(mid)
    assert np.max(np.abs(vm.evaluate(edges, mid)[:, :tp["mid"].n_act] - ref)) < \
        1e-9 * np.max(np.abs(ref))
    # dense error inside the intervals (the edges excluded: both sides meet there)
    t = np.concatenate([np.linspace(a, b, 23)[1:-1] for a, b in zip(edges[:-1], edges[1:],
                                                                     strict=True)])
    g = truth(t)
    err = {e: np.max(np.abs(tp[e].values(P).evaluate(edges, t)[:, :tp[e].n_act] - g))
           for e in tp}
    assert err["mid"] < 0.2 * err["start"], err
    cas = TorquePolynomials(hrp2, spline, edges, ORDER, path="casadi", phases=ph,
                            expansion="mid")
    vc = cas.values(P)
    assert np.max(np.abs(vc.coefficients - vm.coefficients)) < 1e-10 * np.max(
        np.abs(vm.coefficients))
    _fd_check(cas, P, np.random.default_rng(14).choice(cas.n_params, 6, replace=False))
    with pytest.raises(InputError, match="expansion"):
        TorquePolynomials(hrp2, spline, edges, ORDER, path="chebyshev", expansion="mid")
    with pytest.raises(NotFoundError, match="mid"):
        TorquePolynomials(hrp2, spline, edges, ORDER, path="numpy", expansion="end")


def test_contact_phase_casadi_equals_numpy():
    robot = models.load("hrp2_2d")
    spline, edges, P = _setup(robot, n_ctrl=6, per_span=2, seed=9)
    ph = [_phase_for(robot, spline, P, edges, ["sole", "hand"], [1, 2, 3])]
    cas = TorquePolynomials(robot, spline, edges, ORDER, path="casadi", phases=ph)
    num = TorquePolynomials(robot, spline, edges, ORDER, path="numpy", phases=ph)
    vc, vn = cas.values(P), num.values(P)
    assert np.max(np.abs(vc.coefficients - vn.coefficients)) < 1e-10 * np.max(
        np.abs(vn.coefficients))
    _fd_check(cas, P, np.random.default_rng(10).choice(cas.n_params, 8, replace=False))
    with pytest.raises(InputError, match="overlap"):
        TorquePolynomials(robot, spline, edges, ORDER, path="numpy", phases=ph + ph)
    with pytest.raises(InputError, match="force_map"):
        from repro.dynamics.paths import ContactPhase

        TorquePolynomials(robot, spline, edges, ORDER, phases=[
            ContactPhase(ph[0].points, np.zeros((3, 6)), [0])])


def test_closed_form_phase_balances_the_weight_at_rest(hrp2):
    from repro.dynamics import joint_torques
    from repro.dynamics.paths import closed_form_phase

    ph = closed_form_phase(hrp2, hrp2.q0, ["r_sole", "l_sole", "r_hand"], [0, 1], mu=0.3)
    z = np.zeros(hrp2.nv)
    _, D2 = split(hrp2, hrp2.q0, z, z)
    F = (ph.force_map @ D2).reshape(-1, 3)
    assert F.shape == (9, 3)
    # the forces carry the weight (independent: total mass x 9.81) ...
    assert np.isclose(F[:, 2].sum(), hrp2.total_mass * 9.81, rtol=1e-12)
    # ... and balance D2 about the origin: the base rows of Eq. 7 vanish
    full = joint_torques(hrp2, hrp2.q0, z, z, ph.points, F, rows="all")
    assert np.max(np.abs(full[:6])) < 1e-9 * hrp2.total_mass * 9.81
    with pytest.raises(NotFoundError, match="r_sole"):
        closed_form_phase(hrp2, hrp2.q0, ["r_foot"], [0], mu=0.3)
