"""One verdict, exit codes and tampering (issue 16, "Done when").

The base motion is a real solve: the 2d-flexing ``taylor_model`` motion that
``paper_results/motion_2d`` held before the subdivided margin loop (a version-1 file, kept
in ``tests/data/trajectory_v1/``), written as version 2 with a stated drift tolerance of
0.1 mm (that loop bounded the torques only; its contacts drift 68 µm, more than the
scenario's 20 µm band: see ``test_the_scenarios_band_fails_the_drift``; the regenerated
motion passes that band).  Every tampered file is built from it by
editing the file, and ``repro verify`` (in process) must exit 1 naming the family — or 2
when ``--scenario`` refuses a file planned with other physics or another model.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from repro import models, trajectory
from repro.app.cli import main
from repro.trajectory.tolerances import DEFAULTS
from repro.verification import verify

ROOT = Path(__file__).resolve().parents[2]
BASE = ROOT / "tests" / "data" / "trajectory_v1" / "2d_flexing_taylor_model"
SCENARIO = ROOT / "experiments" / "scenarios" / "2d-flexing.toml"


@pytest.fixture(scope="module")
def base(tmp_path_factory) -> Path:
    tr = trajectory.load(BASE)
    tr.tolerances = DEFAULTS.replace(drift=1e-4).to_dict()
    return tr.save(tmp_path_factory.mktemp("base"))


def _write(tmp_path: Path, doc: dict, name: str = "tampered") -> Path:
    d = tmp_path / name
    d.mkdir()
    p = d / "trajectory.json"
    p.write_text(json.dumps(doc), encoding="utf-8")
    return p


def _doc(path: Path) -> dict:
    return json.loads(path.read_text(encoding="utf-8"))


def _run(capsys, *args: str) -> tuple[int, str, str]:
    capsys.readouterr()
    code = main(["verify", *map(str, args)])
    out = capsys.readouterr()
    return code, out.out, out.err


def _failing(stdout: str) -> list[str]:
    line = next(x for x in stdout.splitlines() if x.startswith("verdict:"))
    v = line.split("verdict:", 1)[1].strip().split("  ")[0]
    return [] if v == "pass" else [f.strip() for f in v.split(":", 1)[1].split(",")]


def test_the_base_motion_passes_with_every_certificate_proved(base, capsys):
    code, out, _ = _run(capsys, base)
    assert code == 0, out
    res = verify.verify(trajectory.load(base))
    assert res.passed and res.proved and res.verdict == "pass"
    assert res.solve_status == "optimal"
    assert [c.status for c in res.checks] == ["optimal", "ok", "ok"]
    fam = res.families
    assert list(fam) == ["position", "velocity", "torque", "unilaterality", "friction", "drift"]
    for f in fam.values():
        assert f.certificate.status == "proved" and f.certificate.margin >= 0, f.family
        # the certified margin is a lower bound of the sampled one
        assert f.tolerance - f.dense_max >= f.certificate.margin - 1e-12, f.family


def test_moved_control_point_violates_position_and_drift(base, tmp_path, capsys):
    """The elbow control point in the middle of the hands phase moved 0.27 rad past its
    upper limit: position violated, and the hand leaves the table (drift)."""
    doc = _doc(base)
    robot = models.load("hrp2_2d")
    j = doc["coordinates"].index("elbow")
    c = len(doc["control_points"]) // 2
    doc["control_points"][c][j] = float(robot.upper[robot.joint_index("elbow")] + 0.27)
    code, out, _ = _run(capsys, _write(tmp_path, doc))
    assert code == 1
    fails = _failing(out)
    assert "position" in fails and "drift" in fails
    assert "position: dense max excess" in out and "(elbow)" in out
    assert "certificate violated at t =" in out


def test_a_faster_motion_exceeds_the_torque_limits(base, tmp_path, capsys):
    """The same path in 70 % of the time (knots, phases, edges scaled): accelerations
    ×2, the torques exceed their limits."""
    doc = _doc(base)
    k = 0.7
    doc["duration"] *= k
    doc["knots"] = [x * k for x in doc["knots"]]
    doc["edges"] = [x * k for x in doc["edges"]]
    for ph in doc["phases"]:
        ph["start"] *= k
        ph["end"] *= k
    code, out, _ = _run(capsys, _write(tmp_path, doc), "--no-certificate")
    assert code == 1
    assert "torque" in _failing(out)
    tr = trajectory.load(tmp_path / "tampered")
    res = verify.verify(tr, families=["torque"])
    assert res.families["torque"].certificate.status == "violated"
    assert res.families["torque"].certificate.worst_value > DEFAULTS.torque


def test_a_hand_lifted_off_the_table_drifts(base, tmp_path, capsys):
    """The shoulder control points of the hands phase raised by 0.1 rad: the hands leave
    their targets."""
    doc = _doc(base)
    j = doc["coordinates"].index("shoulder")
    sp = trajectory.load(base).spline()
    greville = sp.greville
    s, e = doc["phases"][1]["start"], doc["phases"][1]["end"]
    for c in np.flatnonzero((greville > s + 0.2) & (greville < e - 0.2)):
        doc["control_points"][int(c)][j] += 0.1
    code, out, _ = _run(capsys, _write(tmp_path, doc), "--no-certificate")
    assert code == 1
    assert "drift" in _failing(out) and "hands." in out


def test_mu_edited_in_the_file_is_refused_against_the_scenario(base, tmp_path, capsys):
    doc = _doc(base)
    doc["contact_model"]["mu"] = 1.0
    p = _write(tmp_path, doc)
    code, out, err = _run(capsys, p, "--scenario", SCENARIO)
    assert code == 2 and out == ""
    assert "contact_model.mu: file 1.0, scenario 0.3" in err
    # without the scenario the file's physics is what is checked: a lower μ fails friction
    doc["contact_model"]["mu"] = 0.1
    p2 = _write(tmp_path, doc, "mu01")
    code, out, _ = _run(capsys, p2, "--no-certificate")
    assert code == 1 and "friction" in _failing(out)


def test_a_model_mismatch_fails_and_is_refused_against_the_scenario(base, tmp_path, capsys):
    doc = _doc(base)
    fp = doc["model"]["fingerprint"]
    fp["parts"]["inertias"] = "0" * 64
    fp["sha256"] = "1" * 64
    p = _write(tmp_path, doc)
    code, out, _ = _run(capsys, p, "--no-certificate")
    assert code == 1 and "model" in _failing(out) and "differs in inertias" in out
    code, _, err = _run(capsys, p, "--scenario", SCENARIO)
    assert code == 2 and "model.fingerprint" in err and "inertias" in err
    # limits that are not the model's: the motion fails ("limits"), the scenario refuses
    doc = _doc(base)
    doc["limits"]["torque"] = [2 * x for x in doc["limits"]["torque"]]
    p = _write(tmp_path, doc, "limits")
    code, out, _ = _run(capsys, p, "--no-certificate")
    assert code == 1 and "limits" in _failing(out)
    code, _, err = _run(capsys, p, "--scenario", SCENARIO)
    assert code == 2 and "limits: the file's torque limits differ" in err


def test_the_scenarios_band_fails_the_drift(base, capsys):
    """With --scenario the tolerances are the scenario's: its 20 µm drift band, which the
    rigorous method's contacts exceed (68 µm; its margin loop bounds torques only)."""
    code, out, _ = _run(capsys, base, "--scenario", SCENARIO, "--no-certificate")
    assert code == 1 and _failing(out) == ["drift"]
    assert "checked against scenario 2d-flexing" in out


def test_the_solve_record_decides_too(base, tmp_path, capsys):
    doc = _doc(base)
    doc["solve"]["success"] = False
    doc["solve"]["status"] = "Maximum_Iterations_Exceeded"
    code, out, _ = _run(capsys, _write(tmp_path, doc, "failed"), "--no-certificate")
    assert code == 1 and _failing(out) == ["solve"]
    doc["solve"] = {"status": "Solved_To_Acceptable_Level", "success": True}
    tr = trajectory.load(_write(tmp_path, doc, "acceptable"))
    res = verify.verify(tr, certificate=False)
    assert res.passed and res.solve_status == "acceptable"
    doc["solve"] = None
    res = verify.verify(trajectory.load(_write(tmp_path, doc, "none")), certificate=False)
    assert res.passed and res.solve_status == "not recorded"


def test_json_output_and_unusable_input(base, tmp_path, capsys):
    code, out, _ = _run(capsys, base, "--json", "--no-certificate")
    d = json.loads(out)
    assert code == 0 and d["verdict"] == "pass" and d["passed"] is True
    assert d["families"]["torque"]["tolerance"] == DEFAULTS.torque
    assert d["tolerances"]["drift"] == 1e-4 and d["solve_status"] == "optimal"
    code, out, err = _run(capsys, tmp_path / "nothing.json")
    assert code == 2 and "not found" in err
    code, _, err = _run(capsys, base, "--quick")
    assert code == 2 and "--quick: only with --scenario" in err


def test_columns_for_the_tables(base):
    res = verify.verify(trajectory.load(base), certificate=False)
    cols = res.columns()
    assert cols["verdict"] == "pass" and cols["solve_status"] == "optimal"
    for fam in res.families:
        for k in ("verdict", "excess", "tolerance", "certificate", "margin"):
            assert f"{fam}_{k}" in cols
    assert cols["drift_tolerance"] == 1e-4


def test_the_scenarios_tolerances_table_is_used(base, tmp_path, capsys):
    """A scenario's [tolerances] overrides the defaults: with position = 0.5 rad the moved
    elbow control point (0.27 rad past its limit: the spline 0.053 rad) passes the
    position family, and the family table reports that tolerance; drift still fails."""
    doc = _doc(base)
    robot = models.load("hrp2_2d")
    j = doc["coordinates"].index("elbow")
    doc["control_points"][len(doc["control_points"]) // 2][j] = float(
        robot.upper[robot.joint_index("elbow")] + 0.27)
    p = _write(tmp_path, doc)
    sc = tmp_path / "loose.toml"
    sc.write_text(SCENARIO.read_text(encoding="utf-8") + "\n[tolerances]\nposition = 0.5\n",
                  encoding="utf-8")
    code, out, _ = _run(capsys, p, "--scenario", sc, "--no-certificate", "--json")
    d = json.loads(out)
    assert code == 1 and d["tolerances"]["position"] == 0.5
    assert d["families"]["position"]["tolerance"] == 0.5
    fails = d["verdict"].split(":", 1)[1]
    assert "drift" in fails and "position" not in fails
    assert 0.01 < d["families"]["position"]["dense_max_excess"] < 0.5  # 0.053 rad
