"""The ``[[environment]]`` tables of a scenario and contact surfaces named by an
obstacle's face (repro.motion.scenario): validated, named errors, normals from the
geometry."""

from __future__ import annotations

import copy
import tomllib

import numpy as np
import pytest

from repro.dynamics import obstacles as obs
from repro.errors import ScenarioError
from repro.motion import scenario as sc


def _raw(name="flexing-hrp2.toml"):
    with open(sc.scenario_dir() / name, "rb") as f:
        return tomllib.load(f)


TABLE = {"name": "table", "kind": "box", "center": [0.75, 0.0, 0.30],
         "size": [0.60, 1.20, 0.60], "rpy": [0.0, 0.0, 0.0], "margin": 0.01}


def test_environment_is_validated_and_round_trips():
    raw = _raw()
    raw["environment"] = [copy.deepcopy(TABLE),
                          {"name": "wall", "kind": "plane", "point": [1.5, 0, 0],
                           "normal": [-2.0, 0, 0], "frames": ["chest", "head"]},
                          {"name": "ball", "kind": "sphere", "center": [0.2, 0.5, 1.0],
                           "radius": 0.1}]
    s = sc.from_dict(raw)
    box, wall, ball = s.environment
    assert isinstance(box, obs.Box) and box.frames is None and box.margin == 0.01
    assert np.allclose(box.faces()[4].offset, 0.60)  # the +z face: the top at 0.60 m
    assert wall.normal == (-1.0, 0.0, 0.0) and wall.frames == ("chest", "head")
    assert ball.radius == 0.1
    back = sc.from_dict(s.to_dict())
    assert back.environment == s.environment


def test_contact_surface_from_the_geometry():
    raw = _raw()
    raw["environment"] = [copy.deepcopy(TABLE)]
    for h in ("r_hand", "l_hand"):
        del raw["contacts"][h]["normal"]
        raw["contacts"][h]["surface"] = "table.top"
    s = sc.from_dict(raw)
    assert s.contacts["r_hand"].normal == (0.0, 0.0, 1.0)
    assert s.contacts["r_hand"].surface == "table.top"
    assert sc.from_dict(s.to_dict()).contacts == s.contacts
    # a rotated table: the normal is its rotated z axis
    raw["environment"][0]["rpy"] = [0.1, 0.0, 0.0]
    n = sc.from_dict(raw).contacts["l_hand"].normal
    assert np.allclose(n, obs.rotation_rpy([0.1, 0, 0])[:, 2], atol=1e-15)


def test_planar_environment_and_points_on_the_face():
    raw = _raw("2d-flexing.toml")
    raw["environment"] = [{"name": "table", "kind": "box", "center": [0.6, 0.3],
                           "size": [0.4, 0.6], "margin": 0.0}]
    raw["contacts"]["hands"] = {"frame": "hand", "points": [[0.5, 0.6]],
                                "surface": "table.top"}
    s = sc.from_dict(raw)
    assert s.contacts["hands"].normal == (0.0, 1.0)
    assert s.environment[0].size[1] == obs.PLANAR_WIDTH
    raw["contacts"]["hands"]["points"] = [[0.5, 0.61]]
    with pytest.raises(ScenarioError, match=r"contacts.hands.points\[0\]: 0.01 m off"):
        sc.from_dict(raw)
    raw["contacts"]["hands"]["points"] = [[0.9, 0.6]]  # on the plane, beyond the edge
    with pytest.raises(ScenarioError, match="off the surface"):
        sc.from_dict(raw)


@pytest.mark.parametrize("change, match", [
    ({"kind": "cone"}, r"environment.table.kind: must be one of plane, sphere, box"),
    ({"size": [0.6, 1.2]}, r"environment.table.size: expected a list of 3 numbers"),
    ({"size": [0.6, -1.2, 0.6]}, r"environment.table.size"),
    ({"center": None}, r"environment.table.center: required for a box"),
    ({"radius": 0.2}, r"environment.table.radius: unknown field of a box"),
    ({"pitch": 0.2}, r"environment.table.pitch: unknown field of a box"),
    ({"margin": -0.1}, r"environment.table.margin"),
    ({"frames": ["nope"]}, r"environment.table.frames: 'nope' has no collision spheres on "
                           r"hrp2; available: waist"),
    ({"frames": []}, r"environment.table.frames: expected a non-empty list"),
    ({"name": "a.b"}, r"environment\[0\].name"),
    ({"rpy": [0, 0, "x"]}, r"environment.table.rpy"),
])
def test_bad_environment_is_named(change, match):
    raw = _raw()
    t = copy.deepcopy(TABLE)
    for k, v in change.items():
        if v is None:
            del t[k]
        else:
            t[k] = v
    raw["environment"] = [t]
    with pytest.raises(ScenarioError, match=match):
        sc.from_dict(raw)


def test_bad_surfaces_are_named():
    raw = _raw()
    raw["environment"] = [copy.deepcopy(TABLE), copy.deepcopy(TABLE)]
    with pytest.raises(ScenarioError, match="duplicate obstacle name 'table'"):
        sc.from_dict(raw)
    raw["environment"] = {"name": "x"}
    with pytest.raises(ScenarioError, match=r"environment: expected an array of tables"):
        sc.from_dict(raw)
    raw["environment"] = [copy.deepcopy(TABLE)]
    raw["contacts"]["r_hand"]["surface"] = "table.top"
    with pytest.raises(ScenarioError, match="either normal or surface"):
        sc.from_dict(raw)
    del raw["contacts"]["r_hand"]["normal"]
    raw["contacts"]["r_hand"]["surface"] = "table.side"
    with pytest.raises(ScenarioError, match=r"contacts.r_hand.surface: .*table.top"):
        sc.from_dict(raw)
    raw["contacts"]["r_hand"]["surface"] = "chair.top"
    with pytest.raises(ScenarioError, match="chair.top"):
        sc.from_dict(raw)
    raw["contacts"]["r_hand"]["surface"] = "table.top"
    raw["constraints"]["environment"] = "sometimes"
    with pytest.raises(ScenarioError, match="constraints.environment"):
        sc.from_dict(raw)
