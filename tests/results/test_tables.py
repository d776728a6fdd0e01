"""Tables: the CSV keeps every column, the markdown twin shows a short view (issue 21 item 4)."""

from __future__ import annotations

import pandas as pd
import pytest

from repro.errors import InputError
from repro.results import tables


def _wide() -> pd.DataFrame:
    cols = {"scenario": ["2d-flexing"] * 2, "constraint_method": ["taylor", "grid"],
            "parameters": ["order=4", "samples=13"], "status": ["Solve_Succeeded"] * 2,
            "certificate": ["proved", "violated"], "viol_torque_Nm": [0.0, 0.31],
            "solve_time_s": [14.3, 9.1], "iterations": [77, 60], "cost": [12517.8, 12400.0]}
    cols.update({f"extra_{i}": [i, i] for i in range(20)})
    return pd.DataFrame(cols)


def test_wide_table_gets_a_short_markdown_view_and_the_full_csv(tmp_path):
    df = _wide()
    p = tables.write_table(df, tmp_path / "results.csv", title="t")
    assert list(pd.read_csv(p).columns) == list(df.columns)            # CSV: everything
    md = p.with_suffix(".md").read_text()
    header = next(ln for ln in md.splitlines() if ln.startswith("| "))
    assert header == ("| scenario | constraint_method | parameters | status | certificate | "
                      "viol_torque_Nm | solve_time_s | iterations | cost |")
    assert "Short view: 9 of 29 columns" in md and "[`results.csv`](results.csv)" in md
    assert "`extra_0`" in md


def test_study_chooses_its_columns_and_narrow_tables_stay_whole(tmp_path):
    df = _wide()
    p = tables.write_table(df, tmp_path / "r.csv", summary_columns=["constraint_method",
                                                                    "cost", "not_there"])
    md = p.with_suffix(".md").read_text()
    assert "| constraint_method | cost |" in md
    narrow = df[["scenario", "cost"]]
    md2 = tables.write_table(narrow, tmp_path / "n.csv").with_suffix(".md").read_text()
    assert "| scenario | cost |" in md2 and "Short view" not in md2
    with pytest.raises(InputError, match="none is a column"):
        tables.write_table(df, tmp_path / "x.csv", summary_columns=["nope"])


def _wide_case(params, seed):
    return {"ipopt_status": "Solve_Succeeded", "iterations": 10 * params["order"],
            "cost": 1.5 * params["order"], **{f"extra_{i}": i for i in range(15)}}


def test_wide_sweep_markdown_keeps_parameters_status_and_outcome(tmp_path):
    from repro.results import sweeps

    sw = sweeps.Sweep("w", sweeps.grid(order=[2, 4], expansion=["start"]), _wide_case,
                      tmp_path / "w.csv")
    df = sweeps.run_sweep(sw)
    assert len(df.columns) > tables.MAX_COLUMNS
    md = (tmp_path / "w.md").read_text()
    assert "| order | status | ipopt_status | iterations | cost |" in md
    assert "Same for every case: expansion = start." in md
    assert "Every column is in [`w.csv`](w.csv)" in md and "`extra_14`" in md
