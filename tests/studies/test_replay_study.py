"""Quick run of the replay experiment (the whole path on two short 2D motions)."""

import json

import pandas as pd
import pytest

from repro import studies


@pytest.mark.slow
def test_replay_quick(tmp_path):
    s = studies.run("replay", out=tmp_path, quick=True)
    d = tmp_path / "paper_results" / "replay_quick"
    assert s["check_passed"] and s["check_max_rel_err"] < 1e-9
    df = pd.read_csv(d / "results.csv")
    assert len(df) == s["runs"] > 0
    assert set(df.executor) == {"ff_pd", "wbqp"}
    assert {"nominal", "delay_ms=5"} <= set(df.condition)
    assert df.sha256.str.len().eq(16).all()
    cert = df[(df.method == "taylor_model") & (df.condition == "nominal") &
              (df.executor == "wbqp")]
    assert cert.completed.all() and (cert.base_pos_max_m < 0.01).all()
    assert (d / "contacts.csv").exists() and (d / "check.csv").exists()
    text = (d / "results.md").read_text()
    assert "Item 4" in text and "2d-flexing/wbqp" in text
    rec = json.loads((d / "run.json").read_text())
    assert rec["config"]["motions"]
    for f in ("replay_tracking_quick", "replay_2d_methods_quick"):
        assert (tmp_path / "figures" / f"{f}.png").exists()
        assert (tmp_path / "figures" / f"{f}.pdf").exists()
