"""Exchange format of a motion's dense samples: ``repro export FILE --format npz|csv``.

A trajectory file (:mod:`repro.trajectory`) holds B-spline control points; a
controller, a simulator or another planner wants the motion sampled.  This module
samples a trajectory file with the independent verification
(:func:`repro.verification.verify.sample`: Pinocchio RNEA, the closed-form contact
forces of Eq. 9 at the file's contact points) and writes, per sample:

* ``t`` [s] and ``phase`` (index into the file's ``phases``);
* ``q`` in Pinocchio's **free-flyer convention**: base position in the world [m],
  base orientation as a unit quaternion ``(qx, qy, qz, qw)``, then the actuated
  joints [rad] (:meth:`repro.models.RobotModel.to_freeflyer`; a planar robot is
  the same motion of the 3D free-flyer twin in the x-z plane; a fixed-base robot
  has no base part);
* ``v``, ``a``: the base spatial velocity in the *base* frame (linear [m/s],
  angular [rad/s]) and its time derivative, then the joint rates [rad/s] and
  accelerations [rad/s²] (Pinocchio's free-flyer ``v``, ``a``);
* ``tau`` [N·m]: the actuated joint torques of inverse dynamics with the file's
  contact forces, Γ = [M(q) a + h(q, v) − Σ_p J_pᵀ F_p]_actuated, as verified;
* ``forces`` [N]: each contact point's force of the environment on the robot, world
  axes (0 when the point is not in contact), named ``<contact>[j]``.

The times are the verification's dense grid ``linspace(0, T, ceil(rate T) + 1)`` at
``rate`` (>= 1 kHz, the verification's rule) **plus the left side of every contact
switch**: each switch time is a sample with the phase before the switch; where the grid
holds the switch time too it appears twice, the left side (earlier phase) first (the
forces jump there; ``phase`` tells the two apart).  Samples are sorted by time.

Files: ``npz`` (numpy, no pickle; arrays ``t``, ``phase``, ``q``, ``v``, ``a``,
``tau``, ``forces`` (m, n_points, 3), ``q_names``, ``v_names``, ``joint_names``,
``point_names`` and ``meta`` (a JSON string)); ``csv`` (one row per sample, one column
per scalar: ``t``, ``phase``, ``q:<name>``, ``v:<name>``, ``a:<name>``,
``tau:<joint>``, ``F:<point>:<x|y|z>``) with a ``.json`` sidecar holding ``meta``
(robot, conventions, units, source file).  :func:`load` reads either back.

The one dependency on the verification is :func:`_verified_samples` (the adapter).
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from repro import models, trajectory
from repro.errors import InputError, NotFoundError

#: Output formats.
FORMATS = ("npz", "csv")
#: The verification samples at >= this rate [Hz].
MIN_RATE = 1000.0
#: Refuse exports of more samples than this (runaway memory and disk).
MAX_SAMPLES = 2_000_000

_FF_Q = ("base_x", "base_y", "base_z", "base_qx", "base_qy", "base_qz", "base_qw")
_FF_V = ("base_vx", "base_vy", "base_vz", "base_wx", "base_wy", "base_wz")
_CONVENTION = (
    "q: Pinocchio free-flyer (base position in the world [m], base quaternion x y z w, "
    "joints [rad]); v, a: base spatial velocity in the base frame (linear [m/s], angular "
    "[rad/s]) and its derivative, joints [rad/s], [rad/s^2]; tau: actuated joints [N m], "
    "inverse dynamics with the contact forces; forces: environment on robot at each "
    "contact point, world axes [N], 0 when not in contact; a planar robot moves its 3D "
    "free-flyer twin in the x-z plane")


@dataclass
class ExportedMotion:
    """Dense samples of a motion in the exchange convention (module docstring).

    Attributes:
        t: (m,) times [s]; phase: (m,) phase index.
        q: (m, nq_ff) free-flyer configurations; v, a: (m, nv_ff).
        tau: (m, n_act) joint torques [N·m].
        forces: (m, n_points, 3) world contact forces [N].
        q_names, v_names, joint_names, point_names: column names.
        meta: robot, base, conventions, units, source.
    """

    t: np.ndarray
    phase: np.ndarray
    q: np.ndarray
    v: np.ndarray
    a: np.ndarray
    tau: np.ndarray
    forces: np.ndarray
    q_names: list[str]
    v_names: list[str]
    joint_names: list[str]
    point_names: list[str]
    meta: dict[str, Any] = field(default_factory=dict)


def check_rate(rate: Any) -> float:
    """The sampling rate [Hz] as a float, or InputError (finite, >= :data:`MIN_RATE`)."""
    try:
        r = float(rate)
    except (TypeError, ValueError):
        raise InputError(f"rate: expected a number of Hz, got {rate!r}") from None
    if not np.isfinite(r) or r < MIN_RATE:
        raise InputError(f"rate: the verification samples at >= {MIN_RATE:g} Hz, got {rate!r}")
    return r


def check_format(fmt: str) -> str:
    """The output format, or NotFoundError listing :data:`FORMATS`."""
    f = str(fmt).lower()
    if f not in FORMATS:
        raise NotFoundError("export format", str(fmt), FORMATS)
    return f


def _verified_samples(traj: trajectory.Trajectory, robot: models.RobotModel, rate: float):
    """The adapter to the verification: its dense samples and world contact forces.

    Returns:
        (samples, world forces (m, n_pts, 3) [N]).
    """
    from repro.verification import verify

    s = verify.sample(traj, rate)
    world = getattr(s, "world", None)  # every base (the unified samples)
    if world is None:
        world = s.forces_world
    if world is None:
        raise InputError(f"robot: the verification gives no world forces for {robot.name!r}")
    return s, np.asarray(world, dtype=float)


def sample(path: str | Path, rate: float = 1000.0) -> ExportedMotion:
    """Sample the trajectory file ``path`` (JSON, npz or their directory) at ``rate`` [Hz].

    Raises:
        InputError: unusable file (named by :func:`repro.trajectory.load` or the
            verification) or rate; NotFoundError: unknown robot.
    """
    rate = check_rate(rate)
    traj = trajectory.load(path)
    if traj.contact_model.get("forces_file") or \
            traj.contact_model.get("forces", "closed_form") != "closed_form":
        raise InputError(f"contact_model.forces: {Path(path).name} is a "
                         f"{traj.contact_model.get('forces')!r} motion (forces are NLP "
                         "variables in its forces file); the export samples the closed-form "
                         "forces of Eq. 9 only and would not give the plan's forces")
    T = float(traj.duration)
    if not np.isfinite(T) or T <= 0:
        raise InputError(f"duration: expected a positive number of seconds, got {T!r}")
    if rate * T + 1 > MAX_SAMPLES:
        raise InputError(f"rate: {rate:g} Hz over {T:g} s gives {int(rate * T) + 1} samples, "
                         f"more than {MAX_SAMPLES}")
    robot = models.load(traj.robot)
    s, Fw = _verified_samples(traj, robot, rate)
    m = len(s.t)
    o = np.lexsort((s.phase, s.t))  # by time; at a switch the left side (earlier phase) first
    Fw = Fw[o]
    qs, vs, as_ = [], [], []
    for i in o:
        q, v, a = robot.to_freeflyer(s.q[i], s.v[i], s.a[i])
        qs.append(q)
        vs.append(v)
        as_.append(a)
    nb = 0 if robot.base == "fixed" else 1
    joints = list(robot.joint_names)
    q_names = [*(_FF_Q if nb else ()), *joints]
    v_names = [*(_FF_V if nb else ()), *joints]
    meta = {"format": "repro-samples", "version": 1, "robot": traj.robot,
            "base": robot.base, "convention": _CONVENTION, "rate_hz": rate,
            "duration_s": T, "n_samples": m, "switch_times_s": [float(p["start"])
                                                                 for p in traj.phases[1:]],
            "source": Path(path).name, "scenario": traj.scenario, "method": traj.method,
            "forces": traj.contact_model.get("forces", "closed_form"),
            "mu": traj.contact_model.get("mu")}
    return ExportedMotion(np.asarray(s.t, dtype=float)[o], np.asarray(s.phase, dtype=int)[o],
                          np.array(qs), np.array(vs), np.array(as_),
                          np.asarray(s.gamma, dtype=float)[o], Fw, q_names, v_names, joints,
                          list(s.point_names), meta)


def _columns(em: ExportedMotion) -> tuple[list[str], np.ndarray]:
    names = ["t", "phase", *(f"q:{n}" for n in em.q_names), *(f"v:{n}" for n in em.v_names),
             *(f"a:{n}" for n in em.v_names), *(f"tau:{n}" for n in em.joint_names),
             *(f"F:{p}:{c}" for p in em.point_names for c in "xyz")]
    m = len(em.t)
    data = np.column_stack([em.t, em.phase, em.q, em.v, em.a, em.tau,
                            em.forces.reshape(m, -1)])
    return names, data


def write(em: ExportedMotion, path: str | Path, fmt: str) -> Path:
    """Write ``em`` to ``path`` as ``fmt`` (npz, or csv with a ``.json`` sidecar).

    Raises:
        InputError: ``path`` is a directory or its parent is missing;
        NotFoundError: unknown format.
    """
    fmt = check_format(fmt)
    p = Path(path)
    if p.is_dir():
        raise InputError(f"out: {str(p)!r} is a directory; give a file name")
    if not p.parent.is_dir():
        raise InputError(f"out: directory {str(p.parent)!r} does not exist")
    if fmt == "npz":
        with open(p, "wb") as fh:  # np.savez would append .npz to another suffix
            np.savez(fh, t=em.t, phase=em.phase, q=em.q, v=em.v, a=em.a, tau=em.tau,
                     forces=em.forces, q_names=np.array(em.q_names),
                     v_names=np.array(em.v_names), joint_names=np.array(em.joint_names),
                     point_names=np.array(em.point_names), meta=np.array(json.dumps(em.meta)))
        return p
    names, data = _columns(em)
    header = ",".join(names)
    fmts = ["%.17g"] * data.shape[1]
    fmts[1] = "%d"
    np.savetxt(p, data, delimiter=",", header=header, comments="", fmt=fmts)
    side = {**em.meta, "point_names": em.point_names, "joint_names": em.joint_names}
    p.with_suffix(".json").write_text(json.dumps(side, indent=1))
    return p


def load(path: str | Path) -> ExportedMotion:
    """Read an export written by :func:`write` (``.npz`` or ``.csv`` + ``.json``).

    Raises:
        InputError: missing or unreadable file, or columns that do not match.
    """
    p = Path(path)
    if not p.is_file():
        raise InputError(f"path: export {str(p)!r} not found")
    if p.suffix == ".npz":
        try:
            z = np.load(p, allow_pickle=False)
        except (OSError, ValueError) as exc:
            raise InputError(f"path: {p.name} is not an npz file: {exc}") from None
        with z:
            need = ("t", "phase", "q", "v", "a", "tau", "forces", "q_names", "v_names",
                    "joint_names", "point_names", "meta")
            miss = [k for k in need if k not in z.files]
            if miss:
                raise InputError(f"path: {p.name} lacks {', '.join(miss)}")
            return ExportedMotion(z["t"], z["phase"], z["q"], z["v"], z["a"], z["tau"],
                                  z["forces"], [str(x) for x in z["q_names"]],
                                  [str(x) for x in z["v_names"]],
                                  [str(x) for x in z["joint_names"]],
                                  [str(x) for x in z["point_names"]],
                                  json.loads(str(z["meta"])))
    side = p.with_suffix(".json")
    if not side.is_file():
        raise InputError(f"path: the sidecar {side.name} of {p.name} is missing")
    meta = json.loads(side.read_text())
    header = p.open().readline().strip().split(",")
    data = np.loadtxt(p, delimiter=",", skiprows=1, ndmin=2)
    if data.shape[1] != len(header):
        raise InputError(f"path: {p.name} has {data.shape[1]} columns, header {len(header)}")
    col = {n: i for i, n in enumerate(header)}

    def block(prefix: str) -> tuple[list[str], np.ndarray]:
        names = [n[len(prefix):] for n in header if n.startswith(prefix)]
        return names, data[:, [col[prefix + n] for n in names]]

    qn, q = block("q:")
    vn, v = block("v:")
    _, a = block("a:")
    jn, tau = block("tau:")
    pts = list(meta.get("point_names", []))
    F = data[:, [col[f"F:{pt}:{c}"] for pt in pts for c in "xyz"]].reshape(len(data), -1, 3)
    meta = {k: val for k, val in meta.items() if k not in ("point_names", "joint_names")}
    return ExportedMotion(data[:, col["t"]], data[:, col["phase"]].astype(int), q, v, a, tau,
                          F, qn, vn, jn, pts, meta)


def export(path: str | Path, rate: float = 1000.0, fmt: str = "npz",
           out: str | Path | None = None) -> Path:
    """Sample ``path`` and write it (default: ``<trajectory stem>_<rate>hz.<fmt>`` beside it).

    Returns the written path.
    """
    fmt = check_format(fmt)
    rate = check_rate(rate)
    if out is None:
        src = Path(path)
        base = (src / "trajectory.json") if src.is_dir() else src
        out = base.with_name(f"{base.stem}_{rate:g}hz.{fmt}")
    em = sample(path, rate)
    return write(em, out, fmt)


__all__ = ["FORMATS", "MAX_SAMPLES", "MIN_RATE", "ExportedMotion", "check_format",
           "check_rate", "export", "load", "sample", "write"]
