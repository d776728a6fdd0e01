"""The one adapter between the viewer and the verification.

What a motion looks like at the frames of an animation.

Everything the scene shows of a motion comes from here, computed by the independent
verification's dense sampler (:func:`repro.verification.verify.sample`: Pinocchio
kinematics and dynamics, the closed-form forces of Eq. 9 of each phase at the target
points), never from the optimiser.  Keep every use of :mod:`repro.verification` in
this module: its API is being reworked.

Frames: the sampler runs at ``rate`` (>= 1 kHz, its own minimum) and frame k shows
the sample nearest to t_k = k / fps (at most half a sampling period away, 0.5 ms at
1 kHz; at a contact switch the sampler's right-side sample), the last frame the
final instant.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from repro import models
from repro.errors import InputError
from repro.trajectory import Trajectory

#: A contact is "on the floor" when its normal is +z and its targets are at z = 0 within this [m].
FLOOR_TOL = 1e-3


@dataclass
class ContactTrack:
    """One contact of the robot over the frames.

    Attributes:
        key: contact frame name of the robot (``r_sole``, ``hand``, ...).
        active: (n,) whether the contact is in the current phase.
        points: (n, k, 3) world positions of its points [m] (robot kinematics).
        forces: (n, k, 3) world force of the environment on the robot at each point [N]
            (0 where inactive).
        normals: (n, 3) contact normal of the current phase (world, unit; NaN if inactive).
        on_floor: (n,) the contact is on the floor (normal +z, targets at z = 0).
    """

    key: str
    active: np.ndarray
    points: np.ndarray
    forces: np.ndarray
    normals: np.ndarray
    on_floor: np.ndarray

    @property
    def resultant(self) -> np.ndarray:
        """(n, 3) total force of the contact [N]."""
        return self.forces.sum(axis=1)

    @property
    def application_point(self) -> np.ndarray:
        """Where the resultant acts (n, 3) [m].

        The centre of pressure of the normal forces for a multi-point contact
        (Σ p_i F_n,i / Σ F_n,i), the point itself for a single-point one; the
        points' mean where the total normal force is <= 0.
        """
        if self.points.shape[1] == 1:
            return self.points[:, 0].copy()
        n = np.where(np.isfinite(self.normals), self.normals, 0.0)
        fn = np.einsum("nkj,nj->nk", self.forces, n)
        tot = fn.sum(axis=1)
        mean = self.points.mean(axis=1)
        with np.errstate(divide="ignore", invalid="ignore"):
            cop = np.einsum("nk,nkj->nj", fn, self.points) / tot[:, None]
        return np.where((tot > 0)[:, None], cop, mean)


@dataclass
class MotionFrames:
    """A motion at the frames of an animation (see the module docstring).

    Attributes:
        robot: the :class:`repro.models.RobotModel`.
        t: (n,) frame times [s] (the motion's time, not wall time); t_sample: the
            times of the samples shown [s].
        q: (n, nq) configurations [m, rad]; com: (n, 3) centre of mass [m].
        phase: (n,) phase index; contacts: one :class:`ContactTrack` per robot contact.
        floor_polygons: per phase, the (k, 2) targets (x, y) [m] of its floor contacts.
        mu: friction coefficient of the file's contact model.
        duration: [s]; info: scenario, method, robot, forces (provenance strings).
    """

    robot: models.RobotModel
    t: np.ndarray
    t_sample: np.ndarray
    q: np.ndarray
    com: np.ndarray
    phase: np.ndarray
    contacts: list[ContactTrack]
    floor_polygons: list[np.ndarray]
    mu: float
    duration: float
    info: dict[str, Any] = field(default_factory=dict)

    @property
    def n(self) -> int:
        """Number of frames."""
        return int(self.t.size)


def frame_times(duration: float, fps: float) -> np.ndarray:
    """Frame times k / fps [s] for k = 0 .. floor(duration fps).

    Plus the end if it falls between two frames.
    """
    if not np.isfinite(fps) or fps <= 0 or fps > 1000:
        raise InputError(f"fps: expected a frame rate in (0, 1000] Hz, got {fps!r}")
    k = int(np.floor(duration * fps + 1e-9))
    t = np.arange(k + 1) / fps
    if duration - t[-1] > 1e-9:
        t = np.append(t, duration)
    return t


def _contact_normals(traj: Trajectory) -> list[dict[str, tuple[np.ndarray, bool]]]:
    """Per phase: contact frame -> (unit normal (3,), on the floor)."""
    out = []
    for i, ph in enumerate(traj.phases):
        d: dict[str, tuple[np.ndarray, bool]] = {}
        for c in ph.get("contacts", []):
            try:
                nrm = np.asarray(c["normal"], dtype=float).reshape(3)
                tg = np.atleast_2d(np.asarray(c["targets"], dtype=float))
            except (KeyError, TypeError, ValueError):
                raise InputError(f"phases[{i}]: a contact lacks a valid normal or targets"
                                 ) from None
            nn = np.linalg.norm(nrm)
            if not np.isfinite(nn) or nn == 0:
                raise InputError(f"phases[{i}].{c.get('key')}.normal: not a direction")
            nrm = nrm / nn
            floor = bool(nrm[2] > 1 - 1e-6 and np.all(np.abs(tg[:, 2]) < FLOOR_TOL))
            d[c["frame"]] = (nrm, floor)
        out.append(d)
    return out


def floor_polygons(traj: Trajectory) -> list[np.ndarray]:
    """Per phase, the (x, y) [m] of every target of its floor contacts ((0, 2) if none)."""
    out = []
    for ph in traj.phases:
        pts = [np.atleast_2d(np.asarray(c["targets"], dtype=float))[:, :2]
               for c in ph["contacts"]
               if np.asarray(c["normal"], dtype=float)[2] > 1 - 1e-6 and
               np.all(np.abs(np.atleast_2d(np.asarray(c["targets"], dtype=float))[:, 2])
                      < FLOOR_TOL)]
        out.append(np.vstack(pts) if pts else np.zeros((0, 2)))
    return out


def frames(traj: Trajectory, fps: float = 25.0, rate: float = 1000.0) -> MotionFrames:
    """The motion ``traj`` at ``fps`` frames per second (module docstring).

    Args:
        traj: a loaded trajectory file (:func:`repro.trajectory.load`).
        fps: frames per second of the animation [Hz] (motion time).
        rate: sampling rate of the verification's dense sampler [Hz] (>= 1000).

    Raises:
        InputError: bad fps/rate or an inconsistent file (named field).
        NotFoundError: the file names an unknown robot.
    """
    from repro.verification import verify

    robot = models.load(traj.robot)
    s = verify.sample(traj, rate)
    T = float(traj.duration)
    t = frame_times(T, fps)
    idx = np.clip(np.searchsorted(s.t, t), 0, s.t.size - 1)
    prev = np.clip(idx - 1, 0, s.t.size - 1)
    idx = np.where(np.abs(s.t[prev] - t) < np.abs(s.t[idx] - t), prev, idx)
    # at a switch the sampler holds the left side first: prefer the later (right) sample
    nxt = np.clip(idx + 1, 0, s.t.size - 1)
    idx = np.where(s.t[nxt] == s.t[idx], nxt, idx)
    n = t.size
    normals = _contact_normals(traj)
    ph = np.asarray(s.phase)[idx]
    q = np.asarray(s.q)[idx]
    names = list(s.point_names)
    groups: dict[str, list[int]] = {}
    for p, nm in enumerate(names):
        groups.setdefault(nm.rsplit("[", 1)[0], []).append(p)
    if s.forces_world is not None:
        fw = np.asarray(s.forces_world)[idx]
    else:  # planar: local (t, n) in the x-z plane -> world, with the phase's normals
        fl = np.asarray(s.forces)[idx]
        fw = np.zeros((n, len(names), 3))
        for key, ids in groups.items():
            for i in range(n):
                nr = normals[ph[i]].get(key)
                if nr is None:
                    continue
                n2 = np.array([nr[0][0], nr[0][2]])
                n2 = n2 / np.linalg.norm(n2)
                tang = np.array([n2[1], -n2[0]])
                for p in ids:
                    w = fl[i, p, 0] * tang + fl[i, p, 1] * n2
                    fw[i, p] = [w[0], 0.0, w[1]]
    act = np.asarray(s.active)[idx]
    tracks = []
    data = robot.model.createData()
    import pinocchio as pin

    placements = []
    for i in range(n):
        pin.framesForwardKinematics(robot.model, data, q[i])
        placements.append({k: (data.oMf[c.frame_id].rotation.copy(),
                               data.oMf[c.frame_id].translation.copy())
                           for k, c in robot.contact_frames.items()})
    for key, cf in robot.contact_frames.items():
        ids = groups.get(key, [])
        loc = np.atleast_2d(cf.points)
        pts = np.array([loc @ placements[i][key][0].T + placements[i][key][1] for i in range(n)])
        nrm = np.full((n, 3), np.nan)
        floor = np.zeros(n, dtype=bool)
        for i in range(n):
            nr = normals[ph[i]].get(key)
            if nr is not None:
                nrm[i], floor[i] = nr
        a = act[:, ids].any(axis=1) if ids else np.zeros(n, dtype=bool)
        F = fw[:, ids] if ids else np.zeros((n, len(loc), 3))
        tracks.append(ContactTrack(key, a, pts, np.where(a[:, None, None], F, 0.0), nrm,
                                   floor & a))
    info = {"robot": traj.robot, "scenario": traj.scenario, "method": traj.method,
            "forces": str(traj.contact_model.get("forces", "closed_form")),
            "status": str(traj.solve.get("status", "")) if isinstance(traj.solve, dict)
            else ""}
    return MotionFrames(robot, t, np.asarray(s.t)[idx], q, np.asarray(s.com)[idx], ph, tracks,
                        floor_polygons(traj), float(traj.contact_model["mu"]), T, info)


__all__ = ["ContactTrack", "FLOOR_TOL", "MotionFrames", "floor_polygons", "frame_times",
           "frames"]
