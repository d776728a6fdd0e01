"""Tests of repro.models: published facts, limit tables, nq == nv, the free-flyer
cross-check of the composite base, the 2D reduction against the 3D model."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pinocchio as pin
import pytest

import repro.models as models
from repro.errors import InputError, NotFoundError
from repro.models import base as mbase
from repro.models import hrp2_tables

#: The public HRP-2 facts (quantity, value, unit, source), in the repository: the model
#: must carry every limit and dimension of it (repro/models/data/HRP2_SOURCES.md).
PUBLIC = pd.read_csv(hrp2_tables.PUBLIC_CSV).set_index("quantity")


def _pub(quantity: str) -> float:
    return float(PUBLIC.at[quantity, "value"])


@pytest.fixture(scope="module", params=["hrp2", "hrp2_2d", "talos"])
def robot(request):
    return models.load(request.param)


def test_names_and_unknown_model():
    assert models.builtins() == ["g1", "go2", "hrp2", "hrp2_2d", "icub", "talos"]
    assert set(models.builtins()) <= set(models.names())
    with pytest.raises(NotFoundError) as e:
        models.load("hrp3")
    for n in models.names():
        assert n in str(e.value)
    assert models.load("hrp2") is models.load("hrp2")  # cached


def test_nq_equals_nv(robot):
    assert robot.model.nq == robot.model.nv == robot.n_base + robot.n_actuated
    assert robot.freeflyer_model.nq == robot.freeflyer_model.nv + 1
    assert robot.q0.shape == (robot.nq,)
    assert robot.in_limits(robot.q0)
    # composite joint integrates by addition: v is dq/dt
    rng = np.random.default_rng(3)
    v = rng.standard_normal(robot.nv)
    q1 = pin.integrate(robot.model, robot.q0, 1e-3 * v)
    assert np.allclose(q1, robot.q0 + 1e-3 * v, atol=1e-15)


def test_unknown_frame_and_contact(robot):
    with pytest.raises(NotFoundError) as e:
        robot.frame_id("no_such_frame")
    assert robot.model.frames[1].name in str(e.value)
    with pytest.raises(NotFoundError) as e:
        robot.contact("no_such_contact")
    for c in robot.contact_frames:
        assert c in str(e.value)
    with pytest.raises(NotFoundError):
        robot.joint_index("no_such_joint")
    with pytest.raises(InputError):
        robot.com(np.zeros(robot.nq + 1))
    with pytest.raises(InputError):
        robot.com(np.full(robot.nq, np.nan))


def test_hrp2_mass_and_height():
    r = models.load("hrp2")
    assert abs(r.total_mass - _pub("robot.total_mass")) <= 0.005 * 58.0
    q = r.make_q(np.zeros(r.n_actuated), base=np.zeros(6))
    top = r.frame_placement(q, "head_top").translation[2]
    sole = r.frame_placement(q, "r_sole").translation[2]
    assert abs((top - sole) - _pub("robot.height")) < 0.01
    # the public half-sitting base height puts the soles on the floor (z = 0)
    for s in ("r_sole", "l_sole"):
        assert abs(r.frame_placement(r.q0, s).translation[2]) < 1e-4


def test_public_table_is_sourced_and_complete():
    assert list(PUBLIC.columns) == ["value", "unit", "source"]
    assert PUBLIC.index.is_unique
    assert PUBLIC["source"].str.len().gt(10).all()          # every fact names its source
    assert PUBLIC["unit"].notna().all()
    names = hrp2_tables.public_facts().index
    joints = [q.split(".")[1] for q in names if q.startswith("joint.") and q.endswith(".lower")]
    assert len(joints) == _pub("robot.actuated_joints") == 30
    for j in joints:
        assert _pub(f"joint.{j}.lower") < _pub(f"joint.{j}.upper")
        assert f"joint.{j}.gear_ratio" in names


def test_hrp2_limit_table_matches_public_data():
    """Every public joint limit and gear ratio is what the built model (and its table) carries."""
    r = models.load("hrp2")
    joints = [q.split(".")[1] for q in PUBLIC.index if q.startswith("joint.")
              and q.endswith(".lower")]
    assert r.joint_names == joints
    lower = np.array([_pub(f"joint.{j}.lower") for j in joints])
    upper = np.array([_pub(f"joint.{j}.upper") for j in joints])
    assert np.array_equal(r.lower, lower)
    assert np.array_equal(r.upper, upper)
    # Pinocchio's model carries the same limits
    assert np.array_equal(r.model.lowerPositionLimit[6:], lower)
    assert np.array_equal(r.model.upperPositionLimit[6:], upper)
    assert np.array_equal(r.model.effortLimit[6:], r.torque_limit)
    csv = pd.read_csv(hrp2_tables.JOINTS_CSV)
    assert list(csv.columns[:7]) == ["joint", "axis", "lower", "upper", "velocity_limit",
                                     "torque_limit", "gear_ratio"]
    assert np.array_equal(csv["gear_ratio"], [_pub(f"joint.{j}.gear_ratio") for j in joints])
    assert csv["source"].str.contains("position: public").all()
    assert csv["source"].str.contains("torque: estimate").all()
    assert (csv["torque_limit"] > 0).all() and (csv["velocity_limit"] > 0).all()


def test_hrp2_dimensions_match_public_data():
    """Every public dimension, measured on the built Pinocchio model (not read from a table)."""
    r = models.load("hrp2")
    m, d = r.model, r.model.createData()
    q = r.make_q(np.zeros(r.n_actuated), base=np.zeros(6))
    pin.framesForwardKinematics(m, d, q)

    def at(frame):
        return d.oMf[m.getFrameId(frame)].translation

    for s, sign in (("r", -1.0), ("l", 1.0)):
        waist = at("waist")
        assert at(f"{s}hy")[1] - waist[1] == pytest.approx(sign * _pub("leg.waist_to_hip_y"))
        assert at(f"{s}hr")[1] - at(f"{s}hy")[1] == pytest.approx(sign * _pub("leg.hip_offset_y"))
        assert np.linalg.norm(at(f"{s}k") - at(f"{s}hp")) == pytest.approx(
            _pub("leg.femur_length"))
        assert np.linalg.norm(at(f"{s}ap") - at(f"{s}k")) == pytest.approx(
            _pub("leg.tibia_length"))
        assert at(f"{s}ar")[2] - at(f"{s}_sole")[2] == pytest.approx(_pub("foot.ankle_height"))
        assert np.linalg.norm(at(f"{s}e") - at(f"{s}sy")) == pytest.approx(
            _pub("arm.upper_arm_length"))
        assert np.linalg.norm(at(f"{s}wy") - at(f"{s}e")) == pytest.approx(
            _pub("arm.forearm_length"))
        pts = r.contact(f"{s}_sole").points
        assert np.ptp(pts[:, 0]) == pytest.approx(_pub("foot.sole_length"))
        assert np.ptp(pts[:, 1]) == pytest.approx(_pub("foot.sole_width"))
        assert -pts[:, 0].min() == pytest.approx(_pub("foot.ankle_x_in_foot_box"))
        outer = -pts[:, 1].min() if s == "r" else pts[:, 1].max()
        assert outer == pytest.approx(_pub("foot.ankle_y_in_foot_box"))
    assert r.total_mass == pytest.approx(_pub("robot.total_mass"), rel=0.005)
    assert at("head_top")[2] - at("r_sole")[2] == pytest.approx(_pub("robot.height"), abs=0.01)


def test_hrp2_half_sitting_and_contact_match_public_data():
    r = models.load("hrp2")
    assert r.mu == _pub("contact.mu")
    assert r.q0[2] == _pub("half_sitting.base_z")
    q = dict(zip(r.joint_names, r.q0[r.n_base:], strict=True))
    for s in ("r", "l"):
        for j in ("hy", "hr", "hp", "k", "ap", "ar"):
            assert q[s + j] == _pub(f"half_sitting.leg_{j}"), s + j
        for j in ("sp", "sr", "sy", "e", "wy", "wp", "h"):
            v = _pub(f"half_sitting.right_arm_{j}")
            assert q[s + j] == (-v if (s == "l" and j == "sr") else v), s + j
    for j in ("ty", "tp", "hy", "hp"):
        assert q[j] == _pub("half_sitting.chest_and_head")


def test_hrp2_tables_regenerate_identically(tmp_path):
    """The committed CSVs are exactly what the documented estimation method computes."""
    hrp2_tables.generate(tmp_path)
    for name in ("hrp2_joints.csv", "hrp2_links.csv", "hrp2_geometry.csv"):
        assert (tmp_path / name).read_text() == (hrp2_tables.DATA_DIR / name).read_text(), name


def test_hrp2_links_sum_to_58_and_follow_jvrc_fractions():
    lk = pd.read_csv(hrp2_tables.LINKS_CSV)
    assert lk["mass"].sum() == pytest.approx(58.0, rel=1e-6)
    jv = hrp2_tables.jvrc_model()
    jv_mass = sum(I.mass for I in jv.inertias)
    thigh = jv.inertias[jv.getJointId("R_HIP_Y")].mass
    assert lk.set_index("body").loc["rhp", "mass"] == pytest.approx(thigh * 58.0 / jv_mass)


def test_talos_mass_limits_from_urdf():
    import example_robot_data as erd

    from repro.models import talos

    r = models.load("talos")
    assert r.total_mass == pytest.approx(talos.urdf_total_mass(), rel=1e-9)
    ref = erd.load("talos").model
    for i, n in enumerate(r.joint_names):
        iv = ref.joints[ref.getJointId(n)].idx_v
        assert r.torque_limit[i] == ref.effortLimit[iv]
        assert r.velocity_limit[i] == ref.velocityLimit[iv]
        assert r.lower[i] == ref.lowerPositionLimit[ref.joints[ref.getJointId(n)].idx_q]
    assert "gripper_left_joint" not in r.joint_names and r.n_actuated == 30


def _random_state(robot, rng):
    q = robot.q0.copy()
    q[robot.n_base:] = rng.uniform(robot.lower, robot.upper)
    q[: robot.n_base] += 0.3 * rng.standard_normal(robot.n_base)
    return q, rng.standard_normal(robot.nv), rng.standard_normal(robot.nv)


def test_freeflyer_mapping_is_the_time_derivative(robot):
    """v_ff and a_ff from to_freeflyer equal finite differences of the mapped motion."""
    rng = np.random.default_rng(11)
    ff = robot.freeflyer_model
    for _ in range(5):
        q, v, a = _random_state(robot, rng)
        h = 1e-6

        def qff(t, q=q, v=v, a=a):
            return robot.to_freeflyer(q + t * v + 0.5 * t * t * a)[0]

        def vff(t, q=q, v=v, a=a):
            return robot.to_freeflyer(q + t * v + 0.5 * t * t * a, v + t * a)[1]

        _, v_ff, a_ff = robot.to_freeflyer(q, v, a)
        fd_v = pin.difference(ff, qff(-h), qff(h)) / (2 * h)
        fd_a = (vff(h) - vff(-h)) / (2 * h)
        assert np.allclose(v_ff, fd_v, atol=1e-7)
        assert np.allclose(a_ff, fd_a, atol=1e-6)


def test_freeflyer_and_composite_give_same_dynamics(robot):
    """Same joint torques and base spatial force; composite base rows = Jᵀ · wrench."""
    rng = np.random.default_rng(2026)
    m, ff = robot.model, robot.freeflyer_model
    d, dff = m.createData(), ff.createData()
    nb = robot.n_base
    for _ in range(20):
        q, v, a = _random_state(robot, rng)
        qf, vf, af = robot.to_freeflyer(q, v, a)
        tau = pin.rnea(m, d, q, v, a)
        tf = pin.rnea(ff, dff, qf, vf, af)
        scale = np.abs(tf).max()
        assert np.allclose(tau[nb:], tf[6:], atol=1e-10 * scale)
        assert np.allclose(d.f[1].vector, dff.f[1].vector, atol=1e-10 * scale)
        # power equivalence: v_ff[:6] = J q̇_base  =>  tau_base = Jᵀ f_base
        if robot.base == "spatial":
            R = mbase.base_rotation(*q[3:6])
            E = mbase.angular_rate_matrix(*q[3:6])
            J = np.block([[R.T, np.zeros((3, 3))], [np.zeros((3, 3)), E]])
        else:
            R = mbase.base_rotation(0.0, 0.0, q[2])
            E = mbase.angular_rate_matrix(0.0, 0.0, q[2])
            J = np.zeros((6, 3))
            J[:3, 0], J[:3, 1], J[3:, 2] = R.T[:, 0], R.T[:, 2], E[:, 2]
        assert np.allclose(tau[:nb], J.T @ tf[:6], atol=1e-10 * scale)


def test_euler_angles_roundtrip():
    rng = np.random.default_rng(5)
    for _ in range(50):
        yaw, roll, pitch = rng.uniform(-3, 3), rng.uniform(-1.5, 1.5), rng.uniform(-3, 3)
        R = mbase.base_rotation(yaw, roll, pitch)
        ref = (pin.SE3(pin.utils.rotate("z", yaw), np.zeros(3))
               * pin.SE3(pin.utils.rotate("x", roll), np.zeros(3))
               * pin.SE3(pin.utils.rotate("y", pitch), np.zeros(3))).rotation
        assert np.allclose(R, ref)
        assert np.allclose(mbase.base_rotation(*mbase.angles_from_rotation(R)), R)
        assert abs(np.linalg.det(mbase.angular_rate_matrix(yaw, roll, pitch))
                   - np.cos(roll)) < 1e-12
    with pytest.raises(InputError):
        mbase.angles_from_rotation(mbase.base_rotation(0.3, np.pi / 2, 0.2))


def test_hrp2_2d_matches_symmetric_sagittal_3d_motion():
    """The lumped 2D model equals the 3D model moving symmetrically in the sagittal plane:
    same CoM (x, z), 2D torque = sum of the left and right 3D torques."""
    r3, r2 = models.load("hrp2"), models.load("hrp2_2d")
    assert r2.total_mass == pytest.approx(r3.total_mass, rel=1e-12)
    pairs = {"hip": ("rhp", "lhp"), "knee": ("rk", "lk"), "ankle": ("rap", "lap"),
             "chest": ("tp",), "shoulder": ("rsp", "lsp"), "elbow": ("re", "le")}
    rng = np.random.default_rng(7)
    d3, d2 = r3.model.createData(), r2.model.createData()
    for _ in range(10):
        q2, v2, a2 = _random_state(r2, rng)

        def lift(x2):
            x3 = np.zeros(r3.nq)
            x3[[0, 2, 5]] = x2[:3]
            for k, j in enumerate(r2.joint_names):
                for j3 in pairs[j]:
                    x3[r3.q_index(j3)] = x2[3 + k]
            return x3

        q3, v3, a3 = lift(q2), lift(v2), lift(a2)
        c3 = r3.com(q3)
        c2 = r2.com(q2)
        assert np.allclose(c3[[0, 2]], c2[[0, 2]], atol=1e-12)
        t3 = pin.rnea(r3.model, d3, q3, v3, a3)
        t2 = pin.rnea(r2.model, d2, q2, v2, a2)
        for k, j in enumerate(r2.joint_names):
            s = sum(t3[r3.q_index(j3)] for j3 in pairs[j])
            assert t2[3 + k] == pytest.approx(s, abs=1e-9 * np.abs(t3).max())
        # base rows: planar x, z forces and pitch moment
        assert np.allclose(t2[:3], t3[[0, 2, 5]], atol=1e-9 * np.abs(t3).max())
    # limits of the lumped pairs
    for k, j in enumerate(r2.joint_names):
        idx = [r3.joint_index(j3) for j3 in pairs[j]]
        assert r2.torque_limit[k] == pytest.approx(r3.torque_limit[idx].sum())
        assert r2.lower[k] == max(r3.lower[idx]) and r2.upper[k] == min(r3.upper[idx])


def test_contact_frames_and_spheres(robot):
    for c in robot.contact_frames.values():
        assert c.points.ndim == 2 and c.points.shape[1] == 3
        assert np.isclose(np.linalg.norm(c.normal), 1.0)
        assert robot.model.frames[c.frame_id].name == c.frame
    for frame, spheres in robot.collision_spheres.items():
        robot.frame_id(frame)
        assert all(r > 0 for _, r in spheres)
    if robot.base == "spatial":
        # sole rectangles: published sizes
        pts = robot.contact("r_sole").points
        size = pts.max(axis=0) - pts.min(axis=0)
        expected = {"hrp2": (0.2172, 0.138), "talos": (0.21, 0.13)}[robot.name]
        assert np.allclose(size[:2], expected)


@pytest.mark.slow
def test_models_experiment_quick(tmp_path):
    """Quick run of the `models` experiment: tables and figures written, numbers real."""
    from repro import studies

    summary = studies.run("models", out=tmp_path, quick=True, show_progress=False)
    res = tmp_path / "paper_results" / "models_quick"
    df = pd.read_csv(res / "results.csv").set_index("robot")
    r = models.load("hrp2")
    assert df.loc["hrp2", "total_mass_kg"] == pytest.approx(r.total_mass)
    assert df.loc["hrp2", "nq"] == df.loc["hrp2", "nv"] == 36
    assert df.loc["hrp2_2d", "nq"] == 9
    assert abs(summary["hrp2"]["height_m"] - 1.54) < 0.01
    params = pd.read_csv(res / "hrp2_parameters.csv")
    assert {"kind", "name", "quantity", "value", "unit", "source"} <= set(params.columns)
    tq = params[(params.quantity == "torque_limit")].set_index("name")["value"]
    assert np.allclose(tq.loc[r.joint_names].to_numpy(), r.torque_limit)
    assert params["source"].str.match(r"^(public|estimate)").mean() > 0.9
    post = pd.read_csv(res / "postures.csv")
    assert (post["target_residual_m"] < 1e-6).all() and (post["com_margin_m"] > 0).all()
    assert (post["force_lp_margin_N"] > 0).all()
    for rob in ("hrp2", "hrp2_2d"):
        assert (tmp_path / "figures" / f"models_{rob}_quick.png").stat().st_size > 10_000


def test_link_inertias_physically_valid(robot):
    """Every body: positive mass, rotational inertia positive definite and satisfying
    the triangle inequalities (Ixx + Iyy >= Izz, ...)."""
    for i in range(1, robot.model.njoints):
        I = robot.model.inertias[i]
        assert I.mass > 0
        ev = np.linalg.eigvalsh(I.inertia)
        assert ev.min() > 0
        assert ev[0] + ev[1] >= ev[2] * (1 - 1e-9)
