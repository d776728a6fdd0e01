"""The face of the suite: registry, CLI, provenance records."""

import json

import pytest

from repro import studies
from repro.cli import main
from repro.errors import NotFoundError, ReproError
from repro.runinfo import package_versions, write_run_json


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
