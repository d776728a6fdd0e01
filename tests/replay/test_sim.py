"""The MuJoCo model against Pinocchio, the state maps, the environment from contacts."""

from types import SimpleNamespace

import mujoco
import numpy as np
import pytest

from repro import models
from repro.errors import InputError
from repro.replay import environment, sim

EMPTY = environment.Environment((), ())


@pytest.mark.parametrize("name", ["hrp2", "hrp2_2d", "talos"])
def test_mujoco_equals_pinocchio(name):
    """Mass matrix, gravity torques and bias forces at 10 seeded random states."""
    sm = sim.build(models.load(name), EMPTY)
    err = sim.check_against_pinocchio(sm, n=10, seed=0)
    assert err["mass_matrix"] < 1e-9
    assert err["gravity"] < 1e-9
    assert err["bias"] < 1e-9


def test_check_detects_a_wrong_model():
    """The check is not vacuous: a 1 % heavier link in MuJoCo is seen."""
    sm = sim.build(models.load("hrp2_2d"), EMPTY)
    sm.model.body_mass[3] *= 1.01
    mujoco.mj_setConst(sm.model, mujoco.MjData(sm.model))
    err = sim.check_against_pinocchio(sm, n=3, seed=0)
    assert err["mass_matrix"] > 1e-4 and err["gravity"] > 1e-4


def test_talos_from_its_own_urdf():
    sm = sim.build(models.load("talos"), EMPTY)
    assert sm.urdf_origin.startswith("talos_reduced.urdf")
    assert sm.model.nu == models.load("talos").n_actuated


@pytest.mark.parametrize("name", ["hrp2", "hrp2_2d"])
def test_state_round_trip(name):
    robot = models.load(name)
    sm = sim.build(robot, EMPTY)
    for q, v in sim.random_states(robot, 4, seed=1):
        qpos, qvel = sim.to_mujoco(sm, q, v)
        q2, v2 = sim.from_mujoco(sm, qpos, qvel)
        np.testing.assert_allclose(q2, q, atol=1e-12)
        np.testing.assert_allclose(v2, v, atol=1e-12)


def test_settings_refuse_bad_values():
    with pytest.raises(InputError, match="dt"):
        sim.SimSettings(dt=0.0)
    with pytest.raises(InputError, match="mu"):
        sim.SimSettings(mu=-0.1)
    with pytest.raises(InputError, match="mass_scale"):
        sim.SimSettings(mass_scale=3.0)
    with pytest.raises(InputError, match="integrator"):
        sim.SimSettings(integrator="leapfrog")


def _c(key, targets, normal):
    return SimpleNamespace(key=key, targets=np.atleast_2d(targets), normal=np.asarray(normal))


def test_environment_from_contacts():
    feet = _c("feet", [[0.0, 0.1, 0.0], [0.1, 0.1, 0.0]], [0, 0, 1])
    rh = _c("r_hand", [[0.46, -0.22, 0.6]], [0, 0, 1])
    lh = _c("l_hand", [[0.46, 0.22, 0.6]], [0, 0, 1])
    wall = _c("w", [[0.5, 0.0, 1.0]], [-1, 0, 0])
    env = environment.from_contacts([feet, rh, lh, wall])
    assert env.floor_contacts == ("feet",)
    table, w = env.slabs
    assert table.contacts == ("r_hand", "l_hand")
    assert table.face_offset == pytest.approx(0.6)
    m = environment.SLAB_MARGIN
    # the top face covers the targets with the margin (half extents in its plane)
    assert sorted(table.half_size[:2]) == pytest.approx(sorted([m, 0.22 + m]))
    assert np.allclose(table.normal, [0, 0, 1])
    assert w.face_offset == pytest.approx(-0.5)  # n . x = -0.5 on the face x = 0.5
    assert np.allclose(w.center[0], 0.5 + environment.SLAB_THICKNESS / 2)
    with pytest.raises(InputError, match="unit normal"):
        environment.from_contacts([_c("bad", [[0, 0, 0]], [0, 0, 2])])
