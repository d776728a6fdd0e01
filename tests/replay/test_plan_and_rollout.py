"""The plan adapter and replays whose outcome is known independently."""

from pathlib import Path

import mujoco
import numpy as np
import pytest

from repro.replay import executors as ex
from repro.replay import rollout as ro
from repro.replay import scene, sim
from repro.replay.plan import hold, load_plan
from repro.replay.wbqp import WholeBodyQP

ROOT = Path(__file__).resolve().parents[2]
CERT_2D = ROOT / "paper_results/motion_2d/trajectories/" \
    "2d-reach-wall_taylor_model_order4_intervals_per_span2"
HRP2 = ROOT / "paper_results/flexing/hrp2_taylor"


@pytest.fixture(scope="module")
def plan2d():
    return load_plan(CERT_2D)


def test_plan_is_the_verification_at_1khz(plan2d):
    from repro.trajectory import load
    from repro.verification.verify import sample

    s = sample(load(CERT_2D), 1000.0)
    assert plan2d.n == int(round(plan2d.duration * 1000)) + 1
    np.testing.assert_allclose(np.diff(plan2d.t), 1e-3, atol=1e-12)
    # a sample away from the switches is the verification's sample at that time
    k = 300
    i = int(np.argmin(np.abs(s.t - plan2d.t[k])))
    np.testing.assert_allclose(plan2d.tau[k], s.gamma[i], rtol=0, atol=1e-12)
    np.testing.assert_allclose(plan2d.q[k], s.q[i], atol=1e-15)


def test_socp_equals_closed_form_inside_the_cones(plan2d):
    """Both minimise Eq. 9's cost; where the closed form is admissible (a certified
    motion) the exact-cone optimum is the same force (a second solver)."""
    fn = plan2d.normal_cf()
    ok = np.isfinite(plan2d.fn_socp)
    assert ok.sum() > 100 and plan2d.socp_infeasible == 0
    assert np.max(np.abs(plan2d.fn_socp[ok] - fn[ok])) < 0.05


@pytest.mark.parametrize("path", [CERT_2D, HRP2])
def test_plan_torques_and_forces_are_an_equilibrium_in_mujoco(path):
    """At the first sample (rest), the plan's torques with its closed-form forces applied
    at the contact points (no floor) give zero acceleration in MuJoCo: torque mapping,
    force signs and contact points agree between plan and simulator."""
    p = load_plan(path)
    sm = scene.build(p)
    m, d = sm.model, mujoco.MjData(sm.model)
    m.opt.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_CONTACT)
    d.qpos[:], d.qvel[:] = sim.to_mujoco(sm, p.q[0], p.v[0])
    d.ctrl[sm.actuator] = p.tau[0]
    mujoco.mj_forward(m, d)
    for key, c in p.contacts.items():
        for j, sid in enumerate(sm.contact_sites[c.frame]):
            mujoco.mj_applyFT(m, d, p.force_points[key][0, j], np.zeros(3),
                              d.site_xpos[sid].copy(), int(m.site_bodyid[sid]),
                              d.qfrc_applied)
    mujoco.mj_forward(m, d)
    assert np.abs(p.a[0]).max() == 0.0
    assert np.abs(d.qacc).max() < 1e-8


@pytest.mark.slow
def test_static_posture_held_by_ff_pd(plan2d):
    """The plan's first posture with its gravity torques, held 1 s by FF + PD, stays put."""
    p = hold(plan2d, 0, 1.0)
    r = ro.rollout(p, scene.build(p), ex.FeedForwardPD(p))
    assert not r.fell and r.steps == p.n - 1
    nb = p.robot.n_base
    assert np.abs(r.q[:, nb:] - p.q[1:, nb:]).max() < 0.02        # [rad]
    assert np.abs(r.q[:, :2] - p.q[1:, :2]).max() < 0.005         # [m]
    sole = p.contacts["feet"].frame
    assert np.sum(r.slide_speed[sole]) * p.dt < 0.002              # [m]
    # the floor carries the weight
    fz = r.force[sole][-200:, 2].mean()
    assert fz == pytest.approx(p.robot.total_mass * 9.81, rel=0.02)


@pytest.mark.slow
def test_zero_torques_fall(plan2d):
    p = hold(plan2d, 0, 1.5)
    r = ro.rollout(p, scene.build(p), ex.ZeroTorque(p))
    assert r.fell and r.fall_time < 1.5


@pytest.mark.slow
def test_feed_forward_alone_diverges_and_qp_tracks(plan2d):
    """Open loop, the plan's own torques do not keep the robot up (an unstable
    equilibrium plus the soft contacts' settling); the QP tracks the certified motion."""
    sm = scene.build(plan2d)
    ff = ro.rollout(plan2d, sm, ex.FeedForward(plan2d))
    assert ff.fell
    qp = WholeBodyQP(plan2d)
    r = ro.rollout(plan2d, sm, qp, ro.RolloutSettings(surfaces="phase-gated"))
    assert not r.fell and r.steps == plan2d.n - 1
    err = np.linalg.norm(r.base_pos[:, [0, 2]] - plan2d.q[1:, :2], axis=1)
    assert err.max() < 0.01
    hand = plan2d.contacts["hands"]
    on = plan2d.active[1:, plan2d.keys.index("hands")].copy()
    k0, k1 = np.flatnonzero(on)[[0, -1]]
    on[k0:k0 + 50] = on[k1 - 49:k1 + 1] = False  # touch-down and lift-off transients
    fn = r.force[hand.frame][on] @ hand.normal
    fn_plan = plan2d.normal_cf()[1:][on, plan2d.keys.index("hands")]
    assert np.sqrt(np.mean((fn - fn_plan) ** 2)) < 0.1 * fn_plan.mean()


def test_rollout_settings_refuse_bad_values():
    from repro.errors import InputError

    with pytest.raises(InputError, match="delay_steps"):
        ro.RolloutSettings(delay_steps=-1)
    with pytest.raises(InputError, match="surfaces"):
        ro.RolloutSettings(surfaces="ghost")
