"""repro.trajectory.functions (the exact functions of a motion, generic dynamics) against
independent references: Pinocchio's compiled algorithms through the dense sampler
(torques, forces, drift on minimal coordinates, sphere distances), the contact module's
grasp matrix (the forces balance D2), central finite differences (jet coefficients),
and sampling inside interval enclosures.  Motions: the committed 2D flexing and the
committed quick 3D flexing (real solves), a committed qp_forces motion."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from repro import trajectory
from repro.errors import InputError
from repro.scalars.intervals import Interval
from repro.scalars.taylor import Jet
from repro.trajectory import forces as ff
from repro.trajectory.functions import MotionFunctions
from repro.verification import sampler

ROOT = Path(__file__).resolve().parents[2]
FILES = {"planar": ROOT / "paper_results" / "2d_flexing",
         "spatial": ROOT / "paper_results" / "flexing" / "hrp2_taylor"}
QP = ROOT / "paper_results" / "forces_2d" / "trajectories" / "2d-flexing_qp_forces"


@pytest.fixture(scope="module", params=["planar", "spatial"])
def motion(request):
    tr = trajectory.load(FILES[request.param])
    mf = MotionFunctions(tr)
    s = sampler.sample(mf, 1000.0)
    return mf, s


def _inner(s, mf, step=97):
    keep = ~s.left & (s.t > 0) & (s.t < mf.traj.duration)
    return np.flatnonzero(keep)[::step]


def test_torques_forces_on_floats_equal_pinocchio(motion):
    mf, s = motion
    i = _inner(s, mf)
    scale = np.abs(s.gamma).max()
    assert np.abs(mf.torques(s.t[i], s.phase[i]) - s.gamma[i]).max() < 1e-9 * scale
    F = mf.forces(s.t[i], s.phase[i])
    assert np.abs(F - s.local[i]).max() < 1e-8 * np.abs(s.local).max()
    Fw = mf.forces(s.t[i], s.phase[i], frame="world")
    assert np.abs(Fw - s.world[i]).max() < 1e-8 * np.abs(s.world).max()
    # D2 of the generic RNEA equals Pinocchio's base rows (and its centroidal route)
    _, w = mf.wrench(s.t[i])
    assert np.abs(w - s.wrench[i])[:, [1, 3, 5]].max() < 1e-8 * np.abs(s.wrench).max()


def test_the_forces_balance_d2(motion):
    """Σ_p [P̂_p A_p; A_p] F_p + D2 = 0 (Eq. 9) with the contact module's grasp matrix."""
    from repro.contact import Contact, grasp_matrix

    mf, s = motion
    st = mf.stance
    i = _inner(s, mf, 211)
    for m in i:
        k = int(s.phase[m])
        ids = st.order[k]
        cs = [Contact(st.targets[k, p], st.R[k, p], st.mu) for p in ids]
        W = grasp_matrix(cs) @ s.local[m, ids].ravel()
        sel = [1, 3, 5] if mf.base == "planar" else slice(None)
        assert np.abs((W + s.wrench[m])[sel]).max() < 1e-8 * np.abs(s.wrench[m]).max()


def test_drift_and_distances_equal_pinocchio_placements(motion):
    mf, s = motion
    for d in s.drift_rows:
        idx = d.index[::53]
        vals = mf.drift(s.t[idx], d.phase)
        assert vals.shape == (idx.size, len(d.labels))
        assert np.abs(vals - d.values[::53]).max() < 1e-10
        assert [r for r, _ in mf.drift_rows(d.phase)] == d.labels
    if mf.pairs:
        i = _inner(s, mf)
        assert np.abs(mf.distances(s.t[i]) - s.distances[i]).max() < 1e-10
        sq = mf.distance_rows(0.0)(s.t[i])
        R = np.array([p.radius_a + p.radius_b for p in mf.pairs])
        assert np.allclose(sq, (s.distances[i] + R) ** 2 - R ** 2, atol=1e-10)


def test_jets_are_the_taylor_coefficients(motion):
    """First coefficient of the numpy jet = central finite difference of the floats."""
    mf, _ = motion
    t0 = np.array([0.37, 1.43, mf.traj.duration - 0.41])
    h = 1e-5
    for name, f in (("torques", mf.torques), ("drift", lambda t: mf.drift(t, 0))):
        t = t0 if name != "drift" else np.array([0.2, 0.3, 0.5])
        jet = f(Jet.variable(t, 2))
        fd = (np.asarray(f(t + h)) - np.asarray(f(t - h))) / (2 * h)
        c0 = np.asarray(jet.coefficients[0])
        c1 = np.asarray(jet.coefficients[1])
        assert np.abs(c0 - np.asarray(f(t))).max() < 1e-9 * (1 + np.abs(c0).max()), name
        assert np.abs(c1 - fd).max() < 1e-5 * (1 + np.abs(c1).max()), name


def test_interval_jets_enclose_the_function_on_the_interval(motion):
    mf, _ = motion
    e = mf.partition.edges
    k = len(e) // 3
    a, b = e[k], e[k] + 0.3 * (e[k + 1] - e[k])
    jet = mf.torques(Jet.variable(Interval(np.array([a]), np.array([b])), 0))
    lo, hi = jet.coefficients[0].lo[0], jet.coefficients[0].hi[0]
    ts = np.linspace(a, b, 31)
    g = mf.torques(ts)
    assert np.all(g >= lo - 1e-12) and np.all(g <= hi + 1e-12)
    ph = int(mf.stance.phase_at(np.array([a]))[0])
    rows = mf.contact_rows(ph, 1e-3, 1e-3)
    enc = rows(Jet.variable(Interval(np.array([a]), np.array([b])), 0)).coefficients[0]
    vals = rows(ts)
    assert np.all(vals >= enc.lo - 1e-9) and np.all(vals <= enc.hi + 1e-9)


def test_an_interval_across_a_switch_is_refused(motion):
    mf, _ = motion
    sw = float(mf.stance.starts[1])
    with pytest.raises(InputError, match="straddles"):
        mf.torques(Jet.variable(Interval(np.array([sw - 0.01]), np.array([sw + 0.01])), 2))


def test_contact_rows_are_the_exact_cone_and_unilaterality(motion):
    mf, s = motion
    st = mf.stance
    for k in range(st.n_phases):
        ids = mf.active_points(k)
        idx = np.flatnonzero(s.phase == k)[::61]
        r = mf.contact_rows(k, 0.0, 0.0)(s.t[idx])
        F = s.local[idx][:, ids]
        fn, ft = F[..., 2], np.linalg.norm(F[..., :2], axis=-1)
        assert np.allclose(r[:, 0::3], fn - st.fmin, atol=1e-8)
        assert np.allclose(r[:, 1::3], st.mu * fn, atol=1e-8)
        assert np.allclose(r[:, 2::3], (st.mu * fn) ** 2 - ft ** 2, rtol=1e-8, atol=1e-6)


def test_qp_forces_are_corrected_to_balance_exactly():
    tr = trajectory.load(QP)
    fp = ff.load(QP)
    mf = MotionFunctions(tr, forces=fp)
    s = sampler.sample(mf, 1000.0)
    st = mf.stance
    i = np.flatnonzero(~s.left)[::50]
    for m in i:
        k = int(s.phase[m])
        W = st.W[k] @ s.local[m].ravel()
        assert np.abs((W + s.wrench[m])[[1, 3, 5]]).max() < 1e-8 * np.abs(s.wrench[m]).max()
        Wopt = st.W[k] @ s.optimiser[m].ravel()
        assert np.allclose((Wopt + s.wrench[m]), s.residual[m], atol=1e-8)
    # the generic Γ with F* equals the Pinocchio samples with F*
    j = np.flatnonzero(~s.left & (s.t > 0) & (s.t < tr.duration))[::97]
    assert np.abs(mf.torques(s.t[j], s.phase[j]) - s.gamma[j]).max() < \
        1e-9 * np.abs(s.gamma).max()
    with pytest.raises(InputError, match="forces.robot"):
        bad = ff.ForcePolynomials("hrp2", fp.edges, fp.order, fp.coefficients, fp.active,
                                  fp.points)
        MotionFunctions(tr, forces=bad)
