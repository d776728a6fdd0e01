"""Row families of the motion NLP: each limit of Eq. 1 as a small object sharing one
interface (the pattern of pink's ``Limit.compute_qp_inequalities``).

A family turns the shared per-slot evaluations of one iterate (:class:`Evaluation`: the
polynomial coefficients — or, for ``grid``, the sampled values — of [Γ ; D2], of the
contact pose residuals and of the sphere-pair distances, with their Jacobian blocks)
into rows ``lb <= g(x) <= ub``.  Every family provides

* ``n_rows``, ``lb``, ``ub``: its rows and their (scaled) bounds — one *ranged* row per
  quantity, two-sided limits are one row;
* ``pattern()``: the structural sparsity, (row, column) pairs over the full variable
  vector (control points in C order, ``c · nq + j``), fixed at build time (never the
  pattern of computed values: IPOPT needs a fixed structure);
* ``values(ev)`` and ``jacobian(ev)``: the rows and their Jacobian entries in the order
  of ``pattern()``;
* ``scale``: what a row value of 1 means in physical units (the unit string says which);
* ``labels()``: per row its slot (interval or sample), the quantity's name and the
  coefficient index — for the diagnosis of infeasibility and for ``worst_rows``;
* ``physical_bounds`` / ``set_slot_bounds``: the per-slot limits in physical units, which
  the outer loops (the ``taylor_model`` margin loop, the exchange method) tighten.

A *slot* is where rows are imposed: an interval of the constraint grid for the
polynomial methods (rows on the ``order + 1`` Bernstein coefficients: by the convex-hull
property of the Bernstein basis, Eq. 5, the polynomial stays within the rows' bounds on
the whole interval), or a sample time for ``grid`` (rows on the value there).

Families (scaling so that every row is O(1)):

============ ============================================= ===========================
family       row                                           scale, bounds
============ ============================================= ===========================
velocity     derivative control points of every joint      1 / q̇_max, ±1
             (convex hull, paper §1; linear)
torque       Γ_j per slot coefficient                      1 / Γ_max,j, ±1
force        the contact model's cone rows and F_n >= fmin  1 / (m g), [lb, ∞)
             on the coefficients of D2 (closed form K)
drift        the active contacts' pose residual rows        1 mm, ±ε / 1 mm (ε / L for
                                                            orientation rows)
collision    sphere-pair distances (the exchange set)       1 cm, [margin, ∞)
environment  robot sphere–obstacle distances (plane,       1 cm, [margin_obstacle, ∞)
             sphere; a box's separating face), exchange set
============ ============================================= ===========================
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from repro.units import DISTANCE_UNIT, DRIFT_UNIT, GRAVITY


@dataclass
class Evaluation:
    """Per-slot evaluations at one iterate, computed once and shared by the families.

    Attributes:
        P: control points (n_ctrl, nq) [m, rad].
        jacobian: whether the Jacobian blocks were computed.
        torque, torque_blocks: (S, k, n_act + 6) coefficients of [Γ ; D2] per slot and
            their blocks (S, k, n_act + 6, degree + 1, nq) [N·m, N per unit].
        pose, pose_blocks: (S, k, n_pose) and (S, k, n_support, degree + 1).
        dist, dist_blocks: the same for the sphere-pair distances (or None).
        forces: (N, n + 1, k_max, c) Bernstein coefficients of the force variables [N]
            (``qp_forces``); forced_gamma (N, k_g, n_act), forced_wrench (N, n + 1, 6) and
            forced_blocks (window blocks of both, force blocks of Γ) of
            :class:`repro.dynamics.forced.ForcedTorquePolynomials`.
    """

    P: np.ndarray
    jacobian: bool
    torque: np.ndarray | None = None
    torque_blocks: np.ndarray | None = None
    pose: np.ndarray | None = None
    pose_blocks: np.ndarray | None = None
    dist: np.ndarray | None = None
    dist_blocks: np.ndarray | None = None
    forces: np.ndarray | None = None
    forced_gamma: np.ndarray | None = None
    forced_wrench: np.ndarray | None = None
    forced_blocks: tuple | None = None
    extras: dict[str, Any] = field(default_factory=dict)


class RowFamily:
    """Base class of a row family (see the module docstring for the interface)."""

    name: str = ""
    unit: str = ""
    description: str = ""
    kind: str = "inequality"

    def __init__(self):
        self.lb = np.zeros(0)
        self.ub = np.zeros(0)

    @property
    def n_rows(self) -> int:
        return int(self.lb.size)

    def pattern(self) -> tuple[np.ndarray, np.ndarray]:  # pragma: no cover - abstract
        raise NotImplementedError

    def values(self, ev: Evaluation) -> np.ndarray:  # pragma: no cover - abstract
        raise NotImplementedError

    def jacobian(self, ev: Evaluation) -> np.ndarray:  # pragma: no cover - abstract
        raise NotImplementedError

    def labels(self) -> dict[str, np.ndarray]:
        """Per row: ``slot`` (interval or sample index, -1 if none), ``output`` (the
        quantity's name) and ``coefficient`` (Bernstein index, 0 for a sample)."""
        n = self.n_rows
        return {"slot": np.full(n, -1), "output": np.array([self.name] * n, dtype=object),
                "coefficient": np.zeros(n, dtype=int)}

    def physical_scale(self) -> np.ndarray:
        """(n_rows,) what a row value of 1 is in physical units (``unit``): the factor from
        a scaled row (or a scaled slack, :mod:`repro.motion.diagnosis`) to [N·m, N, m, ...]."""
        return np.ones(self.n_rows)

    def describe(self) -> dict[str, Any]:
        """One line of the families table."""
        return {"family": self.name, "kind": self.kind, "rows": self.n_rows,
                "unit": self.unit, "description": self.description}


class VelocityRows(RowFamily):
    """Joint velocity limits on the derivative's control points (convex hull, §1):
    |Σ_c D[r, c] P[c, j]| / q̇_max,j <= 1 (linear, constant Jacobian)."""

    name = "velocity"
    unit = "rad/s"
    kind = "linear"

    def __init__(self, prob):
        super().__init__()
        robot = prob.robot
        D = prob.spline.derivative_matrix(1).tocoo()
        nb, nq = robot.n_base, robot.nq
        vmax = np.asarray(robot.velocity_limit, dtype=float)
        nj = nq - nb
        self._D = prob.spline.derivative_matrix(1)
        self._vmax, self._nb = vmax, nb
        self._rows = (D.row[:, None] * nj + np.arange(nj)[None, :]).ravel()
        self._cols = (D.col[:, None] * nq + nb + np.arange(nj)[None, :]).ravel()
        self._vals = (D.data[:, None] / vmax[None, :]).ravel()
        n = (prob.spline.n_ctrl - 1) * nj
        self.lb, self.ub = -np.ones(n), np.ones(n)
        self.scale = vmax
        self.names = list(robot.joint_names)
        self.description = "derivative control points of every joint (convex hull) / q̇_max"

    def pattern(self):
        return self._rows, self._cols

    def values(self, ev):
        return (np.asarray(self._D @ ev.P)[:, self._nb:] / self._vmax).ravel()

    def jacobian(self, ev):
        return self._vals

    def physical_scale(self):
        return self._vmax[np.arange(self.n_rows) % len(self.names)]

    def labels(self):
        nj = len(self.names)
        r = np.arange(self.n_rows)
        return {"slot": -np.ones(self.n_rows, dtype=int),
                "output": np.array(self.names, dtype=object)[r % nj],
                "coefficient": r // nj}


class TorqueRows(RowFamily):
    """|Γ_j| <= Γ_max,j on every coefficient of every slot (Bernstein coefficients of
    the interval polynomial, or the sampled value), rows / Γ_max."""

    name = "torque"
    unit = "N·m"

    def __init__(self, prob, T: np.ndarray, first: np.ndarray, what: str):
        super().__init__()
        robot = prob.robot
        self.T = T  # (S, k, m) coefficients -> rows
        S, k, m = T.shape
        na, nq, d1 = robot.n_actuated, robot.nq, prob.spline.degree + 1
        self.S, self.m, self.na, self.nq, self.d1 = S, m, na, nq, d1
        self.tau = np.asarray(robot.torque_limit, dtype=float)
        i_, m_, r_, c_, j_ = np.meshgrid(np.arange(S), np.arange(m), np.arange(na),
                                         np.arange(d1), np.arange(nq), indexing="ij")
        self._rows = ((i_ * m + m_) * na + r_).ravel()
        self._cols = ((first[i_] + c_) * nq + j_).ravel()
        self.lower = np.tile(-self.tau, (S, 1))
        self.upper = np.tile(self.tau, (S, 1))
        self._update_bounds()
        self.names = list(robot.joint_names)
        self.description = f"{what} of Γ_j per slot / Γ_max,j"

    def _update_bounds(self) -> None:
        self.lb = np.broadcast_to((self.lower / self.tau)[:, None, :],
                                  (self.S, self.m, self.na)).ravel().copy()
        self.ub = np.broadcast_to((self.upper / self.tau)[:, None, :],
                                  (self.S, self.m, self.na)).ravel().copy()

    def set_slot_bounds(self, lower: np.ndarray, upper: np.ndarray) -> None:
        """Per-slot limits (S, n_act) [N·m] (the margin loop's tightened limits)."""
        self.lower = np.asarray(lower, dtype=float).reshape(self.S, self.na)
        self.upper = np.asarray(upper, dtype=float).reshape(self.S, self.na)
        self._update_bounds()

    def tighten(self, r_lo: np.ndarray, r_hi: np.ndarray) -> None:
        """Limits tightened by the margins (S, n_act) [N·m] of Γ − p (the margin loop):
        −Γ_max − r_lo <= p <= Γ_max − r_hi holds Γ within its limits."""
        self.set_slot_bounds(-self.tau - r_lo, self.tau - r_hi)

    def pattern(self):
        return self._rows, self._cols

    def rows_of(self, ev) -> np.ndarray:
        """(S, m, n_act) the rows' physical values [N·m]."""
        return np.einsum("ikm,ikr->imr", self.T, ev.torque[..., :self.na])

    def values(self, ev):
        return (self.rows_of(ev) / self.tau).ravel()

    def jacobian(self, ev):
        bJ = np.einsum("ikm,ikrcj->imrcj", self.T, ev.torque_blocks[:, :, :self.na])
        return (bJ / self.tau[None, None, :, None, None]).ravel()

    def physical_scale(self):
        return self.tau[np.arange(self.n_rows) % self.na]

    def labels(self):
        r = np.arange(self.n_rows)
        return {"slot": r // (self.m * self.na),
                "output": np.array(self.names, dtype=object)[r % self.na],
                "coefficient": (r // self.na) % self.m}


class ForceRows(RowFamily):
    """The contact model's cone rows and F_n >= fmin on the coefficients of D2 per slot,
    through the slot's closed-form map (F_local = K · D2[wrench_rows], Eqs. 9-15): by the
    vector convex-hull property the force curve of the polynomial stays in the hull of
    its Bernstein control points, and the cone is convex, so rows >= lb hold Eq. 8 on the
    whole interval — for the polynomial.  Rows / (m g)."""

    name = "force"
    unit = "N"

    def __init__(self, prob, T: np.ndarray, first: np.ndarray, slot_stance, what: str):
        super().__init__()
        robot, cm = prob.robot, prob.contact_model
        sc = prob.scenario
        mu, fmin = sc.physics["mu"], sc.physics["fmin"]
        self.T = T
        S, k, m = T.shape
        self.m = m
        self.na, self.nq, self.d1 = robot.n_actuated, robot.nq, prob.spline.degree + 1
        self.weight = robot.total_mass * GRAVITY
        self.wrows = np.array(cm.wrench_rows, dtype=int) + self.na
        # group the slots by stance map (ramps: a few maps per phase)
        groups: dict[int, list[int]] = {}
        maps: dict[int, Any] = {}
        for s, st in enumerate(slot_stance):
            groups.setdefault(id(st), []).append(s)
            maps[id(st)] = st
        self.groups = []
        rows, cols, lbs, lab_slot, lab_out, lab_k = [], [], [], [], [], []
        lab_kind: list[str] = []
        r0 = 0
        for key, slots in groups.items():
            st = maps[key]
            A, lb = cm.cone_rows(st.K_local, mu, fmin)
            A = A / self.weight
            slots = np.asarray(slots)
            na_ = A.shape[0]
            ii, mm, aa, cc, jj = np.meshgrid(np.arange(slots.size), np.arange(m),
                                             np.arange(na_), np.arange(self.d1),
                                             np.arange(self.nq), indexing="ij")
            rows.append((r0 + (ii * m + mm) * na_ + aa).ravel())
            cols.append(((first[slots[ii]] + cc) * self.nq + jj).ravel())
            lbs.append(np.tile(lb / self.weight, slots.size * m))
            names = [f"{st.contacts[p // (na_ // len(st.contacts))].name}"
                     for p in range(na_)]
            lab_slot.append(np.repeat(slots, m * na_))
            lab_out += [names[a] for _ in slots for _ in range(m) for a in range(na_)]
            lab_k.append(np.tile(np.repeat(np.arange(m), na_), slots.size))
            per = na_ // len(st.contacts)  # per point: the cone facets, then F_n >= fmin
            kinds = ["normal" if a % per == per - 1 else "friction" for a in range(na_)]
            lab_kind += kinds * (slots.size * m)
            self.groups.append((A, slots, r0, na_))
            r0 += slots.size * m * na_
        self._rows = np.concatenate(rows) if rows else np.zeros(0, int)
        self._cols = np.concatenate(cols) if cols else np.zeros(0, int)
        self.lb = np.concatenate(lbs) if lbs else np.zeros(0)
        self.ub = np.full(self.lb.size, np.inf)
        self._labels = {"slot": np.concatenate(lab_slot) if lab_slot else np.zeros(0, int),
                        "output": np.array(lab_out, dtype=object),
                        "coefficient": np.concatenate(lab_k) if lab_k else np.zeros(0, int),
                        "kind": np.array(lab_kind, dtype=object)}
        self.lb_nominal = self.lb.copy()
        self.description = (f"{cm.cone} and F_n >= fmin = {fmin:g} N on the {what} of D2 "
                            f"(closed-form map per slot) / (m g)")

    def pattern(self):
        return self._rows, self._cols

    def slot_rows(self) -> tuple[np.ndarray, np.ndarray]:
        """(A (S, r_max, n_w), lb (S, r_max)) the physical rows A·D2[wrench_rows] >= lb
        [N] of every slot at the nominal limits (padded rows: A = 0, lb = −1)."""
        S = self.T.shape[0]
        rmax = max(na_ for _, _, _, na_ in self.groups)
        nw = self.wrows.size
        A = np.zeros((S, rmax, nw))
        lb = np.full((S, rmax), -1.0)
        for Ag, slots, r0, na_ in self.groups:
            A[slots, :na_] = Ag * self.weight
            lbs = self.lb_nominal[r0:r0 + slots.size * self.m * na_].reshape(
                slots.size, self.m, na_)[:, 0] * self.weight
            lb[slots, :na_] = lbs
        return A, lb

    def tighten(self, r_lo: np.ndarray, r_hi: np.ndarray) -> None:
        """Rows tightened by the margins (S, n_w) of D2 − p [N·m, N]: a row a·D2 >= b holds
        for D2 = p + r, r in the box, when a·p >= b − min_r a·r."""
        lb = self.lb_nominal.copy()
        for Ag, slots, r0, na_ in self.groups:
            A = Ag * self.weight  # (na_, nw) physical
            lo, hi = r_lo[slots], r_hi[slots]  # (k, nw)
            worst = np.minimum(A[None] * lo[:, None, :], A[None] * hi[:, None, :]).sum(-1)
            n = slots.size * self.m * na_
            lb[r0:r0 + n] = (lb[r0:r0 + n].reshape(slots.size, self.m, na_)
                             - worst[:, None, :] / self.weight).ravel()
        self.lb = lb

    def values(self, ev):
        out = np.empty(self.n_rows)
        bt = np.einsum("ikm,ikr->imr", self.T, ev.torque[..., self.wrows])
        for A, slots, r0, na_ in self.groups:
            out[r0:r0 + slots.size * self.m * na_] = np.einsum(
                "ar,imr->ima", A, bt[slots]).ravel()
        return out

    def jacobian(self, ev):
        bJ = np.einsum("ikm,ikrcj->imrcj", self.T, ev.torque_blocks[:, :, self.wrows])
        parts = [np.einsum("ar,imrcj->imacj", A, bJ[slots]).ravel()
                 for A, slots, _, _ in self.groups]
        return np.concatenate(parts) if parts else np.zeros(0)

    def physical_scale(self):
        return np.full(self.n_rows, self.weight)

    def labels(self):
        return self._labels


class _KinematicRows(RowFamily):
    """Rows on a kinematic evaluator's per-slot coefficients for active (slot, output)
    pairs (the drift and collision families)."""

    def _setup(self, poly, active: np.ndarray, T: np.ndarray, names: list[str],
               scale: np.ndarray, nq: int, d1: int) -> None:
        S, k, m = T.shape
        self.poly, self.T, self.m = poly, T, m
        self.active = np.asarray(active, dtype=bool)
        self.scale_rows = np.asarray(scale, dtype=float)  # per output: row = value * scale
        rowid = np.full((S, m, self.active.shape[1]), -1)
        cnt = 0
        for i in range(S):
            rs = np.flatnonzero(self.active[i])
            for j in range(m):
                rowid[i, j, rs] = cnt + np.arange(rs.size)
                cnt += rs.size
        self.rowid = rowid
        sr, sq = poly.support_entries
        first = np.asarray(poly.first_ctrl)
        i_, m_, s_, c_ = np.meshgrid(np.arange(S), np.arange(m), np.arange(sr.size),
                                     np.arange(d1), indexing="ij")
        rr = rowid[i_, m_, sr[s_]]
        keep = rr >= 0
        self._keep = np.flatnonzero(keep.ravel())
        self._rows = rr.ravel()[self._keep]
        self._cols = ((first[i_] + c_) * nq + sq[s_]).ravel()[self._keep]
        self._sel = rowid >= 0
        self._names = names
        self._n = cnt

    def pattern(self):
        return self._rows, self._cols

    def coefficients(self, C: np.ndarray) -> np.ndarray:
        """(S, m, n_out) row values of coefficients C (S, k, n_out), scaled."""
        return np.einsum("ikm,ikr->imr", self.T, C) * self.scale_rows

    def _values(self, C):
        b = self.coefficients(C)
        out = np.empty(self._n)
        out[self.rowid[self._sel]] = b[self._sel]
        return out

    def _jacobian(self, B):
        sr, _ = self.poly.support_entries
        bj = np.einsum("ikm,iksc->imsc", self.T, B) * self.scale_rows[sr][None, None, :, None]
        return bj.ravel()[self._keep]

    def physical_scale(self):
        i, j, r = np.nonzero(self._sel)
        order = np.argsort(self.rowid[i, j, r])
        return 1.0 / self.scale_rows[r[order]]

    def labels(self):
        i, j, r = np.nonzero(self._sel)
        order = np.argsort(self.rowid[i, j, r])
        return {"slot": i[order], "output": np.array(self._names, dtype=object)[r[order]],
                "coefficient": j[order]}


class DriftRows(_KinematicRows):
    """|pose residual row| <= ε (ε / L for orientation rows) of every active contact on
    every coefficient of its slots; rows in mm (value 1 = 1 mm)."""

    name = "drift"
    unit = "m"

    def __init__(self, prob, T: np.ndarray, active: np.ndarray, eps: float):
        super().__init__()
        self.eps = float(eps)
        scale = 1.0 / (DRIFT_UNIT * prob.pose_unit)
        self._setup(prob.pose, active, T, list(prob.pose_rows), scale, prob.nq,
                    prob.spline.degree + 1)
        self.lb = np.full(self._n, -self.eps / DRIFT_UNIT)
        self.ub = np.full(self._n, self.eps / DRIFT_UNIT)
        self.description = (f"coefficients of the active contacts' minimal coordinates, "
                            f"|drift| <= ε = {self.eps:g} m (orientation rows ε / L)")

    def slot_tolerances(self) -> np.ndarray:
        """(S, n_pose) the physical tolerance of every active (slot, row) [m or -], inf
        where the row is not imposed."""
        tol = self.eps / (DRIFT_UNIT * self.scale_rows)  # ε · unit
        return np.where(self.active, tol[None, :], np.inf)

    def tighten(self, r_lo: np.ndarray, r_hi: np.ndarray) -> None:
        """Rows tightened by the margins (S, n_pose) of the residual − p."""
        tol = self.eps / (DRIFT_UNIT * self.scale_rows)
        lo = np.broadcast_to(((-tol - r_lo) * self.scale_rows)[:, None, :], self.rowid.shape)
        hi = np.broadcast_to(((tol - r_hi) * self.scale_rows)[:, None, :], self.rowid.shape)
        self.lb = np.empty(self._n)
        self.ub = np.empty(self._n)
        self.lb[self.rowid[self._sel]] = lo[self._sel]
        self.ub[self.rowid[self._sel]] = hi[self._sel]

    def values(self, ev):
        return self._values(ev.pose)

    def jacobian(self, ev):
        return self._jacobian(ev.pose_blocks)


class CollisionRows(_KinematicRows):
    """Sphere-pair distances >= margin on every coefficient of the active (slot, pair)
    set (the exchange method's); rows in cm."""

    name = "collision"
    unit = "m"

    def __init__(self, prob, T: np.ndarray, active: np.ndarray, margin: float):
        super().__init__()
        dp = prob.distances
        self._setup(dp, active, T, [p.label for p in dp.pairs],
                    np.full(dp.n_pairs, 1.0 / DISTANCE_UNIT), prob.nq, prob.spline.degree + 1)
        self.margin = float(margin)
        self.lb = np.full(self._n, float(margin) / DISTANCE_UNIT)
        self.ub = np.full(self._n, np.inf)
        self.description = "coefficients of sphere-pair distances (active set) / 1 cm"

    def tighten(self, r_lo: np.ndarray, r_hi: np.ndarray) -> None:
        """Rows tightened by the margins (S, n_pairs) of the distance − p [m]."""
        lo = np.broadcast_to(((self.margin - r_lo) / DISTANCE_UNIT)[:, None, :],
                             self.rowid.shape)
        self.lb = np.empty(self._n)
        self.lb[self.rowid[self._sel]] = lo[self._sel]

    def values(self, ev):
        return self._values(ev.dist)

    def jacobian(self, ev):
        return self._jacobian(ev.dist_blocks)


class EnvironmentRows(_KinematicRows):
    """Robot sphere–obstacle distances >= the obstacle's margin on every coefficient of
    the active (slot, row) set (the exchange method's), on the candidate imposed on the
    slot (a box's separating face, :mod:`repro.dynamics.environment`); rows in cm."""

    name = "environment"
    unit = "m"

    def __init__(self, prob, T: np.ndarray, active: np.ndarray):
        super().__init__()
        ep = prob.environment
        self._setup(ep, active, T, [r.label for r in ep.rows],
                    np.full(ep.n_rows, 1.0 / DISTANCE_UNIT), prob.nq, prob.spline.degree + 1)
        self.margin = np.array([r.margin for r in ep.rows])  # (n_rows,) [m]
        self.tighten(np.zeros(active.shape), np.zeros(active.shape))
        self.ub = np.full(self._n, np.inf)
        self.description = ("coefficients of robot sphere–obstacle distances (box: the "
                            "slot's separating face; active set) / 1 cm")

    def tighten(self, r_lo: np.ndarray, r_hi: np.ndarray) -> None:
        """Rows tightened by the margins (S, n_rows) of the distance − p [m]."""
        lo = np.broadcast_to(((self.margin[None, :] - r_lo) / DISTANCE_UNIT)[:, None, :],
                             self.rowid.shape)
        self.lb = np.empty(self._n)
        self.lb[self.rowid[self._sel]] = lo[self._sel]

    def values(self, ev):
        return self._values(ev.extras["environment"])

    def jacobian(self, ev):
        return self._jacobian(ev.extras["environment_blocks"])




# --------------------------------------------------------------------------- qp_forces
class ForceLayout:
    """The force variables of ``constraints.forces = "qp_forces"``: per interval i, per
    Bernstein index j, per contact point p of the interval's stance and per local
    component c, one variable = the Bernstein coefficient / (m g) of that force polynomial.

    Attributes:
        index: (N, n + 1, k_max, c) variable index (into the force block of x), -1 where
            the interval has fewer points.
        n: number of force variables; scale: m g [N].
    """

    def __init__(self, prob):
        fp = prob.forced
        N, n1 = prob.n_intervals, prob.order + 1
        k_max, c = max(fp.k_max, 1), fp.n_comp
        self.index = np.full((N, n1, k_max, c), -1)
        cnt = 0
        for i in range(N):
            k = int(fp.n_points[i])
            m = n1 * k * c
            self.index[i, :, :k, :] = (cnt + np.arange(m)).reshape(n1, k, c)
            cnt += m
        self.n = cnt
        self.scale = prob.robot.total_mass * GRAVITY

    def forces(self, xf: np.ndarray) -> np.ndarray:
        """(N, n + 1, k_max, c) Bernstein coefficients [N] of the force variables."""
        F = np.zeros(self.index.shape)
        sel = self.index >= 0
        F[sel] = np.asarray(xf, dtype=float)[self.index[sel]] * self.scale
        return F

    def variables(self, F: np.ndarray) -> np.ndarray:
        """The force variables of Bernstein coefficients F (N, n + 1, k_max, c) [N]."""
        xf = np.zeros(self.n)
        sel = self.index >= 0
        xf[self.index[sel]] = np.asarray(F, dtype=float)[sel] / self.scale
        return xf


class ForcedTorqueRows(RowFamily):
    """|Γ_j| <= Γ_max,j on the Bernstein coefficients of Γ with the force polynomials as
    variables (degree 2n with the exact product for ``taylor``, n for ``taylor_model``),
    rows / Γ_max; its Jacobian has the window's control points and the interval's force
    variables."""

    name = "torque"
    unit = "N·m"

    def __init__(self, prob, layout: ForceLayout, n_params: int):
        super().__init__()
        from repro.bounds.bernstein import conversion_matrix

        fp = prob.forced
        robot = prob.robot
        N, kg, na = fp.n_intervals, fp.k_gamma, fp.n_act
        d1, nq, n1, km, c = fp.degree + 1, fp.nq, fp.order + 1, max(fp.k_max, 1), fp.n_comp
        self.T = conversion_matrix(kg - 1, np.diff(prob.edges))  # (N, kg, kg)
        self.S, self.m, self.na = N, kg, na
        self.tau = np.asarray(robot.torque_limit, dtype=float)
        first = np.asarray(fp.first_ctrl)
        i_, m_, r_, c_, j_ = np.meshgrid(np.arange(N), np.arange(kg), np.arange(na),
                                         np.arange(d1), np.arange(nq), indexing="ij")
        rows_p = ((i_ * kg + m_) * na + r_).ravel()
        cols_p = ((first[i_] + c_) * nq + j_).ravel()
        i2, m2, r2, b2, p2, c2 = np.meshgrid(np.arange(N), np.arange(kg), np.arange(na),
                                             np.arange(n1), np.arange(km), np.arange(c),
                                             indexing="ij")
        vidx = layout.index[i2, b2, p2, c2]
        self._fkeep = np.flatnonzero(vidx.ravel() >= 0)
        rows_f = ((i2 * kg + m2) * na + r2).ravel()[self._fkeep]
        cols_f = n_params + vidx.ravel()[self._fkeep]
        self._rows = np.concatenate([rows_p, rows_f])
        self._cols = np.concatenate([cols_p, cols_f])
        self.lower = np.tile(-self.tau, (N, 1))
        self.upper = np.tile(self.tau, (N, 1))
        self._update_bounds()
        self.names = list(robot.joint_names)
        self.scale_f = layout.scale
        self.description = (f"Bernstein coefficients of the degree-{kg - 1} polynomials of Γ_j "
                            f"with the force polynomials as variables / Γ_max,j")

    _update_bounds = TorqueRows._update_bounds
    set_slot_bounds = TorqueRows.set_slot_bounds
    tighten = TorqueRows.tighten
    labels = TorqueRows.labels

    def pattern(self):
        return self._rows, self._cols

    def rows_of(self, ev) -> np.ndarray:
        return np.einsum("ikm,ikr->imr", self.T, ev.forced_gamma)

    def values(self, ev):
        return (self.rows_of(ev) / self.tau).ravel()

    def jacobian(self, ev):
        BPg, BF = ev.forced_blocks[0], ev.forced_blocks[2]
        jp = np.einsum("ikm,ikrcj->imrcj", self.T, BPg) / self.tau[None, None, :, None, None]
        jf = np.einsum("ikm,ikrbpc->imrbpc", self.T, BF) / self.tau[
            None, None, :, None, None, None] * self.scale_f
        return np.concatenate([jp.ravel(), jf.ravel()[self._fkeep]])


class BalanceRows(RowFamily):
    """Newton–Euler balance of the floating base, Eq. 9's constraint Σ_i wrench(F_i) + D2
    = 0, on the n + 1 Bernstein coefficients of the order-n polynomials of every interval
    (equalities, / (m g)): Bern(D2[wrench_rows]) + W · Bern(F) = 0 with W the reduced
    wrench of the local forces at the contact targets (the geometry of the closed form)."""

    name = "balance"
    unit = "N, N·m"
    kind = "equality"

    def __init__(self, prob, layout: ForceLayout, n_params: int):
        super().__init__()
        from repro.bounds.bernstein import conversion_matrix

        fp = prob.forced
        cm = prob.contact_model
        N, n1, d1, nq, c = fp.n_intervals, fp.order + 1, fp.degree + 1, fp.nq, fp.n_comp
        self.T = conversion_matrix(fp.order, np.diff(prob.edges))
        self.wrows = list(cm.wrench_rows)
        nw = len(self.wrows)
        self.mg = layout.scale
        self.W = [prob.interval_stance[i].W for i in range(N)]  # (nw, c k)
        first = np.asarray(fp.first_ctrl)
        i_, m_, w_, c_, j_ = np.meshgrid(np.arange(N), np.arange(n1), np.arange(nw),
                                         np.arange(d1), np.arange(nq), indexing="ij")
        rows = [((i_ * n1 + m_) * nw + w_).ravel()]
        cols = [((first[i_] + c_) * nq + j_).ravel()]
        fr, fc, fv = [], [], []
        for i in range(N):
            k = int(fp.n_points[i])
            for m in range(n1):
                for w in range(nw):
                    for p in range(k):
                        for cc in range(c):
                            val = self.W[i][w, p * c + cc]
                            fr.append((i * n1 + m) * nw + w)
                            fc.append(n_params + layout.index[i, m, p, cc])
                            fv.append(val)
        self._fvals = np.array(fv) * 1.0  # W entries (times mg / mg)
        self._rows = np.concatenate(rows + [np.array(fr, dtype=int)])
        self._cols = np.concatenate(cols + [np.array(fc, dtype=int)])
        self.N, self.n1, self.nw = N, n1, nw
        self.layout = layout
        n = N * n1 * nw
        self.lb, self.ub = np.zeros(n), np.zeros(n)
        self.names = [["Mx", "My", "Mz", "Fx", "Fy", "Fz"][r] for r in self.wrows]
        self.description = ("D2 + Σ wrench(F) = 0 on the Bernstein coefficients of the "
                            "order-n polynomials of every interval / (m g)")

    def pattern(self):
        return self._rows, self._cols

    def values(self, ev):
        d2b = np.einsum("ikm,ikr->imr", self.T, ev.forced_wrench[..., self.wrows])
        F = ev.forces  # (N, n1, k_max, c)
        out = np.empty((self.N, self.n1, self.nw))
        for i in range(self.N):
            Wi = self.W[i]
            k = Wi.shape[1] // F.shape[-1]
            out[i] = d2b[i] + F[i, :, :k, :].reshape(self.n1, -1) @ Wi.T
        return (out / self.mg).ravel()

    def jacobian(self, ev):
        BPw = ev.forced_blocks[1][:, :, self.wrows]  # (N, n1 k, nw, d1, nq)
        jp = np.einsum("ikm,ikrcj->imrcj", self.T, BPw) / self.mg
        return np.concatenate([jp.ravel(), self._fvals])

    def physical_scale(self):
        return np.full(self.n_rows, self.mg)

    def labels(self):
        r = np.arange(self.n_rows)
        return {"slot": r // (self.n1 * self.nw),
                "output": np.array(self.names, dtype=object)[r % self.nw],
                "coefficient": (r // self.nw) % self.n1}


class ForceVariableRows(RowFamily):
    """The contact model's cone rows and F_n >= fmin on the force variables themselves
    (linear, / (m g)): a force polynomial whose Bernstein coefficients are in the convex
    cone stays in it on the whole interval (sound, continuous)."""

    name = "force"
    unit = "N"
    kind = "linear"

    def __init__(self, prob, layout: ForceLayout, n_params: int):
        super().__init__()
        fp = prob.forced
        cm = prob.contact_model
        mu, fmin = prob.scenario.physics["mu"], prob.scenario.physics["fmin"]
        N, n1 = fp.n_intervals, fp.order + 1
        rows, cols, vals, lbs, slot, out_names, coef = [], [], [], [], [], [], []
        kinds: list[str] = []
        r0 = 0
        for i in range(N):
            st = prob.interval_stance[i]
            k = int(fp.n_points[i])
            A, lb = cm.cone_rows_on_forces(k, mu, fmin)
            rr, cc = np.nonzero(A)
            per = A.shape[0] // k
            for m in range(n1):
                idx = layout.index[i, m, :k, :].reshape(-1)
                rows.append(r0 + rr)
                cols.append(n_params + idx[cc])
                vals.append(A[rr, cc])
                lbs.append(lb / layout.scale)
                slot += [i] * A.shape[0]
                out_names += [st.contacts[a // per].name for a in range(A.shape[0])]
                kinds += ["normal" if a % per == per - 1 else "friction"
                          for a in range(A.shape[0])]
                coef += [m] * A.shape[0]
                r0 += A.shape[0]
        self._rows = np.concatenate(rows) if rows else np.zeros(0, int)
        self._cols = np.concatenate(cols) if cols else np.zeros(0, int)
        self._vals = np.concatenate(vals) if vals else np.zeros(0)
        self.lb = np.concatenate(lbs) if lbs else np.zeros(0)
        self.ub = np.full(self.lb.size, np.inf)
        A = np.zeros((r0, n_params + layout.n))
        A[self._rows, self._cols] = self._vals
        self._A = A[:, n_params:]
        self._labels = {"slot": np.array(slot, dtype=int),
                        "output": np.array(out_names, dtype=object),
                        "coefficient": np.array(coef, dtype=int),
                        "kind": np.array(kinds, dtype=object)}
        self.scale_f = layout.scale
        self.description = (f"{cm.cone} and F_n >= fmin = {fmin:g} N on the Bernstein "
                            "coefficients of the force polynomials (variables) / (m g)")

    def pattern(self):
        return self._rows, self._cols

    def values(self, ev):
        return self._A @ ev.extras["xf"]

    def jacobian(self, ev):
        return self._vals

    def physical_scale(self):
        return np.full(self.n_rows, self.scale_f)

    def labels(self):
        return self._labels




class EdgeContactRows(_KinematicRows):
    """``constraints.contact = "edges"``: every active contact's pose residual rows = 0 at
    every interval edge of its phases (equalities on the exact residual values there,
    Pinocchio; rows in units of ε: value 1 = the drift tolerance)."""

    name = "contact_edges"
    unit = "m / ε"
    kind = "equality"

    def __init__(self, prob, sampler, active: np.ndarray, eps: float):
        super().__init__()
        scale = 1.0 / (float(eps) * prob.pose_unit)
        S = active.shape[0]
        self._setup(sampler, active, np.ones((S, 1, 1)), list(prob.pose_rows), scale,
                    prob.nq, prob.spline.degree + 1)
        self.lb = np.zeros(self._n)
        self.ub = np.zeros(self._n)
        self.description = "contact minimal coordinates = target at every interval edge of " \
                           "their phases (exact values)"

    def values(self, ev):
        return self._values(ev.extras["edge_pose"])

    def jacobian(self, ev):
        return self._jacobian(ev.extras["edge_pose_blocks"])


class Eq6Rows(_KinematicRows):
    """``constraints.contact = "eq6"``: the paper's Eq. 6 literally — on every interval of
    a contact's phases the polynomial of each pose residual row has a_0 = target (residual
    0) and a_k = 0 for k = 1..n (equalities on the power coefficients, rows in units of ε
    / s^k).  Over-determined by construction: the build's count check refuses it with the
    numbers (kept to show why the paper's Eq. 6 cannot be imposed as written)."""

    name = "contact_eq6"
    unit = "m / ε"
    kind = "equality"

    def __init__(self, prob, active: np.ndarray, eps: float):
        super().__init__()
        k = prob.order + 1
        S = active.shape[0]
        scale = 1.0 / (float(eps) * prob.pose_unit)
        self._setup(prob.pose, active, np.tile(np.eye(k), (S, 1, 1)), list(prob.pose_rows),
                    scale, prob.nq, prob.spline.degree + 1)
        self.lb = np.zeros(self._n)
        self.ub = np.zeros(self._n)
        self.description = "Eq. 6 literally: a_0 = target, a_k = 0 (k = 1..n) on every interval"

    def values(self, ev):
        return self._values(ev.pose)

    def jacobian(self, ev):
        return self._jacobian(ev.pose_blocks)


__all__ = ["BalanceRows", "CollisionRows", "DriftRows", "EdgeContactRows", "EnvironmentRows",
           "Eq6Rows", "Evaluation",
           "ForceLayout", "ForceRows", "ForceVariableRows", "ForcedTorqueRows", "RowFamily",
           "TorqueRows", "VelocityRows"]
