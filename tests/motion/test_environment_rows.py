"""The robot–environment row family in the motion core (repro.motion.families.
EnvironmentRows through Transcription): Jacobian and curvature against central
differences, the per-obstacle margins, grid samples, the default frames, on both robot
kinds (hrp2_2d with a planar table box, hrp2)."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.sparse as sps

from repro.dynamics import obstacles as obs
from repro.dynamics.environment import separating_faces
from repro.errors import ScenarioError
from repro.motion import problem, scenario, solve, transcription
from repro.units import DISTANCE_UNIT
from tests.helpers import finite_differences as fdiff


def _scenario(name, method, env, **cons):
    raw = scenario.from_dict(scenario.load(scenario.scenario_dir() / name,
                                           quick=True).to_dict()).to_dict()
    raw["environment"] = env
    raw["constraints"].update({"method": method, "drift_continuation": [], **cons})
    return scenario.from_dict(raw)


PLANAR = [{"name": "table", "kind": "box", "center": [0.62, 0.30], "size": [0.40, 0.60],
           "margin": 0.01},
          {"name": "ball", "kind": "sphere", "center": [0.0, 1.6], "radius": 0.1,
           "frames": ["chest"]}]
SPATIAL = [{"name": "table", "kind": "box", "center": [0.48, 0.0, 0.30],
            "size": [0.60, 1.20, 0.60], "margin": 0.0},
           {"name": "wall", "kind": "plane", "point": [-0.4, 0.0, 0.0],
            "normal": [1.0, 0.0, 0.0], "margin": 0.02, "frames": ["waist", "chest"]}]


@pytest.fixture(scope="module", params=["2d", "3d"])
def case(request):
    if request.param == "2d":
        sc = _scenario("2d-flexing.toml", "chebyshev", PLANAR)
    else:
        sc = _scenario("flexing-hrp2-table.toml", "chebyshev", SPATIAL)
    return problem.build(sc)


def _transcription(prob):
    mins = solve.environment_minima(prob, prob.x0)
    prob.environment.set_choice(separating_faces(mins))
    act = np.ones(mins.shape[:2], dtype=bool)
    return transcription.Transcription(prob, None, environment_active=act)


def test_rows_jacobian_and_curvature(case):
    prob = case
    tr = _transcription(prob)
    f = tr.by_name["environment"]
    sl = tr.slices["environment"]
    env = prob.environment
    S, k = prob.n_intervals, prob.order + 1
    assert f.n_rows == S * k * env.n_rows
    # bounds: each obstacle's margin, in cm
    lab = f.labels()
    margin = {"table": PLANAR[0]["margin"] if prob.robot.base == "planar" else 0.0,
              "ball": 0.0, "wall": 0.02}
    want = np.array([margin[o.split("~")[0]] for o in lab["output"]]) / DISTANCE_UNIT
    assert np.allclose(f.lb, want) and np.all(np.isinf(f.ub))
    x = tr.x_of(prob.x0)
    rng = np.random.default_rng(4)
    x = x + 0.02 * rng.standard_normal(x.size)
    out = tr.evaluate(x, True)
    J = sps.csc_array((out["jac"], tr.indices, tr.indptr), shape=(tr.ng, tr.nx))
    # the rows: the Bernstein coefficients of the imposed candidates, in cm
    ev = tr.evaluation(x, False)
    C = env.values(ev.P)
    B = f.T
    ref = np.einsum("ikm,ikr->imr", B, C) / DISTANCE_UNIT
    assert np.allclose(out["g"][sl], ref.ravel(), atol=1e-12)
    dx = rng.standard_normal(x.size)
    fd = fdiff.directional(lambda z: tr.evaluate(z, False)["g"][sl], x, dx)
    assert np.max(np.abs((J @ dx)[sl] - fd)) < 1e-6 * max(1.0, np.max(np.abs(fd)))
    # curvature Σ λ ∇² g of the environment rows against differences of Jᵀ λ
    lam = np.zeros(tr.ng)
    lam[sl] = rng.standard_normal(f.n_rows)
    H = tr.constraint_hessian(x, lam)

    def jt(xx):
        o = tr.evaluate(xx, True)
        return sps.csc_array((o["jac"], tr.indices, tr.indptr), shape=(tr.ng, tr.nx)).T @ lam

    fdh = (jt(x + 1e-5 * dx) - jt(x - 1e-5 * dx)) / 2e-5
    assert np.max(np.abs(H @ dx - fdh)) < 1e-4 * max(1.0, np.max(np.abs(fdh)))
    assert np.max(np.abs(H @ dx)) > 1e-3  # the rows are curved (spheres, the base's yaw)


def test_default_frames_and_surfaces(case):
    prob = case
    table = next(o for o in prob.obstacles if o.name == "table")
    robot = prob.robot
    # the hands touch the table top (targets on its face) in 3D: their joints' spheres are
    # not kept away; every other collision-sphere frame is
    from repro.dynamics.environment import sphere_joint

    hand = [c.frame for c in prob.contacts.values() if "hand" in c.frame]
    on_top = [h for h in hand if np.all(np.abs(obs.signed_distance(
        table, next(c for c in prob.contacts.values() if c.frame == h).targets, 0.0)) < 1e-3)]
    skip = {sphere_joint(robot, robot.contact(h).frame) for h in on_top}
    assert table.frames == tuple(f for f in robot.collision_spheres
                                 if sphere_joint(robot, f) not in skip)
    if robot.base != "planar":
        assert len(on_top) == 2 and len(table.frames) < len(robot.collision_spheres)


def test_grid_samples_are_the_exact_face_rows(hrp2):
    sc = _scenario("flexing-hrp2-table.toml", "grid", SPATIAL, grid_samples=13)
    prob = problem.build(sc)
    tr = _transcription(prob)
    f = tr.by_name["environment"]
    env = prob.environment
    assert f.n_rows == 13 * env.n_rows
    x = tr.x_of(prob.x0)
    g = tr.evaluate(x, False)["g"][tr.slices["environment"]]
    Q = np.asarray(prob.spline.evaluate(prob.x0, env.times))
    ref = env.imposed(Q, np.arange(13)) / DISTANCE_UNIT
    assert np.allclose(g, ref.ravel(), atol=1e-12)


def test_a_surface_off_its_targets_is_named():
    env = [dict(SPATIAL[0], center=[0.48, 0.0, 0.28])]  # top at 0.58 m, hands at 0.60 m
    with pytest.raises(ScenarioError, match=r"contacts.r_hand.surface: the targets are "
                                            r"0.02 m off table.top"):
        problem.build(_scenario("flexing-hrp2-table.toml", "chebyshev", env))


def test_margin_quantity_encloses_the_rows(case):
    """The taylor_model quantity of the environment rows: the imposed rows on each
    interval, and rigorous bounds of (rows − their polynomial) that hold at dense times."""
    from types import SimpleNamespace

    from repro.motion import margins

    prob = case
    tr = _transcription(prob)
    env = prob.environment
    sol = SimpleNamespace(P=prob.x0, extras={"x": tr.x_of(prob.x0)})
    q = next(q for q in margins.quantities(prob, tr) if q.family == "environment")
    f = q.function(sol)
    t = np.linspace(0.0, prob.scenario.duration, 97)
    Q = np.asarray(prob.spline.evaluate(prob.x0, t))
    iv = margins._interval_index(prob.edges, t)
    assert np.allclose(f(t), env.imposed(Q, iv), atol=1e-12)
    C = q.coefficients(sol)
    lo, hi = margins.polynomial_margin(f, prob.edges, C, prob.order)
    assert np.all(np.isfinite(lo)) and np.all(np.isfinite(hi))
    p = env.evaluate(C, t)
    r = f(t) - p
    assert np.all(r >= lo[iv] - 1e-12) and np.all(r <= hi[iv] + 1e-12)
    assert np.max(hi - lo) < 1e-2  # the interpolation error: small, not vacuous
    g, lower, upper = q.certificate(sol)
    margin = np.array([row.margin for row in env.rows])
    assert lower == 0.0 and upper is None
    assert np.allclose(g(t), f(t) - margin, atol=1e-15)
