"""The true values of the motion's quantities at sample times, with their Jacobians.

These are the evaluators of the ``grid`` constraint method (the sampling baseline).

Where the polynomial evaluators (:class:`repro.dynamics.TorquePolynomials`,
:class:`repro.dynamics.kinematic_polynomials.ConfigurationPolynomials`) return per
interval the coefficients of a polynomial, a sampler returns per *sample* the value
itself, in the same layout with one coefficient: values ``(M, 1, n_out)`` and Jacobian
blocks ``(M, 1, n_out, degree + 1, nq)`` over the ``degree + 1`` control points of the
sample's knot span (``first_ctrl[m]`` the first).  A transcription imposes the same
kind of rows on "slots" (intervals of a polynomial method, samples of the grid) with a
per-slot row transform (Bernstein conversion, or the identity here).

The values are Pinocchio's (the Chebyshev path's node machinery evaluated at the sample
times): ``pin.rnea`` / ``computeRNEADerivatives`` with the centroidal route to D2, the
contact forces of each sample's phase applied; kinematics from the pose / distance
evaluators.  Span rule at a knot: the span on the right (the last span at T), that of
:meth:`repro.curves.bspline.BSpline.span_index` — the value is the same on both sides
(the spline is C² at a knot), the window differs.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from repro.dynamics.kinematic_polynomials import ConfigurationPolynomials
from repro.dynamics.paths import ContactPhase, TorquePolynomials, check_edges
from repro.errors import InputError


def _sample_layout(spline, edges, times) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(times (M,), interval of each sample (M,), first control point of its span (M,))."""
    e, _ = check_edges(spline, edges)
    t = np.asarray(times, dtype=float).ravel()
    if t.size == 0 or not np.all(np.isfinite(t)) or t.min() < 0 or t.max() > spline.duration:
        raise InputError(f"times: expected finite sample times in [0, {spline.duration}] s")
    iv = np.clip(np.searchsorted(e, t, side="right") - 1, 0, e.size - 2)
    first = np.asarray(spline.span_index(t), dtype=int)
    return t, iv, first


class SampledDynamics(TorquePolynomials):
    """[Γ ; D2] at sample times and its Jacobian blocks (layout: module docstring).

    Args:
        robot, spline, edges: as :class:`repro.dynamics.TorquePolynomials` (the edges
            carry the phases' intervals).
        times: (M,) sample times [s].
        phases: contact phases over the *intervals* (a sample takes the phase of the
            interval containing it, the one on the right at an edge).

    Attributes:
        times: (M,) [s]; sample_interval: (M,) interval of each sample.
    """

    def __init__(self, robot, spline, edges, times, phases: Sequence[ContactPhase] | None = None):
        super().__init__(robot, spline, edges, 0, path="chebyshev", phases=phases)
        t, iv, first = _sample_layout(spline, self.edges, times)
        self.times, self.sample_interval = t, iv
        # re-point the Chebyshev node machinery (one node per slot, W = 1) at the samples
        M, d = t.size, self.degree
        self.n_intervals = M
        self.first_ctrl = first
        self.interval_phase = self.interval_phase[iv]
        self.cheb_nodes = np.zeros(1)
        self.cheb_W = np.ones((M, 1, 1))
        idx = first[:, None] + np.arange(d + 1)[None, :]
        self.cheb_B = [np.take_along_axis(np.asarray(spline.basis(t, r)), idx, axis=1)[:, None]
                       for r in range(3)]
        Bs = np.stack(self.cheb_B, axis=-1)
        self._cheb_WB = np.einsum("ikj,ijcs->ikcjs", self.cheb_W, Bs).reshape(
            M, d + 1, 3)
        self._node_phase = self.interval_phase.copy()
        self._groups = [(None if p < 0 else self.phases[p],
                         np.flatnonzero(self.interval_phase == p))
                        for p in range(-1, len(self.phases))]
        self._groups = [(ph, i) for ph, i in self._groups if i.size]
        self._csr_pattern = None
        self.blocks_to_csr(np.zeros((M, 1, self.n_out, d + 1, self.nq)))


class SampledKinematics(ConfigurationPolynomials):
    """A kinematic function of q at sample times and its Jacobian blocks.

    The layout is that of :meth:`ConfigurationPolynomials.jacobian_blocks` with one
    coefficient per sample.

    Build with :meth:`pose` (contact pose residuals), :meth:`distances` (sphere pairs) or
    :meth:`environment` (robot spheres against obstacles).
    """

    def _resample(self, spline, times) -> None:
        t, iv, first = _sample_layout(spline, self.edges, times)
        self.times, self.sample_interval = t, iv
        M, d = t.size, self.degree
        self.n_intervals = M
        self.first_ctrl = first
        self.nodes = np.zeros(1)
        self._W = np.ones((M, 1, 1))
        idx = first[:, None] + np.arange(d + 1)[None, :]
        self._B = np.take_along_axis(np.asarray(spline.basis(t, 0)), idx, axis=1)[:, None]
        ii, kk, mm, cc = np.meshgrid(np.arange(M), np.arange(1), np.arange(self._sr.size),
                                     np.arange(d + 1), indexing="ij")
        rows = ((ii + kk) * self.n_out + self._sr[mm]).ravel()
        cols = ((first[ii] + cc) * self.nq + self._sq[mm]).ravel()
        self.shape = (M * self.n_out, self.n_params)
        self._perm = np.lexsort((cols, rows))
        self._indices = cols[self._perm].astype(np.int32)
        self._indptr = np.searchsorted(rows[self._perm], np.arange(self.shape[0] + 1)).astype(
            np.int32)

    @classmethod
    def pose(cls, robot, spline, edges, times, targets, rows: Sequence[int] | None = None):
        """Sampled contact pose residuals (the kept ``rows``) of ``targets``."""
        from repro.contact.pose import PosePolynomials

        pp = PosePolynomials(robot, spline, edges, 0, targets, rows=rows)
        obj = pp.cheb
        obj.__class__ = cls
        obj._resample(spline, times)
        pp.cheb = obj
        return pp

    @classmethod
    def distances(cls, robot, spline, edges, times):
        """Sampled sphere-pair distances of the robot's collision pairs."""
        from repro.dynamics.collision import DistancePolynomials

        dp = DistancePolynomials(robot, spline, edges, 0)
        obj = dp._cheb
        obj.__class__ = cls
        obj._resample(spline, times)
        dp.first_ctrl, dp.n_intervals = obj.first_ctrl, obj.n_intervals
        dp.shape = obj.shape
        return dp

    @classmethod
    def environment(cls, robot, spline, edges, times, obstacles):
        """Sampled robot–environment rows.

        Sampled robot–environment rows (:class:`repro.dynamics.environment.
        EnvironmentPolynomials` with ``polynomial = "samples"``) of ``obstacles``.
        """
        from repro.dynamics.environment import EnvironmentPolynomials

        return EnvironmentPolynomials(robot, spline, edges, 0, obstacles, "samples", times)


__all__ = ["SampledDynamics", "SampledKinematics"]
