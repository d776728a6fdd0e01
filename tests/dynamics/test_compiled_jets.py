"""The jet-graph derivative paths (repro.dynamics.jet_functions, jet_graphs, torque_jets,
kinematic_taylor, codegen) against today's CasADi path, the numpy jets, central
differences of the values and finite differences of the Jacobian blocks.

Most tests run the graphs in CasADi's virtual machine (nothing compiled: CI starts with an
empty cache); the compiled ones use hrp2_2d and a temporary cache, and are marked slow.
"""

from __future__ import annotations

import logging

import numpy as np
import pytest

from repro.dynamics import codegen
from repro.dynamics import jet_graphs as jg
from repro.dynamics.collision import DistancePolynomials, sphere_pairs
from repro.dynamics.jet_functions import JetFunction
from repro.dynamics.kinematic_taylor import KinematicTaylorPolynomials
from repro.dynamics.paths import TorquePolynomials
from repro.errors import GraphTooLargeError, InputError, NotFoundError
from tests.dynamics.test_dynamics_jets import _phase_for, _setup
from tests.helpers import finite_differences as fdiff


@pytest.fixture(scope="module")
def planar(hrp2_2d):
    """The planar HRP-2 (conftest's session fixture)."""
    return hrp2_2d


def _planar_case(robot, order=4, expansion="start", per_span=2):
    spline, edges, P = _setup(robot, n_ctrl=6, per_span=per_span, seed=9)
    ph = [_phase_for(robot, spline, P, edges, ["sole", "hand"], [1, 2, 3]),
          _phase_for(robot, spline, P, edges, ["sole"], [4, 5])]
    return spline, edges, P, ph


def _rel(a, b):
    return float(np.max(np.abs(a - b)) / max(np.max(np.abs(b)), 1e-300))


def _fd_columns(values, P, cols, eps=1e-6):
    return fdiff.jacobian(values, P.reshape(-1), eps, cols)


def _fd_curvature(grad, P, first, i, nq, d1, eps=1e-6):
    """Central differences of the window gradient of interval i (columns c nq + j)."""
    H = np.zeros((d1 * nq, d1 * nq))
    for col in range(d1 * nq):
        c, j = divmod(col, nq)
        Pp, Pm = P.copy(), P.copy()
        Pp[first[i] + c, j] += eps
        Pm[first[i] + c, j] -= eps
        H[:, col] = (grad(Pp)[i] - grad(Pm)[i]) / (2 * eps)
    return H


# ------------------------------------------------------------------ torques
@pytest.mark.parametrize("expansion", ["start", "mid"])
def test_jet_graphs_equal_todays_casadi_path(planar, expansion):
    spline, edges, P, ph = _planar_case(planar, expansion=expansion)
    today = TorquePolynomials(planar, spline, edges, 4, path="casadi", phases=ph,
                              expansion=expansion)
    jets = TorquePolynomials(planar, spline, edges, 4, path="casadi", phases=ph,
                             expansion=expansion, casadi_backend="jets")
    assert jets.jet_backend == "vm"
    vt, Bt = today.jacobian_blocks(P)
    vj, Bj = jets.jacobian_blocks(P)
    assert _rel(vj.coefficients, vt.coefficients) < 1e-13
    assert _rel(vj.coefficients, jets.values(P).coefficients) == 0.0
    assert _rel(Bj, Bt) < 1e-13
    # and central differences of the values (independent of both graphs)
    rng = np.random.default_rng(3)
    cols = rng.choice(jets.n_params, 10, replace=False)
    fd = _fd_columns(lambda x: jets.values(x).coefficients, P, cols)
    J = jets.blocks_to_csr(Bj).toarray()[:, cols]
    assert np.max(np.abs(J - fd)) < 1e-6 * np.max(np.abs(J))
    # the top-row Jacobian is smaller than today's whole-window Jacobian
    assert jets.casadi_jac_nodes < today.casadi_jac_nodes


@pytest.mark.slow
def test_jet_graphs_on_hrp2_equal_todays_path(hrp2):
    spline, edges, P = _setup(hrp2, n_ctrl=4, duration=0.5, per_span=2, seed=6)
    ph = [_phase_for(hrp2, spline, P, edges, ["r_sole", "l_sole", "r_hand"], [1])]
    today = TorquePolynomials(hrp2, spline, edges, 2, path="casadi", phases=ph)
    jets = TorquePolynomials(hrp2, spline, edges, 2, path="casadi", phases=ph,
                             casadi_backend="jets")
    vt, Bt = today.jacobian_blocks(P)
    vj, Bj = jets.jacobian_blocks(P)
    assert _rel(vj.coefficients, vt.coefficients) < 1e-13
    assert _rel(Bj, Bt) < 1e-13


def test_backend_option_is_checked(planar):
    spline, edges, P, _ = _planar_case(planar)
    with pytest.raises(NotFoundError, match="compiled"):
        TorquePolynomials(planar, spline, edges, 2, path="casadi", casadi_backend="gpu")
    with pytest.raises(InputError, match="Taylor"):
        TorquePolynomials(planar, spline, edges, 2, path="chebyshev", casadi_backend="jets")


@pytest.mark.parametrize("path,polynomial,expansion", [
    ("casadi", "taylor", "start"), ("casadi", "taylor", "mid"),
    ("chebyshev", "chebyshev", "start"), ("numpy", "taylor", "start")])
def test_torque_curvature_matches_differences_of_the_jacobian(planar, path, polynomial,
                                                             expansion):
    spline, edges, P = _setup(planar, n_ctrl=5, per_span=1, seed=9)
    ph = [_phase_for(planar, spline, P, edges, ["sole", "hand"], [1])]
    order = 3
    kw = {"casadi_backend": "jets"} if path == "casadi" else {}
    tp = TorquePolynomials(planar, spline, edges, order, path=path, polynomial=polynomial,
                           phases=ph, expansion=expansion, **kw)
    ref = tp if path != "numpy" else TorquePolynomials(planar, spline, edges, order,
                                                       path="casadi", phases=ph)
    rng = np.random.default_rng(1)
    scale = np.maximum(np.abs(tp.values(P).coefficients).max(axis=(0, 1)), 1.0)
    mu = rng.standard_normal((tp.n_intervals, order + 1, tp.n_out)) / scale
    H = tp.curvature(P, mu, backend="vm")
    assert H.shape == (tp.n_intervals, 4 * tp.nq, 4 * tp.nq)

    def grad(Pf):
        _, B = ref.jacobian_blocks(Pf)
        return np.einsum("ikr,ikrcj->icj", mu, B).reshape(tp.n_intervals, -1)

    for i in range(tp.n_intervals):
        Hfd = _fd_curvature(grad, P, tp.first_ctrl, i, tp.nq, 4)
        assert np.max(np.abs(H[i] - Hfd)) < 1e-6 * np.max(np.abs(Hfd))
        assert np.allclose(H[i], H[i].T, rtol=0, atol=1e-12 * np.max(np.abs(H[i])))
    with pytest.raises(InputError, match="mu"):
        tp.curvature(P, mu[:, :-1])


def test_curvature_graph_too_large_is_refused_by_name(planar):
    spline, edges, P, ph = _planar_case(planar, order=2)
    free = jg.free_dynamics(planar, 2, "vm")
    small = JetFunction("tight", free.fn, free.inputs, free.n_out, 2, {"test": "tight"},
                        backend="vm", max_curvature_instructions=1000)
    with pytest.raises(GraphTooLargeError, match="max_curvature_instructions"):
        small.enable_curvature()


# ------------------------------------------------------------------ kinematics
def test_kinematic_taylor_distances_values_jacobian_curvature(hrp2):
    spline, edges, P = _setup(hrp2, n_ctrl=5, per_span=1, seed=3, amp=0.05)
    pairs = sphere_pairs(hrp2)[:12]
    kt = KinematicTaylorPolynomials.for_distances(hrp2, spline, edges, 3, pairs, backend="vm")
    # the Taylor coefficients of the numpy jets (collision's own values-only path)
    ref = DistancePolynomials(hrp2, spline, edges, 3, pairs, path="numpy").values(P)
    C, blocks = kt.jacobian_blocks(P)
    assert _rel(C, ref) < 1e-13
    assert blocks.shape == (kt.n_intervals, 4, kt.support_entries[0].size, 4)
    _, J = kt.jacobian(P)
    cols = np.random.default_rng(0).choice(kt.n_params, 12, replace=False)
    fd = _fd_columns(kt.values, P, cols)
    assert np.max(np.abs(J.toarray()[:, cols] - fd)) < 1e-7 * np.max(np.abs(J.toarray()))
    # curvature against differences of the Jacobian blocks
    mu = np.random.default_rng(1).standard_normal(C.shape)
    H = kt.curvature(P, mu)
    sr, sq = kt.support_entries

    def grad(Pf):
        _, B = kt.jacobian_blocks(Pf)
        g = np.zeros((kt.n_intervals, 4, kt.nq))
        for s in range(sr.size):
            g[:, :, sq[s]] += np.einsum("ik,ikc->ic", mu[:, :, sr[s]], B[:, :, s])
        return g.reshape(kt.n_intervals, -1)

    Hfd = _fd_curvature(grad, P, kt.first_ctrl, 1, kt.nq, 4)
    assert np.max(np.abs(H[1] - Hfd)) < 1e-6 * np.max(np.abs(Hfd))


def test_kinematic_taylor_pose_rows_and_mid_expansion(hrp2):
    from repro.contact.pose import PosePolynomials, pose_residuals, targets_at

    spline, edges, P = _setup(hrp2, n_ctrl=5, per_span=2, seed=4, amp=0.05)
    targets = targets_at(hrp2, spline.evaluate(P, np.zeros(1))[0], ["r_sole", "l_hand"])
    cheb = PosePolynomials(hrp2, spline, edges, 3, targets)
    desc = {"targets": [[t.contact, t.kind, t.position, t.rotation, t.local_point]
                        for t in targets]}
    make = lambda e: KinematicTaylorPolynomials(  # noqa: E731
        hrp2, spline, edges, 3, lambda q: pose_residuals(hrp2, q, targets), cheb.kin.n_rows,
        cheb.support, desc, "pose residuals", backend="vm", expansion=e)
    start, mid = make("start"), make("mid")
    # same layout as the Chebyshev evaluator
    assert np.array_equal(start.first_ctrl, cheb.first_ctrl)
    assert [a.tolist() for a in start.support_entries] == [a.tolist()
                                                           for a in cheb.support_entries]
    # the start polynomial's coefficients are the derivatives at the interval start
    from repro.dynamics.paths import spline_jets

    qj, _, _ = spline_jets(spline, P, edges, 3)
    ref = np.moveaxis(np.asarray(pose_residuals(hrp2, qj, targets).coefficients), 0, 1)
    assert _rel(start.values(P), ref) < 1e-13
    # both approximate the true residual to O(h^4), the midpoint one better
    t = np.linspace(0, spline.duration, 201)
    true = np.asarray(pose_residuals(hrp2, spline.evaluate(P, t), targets))
    e_start = np.max(np.abs(start.evaluate(start.values(P), t) - true))
    e_mid = np.max(np.abs(mid.evaluate(mid.values(P), t) - true))
    e_cheb = np.max(np.abs(start.evaluate(cheb.values(P), t) - true))
    assert e_mid < e_start and e_cheb < e_start
    # Jacobian of the mid expansion against central differences
    _, J = mid.jacobian(P)
    cols = np.random.default_rng(2).choice(mid.n_params, 10, replace=False)
    fd = _fd_columns(mid.values, P, cols)
    assert np.max(np.abs(J.toarray()[:, cols] - fd)) < 1e-7 * np.max(np.abs(J.toarray()))


def test_chebyshev_kinematic_curvature(hrp2):
    spline, edges, P = _setup(hrp2, n_ctrl=5, per_span=1, seed=5, amp=0.05)
    pairs = sphere_pairs(hrp2)[:10]
    dp = DistancePolynomials(hrp2, spline, edges, 3, pairs)
    jet = jg.distances(hrp2, 0, pairs, backend="vm")
    C, _ = dp.jacobian_blocks(P)
    mu = np.random.default_rng(4).standard_normal(C.shape)
    H = dp._cheb.curvature(P, mu, jet)
    sr, sq = dp.support_entries

    def grad(Pf):
        _, B = dp.jacobian_blocks(Pf)
        g = np.zeros((dp.n_intervals, 4, dp.nq))
        for s in range(sr.size):
            g[:, :, sq[s]] += np.einsum("ik,ikc->ic", mu[:, :, sr[s]], B[:, :, s])
        return g.reshape(dp.n_intervals, -1)

    Hfd = _fd_curvature(grad, P, dp.first_ctrl, 0, dp.nq, 4)
    assert np.max(np.abs(H[0] - Hfd)) < 1e-6 * np.max(np.abs(Hfd))
    with pytest.raises(InputError, match="order-0"):
        dp._cheb.curvature(P, mu, jg.distances(hrp2, 1, pairs, backend="vm"))


# ------------------------------------------------------------------ compiled code
def test_codegen_compiles_caches_and_falls_back(tmp_path, monkeypatch, caplog):
    import casadi as ca

    monkeypatch.setenv("REPRO_CACHE", str(tmp_path / "cache"))
    x = ca.SX.sym("x", 2)
    calls = []

    def build():
        calls.append(1)
        f = ca.Function("twice_sin", [x], [ca.vertcat(ca.sin(x[0]) * x[1], 2 * x[1])])
        return {"f": f}, {"rows": np.arange(3)}, {"name": "tiny"}

    desc = {"test": "tiny"}
    vm = codegen.load_library(desc, build, backend="vm")
    assert vm.backend == "vm" and vm.path is None
    ref = np.asarray(vm.functions["f"]([0.3, 2.0])).ravel()
    if codegen.find_compiler() is None:
        pytest.skip("no C compiler on this machine")
    cold = codegen.load_library(desc, build, backend="compiled")
    assert cold.source == "built" and cold.backend == "compiled"
    assert cold.path is not None and str(cold.path).startswith(str(tmp_path / "cache"))
    warm = codegen.load_library(desc, build, backend="compiled")
    assert warm.source == "cache" and len(calls) == 2  # vm, cold; not the warm load
    assert np.array_equal(warm.meta["rows"], np.arange(3))
    out = np.asarray(warm.functions["f"]([0.3, 2.0])).ravel()
    assert np.array_equal(out, ref)  # the same arithmetic as the virtual machine
    # no compiler: the virtual machine, and the log says so
    monkeypatch.setattr(codegen, "find_compiler", lambda: None)
    with caplog.at_level(logging.WARNING, logger="repro.dynamics.codegen"):
        lib = codegen.load_library({"test": "other"}, build, backend="compiled")
    assert lib.backend == "vm" and "no working C compiler" in caplog.text
    with pytest.raises(InputError, match="backend"):
        codegen.load_library(desc, build, backend="gpu")


def test_cache_dir_follows_the_environment(monkeypatch, tmp_path):
    monkeypatch.setenv("REPRO_CACHE", str(tmp_path / "a"))
    assert codegen.cache_dir() == tmp_path / "a"
    monkeypatch.delenv("REPRO_CACHE")
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "x"))
    assert codegen.cache_dir() == tmp_path / "x" / "repro"


@pytest.mark.slow
def test_compiled_torques_equal_the_virtual_machine(planar, tmp_path, monkeypatch):
    if codegen.find_compiler() is None:
        pytest.skip("no C compiler on this machine")
    monkeypatch.setenv("REPRO_CACHE", str(tmp_path / "cache"))
    spline, edges, P, ph = _planar_case(planar, order=2)
    vm = TorquePolynomials(planar, spline, edges, 2, path="casadi", phases=ph,
                           casadi_backend="jets")
    comp = TorquePolynomials(planar, spline, edges, 2, path="casadi", phases=ph,
                             casadi_backend="compiled")
    assert comp.jet_backend == "compiled"
    assert all(f.library.source == "built" for f in comp.jets.functions())
    v0, B0 = vm.jacobian_blocks(P)
    v1, B1 = comp.jacobian_blocks(P)
    assert _rel(v1.coefficients, v0.coefficients) < 1e-14 and _rel(B1, B0) < 1e-14
    # deterministic: the same numbers on every call
    v2, B2 = comp.jacobian_blocks(P)
    assert np.array_equal(B1, B2) and np.array_equal(v1.coefficients, v2.coefficients)
    # a second process-level load reads the cache (no graph is built)
    jg._LOADED.clear()
    warm = TorquePolynomials(planar, spline, edges, 2, path="casadi", phases=ph,
                             casadi_backend="compiled")
    assert all(f.library.source == "cache" for f in warm.jets.functions())
    assert np.array_equal(warm.jacobian_blocks(P)[1], B1)
    # compiled curvature equals the virtual machine's
    mu = np.random.default_rng(0).standard_normal((comp.n_intervals, 3, comp.n_out))
    assert _rel(comp.curvature(P, mu), vm.curvature(P, mu, backend="vm")) < 1e-13
