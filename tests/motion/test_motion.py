"""repro.motion: scenario files, build checks, NLP derivatives, solve, verification, CLI.

References: Pinocchio (pin.rnea, frame Jacobians) for the verification,
repro.dynamics.split as an independent D2, central finite differences for the
NLP derivatives, Clarabel SOCP for balance.
"""

from __future__ import annotations

import copy
import json
import tomllib

import numpy as np
import pytest

from repro import trajectory
from repro.errors import OverdeterminedError, ScenarioError
from repro.motion import problem, scenario
from repro.motion.transcription import Transcription
from repro.verification import verify

FLEX = scenario.scenario_dir() / "2d-flexing.toml"


def raw_flexing() -> dict:
    return tomllib.loads(FLEX.read_text())


# --------------------------------------------------------------------------- scenario files
@pytest.mark.parametrize("edit, field", [
    (lambda r: r["constraints"].update(order=0), "constraints.order"),
    (lambda r: r["constraints"].update(method="magic"), "constraints.method"),
    (lambda r: r["spline"].update(degree=2), "spline.degree"),
    (lambda r: r["physics"].update(mu=-0.1), "physics.mu"),
    (lambda r: r.update(duration=-1.0), "duration"),
    (lambda r: r.update(robot="nao"), "robot"),
    (lambda r: r["phases"][1].update(start=1.3), "phases[1].start"),
    (lambda r: r["phases"][1].update(contacts=["feet", "knees"]), "phases[1].contacts"),
    (lambda r: r["contacts"]["hands"].update(frame="nose"), "contacts.hands.frame"),
    (lambda r: r["postures"]["start"].update(posture="flying"), "postures.start.posture"),
    (lambda r: r["solver"].update(hessian="bfgs"), "solver.hessian"),
    (lambda r: r["constraints"].update(typo=1), "constraints.typo"),
    (lambda r: r.update(extra=1), "extra"),
    (lambda r: r.update(verify={"rate": 100.0}), "verify.rate"),
    (lambda r: r.update(tolerances={"torq": 1e-3}), "tolerances.torq"),
    (lambda r: r.update(tolerances={"drift": 1e-4}), "tolerances.drift"),
    (lambda r: r.update(tolerances={"torque": -1e-3}), "tolerances.torque"),
    (lambda r: r.update(tolerances={"friction": "a"}), "tolerances.friction"),
    (lambda r: r.update(tolerances=[1e-3]), "tolerances"),
])
def test_bad_scenario_fields_name_the_field(edit, field):
    raw = raw_flexing()
    edit(raw)
    with pytest.raises(ScenarioError) as err:
        scenario.from_dict(raw)
    assert str(err.value).startswith(field), str(err.value)


def test_scenario_quick_overrides_and_roundtrip():
    full = scenario.load(FLEX)
    quick = scenario.load(FLEX, quick=True)
    raw = raw_flexing()
    assert full.spline["n_ctrl"] == raw["spline"]["n_ctrl"]
    assert quick.spline["n_ctrl"] == raw["quick"]["spline"]["n_ctrl"]
    assert quick.physics["mu"] == 0.3 == full.physics["mu"]
    again = scenario.from_dict(quick.to_dict())
    assert again.to_dict() == quick.to_dict()
    with pytest.raises(ScenarioError, match=r"^phases\[0\]\.end: contact switch"):
        # a switch that is not an interval edge is refused at build time
        raw2 = copy.deepcopy(raw)
        raw2["phases"][0]["end"] = raw2["phases"][1]["start"] = 1.25
        problem.build(scenario.from_dict(raw2, quick=True))


# --------------------------------------------------------------------------- build checks
@pytest.fixture(scope="module")
def quick_problem():
    sc = scenario.load(FLEX, quick=True).with_overrides(
        constraints={"method": "taylor", "intervals_per_span": 1})
    return problem.build(sc)


def test_scenario_tolerances_are_written_into_the_file_and_used(quick_problem, tmp_path):
    """[tolerances] overrides the defaults family by family; the drift tolerance is the
    scenario's constraints.drift_tolerance; both travel in the file to the verdict."""
    from repro.trajectory.tolerances import DEFAULTS
    from repro.verification.provenance import check_scenario

    assert quick_problem.scenario.tolerances == {}
    sc = quick_problem.scenario.with_overrides(tolerances={"torque": 0.02, "friction": 0.5},
                                               constraints={"drift_tolerance": 3e-5})
    assert sc.tolerances == {"torque": 0.02, "friction": 0.5}
    assert scenario.from_dict(sc.to_dict()).tolerances == sc.tolerances
    pb = problem.build(sc)
    tr = trajectory.from_solution(pb, pb.x0)
    want = DEFAULTS.replace(torque=0.02, friction=0.5, drift=3e-5).to_dict()
    assert tr.tolerances == want
    again = trajectory.load(tr.save(tmp_path))
    assert again.tolerances == want
    res = verify.verify(again, certificate=False)
    assert res.tolerances.to_dict() == want
    assert res.families["torque"].tolerance == 0.02
    check_scenario(again, sc, pb.robot)  # the file was planned with this scenario


def test_overdetermined_contact_raises_before_solving():
    sc = scenario.load(FLEX, quick=True).with_overrides(
        constraints={"method": "chebyshev", "intervals_per_span": 1})
    with pytest.raises(OverdeterminedError, match="over-determined") as err:
        Transcription(problem.build(sc.with_overrides(constraints={"contact": "eq6"})))
    msg = str(err.value)
    rows, free = (int(x) for x in
                  __import__("re").search(r"(\d+) equality rows .* for (\d+) free", msg).groups())
    assert rows > free
    # every point of the flat sole instead of its pose: redundant rows (rank-deficient)
    with pytest.raises(OverdeterminedError, match="rank") as err2:
        Transcription(problem.build(sc.with_overrides(
            constraints={"contact": "edges", "contact_coordinates": "points"})))
    assert "redundant" in str(err2.value)
    # even the pose at every edge is redundant here: the sole's pitch is linear in q
    # (sum of the chain's angles) and a spline with 9 free control points cannot take
    # 11 independent values; the rank check reports it
    with pytest.raises(OverdeterminedError, match=r"rank 41 .*2 redundant"):
        Transcription(problem.build(sc.with_overrides(constraints={"contact": "edges"})))
    # the default (Bernstein bounds |drift| <= eps) has no equality rows
    tr = Transcription(problem.build(sc))
    assert tr.n_equalities == 0 and tr.nx == int((~tr.prob.fixed).sum()) > 0


@pytest.fixture(scope="module")
def ramped_problem():
    raw = raw_flexing()
    raw["contacts"]["hands"]["ramp"] = 0.3
    raw["contacts"]["feet"]["ramp"] = 0.3  # feet never switch: no effect
    sc = scenario.from_dict(raw, quick=True).with_overrides(
        constraints={"method": "taylor", "intervals_per_span": 1})
    return problem.build(sc)


def test_beta_ramp_lowers_the_arriving_contact_share(ramped_problem, quick_problem):
    pr, pq = ramped_problem, quick_problem
    first = pr.phases[1].intervals.min()
    hand = pr.phases[1].point_index.index(pr.contacts["hands"].point_index[0])
    w = np.array([560.0 * 0.15, 0.0, -560.0])  # weight at x = 0.15 m: [My, Fx, Fz]
    fn_r = (pr.interval_stance[first].K_local @ w).reshape(-1, 2)[hand, 1]
    fn_q = (pq.interval_stance[first].K_local @ w).reshape(-1, 2)[hand, 1]
    assert fn_q > 50.0 and abs(fn_r) < 0.3 * fn_q  # beta x 10 on the first interval
    mid = pr.phases[1].intervals[len(pr.phases[1].intervals) // 2]
    assert np.allclose(pr.interval_stance[mid].K_local, pq.interval_stance[mid].K_local)


@pytest.mark.parametrize("which", ["plain", "ramped"])
def test_transcription_matches_pinocchio_verification(which, quick_problem, ramped_problem):
    """The transcription's Taylor polynomials (CasADi jets of the generic RNEA, closed-form
    forces of the interval's stance, β ramps included) equal the independent Pinocchio
    verification at the interval starts, where the Taylor polynomial is exact."""
    pb = quick_problem if which == "plain" else ramped_problem
    rng = np.random.default_rng(3)
    P = pb.x0 + rng.normal(0.0, 0.02, pb.x0.shape) * ~pb.fixed
    tr = trajectory.from_solution(pb, P)
    s = verify.sample(tr)
    C = pb.torque.values(P).gamma  # (N, n + 1, n_act), about each interval start
    e = pb.edges[:-1]
    at = [np.flatnonzero(np.abs(s.t - ti) < 1e-12) for ti in e]
    assert all(a.size for a in at)
    scale = np.abs(s.gamma).max()
    for i, a in enumerate(at):  # at a switch the sampler has both sides: the right one
        assert min(np.abs(C[i, 0] - s.gamma[j]).max() for j in a) < 1e-9 * scale
    # generic TorqueFunction (used by the certificate) on floats
    tf = verify.torque_function(tr)
    idx = np.arange(0, len(s.t), 173)
    mid = s.t[idx][(s.t[idx] > 0) & (s.t[idx] < tr.duration)]
    keep = np.isin(s.t, mid) & np.isin(np.arange(len(s.t)), idx)
    assert np.abs(tf(s.t[keep]) - s.gamma[keep]).max() < 1e-9 * scale
    # D2 from Pinocchio's base rows equals repro.dynamics.split's world wrench
    from repro.dynamics import split

    _, w = split(pb.robot.model, s.q[idx], s.v[idx], s.a[idx])
    assert np.abs(w[:, [1, 3, 5]] - s.d2[idx]).max() < 1e-9 * np.abs(s.d2).max()



# --------------------------------------------------------------------------- solve + verify
@pytest.fixture(scope="module")
def solved(tmp_path_factory):
    """The 2d-flexing experiment, quick (taylor_model, 3 intervals per span), into tmp."""
    from repro import studies

    out = tmp_path_factory.mktemp("flex")
    summary = studies.run("2d-flexing", out=out, quick=True, show_progress=False)
    res = out / "paper_results" / "2d_flexing_quick"
    return {"summary": summary, "dir": res, "out": out}


@pytest.mark.slow
def test_quick_solve_certifies_and_has_small_drift(solved):
    import pandas as pd

    summ = solved["summary"]
    row = pd.read_csv(solved["dir"] / "results.csv").iloc[0]
    assert bool(row["success"]), row["status"]
    assert row["constraint_method"] == "taylor_model"
    assert row["certificate"] == "proved" and row["cert_undecided"] == 0
    print(f"measured contact drift: {row['drift_m']:.3e} m")
    assert 0 < row["drift_m"] < 1e-4
    # dense Pinocchio sampling agrees with the certificate; a torque limit is active
    assert row["viol_torque_Nm"] <= 1e-6
    assert row["viol_friction_N"] == 0 and row["viol_unilaterality_N"] == 0
    assert "chest" in row["active_torque_limits"]
    assert row["socp_infeasible_samples"] == 0
    assert summ["certificate"] == "proved" and summ["success"]
    rounds = pd.read_csv(solved["dir"] / "margin_rounds.csv")
    assert rounds["torque_proved"].iloc[-1] == 6 * 36  # every (interval, joint) proved
    # every polynomial family certified at the last round (torque, force, drift)
    for fam in ("torque", "force", "drift"):
        assert rounds[f"{fam}_status"].iloc[-1] == "proved", fam
    for f in ("snapshots", "joints", "torques", "forces"):
        assert (solved["out"] / "figures" / f"2d_flexing_{f}_quick.png").stat().st_size > 1e4


@pytest.mark.slow
def test_saved_trajectory_reverifies_through_cli(solved, capsys):
    from repro.app.cli import main

    path = solved["dir"] / "trajectory.json"
    tr = trajectory.load(path)
    z = np.load(solved["dir"] / "trajectory.npz")
    assert np.array_equal(tr.control_points, z["control_points"])
    assert json.loads(path.read_text())["format"] == "repro-trajectory"
    res = verify.verify(tr)
    ref = res.to_dict()
    # exit code 0 only when the motion passes every family (issue 16)
    assert main(["verify", str(path), "--json"]) == (0 if res.passed else 1)
    out = json.loads(capsys.readouterr().out)
    assert out["verdict"] == res.verdict
    import pandas as pd

    row = pd.read_csv(solved["dir"] / "results.csv").iloc[0]
    for k in ("max_violation_torque", "max_violation_friction", "max_drift_m",
              "max_violation_unilaterality", "certificate"):
        assert out[k] == ref[k], k
    assert out["socp"] == ref["socp"]
    assert np.isclose(out["max_drift_m"], row["drift_m"], rtol=1e-5)
    assert out["certificate"] == row["certificate"]
    # the table's verdict, status class and family columns are the verification's
    assert row["verdict"] == res.verdict and row["status_class"] in ("succeeded", "acceptable")
    for fam, f in res.families.items():
        assert row[f"{fam}_tolerance"] == f.tolerance == tr.tolerances[fam]
        assert row[f"{fam}_certificate"] == f.certificate.status
        assert np.isclose(row[f"{fam}_excess"], f.dense_max, rtol=1e-5, atol=1e-12)
