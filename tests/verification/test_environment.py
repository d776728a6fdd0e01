"""The robot-environment family (the hook of issue 18): absent without obstacles; with
planes and spheres in the file, dense distances equal the robot model's own sphere
centres (``RobotModel.sphere_centers``) and the certificate decides.  Motion: the
committed quick 3D flexing solve."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from repro import models, trajectory
from repro.verification import verify

ROOT = Path(__file__).resolve().parents[2]
FLEX3D = ROOT / "paper_results" / "flexing" / "hrp2_taylor"
UPPER = ["chest", "head", "rsy_link", "re_link", "rwp_link", "lsy_link", "le_link", "lwp_link"]


@pytest.fixture(scope="module")
def motion():
    return trajectory.load(FLEX3D), models.load("hrp2")


def test_no_environment_no_family(motion):
    tr, _ = motion
    res = verify.verify(tr, certificate=False, socp_every=1000)
    assert "environment" not in res.families


def test_planes_and_spheres_dense_and_certified(motion):
    tr, robot = motion
    tr = trajectory.Trajectory(**{**tr.__dict__})
    tr.environment = [
        {"kind": "plane", "name": "floor", "point": [0.0, 0.0, 0.0], "normal": [0.0, 0.0, 1.0],
         "frames": UPPER},
        {"kind": "sphere", "name": "ball", "center": [0.3, 0.0, 1.0], "radius": 0.05,
         "frames": ["chest", "head"]}]
    res = verify.verify(tr, families=["environment"], socp_every=1000)
    f = res.families["environment"]
    s = res.samples
    # independent: the robot model's sphere centres (Pinocchio frame placements)
    for i in range(0, len(s.t), 400):
        cs = {(fr, k): (c, r) for k, (fr, c, r) in enumerate(robot.sphere_centers(s.q[i]))}
        ref = []
        for fr in UPPER:
            ks = [k for (g, k) in cs if g == fr]
            ref += [cs[(fr, k)][0][2] - cs[(fr, k)][1] for k in ks]
        for fr in ("chest", "head"):
            ks = [k for (g, k) in cs if g == fr]
            ref += [np.linalg.norm(cs[(fr, k)][0] - [0.3, 0.0, 1.0]) - cs[(fr, k)][1] - 0.05
                    for k in ks]
        np.testing.assert_allclose(s.environment[i], ref, atol=1e-12)
    dmin = float(s.environment.min())
    assert f.dense_max == pytest.approx(-dmin)
    if dmin > 0:
        assert f.passed and f.certificate.status == "proved"
        assert 0 <= f.certificate.margin <= dmin + 1e-6
    else:
        assert not f.passed and f.certificate.status == "violated"


def test_a_penetrated_obstacle_fails_with_a_proved_violation(motion):
    tr, _ = motion
    tr = trajectory.Trajectory(**{**tr.__dict__})
    tr.environment = [{"kind": "plane", "name": "floor", "point": [0.0, 0.0, 0.0],
                       "normal": [0.0, 0.0, 1.0], "frames": ["rar_link", "lar_link"]}]
    res = verify.verify(tr, families=["environment"], socp_every=1000)
    f = res.families["environment"]
    assert res.verdict == "fail: environment" and f.certificate.status == "violated"
    assert f.certificate.worst_value == pytest.approx(f.dense_max, rel=1e-3)
    assert "floor~" in f.certificate.where
