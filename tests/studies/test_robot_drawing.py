"""Fig. 1 drawing (repro.studies._robot_drawing) on a kinematic interpolation of the
flexing key postures (not an optimised motion)."""

from __future__ import annotations

import matplotlib.image as mpimg
import numpy as np
import pinocchio as pin
import pytest

from repro import models, postures
from repro.errors import InputError
from repro.motion import scenario
from repro.results.plotting import plt
from repro.studies import _robot_drawing as rd


@pytest.fixture(scope="module")
def flexing():
    sc = scenario.shipped("flexing-hrp2")
    robot = models.load(sc.robot)
    keys = list(sc.postures.values())
    qs = np.array([postures.get(k.posture, robot, **k.params).q for k in keys])
    return sc, robot, np.array([k.time for k in keys]), qs


def test_interpolation_passes_through_the_keys_at_rest(flexing):
    sc, robot, tk, qs = flexing
    Q = rd.key_posture_interpolation(tk, qs, tk)
    assert np.max(np.abs(Q - qs)) < 1e-15
    h = 1e-4
    for t in tk[1:-1]:
        v = (rd.key_posture_interpolation(tk, qs, [t + h])
             - rd.key_posture_interpolation(tk, qs, [t - h])) / (2 * h)
        assert np.max(np.abs(v)) < 1e-6  # rest at every key (quintic time-scaling)
    mid = rd.key_posture_interpolation(tk, qs, [0.5 * (tk[0] + tk[1])])[0]
    assert np.max(np.abs(mid - 0.5 * (qs[0] + qs[1]))) < 1e-12
    with pytest.raises(InputError, match="qs"):
        rd.key_posture_interpolation(tk, qs[:-1], tk)
    with pytest.raises(InputError, match="times"):
        rd.key_posture_interpolation(tk[::-1], qs, tk)


def test_side_view_draws_the_pinocchio_skeleton(flexing):
    _, robot, _, qs = flexing
    q = qs[1]
    fig, ax = plt.subplots()
    rd.draw_robot_side(ax, robot, q, dx=0.3)
    ends = np.array([xy for ln in ax.get_lines() for xy in np.asarray(ln.get_xydata())])
    plt.close(fig)
    d = robot.model.createData()
    pin.forwardKinematics(robot.model, d, q)
    for name in ("rk", "lk", "re", "le", "rwp", "hp"):  # knees, elbows, wrists, head
        p = d.oMi[robot.model.getJointId(name)].translation
        assert np.min(np.linalg.norm(ends - [p[0] + 0.3, p[2]], axis=1)) < 1e-12, name
    for h in rd.HANDS:
        p = robot.contact_points(q, h)[0]
        assert np.min(np.linalg.norm(ends - [p[0] + 0.3, p[2]], axis=1)) < 1e-12


def test_table_around_the_hands(flexing):
    sc, robot, _, qs = flexing
    hands = np.vstack([robot.contact_points(qs[1], h) for h in rd.HANDS])
    tb = rd.Table.around_hands(hands)
    assert abs(tb.height - sc.postures["lean_in"].params["height"]) < 1e-9
    assert np.all((hands[:, 0] > tb.x[0]) & (hands[:, 0] < tb.x[1]))
    assert np.all((hands[:, 1] > tb.y[0]) & (hands[:, 1] < tb.y[1]))
    with pytest.raises(InputError):
        rd.Table.around_hands(np.zeros((2, 2)))


@pytest.mark.slow
def test_snapshots_figure_on_the_interpolated_flexing(flexing, tmp_path):
    sc, robot, tk, qs = flexing
    t = np.linspace(0.0, sc.duration, 5)
    Q = rd.key_posture_interpolation(tk, qs, t)
    tb = rd.Table.around_hands(np.vstack([robot.contact_points(qs[1], h) for h in rd.HANDS]))
    out = tmp_path / "snap.png"
    info = rd.snapshots_figure(robot, t, Q, out, table=tb, phase_labels=["feet"] * 5,
                               title="flexing-hrp2", label="kinematic interpolation, NOT "
                               "an optimised motion")
    assert info["n_snapshots"] == 5
    img = mpimg.imread(out)
    assert img.shape[0] > 500 and img.shape[1] > 1000
    assert np.std(img[..., :3]) > 0.05  # something is drawn
    # the interpolation is not a motion: between the keys the soles leave the floor
    # plane by millimetres (measured and reported, not hidden)
    assert 1e-4 < -info["min_sole_z_m"] < 0.02
    with pytest.raises(InputError, match="Q"):
        rd.snapshots_figure(robot, t, Q[:, :-1], out, title="x", label="y")
    with pytest.raises(InputError, match="planar"):
        rd.snapshots_figure(models.load("hrp2_2d"), t[:1], models.load("hrp2_2d").q0[None],
                            out, title="x", label="y")
