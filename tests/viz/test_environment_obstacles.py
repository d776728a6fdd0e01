"""The file's obstacles drawn instead of the blocks derived from the contacts
(repro.viz.environment.from_trajectory with a trajectory ``environment`` list)."""

from __future__ import annotations

import copy
from pathlib import Path

import numpy as np
import pytest

from repro import trajectory
from repro.dynamics import obstacles as obs
from repro.viz import environment
from repro.viz.scene import Box, Sphere

HRP2 = Path(__file__).resolve().parents[2] / "paper_results/flexing/hrp2_taylor/trajectory.json"


def _with(env):
    tr = copy.copy(trajectory.load(HRP2))
    object.__setattr__(tr, "environment", env)
    return tr


def test_stated_obstacles_replace_the_derived_blocks():
    tr = _with(None)
    hands = np.array([c["targets"][0] for ph in tr.phases for c in ph["contacts"]
                      if "hand" in c["frame"]])
    top = float(hands[:, 2].mean())
    table = obs.Box("table", 0.0, None, (0.48, 0.0, top / 2), (0.6, 1.2, top))
    wall = obs.Plane("wall", 0.0, None, (-0.5, 0.0, 0.0), (1.0, 0.0, 0.0))
    ball = obs.Sphere("ball", 0.0, None, (0.2, 0.3, 1.2), 0.1)
    env = environment.from_trajectory(_with([o.to_dict() for o in (table, wall, ball)]))
    kinds = [type(e).__name__ for e in env]
    # the hands lie on the table's top face: no derived block; the floor is kept
    assert kinds == ["Floor", "Block", "Block", "Ball"]
    b = env[1]
    assert b.center == table.center and b.size == table.size and "file" in b.source
    slab = env[2]
    R = np.asarray(slab.rotation)
    face = np.asarray(slab.center) + 0.5 * slab.size[2] * R[:, 2]
    assert R[:, 2] == pytest.approx([1.0, 0.0, 0.0], abs=1e-12)
    assert face[0] == pytest.approx(-0.5, abs=1e-12)
    nodes = environment.environment_nodes(env, 3)
    assert [type(nd.shapes[0][0]) for nd in nodes[1:]] == [Box, Box, Sphere]
    assert np.allclose(nodes[3].shapes[0][1][:3, 3], ball.center)
    # without stated obstacles: the derived table, as before
    derived = environment.from_trajectory(tr)
    assert [type(e).__name__ for e in derived] == ["Floor", "Block"]
    # an obstacle off the hands: the derived block stays beside it
    far = obs.Box("crate", 0.0, None, (-1.0, 0.0, 0.2), (0.4, 0.4, 0.4))
    env2 = environment.from_trajectory(_with([far.to_dict()]))
    assert [e.name for e in env2 if isinstance(e, environment.Block)][0] == "crate"
    assert len([e for e in env2 if isinstance(e, environment.Block)]) == 2
