"""constraints.kinematic_polynomial: the drift rows' polynomial, and how far the true
contact residuals leave it (repro.motion.escape, measured by Pinocchio)."""

from __future__ import annotations

import pytest

from repro.errors import ScenarioError
from repro.motion import problem, scenario
from repro.motion.escape import pose_row_error


def _build(**cons):
    sc = scenario.shipped("2d-flexing", quick=True).with_overrides(
        constraints={"method": "taylor", **cons})
    return problem.build(sc)


def test_auto_follows_the_torque_rows_and_chebyshev_is_more_accurate():
    taylor = _build()
    cheb = _build(kinematic_polynomial="chebyshev")
    assert taylor.pose.polynomial == "taylor" and cheb.pose.polynomial == "chebyshev"
    # the same motion (the key-posture guess): the Chebyshev interpolant of Pinocchio's
    # residuals is far closer to them than the order-4 Taylor polynomial about the start
    e_t = pose_row_error(taylor, taylor.x0).max_band_units
    e_c = pose_row_error(cheb, cheb.x0).max_band_units
    assert 0.0 < e_c < 1e-2 * e_t
    # a longer interval (one per knot span) makes the Taylor rows' error grow
    coarse = _build(intervals_per_span=1)
    assert pose_row_error(coarse, coarse.x0).max_band_units > e_t


def test_taylor_model_defaults_to_the_chebyshev_rows():
    # its margins bound |true - polynomial|: the accurate interpolant keeps them small
    tm = _build(method="taylor_model")
    assert tm.pose.polynomial == "chebyshev"
    forced = _build(method="taylor_model", kinematic_polynomial="taylor")
    assert forced.pose.polynomial == "taylor"


def test_bad_choices_are_named():
    with pytest.raises(ScenarioError, match="constraints.kinematic_polynomial"):
        _build(kinematic_polynomial="bezier")
    with pytest.raises(ScenarioError, match="grid method imposes sampled"):
        _build(method="grid", kinematic_polynomial="chebyshev")
