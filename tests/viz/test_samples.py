"""The viewer's adapter: frames, contact forces and CoP against independent references
(scipy's B-spline, Pinocchio's CoM with central differences, Newton's law)."""

from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
from scipy.interpolate import BSpline

from repro import trajectory
from repro.errors import InputError
from repro.units import GRAVITY
from repro.viz import samples

ROOT = Path(__file__).resolve().parents[2] / "paper_results"
FILES = {"hrp2": ROOT / "flexing/hrp2_taylor/trajectory.json",
         "hrp2_2d_wall": ROOT / "2d_reach_wall/trajectory.json"}


@pytest.fixture(scope="module", params=sorted(FILES))
def case(request):
    tr = trajectory.load(FILES[request.param])
    return tr, samples.frames(tr, fps=10.0)


def test_frame_times_and_configurations(case):
    tr, mf = case
    assert np.allclose(mf.t, np.arange(mf.n) / 10.0)
    assert mf.t[-1] == pytest.approx(tr.duration)
    assert np.max(np.abs(mf.t_sample - mf.t)) <= 0.5e-3 + 1e-12
    sp = BSpline(tr.knots, tr.control_points, tr.degree)
    assert np.allclose(mf.q, sp(mf.t_sample), atol=1e-10)


def test_forces_obey_newton(case):
    """Σ contact forces = m (c̈ − g), with c̈ by central differences of Pinocchio's CoM
    along scipy's spline (independent of the sampler and of the planar mapping)."""
    tr, mf = case
    model = mf.robot.model
    data = model.createData()
    sp = BSpline(tr.knots, tr.control_points, tr.degree)
    h = 1e-4
    m = mf.robot.total_mass
    g = np.asarray(model.gravity.linear)
    total = sum(c.resultant for c in mf.contacts)
    inner = (mf.t_sample > 2 * h) & (mf.t_sample < tr.duration - 2 * h)
    switches = np.array([p["start"] for p in tr.phases[1:]])
    inner &= np.min(np.abs(mf.t_sample[:, None] - switches[None]), axis=1) > 2 * h
    checked = 0
    for k in np.flatnonzero(inner):
        t = mf.t_sample[k]
        c = [pin.centerOfMass(model, data, sp(t + d)).copy() for d in (-h, 0.0, h)]
        acc = (c[0] - 2 * c[1] + c[2]) / h**2
        assert np.allclose(total[k], m * (acc - g), atol=2e-3 * m * GRAVITY), t
        assert np.allclose(mf.com[k], c[1], atol=1e-9)
        checked += 1
    assert checked > 10


def test_centre_of_pressure_inside_the_soles(case):
    tr, mf = case
    for c in mf.contacts:
        if c.points.shape[1] < 2 or not c.on_floor.any():
            continue
        cop = c.application_point[c.on_floor]
        pts = c.points[c.on_floor]
        assert np.all(np.abs(cop[:, 2]) < 1e-3)
        lo, hi = pts[..., :2].min(axis=1), pts[..., :2].max(axis=1)
        assert np.all(cop[:, :2] >= lo - 1e-9) and np.all(cop[:, :2] <= hi + 1e-9)


def test_inactive_contacts_carry_no_force(case):
    tr, mf = case
    hands = [c for c in mf.contacts if "hand" in c.key]
    assert hands and all(c.active.any() and not c.active.all() for c in hands)
    for c in mf.contacts:
        assert np.all(c.forces[~c.active] == 0)
        assert np.all(np.linalg.norm(c.resultant[c.active], axis=1) > 1.0)


def test_bad_rates():
    tr = trajectory.load(FILES["hrp2_2d_wall"])
    for fps in (0.0, -1.0, float("nan"), 2000.0):
        with pytest.raises(InputError, match="fps"):
            samples.frames(tr, fps)
    with pytest.raises(InputError, match="rate"):
        samples.frames(tr, 10.0, rate=100.0)
