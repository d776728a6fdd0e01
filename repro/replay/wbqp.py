"""Executor (c): a whole-body tracking QP with the planned contacts (proxsuite).

At control step k, with the measured state (q, v) (the suite's composite-base
coordinates) and the plan's active contacts, solve for the accelerations q̈ and the
contact forces f (world frame, one 3-vector per contact point; (x, z) in the plane
for the planar model)::

    min  ‖q̈ − q̈*‖² + w_f ‖f − f_plan‖²
    s.t. M_b q̈ + h_b − J_bᵀ f = 0                      (base rows: no actuator)
         −τ_max ≤ M_a q̈ + h_a − J_aᵀ f ≤ τ_max         (torque limits)
         J_c q̈ + J̇_c v = −K_c J_c v                    (planned contacts hold)
         f in the friction cones (μ of the plan), f_n ≥ 0

with q̈* = q̈_plan + K_p (q_plan − q) + K_d (v_plan − v) on every coordinate (the
base included: the base is steered through the contact forces), and the applied
torques τ = M_a q̈ + h_a − J_aᵀ f.  Contact constraints: a flat contact (a sole)
holds its frame (6 rows: linear and angular acceleration; 3 in the plane: x, z,
pitch), a point contact its point (3 rows; 2 in the plane).  Friction: in 3D the
octagonal pyramid inscribed in the Coulomb cone with vertices on the contact's
tangent axes (|f_t| ≤ μ at 8 directions, ≥ μ cos(π/8) between them: conservative);
in the plane the exact two-facet cone |f_t| ≤ μ f_n.  The model is the suite's
nominal Pinocchio model (``crba``, ``nonLinearEffects``, frame Jacobians and
classical accelerations); in a mass sweep it is the controller's (wrong) belief.

Gains: K_p = ω², K_d = 2ω (critically damped error dynamics per coordinate) with
ω = 2π · :data:`QP_FREQUENCY`; K_c = 2ω.  w_f = :data:`FORCE_WEIGHT` [(rad/s²)²/N²]:
a 10 N departure from the plan's force costs as much as a 0.03 rad/s² departure
from q̈*, so forces follow the plan where the tracking allows it.
If the QP fails at a step (not solved by proxsuite), the previous step's torques
are applied and the step is counted in ``failures``.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import pinocchio as pin
import proxsuite

#: Natural frequency of the tracking error dynamics [Hz] (3 Hz: ten times the
#: motions' content, a tenth of the 5 ms contact time constant's bandwidth).
QP_FREQUENCY = 3.0
#: Weight of the departure from the plan's contact forces [(rad/s²)²/N²].
FORCE_WEIGHT = 1e-5
_LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
_N_FACETS = 8


def _tangents(n: np.ndarray) -> np.ndarray:
    e = np.array([1.0, 0.0, 0.0]) if abs(n[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    t1 = e - (e @ n) * n
    t1 /= np.linalg.norm(t1)
    return np.stack([t1, np.cross(n, t1)])


@dataclass
class _Stance:
    """The constant data of one phase: contact rows, force blocks, friction rows."""

    keys: tuple[str, ...]
    frame_ids: list[int]            # contact-frame ids holding 6 (or 3) rows
    frame_rows: list[np.ndarray]    # which of the 6 LWA rows each constrains
    point_ids: list[int]            # one model frame per contact point
    plan_slices: list[tuple[str, int]]  # (key, point j) of each point, in order
    C: np.ndarray                   # friction rows on f (n_in_f, n_f)
    ncomp: int                      # force components per point (3, or 2 planar)
    qp: object = None
    H: np.ndarray | None = None


@dataclass
class WholeBodyQP:
    """(c) The whole-body tracking QP (module docstring).

    Args:
        plan: the :class:`repro.replay.plan.Plan` to track.
        frequency: tracking natural frequency [Hz].
        force_weight: w_f.
    """

    plan: object
    frequency: float = QP_FREQUENCY
    force_weight: float = FORCE_WEIGHT
    name: str = "wbqp"
    failures: int = 0
    _stances: dict = field(default_factory=dict, init=False)

    def __post_init__(self):
        r = self.plan.robot
        self.model = pin.Model(r.model)
        self.planar = r.base == "planar"
        self.nb = r.n_base
        self.tau_max = np.asarray(r.torque_limit, dtype=float)
        self._pid: dict[tuple[str, int], int] = {}
        for key, c in self.plan.contacts.items():
            cf = r.contact(c.frame)
            fr = self.model.frames[self.model.getFrameId(cf.frame)]
            for j, p in enumerate(np.atleast_2d(cf.points)):
                M = fr.placement * pin.SE3(np.eye(3), np.asarray(p, dtype=float))
                self._pid[(key, j)] = self.model.addFrame(
                    pin.Frame(f"replay:{key}[{j}]", fr.parentJoint, M, pin.FrameType.OP_FRAME))
        self.data = self.model.createData()
        w = 2.0 * np.pi * self.frequency
        self.kp, self.kd, self.kc = w * w, 2.0 * w, 2.0 * w
        self._last = np.array(self.plan.tau[0], dtype=float)
        self._mu = float(self.plan.mu)

    # ----------------------------------------------------------------- stance
    def _stance(self, keys: tuple[str, ...]) -> _Stance:
        if keys in self._stances:
            return self._stances[keys]
        r = self.plan.robot
        ncomp = 2 if self.planar else 3
        fids, frows, pids, sl, Cb = [], [], [], [], []
        for key in keys:
            c = self.plan.contacts[key]
            cf = r.contact(c.frame)
            npts = len(np.atleast_2d(cf.points))
            if npts > 1:
                fids.append(self.model.getFrameId(cf.frame))
                frows.append(np.array([0, 2, 4]) if self.planar else np.arange(6))
            else:
                fids.append(self._pid[(key, 0)])
                frows.append(np.array([0, 2]) if self.planar else np.arange(3))
            n = np.asarray(c.normal, dtype=float)
            for j in range(npts):
                pids.append(self._pid[(key, j)])
                sl.append((key, j))
                if self.planar:
                    nn = np.array([n[0], n[2]]) / np.hypot(n[0], n[2])
                    t = np.array([nn[1], -nn[0]])
                    Cb.append(np.stack([t - self._mu * nn, -t - self._mu * nn, -nn]))
                else:
                    T = _tangents(n)
                    rows = []
                    for a in range(_N_FACETS):
                        th = np.pi / _N_FACETS + 2.0 * np.pi * a / _N_FACETS
                        d = np.cos(th) * T[0] + np.sin(th) * T[1]
                        rows.append(d - self._mu * np.cos(np.pi / _N_FACETS) * n)
                    rows.append(-n)
                    Cb.append(np.stack(rows))
        nf = ncomp * len(pids)
        C = np.zeros((sum(b.shape[0] for b in Cb), nf))
        i = 0
        for p, b in enumerate(Cb):
            C[i:i + b.shape[0], ncomp * p:ncomp * (p + 1)] = b
            i += b.shape[0]
        st = _Stance(keys, fids, frows, pids, sl, C, ncomp)
        self._stances[keys] = st
        return st

    # ----------------------------------------------------------------- step
    def __call__(self, k: int, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """Torques [N·m] of the whole-body QP at sample ``k`` and the measured state."""
        p = self.plan
        k = min(k, p.n - 1)
        keys = tuple(key for key, on in zip(p.keys, p.active[k], strict=True) if on)
        st = self._stance(keys)
        model, data = self.model, self.data
        nv, nb = model.nv, self.nb
        M = pin.crba(model, data, q)
        M = np.triu(M) + np.triu(M, 1).T
        h = pin.nonLinearEffects(model, data, q, v)
        pin.forwardKinematics(model, data, q, v, np.zeros(nv))
        pin.computeJointJacobians(model, data, q)
        pin.updateFramePlacements(model, data)
        comp = [0, 2] if self.planar else [0, 1, 2]
        Jf = []
        for fid in st.point_ids:
            J = pin.getFrameJacobian(model, data, fid, _LWA)
            Jf.append(J[comp])
        Jf = np.vstack(Jf)                                   # (n_f, nv)
        Jc, bc = [], []
        for fid, rows in zip(st.frame_ids, st.frame_rows, strict=True):
            J = pin.getFrameJacobian(model, data, fid, _LWA)[rows]
            acc = pin.getFrameClassicalAcceleration(model, data, fid, _LWA).vector[rows]
            Jc.append(J)
            bc.append(-acc - self.kc * (J @ v))
        Jc, bc = np.vstack(Jc), np.concatenate(bc)
        nf = Jf.shape[0]
        n = nv + nf
        qdd_ref = p.a[k] + self.kp * (p.q[k] - q) + self.kd * (p.v[k] - v)
        f_plan = np.concatenate([p.force_points[key][k, j][comp] for key, j in st.plan_slices])
        if st.H is None:
            st.H = np.diag(np.concatenate([np.ones(nv), np.full(nf, self.force_weight)]))
        H = st.H
        g = np.concatenate([-qdd_ref, -self.force_weight * f_plan])
        # equalities: base rows of the dynamics, contact accelerations
        A = np.zeros((nb + Jc.shape[0], n))
        A[:nb, :nv] = M[:nb]
        A[:nb, nv:] = -Jf[:, :nb].T
        A[nb:, :nv] = Jc
        b = np.concatenate([-h[:nb], bc])
        # inequalities: torque limits, friction
        na = nv - nb
        C = np.zeros((na + st.C.shape[0], n))
        C[:na, :nv] = M[nb:]
        C[:na, nv:] = -Jf[:, nb:].T
        C[na:, nv:] = st.C
        lo = np.concatenate([-self.tau_max - h[nb:], np.full(st.C.shape[0], -1e20)])
        up = np.concatenate([self.tau_max - h[nb:], np.zeros(st.C.shape[0])])
        if st.qp is None:
            st.qp = proxsuite.proxqp.dense.QP(n, A.shape[0], C.shape[0])
            st.qp.settings.eps_abs = 1e-7
            st.qp.settings.verbose = False
            st.qp.settings.initial_guess = \
                proxsuite.proxqp.InitialGuess.WARM_START_WITH_PREVIOUS_RESULT
            st.qp.init(H, g, A, b, C, lo, up)
        else:
            st.qp.update(None, g, A, b, C, lo, up, update_preconditioner=False)
        st.qp.solve()
        if st.qp.results.info.status != proxsuite.proxqp.QPSolverOutput.PROXQP_SOLVED:
            self.failures += 1
            return self._last
        x = st.qp.results.x
        tau = M[nb:] @ x[:nv] + h[nb:] - Jf[:, nb:].T @ x[nv:]
        self._last = tau
        return tau

    def describe(self) -> dict:
        """Settings for the run record."""
        return {"executor": self.name, "qp_frequency_hz": self.frequency,
                "kp_s2": self.kp, "kd_s": self.kd, "kc_s": self.kc,
                "force_weight": self.force_weight, "friction": "inscribed octagon (3D), "
                "exact 2-facet cone (planar)", "solver": "proxsuite dense"}


__all__ = ["FORCE_WEIGHT", "QP_FREQUENCY", "WholeBodyQP"]
