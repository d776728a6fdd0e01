"""Fingerprints of code, scenarios and data; staleness of committed results (issue 21 item 3).

The staleness tests work on a temporary copy of the tree, edit one file and see
``repro check --stale-only`` (and the report) turn a fresh result into a stale
one that names the edited file.
"""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from repro.app import checks, report
from repro.errors import InputError
from repro.results import fingerprint as fp

ROOT = fp.ROOT


def _tree(tmp: Path) -> Path:
    """A copy of the sources a fingerprint covers (repro/, experiments/)."""
    root = tmp / "clone"
    shutil.copytree(ROOT / "repro", root / "repro",
                    ignore=shutil.ignore_patterns("__pycache__", "*.pyc"))
    shutil.copytree(ROOT / "experiments", root / "experiments")
    return root


def _result(root: Path, slug: str, module: str, script: str) -> Path:
    """A committed result whose run.json carries the fingerprints of ``root`` now."""
    d = root / "paper_results" / slug
    d.mkdir(parents=True, exist_ok=True)
    rec = {"experiment": slug, "fingerprints": fp.record(module, root / script, root)}
    (d / "run.json").write_text(json.dumps(rec))
    return d / "run.json"


def test_closure_follows_function_level_imports_and_parents():
    mods = fp.import_closure(["repro.studies.flexing"])
    # module-level and function-level imports, parents of each
    assert {"repro", "repro.studies", "repro.motion", "repro.motion.scenario",
            "repro.models", "repro.models.hrp2", "repro.results.plotting"} <= set(mods)
    # a module no import statement reaches is not part of it
    assert "repro.studies.bspline_hull" not in mods
    assert "repro.peers.drake" not in fp.import_closure(["repro.curves.bspline"])


_PROFILE = """
import json, sys
from repro import studies
studies.get("bspline-hull")           # the registry imports every study module (not run)
ran = set()
def prof(frame, event, arg):
    if event == "call":
        ran.add(frame.f_code.co_filename)
sys.setprofile(prof)
studies.run("bspline-hull", out=sys.argv[1], quick=True, show_progress=False)
sys.setprofile(None)
print("@@" + json.dumps(sorted(ran)))
"""


@pytest.mark.slow
def test_closure_contains_every_source_a_quick_run_executes(tmp_path):
    """The static closure over-approximates the code that ran (every Python function called
    during ``studies.run``, traced with ``sys.setprofile``)."""
    out = subprocess.run([sys.executable, "-c", _PROFILE, str(tmp_path)], capture_output=True,
                         text=True, cwd=ROOT, check=True, env={"MPLBACKEND": "Agg"})
    ran = {Path(f).resolve() for f in json.loads(out.stdout.split("@@")[-1])}
    ran_repro = {f.relative_to(ROOT).as_posix() for f in ran
                 if f.is_relative_to(ROOT / "repro")}
    assert "repro/studies/bspline_hull.py" in ran_repro and "repro/curves/bspline.py" in ran_repro
    rec = json.loads((tmp_path / "paper_results" / "bspline_hull_quick" / "run.json")
                     .read_text())
    covered = set(rec["fingerprints"]["code"]["files"])
    assert ran_repro <= covered, sorted(ran_repro - covered)
    # and the record matches the tree it ran from
    assert fp.stale(rec["fingerprints"]) == []


@pytest.mark.slow
def test_edited_source_makes_the_result_stale(tmp_path, capsys):
    root = _tree(tmp_path)
    _result(root, "flexing", "repro.studies.flexing", "experiments/flexing.py")
    _result(root, "bspline_hull", "repro.studies.bspline_hull", "experiments/bspline_hull.py")
    assert fp.stale_results(root) == {}
    assert checks.main(stale_only=True, root=root, printer=print) == 0

    # a source in the flexing closure only
    src = root / "repro" / "motion" / "scenario.py"
    src.write_text(src.read_text() + "\n# edited\n")
    stale = fp.stale_results(root)
    assert list(stale) == ["paper_results/flexing/run.json"]
    assert stale["paper_results/flexing/run.json"] == ["code: changed repro/motion/scenario.py"]
    capsys.readouterr()
    assert checks.main(stale_only=True, root=root, printer=print) == 1
    out = capsys.readouterr().out
    assert "stale result paper_results/flexing/run.json" in out
    assert "repro/motion/scenario.py" in out and "bspline_hull" not in out


def test_scenario_and_data_changes_are_named(tmp_path):
    root = _tree(tmp_path)
    _result(root, "flexing", "repro.studies.flexing", "experiments/flexing.py")
    sc = root / "experiments" / "scenarios" / "flexing-hrp2.toml"
    sc.write_text(sc.read_text() + "\n# edited\n")
    (root / "repro" / "models" / "data" / "new_table.csv").write_text("a\n1\n")
    why = fp.stale_results(root)["paper_results/flexing/run.json"]
    assert why == ["scenarios: changed experiments/scenarios/flexing-hrp2.toml",
                   "data: added repro/models/data/new_table.csv"]


def test_result_without_fingerprints_is_stale(tmp_path):
    root = _tree(tmp_path)
    d = root / "paper_results" / "old"
    d.mkdir(parents=True)
    (d / "run.json").write_text(json.dumps({"experiment": "old"}))
    (d / "x.run.json").write_text("{not json")
    stale = fp.stale_results(root)
    assert "no fingerprint recorded" in stale["paper_results/old/run.json"][0]
    assert stale["paper_results/old/x.run.json"][0].startswith("unreadable")


def test_report_marks_a_claim_on_a_stale_result(tmp_path):
    root = _tree(tmp_path)
    shutil.copytree(ROOT / "paper_results" / "bspline_hull", root / "paper_results" /
                    "bspline_hull")
    _result(root, "bspline_hull", "repro.studies.bspline_hull", "experiments/bspline_hull.py")
    _, summ = report.build(root)
    assert summ["stale"] == {}
    src = root / "repro" / "curves" / "bspline.py"
    src.write_text(src.read_text() + "\n# edited\n")
    text, summ = report.build(root)
    assert summ["stale"] and all("paper_results/bspline_hull/run.json" in v
                                 for v in summ["stale"].values())
    assert "(**stale**)" in text and "changed repro/curves/bspline.py" in text


def test_pending_regeneration_acknowledges_only_listed_stale_results(tmp_path, capsys):
    root = _tree(tmp_path)
    _result(root, "flexing", "repro.studies.flexing", "experiments/flexing.py")
    _result(root, "bspline_hull", "repro.studies.bspline_hull", "experiments/bspline_hull.py")
    src = root / "repro" / "motion" / "scenario.py"
    src.write_text(src.read_text() + "\n# edited\n")
    pending = root / checks.PENDING
    pending.parent.mkdir(parents=True, exist_ok=True)
    entry = {"target": "make flexing", "reason": "long solve, not rerun in this change"}
    # the stale result listed: reported as pending, the check passes
    pending.write_text(json.dumps({"paper_results/flexing/run.json": entry}))
    capsys.readouterr()
    assert checks.main(stale_only=True, root=root, printer=print) == 0
    out = capsys.readouterr().out
    assert "PENDING: stale result paper_results/flexing/run.json (`make flexing`" in out
    assert "FAIL" not in out
    # a fresh result listed as pending fails (the list can only shrink)
    pending.write_text(json.dumps({"paper_results/flexing/run.json": entry,
                                   "paper_results/bspline_hull/run.json": entry}))
    assert checks.main(stale_only=True, root=root, printer=print) == 1
    assert "bspline_hull/run.json is listed" in capsys.readouterr().out
    # an unlisted stale result fails
    pending.write_text("{}")
    assert checks.main(stale_only=True, root=root, printer=print) == 1
    # a malformed list is a named error
    pending.write_text(json.dumps({"paper_results/flexing/run.json": {"target": 1}}))
    with pytest.raises(InputError, match="needs string fields"):
        checks.pending_regeneration(root)
