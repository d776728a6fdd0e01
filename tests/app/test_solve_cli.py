"""``repro solve`` and ``repro new-scenario`` (issue 18 items 1-2): templates that load,
named errors for unusable input (exit code 2), and the done-when: a scenario written
from the template for a robot loaded from a URDF path, solved quick through ``repro
solve``, verified (slow)."""

from __future__ import annotations

import json
import shutil

import numpy as np
import pytest

from repro.app.cli import main
from repro.app.commands.solve import read_scenario
from repro.errors import ScenarioError
from repro.models.spec import erd_dir


@pytest.mark.parametrize("robot", ["hrp2_2d", "talos", "go2"])
def test_new_scenario_templates_load_as_written(robot, tmp_path, capsys):
    out = tmp_path / f"{robot}.toml"
    assert main(["new-scenario", robot, "--out", str(out)]) == 0
    assert "wrote" in capsys.readouterr().out
    sc = read_scenario(out)
    assert sc.robot == robot
    text = out.read_text()
    assert text.count("#") > 10  # commented
    if robot == "go2":  # a weight shift: one phase, every foot, the CoM moves forward
        assert len(sc.phases) == 1 and len(sc.phases[0].contacts) == 4
        assert sc.postures["end"].params["com_x"] > 0
    else:  # the flexing motion: feet, feet + hands, feet
        assert [len(p.contacts) for p in sc.phases][1] > [len(p.contacts) for p in
                                                          sc.phases][0]
    # the quick variant loads too
    assert read_scenario(out, quick=True).quick


def test_new_scenario_from_a_urdf_infers_the_feet(tmp_path):
    src = erd_dir() / "talos_data/robots/talos_reduced.urdf"
    (tmp_path / "robot").mkdir()
    shutil.copy(src, tmp_path / "robot" / "talos_copy.urdf")
    out = tmp_path / "scen" / "t.toml"
    out.parent.mkdir()
    assert main(["new-scenario", str(tmp_path / "robot" / "talos_copy.urdf"),
                 "--out", str(out)]) == 0
    sc = read_scenario(out)
    assert sc.robot == "talos_copy" and sc.robot_table["urdf"].endswith("talos_copy.urdf")
    assert 'urdf = "../robot/talos_copy.urdf"' in out.read_text()   # relative to the file
    from repro import models

    r = models.load("talos_copy")
    assert sorted(r.role("foot")) == ["left_sole_link_sole", "right_sole_link_sole"]
    # the soles are the collision-box footprint: 0.21 x 0.124 m (talos_reduced.urdf meshes)
    pts = r.contact("left_sole_link_sole").points
    assert np.ptp(pts[:, 0]) == pytest.approx(0.211, abs=0.005)
    assert np.ptp(pts[:, 1]) == pytest.approx(0.124, abs=0.005)


def test_unusable_input_exits_2_with_a_named_error(tmp_path, capsys):
    d = tmp_path / "adir"
    d.mkdir()
    assert main(["solve", str(d)]) == 2
    assert "is a directory" in capsys.readouterr().err
    bad = tmp_path / "latin1.toml"
    bad.write_bytes('name = "caf\xe9"\n'.encode("latin-1"))
    assert main(["solve", str(bad)]) == 2
    assert "not UTF-8" in capsys.readouterr().err
    assert main(["solve", str(tmp_path / "missing.toml")]) == 2
    assert "not found" in capsys.readouterr().err
    ok = tmp_path / "ok.toml"
    assert main(["new-scenario", "hrp2_2d", "--out", str(ok)]) == 0
    f = tmp_path / "afile"
    f.write_text("x")
    assert main(["solve", str(ok), "--out", str(f)]) == 2
    assert "--out" in capsys.readouterr().err
    assert main(["new-scenario", "hrp2_2d", "--out", str(d)]) == 2
    assert "is a directory" in capsys.readouterr().err
    assert main(["new-scenario", "hrp2_2d", "--out", str(ok)]) == 2
    assert "exists" in capsys.readouterr().err
    assert main(["new-scenario", "no_such_robot"]) == 2
    assert "neither a model" in capsys.readouterr().err


def test_inadmissible_key_posture_is_named_before_the_solve(tmp_path, capsys):
    ok = tmp_path / "s.toml"
    assert main(["new-scenario", "hrp2_2d", "--out", str(ok)]) == 0
    text = ok.read_text().replace("height = 0.6, distance = 0.45", "height = 1.9, distance = 1.5")
    ok.write_text(text)
    assert main(["solve", str(ok), "--quick", "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert "postures.lean_in (hands_on_table)" in err and "IK residual" in err


def test_robot_table_relative_urdf_and_named_errors(tmp_path, monkeypatch):
    (tmp_path / "r").mkdir()
    shutil.copy(erd_dir() / "go2_description/urdf/go2.urdf", tmp_path / "r" / "go2c.urdf")
    shutil.copy(erd_dir() / "go2_description/srdf/go2.srdf", tmp_path / "r" / "go2c.srdf")
    out = tmp_path / "s.toml"
    assert main(["new-scenario", str(tmp_path / "r" / "go2c.urdf"), "--out", str(out)]) == 0
    text = out.read_text()
    assert 'srdf = "r/go2c.srdf"' in text    # found beside the URDF (same stem)
    monkeypatch.chdir(tmp_path / "r")        # relative paths are the file's, not the cwd's
    assert read_scenario(out).robot == "go2c"
    with pytest.raises(ScenarioError, match=r"^robot\.contacts\.FL_foot\.frame: no frame "
                                            r"'FL_toe'.*FL_calf"):
        read_scenario_text(tmp_path, text.replace('frame = "FL_foot"\nrole', 'frame = "FL_toe"'
                                                  '\nrole').replace('name = "go2c"',
                                                                    'name = "go2c_bad"'))


def read_scenario_text(d, text):
    p = d / "variant.toml"
    p.write_text(text)
    return read_scenario(p)


@pytest.mark.slow
def test_template_from_a_urdf_path_solves_quick_and_verifies(tmp_path, capsys):
    """Done-when of issue 18 items 1-2: a URDF copied out of example-robot-data (not a
    built-in), a scenario written from the template, solved quick by `repro solve`,
    verified: exit 0, every family within its tolerance, and `repro verify` on the saved
    trajectory reproduces the verification."""
    shutil.copy(erd_dir() / "go2_description/urdf/go2.urdf", tmp_path / "quad.urdf")
    shutil.copy(erd_dir() / "go2_description/srdf/go2.srdf", tmp_path / "quad.srdf")
    scen = tmp_path / "quad.toml"
    assert main(["new-scenario", str(tmp_path / "quad.urdf"), "--out", str(scen),
                 "--reference", "standing"]) == 0
    out = tmp_path / "out"
    rc = main(["solve", str(scen), "--quick", "--out", str(out)])
    text = capsys.readouterr().out
    assert "iter    objective    inf_pr" in text            # IPOPT progress on the terminal
    assert "IPOPT log  " + str(out / "ipopt") in text
    rep = json.loads((out / "solve.json").read_text())
    assert rc == 0 and rep["verdict"] == "pass", rep["failing"]
    assert rep["success"] and rep["status"] in ("Solve_Succeeded", "Solved_To_Acceptable_Level")
    v = rep["verification"]
    # every family within its tolerance (the file's: the scenario's drift band), certified
    for fam, f in v["families"].items():
        assert f["verdict"] == "pass" and f["dense_max_excess"] <= f["tolerance"], fam
        assert f["certificate"] in ("proved", "not run"), fam
    assert v["certificate"] in ("proved", "not run")
    # the saved motion re-verifies to the same numbers (in this process: the URDF robot
    # is registered under its name)
    from repro import trajectory
    from repro.verification import verify

    res = verify.verify(trajectory.load(out), certificate=False)
    assert main(["verify", str(out), "--no-certificate", "--json"]) == (0 if res.passed else 1)
    again = json.loads(capsys.readouterr().out)
    assert again["verdict"] == res.verdict
    assert again["max_violation_torque"] == pytest.approx(v["max_violation_torque"], abs=1e-12)
    assert again["max_drift_m"] == pytest.approx(v["max_drift_m"], rel=1e-9)
