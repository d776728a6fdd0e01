"""Robot–environment distance rows.

Per-interval polynomials of the signed distances of a robot's collision spheres to the
obstacles of the world (:mod:`repro.dynamics.obstacles`).

Rows.  One row per (obstacle, collision sphere of a frame the obstacle keeps away):
:class:`EnvironmentRow`.  Its value is a smooth function of q along the motion:

* plane: d = n·(c(q) − p) − r; sphere: d = ‖c(q) − c_o‖ − r − r_o (exact distances);
* box: the distance g_n = n·c(q) − h_B(n) − r to ONE supporting plane of the box (a
  face, an edge bisector or a corner diagonal, :meth:`repro.dynamics.obstacles.Box.
  halfspaces`), the row's *separating plane* on that interval (a sphere on the free
  side of one supporting plane of a convex box is outside the box: g_n >= margin on an
  interval implies d_box >= margin there; conservative, :mod:`repro.dynamics.obstacles`).

The candidates of a row are its single function (plane, sphere) or the supporting planes
of its box (26; 8 for a planar robot); :attr:`EnvironmentPolynomials.choice` holds, per
(slot, row), the index of the candidate imposed.  **Rule for the separating plane**
(:func:`separating_faces`): on each slot the candidate whose smallest row coefficient
(the Bernstein coefficients of the polynomial — a lower bound of it on the slot, Eq. 5 —
or the sampled value for ``grid``) is largest: the plane that proves the most clearance,
or, for a sphere inside the box at the guess, the face of least penetration (the
direction the sphere leaves the box by).  It is chosen at the initial guess like an
active set and updated by the exchange rounds of :mod:`repro.motion.solve`: rows not
imposed take the best plane at every round; an imposed row changes plane only when
another proves more than ``switch`` [m] more clearance (no cycling between two planes
at equal clearance).

Evaluators (the layout of :class:`repro.dynamics.kinematic_polynomials.
ConfigurationPolynomials`: values (S, order + 1, n_rows), Jacobian blocks over the
(row, coordinate) ``support_entries``, curvature blocks): every candidate of every row is
one output of an inner evaluator (``polynomial = "chebyshev"``: Chebyshev interpolants
of Pinocchio's sphere centres and Jacobians, batched, :func:`repro.dynamics.collision.
sphere_centres_batch`; ``"taylor"``: Taylor polynomials of the generic kinematics on
compiled jets, :class:`repro.dynamics.kinematic_taylor.KinematicTaylorPolynomials`;
``"samples"``: the values at sample times, :mod:`repro.dynamics.samples`), and the rows
gather the chosen candidate's coefficients, blocks and curvature weights.  Every
candidate of a row depends on the coordinates moving its sphere (the row's support).

``q`` follows the layout of :class:`repro.models.RobotModel` (nq == nv).  Imports no
``repro.motion``.
"""

from __future__ import annotations

import time
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from repro.dynamics import obstacles as obs
from repro.dynamics.compiled import compiled, expanded_model
from repro.dynamics.kinematics import ContactPoint, _as_points, contact_point_positions
from repro.errors import InputError, NotFoundError

#: Per-interval polynomials of the rows (:class:`EnvironmentPolynomials`).
POLYNOMIALS = ("chebyshev", "taylor", "samples")


@dataclass(frozen=True)
class EnvironmentRow:
    """One robot sphere against one obstacle.

    Attributes:
        obstacle: the obstacle's name; frame: the collision-sphere frame;
        index: the sphere's index in ``robot.collision_spheres[frame]``;
        center: (3,) the centre in the frame [m]; radius [m]; margin [m] (rows d >= margin).
    """

    obstacle: str
    frame: str
    index: int
    center: tuple[float, float, float]
    radius: float
    margin: float

    @property
    def label(self) -> str:
        """``obstacle~frame[index]`` (the trajectory verification's row label)."""
        return f"{self.obstacle}~{self.frame}[{self.index}]"


def sphere_joint(robot, frame: str) -> int:
    """Pinocchio joint carrying a frame (collision-sphere link or contact frame)."""
    return int(robot.model.frames[robot.frame_id(frame)].parentJoint)


def default_frames(robot, touching: Iterable[str] = ()) -> tuple[str, ...]:
    """Default frames of an obstacle.

    The collision-sphere frames an obstacle keeps away by default: every frame of
    ``robot.collision_spheres`` except those carried by the joint of a contact touching it.

    Args:
        robot: a ``repro.models.RobotModel``.
        touching: robot contact-frame names (``robot.contact_frames`` keys) of the
            contacts on the obstacle.
    """
    skip = {sphere_joint(robot, robot.contact(c).frame) for c in touching}
    return tuple(f for f in robot.collision_spheres if sphere_joint(robot, f) not in skip)


def environment_rows(robot, obstacles: Sequence[obs.Obstacle]) -> list[EnvironmentRow]:
    """Every (obstacle, sphere) row, obstacles in order, then frames, then spheres.

    Raises:
        InputError: an obstacle whose ``frames`` is unresolved (None); NotFoundError: a
            frame without collision spheres.
    """
    spheres = getattr(robot, "collision_spheres", None) or {}
    rows = []
    for ob in obstacles:
        if ob.frames is None:
            raise InputError(f"obstacle {ob.name!r}.frames: unresolved (default_frames)")
        for fr in ob.frames:
            if fr not in spheres:
                raise NotFoundError("collision-sphere frame", fr, spheres)
            for k, (c, r) in enumerate(spheres[fr]):
                rows.append(EnvironmentRow(ob.name, fr, k, tuple(float(x) for x in c),
                                           float(r), float(ob.margin)))
    return rows


class _Layout:
    """Candidates of the rows.

    Candidates of the rows: row r has candidates ``offset[r] .. offset[r] + count[r]``
    among the inner outputs.
    """

    def __init__(self, robot, obstacles: Sequence[obs.Obstacle], rows: list[EnvironmentRow],
                 planar: bool):
        self.by_name = {ob.name: ob for ob in obstacles}
        self.rows, self.planar = rows, planar
        self.count = np.array([obs.n_rows(self.by_name[r.obstacle], planar) for r in rows])
        self.offset = np.concatenate([[0], np.cumsum(self.count)[:-1]]).astype(int)
        self.n_out = int(self.count.sum())
        # the distinct sphere centres
        key: dict[tuple, int] = {}
        self.points: list[ContactPoint] = []
        self.sphere = []
        for r in rows:
            k = (r.frame, r.center)
            if k not in key:
                key[k] = len(self.points)
                self.points.append(ContactPoint(r.frame, np.asarray(r.center)))
            self.sphere.append(key[k])
        self.sphere = np.array(self.sphere, dtype=int)
        self.labels = []
        for r in rows:
            ob = self.by_name[r.obstacle]
            names = [n for n, _, _ in ob.halfspaces(planar)] if isinstance(ob, obs.Box) else [""]
            self.labels += [r.label + (f"/{n}" if n else "") for n in names]

    def description(self) -> dict[str, Any]:
        """JSON-able description of the row functions.

        JSON-able: what determines :meth:`function` besides the model and the generic
        kinematics (the graphs' cache key): the obstacles, the rows, and the source of the
        row functions (:func:`repro.dynamics.codegen.source_fingerprint`).
        """
        from repro.dynamics.codegen import source_fingerprint

        src = source_fingerprint([obs.face_rows, obs.Box.halfspaces, obs.Plane.halfspaces,
                                  _Layout.function])
        return {"planar": self.planar, "row_source": src,
                "obstacles": [self.by_name[n].to_dict() for n in dict.fromkeys(
                    r.obstacle for r in self.rows)],
                "rows": [[r.obstacle, r.frame, list(r.center), r.radius] for r in self.rows]}

    def function(self, robot):
        """Q (jet or floats, (..., nq)) -> every candidate of every row (..., n_out) [m]."""
        from repro.scalars import taylor

        pts, rows, by_name, sphere, planar = (self.points, self.rows, self.by_name,
                                              self.sphere, self.planar)

        def fn(q):
            C = contact_point_positions(robot, q, pts)  # (..., n_spheres, 3)
            out = []
            for r, s in zip(rows, sphere, strict=True):
                out += obs.face_rows(by_name[r.obstacle], C[..., s, :], r.radius, planar)
            return taylor.stack(out, axis=-1) if taylor.is_jet(out[0]) else \
                np.stack(out, axis=-1)

        return fn


class _NumericRows:
    """Every candidate of every row and its Jacobian from Pinocchio (expanded model)."""

    def __init__(self, robot, layout: _Layout):
        self.c = compiled(robot)
        if self.c.nq != self.c.nv:
            raise InputError("robot: environment Jacobians need nq == nv (composite base)")
        self.m = expanded_model(robot)
        self.d = self.m.createData()
        res = _as_points(self.c, layout.points)
        if any(e < 0 for _, e, _ in res):
            raise InputError("environment: a collision sphere is attached to the world frame")
        self.jid = np.array([e + 1 for _, e, _ in res])
        self.local = np.array([p for _, _, p in res])
        self.support_points = np.zeros((len(res), self.c.nv), dtype=bool)
        for s, (_, e, _) in enumerate(res):
            for i in self.c.elems[e].ancestors:
                el = self.c.elems[i]
                self.support_points[s, el.iv:el.iv + el.nv] = True
        # per output: sphere index, kind (0 linear: normal·c − offset, 1 sphere obstacle)
        sph, lin, off, ctr, kind = [], [], [], [], []
        for r, s in zip(layout.rows, layout.sphere, strict=True):
            ob = layout.by_name[r.obstacle]
            if isinstance(ob, obs.Sphere):
                sph.append(s)
                kind.append(1)
                lin.append(np.zeros(3))
                off.append(ob.radius + r.radius)
                ctr.append(np.asarray(ob.center))
                continue
            for _, n, o in ob.halfspaces(layout.planar):
                sph.append(s)
                kind.append(0)
                lin.append(np.asarray(n))
                off.append(o + r.radius)
                ctr.append(np.zeros(3))
        self.sph, self.kind = np.array(sph, dtype=int), np.array(kind, dtype=int)
        self.normal, self.off, self.ctr = np.array(lin), np.array(off), np.array(ctr)

    def __call__(self, q, jacobian):
        Y, J = self.batch(np.asarray(q, dtype=float)[None, :], jacobian)
        return Y[0], None if J is None else J[0]

    def batch(self, Q: np.ndarray, jacobian: bool) -> tuple[np.ndarray, np.ndarray | None]:
        """Values (M, n_out) [m] and Jacobians (M, n_out, nv) at M configurations."""
        from repro.dynamics.collision import sphere_centres_batch

        C, Jc = sphere_centres_batch(self.m, self.d, self.jid, self.local, Q, jacobian)
        Cs = C[:, self.sph]  # (M, n_out, 3)
        diff = Cs - self.ctr[None]
        nrm = np.linalg.norm(diff, axis=-1)
        sphere = self.kind == 1
        Y = np.where(sphere[None], nrm, np.einsum("moa,oa->mo", Cs, self.normal)) - self.off
        if not jacobian:
            return Y, None
        if np.any(nrm[:, sphere] < 1e-12):
            raise InputError("q: a sphere centre is at an obstacle sphere's centre; the "
                             "distance is not smooth there")
        u = np.where(sphere[None, :, None], diff / np.maximum(nrm, 1e-300)[..., None],
                     self.normal[None])
        return Y, np.einsum("moa,moav->mov", u, Jc[:, self.sph])


class EnvironmentPolynomials:
    """Per-slot polynomials (or samples) of the robot–environment rows (module docstring).

    Args:
        robot: ``RobotModel`` with nq == nv and collision spheres.
        spline: :class:`repro.curves.bspline.BSpline` of all coordinates.
        edges: interval edges (N + 1,) [s] refining the knot spans.
        order: polynomial order n (ignored for ``"samples"``).
        obstacles: the obstacles, ``frames`` resolved (:func:`default_frames`).
        polynomial: one of :data:`POLYNOMIALS`.
        times: (M,) sample times [s] (``"samples"`` only).
        backend: the jet graphs' backend (``"compiled"`` or ``"vm"``) for ``"taylor"``
            and for the curvature.
        expansion: ``"start"`` or ``"mid"`` (``"taylor"``).

    Attributes:
        rows (:class:`EnvironmentRow` list), n_rows; inner: the evaluator of every
        candidate; count, offset (n_rows,): the candidates of each row among the inner
        outputs, candidate_labels; choice (S, n_rows): the candidate imposed on each slot
        (0 until :meth:`set_choice`); support (n_rows, nq); first_ctrl (S,), n_intervals
        (S, the slots), n_params, order, edges, build_time [s]; times and sample_interval
        for ``"samples"``.
    """

    def __init__(self, robot, spline, edges, order: int, obstacles: Sequence[obs.Obstacle],
                 polynomial: str = "chebyshev", times=None, backend: str = "compiled",
                 expansion: str = "start"):
        from repro.dynamics.kinematic_polynomials import ConfigurationPolynomials

        t0 = time.perf_counter()
        if polynomial not in POLYNOMIALS:
            raise NotFoundError("environment polynomial", polynomial, POLYNOMIALS)
        self.robot, self.spline, self.polynomial, self.backend = robot, spline, polynomial, \
            backend
        self.obstacles = list(obstacles)
        planar = getattr(robot, "base", "spatial") == "planar"
        self.rows = environment_rows(robot, self.obstacles)
        if not self.rows:
            raise InputError("environment: no row (no obstacle keeps any collision sphere "
                             "away)")
        self.n_rows = len(self.rows)
        self.layout = lay = _Layout(robot, self.obstacles, self.rows, planar)
        self.count, self.offset = lay.count, lay.offset
        self.candidate_labels = lay.labels
        self.numeric = _NumericRows(robot, lay)
        self.nq = self.numeric.c.nq
        self.support = self.numeric.support_points[lay.sphere]  # (n_rows, nq)
        sup_all = np.repeat(self.support, self.count, axis=0)  # (n_out, nq)
        self._fn = lay.function(robot)
        if polynomial == "taylor":
            from repro.dynamics.kinematic_taylor import KinematicTaylorPolynomials

            self.inner = KinematicTaylorPolynomials(
                robot, spline, edges, order, self._fn, lay.n_out, sup_all, lay.description(),
                "environment rows", backend, expansion)
        else:
            self.inner = ConfigurationPolynomials(spline, edges, 0 if polynomial == "samples"
                                                  else order, self.nq, lay.n_out,
                                                  self.numeric, sup_all)
            if polynomial == "samples":
                from repro.dynamics.samples import SampledKinematics

                if times is None:
                    raise InputError("times: the samples polynomial needs sample times")
                self.inner.__class__ = SampledKinematics
                self.inner._resample(spline, times)
                self.times = self.inner.times
                self.sample_interval = self.inner.sample_interval
        inner = self.inner
        self.order, self.edges, self.first_ctrl = inner.order, inner.edges, inner.first_ctrl
        self.n_intervals, self.n_params = inner.n_intervals, inner.n_params
        self.choice = np.zeros((self.n_intervals, self.n_rows), dtype=int)
        # row support entries (r, j) and where each candidate's entries start among the
        # inner entries (the candidates of a row share its support)
        self._sr, self._sq = np.nonzero(self.support)
        per_row = self.support.sum(axis=1)
        row_start = np.concatenate([[0], np.cumsum(per_row)[:-1]])
        self._entry_rank = np.arange(self._sr.size) - row_start[self._sr]
        per_out = np.repeat(per_row, self.count)
        self._out_start = np.concatenate([[0], np.cumsum(per_out)[:-1]]).astype(int)
        self._jet0 = None
        self.build_time = time.perf_counter() - t0

    # ------------------------------------------------------------------ choice
    @property
    def selected(self) -> np.ndarray:
        """(S, n_rows) inner output of each row on each slot."""
        return self.offset[None, :] + self.choice

    def set_choice(self, choice: np.ndarray) -> None:
        """Impose candidate ``choice[s, r]`` of row r on slot s (a face index for a box).

        Raises:
            InputError: wrong shape or an index outside a row's candidates.
        """
        c = np.asarray(choice, dtype=int)
        if c.shape != (self.n_intervals, self.n_rows):
            raise InputError(f"choice: expected shape {(self.n_intervals, self.n_rows)}, "
                             f"got {c.shape}")
        if np.any(c < 0) or np.any(c >= self.count[None, :]):
            raise InputError("choice: a row's candidate index outside its faces")
        self.choice = c.copy()

    def chosen_faces(self) -> list[list[str]]:
        """Per slot, per row, the label of the imposed candidate."""
        lab = np.array(self.candidate_labels, dtype=object)
        return lab[self.selected].tolist()

    # ------------------------------------------------------------------ values
    def all_values(self, P) -> np.ndarray:
        """(S, k, n_out) coefficients of every candidate of every row [m / s^k]."""
        return self.inner.values(P)

    def values(self, P) -> np.ndarray:
        """(S, k, n_rows) coefficients of the imposed candidates [m / s^k]."""
        return np.take_along_axis(self.all_values(P), self.selected[:, None, :], axis=2)

    @property
    def support_entries(self) -> tuple[np.ndarray, np.ndarray]:
        """(row, coordinate) index pairs of the Jacobian blocks' entry axis."""
        return self._sr, self._sq

    def jacobian_blocks(self, P) -> tuple[np.ndarray, np.ndarray]:
        """Values and Jacobian blocks of the imposed candidates.

        Coefficients (S, k, n_rows) and blocks (S, k, n_entries, degree + 1) of the
        imposed candidates (entry e = d C[s, k, r_e] / d P[first_ctrl[s] + c, j_e]).
        """
        C, B = self.inner.jacobian_blocks(P)
        sel = self.selected
        Cr = np.take_along_axis(C, sel[:, None, :], axis=2)
        idx = self._out_start[sel[:, self._sr]] + self._entry_rank[None, :]  # (S, E)
        Br = np.take_along_axis(B, idx[:, None, :, None], axis=2)
        return Cr, Br

    def curvature(self, P, mu) -> np.ndarray:
        """Curvature of the imposed candidates.

        ∇²_{P_w} Σ μ[s, k, r] C[s, k, r] per slot ((S, (d+1) nq, (d+1) nq)) of the
        imposed candidates: the weights go to the chosen inner outputs.
        """
        from repro.dynamics.kinematic_taylor import KinematicTaylorPolynomials

        mu = np.asarray(mu, dtype=float)
        want = (self.n_intervals, 1 if self.polynomial == "samples" else self.order + 1,
                self.n_rows)
        if mu.shape != want:
            raise InputError(f"mu: expected shape {want}, got {mu.shape}")
        mu_all = np.zeros(mu.shape[:2] + (self.layout.n_out,))
        np.put_along_axis(mu_all, np.broadcast_to(self.selected[:, None, :], mu.shape), mu,
                          axis=2)
        if isinstance(self.inner, KinematicTaylorPolynomials):
            return self.inner.curvature(P, mu_all)
        if self._jet0 is None:
            from repro.dynamics import jet_graphs as jg

            self._jet0 = jg.configuration_map(self.robot, 0, "environment rows", self._fn,
                                              self.layout.n_out, self.layout.description(),
                                              self.backend)
        return self.inner.curvature(P, mu_all, self._jet0)

    def evaluate(self, C: np.ndarray, t) -> np.ndarray:
        """The polynomials ``C`` (S, k, n) at times t (M,) [s] -> (M, n) [m]."""
        return self.inner.evaluate(C, t)

    def function(self, q) -> Any:
        """Every candidate of every row at q (floats (..., nq) or a jet) [m]."""
        return self._fn(q)

    def imposed(self, q, slots) -> Any:
        """The imposed rows on generic scalars.

        The imposed rows (m, n_rows) [m] at configurations q (m, nq) (floats or a jet),
        element i on slot ``slots[i]`` (its chosen faces): generic scalars, for margins
        and certificates of the rows themselves.
        """
        sel = self.selected[np.asarray(slots, dtype=int)]  # (m, n_rows)
        Y = self._fn(q)
        return Y[np.arange(sel.shape[0])[:, None], sel]

    def exact(self, Q: np.ndarray) -> np.ndarray:
        """Exact signed distances (floats).

        (M, n_rows) exact signed distances d − nothing else (box: the Euclidean
        distance, :func:`repro.dynamics.obstacles.signed_distance`) at configurations Q
        (M, nq) [m] (for checks and reports; floats only).
        """
        from repro.dynamics.collision import sphere_centres_batch

        Q = np.atleast_2d(np.asarray(Q, dtype=float))
        C, _ = sphere_centres_batch(self.numeric.m, self.numeric.d, self.numeric.jid,
                                    self.numeric.local, Q, False)
        out = np.empty((Q.shape[0], self.n_rows))
        for r, (row, s) in enumerate(zip(self.rows, self.layout.sphere, strict=True)):
            out[:, r] = obs.signed_distance(self.layout.by_name[row.obstacle], C[:, s],
                                            row.radius)
        return out


def exact_distances(robot, obstacles: Sequence[obs.Obstacle], Q) -> tuple[np.ndarray, list]:
    """Exact signed distances of every (obstacle, sphere) row, and the rows.

    (M, n_rows) [m] at configurations Q (M, nq) (box: the Euclidean distance, not a face
    row), rows in :func:`environment_rows` order; floats only, for checks and reports.
    """
    from repro.dynamics.collision import sphere_centres_batch

    rows = environment_rows(robot, obstacles)
    lay = _Layout(robot, obstacles, rows, getattr(robot, "base", "spatial") == "planar")
    num = _NumericRows(robot, lay)
    Q = np.atleast_2d(np.asarray(Q, dtype=float))
    C, _ = sphere_centres_batch(num.m, num.d, num.jid, num.local, Q, False)
    out = np.empty((Q.shape[0], len(rows)))
    for r, (row, s) in enumerate(zip(rows, lay.sphere, strict=True)):
        out[:, r] = obs.signed_distance(lay.by_name[row.obstacle], C[:, s], row.radius)
    return out, rows


def candidate_minima(env: EnvironmentPolynomials, P, T: np.ndarray) -> np.ndarray:
    """Smallest coefficient of every candidate.

    (S, n_rows, max candidates) smallest row coefficient of every candidate of every
    row on every slot at control points P [m] (T: the slots' coefficient-to-row maps
    (S, k, m), the Bernstein conversion or the identity); -inf where a row has fewer
    candidates.
    """
    C = env.all_values(P)
    mins = np.einsum("ikm,ikr->imr", T, C).min(axis=1)  # (S, n_out)
    out = np.full((mins.shape[0], env.n_rows, int(env.count.max())), -np.inf)
    for f in range(out.shape[2]):
        has = env.count > f
        out[:, has, f] = mins[:, env.offset[has] + f]
    return out


def separating_faces(minima: np.ndarray, current: np.ndarray | None = None,
                     keep: np.ndarray | None = None, switch: float = 0.0) -> np.ndarray:
    """The separating-face rule (module docstring).

    Args:
        minima: (S, n_rows, F) from :func:`candidate_minima`.
        current: (S, n_rows) the current choice (None: the best everywhere).
        keep: (S, n_rows) bool, the imposed rows (they change face only when the best
            candidate proves ``switch`` [m] more clearance than their current one).
        switch: the hysteresis [m].

    Returns:
        (S, n_rows) the new choice.
    """
    best = np.argmax(minima, axis=2)
    if current is None:
        return best
    cur = np.take_along_axis(minima, current[..., None], axis=2)[..., 0]
    top = np.take_along_axis(minima, best[..., None], axis=2)[..., 0]
    move = np.ones(best.shape, dtype=bool) if keep is None else ~np.asarray(keep, bool)
    move |= top > cur + switch
    return np.where(move, best, current)


__all__ = ["POLYNOMIALS", "EnvironmentPolynomials", "EnvironmentRow", "candidate_minima",
           "default_frames", "environment_rows", "exact_distances", "separating_faces",
           "sphere_joint"]
