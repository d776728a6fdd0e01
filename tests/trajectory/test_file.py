"""The trajectory file, version 2: JSON Schema (checked by the reference ``jsonschema``
validator), round trip, version-1 files, and one named error per kind of bad input.

The motions are real: the committed 2D flexing motion (a version-1 file of a solve) and
the quick 3D flexing motion."""

from __future__ import annotations

import copy
import json
from pathlib import Path

import jsonschema
import numpy as np
import pytest

from repro import models, trajectory
from repro.errors import InputError
from repro.models.fingerprint import fingerprint
from repro.trajectory import schema

ROOT = Path(__file__).resolve().parents[2]
FLEX2D = ROOT / "paper_results" / "2d_flexing" / "trajectory.json"
FLEX3D = ROOT / "paper_results" / "flexing" / "hrp2_taylor" / "trajectory.json"


@pytest.fixture(scope="module")
def saved(tmp_path_factory):
    """The committed 2D flexing motion (v1) written as version 2."""
    tr = trajectory.load(FLEX2D)
    d = tmp_path_factory.mktemp("v2")
    path = tr.save(d)
    return tr, path


def test_the_schema_is_valid_draft_2020_12_and_shipped_as_package_data():
    jsonschema.Draft202012Validator.check_schema(schema.schema())
    assert (ROOT / "repro" / "trajectory" / "schema.json").exists()
    pyproject = (ROOT / "pyproject.toml").read_text()
    assert "schema.json" in pyproject  # package data


# version-1 files (copies of committed results written before version 2, taken from the
# history when their results were regenerated as version 2: tests/data/trajectory_v1/)
V1 = ROOT / "tests" / "data" / "trajectory_v1"
V1_2D = V1 / "2d_flexing_taylor" / "trajectory.json"
V1_3D = V1 / "flexing_hrp2_taylor" / "trajectory.json"


def test_version_1_files_still_load():
    for p in (V1_2D, V1_3D):
        tr = trajectory.load(p)
        assert tr.version == 1 and tr.base is None and tr.model is None
        assert tr.solve["status"] in ("Solve_Succeeded", "Solved_To_Acceptable_Level")


def test_version_2_round_trip_records_base_model_limits_tolerances_solve(saved):
    tr, path = saved
    doc = json.loads(path.read_text(encoding="utf-8"))
    assert doc["version"] == 2 and doc["base"]["convention"] == "planar"
    assert doc["base"]["coordinates"] == ["x", "z", "pitch"]
    robot = models.load("hrp2_2d")
    assert doc["model"]["fingerprint"] == fingerprint(robot)
    assert doc["limits"]["torque"] == robot.torque_limit.tolist()
    assert set(doc["tolerances"]) >= {"position", "torque", "friction", "drift"}
    assert doc["solve"] == {k: tr.solve[k] for k in tr.solve}
    jsonschema.validate(doc, schema.schema())  # the reference validator accepts it
    back = trajectory.load(path)
    assert back.version == 2 and back.base == "planar"
    assert np.array_equal(back.control_points, tr.control_points)
    assert np.array_equal(back.knots, tr.knots) and np.array_equal(back.edges, tr.edges)
    assert back.phases == tr.phases and back.contact_model == tr.contact_model
    assert back.model["fingerprint"]["sha256"] == fingerprint(robot)["sha256"]


def test_save_refuses_an_invalid_motion_and_writes_nothing(tmp_path):
    tr = trajectory.load(FLEX2D)
    bad = copy.deepcopy(tr)
    bad.contact_model = {"beta": 1.0}
    with pytest.raises(InputError, match=r"^contact_model\.mu: missing"):
        bad.save(tmp_path / "x")
    assert not (tmp_path / "x" / "trajectory.json").exists()
    with pytest.raises(InputError, match="is a file"):
        (tmp_path / "f").write_text("")
        tr.save(tmp_path / "f")


# --------------------------------------------------------------------------- bad input
def _edited(saved, tmp_path, edit) -> Path:
    _, path = saved
    doc = json.loads(path.read_text(encoding="utf-8"))
    edit(doc)
    d = tmp_path / "edited"
    d.mkdir()
    p = d / "trajectory.json"
    p.write_text(json.dumps(doc), encoding="utf-8")
    return p


def _at(path, value=None, delete=False):
    """An edit of the JSON document at ``path`` (set ``value``, or delete the entry)."""
    def f(doc):
        *head, last = path
        x = doc
        for k in head:
            x = x[k]
        if delete:
            del x[last]
        else:
            x[last] = value
    return f


def _del(path):
    return _at(path, delete=True)


def _set(path, value):
    return _at(path, value)


@pytest.mark.parametrize("edit, message", [
    (_del(["phases", 0, "contacts", 0, "targets"]),
     r"^phases\[0\]\.contacts\[0\]\.targets: missing"),
    (_del(["contact_model", "mu"]), r"^contact_model\.mu: missing"),
    (_set(["contact_model", "mu"], "high"), r"^contact_model\.mu: expected a number"),
    (_set(["duration"], "3.6"), r"^duration: expected a number"),
    (_set(["phases"], []), r"^phases: must not be empty"),
    (_set(["phases", 1, "start"], 1.5), r"^phases\[1\]\.start/end: phases must be contiguous"),
    (_set(["knots"], [0.0, 1.0, 2.0, 3.0]), r"^knots: expected n_ctrl \+ degree \+ 1"),
    (_set(["control_points", 3], [0.0, 1.0]), r"^control_points: every row"),
    (_set(["base", "convention"], "spatial"), r"^base\.coordinates: the 'spatial' convention"),
    (_set(["limits", "torque"], [1.0]), r"^limits\.torque: expected 6 values"),
    (_set(["model", "fingerprint", "sha256"], "xyz"), r"^model\.fingerprint\.sha256:"),
    (_set(["version"], 3), r"^version: .* has version 3"),
    (_set(["tolerances", "torqe"], 1e-3), r"^tolerances: Additional properties"),
    (_set(["phases", 0, "contacts", 0, "normal"], [0.0, 1.0]),
     r"^phases\[0\]\.contacts\[0\]\.normal:"),
])
def test_bad_fields_are_named(saved, tmp_path, edit, message):
    p = _edited(saved, tmp_path, edit)
    (p.parent / "trajectory.npz").unlink(missing_ok=True)
    with pytest.raises(InputError, match=message):
        trajectory.load(p)


def _copy_json(saved, tmp_path, name: str) -> Path:
    """A directory holding a copy of the saved trajectory.json only."""
    _, path = saved
    d = tmp_path / name
    d.mkdir()
    (d / "trajectory.json").write_text(path.read_text(encoding="utf-8"), encoding="utf-8")
    return d


def test_npz_missing_control_points(saved, tmp_path):
    d = _copy_json(saved, tmp_path, "npz")
    np.savez(d / "trajectory.npz", knots=np.zeros(3))
    with pytest.raises(InputError, match=r"^trajectory\.npz\.control_points: missing"):
        trajectory.load(d)


def test_npz_that_is_not_an_npz(saved, tmp_path):
    d = _copy_json(saved, tmp_path, "junk")
    (d / "trajectory.npz").write_bytes(b"this is not a zip archive")
    with pytest.raises(InputError, match="not a readable npz archive"):
        trajectory.load(d / "trajectory.npz")


def test_npz_that_disagrees_with_the_json(saved, tmp_path):
    tr, _ = saved
    d = _copy_json(saved, tmp_path, "disagree")
    np.savez(d / "trajectory.npz", control_points=tr.control_points + 1e-3, knots=tr.knots)
    with pytest.raises(InputError, match=r"^control_points: trajectory\.npz and"):
        trajectory.load(d)


def test_a_directory_without_files(tmp_path):
    (tmp_path / "empty").mkdir()
    (tmp_path / "empty" / "notes.txt").write_text("x")
    with pytest.raises(InputError, match=r"^path: directory .* has no trajectory\.json "
                                         r"\(files: notes\.txt\)"):
        trajectory.load(tmp_path / "empty")


def test_non_utf8_and_not_json(tmp_path):
    p = tmp_path / "trajectory.json"
    p.write_bytes(b'{"format": "repro-trajectory", "robot": "\xff\xfe"}')
    with pytest.raises(InputError, match=r"^path: trajectory\.json is not UTF-8"):
        trajectory.load(p)
    p.write_text("{not json", encoding="utf-8")
    with pytest.raises(InputError, match="is not valid JSON"):
        trajectory.load(p)
    p.write_text('{"format": "other"}', encoding="utf-8")
    with pytest.raises(InputError, match=r"^format:"):
        trajectory.load(p)
    with pytest.raises(InputError, match="not found"):
        trajectory.load(tmp_path / "missing.json")
