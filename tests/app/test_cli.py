"""The face of the suite: registry, CLI, provenance records."""

import json

import pytest

from repro import studies
from repro.app.cli import main
from repro.errors import NotFoundError, ReproError
from repro.results.runinfo import package_versions, write_run_json


def test_unknown_experiment_lists_the_valid_ones():
    with pytest.raises(NotFoundError) as err:
        studies.get("no-such-experiment")
    assert isinstance(err.value, ReproError)
    for name in studies.names():
        assert name in str(err.value)


def test_cli_unknown_experiment_exits_nonzero(capsys):
    assert main(["run", "no-such-experiment", "--quick"]) == 2
    assert "unknown experiment" in capsys.readouterr().err


def test_cli_list_names_every_experiment(capsys):
    assert main(["list"]) == 0
    out = capsys.readouterr().out
    for name in studies.names():
        assert name in out


def test_run_json_records_provenance(tmp_path):
    import time

    path = write_run_json(tmp_path, "x", {"a": 1}, seed=7, started=time.time())
    rec = json.loads(path.read_text())
    assert rec["seed"] == 7 and rec["config"] == {"a": 1}
    assert rec["versions"]["numpy"] == package_versions(("numpy",))["numpy"]
    assert rec["environment"]["cores"] >= 1
    for key in ("date", "git_commit", "wall_time_s"):
        assert key in rec


def test_git_commit_dirty_only_for_code(tmp_path):
    import subprocess

    from repro.results.runinfo import git_commit

    def git(*args):
        subprocess.run(["git", *args], cwd=tmp_path, check=True, capture_output=True)

    git("init", "-q")
    (tmp_path / "paper_results").mkdir()
    (tmp_path / "paper_results" / "r.csv").write_text("a\n1\n")
    (tmp_path / "code.py").write_text("x = 1\n")
    git("add", "-A")
    git("-c", "user.email=t@t", "-c", "user.name=t", "commit", "-qm", "init")
    assert not git_commit(tmp_path).endswith("-dirty")
    (tmp_path / "paper_results" / "r.csv").write_text("a\n2\n")    # a regenerated result
    assert not git_commit(tmp_path).endswith("-dirty")
    (tmp_path / "code.py").write_text("x = 2\n")                    # a code change
    assert git_commit(tmp_path).endswith("-dirty")
