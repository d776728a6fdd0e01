"""Quick runs of bench-contact and contact-forces, asserting measured numbers."""

import json

import numpy as np
import pandas as pd
import pytest

from repro import studies

pytestmark = pytest.mark.slow  # every test here runs an experiment's quick run


def test_bench_contact_quick(tmp_path):
    s = studies.run("bench-contact", out=tmp_path, quick=True, show_progress=False)
    d = tmp_path / "paper_results" / "bench_contact_quick"
    for f in ("results", "coverage", "rates", "continuous"):
        assert (d / f"{f}.csv").exists() and (d / f"{f}.md").exists()
    assert (d / "REPORT.md").read_text().startswith("# bench-contact report")
    run = json.loads((d / "run.json").read_text())
    assert run["extra"]["problems"] == s["problems"] > 20
    summ = pd.read_csv(d / "results.csv").set_index("method")
    # exact-cone methods and inner pyramids succeed on every feasible problem and sit on
    # the SOCP optimum to solver tolerance; the closed form does not always satisfy Eq. 8
    assert summ.loc["socp/clarabel-native", "success_rate"] == 1.0
    for m in ("qp/quadprog/inner4", "qp/daqp/inner8", "qp/proxqp/inner4"):
        assert summ.loc[m, "success_rate"] == 1.0
        assert summ.loc[m, "max_cone_violation_N"] < 1e-6
    assert summ.loc["closed_form", "success_rate"] < 1.0
    assert summ.loc["closed_form", "max_cone_violation_N"] > 1.0
    assert summ.loc["closed_form", "max_ne_residual_rel"] < 1e-12
    assert summ.loc["qp_2d/quadprog", "success_rate"] == 1.0
    # outer pyramids admit sliding forces somewhere
    assert summ.loc["qp/quadprog/outer4", "max_cone_violation_N"] > 1e-3
    res = pd.read_csv(d / "rows.csv")
    qp = res[(res.method == "qp/quadprog/inner4") & res.found]
    assert np.all(qp.ne_residual < 1e-9)
    # the SOCP reference is its own distance 0
    assert res[res.method == "socp/clarabel-native"].dist_to_socp.max() == 0
    cov = pd.read_csv(d / "coverage.csv")
    dbl = cov[cov.stance == "double"].iloc[0]
    assert 0.05 < dbl.unilateral_fraction < 0.6     # closed form uses a fraction only
    assert abs(dbl.feasible_area_m2 - dbl.feet_polygon_area_m2) < 0.2 * dbl.feet_polygon_area_m2
    cont = pd.read_csv(d / "continuous.csv")
    sound = cont[~cont.certificate.str.startswith("UNSOUND")]
    assert sound.false_certificates.sum() == 0 and sound.certified.sum() > 0
    assert cont[cont.certificate.str.startswith("UNSOUND")].false_certificates.sum() > 0
    rates = pd.read_csv(d / "rates.csv")
    assert rates.solves_per_s.iloc[0] > rates.solves_per_s.iloc[2]  # faster than naive numpy
    assert s["batched_closed_form_solves_per_s"] > 1e5


def test_contact_forces_quick(tmp_path):
    s = studies.run("contact-forces", out=tmp_path, quick=True, show_progress=False)
    d = tmp_path / "paper_results" / "contact_forces_quick"
    for f in ("results", "summary", "violations", "weights"):
        assert (d / f"{f}.csv").exists()
    for f in ("motion", "violations", "weights"):
        assert (tmp_path / "figures" / f"contact_forces_{f}_quick.png").exists()
    summ = pd.read_csv(d / "summary.csv").set_index("method")
    assert summ.loc["socp", "solved"] == s["motion_samples"]
    assert summ.loc["socp", "max_cone_violation_N"] < 1e-6
    assert summ.loc["qp_inner4", "max_cone_violation_N"] < 1e-6
    # with μ = 0.3 the closed form lets the hands slide while leaning
    assert summ.loc["closed_form", "max_cone_violation_N"] > 1.0
    w = pd.read_csv(d / "weights.csv")
    cf = w[(w.method == "closed_form") & (w.alpha == 1.0)].sort_values("beta_hands")
    share = cf.hands_vertical_share.to_numpy()
    assert np.all(np.diff(share) < 0)            # heavier hand weight -> hands carry less
    assert s["testset_problems"] > 20
