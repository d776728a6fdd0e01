"""The scene of a motion: primitives where the kinematics says, meshes within budget,
environment from the contacts, overlays matching the forces."""

from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
from scipy.spatial import ConvexHull

from repro import models, trajectory
from repro.viz import environment, motion, overlays, robot, samples
from repro.viz.scene import Box, Capsule, Cone, Sphere, world_triangles

ROOT = Path(__file__).resolve().parents[2] / "paper_results"
HRP2 = ROOT / "flexing/hrp2_taylor/trajectory.json"
WALL = ROOT / "2d_reach_wall/trajectory.json"
TALOS = ROOT / "flexing_full/talos_taylor/trajectory.json"


@pytest.fixture(scope="module")
def hrp2():
    tr = trajectory.load(HRP2)
    mf = samples.frames(tr, 5.0)
    return tr, mf, motion.build_scene(tr, 5.0, mf=mf)


def test_capsules_join_the_joint_origins(hrp2):
    """Every capsule's ends are joint origins (or contact/head frames) at every frame."""
    tr, mf, sc = hrp2
    m = mf.robot.model
    d = m.createData()
    k = mf.n // 2
    pin.framesForwardKinematics(m, d, mf.q[k])
    anchors = np.array([d.oMi[j].translation for j in range(1, m.njoints)] +
                        [d.oMf[i].translation for i in range(len(m.frames))])
    n_caps = 0
    for nd in sc.nodes:
        if nd.group != "robot":
            continue
        for shp, P in nd.shapes:
            if isinstance(shp, Capsule):
                M = nd.pose(k) @ P
                for end in (M[:3, 3], M[:3, 3] + shp.length * M[:3, 2]):
                    assert np.min(np.linalg.norm(anchors - end, axis=1)) < 1e-9
                n_caps += 1
    assert n_caps >= 20


def test_soles_on_the_floor_and_hands_touch_their_points(hrp2):
    tr, mf, sc = hrp2
    rb = mf.robot
    for nd in sc.nodes:
        if nd.group != "robot":
            continue
        for shp, P in nd.shapes:
            M = nd.pose(0) @ P
            if isinstance(shp, Box):  # sole box: bottom at z = 0, spans the corners
                V, _ = world_triangles(nd, shp, M)
                assert V[:, 2].min() == pytest.approx(0.0, abs=1e-6)
                assert V[:, 2].max() == pytest.approx(robot.SOLE_THICKNESS, abs=1e-6)
            if isinstance(shp, Sphere) and shp.radius == robot.HAND_RADIUS:
                hands = np.vstack([rb.contact_points(mf.q[0], c) for c in ("r_hand", "l_hand")])
                dist = np.min(np.linalg.norm(hands - M[:3, 3], axis=1))
                assert dist == pytest.approx(robot.HAND_RADIUS, abs=1e-9)


def test_table_under_the_hand_targets(hrp2):
    tr, mf, sc = hrp2
    env = environment.from_trajectory(tr)
    blocks = [e for e in env if isinstance(e, environment.Block)]
    assert len(blocks) == 1 and isinstance(env[0], environment.Floor)
    b = blocks[0]
    hands = np.array([c["targets"][0] for ph in tr.phases for c in ph["contacts"]
                      if "hand" in c["frame"]])
    top = b.center[2] + b.size[2] / 2
    assert top == pytest.approx(hands[:, 2].mean(), abs=1e-9)
    assert b.center[2] - b.size[2] / 2 == pytest.approx(0.0, abs=1e-9)
    for p in hands:
        assert np.all(np.abs(p[:2] - b.center[:2]) <= np.asarray(b.size[:2]) / 2 - 0.1)


def test_wall_behind_the_hand_target():
    tr = trajectory.load(WALL)
    b = [e for e in environment.from_trajectory(tr) if isinstance(e, environment.Block)]
    assert len(b) == 1
    R = np.asarray(b[0].rotation)
    target = np.asarray(tr.phases[1]["contacts"][1]["targets"][0])
    face = np.asarray(b[0].center) + R[:, 2] * b[0].size[2] / 2  # face along the normal -x
    assert R[:, 2] == pytest.approx([-1.0, 0.0, 0.0], abs=1e-12)
    assert face[0] == pytest.approx(target[0], abs=1e-9)
    corners = np.array([[sx, sy, sz] for sx in (-.5, .5) for sy in (-.5, .5) for sz in (-.5, .5)])
    z = (corners * b[0].size) @ R.T + b[0].center
    assert z[:, 2].min() == pytest.approx(0.0, abs=1e-9)
    assert z[:, 2].max() == pytest.approx(target[2] + environment.WALL_MARGIN, abs=1e-9)


def test_support_polygon_is_the_hull_of_the_soles(hrp2):
    tr, mf, sc = hrp2
    pts = np.vstack([np.asarray(c["targets"])[:, :2] for c in tr.phases[0]["contacts"]
                     if "sole" in c["frame"]])
    ref = ConvexHull(pts).volume  # area in 2D
    poly = overlays.support_polygon(mf.floor_polygons[0], planar=False)
    x, y = poly[:, 0], poly[:, 1]
    area = 0.5 * (x @ np.roll(y, -1) - y @ np.roll(x, -1))
    assert area == pytest.approx(ref, rel=1e-12) and area > 0
    nodes = [nd for nd in sc.nodes if nd.group == "support"]
    assert len(nodes) == 3 and all(np.array_equal(nd.visible, mf.phase == i)
                                   for i, nd in enumerate(nodes))


def test_arrows_and_cones_follow_the_forces(hrp2):
    tr, mf, sc = hrp2
    byname = {nd.name: nd for nd in sc.nodes}
    for c in mf.contacts:
        shaft, head = byname[f"forces/{c.key}/shaft"], byname[f"forces/{c.key}/head"]
        cone = byname[f"cones/{c.key}"]
        assert np.array_equal(shaft.visible, c.active) and np.array_equal(cone.visible,
                                                                          c.active)
        F = c.resultant
        for k in np.flatnonzero(c.active):
            tip = head.poses[k][:3, 3] + overlays.HEAD_LENGTH * head.pose(k)[:3, 2]
            base = shaft.poses[k][:3, 3]
            assert np.allclose(tip - base, F[k] * overlays.FORCE_SCALE, atol=1e-9)
            assert shaft.pose(k)[:3, 2] @ head.pose(k)[:3, 2] > 0
            assert np.allclose(base, c.application_point[k])
            shp = cone.shapes[0][0]
            assert isinstance(shp, Cone) and shp.radius / shp.height == pytest.approx(mf.mu)
            assert np.allclose(cone.poses[k][:3, 2], c.normals[k])


def test_talos_meshes_within_budget():
    rb = models.load("talos")
    full = robot.mesh_shapes("talos", None)
    dec = robot.mesh_shapes("talos", robot.MESH_BUDGET)
    count = lambda shapes: sum(len(s.triangles()[1]) for v in shapes.values() for s, _ in v
                               if type(s).__name__ == "Mesh")
    n_full, n_dec = count(full), count(dec)
    n_meshes = sum(type(s).__name__ == "Mesh" for v in dec.values() for s, _ in v)
    assert n_full > 100_000
    assert n_dec <= robot.MESH_BUDGET + n_meshes * robot.MIN_MESH_TRIANGLES
    # decimation keeps the robot's extent: bounding box of the meshes at q0 within 1 cm
    d = rb.model.createData()
    pin.forwardKinematics(rb.model, d, rb.q0)

    def box(shapes):
        P = np.vstack([world_triangles(None, s, d.oMi[j].homogeneous @ P)[0]
                       for j, v in shapes.items() for s, P in v])
        return np.stack([P.min(0), P.max(0)])

    assert np.allclose(box(full), box(dec), atol=0.01)


def test_scene_of_talos_uses_meshes():
    sc = motion.build_scene(trajectory.load(TALOS), 2.0)
    kinds = {type(s).__name__ for nd in sc.nodes if nd.group == "robot" for s, _ in nd.shapes}
    assert "Mesh" in kinds and "Capsule" not in kinds
