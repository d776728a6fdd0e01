"""Quick runs of the taylor-vs-grid experiment and the bench-bounds benchmark."""

from __future__ import annotations

import json

import numpy as np
import pandas as pd
import pytest

import repro.studies as studies

pytestmark = pytest.mark.slow  # every test here runs an experiment's quick run


@pytest.fixture(scope="module")
def tvg(tmp_path_factory):
    out = tmp_path_factory.mktemp("tvg")
    summary = studies.run("taylor-vs-grid", out=out, quick=True, show_progress=False)
    return out, summary


def test_taylor_vs_grid_outputs_and_numbers(tvg):
    out, summary = tvg
    res = out / "paper_results" / "taylor_vs_grid_quick"
    for name in ("results.csv", "results.md", "missrate.csv", "convergence.csv", "findings.md",
                 "run.json"):
        assert (res / name).exists(), name
    for fig in ("interval", "pareto", "missrate", "convergence"):
        assert (out / "figures" / f"taylor_vs_grid_{fig}_quick.png").stat().st_size > 10_000
    df = pd.read_csv(res / "results.csv")
    # the grid reports actual values: it never over-estimates
    assert df[df["method"] == "grid"]["over_rel"].max() <= 1e-12
    # exactness of the paper's method on a polynomial of degree <= order
    poly = df[(df["function"] == "polynomial") & (df["method"] == "taylor") & (df["order"] >= 6)]
    assert len(poly) and poly["under_rel"].max() <= 1e-12
    # ... and its failure at low order on one interval (non-rigorous bound)
    low = df[(df["method"] == "taylor") & (df["order"] == 1) & (df["intervals"] == 1)]
    assert low["under_rel"].max() > 0.3
    # finer grids catch more of the peak
    g = df[(df["method"] == "grid") & (df["function"] == "sines")].sort_values("n_samples")
    assert g["under_rel"].iloc[-1] < 1e-4 < g["under_rel"].iloc[0]
    assert summary["n_sweep_rows"] == len(df)
    run = json.loads((res / "run.json").read_text())
    assert run["config"]["quick"] is True


def test_taylor_vs_grid_convergence_slopes(tvg):
    out, _ = tvg
    sl = pd.read_csv(out / "paper_results" / "taylor_vs_grid_quick" / "convergence.csv")
    sl = sl[sl["points_used"] >= 3]                 # slopes above the rounding floor
    be = sl[sl["quantity"] == "bernstein_excess"]
    assert len(be) >= 5 and np.all(np.abs(be["measured_slope"] - 2.0) < 0.3)
    for q in ("taylor_truncation", "chebyshev_interpolation"):
        s = sl[sl["quantity"] == q]
        assert len(s) >= 5 and np.all(np.abs(s["measured_slope"] - s["expected_slope"]) < 0.35)
    # rigorous remainder ~ h^(n+1) on the smooth sum of sines (on the Runge function the wide
    # intervals are pre-asymptotic: interval overestimation shrinks faster than h^(n+1))
    tm = sl[(sl["quantity"] == "taylor_model_remainder") & (sl["function"] == "sines")]
    if len(tm):
        assert np.all(np.abs(tm["measured_slope"] - tm["expected_slope"]) < 0.8)


def test_taylor_vs_grid_miss_rate(tvg):
    out, _ = tvg
    m = pd.read_csv(out / "paper_results" / "taylor_vs_grid_quick" / "missrate.csv")
    assert set(m["function"]) == {"arm2", "arm3"} and (m["n_traj"] == 50).all()
    assert m["miss_rate"].between(0, 1).all()
    grid = m[m["method"] == "grid"]
    assert grid["miss_rate"].max() > 0.0            # the grid misses peaks between samples
    tm = m[m["method"] == "taylor_model"]
    if len(tm):
        assert tm["miss_rate"].max() == 0.0          # rigorous: never declares a violation feasible


def test_bench_bounds_quick(tmp_path):
    summary = studies.run("bench-bounds", out=tmp_path, quick=True, show_progress=False)
    res = tmp_path / "paper_results" / "bench_bounds_quick"
    mt = pd.read_csv(res / "matched.csv")
    assert set(mt["method"]) == {"taylor", "chebyshev"} and set(mt["match"]) == {"under", "total"}
    assert (mt["time_ratio_grid_over_method"] > 0).all()
    assert np.isfinite(mt["eval_ratio_grid_over_method"]).all()
    r = pd.read_csv(res / "results.csv")
    g = r[(r["method"] == "grid") & (r["function"] == "arm2")].sort_values("n_samples")
    assert g["worst_under_rel"].iloc[-1] < g["worst_under_rel"].iloc[0]
    assert any(k.endswith("_grid_N") for k in summary)
    if summary.get("taylor_model_measured"):
        assert summary["tm_over_tb_one_interval_median"] > 1.0
