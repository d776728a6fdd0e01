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
    """

    P: np.ndarray
    jacobian: bool
    torque: np.ndarray | None = None
    torque_blocks: np.ndarray | None = None
    pose: np.ndarray | None = None
    pose_blocks: np.ndarray | None = None
    dist: np.ndarray | None = None
    dist_blocks: np.ndarray | None = None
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
            self.groups.append((A, slots, r0, na_))
            r0 += slots.size * m * na_
        self._rows = np.concatenate(rows) if rows else np.zeros(0, int)
        self._cols = np.concatenate(cols) if cols else np.zeros(0, int)
        self.lb = np.concatenate(lbs) if lbs else np.zeros(0)
        self.ub = np.full(self.lb.size, np.inf)
        self._labels = {"slot": np.concatenate(lab_slot) if lab_slot else np.zeros(0, int),
                        "output": np.array(lab_out, dtype=object),
                        "coefficient": np.concatenate(lab_k) if lab_k else np.zeros(0, int)}
        self.lb_nominal = self.lb.copy()
        self.description = (f"{cm.cone} and F_n >= fmin = {fmin:g} N on the {what} of D2 "
                            f"(closed-form map per slot) / (m g)")

    def pattern(self):
        return self._rows, self._cols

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
        self.lb = np.full(self._n, float(margin) / DISTANCE_UNIT)
        self.ub = np.full(self._n, np.inf)
        self.description = "coefficients of sphere-pair distances (active set) / 1 cm"

    def values(self, ev):
        return self._values(ev.dist)

    def jacobian(self, ev):
        return self._jacobian(ev.dist_blocks)


__all__ = ["CollisionRows", "DriftRows", "Evaluation", "ForceRows", "RowFamily", "TorqueRows",
           "VelocityRows"]
