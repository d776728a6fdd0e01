"""Sparse row maps of the 3D transcription (repro.motion.rows3d) against
repro.bounds.bernstein and repro.contact.continuous, on the flexing stance."""

from __future__ import annotations

import numpy as np
import pytest

from repro import models
from repro.bounds import bernstein
from repro.contact import Contact, closed_form_map
from repro.contact.continuous import hull_margins
from repro.curves.bspline import BSpline
from repro.dynamics import ContactPhase, TorquePolynomials, world_force_map
from repro.dynamics.kinematics import contact_point_positions
from repro.errors import InputError
from repro.motion import rows3d
from repro.motion.problem import make_edges, solve_posture


def test_bernstein_map_matches_power_to_bernstein():
    rng = np.random.default_rng(0)
    edges = np.array([0.0, 0.2, 0.5, 0.6, 1.0])
    order, n_out = 4, 3
    C = rng.standard_normal((4, order + 1, n_out))
    sel = [3, 1]
    b = (rows3d.bernstein_map(edges, order, n_out, sel) @ C.ravel()).reshape(2, order + 1, n_out)
    for a, i in enumerate(sel):
        ref = bernstein.power_to_bernstein(C[i].T, edges[i + 1] - edges[i])  # (n_out, n+1)
        assert np.max(np.abs(b[a] - ref.T)) < 1e-12
    with pytest.raises(InputError, match="intervals"):
        rows3d.bernstein_map(edges, order, n_out, [4])


@pytest.fixture(scope="module")
def flexing_polys():
    from repro.motion import scenario

    sc = scenario.shipped("flexing-hrp2", quick=True)
    robot = models.load("hrp2")
    post = {k: solve_posture(p.posture, "hrp2", p.params).q for k, p in sc.postures.items()}
    sp = BSpline(sc.spline["degree"], sc.spline["n_ctrl"], sc.duration)
    edges = make_edges(sp, sc.constraints["intervals_per_span"])
    mid = 0.5 * (edges[:-1] + edges[1:])
    mu = sc.physics["mu"]
    phases, local = [], []
    for ph in sc.phases:
        ivs = np.flatnonzero((mid > ph.start) & (mid < ph.end))
        cs, cfs = [], []
        for ck in ph.contacts:
            spec = sc.contacts[ck]
            cf = robot.contact(spec.frame)
            cfs.append(cf)
            for p in contact_point_positions(robot, post[spec.posture], [cf]):
                cs.append(Contact.from_normal(p, np.array(spec.normal), mu,
                                              spec.beta or 1.0, 1.0))
        K = closed_form_map(cs)
        phases.append(ContactPhase(cfs, world_force_map(K, np.stack([c.rotation for c in cs])),
                                   list(ivs)))
        local.append((K, ivs))
    tp = TorquePolynomials(robot, sp, edges, 4, path="chebyshev", phases=phases)
    g = sp.greville
    keys = sorted(sc.postures.values(), key=lambda p: p.time)
    kq = np.array([post[p.key] for p in keys])
    P = np.column_stack([np.interp(g, [p.time for p in keys], kq[:, j])
                         for j in range(robot.nq)])
    return tp, edges, local, mu, tp.values(P).coefficients


def test_force_rows_equal_the_hull_margins(flexing_polys):
    tp, edges, local, mu, C = flexing_polys
    fmin, facets = 1.0, 4
    B = rows3d.bernstein_map(edges, 4, tp.n_out)
    A, lb = rows3d.interval_force_rows(local, tp.n_intervals, 4, tp.n_act, mu, fmin, facets)
    got = A @ (B @ C.ravel()) - lb
    ref = []
    for K, ivs in local:
        n = K.shape[0] // 3
        for i in ivs:
            D2 = C[i, :, tp.n_act:]  # (k, 6)
            F = (D2 @ K.T).reshape(-1, n, 3).transpose(1, 2, 0)  # (n, 3, k+1), degree last
            cm, nm = hull_margins(F, mu, edges[i + 1] - edges[i], cone="pyramid",
                                  facets=facets, fmin=fmin)
            r = np.concatenate([cm.transpose(2, 0, 1), nm.T[:, :, None]], axis=2)  # (m, n, f+1)
            ref.append(r.ravel())
    ref = np.concatenate(ref)
    assert got.shape == ref.shape and got.size > 1000
    assert np.max(np.abs(got - ref)) < 1e-9 * max(1.0, np.max(np.abs(ref)))
    # the rows are real constraints here: the closed-form forces of this guess are not all
    # inside their pyramids (some rows negative), and most are
    assert (got < 0).any() and (got >= 0).mean() > 0.5


def test_force_rows_bad_input():
    with pytest.raises(InputError, match="K_local"):
        rows3d.force_rows(np.zeros((4, 6)), 0.3)
    with pytest.raises(InputError, match="mu"):
        rows3d.force_rows(np.zeros((3, 6)), -1.0)
    K = np.zeros((3, 6))
    with pytest.raises(InputError, match="overlap"):
        rows3d.interval_force_rows([(K, [0, 1]), (K, [1])], 3, 2, 1, 0.3)
