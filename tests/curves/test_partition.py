"""repro.curves.partition: the one span rule, interval location, merging with snapping."""

from __future__ import annotations

import numpy as np
import pytest

from repro.curves.partition import Partition
from repro.errors import InputError


def test_locate_is_the_right_interval_at_edges_and_the_last_at_the_end():
    p = Partition([0.0, 0.5, 1.0, 2.0])
    t = np.array([0.0, 0.25, 0.5, 0.999, 1.0, 2.0])
    assert p.locate(t).tolist() == [0, 0, 1, 1, 2, 2]
    # numpy's searchsorted is the reference of the rule
    ref = np.clip(np.searchsorted(p.edges, t, side="right") - 1, 0, 2)
    assert p.locate(t).tolist() == ref.tolist()


def test_locate_interval_contains_or_refuses():
    p = Partition([0.0, 0.5, 1.0])
    assert p.locate_interval([0.0, 0.5, 0.2], [0.5, 1.0, 0.3]).tolist() == [0, 1, 0]
    with pytest.raises(InputError, match="straddles the edges edge 0.5"):
        p.locate_interval([0.4], [0.6])
    with pytest.raises(InputError, match="ends before it starts"):
        p.locate_interval([0.4], [0.3])


def test_clip_tolerates_rounding_only():
    p = Partition([0.0, 3.0])
    assert p.clip([3.0 + 1e-15])[0] == 3.0
    with pytest.raises(InputError, match="outside"):
        p.clip([3.1])
    with pytest.raises(InputError, match="finite"):
        p.clip([np.nan])


def test_merge_keeps_the_first_sets_values_and_drops_near_duplicates():
    knots = np.linspace(0.0, 3.6, 19)   # 0.6000000000000001, 1.2000000000000002, ...
    switches = np.array([1.2, 2.4])    # as typed in a scenario
    edges = np.linspace(0.0, 3.6, 37)
    m = Partition.merge(knots, switches, edges)
    assert m.n_intervals == 36
    assert set(knots.tolist()) <= set(m.edges.tolist())   # the knots exactly
    assert 1.2 not in m.edges.tolist() and knots[6] in m.edges.tolist()
    assert m.refines(Partition(knots)) and m.refines(switches)


def test_refine_within_uniform():
    p = Partition.uniform(0.0, 1.0, 4)
    r = p.refine(3)
    assert r.n_intervals == 12 and r.refines(p)
    assert r.within(0.25, 0.75).n_intervals == 6
    with pytest.raises(InputError, match="not a union"):
        r.within(0.1, 0.5)


@pytest.mark.parametrize("edges, msg", [([0.0], "at least 2"), ([0.0, 0.0, 1.0], "strictly"),
                                        ([0.0, np.inf], "finite"), ("abc", "expected")])
def test_bad_edges_are_named(edges, msg):
    with pytest.raises(InputError, match=msg):
        Partition(edges, "edges")
