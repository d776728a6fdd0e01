"""CI accuracy checks (repro.app.checks): every check passes on the current code against the
committed references and fails, with a message naming what moved, on a perturbed value."""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import numpy as np
import pytest

from repro.app import checks
from repro.app.cli import main as cli_main
from repro.errors import NotFoundError

ROOT = Path(__file__).resolve().parents[2]
REFERENCE = checks.load_reference(ROOT / checks.REFERENCE)

#: the motion probe is a 30 s IPOPT solve + certificate, the robustness quick grid three
#: solves with recovery; their checks are exercised on their own quick runs by
#: `make check`, here on their comparison logic only
HEAVY = {"probe-motion-2d", "probe-flexing", "robustness"}
FAST = [c for c in checks.CHECKS if c.experiment not in HEAVY and checks.available(c) is None]


@pytest.fixture(scope="module")
def outputs(tmp_path_factory):
    out = tmp_path_factory.mktemp("checks")
    res, errors = checks.run_sources(checks._sources_of(FAST), out, jobs=2)
    assert errors == {}
    return res


def _perturb_value(x):
    """A structurally similar value that differs from x."""
    if isinstance(x, bool):
        return not x
    if isinstance(x, (int, float)):
        return x + 1.0 + abs(x)
    if isinstance(x, str):
        return x + "-perturbed"
    if isinstance(x, list):
        return [*x, "perturbed"]
    if isinstance(x, dict):
        k = sorted(x)[0]
        return {**x, k: _perturb_value(x[k])}
    raise TypeError(type(x))


def perturbed(check: checks.Check, reference) -> checks.Check:
    """The same check with its extracted number moved beyond its tolerance."""
    tol = check.tolerance
    ref = None if reference is None else reference["value"]

    def moved(v):
        c = check.comparison
        if c == "at_most":
            return tol + 1.0 + 10 * abs(tol)
        if c == "at_least":
            return tol - 1.0 - 10 * abs(tol)
        if c == "band":
            return tol[1] + 1.0
        if c == "abs":
            return ref + 2 * tol + 1e-9
        if c == "rel":
            return ref * (1 + 3 * tol) + (1.0 if ref == 0 else 0.0)
        if c == "not_above_reference":
            return 2 * ((1 + tol[0]) * ref + tol[1]) + 1e-9
        if c == "is_true":
            return False
        if c == "all_true":
            return {**v, sorted(v)[0]: False}
        return _perturb_value(v)

    return dataclasses.replace(check, extract=lambda o: moved(check.extract(o)))


@pytest.mark.slow
@pytest.mark.parametrize("check", FAST, ids=lambda c: c.name)
def test_check_passes_now_and_fails_when_perturbed(check, outputs):
    ref = REFERENCE["checks"].get(check.name)
    now = checks.evaluate(check, outputs[check.experiment], ref)
    assert now.passed and not now.skipped, now.message
    bad = checks.evaluate(perturbed(check, ref), outputs[check.experiment], ref)
    assert not bad.passed
    assert check.name in bad.message
    assert any(w in bad.message for w in ("moved from", "changed", "must", "false for"))


def test_every_check_has_a_reference_or_is_optional():
    names = {c.name for c in checks.CHECKS}
    assert len(names) == len(checks.CHECKS)
    for c in checks.CHECKS:
        if c.comparison in checks.NEEDS_REFERENCE and not c.reference_optional:
            assert c.name in REFERENCE["checks"], f"{c.name}: run `make check-reference`"
        assert c.comparison in checks.COMPARISONS


def test_reference_records_provenance():
    for key in ("date", "git_commit", "environment", "versions", "sources"):
        assert key in REFERENCE
    for src in {c.experiment for c in FAST}:
        assert src in REFERENCE["sources"]
        assert REFERENCE["sources"][src]["wall_time_s"] > 0


def test_drift_message_says_what_moved_by_how_much():
    c = checks.Check("x/y", "exp", lambda o: 1.5, "rel", 0.1, "the number [N]")
    r = checks.evaluate(c, checks.Output("exp", Path("."), {}), {"value": 1.0})
    assert not r.passed
    assert "the number [N] moved from 1 to 1.5 (change +0.5, +50 %)" in r.message
    eq = checks.Check("x/z", "exp", lambda o: {"a": 0.5, "b": 1.0}, "equal")
    r = checks.evaluate(eq, checks.Output("exp", Path("."), {}), {"value": {"a": 0.5, "b": 0.75}})
    assert not r.passed and "b: moved from 0.75 to 1" in r.message


def test_missing_reference_fails_unless_optional():
    c = checks.Check("x/y", "exp", lambda o: 1.0, "abs", 0.1)
    out = checks.Output("exp", Path("."), {})
    assert not checks.evaluate(c, out, None).passed
    opt = dataclasses.replace(c, reference_optional=True)
    r = checks.evaluate(opt, out, None)
    assert r.passed and r.skipped and "no reference yet" in r.message


def test_extractor_error_names_the_missing_entry(tmp_path):
    out = checks.Output("bspline-hull", tmp_path, {"a": 1})
    bh = next(c for c in checks.CHECKS if c.name == "bspline-hull/hull-position-violation")
    r = checks.evaluate(bh, out, None)
    assert not r.passed and "hull_max_pos_violation_rad" in r.message
    tv = next(c for c in checks.CHECKS if c.name == "taylor-vs-grid/grid-N20-misses-arm2")
    r = checks.evaluate(tv, checks.Output("taylor-vs-grid", tmp_path, {}), None)
    assert not r.passed and "no table" in r.message


def test_motion_checks_logic_on_a_row():
    """The motion checks read the probe's row (the quick solve itself runs in make check)."""
    mo = [c for c in checks.CHECKS if c.experiment == "probe-motion-2d"]
    assert {c.comparison for c in mo} >= {"is_true", "all_true", "not_above_reference"}
    tol = {"position": 1e-9, "velocity": 1e-9, "friction": 1e-6, "unilaterality": 1e-6}
    row = {"success": True, "viol_position_rad": 0.0, "viol_velocity_rad_s": 0.0,
           "viol_friction_N": 2e-6, "viol_unilaterality_N": 0.0}
    out = checks.Output("probe-motion-2d", Path("."), {"row": row, "tolerances": tol})
    fam = next(c for c in mo if c.comparison == "all_true")
    r = checks.evaluate(fam, out, None)
    assert not r.passed and "friction" in r.message
    row["viol_friction_N"] = 0.0
    assert checks.evaluate(fam, out, None).passed


def test_flexing_checks_logic_on_a_row():
    """The 3D flexing checks (the quick solve itself, 4-5 min, runs in make check)."""
    fx = {c.name.split("/")[1]: c for c in checks.CHECKS if c.experiment == "probe-flexing"}
    assert set(fx) >= {"solve-succeeds", "certificate", "verified-friction",
                       "verified-contact-drift", "no-self-collision"}
    tol = {"torque": 1e-6, "position": 1e-9, "velocity": 1e-9, "friction": 1e-6,
           "unilaterality": 1e-6}
    row = {"success": True, "viol_torque_Nm": 0.0, "viol_position_rad": 0.0,
           "viol_velocity_rad_s": 0.0, "viol_friction_N": 0.25, "viol_unilaterality_N": 0.0,
           "drift_m": 8e-4, "min_distance_m": 0.019, "certificate": "proved"}
    out = checks.Output("probe-flexing", Path("."), {"row": row, "tolerances": tol})
    fam = fx["verified-torque-position-velocity-unilaterality"]
    assert checks.evaluate(fam, out, None).passed     # friction is checked on its own
    row["viol_torque_Nm"] = 0.2
    r = checks.evaluate(fam, out, None)
    assert not r.passed and "torque" in r.message
    ref = {"value": 0.25}
    assert checks.evaluate(fx["verified-friction"], out, ref).passed
    row["viol_friction_N"] = 0.6
    assert not checks.evaluate(fx["verified-friction"], out, ref).passed
    row["min_distance_m"] = -1e-3
    assert not checks.evaluate(fx["no-self-collision"], out, None).passed


def test_unknown_source_and_check_are_named():
    with pytest.raises(NotFoundError, match="bspline-hull"):
        checks.run_sources(["no-such-experiment"], Path("."))
    with pytest.raises(NotFoundError):
        checks.select(["no-such-check"])


def test_cli_writes_then_verifies_a_reference(tmp_path, capsys):
    ref = tmp_path / "ref.json"
    sel = ["probe-bernstein"]
    assert cli_main(["check", *sel, "--reference", str(ref), "--write-reference",
                     "--jobs", "1"]) == 0
    rec = json.loads(ref.read_text())
    assert set(rec["checks"]) == {"probe-bernstein/enclosure-contains-range",
                                  "probe-bernstein/enclosure-excess"}
    assert (tmp_path / "ref.md").exists()
    assert cli_main(["check", *sel, "--reference", str(ref), "--jobs", "1"]) == 0
    # a reference that disagrees with the code makes the command fail and say by how much
    value = rec["checks"]["probe-bernstein/enclosure-excess"]["value"]
    rec["checks"]["probe-bernstein/enclosure-excess"]["value"] = value * 2
    ref.write_text(json.dumps(rec))
    capsys.readouterr()
    assert cli_main(["check", *sel, "--reference", str(ref), "--jobs", "1"]) == 1
    out = capsys.readouterr().out
    assert "FAIL: probe-bernstein/enclosure-excess" in out and "-50 %" in out
    # re-recording some checks keeps the references of the others
    rec["checks"]["probe-bernstein/enclosure-excess"]["value"] = value
    ref.write_text(json.dumps(rec))
    assert cli_main(["check", "probe-closed-form-pinv", "--reference", str(ref),
                     "--write-reference", "--jobs", "1"]) == 0
    merged = json.loads(ref.read_text())
    assert set(merged["checks"]) >= set(rec["checks"]) | {"probe-closed-form-pinv/3d"}
    assert merged["checks"]["probe-bernstein/enclosure-excess"]["value"] == value
    assert merged["partial_update"] == sorted(
        c.name for c in checks.select(["probe-closed-form-pinv"]))
    assert set(merged["sources"]) == {"probe-bernstein", "probe-closed-form-pinv"}


def test_bernstein_probe_against_dense_sampling():
    """The probe's exact ranges agree with dense sampling (independent of its root finding)."""
    from repro.bounds.bernstein import enclosure

    rng = np.random.default_rng(3)
    a = rng.normal(size=6)
    t = np.linspace(0.0, 1.0, 200001)
    v = np.polynomial.Polynomial(a)(t)
    lo, hi = enclosure(a, 1.0)
    assert lo <= v.min() + 1e-12 and hi >= v.max() - 1e-12
    p = checks.probe_bernstein_containment()
    assert p["cases"] == 800 and p["cases_with_interior_extremum"] > 100
    assert 0 < p["mean_excess_rel"] < 1
