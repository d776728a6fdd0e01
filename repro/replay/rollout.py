"""Run an executor on the simulator along a plan, and log what happened.

At control step k (time t_k = k dt) the executor gets the state measured
``delay`` steps earlier (the initial state before that) and returns joint torques;
the simulator clips them to the torque limits (``ctrlrange``) and advances one step
(``mujoco.mj_step``, 1 ms).  The run starts at the plan's q(0), q̇(0) and stops at the
plan's end or at a fall (:class:`RolloutSettings`).

Logged per step (after the step): the state in the suite's coordinates, the root
body's pose, the whole-robot centre of mass, commanded and applied torques, the
world position of every robot contact point (MuJoCo sites), and the contacts: for
each robot contact frame the summed world force of the world on it, the largest
per-contact ratio |F_t| / F_n, and every other robot geom touching the world
(collision spheres) with its force.
"""

from __future__ import annotations

import time
from collections import deque
from dataclasses import dataclass, field

import mujoco
import numpy as np

from repro.errors import InputError
from repro.models import base as _base
from repro.replay import sim as _sim

#: A contact carrying less normal force than this is not counted as touching [N].
FORCE_THRESHOLD = 1.0


@dataclass(frozen=True)
class RolloutSettings:
    """Settings of one run.

    Attributes:
        delay_steps: control delay in steps (the executor sees the state measured that
            many steps earlier).
        surfaces: ``"solid"`` (the slabs always collide) or ``"phase-gated"`` (a slab
            collides only while one of its contacts is planned active: an ideal
            approach, to separate the contact phases from approach collisions).
        fall_drop: a fall is the root body more than this below its planned height [m]
        fall_tilt: ... or its orientation more than this from the planned one [rad].
        stop_on_fall: end the run at a fall.
    """

    delay_steps: int = 0
    surfaces: str = "solid"
    fall_drop: float = 0.2
    fall_tilt: float = np.pi / 4
    stop_on_fall: bool = True

    def __post_init__(self):
        if isinstance(self.delay_steps, bool) or not isinstance(self.delay_steps, int) or \
                self.delay_steps < 0:
            raise InputError(f"delay_steps: expected an integer >= 0, got {self.delay_steps!r}")
        if self.surfaces not in ("solid", "phase-gated"):
            raise InputError(f"surfaces: expected 'solid' or 'phase-gated', got "
                             f"{self.surfaces!r}")
        if not (self.fall_drop > 0 and 0 < self.fall_tilt < np.pi):
            raise InputError("fall_drop, fall_tilt: expected > 0 and a tilt in (0, π)")


@dataclass
class Rollout:
    """What a run logged (``n`` steps; arrays over steps 1..n, time ``t``).

    Attributes:
        t: (n,) [s]; q, v: (n, nq) state (suite coordinates).
        base_pos: (n, 3) [m], base_rot: (n, 3, 3) root body pose.
        com: (n, 3) whole-robot centre of mass [m].
        tau_cmd, tau: (n, n_act) commanded and applied (clipped) torques [N·m].
        saturated: (n, n_act) whether the command was clipped.
        points: contact frame -> (n, k, 3) world positions of its points [m].
        force: contact frame -> (n, 3) world force of the world on it [N].
        ratio: contact frame -> (n,) largest |F_t|/F_n over its MuJoCo contacts with
            F_n >= FORCE_THRESHOLD (NaN when none).
        slide_speed: contact frame -> (n,) largest tangential speed of the robot's
            material point at its loaded MuJoCo contacts [m/s] (sliding; 0 when none).
        other: (n,) largest normal force on a robot geom that is no contact frame's
            (a body sphere touching the world) [N]; other_labels: the geoms seen.
        fell: whether the run fell; fall_time: when [s] (NaN otherwise).
        steps: steps simulated; wall_time: [s]; qp_failures: steps where the QP
            executor fell back (see :mod:`repro.replay.wbqp`).
    """

    t: np.ndarray
    q: np.ndarray
    v: np.ndarray
    base_pos: np.ndarray
    base_rot: np.ndarray
    com: np.ndarray
    tau_cmd: np.ndarray
    tau: np.ndarray
    saturated: np.ndarray
    points: dict[str, np.ndarray]
    force: dict[str, np.ndarray]
    ratio: dict[str, np.ndarray]
    slide_speed: dict[str, np.ndarray]
    other: np.ndarray
    other_labels: dict[str, float] = field(default_factory=dict)
    fell: bool = False
    fall_time: float = float("nan")
    steps: int = 0
    wall_time: float = 0.0
    qp_failures: int = 0


def planned_base(plan, k: int) -> tuple[np.ndarray, np.ndarray]:
    """Planned root body position [m] and rotation at step k."""
    q = plan.q[k]
    if plan.robot.base == "planar":
        return np.array([q[0], 0.0, q[1]]), _base.base_rotation(0.0, 0.0, q[2])
    return q[:3].copy(), _base.base_rotation(*q[3:6])


def rotation_angle(Ra: np.ndarray, Rb: np.ndarray) -> float:
    """Angle of the rotation Raᵀ Rb [rad]."""
    c = 0.5 * (np.trace(Ra.T @ Rb) - 1.0)
    return float(np.arccos(np.clip(c, -1.0, 1.0)))


def _contacts(sm: _sim.SimModel, data: mujoco.MjData, owner: np.ndarray,
              is_env: np.ndarray, names: list[str]):
    """Contact forces, friction use and sliding per contact frame, and unplanned contacts.

    Per contact frame: summed world force of the world on it, max |F_t|/F_n,
    max sliding speed; other robot geoms touching the world (label -> max
    normal force).

    Vectorised over MuJoCo's contacts: with elliptic cones the contact's constraint
    rows hold its force (normal, t1, t2) in the contact frame (``efc_force``, what
    ``mj_contactForce`` returns) and the relative velocity of geom2 with respect to
    geom1 in that frame (``efc_vel``: rows 1-2 are the sliding velocity of the
    material points at the contact; rolling and pivoting do not count).
    """
    force = {n: np.zeros(3) for n in names}
    ratio = {n: np.nan for n in names}
    slide = {n: 0.0 for n in names}
    other: dict[str, float] = {}
    nc = data.ncon
    if nc == 0:
        return force, ratio, slide, other
    con = data.contact
    g1, g2 = np.asarray(con.geom1[:nc]), np.asarray(con.geom2[:nc])
    e1, e2 = is_env[g1], is_env[g2]
    keep = e1 != e2
    if not keep.any():
        return force, ratio, slide, other
    adr = np.asarray(con.efc_address[:nc])[keep]
    ok = adr >= 0
    adr = adr[ok]
    rg = np.where(e1[keep], g2[keep], g1[keep])[ok]
    sign = np.where(e1[keep], 1.0, -1.0)[ok]          # force on geom2 is + frame^T f
    fr = np.asarray(con.frame[:nc]).reshape(-1, 3, 3)[keep][ok]
    f = np.stack([data.efc_force[adr], data.efc_force[adr + 1], data.efc_force[adr + 2]], 1)
    vt = np.hypot(data.efc_vel[adr + 1], data.efc_vel[adr + 2])
    fw = np.einsum("cji,cj->ci", fr, f) * sign[:, None]
    fn = f[:, 0]
    own = owner[rg]
    for i in range(len(rg)):
        o = own[i]
        if o < 0:
            lab = sm.geom_label.get(int(rg[i]), str(int(rg[i])))
            other[lab] = max(other.get(lab, 0.0), float(fn[i]))
            continue
        name = names[o]
        force[name] += fw[i]
        if fn[i] >= FORCE_THRESHOLD:
            r = float(np.hypot(f[i, 1], f[i, 2]) / fn[i])
            ratio[name] = r if np.isnan(ratio[name]) else max(ratio[name], r)
            slide[name] = max(slide[name], float(vt[i]))
    return force, ratio, slide, other


def rollout(plan, sm: _sim.SimModel, executor, settings: RolloutSettings | None = None
            ) -> Rollout:
    """Run ``executor`` on ``sm`` along ``plan`` (module docstring).

    Raises:
        InputError: the simulator step differs from the plan's sample spacing, or the
            models differ.
    """
    settings = settings or RolloutSettings()
    if abs(sm.model.opt.timestep - plan.dt) > 1e-12:
        raise InputError(f"sm: simulator step {sm.model.opt.timestep} s differs from the "
                         f"plan's sample spacing {plan.dt} s")
    if sm.robot.name != plan.robot.name:
        raise InputError(f"sm: simulator of {sm.robot.name!r}, plan of {plan.robot.name!r}")
    m = sm.model
    data = mujoco.MjData(m)
    qpos, qvel = _sim.to_mujoco(sm, plan.q[0], plan.v[0])
    data.qpos[:] = qpos
    data.qvel[:] = qvel
    mujoco.mj_forward(m, data)
    r = sm.robot
    n = plan.n - 1
    nq, na = r.nq, r.n_actuated
    names = list(sm.contact_geoms)
    owner = np.full(m.ngeom, -1)
    for i, name in enumerate(names):
        owner[sm.contact_geoms[name]] = i
    is_env = np.zeros(m.ngeom, dtype=bool)
    is_env[list(sm.env_geoms.values())] = True
    Q, V = np.empty((n, nq)), np.empty((n, nq))
    BP, BR, C = np.empty((n, 3)), np.empty((n, 3, 3)), np.empty((n, 3))
    TC, TA = np.empty((n, na)), np.empty((n, na))
    pts = {c: np.empty((n, len(s), 3)) for c, s in sm.contact_sites.items()}
    frc = {c: np.empty((n, 3)) for c in sm.contact_geoms}
    rat = {c: np.empty(n) for c in sm.contact_geoms}
    sld = {c: np.empty(n) for c in sm.contact_geoms}
    oth = np.zeros(n)
    labels: dict[str, float] = {}
    q, v = _sim.from_mujoco(sm, data.qpos, data.qvel)
    buf = deque([(q, v)] * (settings.delay_steps + 1), maxlen=settings.delay_steps + 1)
    fell, t_fall, k_done = False, float("nan"), 0
    t0 = time.perf_counter()
    kd = np.zeros(na) if getattr(executor, "damping", None) is None else \
        np.asarray(executor.damping, dtype=float)
    m.actuator_biasprm[sm.actuator, 2] = -kd
    gates = []  # (geom, contact columns of the plan) of the gated slabs
    if settings.surfaces == "phase-gated":
        for slab in sm.environment.slabs:
            cols = [plan.keys.index(c) for c in slab.contacts]
            gates.append((sm.env_geoms[slab.name], cols))
    saved = {g: (int(m.geom_contype[g]), int(m.geom_conaffinity[g])) for g, _ in gates}
    for k in range(n):
        for g, cols in gates:
            on = plan.active[k + 1, cols].any()
            m.geom_contype[g], m.geom_conaffinity[g] = saved[g] if on else (0, 0)
        qm, vm = buf[0]
        ctrl = np.asarray(executor(k, qm, vm), dtype=float)
        data.ctrl[sm.actuator] = ctrl
        cmd = ctrl - kd * data.qvel[sm.dof_adr]  # the drive's force before its limit
        mujoco.mj_step(m, data)
        tau = data.actuator_force[sm.actuator].copy()
        q, v = _sim.from_mujoco(sm, data.qpos, data.qvel)
        buf.append((q, v))
        Q[k], V[k], TC[k], TA[k] = q, v, cmd, tau
        BP[k], BR[k] = _sim.base_pose(sm, data)
        C[k] = data.subtree_com[sm.root_body]
        for c, s in sm.contact_sites.items():
            pts[c][k] = data.site_xpos[s]
        f, ra, sl, ot = _contacts(sm, data, owner, is_env, names)
        for c in frc:
            frc[c][k], rat[c][k], sld[c][k] = f[c], ra[c], sl[c]
        if ot:
            oth[k] = max(ot.values())
            for lab, val in ot.items():
                labels[lab] = max(labels.get(lab, 0.0), val)
        k_done = k + 1
        pp, pR = planned_base(plan, k + 1)
        if BP[k, 2] < pp[2] - settings.fall_drop or \
                rotation_angle(pR, BR[k]) > settings.fall_tilt:
            if not fell:
                fell, t_fall = True, float(plan.t[k + 1])
            if settings.stop_on_fall:
                break
    wall = time.perf_counter() - t0
    for g, c in saved.items():
        m.geom_contype[g], m.geom_conaffinity[g] = c
    s = slice(0, k_done)
    return Rollout(
        t=plan.t[1:k_done + 1].copy(), q=Q[s], v=V[s], base_pos=BP[s], base_rot=BR[s],
        com=C[s], tau_cmd=TC[s], tau=TA[s],
        saturated=np.abs(TC[s]) > np.asarray(r.torque_limit) * (1 + 1e-9),
        points={c: a[s] for c, a in pts.items()}, force={c: a[s] for c, a in frc.items()},
        ratio={c: a[s] for c, a in rat.items()}, slide_speed={c: a[s] for c, a in sld.items()},
        other=oth[s], other_labels=labels,
        fell=fell, fall_time=t_fall, steps=k_done, wall_time=wall,
        qp_failures=int(getattr(executor, "failures", 0)))


__all__ = ["FORCE_THRESHOLD", "Rollout", "RolloutSettings", "planned_base", "rollout",
           "rotation_angle"]
