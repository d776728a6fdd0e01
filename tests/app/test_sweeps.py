"""repro.results.sweeps: grid, per-case seeds, parallel runs equal serial runs, resume, failures
reported, Dask (LocalCluster) equal to local."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from repro.errors import InputError
from repro.results import sweeps

CALLS: list[dict] = []


def square(p: dict, seed: int) -> dict:
    """Module-level case function: y = x², a seeded draw, a failure for x = 3."""
    CALLS.append(dict(p))
    if p["x"] == 3:
        raise ValueError("x = 3 is refused")
    try:
        from distributed import get_worker
        get_worker()
        in_dask = True
    except (ImportError, ValueError):
        in_dask = False
    return {"y": p["x"] ** 2 * p["scale"], "draw": float(np.random.default_rng(seed).random()),
            "in_dask": in_dask}


def _sweep(tmp_path, xs, scale=1.0):
    return sweeps.Sweep("sq", sweeps.grid(x=xs, scale=[scale]), square, tmp_path / "sq.csv",
                        seed=11, title="squares", note="y = x^2")


def test_grid_is_the_cartesian_product():
    g = sweeps.grid(a=[1, 2], b=["u", "v", "w"])
    assert len(g) == 6 and {"a": 2, "b": "w"} in g
    with pytest.raises(InputError):
        sweeps.grid(a=[])


def test_case_seed_depends_on_parameters_not_on_order():
    a = sweeps.case_seed(5, {"x": 1, "y": "u"})
    assert a == sweeps.case_seed(5, {"y": "u", "x": 1})
    assert a != sweeps.case_seed(6, {"x": 1, "y": "u"})
    assert a != sweeps.case_seed(5, {"x": 2, "y": "u"})
    assert sweeps.case_seed(5, {"x": 1}) != sweeps.case_seed(5, {"x": 1.0 + 1e-12})


def test_serial_run_records_values_seeds_and_failures(tmp_path):
    CALLS.clear()
    df = sweeps.run_sweep(_sweep(tmp_path, [1, 2, 3, 4]), jobs=1)
    assert len(df) == 4 and len(CALLS) == 4
    ok = df[df.status == "ok"].set_index("x")
    assert ok.loc[4, "y"] == 16.0 and ok.loc[2, "y"] == 4.0
    bad = df[df.x == 3].iloc[0]
    assert bad.status == "error: ValueError: x = 3 is refused"
    for _, r in df.iterrows():
        assert r.seed == sweeps.case_seed(11, {"x": int(r.x), "scale": 1.0})
    expect = np.random.default_rng(int(ok.loc[2, "seed"])).random()
    assert ok.loc[2, "draw"] == pytest.approx(expect, rel=1e-5)   # CSV keeps 6 digits
    md = (tmp_path / "sq.md").read_text()
    assert "# squares" in md and "Same for every case: scale = 1.0" in md


def test_resume_runs_only_new_and_failed_cases(tmp_path):
    CALLS.clear()
    sweeps.run_sweep(_sweep(tmp_path, [1, 2, 3]), jobs=1)
    assert [c["x"] for c in CALLS] == [1, 2, 3]
    CALLS.clear()
    df = sweeps.run_sweep(_sweep(tmp_path, [1, 2, 3, 5]), jobs=1)
    assert sorted(c["x"] for c in CALLS) == [3, 5]          # 3 failed before: retried
    assert len(df) == 4 and list(df.x) == [1, 2, 3, 5]      # grid order kept
    CALLS.clear()
    sweeps.run_sweep(_sweep(tmp_path, [1, 2, 3, 5]), jobs=1, retry_failed=False)
    assert CALLS == []
    # a different parameter value is a different case
    CALLS.clear()
    sweeps.run_sweep(_sweep(tmp_path, [1], scale=2.0), jobs=1)
    assert len(CALLS) == 1


def test_interrupted_sweep_resumes_from_the_partial_file(tmp_path):
    sw = _sweep(tmp_path, [1, 2, 4, 5])
    full = sweeps.run_sweep(sw, jobs=1)
    part = pd.read_csv(sw.results).iloc[:2]          # as if killed after two cases
    part.to_csv(sw.results, index=False)
    CALLS.clear()
    again = sweeps.run_sweep(sw, jobs=1)
    assert sorted(c["x"] for c in CALLS) == [4, 5]
    pd.testing.assert_series_equal(again.y, full.y)


def test_process_pool_equals_serial(tmp_path):
    a = sweeps.run_sweep(_sweep(tmp_path / "a", [1, 2, 3, 4, 6]), jobs=1)
    b = sweeps.run_sweep(_sweep(tmp_path / "b", [1, 2, 3, 4, 6]), jobs=2)
    cols = ["x", "seed", "status", "y", "draw"]
    pd.testing.assert_frame_equal(a[cols], b[cols])


def test_dask_local_cluster_equals_serial(tmp_path):
    distributed = pytest.importorskip("distributed")
    a = sweeps.run_sweep(_sweep(tmp_path / "a", [1, 2, 3, 7]), jobs=1)
    with distributed.LocalCluster(n_workers=1, processes=False, dashboard_address=None) as cl, \
            distributed.Client(cl) as client:
        b = sweeps.run_sweep(_sweep(tmp_path / "b", [1, 2, 3, 7]), dask=client)
        # and by address, as --dask ADDRESS does (through $REPRO_DASK, as
        # experiments/ablations.py passes it to every ablation's sweep)
        mp = pytest.MonkeyPatch()
        mp.setenv("REPRO_DASK", cl.scheduler_address)
        try:
            c = sweeps.run_sweep(_sweep(tmp_path / "c", [1, 2, 3, 7]))
        finally:
            mp.undo()
    cols = ["x", "seed", "status", "y", "draw"]
    pd.testing.assert_frame_equal(a[cols], b[cols])
    pd.testing.assert_frame_equal(a[cols], c[cols])
    ok = a.status == "ok"
    assert not a.in_dask[ok].any() and b.in_dask[ok].all() and c.in_dask[ok].all()


def test_bad_sweeps_are_refused(tmp_path):
    with pytest.raises(InputError, match="duplicate"):
        sweeps.Sweep("d", [{"x": 1}, {"x": 1}], square, tmp_path / "d.csv")
    with pytest.raises(InputError, match="reserved"):
        sweeps.Sweep("d", [{"seed": 1}], square, tmp_path / "d.csv")
    with pytest.raises(InputError, match="JSON scalar"):
        sweeps.Sweep("d", [{"x": [1, 2]}], square, tmp_path / "d.csv")
    (tmp_path / "other.csv").write_text("a,b\n1,2\n")
    with pytest.raises(InputError, match="case_key"):
        sweeps.run_sweep(sweeps.Sweep("o", [{"x": 1}], square, tmp_path / "other.csv"))


def test_environment_sets_jobs(tmp_path, monkeypatch):
    monkeypatch.setenv("REPRO_JOBS", "2")
    df = sweeps.run_sweep(_sweep(tmp_path, [1, 2]))
    assert list(df.y) == [1.0, 4.0]
