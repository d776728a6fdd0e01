"""Robots as data (repro.models.spec / urdf / registry / spheres): the built-ins g1, icub
and go2 against Pinocchio free-flyer loads of the same URDFs (mass, CoM, frame placements,
joint torques), their limits and references against the files parsed independently (XML),
enclosing spheres against the geometry they enclose, and the named errors."""

from __future__ import annotations

import shutil
import xml.etree.ElementTree as ET

import numpy as np
import pinocchio as pin
import pytest

import repro.models as models
from repro.errors import InputError, NotFoundError, ScenarioError
from repro.models import spheres, urdf
from repro.models.registry import builtin_spec
from repro.models.spec import erd_dir, parse

NEW = ["g1", "icub", "go2"]


def _urdf_limits(path) -> dict[str, tuple[float, float, float, float]]:
    """joint -> (lower, upper, velocity, effort) read from the URDF's <limit> tags."""
    out = {}
    for j in ET.parse(path).getroot().iter("joint"):
        lim = j.find("limit")
        if j.get("type") in ("revolute", "prismatic") and lim is not None:
            out[j.get("name")] = tuple(float(lim.get(k)) for k in
                                       ("lower", "upper", "velocity", "effort"))
    return out


def _srdf_state(path, name) -> dict[str, float]:
    root = ET.parse(path).getroot()
    for gs in root.iter("group_state"):
        if gs.get("name") == name:
            return {j.get("name"): float(j.get("value")) for j in gs.iter("joint")
                    if len(j.get("value").split()) == 1}  # (the root joint: 7 numbers)
    raise KeyError(name)


@pytest.fixture(scope="module", params=NEW)
def robot(request):
    return models.load(request.param)


def test_names_list_builtins_and_data_robots():
    assert set(NEW) | {"hrp2", "hrp2_2d", "talos"} <= set(models.names())
    assert models.builtins() == sorted(models.builtins())
    with pytest.raises(NotFoundError) as e:
        models.load("no_such_robot")
    assert "g1" in str(e.value) and "go2" in str(e.value)


def test_against_a_freeflyer_load_of_the_same_urdf(robot):
    """Mass (XML sum), CoM, contact-frame placements and joint torques equal those of a
    model Pinocchio builds directly from the URDF with its quaternion free-flyer."""
    ref = pin.buildModelFromUrdf(robot.urdf, pin.JointModelFreeFlyer())
    for j in builtin_spec(robot.name).inertias:  # the table's replacements (tested below)
        ref.inertias[ref.getJointId(j)] = robot.model.inertias[robot.model.getJointId(j)]
    xml_mass = sum(float(m.get("value")) for m in ET.parse(robot.urdf).getroot().iter("mass"))
    assert robot.total_mass == pytest.approx(xml_mass, rel=1e-12)
    assert list(ref.names)[2:] == robot.joint_names
    rng = np.random.default_rng(7)
    dr = ref.createData()
    for _ in range(3):
        a = rng.uniform(robot.lower, robot.upper)
        q = robot.make_q(a, base=np.r_[rng.normal(size=3) * 0.2, rng.uniform(-0.5, 0.5, 3)])
        v, acc = rng.normal(size=robot.nv), rng.normal(size=robot.nv)
        qf, vf, af = robot.to_freeflyer(q, v, acc)
        assert np.allclose(robot.com(q), pin.centerOfMass(ref, dr, qf), atol=1e-12)
        pin.framesForwardKinematics(ref, dr, qf)
        for c in robot.contact_frames.values():
            src = robot.model.frames[c.frame_id]
            parent = robot.model.frames[src.parentFrame].name if c.frame.endswith("_contact") \
                else c.frame
            M = robot.frame_placement(q, parent)
            Mr = dr.oMf[ref.getFrameId(parent)]
            assert np.allclose(M.homogeneous, Mr.homogeneous, atol=1e-12)
        tau = pin.rnea(robot.model, robot.model.createData(), q, v, acc)[6:]
        tau_ref = pin.rnea(ref, dr, qf, vf, af)[6:]
        assert np.allclose(tau, tau_ref, atol=1e-9 * (1 + np.abs(tau_ref).max()))


def test_limits_are_the_urdf_ones_with_their_source(robot):
    lim = _urdf_limits(robot.urdf)
    for i, n in enumerate(robot.joint_names):
        lo, up, vel, eff = lim[n]
        assert (robot.lower[i], robot.upper[i]) == (lo, up)
        assert (robot.velocity_limit[i], robot.torque_limit[i]) == (vel, eff)
    p = robot.parameters
    assert set(p[p.kind == "joint"].source) == {f"URDF {robot.urdf.rsplit('/', 1)[1]}"}


def test_reference_configuration_from_the_srdf():
    for name, srdf, state in (("icub", "icub_description/srdf/icub.srdf", "half_sitting"),
                              ("go2", "go2_description/srdf/go2.srdf", "standing")):
        r = models.load(name)
        js = _srdf_state(erd_dir() / srdf, state)
        for j, v in js.items():
            if j in r.joint_names:
                assert r.q0[r.q_index(j)] == pytest.approx(v, abs=1e-12)
        assert state in r.references


def test_g1_reference_and_soles_from_the_urdf_spheres():
    r = models.load("g1")
    # legs: the stated unitree_rl_gym angles; the lowest sole point on z = 0
    assert r.q0[r.q_index("left_knee_joint")] == 0.3
    assert r.q0[r.q_index("right_hip_pitch_joint")] == -0.1
    pts = np.vstack([r.contact_points(r.q0, s) for s in r.role("foot")])
    assert pts[:, 2].min() == pytest.approx(0.0, abs=1e-12)
    # sole corners: the bottoms of the URDF's foot-contact spheres (XML, independently)
    root = ET.parse(r.urdf).getroot()
    link = next(lk for lk in root.iter("link") if lk.get("name") == "right_ankle_roll_link")
    bottoms = []
    for col in link.findall("collision"):
        rad = float(col.find("geometry/sphere").get("radius"))
        c = np.array([float(x) for x in col.find("origin").get("xyz").split()])
        bottoms.append(c - [0.0, 0.0, rad])
    M = r.frame_placement(r.q0, "right_ankle_roll_link")
    world = np.array(bottoms) @ M.rotation.T + M.translation
    got = r.contact_points(r.q0, "r_sole")
    for w in world:
        assert np.min(np.linalg.norm(got - w, axis=1)) < 1e-12


def test_roles_and_posture_defaults(robot):
    assert len(robot.role("foot")) in (2, 4)
    if robot.name != "go2":
        assert len(robot.role("hand")) == 2
        assert robot.posture_defaults.table is not None
        assert robot.posture_defaults.source


# ------------------------------------------------------------------ enclosing spheres
def test_hull_spheres_enclose_random_hulls():
    rng = np.random.default_rng(11)
    for scale in ([0.3, 0.05, 0.04], [0.1, 0.1, 0.1], [0.2, 0.08, 0.01]):
        P = rng.normal(size=(200, 3)) * scale @ np.linalg.qr(rng.normal(size=(3, 3)))[0]
        sph = spheres.hull_spheres(P, 4)
        # points of the hull: random convex combinations of the vertices
        W = rng.dirichlet(np.ones(len(P)) * 0.05, size=3000) @ P
        for X in (P, W):
            d = np.min([np.linalg.norm(X - c, axis=1) - r for c, r in sph], axis=0)
            assert d.max() <= 1e-12
    # an elongated cloud gets several spheres, smaller than its single enclosing ball
    P = rng.uniform(-1, 1, (400, 3)) * [0.3, 0.04, 0.04]
    s4, s1 = spheres.hull_spheres(P, 4), spheres.hull_spheres(P, 1)
    assert len(s4) == 4 and max(r for _, r in s4) < 0.5 * s1[0][1]


def test_capsule_spheres_enclose_the_capsule():
    rng = np.random.default_rng(5)
    a, b, r = np.array([0.0, 0, 0]), np.array([0.3, 0.1, -0.05]), 0.04
    sph = spheres.capsule_spheres(a, b, r, 4)
    u = rng.uniform(size=5000)[:, None]
    d = rng.normal(size=(5000, 3))
    d = d / np.linalg.norm(d, axis=1, keepdims=True) * (r * rng.uniform(size=(5000, 1)) ** 0.3)
    X = a + u * (b - a) + d
    gap = np.min([np.linalg.norm(X - c, axis=1) - rr for c, rr in sph], axis=0)
    assert gap.max() <= 1e-12


def test_urdf_spheres_enclose_every_collision_vertex(robot):
    """Every vertex of every collision geometry (meshes with their COLLADA axes) lies in
    the union of its link's spheres (and the spheres proper are not absurdly large)."""
    full = pin.buildModelFromUrdf(robot.urdf)
    geom = pin.buildGeomFromUrdf(full, robot.urdf, pin.GeometryType.COLLISION,
                                 package_dirs=[str(erd_dir().parent.parent)])
    checked = 0
    for g in geom.geometryObjects:
        fr = full.frames[g.parentFrame]
        if fr.name not in robot.collision_spheres or not hasattr(g.geometry, "vertices"):
            continue
        V = np.asarray(g.geometry.vertices()) @ spheres.collada_axes(g.meshPath).T
        M = fr.placement.actInv(g.placement)
        X = V @ M.rotation.T + M.translation
        sph = robot.collision_spheres[fr.name]
        gap = np.min([np.linalg.norm(X - c, axis=1) - r for c, r in sph], axis=0)
        assert gap.max() <= 1e-9, fr.name
        checked += 1
    assert checked >= 5
    assert max(r for s in robot.collision_spheres.values() for _, r in s) < 0.25


def test_collada_up_axis_puts_the_icub_shank_along_the_leg():
    """Without the Y_UP turn the iCub shank mesh would lie across the leg; with it, its
    longest world extent at the reference is vertical."""
    r = models.load("icub")
    c = np.array([p for f, p, _ in r.sphere_centers(r.q0) if f == "l_lower_leg"])
    ext = c.max(axis=0) - c.min(axis=0)
    assert ext[2] > 0.1 and ext[2] > 3 * max(ext[0], ext[1])


# ------------------------------------------------------------------ errors, registry
def _copy(tmp_path, sub="go2_description/urdf/go2.urdf"):
    p = tmp_path / "robot.urdf"
    shutil.copy(erd_dir() / sub, p)
    return p


def _table(**kw):
    t = {"name": "test_go2_copy", "urdf": "robot.urdf",
         "reference": {"joints": {f"{leg}_calf_joint": -1.4 for leg in ("FL", "FR", "RL", "RR")}},
         "contacts": {"FL": {"frame": "FL_foot", "role": "foot"}},
         "collision": {"spheres": [], "pairs": []}}
    t.update(kw)
    return t


def test_bad_urdf_is_a_named_error(tmp_path):
    (tmp_path / "robot.urdf").write_text("this is not xml <")
    with pytest.raises(ScenarioError, match=r"^robot\.urdf: robot\.urdf is not valid XML"):
        urdf.build(parse(_table(), tmp_path))
    (tmp_path / "robot.urdf").write_text("<sdf><model/></sdf>")
    with pytest.raises(ScenarioError, match=r"not a URDF \(root element <sdf>"):
        urdf.build(parse(_table(), tmp_path))
    with pytest.raises(ScenarioError, match=r"^robot\.urdf: file .* not found"):
        parse(_table(urdf="missing.urdf"), tmp_path)


def test_missing_frame_is_a_named_error_listing_the_frames(tmp_path):
    _copy(tmp_path)
    t = _table(contacts={"FL": {"frame": "FL_toe", "role": "foot"}})
    with pytest.raises(ScenarioError) as e:
        urdf.build(parse(t, tmp_path))
    msg = str(e.value)
    assert msg.startswith("robot.contacts.FL.frame: no frame 'FL_toe'")
    for f in ("FL_foot", "FR_calf", "base"):
        assert f in msg


def test_unknown_joint_is_a_named_error_listing_the_joints(tmp_path):
    _copy(tmp_path)
    for t, field in ((_table(limits={"FL_knee": {"torque": 30.0, "source": "x"}}),
                      "robot.limits.FL_knee"),
                     (_table(locked={"FL_knee": 0.0}), "robot.locked.FL_knee"),
                     (_table(reference={"joints": {"FL_knee": 0.1}}),
                      "robot.reference.joints.FL_knee")):
        with pytest.raises(ScenarioError) as e:
            urdf.build(parse(t, tmp_path))
        assert str(e.value).startswith(f"{field}: unknown joint"), str(e.value)
        assert "FL_calf_joint" in str(e.value)
    with pytest.raises(ScenarioError, match=r"robot\.limits\.FL_calf_joint\.source"):
        parse(_table(limits={"FL_calf_joint": {"torque": 30.0}}), tmp_path)


def test_limit_override_with_source_and_unknown_srdf_configuration(tmp_path):
    _copy(tmp_path)
    shutil.copy(erd_dir() / "go2_description/srdf/go2.srdf", tmp_path / "robot.srdf")
    t = _table(srdf="robot.srdf", reference="standing",
               limits={"FL_calf_joint": {"torque": 30.0, "source": "a test datasheet"}})
    r = urdf.build(parse(t, tmp_path))
    assert r.torque_limit[r.joint_index("FL_calf_joint")] == 30.0
    assert r.model.effortLimit[r.model.joints[r.model.getJointId("FL_calf_joint")].idx_v] == 30
    p = r.parameters.set_index(["name", "quantity"])
    assert p.loc[("FL_calf_joint", "torque_limit"), "source"] == "a test datasheet"
    with pytest.raises(ScenarioError, match=r"robot\.reference: no configuration 'sitting'.*"
                                            r"standing"):
        urdf.build(parse(dict(t, reference="sitting"), tmp_path))


def test_register_and_definitions(tmp_path):
    _copy(tmp_path)
    s = parse(_table(name="reg_test_robot"), tmp_path)
    assert models.register_spec(s) == "reg_test_robot"
    assert "reg_test_robot" in models.names()
    assert models.register_spec(parse(_table(name="reg_test_robot"), tmp_path))  # same: no-op
    r = models.load("reg_test_robot")
    assert r.name == "reg_test_robot" and r.nq == 18
    with pytest.raises(ScenarioError, match="already registered"):
        models.register_spec(parse(_table(name="reg_test_robot", mu=0.7), tmp_path))
    with pytest.raises(InputError, match="built-in"):
        models.register("hrp2", lambda: r)
    models.unregister("reg_test_robot")
    assert "reg_test_robot" not in models.names()
    # a loader whose model has another name is refused at load
    models.register("reg_other", lambda: r)
    with pytest.raises(InputError, match="built a model named"):
        models.load("reg_other")
    models.unregister("reg_other")


def test_fixed_base_arm_matches_pinocchio(tmp_path):
    p = erd_dir() / "ur_description/urdf/ur5_robot.urdf"
    s = parse({"name": "ur5_fixed", "urdf": str(p), "base": "fixed",
               "reference": {"joints": {"elbow_joint": 0.5}},
               "contacts": {"tool": {"frame": "tool0", "role": "hand"}},
               "collision": {"spheres": [], "pairs": []}})
    r = urdf.build(s)
    ref = pin.buildModelFromUrdf(str(p))
    assert r.n_base == 0 and r.nq == ref.nq == 6 and r.base_coordinates == ()
    q = r.make_q(np.linspace(-1, 1, 6))
    v, a = np.ones(6), -np.ones(6)
    assert np.allclose(pin.rnea(r.model, r.model.createData(), q, v, a),
                       pin.rnea(ref, ref.createData(), q, v, a), atol=1e-12)
    qf, vf, af = r.to_freeflyer(q, v, a)
    assert np.array_equal(qf, q) and np.array_equal(af, a)


def test_builtin_specs_parse_and_declare_sources():
    for n in NEW:
        s = builtin_spec(n)
        assert s.name == n and s.urdf.is_file()
        for c in s.contacts.values():
            assert c.source, (n, c.name)
        assert s.postures.source or n == "go2"


def test_icub_right_leg_inertias_mirror_the_left_ones():
    """icub_reduced.urdf gives zero rotational inertia to five right-leg bodies; the table
    mirrors the left ones: in the world at the zero configuration the two legs' inertia
    tensors are reflections of each other, and every massive body is positive definite."""
    r = models.load("icub")
    d = r.model.createData()
    pin.forwardKinematics(r.model, d, r.make_q(np.zeros(r.n_actuated), base=np.zeros(6)))
    S = np.diag([1.0, -1.0, 1.0])
    for j in ("hip_pitch", "hip_roll", "hip_yaw", "knee", "ankle_pitch"):
        a, b = r.model.getJointId("l_" + j), r.model.getJointId("r_" + j)
        Ia = d.oMi[a].rotation @ r.model.inertias[a].inertia @ d.oMi[a].rotation.T
        Ib = d.oMi[b].rotation @ r.model.inertias[b].inertia @ d.oMi[b].rotation.T
        assert np.abs(S @ Ia @ S - Ib).max() < 1e-12 and np.abs(Ib).max() > 1e-4
    for jid in range(1, r.model.njoints):
        assert np.linalg.eigvalsh(r.model.inertias[jid].inertia).min() > 0
    assert "mirrored" in r.parameters.set_index(["name", "quantity"]).loc[
        ("r_knee", "rotational_inertia"), "source"]


def test_degenerate_inertia_is_a_named_error(tmp_path):
    text = (erd_dir() / "go2_description/urdf/go2.urdf").read_text()
    bad = text
    for link in ("FL_calf", "FL_foot"):  # the calf joint's body: calf + foot (a fixed link)
        i = bad.index(f'name="{link}"')
        j = bad.index("<inertia\n", i)   # the tensor (not <inertial>)
        k = bad.index("/>", j)
        bad = bad[:j] + '<inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0" ' + bad[k:]
    (tmp_path / "robot.urdf").write_text(bad)
    with pytest.raises(ScenarioError, match=r"^robot\.inertias: the bodies of FL_calf_joint "
                                            r"have mass but a rotational inertia"):
        urdf.build(parse(_table(), tmp_path))
    t = _table(inertias={"FL_calf_joint": {"mirror": "FR_calf_joint", "source": "test"}})
    r = urdf.build(parse(t, tmp_path))
    assert np.linalg.eigvalsh(r.model.inertias[r.model.getJointId("FL_calf_joint")].inertia
                              ).min() > 0
