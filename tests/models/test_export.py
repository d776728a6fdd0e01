"""URDF export (repro.models.export): Pinocchio reloads the file and reproduces the source
model (mass matrix, gravity torques, frame placements) at random configurations."""

import xml.etree.ElementTree as ET

import numpy as np
import pinocchio as pin
import pytest

from repro import models
from repro.errors import InputError
from repro.models import base as _base
from repro.models import export

ROBOTS = ["hrp2", "hrp2_2d", "talos"]


def _sym(M):
    return np.triu(M) + np.triu(M, 1).T


def _perm(robot, m):
    """Index of each source coordinate in the exported model (joints matched by name)."""
    nb = robot.n_base
    return np.array(list(range(nb)) + [m.joints[m.getJointId(n)].idx_v
                                       for n in robot.joint_names])


def _rel(a, b):
    return float(np.max(np.abs(a - b)) / np.max(np.abs(b)))


@pytest.mark.parametrize("name", ROBOTS)
def test_round_trip_composite_root(name):
    robot = models.load(name)
    m = export.load_exported(export.to_urdf(robot), robot.base)
    assert m.nq == robot.nq and m.nv == robot.nv
    perm = _perm(robot, m)
    d0, d1 = robot.model.createData(), m.createData()
    rng = np.random.default_rng(7)
    for _ in range(5):
        q = robot.q0.copy()
        q[robot.n_base:] = rng.uniform(robot.lower, robot.upper)
        q[: robot.n_base] += 0.3 * rng.standard_normal(robot.n_base)
        q1 = np.empty_like(q)
        q1[perm] = q
        M0 = _sym(pin.crba(robot.model, d0, q))
        M1 = _sym(pin.crba(m, d1, q1))[np.ix_(perm, perm)]
        assert _rel(M1, M0) < 1e-9
        g0 = pin.computeGeneralizedGravity(robot.model, d0, q)
        g1 = pin.computeGeneralizedGravity(m, d1, q1)[perm]
        assert _rel(g1, g0) < 1e-9
        pin.framesForwardKinematics(robot.model, d0, q)
        pin.framesForwardKinematics(m, d1, q1)
        for f in robot.model.frames:
            if f.type == pin.FrameType.FIXED_JOINT or f.name == "universe":
                continue
            assert m.existFrame(f.name), f.name
            A = d0.oMf[robot.model.getFrameId(f.name)].homogeneous
            B = d1.oMf[m.getFrameId(f.name)].homogeneous
            assert np.max(np.abs(A - B)) < 1e-9 * max(1.0, np.abs(A).max()), f.name


@pytest.mark.parametrize("name", ["hrp2", "talos"])
def test_free_flyer_convention(name):
    """The stated convention: a free-flyer attached to the root link, the suite's state
    mapped by to_freeflyer, gives the source's mass matrix and gravity torques."""
    robot = models.load(name)
    m = export.load_exported(export.to_urdf(robot), "freeflyer")
    perm = _perm(robot, m)  # same v layout: 6 base + joints
    d0, d1 = robot.model.createData(), m.createData()
    rng = np.random.default_rng(3)
    for _ in range(3):
        q = robot.q0.copy()
        q[6:] = rng.uniform(robot.lower, robot.upper)
        q[3:6] = rng.uniform(-0.6, 0.6, 3)
        qff, _, _ = robot.to_freeflyer(q)
        q1 = qff.copy()
        q1[7 + perm[6:] - 6] = qff[7:]
        S = np.zeros((robot.nv, robot.nv))  # v_ff = S v
        S[:3, :3] = _base.base_rotation(*q[3:6]).T
        S[3:6, 3:6] = _base.angular_rate_matrix(*q[3:6])
        S[perm[6:], np.arange(6, robot.nv)] = 1.0
        M1 = _sym(pin.crba(m, d1, q1))
        assert _rel(S.T @ M1 @ S, _sym(pin.crba(robot.model, d0, q))) < 1e-9
        g1 = pin.computeGeneralizedGravity(m, d1, q1)
        assert _rel(S.T @ g1, pin.computeGeneralizedGravity(robot.model, d0, q)) < 1e-9


@pytest.mark.parametrize("name", ROBOTS)
def test_limits_and_collisions_written(name):
    robot = models.load(name)
    text = export.to_urdf(robot)
    root = ET.fromstring(text)
    joints = {j.get("name"): j for j in root.iter("joint")}
    for i, n in enumerate(robot.joint_names):
        lim = joints[n].find("limit")
        assert float(lim.get("lower")) == robot.lower[i]
        assert float(lim.get("upper")) == robot.upper[i]
        assert float(lim.get("effort")) == robot.torque_limit[i]
        assert float(lim.get("velocity")) == robot.velocity_limit[i]
    prims = export.collision_primitives(robot)
    assert len(list(root.iter("collision"))) == len(prims)
    assert "floating root convention" in text.split("<link", 1)[0]


def test_sole_box_bottom_holds_the_sole_corners():
    robot = models.load("hrp2")
    box = next(p for p in export.collision_primitives(robot) if p.name == "r_sole_box")
    corners = robot.contact("r_sole").points
    local = (corners - box.translation) @ box.rotation  # in the box axes
    np.testing.assert_allclose(np.abs(local[:, :2]), np.tile(box.size[:2], (4, 1)), atol=1e-12)
    np.testing.assert_allclose(local[:, 2], -box.size[2], atol=1e-12)  # bottom face
    hand = next(p for p in export.collision_primitives(robot) if p.name == "r_hand_sphere")
    assert np.linalg.norm(hand.translation - robot.contact("r_hand").points[0]) == \
        pytest.approx(export.HAND_RADIUS)


def test_write_urdf_refuses_a_directory(tmp_path):
    with pytest.raises(InputError, match="directory"):
        export.write_urdf(models.load("hrp2_2d"), tmp_path)
    p = export.write_urdf(models.load("hrp2_2d"), tmp_path / "hrp2_2d.urdf")
    assert pin.buildModelFromUrdf(str(p), _base.root_joint("planar")).nv == 9


@pytest.mark.parametrize("name", ["hrp2", "talos"])
def test_drake_loads_the_export(name):
    """A second parser (Drake's, optional group peers): same mass matrix and gravity."""
    pytest.importorskip("pydrake")
    from pydrake.math import RigidTransform, RotationMatrix
    from pydrake.multibody.parsing import Parser
    from pydrake.multibody.plant import MultibodyPlant

    robot = models.load(name)
    plant = MultibodyPlant(0.0)
    Parser(plant).AddModelsFromString(export.to_urdf(robot), "urdf")
    plant.Finalize()
    ctx = plant.CreateDefaultContext()
    rng = np.random.default_rng(5)
    d = robot.model.createData()
    for _ in range(3):
        q = robot.q0.copy()
        q[6:] = rng.uniform(robot.lower, robot.upper)
        q[3:6] = rng.uniform(-0.6, 0.6, 3)
        R = _base.base_rotation(*q[3:6])
        plant.SetFreeBodyPose(ctx, plant.GetBodyByName(export.root_link(robot)),
                              RigidTransform(RotationMatrix(R), q[:3]))
        S = np.zeros((plant.num_velocities(), robot.nv))  # Drake v = [ω_W, v_W, joints]
        S[0:3, 3:6] = R @ _base.angular_rate_matrix(*q[3:6])
        S[3:6, 0:3] = np.eye(3)
        for i, n in enumerate(robot.joint_names):
            j = plant.GetJointByName(n)
            j.set_angle(ctx, q[6 + i])
            S[j.velocity_start(), 6 + i] = 1.0
        M = S.T @ plant.CalcMassMatrix(ctx) @ S
        assert _rel(M, _sym(pin.crba(robot.model, d, q))) < 1e-9
        g = -S.T @ plant.CalcGravityGeneralizedForces(ctx)
        assert _rel(g, pin.computeGeneralizedGravity(robot.model, d, q)) < 1e-9
