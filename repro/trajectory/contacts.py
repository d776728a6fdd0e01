"""The contacts of a trajectory file per phase, in one layout for every robot.

The contacts of a trajectory file, per phase, in one layout for planar, spatial and
fixed-base robots: the closed-form force maps (Eq. 9), the contact frames, the targets,
the minimal contact coordinates (drift) and the ramped maps.

Every robot is treated as a 3D multibody (the planar ``hrp2_2d`` is one moving in the
world x-z plane).  The wrench is ``D2 = [Mx, My, Mz, Fx, Fy, Fz]`` [N·m, N] (world frame,
moments about the world origin, the sign of Eq. 9: ``Σ_i [P̂_i A_i; A_i] F_i + D2 = 0``,
:func:`repro.dynamics.split`).  Every point p of every robot contact frame has local
forces ``F_p = (F_t1, F_t2, F_n)`` [N] in its contact frame ``A_p = (t1, t2, n)`` (world
columns) and ``F_loc = K · D2``:

* **spatial** robots: each active point is a ``repro.contact.Contact.from_normal(target,
  normal, μ, β, α)`` and ``K = closed_form_map(stance)`` (3n × 6);
* **planar** robots: each active point is a ``repro.contact.Contact2D`` in the (x, z)
  plane (tangent ``t = (n_z, −n_x)``) and the 3×3 planar map of
  :func:`repro.contact.closed_form_map_2d` acts on (My, Fx, Fz); embedded here as
  ``t1 = (t_x, 0, t_z)``, ``t2 = y``, ``n = (n_x, 0, n_z)`` (the axes of
  :func:`repro.contact.planar_to_3d`), ``F_t2 = 0`` and the columns Mx, Mz, Fy of K zero;
* **fixed**-base robots have no contacts (and no D2).

The drift of a contact is measured on its **minimal coordinates** (the rows the motion
imposes |r| <= ε on), all in metres:

* a flat contact (several points; a sole): the frame origin's position error, and its
  orientation error times the contact's half length L (the largest distance of a point
  from the frame origin, so the row is about how far a corner moves): spatial
  ``[p − p* ; ½ vee(R*ᵀR − RᵀR*) · L]`` (6 rows, :mod:`repro.contact.pose`), planar
  ``[x − x*, z − z*, (sin θ − sin θ*) · L]`` (3 rows, sin θ = R[0, 2]);
* a point contact (a hand): the point's position error (spatial 3 rows, planar x and z).

The target pose p*, R* of a flat contact is the rigid fit (Kabsch) of its local points
onto its target points (exact for targets written from a placement).

β ramps (``ramp > 0``, :mod:`repro.trajectory.ramps`) make K constant per interval of the
file's ``edges``: :meth:`Stance.maps` takes the interval of each time within its phase.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from repro.curves.partition import Partition
from repro.errors import DegenerateContactError, InputError

__all__ = ["POINTS_TOL", "ContactPose", "Stance", "stance"]

#: Tolerance on a file's points_local against the robot's contact points [m].
POINTS_TOL = 1e-9


@dataclass
class ContactPose:
    """The minimal coordinates of one active contact in one phase (module docstring).

    Attributes:
        key: the contact's key in the file; contact: robot contact name; frame: its
            Pinocchio frame; ids: its point indices in :attr:`Stance.points`.
        kind: ``"placement"`` (flat contact) or ``"point"``.
        position: (3,) target of the frame origin (placement) or of the point [m].
        rotation: (3, 3) target orientation (placement) or None.
        local_point: (3,) the point in the frame (point kind) [m].
        length: L [m] (placement: the orientation rows are scaled by it; point: 1).
        tolerance: ε [m] of every row.
        rows: row labels, e.g. ``"r_foot.x"`` ... ``"r_foot.rz"``.
    """

    key: str
    contact: str
    frame: str
    ids: list[int]
    kind: str
    position: np.ndarray
    rotation: np.ndarray | None
    local_point: np.ndarray
    length: float
    tolerance: float
    rows: list[str]


@dataclass
class Stance:
    """Per-phase contact data of a trajectory (module docstring for the conventions).

    Attributes:
        base: ``"spatial"``, ``"planar"`` or ``"fixed"``.
        points: (contact name, Pinocchio frame, point in the frame [m]) of every point of
            every robot contact frame (``robot.contact_frames`` order); point_names:
            ``"<contact>[j]"``; frames: contact name -> its point indices.
        phases: the phase partition (starts and the duration) [s]; starts, ends: [s].
        K, Kw: (n_phases, 3 n_pts, 6) local and world closed-form maps (rows of inactive
            points 0): ``F_loc[p] = K[k, 3p:3p+3] @ D2``.
        R: (n_phases, n_pts, 3, 3) contact frames (t1, t2, n) (identity if inactive).
        W: (n_phases, 6, 3 n_pts) wrench of local forces applied at the targets
            (``W @ K = −I`` on the wrench components the stance controls).
        active: (n_phases, n_pts) bool; targets: (n_phases, n_pts, 3) [m] (NaN inactive).
        contacts: per phase the stance (``Contact`` or ``Contact2D``) in its order; order:
            per phase the point index of each stance contact.
        keys: per phase the contact keys; flat: per phase (key, ids) of each flat
            contact (>= 2 coplanar points in 2D, >= 3 in 3D); poses: per phase the
            :class:`ContactPose` of each contact.
        mu, fmin: friction coefficient [-] and minimum normal force [N] of the file.
        intervals, interval_K, interval_Kw, interval_phase, first, last: per-interval
            maps (β ramps only; None otherwise).
    """

    base: str
    points: list[tuple[str, str, np.ndarray]]
    point_names: list[str]
    frames: dict[str, list[int]]
    phases: Partition | None
    starts: np.ndarray
    ends: np.ndarray
    K: np.ndarray
    Kw: np.ndarray
    R: np.ndarray
    W: np.ndarray
    active: np.ndarray
    targets: np.ndarray
    contacts: list[list[Any]]
    order: list[list[int]]
    keys: list[list[str]]
    flat: list[list[tuple[str, list[int]]]]
    poses: list[list[ContactPose]]
    mu: float
    fmin: float
    intervals: Partition | None = None
    interval_K: np.ndarray | None = None
    interval_Kw: np.ndarray | None = None
    interval_phase: np.ndarray | None = None
    first: np.ndarray | None = None
    last: np.ndarray | None = None
    notes: list[str] = field(default_factory=list)

    @property
    def n_points(self) -> int:
        """Number of robot contact points."""
        return len(self.points)

    @property
    def n_phases(self) -> int:
        """Number of phases."""
        return len(self.starts)

    @property
    def ramped(self) -> bool:
        """True if the maps are per interval (β ramps)."""
        return self.interval_K is not None

    def phase_at(self, t: Any) -> np.ndarray:
        """Phase index of times t [s] (the right phase at a switch: the span rule)."""
        return self.phases.locate(t) if self.phases is not None else \
            np.zeros(np.size(t), dtype=int)

    def interval_at(self, t: Any, phase: Any) -> np.ndarray:
        """Ramp-interval index of times t within their phases (β ramps only)."""
        i = self.intervals.locate(t)
        ph = np.asarray(phase, dtype=int)
        return np.clip(i, self.first[ph], self.last[ph])

    def maps(self, t: Any, phase: Any) -> tuple[np.ndarray, np.ndarray]:
        """Local and world maps (m, 3 n_pts, 6) at times t (m,) [s] in phases ``phase``."""
        ph = np.broadcast_to(np.asarray(phase, dtype=int), np.shape(np.atleast_1d(t)))
        if self.interval_K is None:
            return self.K[ph], self.Kw[ph]
        i = self.interval_at(t, ph)
        return self.interval_K[i], self.interval_Kw[i]

    # legacy name (repro.verification.spatial.Stances3D)
    def maps_at(self, t: Any, phase: Any) -> tuple[np.ndarray, np.ndarray]:
        """Local and world maps at times t (legacy name of :meth:`maps`)."""
        return self.maps(t, phase)

    def K_at(self, t: Any, phase: Any) -> np.ndarray:  # noqa: N802 (legacy name)
        """Local maps at times t (legacy planar name)."""
        return self.maps(t, phase)[0]

    def switch_times(self) -> np.ndarray:
        """Times where the forces may jump [s].

        Times where the forces may jump: the phase switches, and with β ramps the
        interval edges inside a phase where the map changes [s].
        """
        sw = list(self.starts[1:])
        if self.interval_K is not None:
            e = self.intervals.edges
            for i in range(1, len(e) - 1):
                if not np.array_equal(self.interval_K[i - 1], self.interval_K[i]):
                    sw.append(float(e[i]))
        return np.unique(np.asarray(sw, dtype=float))


# --------------------------------------------------------------------------- helpers
def _finite(x: Any, shape: tuple[int, ...], name: str) -> np.ndarray:
    try:
        a = np.asarray(x, dtype=float)
    except (TypeError, ValueError):
        raise InputError(f"{name}: expected numbers, got {x!r:.60}") from None
    if a.shape != shape or not np.all(np.isfinite(a)):
        raise InputError(f"{name}: expected finite numbers of shape {shape}, got shape "
                         f"{a.shape}")
    return a


def _positive(x: Any, name: str, allow_zero: bool = False) -> float:
    try:
        v = float(x)
    except (TypeError, ValueError):
        raise InputError(f"{name}: expected a number, got {x!r:.60}") from None
    if not np.isfinite(v) or v < 0 or (v == 0 and not allow_zero):
        raise InputError(f"{name}: must be finite and {'>=' if allow_zero else '>'} 0, "
                         f"got {x!r}")
    return v


def rigid_fit(local: np.ndarray, world: np.ndarray, planar: bool
              ) -> tuple[np.ndarray, np.ndarray, float]:
    """Rigid fit of local points onto world points (Kabsch).

    Rotation R and origin p with ``world ≈ p + R @ local`` (least squares, Kabsch; a
    rotation about y only for planar contacts), and the largest residual [m].
    """
    cl, cw = local.mean(axis=0), world.mean(axis=0)
    A, B = local - cl, world - cw
    if planar:
        a2, b2 = A[:, [0, 2]], B[:, [0, 2]]
        # angle θ of Ry(θ): x' = c x + s z, z' = −s x + c z
        num = np.sum(a2[:, 1] * b2[:, 0] - a2[:, 0] * b2[:, 1])
        den = np.sum(a2[:, 0] * b2[:, 0] + a2[:, 1] * b2[:, 1])
        th = np.arctan2(num, den) if (abs(num) + abs(den)) > 0 else 0.0
        c, s = np.cos(th), np.sin(th)
        R = np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])
    else:
        H = A.T @ B
        U, _, Vt = np.linalg.svd(H)
        d = np.sign(np.linalg.det(Vt.T @ U.T)) or 1.0
        R = Vt.T @ np.diag([1.0, 1.0, d]) @ U.T
    p = cw - R @ cl
    res = float(np.max(np.linalg.norm(world - (p + local @ R.T), axis=1)))
    return R, p, res


def _pose(key: str, contact: str, frame: str, ids: list[int], local: np.ndarray,
          targets: np.ndarray, base: str, tol: float, where: str) -> ContactPose:
    planar = base == "planar"
    if len(ids) > 1:
        R, p, res = rigid_fit(local, targets, planar)
        if res > 1e-6:
            raise InputError(f"{where}.targets: the targets of the flat contact {key!r} are "
                             f"not a rigid placement of its points (residual {res:.3g} m)")
        L = float(np.max(np.linalg.norm(local, axis=1)))
        if L <= 0:
            raise InputError(f"{where}: flat contact {key!r} has all its points at the "
                             "frame origin")
        rows = ([f"{key}.x", f"{key}.z", f"{key}.pitch"] if planar else
                [f"{key}.{a}" for a in ("x", "y", "z", "rx", "ry", "rz")])
        return ContactPose(key, contact, frame, ids, "placement", p, R, np.zeros(3), L, tol,
                           rows)
    rows = [f"{key}.x", f"{key}.z"] if planar else [f"{key}.{a}" for a in ("x", "y", "z")]
    return ContactPose(key, contact, frame, ids, "point", targets[0].copy(), None,
                       local[0].copy(), 1.0, tol, rows)


# --------------------------------------------------------------------------- the stance
def stance(traj: Any, robot: Any, drift_tolerance: float | None = None) -> Stance:
    """The :class:`Stance` of a trajectory for its robot (module docstring).

    Args:
        traj: a :class:`repro.trajectory.Trajectory`.
        robot: its robot model (``base``, ``contact_frames``, ``model``).
        drift_tolerance: ε [m] of contacts that state none (default: the file's
            ``tolerances.drift`` or :data:`repro.trajectory.tolerances.DEFAULTS`).

    Raises:
        InputError: a phase or contact field is missing or inconsistent (named).
        DegenerateContactError: a phase's stance has a singular Ω (e.g. one point in 2D).
    """
    from repro.contact import Contact, Contact2D, closed_form_map, closed_form_map_2d
    from repro.trajectory.tolerances import DEFAULTS

    base = getattr(robot, "base", "fixed")
    cm = traj.contact_model if isinstance(traj.contact_model, dict) else {}
    if "mu" not in cm:
        raise InputError("contact_model.mu: missing")
    mu = _positive(cm["mu"], "contact_model.mu", allow_zero=True)
    fmin = _positive(cm.get("fmin", 0.0), "contact_model.fmin", allow_zero=True)
    beta0 = _positive(cm.get("beta", 1.0), "contact_model.beta")
    alpha0 = _positive(cm.get("alpha", 1.0), "contact_model.alpha")
    if drift_tolerance is None:
        tols = getattr(traj, "tolerances", None) or {}
        drift_tolerance = float(tols.get("drift", DEFAULTS.drift))
    frames_robot = dict(getattr(robot, "contact_frames", {}) or {})
    pts: list[tuple[str, str, np.ndarray]] = []
    names: list[str] = []
    frames: dict[str, list[int]] = {}
    for name, cf in frames_robot.items():
        frames[name] = []
        for j, p in enumerate(np.atleast_2d(cf.points)):
            frames[name].append(len(pts))
            pts.append((name, cf.frame, np.asarray(p, dtype=float)))
            names.append(f"{name}[{j}]")
    n_pts, phases = len(pts), traj.phases
    if not isinstance(phases, list) or not phases:
        raise InputError("phases: at least one phase is needed")
    n_ph = len(phases)
    K = np.zeros((n_ph, 3 * n_pts, 6))
    Kw = np.zeros_like(K)
    W = np.zeros((n_ph, 6, 3 * n_pts))
    R = np.tile(np.eye(3), (n_ph, max(n_pts, 1), 1, 1))[:, :n_pts]
    active = np.zeros((n_ph, n_pts), dtype=bool)
    targets = np.full((n_ph, n_pts, 3), np.nan)
    stances, orders, keys, flats, poses = [], [], [], [], []
    ramps: dict[str, float] = {}
    weights: list[list[tuple[float, float]]] = []
    for i, ph in enumerate(phases):
        where_ph = f"phases[{i}]"
        cs_list = ph.get("contacts") if isinstance(ph, dict) else None
        if not isinstance(cs_list, list):
            raise InputError(f"{where_ph}.contacts: expected a list")
        if base == "fixed" and cs_list:
            raise InputError(f"{where_ph}.contacts: a fixed-base robot has no contacts")
        if base != "fixed" and not cs_list:
            raise InputError(f"{where_ph}.contacts: a floating-base phase needs at least "
                             "one contact")
        cs, idx, ks, fl, po, seen, wts = [], [], [], [], [], set(), []
        for j, c in enumerate(cs_list):
            where = f"{where_ph}.contacts[{j}]"
            if not isinstance(c, dict):
                raise InputError(f"{where}: expected a table")
            for k in ("key", "frame", "targets", "normal"):
                if k not in c:
                    raise InputError(f"{where}.{k}: missing")
            fr = c["frame"]
            if fr not in frames:
                raise InputError(f"{where}.frame: unknown contact frame {fr!r} of "
                                 f"{getattr(robot, 'name', 'the robot')} (available: "
                                 f"{', '.join(frames) or 'none'})")
            if fr in seen:
                raise InputError(f"{where}.frame: {fr!r} appears twice in the phase")
            seen.add(fr)
            ids = frames[fr]
            loc = np.array([pts[p][2] for p in ids])
            tg = _finite(c["targets"], (len(ids), 3), f"{where}.targets")
            if c.get("points_local") is not None:
                pl = _finite(c["points_local"], (len(ids), 3), f"{where}.points_local")
                if np.max(np.abs(pl - loc)) > POINTS_TOL:
                    raise InputError(f"{where}.points_local: differ from the robot's contact "
                                     f"points of {fr!r} by {np.max(np.abs(pl - loc)):.3g} m")
            nrm = _finite(c["normal"], (3,), f"{where}.normal")
            if abs(np.linalg.norm(nrm) - 1.0) > 1e-6:
                raise InputError(f"{where}.normal: must be a unit vector, norm "
                                 f"{np.linalg.norm(nrm):.9g}")
            beta = _positive(c.get("beta", beta0), f"{where}.beta")
            alpha = _positive(c.get("alpha", alpha0), f"{where}.alpha")
            ramp = _positive(c.get("ramp", 0.0), f"{where}.ramp", allow_zero=True)
            key = str(c["key"])
            ramps[key] = max(ramps.get(key, 0.0), ramp)
            eps = _positive(c.get("drift_tolerance", drift_tolerance),
                            f"{where}.drift_tolerance", allow_zero=True)
            if base == "planar":
                if abs(nrm[1]) > 1e-9 or np.any(np.abs(tg[:, 1]) > 1e-9):
                    raise InputError(f"{where}: a planar contact lies in the x-z plane "
                                     "(normal and targets with y = 0)")
                for jj, pi in enumerate(ids):
                    c2 = Contact2D.from_normal(tg[jj, [0, 2]], nrm[[0, 2]], mu, beta, alpha,
                                               f"{key}[{jj}]")
                    t = np.array([c2.rotation[0, 0], 0.0, c2.rotation[1, 0]])
                    n = np.array([c2.rotation[0, 1], 0.0, c2.rotation[1, 1]])
                    R[i, pi] = np.column_stack([t, np.cross(n, t), n])
                    cs.append(c2)
            else:
                for jj, pi in enumerate(ids):
                    ct = Contact.from_normal(tg[jj], nrm, mu, beta, alpha, f"{key}[{jj}]")
                    R[i, pi] = ct.rotation
                    cs.append(ct)
            for jj, pi in enumerate(ids):
                idx.append(pi)
                wts.append((beta, alpha))
                active[i, pi] = True
                targets[i, pi] = tg[jj]
            ks.append(key)
            if len(ids) >= (2 if base == "planar" else 3):
                fl.append((key, list(ids)))
            po.append(_pose(key, fr, frames_robot[fr].frame, list(ids), loc, tg, base, eps,
                            where))
        if cs:
            try:
                Kc = closed_form_map_2d(cs) if base == "planar" else closed_form_map(cs)
            except DegenerateContactError as exc:
                raise DegenerateContactError(f"{where_ph}: {exc}") from exc
            _place(K, Kw, W, i, Kc, idx, R[i], targets[i], base)
        stances.append(cs)
        orders.append(idx)
        keys.append(ks)
        flats.append(fl)
        poses.append(po)
        weights.append(wts)
    starts = np.array([float(p["start"]) for p in phases])
    ends = np.array([float(p["end"]) for p in phases])
    part = Partition(np.append(starts, ends[-1]), "phases") if n_ph else None
    st = Stance(base, pts, names, frames, part, starts, ends, K, Kw, R, W, active, targets,
                stances, orders, keys, flats, poses, mu, fmin)
    if any(r > 0 for r in ramps.values()):
        _ramped_maps(traj, st, ramps)
    return st


def _place(K: np.ndarray, Kw: np.ndarray, W: np.ndarray, i: int, Kc: np.ndarray,
           idx: list[int], R: np.ndarray, targets: np.ndarray, base: str) -> None:
    """Write a phase's stance map Kc (stance order) into the padded 3D layout."""
    from repro.contact import skew

    K[i] = 0.0
    Kw[i] = 0.0
    for j, pi in enumerate(idx):
        if base == "planar":
            Kl = np.zeros((3, 6))
            Kl[0, [1, 3, 5]] = Kc[2 * j]
            Kl[2, [1, 3, 5]] = Kc[2 * j + 1]
        else:
            Kl = Kc[3 * j:3 * j + 3]
        K[i, 3 * pi:3 * pi + 3] = Kl
        Kw[i, 3 * pi:3 * pi + 3] = R[pi] @ Kl
        W[i, :3, 3 * pi:3 * pi + 3] = skew(targets[pi]) @ R[pi]
        W[i, 3:, 3 * pi:3 * pi + 3] = R[pi]


def _ramped_maps(traj: Any, st: Stance, ramps: dict[str, float]) -> None:
    """Per-interval maps with the β ramps of :mod:`repro.trajectory.ramps`."""
    from repro.contact import Contact, Contact2D, closed_form_map, closed_form_map_2d
    from repro.trajectory.ramps import interval_factors

    if traj.edges is None:
        raise InputError("edges: a trajectory with β ramps must store its interval edges")
    part = Partition(traj.edges, "edges")
    e = part.edges
    mids = part.midpoints
    iph = st.phase_at(mids)
    facs = interval_factors(
        e, [(p["start"], p["end"], [c["key"] for c in p["contacts"]]) for p in traj.phases],
        ramps)
    iK = np.empty((len(mids), *st.K.shape[1:]))
    iKw = np.empty_like(iK)
    dummy_W = np.zeros_like(st.W[0:1])
    for i, f in enumerate(facs):
        k = int(iph[i])
        if all(v == 1.0 for v in f.values()):
            iK[i], iKw[i] = st.K[k], st.Kw[k]
            continue
        cs = []
        for c in st.contacts[k]:
            key = c.name.rsplit("[", 1)[0]
            if st.base == "planar":
                cs.append(Contact2D(c.position, c.rotation, c.mu, c.beta * f[key], c.alpha,
                                    c.name))
            else:
                cs.append(Contact(c.position, c.rotation, c.mu, c.beta * f[key], c.alpha,
                                  c.name))
        Kc = closed_form_map_2d(cs) if st.base == "planar" else closed_form_map(cs)
        Ki = np.zeros((1, *st.K.shape[1:]))
        Kwi = np.zeros_like(Ki)
        _place(Ki, Kwi, dummy_W, 0, Kc, st.order[k], st.R[k], st.targets[k], st.base)
        iK[i], iKw[i] = Ki[0], Kwi[0]
    missing = [k for k in range(st.n_phases) if not np.any(iph == k)]
    if missing:
        raise InputError(f"edges: phase {missing[0]} contains no interval")
    st.intervals, st.interval_K, st.interval_Kw, st.interval_phase = part, iK, iKw, iph
    st.first = np.array([np.flatnonzero(iph == k).min() for k in range(st.n_phases)])
    st.last = np.array([np.flatnonzero(iph == k).max() for k in range(st.n_phases)])
