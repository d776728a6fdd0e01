"""Robot–environment distances (repro.dynamics.obstacles, repro.dynamics.environment)
against an independent geometry (scipy projection onto the box, Pinocchio frame
placements), central differences, and on both robot kinds."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from scipy.optimize import minimize

from repro.curves.bspline import BSpline
from repro.dynamics import environment as env
from repro.dynamics import obstacles as obs
from repro.errors import InputError, NotFoundError
from tests.helpers import finite_differences as fdiff


def _box(frames=None, margin=0.0):
    return obs.Box("table", margin, frames, (0.55, -0.05, 0.35), (0.5, 1.1, 0.6),
                   tuple(map(tuple, obs.rotation_rpy((0.1, -0.15, 0.3)))))


def _box_distance_scipy(box, x):
    """Euclidean signed distance of a point to a box, independently: outside, the
    nearest point by a bounded minimisation over the box's own coordinates (scipy);
    inside, minus the smallest distance to the six face planes (each from its corner
    points, not from the face table)."""
    R, c, h = box.R, np.asarray(box.center), 0.5 * np.asarray(box.size)
    loc = R.T @ (x - c)
    if np.all(np.abs(loc) <= h):
        return -min(min(h[a] - loc[a], h[a] + loc[a]) for a in range(3))
    res = minimize(lambda u: np.sum((c + R @ u - x) ** 2), np.zeros(3),
                   jac=lambda u: 2 * R.T @ (c + R @ u - x), method="L-BFGS-B",
                   bounds=[(-hh, hh) for hh in h], options={"ftol": 1e-15, "gtol": 1e-12})
    return float(np.sqrt(res.fun))


def test_signed_distances_match_an_independent_geometry():
    rng = np.random.default_rng(3)
    box = _box()
    X = np.asarray(box.center) + 0.6 * rng.standard_normal((200, 3))
    r = 0.05
    d = obs.signed_distance(box, X, r)
    ref = np.array([_box_distance_scipy(box, x) for x in X]) - r
    assert np.max(np.abs(d - ref)) < 1e-7
    assert (d < 0).sum() > 10 and (d > 0).sum() > 10  # both sides exercised
    # supporting-plane rows: every one is a lower bound of the exact distance
    # (conservative); the best face equals it inside the box and where the nearest point
    # lies inside a face; near edges and corners the bisectors and diagonals are within
    # cos 22.5° (edges) / the corner's angle of it, where the faces alone prove less
    F = np.stack(obs.face_rows(box, X, r), axis=-1)
    assert F.shape == (200, 26)
    assert np.all(F <= d[:, None] + 1e-12)
    # each row's offset is the box's support function: attained at a corner
    h = 0.5 * np.asarray(box.size)
    corners = np.asarray(box.center) + np.array([[a, b, c] for a in (-1, 1) for b in (-1, 1)
                                                 for c in (-1, 1)]) * h @ box.R.T
    for _, n, off in box.halfspaces():
        assert np.max(corners @ np.asarray(n)) == pytest.approx(off, abs=1e-12)
    loc = (X - np.asarray(box.center)) @ box.R
    n_out = np.sum(np.abs(loc) > h, axis=1)
    face_region = n_out <= 1
    assert face_region.sum() > 20
    assert np.max(np.abs(F[:, :6].max(axis=1) - d)[face_region]) < 1e-12
    out = ~face_region
    dd = d[out] + r  # the point's distance to the box
    assert np.all(F[out, :6].max(axis=1) < d[out] - 1e-9)  # faces: strictly conservative
    assert np.all(F[out].max(axis=1) + r >= np.cos(np.arctan(np.sqrt(2))) * dd - 1e-12)
    edge = n_out == 2
    assert edge.sum() > 10
    assert np.all(F[edge].max(axis=1) + r >= np.cos(np.pi / 8) * (d[edge] + r) - 1e-12)
    # plane and sphere: exact
    pl = obs.Plane("wall", 0.0, None, (0.8, 0.1, 0.0), (-2.0, 0.0, 0.0))
    assert pl.normal == (-1.0, 0.0, 0.0)
    assert np.allclose(obs.signed_distance(pl, X, r), 0.8 - X[:, 0] - r, atol=1e-14)
    sp = obs.Sphere("ball", 0.0, None, (0.3, 0.3, 0.8), 0.1)
    ref = np.sqrt(np.sum((X - [0.3, 0.3, 0.8]) ** 2, axis=1)) - 0.15
    assert np.allclose(obs.signed_distance(sp, X, r), ref, atol=1e-14)
    assert np.allclose(obs.face_rows(sp, X, r)[0], ref, atol=1e-14)


def test_faces_and_surfaces():
    box = _box()
    s = obs.Surfaces.of([box, obs.Plane("floor", 0.0, None, (0, 0, 0), (0, 0, 1))])
    top = s.get("table.top")
    assert top is s.get("table.+z")
    # the top face's corners are box corners: R (±h) + c with +h_z
    h = 0.5 * np.asarray(box.size)
    corner = np.asarray(box.center) + box.R @ np.array([h[0], -h[1], h[2]])
    assert top.outside(corner[None])[0] < 1e-12
    assert abs(np.dot(top.normal, box.R[:, 2]) - 1) < 1e-12
    assert top.outside((corner + 0.01 * box.R[:, 0])[None])[0] == pytest.approx(0.01)
    assert s.get("floor").normal == (0.0, 0.0, 1.0)
    with pytest.raises(NotFoundError, match="table.top"):
        s.get("table.side")
    with pytest.raises(NotFoundError):
        box.face("side")
    assert len(box.faces(planar=True)) == 4
    assert [n for n, _, _ in box.halfspaces(planar=True)] == ["+x", "-x", "+z", "-z", "+x+z",
                                                              "+x-z", "-x+z", "-x-z"]
    with pytest.raises(InputError, match="rotation"):
        obs.Box("b", 0.0, None, (0, 0, 0), (1, 1, 1), ((1, 0, 0), (0, 2, 0), (0, 0, 1)))
    with pytest.raises(InputError, match="size"):
        obs.Box("b", 0.0, None, (0, 0, 0), (1, 0, 1))
    with pytest.raises(InputError, match="radius"):
        obs.Sphere("s", 0.0, None, (0, 0, 0), -1.0)
    with pytest.raises(InputError, match="normal"):
        obs.Plane("p", 0.0, None, (0, 0, 0), (0, 0, 0))
    for ob in (box, obs.Sphere("s", 0.02, ("chest",), (0, 0, 1), 0.2),
               obs.Plane("p", 0.0, None, (0, 0, 1), (0, 1, 1))):
        back = obs.from_dict(ob.to_dict())
        assert back == ob
    with pytest.raises(InputError, match="kind"):
        obs.from_dict({"kind": "cone", "name": "x"})


def _random_q(robot, rng, amp=0.3):
    q = robot.q0.copy()
    q[robot.n_base:] = np.clip(q[robot.n_base:] + amp * rng.standard_normal(robot.n_actuated),
                               robot.lower, robot.upper)
    q[:robot.n_base] += 0.05 * rng.standard_normal(robot.n_base)
    return q


def _centres(robot, q, rows):
    """Sphere centres from Pinocchio's frame placements (oMf), independently."""
    d = robot.model.createData()
    pin.framesForwardKinematics(robot.model, d, q)
    return np.array([d.oMf[robot.frame_id(r.frame)].act(np.array(r.center)) for r in rows])


def _world(robot, planar=False):
    fr = env.default_frames(robot, [])
    if planar:
        return [obs.from_planar("box", "table", 0.01, fr, center=[0.5, 0.3], size=[0.5, 0.6],
                                pitch=0.2),
                obs.from_planar("plane", "wall", 0.0, fr, point=[0.8, 0.0], normal=[-1, 0.2]),
                obs.from_planar("sphere", "ball", 0.0, fr, center=[0.3, 1.0], radius=0.1)]
    return [_box(fr, 0.01), obs.Plane("wall", 0.0, fr, (0.8, 0.0, 0.0), (-1.0, 0.1, 0.0)),
            obs.Sphere("ball", 0.0, fr, (0.3, 0.3, 0.8), 0.1)]


@pytest.fixture(params=["hrp2", "hrp2_2d"])
def robot(request):
    return request.getfixturevalue(request.param)


def test_rows_values_and_jacobian(robot):
    planar = robot.base == "planar"
    world = _world(robot, planar)
    rows = env.environment_rows(robot, world)
    n_sph = sum(len(v) for v in robot.collision_spheres.values())
    assert len(rows) == 3 * n_sph
    lay = env._Layout(robot, world, rows, planar)
    num = env._NumericRows(robot, lay)
    rng = np.random.default_rng(11)
    Q = np.array([_random_q(robot, rng) for _ in range(3)])
    Y, J = num.batch(Q, True)
    by = {o.name: o for o in world}
    for m in range(3):
        C = _centres(robot, Q[m], rows)
        ref = np.concatenate([np.atleast_1d(obs.face_rows(by[r.obstacle], C[k], r.radius,
                                                          planar))
                              for k, r in enumerate(rows)])
        assert np.max(np.abs(Y[m] - ref)) < 1e-12
        # the generic (float) function gives the same
        assert np.max(np.abs(lay.function(robot)(Q[m]) - Y[m])) < 1e-12
        fd = fdiff.jacobian(lambda z: num.batch(z[None], False)[0][0], Q[m])
        assert np.max(np.abs(J[m] - fd)) < 1e-7 * max(1.0, np.max(np.abs(J[m])))
    # a box gives one candidate per supporting plane (8 for a planar robot), the others one
    assert lay.n_out == len(rows) // 3 * ((8 if planar else 26) + 2)


def _spline_case(robot, n_ctrl=6, T=2.0, per_span=2, seed=6):
    sp = BSpline(3, n_ctrl, T)
    bp = sp.breakpoints
    edges = np.unique(np.concatenate([np.linspace(bp[i], bp[i + 1], per_span + 1)
                                      for i in range(len(bp) - 1)]))
    rng = np.random.default_rng(seed)
    P = robot.q0[None, :] + 0.15 * rng.standard_normal((n_ctrl, robot.nq))
    P[:, :robot.n_base] = robot.q0[:robot.n_base] + 0.02 * rng.standard_normal(
        (n_ctrl, robot.n_base))  # (world distances move with the base, unlike self-collision)
    return sp, edges, P


def test_polynomials_choice_and_jacobian_blocks(robot):
    planar = robot.base == "planar"
    world = _world(robot, planar)
    sp, edges, P = _spline_case(robot)
    ep = env.EnvironmentPolynomials(robot, sp, edges, 4, world)
    S = len(edges) - 1
    Call = ep.all_values(P)
    assert Call.shape == (S, 5, ep.layout.n_out)
    # interpolants against the exact rows along the spline
    t = np.linspace(0, sp.duration, 301)
    Q = np.asarray(sp.evaluate(P, t))
    assert np.max(np.abs(ep.inner.evaluate(Call, t) - ep.function(Q))) < 3e-4  # order 4
    # the separating-face rule at the guess: the face of largest lower bound
    from repro.bounds.bernstein import conversion_matrix

    T = conversion_matrix(4, np.diff(edges))
    mins = env.candidate_minima(ep, P, T)
    choice = env.separating_faces(mins)
    ep.set_choice(choice)
    box_rows = np.array([r.obstacle == "table" for r in ep.rows])
    assert np.all(choice[:, ~box_rows] == 0)
    assert len(np.unique(choice[:, box_rows])) > 1  # several faces separate
    C = ep.values(P)
    for s in range(S):
        for r in range(ep.n_rows)[::7]:
            o = ep.offset[r] + choice[s, r]
            assert np.array_equal(C[s, :, r], Call[s, :, o])
    # hysteresis: an imposed row keeps its face unless another proves `switch` more
    other = (choice + 1) % ep.count[None, :]
    keep = np.ones_like(choice, dtype=bool)
    kept = env.separating_faces(mins, other, keep, switch=10.0)
    assert np.array_equal(kept, other)
    moved = env.separating_faces(mins, other, keep, switch=0.0)
    better = np.take_along_axis(mins, other[..., None], 2)[..., 0] < mins.max(axis=2)
    assert np.array_equal(moved, np.where(better, choice, other))
    # Jacobian blocks of the imposed candidates against central differences
    C2, B = ep.jacobian_blocks(P)
    assert np.array_equal(C2, C)
    sr, sq = ep.support_entries
    rng = np.random.default_rng(5)
    dP = rng.standard_normal(P.shape)
    fd = fdiff.directional(ep.values, P, dP).reshape(C.shape)
    W = dP[ep.first_ctrl[:, None] + np.arange(sp.degree + 1)[None, :]]  # (S, d+1, nq)
    lin = np.zeros_like(C)
    np.add.at(lin.transpose(0, 2, 1), (slice(None), sr),
              np.einsum("skec,sce->sek", B, W[:, :, sq]))
    assert np.max(np.abs(lin - fd)) < 1e-6 * max(1.0, np.max(np.abs(fd)))
    # support: the base moves every sphere; nothing else outside the sphere's chain
    assert ep.support[:, :robot.n_base].all()
    # the exact distances: a box row's exact distance is >= its every face row
    Qs = np.asarray(sp.evaluate(P, edges[:-1]))
    ex = ep.exact(Qs)
    imp = ep.imposed(Qs, np.arange(S))
    assert np.all(imp <= ex + 1e-12)
    assert np.allclose(imp[:, ~box_rows], ex[:, ~box_rows], atol=1e-12)
    ex2, rows2 = env.exact_distances(robot, world, Qs)
    assert rows2 == ep.rows and np.array_equal(ex2, ex)


def test_curvature_matches_differences_of_the_gradient(hrp2):
    world = _world(hrp2)[:1]
    world = [obs.Box("table", 0.0, ("rwp_link", "re_link"), world[0].center, world[0].size,
                     world[0].rotation), obs.Sphere("ball", 0.0, ("rk_link",), (0.3, 0.0, 0.4),
                                                    0.1)]
    sp, edges, P = _spline_case(hrp2)
    ep = env.EnvironmentPolynomials(hrp2, sp, edges, 3, world)
    rng = np.random.default_rng(2)
    mu = rng.standard_normal((ep.n_intervals, 4, ep.n_rows))
    H = ep.curvature(P, mu)
    d = sp.degree + 1
    s = 3
    win = ep.first_ctrl[s] + np.arange(d)

    def grad(Pp):
        _, B = ep.jacobian_blocks(Pp)
        sr, sq = ep.support_entries
        g = np.zeros((d, hrp2.nq))
        for e, (r, j) in enumerate(zip(sr, sq, strict=True)):
            g[:, j] += np.einsum("k,kc->c", mu[s, :, r], B[s, :, e])
        return g.ravel()

    v = rng.standard_normal((d, hrp2.nq))
    dP = np.zeros_like(P)
    dP[win] = v
    fd = fdiff.directional(grad, P, dP, 1e-5)
    assert np.max(np.abs(H[s] @ v.ravel() - fd)) < 1e-5 * max(1.0, np.max(np.abs(fd)))


def test_bad_input_is_named(hrp2):
    with pytest.raises(InputError, match="unresolved"):
        env.environment_rows(hrp2, [_box()])
    with pytest.raises(NotFoundError, match="nope"):
        env.environment_rows(hrp2, [_box(("nope",))])
    sp, edges, P = _spline_case(hrp2)
    with pytest.raises(NotFoundError, match="polynomial"):
        env.EnvironmentPolynomials(hrp2, sp, edges, 3, [_box(("chest",))], "bernstein")
    ep = env.EnvironmentPolynomials(hrp2, sp, edges, 3, [_box(("chest",))])
    with pytest.raises(InputError, match="choice"):
        ep.set_choice(np.full((ep.n_intervals, ep.n_rows), 26))
    with pytest.raises(InputError, match="planar"):
        obs.from_planar("box", "t", center=[0, 0, 0], size=[1, 1])
