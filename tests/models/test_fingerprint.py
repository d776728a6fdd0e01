"""repro.models.fingerprint: deterministic, and a change of any number of the model changes
the part it belongs to (and only what it changes)."""

from __future__ import annotations

import copy

import numpy as np
import pinocchio as pin
import pytest

from repro import models
from repro.errors import InputError
from repro.models.fingerprint import PARTS, differences, fingerprint


@pytest.fixture(scope="module")
def robot():
    return models.load("hrp2_2d")


def test_deterministic_and_distinct_per_robot(robot):
    a, b = fingerprint(robot), fingerprint(robot)
    assert a == b and set(a["parts"]) == set(PARTS) and len(a["sha256"]) == 64
    assert fingerprint(models.load("hrp2"))["sha256"] != a["sha256"]
    assert differences(a, b) == [] and differences(None, a) == []


def _clone(robot):
    r = copy.copy(robot)
    r.model = pin.Model(robot.model)
    return r


def test_a_limit_changes_the_limits_part_only(robot):
    r = _clone(robot)
    tl = np.array(robot.torque_limit)
    tl[0] *= 1.0 + 1e-12
    r.torque_limit = tl
    assert differences(fingerprint(robot), fingerprint(r)) == ["limits"]


def test_an_inertia_changes_the_inertias_part(robot):
    r = _clone(robot)
    Y = r.model.inertias[3]
    r.model.inertias[3] = pin.Inertia(Y.mass * 1.01, Y.lever, Y.inertia)
    assert differences(fingerprint(robot), fingerprint(r)) == ["inertias"]


def test_a_contact_point_and_a_joint_placement(robot):
    r = _clone(robot)
    from dataclasses import replace

    cf = replace(robot.contact_frames["hand"],
                 points=np.asarray(robot.contact_frames["hand"].points) + 1e-3)
    r.contact_frames = {**robot.contact_frames, "hand": cf}
    assert differences(fingerprint(robot), fingerprint(r)) == ["contacts"]
    r2 = _clone(robot)
    M = r2.model.jointPlacements[4]
    r2.model.jointPlacements[4] = pin.SE3(M.rotation, M.translation + np.array([0, 0, 1e-3]))
    assert "kinematics" in differences(fingerprint(robot), fingerprint(r2))


def test_source_texts_do_not_count_but_values_do(robot):
    r = _clone(robot)
    r.parameters = robot.parameters.copy()
    r.parameters.loc[0, "source"] = "a corrected citation"
    assert differences(fingerprint(robot), fingerprint(r)) == []
    r.parameters.loc[0, "value"] = float(r.parameters.loc[0, "value"]) + 1e-9
    assert differences(fingerprint(robot), fingerprint(r)) == ["parameters"]


def test_bad_inputs():
    with pytest.raises(InputError, match="not a robot model"):
        fingerprint(object())
    with pytest.raises(InputError, match="model.fingerprint"):
        differences({"parts": {}}, fingerprint(models.load("hrp2_2d")))
