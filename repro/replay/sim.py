"""The simulator model: MuJoCo, loaded from the robot's URDF, with the replay's world.

**Why MuJoCo** (over Drake's ``MultibodyPlant``, also installable here): the replay
runs a Python controller in lock-step with the physics at 1 kHz for hundreds of runs
(motions × executors × sweeps) on two shared cores; ``mujoco.mj_step`` of a 30-joint
humanoid with a few contacts takes tens of microseconds and exposes the state, the
contact list and every contact force directly, without a systems diagram.  Its
contact model is stated by a few parameters (below): an elliptic Coulomb cone, soft
constraints with a time constant, and an optional no-slip projection, so "did it
slip" can be separated from the soft model's creep.  Drake would give a stiffer
(SAP) contact at several times the cost per step.

**Model.** :func:`sim_urdf` gives the URDF MuJoCo parses: Talos's own
``talos_reduced.urdf`` (example-robot-data, the file the suite's Talos is built
from; the two gripper joints made fixed at 0 as the suite locks them), and for
every other model the export :func:`repro.models.export.to_urdf` (HRP-2
reconstruction, ``hrp2_2d``: same inertias).  Visual, collision and ``<dynamics>``
(joint damping and dry friction, which the plan's rigid-body model does not have)
elements are removed.  The root body gets a free joint (3D: ``qpos = (p, quaternion
wxyz)``, ``qvel = (ṗ in the world frame, ω in the base frame)``) or, for the planar
model, a slide along x, a slide along z and a hinge about y (exactly the suite's
``(x, z, pitch)``).  Joint ranges are kept (mechanical stops), one motor per
actuated joint with ``ctrlrange`` = ± the torque limit.

**Contact geometry** (:func:`repro.models.export.collision_primitives`): the sole
boxes and hand spheres, and the robot's collision spheres except those of a body
that carries a contact frame (the foot and hand bodies, whose contact geometry stands
for them).  Robot geoms collide with the world only (no self-collision).  Every geom
has ``condim = 3`` (point friction, no torsional or rolling friction: the plan's
contact model) and friction ``mu``.

**World** (:mod:`repro.replay.environment`): the floor plane z = 0 and the slabs.

**Settings** (:class:`SimSettings`): 1 ms step, ``implicitfast`` integrator,
elliptic cones, ``impratio`` and MuJoCo's default ``solref`` (0.02 s, 1) /
``solimp``; the values are recorded with every run.

Nothing is downloaded: the URDF comes from the installed package or the export.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from dataclasses import asdict, dataclass, field

import mujoco
import numpy as np
import pinocchio as pin

from repro.errors import InputError
from repro.models import base as _base
from repro.models.export import collision_primitives, to_urdf
from repro.models.robot import RobotModel
from repro.replay.environment import Environment

#: URDF files the suite builds robots from, and the joints it locks (made fixed here).
SOURCE_URDFS = {"talos": ("repro.models.talos", "urdf_path", "LOCKED")}


@dataclass(frozen=True)
class SimSettings:
    """Physics settings of a replay (recorded with every run).

    Attributes:
        dt: time step [s] (1 ms).
        mu: Coulomb friction coefficient of every geom (MuJoCo takes the larger of the
            two geoms' values: both are ``mu``).
        impratio: ratio of frictional to normal constraint impedance (elliptic cones;
            > 1 makes friction harder; MuJoCo's advice for slip-sensitive tasks).
        noslip_iterations: MuJoCo's no-slip post-projection (0: off; the soft model
            lets a loaded contact creep inside the cone).
        solref: (time constant [s], damping ratio) of the contact constraints.
        solimp: impedance parameters of the contact constraints.
        integrator: MuJoCo integrator name.
        mass_scale: factor on every robot body's mass and inertia (model-error sweeps;
            the controllers keep the nominal model).
        body_spheres: whether the collision spheres collide with the world.
    """

    dt: float = 1e-3
    mu: float = 0.3
    impratio: float = 10.0
    noslip_iterations: int = 0
    solref: tuple[float, float] = (0.005, 1.0)
    solimp: tuple[float, ...] = (0.9, 0.95, 0.001, 0.5, 2.0)
    integrator: str = "implicitfast"
    mass_scale: float = 1.0
    body_spheres: bool = True

    def __post_init__(self):
        if not (np.isfinite(self.dt) and 0 < self.dt <= 0.01):
            raise InputError(f"dt: expected a step in (0, 0.01] s, got {self.dt!r}")
        if not (np.isfinite(self.mu) and self.mu >= 0):
            raise InputError(f"mu: expected a finite friction coefficient >= 0, got {self.mu!r}")
        if not (np.isfinite(self.mass_scale) and 0.5 <= self.mass_scale <= 2.0):
            raise InputError(f"mass_scale: expected a factor in [0.5, 2], got "
                             f"{self.mass_scale!r}")
        if self.integrator not in ("Euler", "RK4", "implicit", "implicitfast"):
            raise InputError(f"integrator: unknown {self.integrator!r}; use Euler, RK4, "
                             "implicit or implicitfast")

    def to_dict(self) -> dict:
        """Plain values for run records."""
        return {k: (list(v) if isinstance(v, tuple) else v) for k, v in asdict(self).items()}


# --------------------------------------------------------------------------- URDF source
def _strip(root: ET.Element) -> None:
    for parent in root.iter():
        for child in list(parent):
            if child.tag in ("visual", "collision", "dynamics", "transmission", "gazebo"):
                parent.remove(child)


def sim_urdf(robot: RobotModel) -> tuple[str, str]:
    """(URDF text for MuJoCo, where it comes from) of ``robot`` (module docstring)."""
    if robot.name in SOURCE_URDFS:
        import importlib

        mod, fn, locked = SOURCE_URDFS[robot.name]
        m = importlib.import_module(mod)
        path = getattr(m, fn)()
        root = ET.parse(path).getroot()
        lock = set(getattr(m, locked))
        for j in root.iter("joint"):
            if j.get("name") in lock:
                j.set("type", "fixed")
                for tag in ("limit", "axis", "mimic"):
                    for e in j.findall(tag):
                        j.remove(e)
        origin = f"{path.name} of the installed example-robot-data ({', '.join(sorted(lock))} " \
                 "fixed at 0)"
    else:
        root = ET.fromstring(to_urdf(robot, collisions=False))
        origin = "repro.models.export.to_urdf"
    _strip(root)
    mj = ET.Element("mujoco")
    ET.SubElement(mj, "compiler", discardvisual="true", balanceinertia="false",
                  fusestatic="true", autolimits="true", strippath="true")
    root.insert(0, mj)
    return ET.tostring(root, encoding="unicode"), origin


# --------------------------------------------------------------------------- the model
@dataclass
class SimModel:
    """A compiled MuJoCo model of a robot in its world, with the index maps.

    Attributes:
        robot: the suite's model (nominal; the controllers' model).
        model: the ``mujoco.MjModel``.
        settings: the :class:`SimSettings` used.
        environment: the world.
        urdf_origin: where the URDF came from.
        qpos_adr, dof_adr: (n_act,) qpos / qvel address of each actuated joint (in
            ``robot.joint_names`` order).
        actuator: (n_act,) actuator index of each actuated joint.
        root_body: id of the robot's root body.
        contact_geoms: robot contact frame name -> geom ids of its primitive.
        contact_sites: robot contact frame name -> site ids of its contact points.
        body_geoms: geom ids of the collision spheres that collide with the world.
        env_geoms: world geom name -> id (``floor``, ``slab0``...).
        geom_label: geom id -> label (contact frame name, ``body:<frame>`` or world name).
    """

    robot: RobotModel
    model: mujoco.MjModel
    settings: SimSettings
    environment: Environment
    urdf_origin: str
    qpos_adr: np.ndarray
    dof_adr: np.ndarray
    actuator: np.ndarray
    root_body: int
    contact_geoms: dict[str, list[int]]
    contact_sites: dict[str, list[int]]
    body_geoms: list[int]
    env_geoms: dict[str, int]
    geom_label: dict[int, str] = field(default_factory=dict)

    @property
    def planar(self) -> bool:
        """Whether the robot moves in the sagittal plane (slides x, z and a hinge y)."""
        return self.robot.base == "planar"

    def robot_geom(self, g: int) -> bool:
        """Whether geom ``g`` belongs to the robot."""
        return g not in self.env_geoms.values()


def _quat_wxyz(R: np.ndarray) -> np.ndarray:
    x, y, z, w = pin.Quaternion(R).coeffs()
    return np.array([w, x, y, z])


def _body_of_joint(model: mujoco.MjModel, robot: RobotModel, jid: int, root: int) -> int:
    if jid == 1:
        return root
    name = robot.model.names[jid]
    j = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, name)
    if j < 0:
        raise InputError(f"joint {name!r} of {robot.name} is missing from the simulator "
                         "model")
    return int(model.jnt_bodyid[j])


def build(robot: RobotModel, environment: Environment, settings: SimSettings | None = None,
          point_normals: dict[str, np.ndarray] | None = None) -> SimModel:
    """Compile the simulator model of ``robot`` in ``environment`` (module docstring).

    Args:
        robot: the suite's model.
        environment: floor and slabs.
        settings: physics settings (default :class:`SimSettings`).
        point_normals: contact frame name -> the contact normal in the frame (unit): a
            point contact's sphere is placed tangent to its point along it (default:
            the frame's ``ContactFrame.normal``).  A plan gives the normal of its
            contact surface in the frame at the planned touch-down
            (:func:`repro.replay.scene.point_normals`), since the plan constrains the
            point, not the hand's orientation.
    """
    settings = settings or SimSettings()
    point_normals = dict(point_normals or {})
    urdf, origin = sim_urdf(robot)
    spec = mujoco.MjSpec.from_string(urdf)
    root = spec.worldbody.first_body()
    if settings.integrator not in ("Euler", "RK4", "implicit", "implicitfast"):
        raise InputError(f"integrator: {settings.integrator!r}")
    if robot.base == "planar":
        for nm, kind, axis in (("base_x", mujoco.mjtJoint.mjJNT_SLIDE, [1, 0, 0]),
                               ("base_z", mujoco.mjtJoint.mjJNT_SLIDE, [0, 0, 1]),
                               ("base_pitch", mujoco.mjtJoint.mjJNT_HINGE, [0, 1, 0])):
            root.add_joint(name=nm, type=kind, axis=axis)
    elif robot.base == "spatial":
        root.add_freejoint(name="base")
    else:
        raise InputError(f"robot.base: {robot.base!r} cannot be simulated")
    opt = spec.option
    opt.timestep = settings.dt
    opt.integrator = getattr(mujoco.mjtIntegrator, f"mjINT_{settings.integrator.upper()}")
    opt.cone = mujoco.mjtCone.mjCONE_ELLIPTIC
    opt.impratio = settings.impratio
    opt.noslip_iterations = int(settings.noslip_iterations)

    def contact_props(g):
        g.condim = 3
        g.friction = [settings.mu, 0.0, 0.0]
        g.solref = list(settings.solref)
        g.solimp = list(settings.solimp)

    # world
    fl = spec.worldbody.add_geom(name="floor", type=mujoco.mjtGeom.mjGEOM_PLANE,
                                 size=[0.0, 0.0, 1.0], contype=1, conaffinity=2)
    contact_props(fl)
    for s in environment.slabs:
        g = spec.worldbody.add_geom(name=s.name, type=mujoco.mjtGeom.mjGEOM_BOX,
                                    size=list(s.half_size), pos=list(s.center),
                                    quat=list(_quat_wxyz(s.rotation)), contype=1,
                                    conaffinity=2)
        contact_props(g)
    # robot geometry: compile once to find the bodies, then attach by name
    probe = spec.compile()
    root_id = 1
    prims = collision_primitives(robot)
    carriers = {robot.model.frames[robot.frame_id(cf.frame)].parentJoint
                for cf in robot.contact_frames.values()}
    pending_sites = []
    for p in prims:
        fr = robot.model.frames[robot.frame_id(p.frame)]
        if not p.contact and (not settings.body_spheres or fr.parentJoint in carriers):
            continue
        b = _body_of_joint(probe, robot, fr.parentJoint, root_id)
        centre = p.translation
        if p.contact in point_normals and p.kind == "sphere":
            n = np.asarray(point_normals[p.contact], dtype=float)
            if n.shape != (3,) or abs(np.linalg.norm(n) - 1.0) > 1e-6:
                raise InputError(f"point_normals[{p.contact!r}]: expected a unit (3,) vector")
            pt = np.atleast_2d(robot.contact(p.contact).points)[0]
            centre = pt + p.size[0] * n
        M = fr.placement * pin.SE3(p.rotation, centre)
        body = spec.body(probe.body(b).name)
        kind = mujoco.mjtGeom.mjGEOM_BOX if p.kind == "box" else mujoco.mjtGeom.mjGEOM_SPHERE
        size = list(p.size) if p.kind == "box" else [p.size[0], 0.0, 0.0]
        g = body.add_geom(name=p.name, type=kind, size=size, pos=list(M.translation),
                          quat=list(_quat_wxyz(M.rotation)), contype=2, conaffinity=1,
                          mass=0.0)
        contact_props(g)
    for name, cf in robot.contact_frames.items():
        fr = robot.model.frames[robot.frame_id(cf.frame)]
        b = _body_of_joint(probe, robot, fr.parentJoint, root_id)
        body = spec.body(probe.body(b).name)
        for k, pt in enumerate(np.atleast_2d(cf.points)):
            body.add_site(name=f"{name}[{k}]", pos=list(fr.placement.act(np.asarray(pt))))
        pending_sites.append(name)
    for j in robot.joint_names:
        # force = ctrl - kd * qdot (biasprm[2] = -kd, set per run: the drive's damping,
        # integrated implicitly by implicitfast), clipped to the torque limit
        a = spec.add_actuator(name=j, target=j, trntype=mujoco.mjtTrn.mjTRN_JOINT)
        tmax = float(robot.torque_limit[robot.joint_index(j)])
        a.gaintype = mujoco.mjtGain.mjGAIN_FIXED
        a.gainprm = [1.0] + [0.0] * 9
        a.biastype = mujoco.mjtBias.mjBIAS_AFFINE
        a.biasprm = [0.0] * 10
        a.ctrllimited = mujoco.mjtLimited.mjLIMITED_FALSE
        a.forcelimited = mujoco.mjtLimited.mjLIMITED_TRUE
        a.forcerange = [-tmax, tmax]
        a.gear = [1.0, 0, 0, 0, 0, 0]
    model = spec.compile()
    if settings.mass_scale != 1.0:
        for b in range(1, model.nbody):
            model.body_mass[b] *= settings.mass_scale
            model.body_inertia[b] *= settings.mass_scale
        data = mujoco.MjData(model)
        mujoco.mj_setConst(model, data)
    n2id = lambda kind, nm: mujoco.mj_name2id(model, kind, nm)  # noqa: E731
    jt = mujoco.mjtObj.mjOBJ_JOINT
    qadr = np.array([model.jnt_qposadr[n2id(jt, j)] for j in robot.joint_names])
    dadr = np.array([model.jnt_dofadr[n2id(jt, j)] for j in robot.joint_names])
    act = np.array([n2id(mujoco.mjtObj.mjOBJ_ACTUATOR, j) for j in robot.joint_names])
    gid = lambda nm: n2id(mujoco.mjtObj.mjOBJ_GEOM, nm)  # noqa: E731
    cgeoms = {n: [gid(p.name) for p in prims if p.contact == n] for n in robot.contact_frames}
    csites = {n: [n2id(mujoco.mjtObj.mjOBJ_SITE, f"{n}[{k}]")
                  for k in range(len(np.atleast_2d(cf.points)))]
              for n, cf in robot.contact_frames.items()}
    bgeoms = [gid(p.name) for p in prims if not p.contact and gid(p.name) >= 0]
    env = {"floor": gid("floor"), **{s.name: gid(s.name) for s in environment.slabs}}
    label = {v: k for k, v in env.items()}
    for n, gs in cgeoms.items():
        for g in gs:
            label[g] = n
    for p in prims:
        if not p.contact and gid(p.name) >= 0:
            label[gid(p.name)] = f"body:{p.frame}"
    return SimModel(robot, model, settings, environment, origin, qadr, dadr, act, root_id,
                    cgeoms, csites, bgeoms, env, label)


# --------------------------------------------------------------------------- state maps
def velocity_map(sm: SimModel, q: np.ndarray) -> np.ndarray:
    """S (nv_mj, nv) with ``qvel = S v`` for the suite's state (q, v) [composite base]."""
    r = sm.robot
    S = np.zeros((sm.model.nv, r.nv))
    nb = r.n_base
    if sm.planar:
        S[:3, :3] = np.eye(3)
    else:
        S[:3, :3] = np.eye(3)
        S[3:6, 3:6] = _base.angular_rate_matrix(*q[3:6])
    S[sm.dof_adr, np.arange(nb, r.nv)] = 1.0
    return S


def velocity_map_dot(sm: SimModel, q: np.ndarray, v: np.ndarray) -> np.ndarray:
    """dS/dt along (q, v) (only the angular block of a 3D base is not constant)."""
    S = np.zeros((sm.model.nv, sm.robot.nv))
    if not sm.planar:
        S[3:6, 3:6] = _base.angular_rate_matrix_dot(q[3:6], v[3:6])
    return S


def to_mujoco(sm: SimModel, q, v) -> tuple[np.ndarray, np.ndarray]:
    """(qpos, qvel) of MuJoCo for the suite's (q, v)."""
    r = sm.robot
    q = np.asarray(q, dtype=float)
    v = np.asarray(v, dtype=float)
    qpos = np.zeros(sm.model.nq)
    nb = r.n_base
    if sm.planar:
        qpos[:3] = q[:3]
    else:
        qpos[:3] = q[:3]
        qpos[3:7] = _quat_wxyz(_base.base_rotation(*q[3:6]))
    qpos[sm.qpos_adr] = q[nb:]
    return qpos, velocity_map(sm, q) @ v


def from_mujoco(sm: SimModel, qpos, qvel) -> tuple[np.ndarray, np.ndarray]:
    """The suite's (q, v) of a MuJoCo state.

    3D base angles from the rotation; roll in [-π/2, π/2].
    """
    r = sm.robot
    nb = r.n_base
    q = np.empty(r.nq)
    v = np.empty(r.nv)
    if sm.planar:
        q[:3] = qpos[:3]
        v[:3] = qvel[:3]
    else:
        w, x, y, z = qpos[3:7]
        R = pin.Quaternion(w, x, y, z).normalized().toRotationMatrix()
        q[:3] = qpos[:3]
        q[3:6] = _base.angles_from_rotation(R)
        v[:3] = qvel[:3]
        v[3:6] = np.linalg.solve(_base.angular_rate_matrix(*q[3:6]), qvel[3:6])
    q[nb:] = qpos[sm.qpos_adr]
    v[nb:] = qvel[sm.dof_adr]
    return q, v


def base_pose(sm: SimModel, data: mujoco.MjData) -> tuple[np.ndarray, np.ndarray]:
    """World position (3,) [m] and rotation (3, 3) of the robot's root body."""
    b = sm.root_body
    return data.xpos[b].copy(), data.xmat[b].reshape(3, 3).copy()


# --------------------------------------------------------------------------- check
def dynamics_in_suite_coordinates(sm: SimModel, data: mujoco.MjData, q, v
                                  ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """MuJoCo's mass matrix, gravity torques and bias forces in the suite's coordinates.

    With ``qvel = S v``: M = Sᵀ M_mj S, g = Sᵀ b_mj(q, 0), h = Sᵀ (M_mj Ṡ v + b_mj(q, S v))
    (the equations of motion Sᵀ(M_mj q̈_mj + b_mj) = Sᵀ τ_mj with q̈_mj = S v̇ + Ṡ v).
    """
    m = sm.model
    qpos, qvel = to_mujoco(sm, q, v)
    S = velocity_map(sm, q)
    data.qpos[:] = qpos
    data.qvel[:] = 0.0
    mujoco.mj_forward(m, data)
    M = np.zeros((m.nv, m.nv))
    mujoco.mj_fullM(m, data, M)
    g = S.T @ data.qfrc_bias
    data.qvel[:] = qvel
    mujoco.mj_forward(m, data)
    h = S.T @ (M @ (velocity_map_dot(sm, q, v) @ v) + data.qfrc_bias)
    return S.T @ M @ S, g, h


def random_states(robot: RobotModel, n: int, seed: int) -> list[tuple[np.ndarray, np.ndarray]]:
    """``n`` seeded random states.

    Joints uniform in their limits, base within ±1 m (height 0.3-1 m), yaw in
    ±π, roll and pitch in ±0.8 rad, v ~ N(0, 1).
    """
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(n):
        q = robot.q0.copy()
        nb = robot.n_base
        q[nb:] = rng.uniform(robot.lower, robot.upper)
        if robot.base == "planar":
            q[:3] = [rng.uniform(-1, 1), rng.uniform(0.3, 1.0), rng.uniform(-0.8, 0.8)]
        else:
            q[:6] = [rng.uniform(-1, 1), rng.uniform(-1, 1), rng.uniform(0.3, 1.0),
                     rng.uniform(-np.pi, np.pi), rng.uniform(-0.8, 0.8), rng.uniform(-0.8, 0.8)]
        out.append((q, rng.standard_normal(robot.nv)))
    return out


def check_against_pinocchio(sm: SimModel, n: int = 10, seed: int = 0) -> dict[str, float]:
    """Largest relative errors of MuJoCo's M, gravity and bias forces against Pinocchio.

    Against Pinocchio (``crba``, ``computeGeneralizedGravity``, ``nonLinearEffects`` on the
    suite's composite-base model) over ``n`` seeded random states
    (:func:`random_states`); relative = max |Δ| / max |Pinocchio|.  Only meaningful at
    ``mass_scale = 1``.
    """
    r = sm.robot
    pm = r.model
    pd = pm.createData()
    data = mujoco.MjData(sm.model)
    err = {"mass_matrix": 0.0, "gravity": 0.0, "bias": 0.0}
    for q, v in random_states(r, n, seed):
        M0 = pin.crba(pm, pd, q)
        M0 = np.triu(M0) + np.triu(M0, 1).T
        g0 = pin.computeGeneralizedGravity(pm, pd, q)
        h0 = pin.nonLinearEffects(pm, pd, q, v)
        M1, g1, h1 = dynamics_in_suite_coordinates(sm, data, q, v)
        for k, a, b in (("mass_matrix", M1, M0), ("gravity", g1, g0), ("bias", h1, h0)):
            err[k] = max(err[k], float(np.max(np.abs(a - b)) / np.max(np.abs(b))))
    return err


__all__ = ["SOURCE_URDFS", "SimModel", "SimSettings", "base_pose", "build",
           "check_against_pinocchio", "dynamics_in_suite_coordinates", "from_mujoco",
           "random_states", "sim_urdf", "to_mujoco", "velocity_map"]
