"""The exact functions of a motion, written once, on every scalar backend.

:class:`MotionFunctions` turns a :class:`~repro.trajectory.Trajectory` into functions of
time: the configuration q(t), velocity q̇(t), acceleration q̈(t) (the piecewise-polynomial
B-spline, :class:`repro.curves.evaluate.SplineEvaluator`), the joint torques Γ(t) (Eq. 7
with the contact forces), the contact forces F(t) (the closed form of Eq. 9 per phase
with its β ramps, :mod:`repro.trajectory.contacts`, or the optimiser's force polynomials
corrected to balance the motion exactly), the contact-drift residuals on minimal
coordinates, the self-collision sphere distances and the robot–environment distances.
Each is callable on

* float times (m,) [s] → float arrays (m, dim);
* numpy time jets (:class:`repro.scalars.taylor.Jet` of shape (m,)) → jets (Taylor
  coefficients of the quantity about each time);
* time jets with :class:`repro.scalars.intervals.Interval` coefficients → interval
  jets, i.e. rigorous enclosures — what :func:`repro.bounds.certify` and
  :func:`repro.bounds.remainder_margin` need, so an optimiser's margin loop can
  tighten every family with the same functions the verification certifies.

The dynamics are the generic ones of :mod:`repro.dynamics` (RNEA, kinematics, Jacobian
transposes), never Pinocchio's compiled algorithms, so they run on jets; the dense
verification cross-checks them against Pinocchio.

**Where a function is smooth.**  Each quantity is smooth inside the pieces of
:attr:`MotionFunctions.partition`: the knot spans, cut at the contact switches and at
the file's interval edges (β ramps and force polynomials are constant/polynomial per
interval).  A time belongs to the piece on its right at an edge (the span rule of
:class:`repro.curves.partition.Partition`); a time interval (an interval jet) to the
piece containing it — an interval that straddles an edge raises :class:`InputError`.
The phase of a time can be forced with ``phase=`` (the left side of a switch).  Switch
times and edges within 1e-9 of a knot are snapped onto the knot (float rounding of the
files' edges), so that no interval straddles a knot by one ulp.

**Contact families as certificate rows** (:meth:`contact_rows`, one phase at a time;
all of them must be >= 0): per active point, ``F_n − fmin + tol_u`` (unilaterality),
``μ F_n + tol_f`` and ``(μ F_n + tol_f)² − |F_t|²`` (the exact Coulomb cone
``|F_t| <= μ F_n + tol_f`` in a smooth form) [N, N, N²].

Caveat: rigorous for the piecewise polynomial with the float power-basis coefficients of
its spans (exact to ~1e-16 relative of the B-spline) and for the float closed-form maps
taken as exact.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from repro.curves.evaluate import SplineEvaluator
from repro.curves.partition import Partition
from repro.errors import InputError

__all__ = ["MotionFunctions", "check", "load_robot"]


def load_robot(traj: Any) -> Any:
    """The robot model a trajectory names (:func:`repro.models.load`)."""
    from repro import models

    return models.load(traj.robot)


def check(traj: Any, robot: Any) -> None:
    """Check the parts of an in-memory trajectory the functions read.

    The parts of an in-memory trajectory the functions read, against its robot
    (coordinates, control points, phases); InputError naming the field.
    """
    from repro.trajectory.file import BASE_COORDINATES, check_phases

    base = getattr(robot, "base", "fixed")
    names = [*BASE_COORDINATES[base], *robot.joint_names]
    if list(traj.coordinates) != names:
        raise InputError(f"coordinates: expected the {len(names)} coordinates of "
                         f"{getattr(robot, 'name', 'the robot')} (base {BASE_COORDINATES[base]} "
                         "then its joint names)")
    if getattr(traj, "base", None) is not None and traj.base != base:
        raise InputError(f"base: the file's convention {traj.base!r} is not the robot's "
                         f"{base!r}")
    P = np.asarray(traj.control_points)
    if P.ndim != 2 or P.shape[1] != robot.model.nq or not np.all(np.isfinite(P)):
        raise InputError(f"control_points: expected finite (n_ctrl, {robot.model.nq}), got "
                         f"{P.shape}")
    check_phases(traj.phases, traj.duration)


def _is_jet(x: Any) -> bool:
    from repro.scalars.taylor import Jet

    return isinstance(x, Jet)


def _bounds(t: Any) -> tuple[np.ndarray, np.ndarray]:
    """Float (lo, hi) of times or of the constant term of a time jet."""
    from repro.scalars.intervals import Interval

    if _is_jet(t):
        c0 = t.coefficients[0]
        if isinstance(c0, Interval):
            return np.asarray(c0.lo, dtype=float), np.asarray(c0.hi, dtype=float)
        a = np.asarray(c0, dtype=float)
        return a, a
    a = np.atleast_1d(np.asarray(t, dtype=float))
    return a, a


def _snap(values: np.ndarray, edges: np.ndarray, tol: float) -> np.ndarray:
    out = np.array(values, dtype=float)
    for i, v in enumerate(out):
        j = int(np.argmin(np.abs(edges - v)))
        if abs(edges[j] - v) <= tol:
            out[i] = edges[j]
    return out


class MotionFunctions:
    """The functions of a motion (module docstring).

    Args:
        traj: the motion.
        robot: its robot model (default: ``repro.models.load(traj.robot)``); for
            fixed-base robots any object with ``model``, ``base = "fixed"``, ``n_base``,
            ``joint_names`` and the limits.
        forces: the optimiser's :class:`repro.trajectory.forces.ForcePolynomials` of a
            ``qp_forces`` motion (the forces are then F* = F + K·(D2 + W·F), which
            balance the motion exactly); None: the closed form of Eq. 9.
        drift_tolerance: ε [m] for contacts that state none (default: the file's).

    Attributes:
        stance: :class:`repro.trajectory.contacts.Stance`; spline:
        :class:`repro.curves.evaluate.SplineEvaluator` of (q, q̇, q̈); partition: the
        smooth pieces; pairs: the self-collision sphere pairs (empty if none).
    """

    def __init__(self, traj: Any, robot: Any = None, forces: Any = None,
                 drift_tolerance: float | None = None):
        from repro.dynamics import ContactPoint
        from repro.trajectory.contacts import stance

        self.traj = traj
        self.robot = robot if robot is not None else load_robot(traj)
        self.base = getattr(self.robot, "base", "fixed")
        self.n_base = int(self.robot.n_base) if hasattr(self.robot, "n_base") else 0
        check(traj, self.robot)
        sp = traj.spline()
        P = np.asarray(traj.control_points, dtype=float)
        self.spline = SplineEvaluator(sp, P, 2)
        self.stance = stance(traj, self.robot, drift_tolerance)
        knots = self.spline.partition.edges
        T = float(traj.duration)
        tol = 1e-9 * max(T, 1.0)
        extra = [self.stance.starts[1:]]
        if traj.edges is not None:
            extra.append(np.asarray(traj.edges, dtype=float))
        self.forces_poly = forces
        if forces is not None:
            extra.append(np.asarray(forces.edges, dtype=float))
        self.partition = Partition.merge(knots, *extra, tol=tol, name="pieces")
        e = self.partition.edges
        st = self.stance
        if st.phases is not None:
            st.phases = Partition(_snap(st.phases.edges, e, tol), "phases")
            st.starts = st.phases.edges[:-1].copy()
            st.ends = st.phases.edges[1:].copy()
        if st.intervals is not None:
            st.intervals = Partition(_snap(st.intervals.edges, e, tol), "edges")
        self.cpoints = [ContactPoint(f, p) for _, f, p in st.points]
        self.pairs: list[Any] = []
        if getattr(self.robot, "collision_pairs", None):
            from repro.dynamics.collision import sphere_pairs

            self.pairs = sphere_pairs(self.robot)
        self.obstacles = list(getattr(traj, "environment", None) or [])
        self._qp = None
        if forces is not None:
            self._qp = self._qp_setup(forces)

    # ------------------------------------------------------------------ time bookkeeping
    def phases_of(self, t: Any, phase: Any = None) -> tuple[np.ndarray, np.ndarray]:
        """Phase index and float time of each element of t.

        (phase index, float time of the piece) per element of t: the phase of an
        interval jet is the one containing its interval (InputError if it straddles a
        switch); ``phase`` (int or (m,)) forces it.
        """
        lo, hi = _bounds(t)
        st = self.stance
        if phase is not None:
            ph = np.broadcast_to(np.asarray(phase, dtype=int), lo.shape).copy()
            if ph.size and (ph.min() < 0 or ph.max() >= st.n_phases):
                raise InputError(f"phase: expected indices in [0, {st.n_phases})")
            return ph, lo
        if st.phases is None:
            return np.zeros(lo.shape, dtype=int), lo
        return st.phases.locate_interval(lo, hi), lo

    def state(self, t: Any) -> tuple[Any, Any, Any]:
        """(q, q̇, q̈) (m, nq) [m, rad, /s, /s²]: floats or jets like t."""
        return self.spline(t)

    def configuration(self, t: Any) -> Any:
        """q(t) (m, nq) [m, rad]."""
        return self.spline.pieces[0](t) if not _is_jet(t) else self.spline.pieces[0].jet(t)

    def velocity(self, t: Any) -> Any:
        """q̇(t) (m, nq) [m/s, rad/s]."""
        return self.spline.pieces[1](t) if not _is_jet(t) else self.spline.pieces[1].jet(t)

    def actuated(self, x: Any) -> Any:
        """The joint columns of a (m, nq) array or jet."""
        return x[:, self.n_base:]

    # ------------------------------------------------------------------ dynamics
    def wrench(self, t: Any) -> tuple[Any, Any]:
        """(Γ_free (m, n_act) [N·m], D2 (m, 6) [N·m, N]) by the generic RNEA."""
        from repro.dynamics import split

        if self.base == "fixed":
            raise InputError("wrench: a fixed-base robot has no free-dynamics wrench")
        q, v, a = self.spline(t)
        return split(self.robot.model, q, v, a)

    def _local_forces(self, t: Any, w: Any, K: np.ndarray, ids: list[int], ph: np.ndarray,
                      t_lo: np.ndarray) -> list[list[Any]]:
        """Local force components [[F_t1, F_t2, F_n] per point in ids] from D2 = w."""
        if self._qp is not None:
            return self._qp_local(t, w, K, ids, ph, t_lo)
        d2 = [w[:, j] for j in range(6)]
        out = []
        for p in ids:
            comps = []
            for c in range(3):
                acc: Any = 0.0
                for j in range(6):
                    kj = K[:, 3 * p + c, j]
                    if np.any(kj != 0.0):
                        acc = acc + kj * d2[j]
                comps.append(acc if not isinstance(acc, float) else 0.0 * d2[0])
            out.append(comps)
        return out

    def forces(self, t: Any, phase: Any = None, frame: str = "local") -> Any:
        """Contact forces of every robot contact point (m, n_pts, 3) [N].

        Contact forces of every robot contact point (m, n_pts, 3) [N]: local
        (t1, t2, n) or ``frame="world"``; zero at inactive points.
        """
        from repro.scalars import taylor as tl

        if frame not in ("local", "world"):
            raise InputError(f"frame: expected 'local' or 'world', got {frame!r}")
        ph, lo = self.phases_of(t, phase)
        _, w = self.wrench(t)
        K, _ = self.stance.maps(lo, ph)
        ids = list(range(self.stance.n_points))
        loc = self._local_forces(t, w, K, ids, ph, lo)
        rows = []
        for p, comps in zip(ids, loc, strict=True):
            if frame == "world":
                Rp = self.stance.R[ph, p]  # (m, 3, 3)
                comps = [sum(Rp[:, r, c] * comps[c] for c in range(3)) for r in range(3)]
            rows.append(tl.stack(comps, axis=-1))
        return tl.stack(rows, axis=-2)

    def torques(self, t: Any, phase: Any = None) -> Any:
        """Γ(t) (m, n_act) [N·m]: Eq. 7 with the contact forces (fixed base: the RNEA)."""
        from repro.dynamics import generalized_contact_forces, rnea
        from repro.scalars import taylor as tl

        if self.base == "fixed":
            q, v, a = self.spline(t)
            return rnea(self.robot.model, q, v, a)
        ph, lo = self.phases_of(t, phase)
        q, v, a = self.spline(t)
        from repro.dynamics import split

        g, w = split(self.robot.model, q, v, a)
        K, _ = self.stance.maps(lo, ph)
        used = [p for p in range(self.stance.n_points)
                if np.any(self.stance.active[ph, p])]
        if not used:
            return g
        loc = self._local_forces(t, w, K, used, ph, lo)
        forces = []
        for p, comps in zip(used, loc, strict=True):
            Rp = self.stance.R[ph, p]
            world = [sum(Rp[:, r, c] * comps[c] for c in range(3) if np.any(Rp[:, r, c]))
                     for r in range(3)]
            world = [x if not isinstance(x, int | float) else 0.0 * comps[2] for x in world]
            forces.append(tl.stack(world, axis=-1))
        F = tl.stack(forces, axis=-2)
        gcf = generalized_contact_forces(self.robot.model, q, [self.cpoints[p] for p in used],
                                         F)
        return g - gcf[:, self.n_base:]

    def active_points(self, phase: int) -> list[int]:
        """Point indices active in a phase."""
        return [int(p) for p in np.flatnonzero(self.stance.active[int(phase)])]

    def contact_points(self) -> list[int]:
        """Point indices active in some phase."""
        return [int(p) for p in np.flatnonzero(self.stance.active.any(axis=0))]

    def contact_rows(self, phase: int | None = None, tol_unilaterality: float = 0.0,
                     tol_friction: float = 0.0, points: list[int] | None = None):
        """Certificate rows of unilaterality and the exact friction cone.

        f(t) -> (m, 3 n) rows that are >= 0 when the contacts hold F_n >= fmin − tol_u
        and |F_t| <= μ F_n + tol_f (module docstring), point-major:
        ``[F_n − fmin + tol_u, μ F_n + tol_f, (μ F_n + tol_f)² − |F_t|²]`` [N, N, N²].

        Args:
            phase: one phase (its active points, the phase forced), or None: every point
                active in some phase, each time in its own phase, the rows of a point that
                is not in contact at that time set to 1 (one function for the whole
                motion: one certificate call).
            tol_unilaterality: the tolerance of F_n >= fmin [N].
            tol_friction: the tolerance of |F_t| <= μ F_n [N].
            points: the point indices (default: those of the phase / of the motion).
        """
        from repro.scalars import taylor as tl

        k = None if phase is None else int(phase)
        if points is not None:
            ids = [int(p) for p in points]
        else:
            ids = self.contact_points() if k is None else self.active_points(k)
        mu, fmin = self.stance.mu, self.stance.fmin
        planar = self.base == "planar"

        def f(t: Any) -> Any:
            ph, lo = self.phases_of(t, k)
            _, w = self.wrench(t)
            K, _ = self.stance.maps(lo, ph)
            cols = []
            for p, comps in zip(ids, self._local_forces(t, w, K, ids, ph, lo), strict=True):
                ft1, ft2, fn = comps
                a = fn * mu + tol_friction
                tang = ft1 * ft1 if planar else ft1 * ft1 + ft2 * ft2
                rows = [fn + (tol_unilaterality - fmin), a, a * a - tang]
                if k is None:
                    on = self.stance.active[ph, p].astype(float)
                    if not on.all():
                        rows = [r * on + (1.0 - on) for r in rows]
                cols += rows
            return tl.stack(cols, axis=-1)

        return f

    # ------------------------------------------------------------------ kinematics
    def drift(self, t: Any, phase: Any = None) -> Any:
        """Minimal-coordinate drift residuals of the contacts of one phase [m].

        Minimal-coordinate residuals of the contacts of one phase (m, n_rows) [m]
        (:class:`repro.trajectory.contacts.ContactPose`; orientation rows × L).
        """
        from repro.dynamics import frame_placement
        from repro.scalars import taylor as tl

        ph, _ = self.phases_of(t, phase)
        k = int(ph[0]) if ph.size else 0
        if ph.size and np.any(ph != k):
            raise InputError("t: the drift rows of one call must lie in one phase")
        q = self.configuration(t)
        rows: list[Any] = []
        planar = self.base == "planar"
        for cp in self.stance.poses[k]:
            R, p = frame_placement(self.robot.model, q, cp.frame)
            if cp.kind == "point":
                lp = cp.local_point
                pt = p + (tl.matvec(R, lp) if _is_jet(R) else R @ lp)
                e = pt - cp.position
                rows += [e[..., 0], e[..., 2]] if planar else [e[..., c] for c in range(3)]
                continue
            e = p - cp.position
            L = cp.length
            if planar:
                rows += [e[..., 0], e[..., 2], (R[..., 0, 2] - cp.rotation[0, 2]) * L]
                continue
            Rs = cp.rotation
            A = tl.matmul(Rs.T, R) if _is_jet(R) else Rs.T @ R
            rows += [e[..., c] for c in range(3)]
            rows += [(A[..., 2, 1] - A[..., 1, 2]) * (0.5 * L),
                     (A[..., 0, 2] - A[..., 2, 0]) * (0.5 * L),
                     (A[..., 1, 0] - A[..., 0, 1]) * (0.5 * L)]
        if not rows:
            raise InputError(f"phase {k}: no contact, no drift rows")
        return tl.stack(rows, axis=-1) if any(_is_jet(r) for r in rows) else \
            np.stack(rows, axis=-1)

    def drift_rows(self, phase: int) -> list[tuple[str, float]]:
        """(row label, tolerance ε [m]) of the drift rows of a phase."""
        return [(r, cp.tolerance) for cp in self.stance.poses[int(phase)] for r in cp.rows]

    def distances(self, t: Any) -> Any:
        """Self-collision sphere-pair distances (m, n_pairs) [m] (positive: apart)."""
        from repro.dynamics.collision import distances

        if not self.pairs:
            raise InputError("distances: the robot has no collision pairs")
        return distances(self.robot, self.configuration(t), self.pairs)

    def distance_rows(self, tolerance: float = 0.0, pairs: list[int] | None = None):
        """Squared-distance rows of the sphere pairs (smooth everywhere) [m²].

        f(t) -> (m, n) rows ``‖c_a − c_b‖² − (r_a + r_b − tol)²`` [m²] of the sphere pairs
        (all, or the indices ``pairs``): >= 0 iff d >= −tol, and smooth everywhere (no
        square root: interval enclosures never leave its domain).
        """
        from repro.dynamics import ContactPoint, contact_point_positions
        from repro.scalars import taylor as tl

        if not self.pairs:
            raise InputError("distance_rows: the robot has no collision pairs")
        sel = list(range(len(self.pairs))) if pairs is None else list(pairs)
        prs = [self.pairs[i] for i in sel]
        key: dict[tuple, int] = {}
        pts, ia, ib = [], [], []
        for p in prs:
            for fr, c, idx in ((p.frame_a, p.center_a, ia), (p.frame_b, p.center_b, ib)):
                if (fr, c) not in key:
                    key[(fr, c)] = len(pts)
                    pts.append(ContactPoint(fr, np.asarray(c, dtype=float)))
                idx.append(key[(fr, c)])
        r2 = np.array([(p.radius_a + p.radius_b - tolerance) ** 2 for p in prs])

        def f(t: Any) -> Any:
            C = contact_point_positions(self.robot, self.configuration(t), pts)
            diff = C[:, ia, :] - C[:, ib, :]
            sq = diff * diff
            return (tl.sum(sq, axis=-1) if _is_jet(sq) else np.sum(sq, axis=-1)) - r2

        return f

    # ------------------------------------------------------------------ environment
    def environment_rows(self) -> list[tuple[str, str, int, float]]:
        """The robot-sphere × obstacle rows of the environment.

        (obstacle name, sphere frame, sphere index, margin [m]) of every
        robot-sphere × obstacle row (planes, spheres and boxes; ``frames`` absent: every
        frame with collision spheres).
        """
        out = []
        spheres = getattr(self.robot, "collision_spheres", None) or {}
        for i, ob in enumerate(self.obstacles):
            kind = ob.get("kind")
            need = {"plane": ("point", "normal"), "sphere": ("center", "radius"),
                    "box": ("center", "size")}.get(kind)
            if need is None:
                raise InputError(f"environment[{i}].kind: {kind!r}; expected plane, sphere "
                                 "or box")
            for k in need:
                if k not in ob:
                    raise InputError(f"environment[{i}].{k}: missing")
            frames = ob.get("frames")
            for fr in sorted(spheres) if frames is None else frames:
                if fr not in spheres:
                    raise InputError(f"environment.{ob.get('name')}.frames: no collision "
                                     f"spheres on {fr!r}")
                for s in range(len(spheres[fr])):
                    out.append((str(ob["name"]), fr, s, float(ob.get("margin", 0.0))))
        return out

    def environment_obstacles(self) -> dict[str, Any]:
        """The obstacles of ``traj.environment`` by name (:mod:`repro.dynamics.obstacles`)."""
        from repro.dynamics import obstacles as obs

        if getattr(self, "_obstacles", None) is None:
            self._obstacles = {str(o["name"]): obs.from_dict(o) for o in self.obstacles}
        return self._obstacles

    def environment_box_rows(self) -> list[int]:
        """Indices of the :meth:`environment_rows` whose obstacle is a box."""
        kinds = {str(o["name"]): o.get("kind") for o in self.obstacles}
        return [i for i, (n, _, _, _) in enumerate(self.environment_rows())
                if kinds[n] == "box"]

    def _sphere_centres(self, t: Any, sel: list[int]) -> tuple[Any, list[tuple]]:
        from repro.dynamics import ContactPoint, contact_point_positions

        rows = self.environment_rows()
        if not rows:
            raise InputError("environment: no obstacle rows")
        spheres = self.robot.collision_spheres
        rs = [rows[i] for i in sel]
        pts = [ContactPoint(fr, np.asarray(spheres[fr][s][0], dtype=float))
               for _, fr, s, _ in rs]
        return contact_point_positions(self.robot, self.configuration(t), pts), rs

    def environment_distances(self, t: Any, rows: list[int] | None = None) -> Any:
        """Signed distances of the robot's spheres to the obstacles [m].

        Signed distances (m, n_rows) [m] of robot collision spheres to the obstacles of
        ``traj.environment`` (:meth:`environment_rows` order, or the indices ``rows``;
        positive apart): plane ``n·(c − p) − r``, sphere ``‖c − c_o‖ − r − r_o``, box the
        exact Euclidean signed distance minus r (:func:`repro.dynamics.obstacles.
        signed_distance`; float times only: it is not smooth, a certificate uses
        :meth:`environment_plane_rows`).
        """
        from repro.dynamics import obstacles as obs
        from repro.scalars import taylor as tl

        sel = list(range(len(self.environment_rows()))) if rows is None else list(rows)
        C, rs = self._sphere_centres(t, sel)  # (m, n, 3)
        spheres = self.robot.collision_spheres
        by_name = self.environment_obstacles()
        out = []
        for i, (name, fr, s, _) in enumerate(rs):
            o = by_name[name]
            r = float(spheres[fr][s][1])
            c = C[:, i, :]
            if isinstance(o, obs.Box):
                if _is_jet(c):
                    raise InputError(f"environment.{name}: a box distance is not smooth; "
                                     "enclose its supporting-plane rows "
                                     "(environment_plane_rows)")
                d = obs.signed_distance(o, c, r)
            elif isinstance(o, obs.Plane):
                n = np.asarray(o.normal, dtype=float)
                d = sum((c[:, k] - float(o.point[k])) * n[k] for k in range(3)) - r
            else:
                diff = c - np.asarray(o.center, dtype=float)
                d = (tl.norm(diff, axis=-1) if _is_jet(diff) else
                     np.linalg.norm(diff, axis=-1)) - r - float(o.radius)
            out.append(d)
        return tl.stack(out, axis=-1) if any(_is_jet(x) for x in out) else \
            np.stack(out, axis=-1)

    def environment_plane_rows(self, rows: list[int]) -> tuple[Any, int]:
        """Supporting-plane rows of box rows (smooth lower bounds of their distances).

        (f, K): f(t) -> (m, len(rows) · K) [m], row-major per environment row, the K
        supporting-plane distances g_n = n·c − h_B(n) − r of each sphere to its box
        (:func:`repro.dynamics.obstacles.face_rows`; K = 26, a planar robot's 8): linear
        in the sphere centre c, so exact on jets, and each <= the Euclidean distance
        d_B(c) − r (the box lies in {x : n·x <= h_B(n)}).
        """
        from repro.dynamics import obstacles as obs
        from repro.scalars import taylor as tl

        all_rows = self.environment_rows()
        by_name = self.environment_obstacles()
        rs = [all_rows[i] for i in rows]
        if any(not isinstance(by_name[n], obs.Box) for n, _, _, _ in rs):
            raise InputError("environment_plane_rows: rows of boxes only")
        planar = self.base == "planar"
        K = obs.n_rows(obs.Box("k"), planar)
        spheres = self.robot.collision_spheres

        def f(t: Any) -> Any:
            C, _ = self._sphere_centres(t, list(rows))
            out = []
            for i, (name, fr, s, _) in enumerate(rs):
                out += obs.face_rows(by_name[name], C[:, i, :], float(spheres[fr][s][1]),
                                     planar)
            return tl.stack(out, axis=-1) if any(_is_jet(x) for x in out) else \
                np.stack(out, axis=-1)

        return f, K

    # ------------------------------------------------------------------ qp_forces
    def _qp_setup(self, fp: Any) -> dict[str, Any]:
        st = self.stance
        if self.base != "planar":
            raise InputError("forces: force polynomials are written for planar robots only")
        if fp.robot != self.traj.robot:
            raise InputError(f"forces.robot: file of {fp.robot!r}, trajectory of "
                             f"{self.traj.robot!r}")
        keys = [(c, tuple(np.round(loc, 12))) for c, _, loc in st.points]
        index = []
        for j, p in enumerate(fp.points):
            key = (p["contact_frame"], tuple(np.round(np.asarray(p["local"], float), 12)))
            if key not in keys:
                raise InputError(f"forces.points[{j}]: {key} is not a contact point of "
                                 f"{self.traj.robot!r}")
            index.append(keys.index(key))
        if self.traj.edges is not None:
            e = np.asarray(self.traj.edges, dtype=float)
            if e.shape != fp.edges.shape or np.max(np.abs(e - fp.edges)) > 1e-12:
                raise InputError("forces.edges: differ from the trajectory's edges")
        part = Partition(_snap(fp.edges, self.partition.edges, 1e-9 * max(
            float(self.traj.duration), 1.0)), "forces.edges")
        iph = st.phase_at(part.midpoints)
        act = st.active[iph][:, index]
        if np.any(np.asarray(fp.active, bool) != act):
            raise InputError("forces.active: the active points differ from the trajectory's "
                             "phases")
        first = np.array([np.flatnonzero(iph == k).min() for k in range(st.n_phases)])
        last = np.array([np.flatnonzero(iph == k).max() for k in range(st.n_phases)])
        return {"index": index, "inverse": {p: j for j, p in enumerate(index)},
                "partition": part, "first": first, "last": last, "taylor": fp.taylor()}

    def qp_interval(self, t_lo: np.ndarray, ph: np.ndarray) -> np.ndarray:
        """Force-polynomial interval of times within their phases."""
        qp = self._qp
        i = qp["partition"].locate(t_lo)
        return np.clip(i, qp["first"][ph], qp["last"][ph])

    def optimiser_forces(self, t: Any, phase: Any = None) -> Any:
        """The optimiser's own (uncorrected) local forces of a qp_forces motion [N].

        The optimiser's (uncorrected) local forces (m, n_pts, 3) [N] of a qp_forces
        motion (zero at inactive points).
        """
        from repro.scalars import taylor as tl

        if self._qp is None:
            raise InputError("optimiser_forces: not a qp_forces motion (no forces given)")
        ph, lo = self.phases_of(t, phase)
        F = self._poly(t, ph, lo)
        rows = []
        for p in range(self.stance.n_points):
            ft, fn = F.get(p, (None, None))
            if ft is None:
                z = 0.0 * self.configuration(t)[:, 0]
                rows.append(tl.stack([z, z, z], axis=-1))
            else:
                rows.append(tl.stack([ft, 0.0 * ft, fn], axis=-1))
        return tl.stack(rows, axis=-2)

    def _poly(self, t: Any, ph: np.ndarray, lo: np.ndarray) -> dict[int, tuple[Any, Any]]:
        """Local force polynomials (F_t, F_n) of each file point at t (by stance index)."""
        qp = self._qp
        i = self.qp_interval(lo, ph)
        tf = (t if _is_jet(t) else np.atleast_1d(np.asarray(t, dtype=float))) - \
            qp["partition"].edges[i]
        C = qp["taylor"]  # (N, n+1, npt, 2)
        out = {}
        for j, p in enumerate(qp["index"]):
            comps = []
            for c in range(2):
                Cs = C[i, :, j, c]  # (m, n+1)
                v: Any = Cs[:, -1]
                for k in range(Cs.shape[1] - 2, -1, -1):
                    v = v * tf + Cs[:, k]
                comps.append(v)
            out[p] = (comps[0], comps[1])
        return out

    def _qp_local(self, t: Any, w: Any, K: np.ndarray, ids: list[int], ph: np.ndarray,
                  t_lo: np.ndarray) -> list[list[Any]]:
        """F* = F + K (D2 + W F) in local components, for the points ids."""
        F = self._poly(t, ph, t_lo)
        W = self.stance.W[ph]  # (m, 6, 3n)
        r = []
        for j in range(6):
            acc = w[:, j]
            for p, (ft, fn) in F.items():
                for c, comp in ((0, ft), (2, fn)):
                    wj = W[:, j, 3 * p + c]
                    if np.any(wj != 0.0):
                        acc = acc + wj * comp
            r.append(acc)
        out = []
        for p in ids:
            base = F.get(p)
            comps = []
            for c in range(3):
                acc: Any = 0.0 * r[0]
                if base is not None and c != 1:
                    acc = acc + base[0 if c == 0 else 1]
                for j in range(6):
                    kj = K[:, 3 * p + c, j]
                    if np.any(kj != 0.0):
                        acc = acc + kj * r[j]
                comps.append(acc)
            out.append(comps)
        return out
