"""Quick runs of the ablation experiments into tmp_path, checked against independent numbers."""

from __future__ import annotations

import re

import numpy as np
import pandas as pd
import pytest

from repro import studies
from repro.studies import _ablations_common as ac


def _table(out, short):
    return pd.read_csv(out / "paper_results" / "ablations_quick" / f"{short}.csv")


@pytest.mark.slow
def test_ablation_bounds_quick(tmp_path):
    studies.run("ablation-bounds", out=tmp_path, quick=True, show_progress=False)
    df = _table(tmp_path, "bounds")
    assert (df.status == "ok").all()
    assert set(df.method) >= {"taylor", "chebyshev", "taylor_model"}
    assert set(df[df.method == "taylor"].expansion) == {"start", "mid"}
    tm = df[df.method == "taylor_model"]
    assert len(tm) and (tm.worst_under_rel == 0).all() and (tm.miss_rate == 0).all()
    assert (tm.worst_over_rel > 0).all()
    # the paper's bound is not rigorous: it misses on some configuration of the sweep
    assert df[df.method == "taylor"].worst_under_rel.max() > 1e-3
    # refining the intervals shrinks the conservativeness (order 4, expansion at the start)
    t4 = df[(df.method == "taylor") & (df.expansion == "start") & (df.order == 4)]
    over = t4.set_index("intervals").mean_over_rel
    assert over[16] < over[4] / 10
    assert (tmp_path / "figures" / "ablations_bounds_quick.png").exists()
    # the run record sits beside the table, named after it (no per-ablation directory)
    record = tmp_path / "paper_results" / "ablations_quick" / "bounds.run.json"
    assert studies.run_json_path("ablation-bounds", tmp_path, quick=True) == record
    assert '"experiment": "ablation-bounds"' in record.read_text()
    assert not (tmp_path / "paper_results" / "ablation_bounds_quick").exists()
    assert studies.run_json_path("models", tmp_path).relative_to(tmp_path).as_posix() == \
        "paper_results/models/run.json"
    # resuming does not recompute
    before = df.wall_time_s.to_numpy()
    studies.run("ablation-bounds", out=tmp_path, quick=True, show_progress=False)
    np.testing.assert_allclose(_table(tmp_path, "bounds").wall_time_s.to_numpy(), before)


def _violates_eq8(F, mu, weight):
    """Eq. 8 (corrected: ‖F_t‖ ≤ μ F_n, F_n ≥ 0) by numpy, independent of repro.contact.cones."""
    tol = 1e-6 * weight
    return bool(np.any(np.hypot(F[:, 0], F[:, 1]) - mu * F[:, 2] > tol)
                or np.any(-F[:, 2] > tol))


@pytest.mark.slow
def test_ablation_contact_qp_quick(tmp_path):
    from repro.contact import closed_form

    studies.run("ablation-contact-qp", out=tmp_path, quick=True, show_progress=False)
    df = _table(tmp_path, "contact_qp")
    assert (df.status == "ok").all()
    qp = df[df.family == "qp"]
    assert (qp[qp.inner].success_rate == 1.0).all()
    assert (qp[~qp.inner].success_rate < 1.0).all()     # outer pyramids admit sliding forces
    solvers = df[df.family != "closed_form"]
    assert (solvers.motion_solved == solvers.motion_samples).all()
    # closed-form success recomputed independently over the feasible 3D problems
    problems, _ = ac.contact_test_set(True, studies.get("ablation-contact-qp").DEFAULT_SEED)
    from repro.studies.ablation_contact_qp import _references
    ref = _references(True, studies.get("ablation-contact-qp").DEFAULT_SEED)
    feas = [p for p in problems if not p.planar and ref[p.name] is not None]
    ok = [not _violates_eq8(closed_form(p.contacts, p.wrench), p.mu, p.weight) for p in feas]
    cf = df[df.family == "closed_form"].iloc[0]
    assert cf.success_rate == pytest.approx(np.mean(ok))
    assert cf.success_rate < 1.0


@pytest.mark.slow
def test_ablation_contact_weights_quick(tmp_path):
    from repro.contact import closed_form, closed_form_2d
    from repro.studies.ablation_contact_weights import _base

    mod = studies.get("ablation-contact-weights")
    studies.run(mod.NAME, out=tmp_path, quick=True, show_progress=False)
    df = _table(tmp_path, "contact_weights")
    assert (df.status == "ok").all() and len(df) == 8
    # a wider cone (larger μ) never makes the same forces violate more
    piv = df.pivot_table(index=["beta_hands", "alpha"], columns="mu",
                         values="fraction_violating_eq8")
    assert (piv[0.8] <= piv[0.3]).all() and (piv[0.8] < piv[0.3]).any()
    # one case recomputed independently
    row = df[(df.mu == 0.3) & (df.beta_hands == 4.0) & (df.alpha == 0.5)].iloc[0]
    viol = []
    for p in _base(True, mod.DEFAULT_SEED):
        cs = ac.with_weights(p, 0.3, 4.0, 0.5)
        if p.planar:
            F = closed_form_2d(cs, p.wrench)
            F3 = np.column_stack([F[:, 0], np.zeros(len(F)), F[:, 1]])
            viol.append(_violates_eq8(F3, 0.3, p.weight))
        else:
            viol.append(_violates_eq8(closed_form(cs, p.wrench), 0.3, p.weight))
    assert row.fraction_violating_eq8 == pytest.approx(np.mean(viol))
    # β moves load to the feet: hands' share smaller with heavier hand weights
    share = df[(df.mu == 0.3) & (df.alpha == 0.5)].set_index("beta_hands")
    assert share.hands_share_static_mean[4.0] < share.hands_share_static_mean[0.25]


@pytest.mark.slow
def test_ablation_motion_eq6_is_rejected_with_counts(tmp_path, monkeypatch):
    """Eq. 6 taken literally over-determines the NLP (the solves run in make ablations)."""
    mod = studies.get("ablation-motion-2d")
    eq6 = [c for c in mod.cases(True) if c["value"] == "eq6"]
    assert len(eq6) == 1
    monkeypatch.setattr(mod, "cases", lambda quick: eq6)
    studies.run(mod.NAME, out=tmp_path, quick=True, show_progress=False)
    df = _table(tmp_path, "motion_2d")
    assert len(df) == 1
    r = df.iloc[0]
    assert r.status == "ok" and r.ipopt_status == "not built: OverdeterminedError"
    assert r.contact == "eq6" and not bool(r.success)
    rows = int(re.search(r"(\d+) equality rows", r.note).group(1))
    free = int(re.search(r"for (\d+) free variables", r.note).group(1))
    assert rows > free


@pytest.mark.slow
def test_ablation_flexing_cases_and_quick_run(tmp_path):
    """The HRP-2 grid's cases apply their settings to the scenario; the quick run (3 IPOPT
    iterations) goes through build, solve, verification and reports a FAILED solve."""
    from repro.studies import ablation_flexing as af

    full = af.cases(quick=False)
    grid = [c for c in full if c["ablation"] == "order_x_intervals"]
    assert {(c["order"], c["intervals_per_span"]) for c in grid} == {
        (o, k) for o in af.ORDERS for k in af.INTERVALS_PER_SPAN}
    assert {c["derivative_path"] for c in full if c["ablation"] == "derivative_path"} == {
        "pinocchio", "casadi"}
    sc = af.scenario_of({**af._base_case(), "order": 6, "intervals_per_span": 1, "mu": 0.5,
                         "beta_hands": 0.5, "max_iter": 7})
    assert (sc.constraints["order"], sc.constraints["intervals_per_span"]) == (6, 1)
    assert sc.solver["max_iter"] == 7 and sc.constraints["expansion"] == "start"
    assert {c["intervals_per_span"] for c in full if c.get("expansion") == "mid"} == {1, 2}
    mid = next(c for c in full if c["ablation"] == "expansion")
    assert af.scenario_of(mid).constraints["expansion"] == "mid"
    assert sc.physics["mu"] == 0.5
    assert {k: sc.contacts[k].beta for k in af.HANDS} == {"r_hand": 0.5, "l_hand": 0.5}
    assert sc.contacts["r_foot"].beta in (None, 1.0)
    studies.run("ablation-flexing", out=tmp_path, quick=True, show_progress=False)
    df = _table(tmp_path, "flexing")
    assert len(df) == 1 and (df.status == "ok").all()
    r = df.iloc[0]
    assert not bool(r.success) and "Maximum" in r.ipopt_status     # reported as failed
    assert (r.torque_path, r.torque_polynomial) == ("casadi", "chebyshev")
    assert r.iterations >= 3 and r.n_intervals == 18 and np.isfinite(r.drift_m)
    assert (tmp_path / "paper_results" / "ablations_quick" / "flexing.run.json").exists()
    assert (tmp_path / "figures" / "ablations_flexing_quick.png").exists()
