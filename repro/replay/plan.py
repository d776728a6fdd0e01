"""The planned motion at the simulator's rate: the one adapter to the verification.

Everything the replay needs from a trajectory file comes through :func:`load_plan`:
the file is read with :func:`repro.trajectory.load` and densely sampled by the
verification's :func:`repro.verification.verify.sample` (Pinocchio inverse dynamics
with the phase's closed-form contact forces, Eq. 9), and the exact-cone forces of the
balance check come from :class:`repro.contact.ContactSOCP` on the sampled D2.  This is
the only module of :mod:`repro.replay` that imports :mod:`repro.trajectory` or
:mod:`repro.verification` (their API is being reworked: update here only).

Sampling: the verification samples ``[0, T]`` uniformly at ``rate`` plus the left side
of every contact switch; the plan keeps the uniform grid (at a switch, the value of
the phase that starts there) so that sample ``k`` is the command of control step
``k`` of a simulator running at ``dt = T / (N - 1)`` (1 ms for the committed motions,
whose durations are whole milliseconds).
"""

from __future__ import annotations

import hashlib
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from repro import models
from repro.errors import InfeasibleContactError, InputError, SolverError
from repro.units import GRAVITY


@dataclass(frozen=True)
class PlannedContact:
    """One contact of the motion (a phase's ``contacts`` entry, by key).

    Attributes:
        key: the contact's key in the file (``r_foot``, ``hands``...).
        frame: the robot contact frame (``robot.contact_frames`` name).
        points_local: (k, 3) contact points in the frame [m].
        targets: (k, 3) world targets of the points [m] (the same in every phase).
        normal: (3,) world normal, pointing into the robot (unit).
    """

    key: str
    frame: str
    points_local: np.ndarray
    targets: np.ndarray
    normal: np.ndarray


@dataclass
class Plan:
    """The planned motion sampled at the control rate (``N`` samples, ``dt`` apart).

    Attributes:
        source: the trajectory file [path as given].
        robot: the :class:`repro.models.RobotModel` it was planned for.
        method, scenario: provenance from the file.
        solve: the file's solve record (status, iterations, ...).
        mu: friction coefficient of the plan (``contact_model.mu``).
        duration: T [s]; dt: sample spacing [s]; t: (N,) times [s].
        q, v, a: (N, nq) planned configuration, velocity, acceleration (the suite's
            composite-base coordinates) [m, rad, /s, /s²].
        tau: (N, n_act) planned joint torques with the closed-form forces [N·m].
        com: (N, 3) planned centre of mass [m].
        contacts: key -> :class:`PlannedContact`, in first-appearance order.
        phases: (start, end, active keys) of each phase [s].
        active: (N, n_contacts) whether each contact is planned active.
        force_cf: (N, n_contacts, 3) closed-form world force of each contact on the
            robot (sum over its points) [N]; 0 when inactive.
        force_points: key -> (N, k, 3) closed-form world force of each point [N].
        fn_socp: (N, n_contacts) normal force of each contact in the exact-cone
            optimum (SOCP: Eq. 9's cost, exact Coulomb cones, F_n >= 0) [N], at every
            ``socp_every``-th sample (NaN elsewhere and where it is infeasible).
        socp_infeasible: number of SOCP-checked samples with no admissible force.
        sha256: hash of the trajectory JSON (which file was replayed).
    """

    source: str
    robot: models.RobotModel
    method: str
    scenario: str
    solve: dict
    mu: float
    duration: float
    dt: float
    t: np.ndarray
    q: np.ndarray
    v: np.ndarray
    a: np.ndarray
    tau: np.ndarray
    com: np.ndarray
    contacts: dict[str, PlannedContact]
    phases: list[tuple[float, float, tuple[str, ...]]]
    active: np.ndarray
    force_cf: np.ndarray
    fn_socp: np.ndarray
    force_points: dict[str, np.ndarray] = field(default_factory=dict)
    socp_infeasible: int = 0
    sha256: str = ""
    extra: dict = field(default_factory=dict)

    @property
    def keys(self) -> list[str]:
        """Contact keys in the column order of ``active``, ``force_cf``, ``fn_socp``."""
        return list(self.contacts)

    @property
    def n(self) -> int:
        """Number of samples (control steps + 1)."""
        return int(self.t.size)

    def normal_cf(self) -> np.ndarray:
        """(N, n_contacts) closed-form normal force of each contact [N]."""
        nrm = np.stack([c.normal for c in self.contacts.values()])
        return np.einsum("mkj,kj->mk", self.force_cf, nrm)


def _contact_forces_world(s, traj, keys, frames_of) -> dict[str, np.ndarray]:
    """Contact key -> (m, k, 3) world force of each of its points on the robot [N]."""
    idx = {}
    for j, nm in enumerate(s.point_names):
        idx.setdefault(nm.rsplit("[", 1)[0], []).append(j)
    m = len(s.t)
    if s.forces_world is not None:  # 3D samples carry the world forces
        Fw = s.forces_world
    else:  # planar samples: local (t, n) with t = (n_z, -n_x), n = (n_x, n_z) in (x, z)
        Fw = np.zeros((m, len(s.point_names), 3))
        for k, ph in enumerate(traj.phases):
            rows = s.phase == k
            for c in ph["contacts"]:
                nx, _, nz = np.asarray(c["normal"], dtype=float)
                nn = np.hypot(nx, nz)
                nx, nz = nx / nn, nz / nn
                for j in idx[c["frame"]]:
                    ft, fn = s.forces[rows, j, 0], s.forces[rows, j, 1]
                    Fw[rows, j, 0] = ft * nz + fn * nx
                    Fw[rows, j, 2] = -ft * nx + fn * nz
    return {key: Fw[:, idx[frames_of[key]]] for key in keys}


def _socp_normals(s, traj, robot, keys, frames_of, every: int):
    """(m, n_contacts) exact-cone optimum normal forces at every ``every``-th sample."""
    from repro.contact import Contact, ContactSOCP

    cm = traj.contact_model
    mu = float(cm["mu"])
    m = len(s.t)
    out = np.full((m, len(keys)), np.nan)
    socps: dict[int, tuple] = {}
    infeasible = 0
    planar = robot.base == "planar"
    for i in range(0, m, every):
        k = int(s.phase[i])
        if k not in socps:
            cs, owner = [], []
            for c in traj.phases[k]["contacts"]:
                tg = np.asarray(c["targets"], dtype=float)
                nrm = np.asarray(c["normal"], dtype=float)
                for j, p in enumerate(tg):
                    cs.append(Contact.from_normal(p, nrm, mu, c.get("beta", cm["beta"]),
                                                  c.get("alpha", cm["alpha"]),
                                                  f"{c['key']}[{j}]"))
                    owner.append(keys.index(c["key"]))
            socps[k] = (ContactSOCP(cs, solver="clarabel-native", fmin=0.0,
                                    weight=robot.total_mass * GRAVITY), np.array(owner))
        sol, owner = socps[k]
        d2 = s.d2[i]
        if planar:  # (My, Fx, Fz) -> the 3D wrench of the sagittal plane
            d2 = np.array([0.0, d2[0], 0.0, d2[1], 0.0, d2[2]])
        try:
            f = sol.solve(d2).forces
        except (InfeasibleContactError, SolverError):
            infeasible += 1
            continue
        out[i] = 0.0
        np.add.at(out[i], owner, f[:, 2])
    return out, infeasible


def load_plan(path: str | Path, rate: float = 1000.0, socp_every: int = 10) -> Plan:
    """Read and sample a trajectory file (module docstring).

    Args:
        path: ``trajectory.json`` (or its npz, or their directory).
        rate: sampling rate [Hz] (>= 1000: the verification's dense rate).
        socp_every: solve the exact-cone optimum at every k-th sample (>= 1).

    Raises:
        InputError: unreadable file, a contact key whose frame or targets change
            between phases, a bad ``socp_every``.
    """
    from repro.trajectory import load
    from repro.verification.verify import sample

    if isinstance(socp_every, bool) or not isinstance(socp_every, int | np.integer) or \
            socp_every < 1:
        raise InputError(f"socp_every: expected an integer >= 1, got {socp_every!r}")
    p = Path(path)
    traj = load(p)
    robot = models.load(traj.robot)
    s = sample(traj, rate)
    # the uniform grid: at a switch the verification also samples the left side; keep,
    # at each grid time, the sample of the latest phase (the one starting there)
    T = float(traj.duration)
    grid = np.linspace(0.0, T, int(np.ceil(rate * T)) + 1)
    order = np.lexsort((s.phase, s.t))
    sel = order[np.searchsorted(s.t[order], grid, side="right") - 1]
    if np.any(np.abs(s.t[sel] - grid) > 1e-12 * max(T, 1.0)):
        raise InputError("path: the verification's samples do not contain the uniform grid")
    contacts: dict[str, PlannedContact] = {}
    phases = []
    for i, ph in enumerate(traj.phases):
        ks = []
        for c in ph["contacts"]:
            key = str(c["key"])
            tg = np.asarray(c["targets"], dtype=float)
            nrm = np.asarray(c["normal"], dtype=float)
            nrm = nrm / np.linalg.norm(nrm)
            pl = np.asarray(c.get("points_local") or robot.contact(c["frame"]).points,
                            dtype=float)
            if key in contacts:
                old = contacts[key]
                if old.frame != c["frame"] or old.targets.shape != tg.shape or \
                        np.max(np.abs(old.targets - tg)) > 1e-9 or \
                        np.max(np.abs(old.normal - nrm)) > 1e-9:
                    raise InputError(f"phases[{i}].{key}: the contact changes frame, targets "
                                     "or normal between phases; the replay needs one "
                                     "placement per contact key")
            else:
                contacts[key] = PlannedContact(key, str(c["frame"]), np.atleast_2d(pl),
                                               tg, nrm)
            ks.append(key)
        phases.append((float(ph["start"]), float(ph["end"]), tuple(ks)))
    keys = list(contacts)
    frames_of = {k: c.frame for k, c in contacts.items()}
    act = np.zeros((len(s.t), len(keys)), dtype=bool)
    for i in range(len(s.t)):
        for k in phases[int(s.phase[i])][2]:
            act[i, keys.index(k)] = True
    fpts = _contact_forces_world(s, traj, keys, frames_of)
    fsocp, infeasible = _socp_normals(s, traj, robot, keys, frames_of, int(socp_every))
    nb = robot.n_base
    js = p / "trajectory.json" if p.is_dir() else p.with_suffix(".json")
    return Plan(
        source=str(path), robot=robot, method=traj.method, scenario=traj.scenario,
        solve=dict(traj.solve), mu=float(traj.contact_model["mu"]), duration=T,
        dt=float(grid[1] - grid[0]), t=s.t[sel].copy(), q=s.q[sel].copy(),
        v=s.v[sel].copy(), a=s.a[sel].copy(), tau=s.gamma[sel].copy(),
        com=s.com[sel].copy(), contacts=contacts, phases=phases, active=act[sel],
        force_cf=np.stack([fpts[k][sel].sum(axis=1) for k in keys], axis=1),
        force_points={k: fpts[k][sel].copy() for k in keys}, fn_socp=fsocp[sel],
        socp_infeasible=infeasible,
        sha256=hashlib.sha256(js.read_bytes()).hexdigest(),
        extra={"n_base": nb, "rate": float(rate), "socp_every": int(socp_every)})





def hold(plan: Plan, k: int = 0, duration: float = 1.0) -> Plan:
    """A plan that holds sample ``k`` of ``plan`` for ``duration`` [s].

    q constant, zero velocity and acceleration, the torques and forces of
    sample k (exact statics only if sample k is at rest, as the committed
    motions' first sample is).
    """
    if not 0 <= k < plan.n:
        raise InputError(f"k: expected a sample index in [0, {plan.n}), got {k!r}")
    if not (np.isfinite(duration) and duration > 0):
        raise InputError(f"duration: expected a positive time [s], got {duration!r}")
    n = int(round(duration / plan.dt)) + 1
    rep = lambda x: np.repeat(x[k:k + 1], n, axis=0)  # noqa: E731
    act = set(np.array(plan.keys)[plan.active[k]])
    return Plan(
        source=f"{plan.source} (held at t = {plan.t[k]:.3f} s)", robot=plan.robot,
        method=plan.method, scenario=plan.scenario, solve=plan.solve, mu=plan.mu,
        duration=(n - 1) * plan.dt, dt=plan.dt, t=np.arange(n) * plan.dt, q=rep(plan.q),
        v=np.zeros((n, plan.robot.nv)), a=np.zeros((n, plan.robot.nv)), tau=rep(plan.tau),
        com=rep(plan.com), contacts=plan.contacts,
        phases=[(0.0, (n - 1) * plan.dt, tuple(c for c in plan.keys if c in act))],
        active=rep(plan.active), force_cf=rep(plan.force_cf), fn_socp=rep(plan.fn_socp),
        force_points={c: rep(f) for c, f in plan.force_points.items()},
        sha256=plan.sha256, extra={**plan.extra, "held_sample": int(k)})
__all__ = ["Plan", "PlannedContact", "hold", "load_plan"]
