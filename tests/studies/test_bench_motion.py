"""bench-motion (issue 20), quick: one 2D case on the core and on the pre-core baseline
revision extracted from the repository's history, in the same run."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from repro import studies
from repro.studies import bench_motion

pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def quick_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("bench_motion")
    summary = studies.run("bench-motion", out=out, quick=True, show_progress=False)
    return out / "paper_results" / "bench_motion_quick", summary


def test_core_row_matches_an_independent_build(quick_run):
    d, _ = quick_run
    df = pd.read_csv(d / "results.csv")
    core = df[df["implementation"] == "core"].iloc[0]
    assert core["success"] and core["iterations"] > 0 and core["ipopt_runs"] >= 1
    # the row counts against a transcription built here from the same scenario
    from repro.motion import problem, scenario
    from repro.motion.transcription import Transcription

    sc = scenario.shipped("2d-flexing", quick=True)
    tr = Transcription(problem.build(sc))
    assert core["rows_total"] == tr.summary()["rows"].sum()
    assert 0 < core["rows_imposed"] <= core["rows_total"]
    # per-iteration split: the two parts add up to at most the wall time per iteration
    assert core["function_per_iter_ms"] > 0 and core["linear_algebra_per_iter_ms"] >= 0
    assert (core["function_per_iter_ms"] + core["linear_algebra_per_iter_ms"]
            <= 1.05 * core["per_iter_ms"] + 1.0)


def test_split_components_add_up(quick_run):
    d, _ = quick_run
    sp = pd.read_csv(d / "split.csv")
    comp = sp.set_index("component")
    total = comp.loc["total evaluate()", "values_jacobian_ms"]
    parts = comp.drop(index=["total evaluate()", "constraint curvature (Hessian callback)"],
                      errors="ignore")
    parts = parts[~parts.index.str.startswith("rows: ")]
    assert "torque polynomials" in parts.index
    assert np.all(parts["values_jacobian_ms"] >= 0)
    # the Jacobian evaluation of every evaluator costs at least its values (medians)
    ev = parts.drop(index=[i for i in parts.index if i.startswith("assembly")])
    assert np.all(ev["values_jacobian_ms"] >= 0.5 * ev["values_ms"])
    assert total > 0


def test_baseline_ran_in_the_same_run_and_the_ratio_is_theirs(quick_run):
    d, summary = quick_run
    df = pd.read_csv(d / "results.csv")
    base = df[df["implementation"].str.startswith("baseline")]
    assert len(base) == 1
    b = base.iloc[0]
    if b["baseline_source"] != "same run":
        pytest.skip(f"baseline unavailable: {b['baseline_source']}")
    assert b["iterations"] > 0 and np.isfinite(b["wall_s"])
    rt = pd.read_csv(d / "ratios.csv").iloc[0]
    core = df[df["implementation"] == "core"].iloc[0]
    # the tables keep 6 significant digits
    assert rt["speedup_wall"] == pytest.approx(b["wall_s"] / core["wall_s"], rel=1e-5)
    assert rt["aim_met"] in ("yes", "no")
    assert summary["cases"]["2d-flexing quick"]["aim_s"] == bench_motion.AIM_2D_S


def test_a_missing_baseline_revision_is_reported_not_raised(tmp_path):
    (tmp_path / "repo").mkdir()
    why = bench_motion.extract_baseline(tmp_path / "repo", tmp_path, "0" * 40)
    assert why is not None and "not in this clone" in why
