"""CI accuracy checks: quick runs re-run and compared with committed quick-run references.

``make check`` (``repro check``) re-runs the quick versions of the experiments
(and a few direct *probes* that compute identities of the components) into a
temporary directory and compares, check by check, what they measure with
``paper_results/checks/reference.json`` (written by ``make check-reference``,
``repro check --write-reference``; never edited by hand).  The checks are on
invariants that matter, not on exact numbers of nonconvex solves: the sampled
baseline still violates its limits between samples, rigorous enclosures still
never miss, the closed form still equals the pseudo-inverse, the contact test
set still has the same success pattern per method, convergence slopes stay in
their bands, motions still solve with verified violations within tolerance...

A check is data (:class:`Check`): a name, the experiment (or probe) whose quick
run it reads, an extractor (quick-run output -> number, bool, list or dict), a
comparison (a key of :data:`COMPARISONS`) and a tolerance.  Later issues add
checks by appending entries to :data:`CHECKS` (or calling :func:`register`).
A drift fails with a message saying which number moved, from what (the
reference) to what (now) and by how much.

Comparisons (``value`` now, ``reference`` from the file, ``tolerance``):

* ``equal``: ``value == reference`` (dicts and lists compared entry by entry);
* ``abs``: ``|value - reference| <= tolerance``;
* ``rel``: ``|value - reference| <= tolerance * |reference|``;
* ``at_most`` / ``at_least``: ``value <= tolerance`` / ``value >= tolerance``
  (an invariant bound; the reference is recorded and shown, not used);
* ``band``: ``tolerance[0] <= value <= tolerance[1]``;
* ``all_true``: every entry of a dict of booleans is true (the keys must not change);
* ``is_true``: the value is ``True``;
* ``not_above_reference``: ``value <= reference * (1 + rel) + abs`` with
  ``tolerance = (rel, abs)`` (a violation of a nonconvex solve may move, but must
  not grow past the reference by more than that).

Before the quick runs, ``make check`` compares every committed result with the
tree (:func:`staleness`): a ``run.json`` whose code, scenario or data
fingerprint (:mod:`repro.results.fingerprint`) differs from the files now in the
repository — or that records no fingerprint — is *stale*, and the check fails
naming the result and the files that changed (``repro check --stale-only`` runs
this part alone, in about a second; ``repro check NAME ...``, a selection of
checks, runs only those).  Regenerate the result (its make target) to
clear it.  A stale result listed in :data:`PENDING` (``paper_results/checks/
pending_regeneration.json``: result → make target and the reason it was not
regenerated at the commit that changed it) is reported as *pending* instead — printed
on every check, marked stale in the report — and does not fail the check; a listed
result that is fresh again fails it until its entry is removed, so the list can only
shrink.

A check whose reference is missing fails (``make check-reference`` records it),
except checks marked ``reference_optional`` (those of components still landing),
which are reported as skipped until their reference exists.  References are
recorded only for committed code: a check that ``requires`` a module whose package
git does not track, or that has uncommitted changes, gets no reference entry.
"""

from __future__ import annotations

import concurrent.futures as cf
import json
import math
import os
import tempfile
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from repro.errors import InputError, NotFoundError, ReproError
from repro.results.runinfo import jsonable

#: Committed references, relative to the repository root.
REFERENCE = Path("paper_results") / "checks" / "reference.json"

#: Stale committed results acknowledged as pending regeneration (module docstring):
#: ``{"paper_results/<dir>/run.json": {"target": "make ...", "reason": "..."}}``.
PENDING = Path("paper_results") / "checks" / "pending_regeneration.json"


class CheckError(ReproError):
    """An extractor could not read what it needs from a quick run (layout changed)."""


# --------------------------------------------------------------------------- outputs

@dataclass
class Output:
    """What one quick run (experiment or probe) produced.

    Attributes:
        source: experiment or probe name.
        directory: its results directory (``<out>/paper_results/<slug>_quick``;
            for a probe ``<out>/probes``).
        summary: ``run.json["extra"]`` (the experiment's summary) or the probe's dict.
        run: the whole ``run.json`` (provenance), ``{}`` for a probe.
        wall_time_s: wall time of the run [s].
    """

    source: str
    directory: Path
    summary: dict[str, Any]
    run: dict[str, Any] = field(default_factory=dict)
    wall_time_s: float = float("nan")

    def get(self, *keys: str) -> Any:
        """A (nested) entry of the summary; raises :class:`CheckError` naming the missing key."""
        d: Any = self.summary
        for k in keys:
            if not isinstance(d, dict) or k not in d:
                have = sorted(d) if isinstance(d, dict) else type(d).__name__
                raise CheckError(f"{self.source}: summary entry {'.'.join(keys)!r} missing "
                                 f"(at {k!r}; available: {have})")
            d = d[k]
        return d

    def table(self, *columns: str, name: str | None = None) -> pd.DataFrame:
        """The CSV of the run holding all ``columns`` (``name``: that file only).

        Experiments rename files over time; looking a table up by its columns
        keeps the checks about the numbers.  A run whose summary has a ``table``
        entry (the ablations: ``paper_results/ablations_quick/<name>.csv``) is
        searched there too.
        """
        files = [self.directory / name] if name else sorted(self.directory.glob("*.csv"))
        if not name and isinstance(self.summary.get("table"), str):
            files.append(Path(self.summary["table"]))    # a run naming its table elsewhere
        for f in files:
            if not f.exists():
                continue
            head = pd.read_csv(f, nrows=0).columns
            if all(c in head for c in columns):
                return pd.read_csv(f)
        raise CheckError(f"{self.source}: no table in {self.directory} has the columns "
                         f"{list(columns)} (files: {[f.name for f in files]})")


# --------------------------------------------------------------------------- checks

@dataclass(frozen=True)
class Check:
    """One accuracy check (data).

    Attributes:
        name: unique, ``<experiment>/<what>``.
        experiment: the experiment (``repro list``) or probe (:data:`PROBES`) it reads.
        extract: quick-run :class:`Output` -> value (float, int, bool, str, list or dict).
        comparison: a key of :data:`COMPARISONS`.
        tolerance: its tolerance (a number; a pair for ``band``; unused by ``equal``).
        what: what the value is, with its unit.
        requires: a module that must be importable (else the check is skipped and says so).
        reference_optional: skip (with a note) instead of failing when the reference
            file has no entry for the check yet.
    """

    name: str
    experiment: str
    extract: Callable[[Output], Any]
    comparison: str
    tolerance: Any = 0.0
    what: str = ""
    requires: str | None = None
    reference_optional: bool = False


@dataclass
class CheckResult:
    """Outcome of one check; ``message`` says what moved (empty when it passed)."""

    name: str
    experiment: str
    comparison: str
    tolerance: Any
    reference: Any
    value: Any
    passed: bool
    skipped: bool = False
    message: str = ""

    def as_row(self) -> dict[str, Any]:
        """The result as a table row (check, experiment, status, comparison, values)."""
        return {"check": self.name, "experiment": self.experiment,
                "status": "skipped" if self.skipped else ("pass" if self.passed else "FAIL"),
                "comparison": self.comparison, "tolerance": _short(self.tolerance),
                "reference": _short(self.reference), "value": _short(self.value)}


def _short(x: Any, n: int = 60) -> str:
    if isinstance(x, float):
        s = f"{x:.6g}"
    elif isinstance(x, (dict, list, tuple)):
        s = json.dumps(x, default=str)
    else:
        s = str(x)
    return s if len(s) <= n else s[: n - 3] + "..."


def _num(x: Any) -> float:
    if isinstance(x, bool) or not isinstance(x, (int, float, np.integer, np.floating)):
        raise CheckError(f"expected a number, got {x!r}")
    return float(x)


def _moved(what: str, ref: Any, val: Any) -> str:
    """'<what> moved from R to V (change D, P %)'."""
    if ref is None:
        return f"{what} is {_short(val, 200)} (no reference recorded)"
    try:
        r, v = _num(ref), _num(val)
    except CheckError:
        return f"{what} changed from {_short(ref, 200)} to {_short(val, 200)}"
    d = v - r
    pct = f", {100 * d / abs(r):+.3g} %" if r != 0 and math.isfinite(r) else ""
    return f"{what} moved from {r:.6g} to {v:.6g} (change {d:+.3g}{pct})"


def _diff_entries(ref: Any, val: Any, path: str = "") -> list[str]:
    """Entry-by-entry differences of two JSON-like values."""
    if isinstance(ref, dict) and isinstance(val, dict):
        out = []
        for k in sorted(set(ref) | set(val), key=str):
            p = f"{path}.{k}" if path else str(k)
            if k not in val:
                out.append(f"{p}: {_short(ref[k])} -> (missing)")
            elif k not in ref:
                out.append(f"{p}: (new) -> {_short(val[k])}")
            else:
                out.extend(_diff_entries(ref[k], val[k], p))
        return out
    if isinstance(ref, list) and isinstance(val, list) and not _same(ref, val):
        gone = [x for x in ref if x not in val]
        new = [x for x in val if x not in ref]
        if gone or new:
            return [f"{path or 'list'}: lost {gone}, gained {new}"]
        return [f"{path or 'list'}: order changed {ref} -> {val}"]
    if not _same(ref, val):
        return [f"{path or 'value'}: {_moved('', ref, val).strip()}"]
    return []


def _same(a: Any, b: Any) -> bool:
    if isinstance(a, float) or isinstance(b, float):
        try:
            fa, fb = float(a), float(b)
        except (TypeError, ValueError):
            return False
        return fa == fb or (math.isnan(fa) and math.isnan(fb))
    return a == b


def _cmp_equal(v, r, tol, what):
    diffs = _diff_entries(r, v)
    return None if not diffs else f"{what} changed: " + "; ".join(diffs)


def _cmp_abs(v, r, tol, what):
    v, r = _num(v), _num(r)
    ok = math.isfinite(v) and abs(v - r) <= tol
    return None if ok else f"{_moved(what, r, v)}; allowed |change| <= {tol:g}"


def _cmp_rel(v, r, tol, what):
    v, r = _num(v), _num(r)
    ok = math.isfinite(v) and abs(v - r) <= tol * abs(r)
    return None if ok else (f"{_moved(what, r, v)}; allowed |change| <= {100 * tol:g} % "
                            "of the reference")


def _cmp_at_most(v, r, tol, what):
    v = _num(v)
    ok = math.isfinite(v) and v <= tol
    return None if ok else f"{_moved(what, r, v)}; must stay <= {tol:g}"


def _cmp_at_least(v, r, tol, what):
    v = _num(v)
    ok = math.isfinite(v) and v >= tol
    return None if ok else f"{_moved(what, r, v)}; must stay >= {tol:g}"


def _cmp_band(v, r, tol, what):
    v = _num(v)
    lo, hi = tol
    ok = math.isfinite(v) and lo <= v <= hi
    return None if ok else f"{_moved(what, r, v)}; must stay in [{lo:g}, {hi:g}]"


def _cmp_all_true(v, r, tol, what):
    if not isinstance(v, dict):
        raise CheckError(f"all_true needs a dict of booleans, got {type(v).__name__}")
    false = [k for k, x in v.items() if not bool(x)]
    keys = [] if r is None or set(r) == set(v) else [
        f"entries changed: lost {sorted(set(r) - set(v))}, gained {sorted(set(v) - set(r))}"]
    if not false and not keys:
        return None
    return f"{what}: " + "; ".join([f"false for {false}"] * bool(false) + keys)


def _cmp_is_true(v, r, tol, what):
    return None if v is True else f"{what} is {_short(v)} (reference: {_short(r)}); must be true"


def _cmp_not_above(v, r, tol, what):
    v, r = _num(v), _num(r)
    rel, atol = tol
    lim = r * (1.0 + rel) + atol
    ok = math.isfinite(v) and v <= lim
    return None if ok else (f"{_moved(what, r, v)}; must stay <= {lim:.6g} "
                            f"(reference × {1 + rel:g} + {atol:g})")


#: comparison name -> f(value, reference, tolerance, what) -> None (pass) or the failure message
COMPARISONS: dict[str, Callable[[Any, Any, Any, str], str | None]] = {
    "equal": _cmp_equal, "abs": _cmp_abs, "rel": _cmp_rel, "at_most": _cmp_at_most,
    "at_least": _cmp_at_least, "band": _cmp_band, "all_true": _cmp_all_true,
    "is_true": _cmp_is_true, "not_above_reference": _cmp_not_above,
}
#: comparisons that need a reference value
NEEDS_REFERENCE = {"equal", "abs", "rel", "not_above_reference"}


def evaluate(check: Check, output: Output | None, reference: dict | None) -> CheckResult:
    """Extract the value of ``check`` from ``output`` and compare it with ``reference``.

    ``reference`` is the check's entry of the reference file (``None`` if absent).
    """
    ref = None if reference is None else reference.get("value")
    base = dict(name=check.name, experiment=check.experiment, comparison=check.comparison,
                tolerance=check.tolerance, reference=ref)
    if check.comparison not in COMPARISONS:
        raise NotFoundError("comparison", check.comparison, COMPARISONS)
    if output is None:
        return CheckResult(**base, value=None, passed=False,
                           message=f"{check.name}: {check.experiment} produced no output")
    try:
        value = jsonable(check.extract(output))
    except (CheckError, KeyError, IndexError, ValueError) as exc:
        return CheckResult(**base, value=None, passed=False,
                           message=f"{check.name}: cannot extract {check.what or 'the value'} "
                                   f"from the quick run of {check.experiment}: {exc}")
    if check.comparison in NEEDS_REFERENCE and reference is None:
        if check.reference_optional:
            return CheckResult(**base, value=value, passed=True, skipped=True,
                               message=f"{check.name}: skipped (no reference yet; value now "
                                       f"{_short(value)}; `make check-reference` records it)")
        return CheckResult(**base, value=value, passed=False,
                           message=f"{check.name}: no reference value (run `make "
                                   "check-reference` after a deliberate change)")
    try:
        msg = COMPARISONS[check.comparison](value, ref, check.tolerance,
                                            check.what or check.name)
    except CheckError as exc:
        msg = str(exc)
    if reference is not None and reference.get("comparison", check.comparison) != check.comparison:
        msg = (msg + "; " if msg else "") + (
            f"reference was recorded for comparison {reference.get('comparison')!r}, the check "
            f"now uses {check.comparison!r}: regenerate the reference")
    return CheckResult(**base, value=value, passed=msg is None,
                       message="" if msg is None else f"{check.name} [{check.experiment}]: {msg}")



# --------------------------------------------------------------------------- probes

def probe_bernstein_containment(seed: int = 20101) -> dict[str, Any]:
    """Bernstein enclosures (Eq. 5) of random polynomials versus their exact ranges.

    Orders 1-10, intervals [0, dt] and [-dt/2, dt/2] (midpoint expansion), dt in
    [0.01, 2] s.  Exact range: endpoints and the real roots of the derivative
    (``numpy.polynomial``, independent of :mod:`repro.bounds.bernstein`).

    Returns:
        worst containment violation (exact range outside the enclosure) relative
        to the range (must be ~0: rounding only), mean relative excess over the
        cases with an interior extremum (where the enclosure is not exact), counts.
    """
    from repro.bounds.bernstein import enclosure

    rng = np.random.default_rng(seed)
    worst, excess, n = 0.0, [], 0
    for order in range(1, 11):
        for _ in range(40):
            dt = float(rng.uniform(0.01, 2.0))
            a = rng.normal(size=order + 1) / dt ** np.arange(order + 1)
            for lo, hi in ((0.0, dt), (-0.5 * dt, 0.5 * dt)):
                elo, ehi = enclosure(a, interval=(lo, hi))
                p = np.polynomial.Polynomial(a)
                r = p.deriv().roots() if order > 1 else np.array([])
                r = r[np.abs(r.imag) <= 1e-12].real
                cand = np.concatenate([[lo, hi], r[(r > lo) & (r < hi)]])
                vals = p(cand)
                tlo, thi = float(vals.min()), float(vals.max())
                span = max(thi - tlo, 1e-300)
                worst = max(worst, (float(elo) - tlo) / span, (thi - float(ehi)) / span)
                if cand.size > 2:           # an interior extremum: Eq. 5 over-estimates
                    excess.append(((float(ehi) - thi) + (tlo - float(elo))) / span)
                n += 1
    return {"worst_violation_rel": max(worst, 0.0), "mean_excess_rel": float(np.mean(excess)),
            "cases": n, "cases_with_interior_extremum": len(excess), "seed": seed}


def probe_closed_form_pinv(seed: int = 7) -> dict[str, Any]:
    """The paper's closed form with β = α = 1 against the pseudo-inverse (after Eq. 15).

    On the quick bench-contact test set (HRP-2 3D stances and hrp2_2d planar
    stances, static and dynamic wrenches): max over problems of
    ‖F_closed − (−G⁺ D2)‖ / ‖G⁺ D2‖ with ``numpy.linalg.pinv`` of the grasp
    matrix (independent of the Cholesky path), and the same for a common
    β = 2.5 with α = 1 (the minimiser does not depend on a common scale).
    """
    from repro.contact import (
        Contact,
        closed_form,
        closed_form_2d,
        grasp_matrix,
        grasp_matrix_2d,
    )
    from repro.studies.bench_contact import build_test_set

    problems, _ = build_test_set(True, np.random.default_rng(seed))
    worst = {"pinv_3d": 0.0, "pinv_2d": 0.0, "common_beta_3d": 0.0}
    count = {"pinv_3d": 0, "pinv_2d": 0}
    for p in problems:
        if p.variant != "pinv":
            continue
        if p.planar:
            G = grasp_matrix_2d(p.contacts)
            F = closed_form_2d(p.contacts, p.wrench).reshape(-1)
            key = "pinv_2d"
        else:
            G = grasp_matrix(p.contacts)
            F = closed_form(p.contacts, p.wrench).reshape(-1)
            key = "pinv_3d"
        ref = -np.linalg.pinv(G) @ p.wrench
        worst[key] = max(worst[key], float(np.linalg.norm(F - ref) / np.linalg.norm(ref)))
        count[key] += 1
        if not p.planar:
            cs = [Contact(c.position, c.rotation, c.mu, 2.5, 1.0) for c in p.contacts]
            Fb = closed_form(cs, p.wrench).reshape(-1)
            worst["common_beta_3d"] = max(worst["common_beta_3d"],
                                          float(np.linalg.norm(Fb - ref) / np.linalg.norm(ref)))
    return {"max_rel_diff": worst, "problems": count, "seed": seed}


def probe_motion_2d(seed: int = 0) -> dict[str, Any]:
    """Quick 2D flexing motion: solve (IPOPT), verify densely (1 kHz) and certify.

    Uses :func:`repro.motion.pipeline.run_scenario` on the shipped
    ``2d-flexing`` scenario with its quick settings; returns the tidy row
    (status, cost, verified violations [N·m, rad, rad/s, N], drift [m],
    certificate verdict) and the scenario's tolerances.
    """
    return _probe_motion("2d-flexing", seed)


def _probe_motion(name: str, seed: int) -> dict[str, Any]:
    """The quick variant of shipped scenario ``name`` solved, verified densely and certified.

    Through :func:`repro.motion.pipeline.run_scenario`: its tidy row (with the
    closest sphere pair [m] of a 3D motion), the verification tolerances, the
    drift tolerance.
    """
    from repro.motion import pipeline, scenario
    from repro.verification.verify import TOLERANCES

    sc = scenario.shipped(name, quick=True)
    t0 = time.perf_counter()
    res = pipeline.run_scenario(sc, out_dir=None, seed=seed, certificate=True)
    row = jsonable(res.row())
    if "collision" in res.verification.margins:
        row["min_distance_m"] = -float(res.verification.margins["collision"])
    return {"row": row, "tolerances": dict(TOLERANCES),
            "drift_tolerance_m": sc.constraints["drift_tolerance"],
            "wall_time_s": time.perf_counter() - t0, "seed": seed}


def probe_flexing(seed: int = 0) -> dict[str, Any]:
    """Quick 3D flexing motion (paper Fig. 1): hrp2, the paper's taylor rows, coarse spline.

    The configuration of ``make flexing`` (the ``[quick]`` variant of
    ``flexing-hrp2``): IPOPT solve, dense 1 kHz verification with Pinocchio, the
    rigorous certificate, sphere-pair self-collision.  Returns the tidy row, the
    verification tolerances and the closest sphere pair [m].
    """
    return _probe_motion("flexing-hrp2", seed)


#: probe name -> function returning a dict (run like an experiment, in a worker)
PROBES: dict[str, Callable[[], dict[str, Any]]] = {
    "probe-bernstein": probe_bernstein_containment,
    "probe-closed-form-pinv": probe_closed_form_pinv,
    "probe-motion-2d": probe_motion_2d,
    "probe-flexing": probe_flexing,
}


# --------------------------------------------------------------------------- extractors

def _csv_rows(out: Output, *cols: str, **where: Any) -> pd.DataFrame:
    df = out.table(*cols, *where)
    for k, v in where.items():
        df = df[df[k] == v]
    if df.empty:
        raise CheckError(f"{out.source}: no row with {where}")
    return df


def _grid_under(out: Output, function: str, n: int) -> float:
    d = _csv_rows(out, "under_rel", "n_samples", method="grid", function=function)
    d = d[d["n_samples"] == n]
    if d.empty:
        raise CheckError(f"{out.source}: no grid row with N = {n} for {function}")
    return float(d["under_rel"].iloc[0])


def _success_pattern(out: Output) -> dict[str, float]:
    df = out.table("method", "success_rate", "feasible_problems")
    return {str(m): round(float(r), 6) for m, r in zip(df["method"], df["success_rate"],
                                                        strict=True)}


def _failing_problems(out: Output, method: str) -> list[str]:
    df = out.table("problem", "method", "success", "feasible")
    d = df[(df["method"] == method) & df["feasible"].astype(bool)]
    return sorted(d.loc[~d["success"].astype(bool), "problem"].astype(str))


def _slopes(out: Output, quantity: str) -> pd.Series:
    d = _csv_rows(out, "measured_slope", "expected_slope", quantity=quantity)
    d = d[np.isfinite(d["measured_slope"])]
    if d.empty:
        raise CheckError(f"{out.source}: no finite slope for {quantity}")
    return d["measured_slope"] - d["expected_slope"]


def _motion(out: Output, key: str) -> Any:
    return out.get("row", key)


def _motion_violations(out: Output, families=("position", "velocity", "friction",
                                               "unilaterality")) -> dict[str, bool]:
    """Per family: dense violation <= repro.verification.verify.TOLERANCES (from the probe)."""
    row, tol = out.get("row"), out.get("tolerances")
    cols = {"position": "viol_position_rad", "velocity": "viol_velocity_rad_s",
            "friction": "viol_friction_N", "unilaterality": "viol_unilaterality_N",
            "torque": "viol_torque_Nm"}
    return {fam: bool(np.isfinite(float(row[cols[fam]]))
                      and float(row[cols[fam]]) <= float(tol[fam])) for fam in families}


# --------------------------------------------------------------------------- the checks

def _bh(name, extract, comparison, tol, what):
    return Check(f"bspline-hull/{name}", "bspline-hull", extract, comparison, tol, what)


def _tg(name, extract, comparison, tol, what):
    return Check(f"taylor-vs-grid/{name}", "taylor-vs-grid", extract, comparison, tol, what)


def _bc(name, extract, comparison, tol, what):
    return Check(f"bench-contact/{name}", "bench-contact", extract, comparison, tol, what)


def _mo(name, extract, comparison, tol, what):
    return Check(f"probe-motion-2d/{name}", "probe-motion-2d", extract, comparison, tol, what,
                 requires="repro.motion.pipeline", reference_optional=True)


def _fx(name, extract, comparison, tol, what):
    return Check(f"probe-flexing/{name}", "probe-flexing", extract, comparison, tol, what,
                 requires="repro.motion.transcription")


def _cf(name, extract, comparison, tol, what):
    return Check(f"contact-forces/{name}", "contact-forces", extract, comparison, tol, what)


CHECKS: list[Check] = [
    # ---- component 1: convex hull (paper §1)
    _bh("hull-variants-solved", lambda o: o.get("all_hull_variants_solved"), "is_true", None,
        "every hull / refined-hull QP solved"),
    _bh("hull-position-violation", lambda o: o.get("hull_max_pos_violation_rad"), "at_most",
        1e-9, "true max position violation of the hull-constrained motion [rad]"),
    _bh("hull-velocity-violation", lambda o: o.get("hull_max_vel_violation_rad_s"), "at_most",
        1e-9, "true max velocity violation of the hull-constrained motion [rad/s]"),
    _bh("sampled-N5-violates-between-samples",
        lambda o: o.get("sampled_max_pos_violation_rad", "N5"), "at_least", 1e-3,
        "true max position violation with limits at 5 sampled times [rad]"),
    _bh("sampled-N20-violates-between-samples",
        lambda o: o.get("sampled_max_pos_violation_rad", "N20"), "at_least", 1e-4,
        "true max position violation with limits at 20 sampled times [rad]"),
    _bh("hull-price", lambda o: o.get("hull_objective_ratio"), "rel", 0.01,
        "hull objective / densest-sampling objective (price of the hull)"),
    _bh("refinement-slope-position", lambda o: o.get("hull_gap_slopes", "degree3_derivative0"),
        "band", (1.7, 2.3), "log-log slope of the hull gap vs knot spacing (position)"),
    _bh("refinement-slope-velocity", lambda o: o.get("hull_gap_slopes", "degree3_derivative1"),
        "band", (1.7, 2.3), "log-log slope of the hull gap vs knot spacing (velocity)"),
    _bh("hull-only-infeasible-n-ctrl", lambda o: o.get("n_ctrl_hull_failed_refined3_solved"),
        "equal", None, "n_ctrl where the hull QP fails but the 3-level refined hull solves"),
    # ---- component 2: Taylor-Bernstein bounds (Eqs. 2-5)
    _tg("taylor-model-never-misses", lambda o: o.get("taylor_model_worst_under_rel"),
        "at_most", 0.0, "worst under-estimation of the extrema by Taylor models (rel. range)"),
    _tg("taylor-model-miss-rate-arm2", lambda o: o.get("miss_arm2_taylor_model_max"),
        "at_most", 0.0, "Taylor-model miss rate, arm2 (fraction of violating trajectories)"),
    _tg("taylor-model-miss-rate-arm3", lambda o: o.get("miss_arm3_taylor_model_max"),
        "at_most", 0.0, "Taylor-model miss rate, arm3"),
    _tg("grid-N20-misses-arm2", lambda o: _grid_under(o, "arm2", 20), "at_least", 1e-3,
        "grid (N = 20) under-estimation of the arm2 torque extrema (rel. range)"),
    _tg("grid-N20-misses-arm3", lambda o: _grid_under(o, "arm3", 20), "at_least", 1e-3,
        "grid (N = 20) under-estimation of the arm3 torque extrema (rel. range)"),
    _tg("grid-miss-rate-arm2", lambda o: o.get("miss_arm2_grid_min"), "at_least", 0.02,
        "smallest grid miss rate on arm2 (limits just below the true peak)"),
    _tg("paper-bound-misses", lambda o: o.get("taylor_configs_missing"), "rel", 0.15,
        "number of Taylor-Bernstein (paper) configurations that under-estimate"),
    _tg("paper-bound-n4-k16", lambda o: o.get("taylor_n4_k16_worst_under_rel"), "rel", 0.05,
        "worst under-estimation of Taylor-Bernstein with order >= 4, >= 16 intervals"),
    _tg("bernstein-exact-on-polynomial", lambda o: o.get("polynomial_exact_worst_under_rel"),
        "at_most", 1e-12, "Eq. 5 on an exact (degree-6) Taylor polynomial: under-estimation"),
    _tg("bernstein-excess-slopes-min", lambda o: float(_slopes(o, "bernstein_excess").min()),
        "band", (-0.3, 0.3), "min (measured − expected 2) slope of the Bernstein excess"),
    _tg("bernstein-excess-slopes-max", lambda o: float(_slopes(o, "bernstein_excess").max()),
        "band", (-0.3, 0.3), "max (measured − expected 2) slope of the Bernstein excess"),
    _tg("taylor-truncation-slopes", lambda o: float(_slopes(o, "taylor_truncation").abs().max()),
        "at_most", 0.6, "max |measured − (n + 1)| slope of the Taylor truncation error"),
    Check("probe-bernstein/enclosure-contains-range", "probe-bernstein",
          lambda o: o.get("worst_violation_rel"), "at_most", 1e-12,
          "worst part of the exact polynomial range outside its Bernstein enclosure (rel.)"),
    Check("probe-bernstein/enclosure-excess", "probe-bernstein",
          lambda o: o.get("mean_excess_rel"), "rel", 0.01,
          "mean over-estimation by Bernstein enclosures with an interior extremum (rel.)"),
    # ---- ablations (issue 10): an entry per invariant of an ablation's quick run
    Check("ablation-bounds/taylor-model-never-misses", "ablation-bounds",
          lambda o: float(o.table("method", "worst_under_rel").query(
              "method == 'taylor_model'").worst_under_rel.max()), "at_most", 0.0,
          "worst under-estimation of the Taylor models over the ablation grid (rel. range)"),
    Check("ablation-bounds/paper-bound-misses", "ablation-bounds",
          lambda o: float(o.table("method", "worst_under_rel").query(
              "method == 'taylor'").worst_under_rel.max()), "rel", 0.05,
          "worst under-estimation of Taylor-Bernstein (paper) over the ablation grid"),
    # ---- certificates (Taylor models) on arm torques
    Check("bench-bounds/certify-proves-all", "bench-bounds",
          lambda o: int(o.table("proved", "violated", "undecided")[["violated", "undecided"]]
                        .to_numpy().sum()), "at_most", 0,
          "violated + undecided verdicts of certify (limits 5 % outside the range)"),
    # ---- component 3: contact forces (Eqs. 8-15)
    Check("probe-closed-form-pinv/3d", "probe-closed-form-pinv",
          lambda o: o.get("max_rel_diff", "pinv_3d"), "at_most", 1e-9,
          "max ‖F_closed − (−G⁺D2)‖/‖G⁺D2‖, β = α = 1, 3D test set"),
    Check("probe-closed-form-pinv/2d", "probe-closed-form-pinv",
          lambda o: o.get("max_rel_diff", "pinv_2d"), "at_most", 1e-9,
          "same on the planar (hrp2_2d) test set"),
    Check("probe-closed-form-pinv/common-beta", "probe-closed-form-pinv",
          lambda o: o.get("max_rel_diff", "common_beta_3d"), "at_most", 1e-9,
          "common β = 2.5, α = 1 versus the pseudo-inverse (3D)"),
    _bc("success-pattern", _success_pattern, "equal", None,
        "success rate per method on the quick test set"),
    _bc("closed-form-failing-problems", lambda o: _failing_problems(o, "closed_form"), "equal",
        None, "feasible problems where the closed form violates Eq. 8"),
    _bc("sound-certificates", lambda o: o.get("false_certificates_sound"), "at_most", 0,
        "false Eq. 8 certificates of the sound methods"),
    _bc("unsound-certificates-detected", lambda o: o.get("false_certificates_unsound"),
        "at_least", 1, "false certificates of the deliberately unsound variants"),
    _bc("closed-form-support-fraction", lambda o: o.get("min_unilateral_fraction"), "rel", 0.02,
        "smallest fraction of the feasible CoM region where the closed form pushes"),
    _cf("motion-samples-violating-eq8", lambda o: o.get("closed_form_samples_violating_eq8"),
        "abs", 2, "flexing-like motion: samples where the closed form violates Eq. 8"),
    _cf("exact-cone-solves-motion",
        lambda o: o.get("socp_solved") == o.get("motion_samples"), "is_true", None,
        "the exact-cone SOCP solves every motion sample"),
    _cf("hands-share-beta-range",
        lambda o: [round(o.get("hands_share_beta_0.01"), 4),
                   round(o.get("hands_share_beta_100"), 4)], "equal", None,
        "hands' vertical share at β_hands = 0.01 and 100 (closed form)"),
    # ---- models and dynamics
    Check("models/hrp2-mass", "models", lambda o: o.get("hrp2", "mass_kg"), "rel", 1e-6,
          "total mass of the HRP-2 reconstruction [kg]"),
    Check("models/posture-targets", "models",
          lambda o: max(float(v["max_target_residual_m"]) for v in o.summary.values()),
          "at_most", 1e-9, "worst key-posture task residual [m]"),
    Check("models/posture-com-margins", "models",
          lambda o: min(float(v["min_com_margin_m"]) for v in o.summary.values()),
          "at_least", 0.02, "smallest CoM margin inside the support polygon [m]"),
    Check("bench-dynamics/casadi-equals-numpy", "bench-dynamics",
          lambda o: o.get("casadi_vs_numpy_rel"), "at_most", 1e-12,
          "relative difference of the CasADi and numpy jet torques"),
    Check("bench-dynamics/chebyshev-accuracy", "bench-dynamics",
          lambda o: o.get("chebyshev_rel_error"), "rel", 0.2,
          "relative error of the Chebyshev torque path (vs dense evaluation)"),
    # ---- motion (issue 8): skipped while repro.motion is absent
    _mo("solve-succeeds", lambda o: bool(_motion(o, "success")), "is_true", None,
        "quick 2d-flexing solve reports success"),
    _mo("verified-hull-and-contact-families", _motion_violations, "all_true", None,
        "dense (1 kHz) position, velocity, friction and unilaterality violations within "
        "repro.verification.verify.TOLERANCES"),
    _mo("verified-torque-violation", lambda o: float(_motion(o, "viol_torque_Nm")),
        "not_above_reference", (1.0, 1e-6), "dense (1 kHz) torque-limit violation [N·m]"),
    _mo("verified-contact-drift", lambda o: float(_motion(o, "drift_m")),
        "not_above_reference", (1.0, 1e-6), "dense (1 kHz) contact drift [m]"),
    _mo("certificate", lambda o: str(_motion(o, "certificate")), "equal", None,
        "certificate verdict of the torque limits (repro.bounds.certify)"),
    _mo("verdict", lambda o: str(_motion(o, "verdict")), "equal", None,
        "the one verdict of the motion (pass, or fail: the failing families; issue 16)"),
    # ---- the 3D flexing motion (issue 9, paper Fig. 1): the make-flexing configuration
    _fx("solve-succeeds", lambda o: bool(_motion(o, "success")), "is_true", None,
        "quick hrp2 flexing solve (taylor, coarse spline) reports success"),
    _fx("verified-torque-position-velocity-unilaterality",
        lambda o: _motion_violations(o, ("torque", "position", "velocity", "unilaterality")),
        "all_true", None, "dense (1 kHz) violations within repro.verification.verify.TOLERANCES "
        "(no torque limit is active on hrp2)"),
    _fx("verified-friction", lambda o: float(_motion(o, "viol_friction_N")),
        "not_above_reference", (1.0, 1e-3), "dense (1 kHz) friction violation on the exact "
        "cone [N] (the Taylor polynomial of the closed-form forces is held, not the true "
        "forces: not zero)"),
    _fx("verified-contact-drift", lambda o: float(_motion(o, "drift_m")),
        "not_above_reference", (1.0, 1e-6), "dense (1 kHz) contact drift [m]"),
    _fx("no-self-collision", lambda o: float(_motion(o, "min_distance_m")), "at_least", 0.0,
        "closest sphere pair over the dense samples [m] (negative = penetration)"),
    _fx("certificate", lambda o: str(_motion(o, "certificate")), "equal", None,
        "certificate verdict of the torque limits (repro.bounds.certify)"),
    _fx("verdict", lambda o: str(_motion(o, "verdict")), "equal", None,
        "the one verdict of the motion (pass, or fail: the failing families; issue 16)"),
    # ---- robustness (issue 17): the quick grid (2d-flexing base, mu 0.2, mu 0.8)
    Check("robustness/passed-by-variant", "robustness", lambda o: o.get("passed_by_variant"),
          "equal", None, "solved and verified (suite tolerances) per perturbed variant",
          requires="repro.motion.diagnosis", reference_optional=True),
    Check("robustness/failures-diagnosed", "robustness", lambda o: o.get("failures_diagnosed"),
          "is_true", None, "every failed solve of the grid carries its elastic diagnosis",
          requires="repro.motion.diagnosis", reference_optional=True),
]


def register(check: Check) -> None:
    """Add a check (later issues); names must be unique."""
    if any(c.name == check.name for c in CHECKS):
        raise InputError(f"check {check.name!r} already exists")
    CHECKS.append(check)


def select(patterns: list[str] | None = None) -> list[Check]:
    """Checks whose name or experiment contains one of ``patterns`` (all when None/empty)."""
    if not patterns:
        return list(CHECKS)
    out = [c for c in CHECKS if any(p in c.name or p == c.experiment for p in patterns)]
    if not out:
        raise NotFoundError("check", ", ".join(patterns), [c.name for c in CHECKS])
    return out


def available(check: Check) -> str | None:
    """None when the check can run, else why it is skipped."""
    if check.requires is None:
        return None
    import importlib.util
    try:
        found = importlib.util.find_spec(check.requires) is not None
    except ModuleNotFoundError:
        found = False
    return None if found else f"{check.requires} is not importable (not landed yet)"


# --------------------------------------------------------------------------- running

def _run_one(source: str, out: str) -> dict[str, Any]:
    """Worker: run one experiment quick (or one probe) under ``out``; its Output as a dict."""
    from repro import studies

    t0 = time.perf_counter()
    if source in PROBES:
        summary = jsonable(PROBES[source]())
        d = Path(out) / "probes"
        d.mkdir(parents=True, exist_ok=True)
        (d / f"{source}.json").write_text(json.dumps(summary, indent=2, default=str) + "\n")
        return {"source": source, "directory": str(d), "summary": summary, "run": {},
                "wall_time_s": time.perf_counter() - t0}
    studies.run(source, out=out, quick=True, show_progress=False)
    record = studies.run_json_path(source, out, quick=True)
    d = record.parent
    run = json.loads(record.read_text())
    return {"source": source, "directory": str(d), "summary": run.get("extra", {}), "run": run,
            "wall_time_s": time.perf_counter() - t0}


def run_sources(sources: list[str], out: Path, jobs: int = 1,
                log: Callable[[str], None] | None = None) -> tuple[dict[str, Output], dict]:
    """Run the quick experiments / probes ``sources`` under ``out`` (``jobs`` processes).

    Returns:
        ({source: Output}, {source: error message}) — a run that raises is
        reported, never silently dropped.
    """
    from repro import studies

    known = set(studies.names()) | set(PROBES)
    for s in sources:
        if s not in known:
            raise NotFoundError("experiment or probe", s, sorted(known))
    outputs: dict[str, Output] = {}
    errors: dict[str, str] = {}
    log = log or (lambda s: None)
    if jobs <= 1:
        results = []
        for s in sources:
            log(f"running {s} (quick)")
            try:
                results.append(_run_one(s, str(out)))
            except Exception as exc:  # noqa: BLE001  (reported as a failed source)
                errors[s] = f"{type(exc).__name__}: {exc}"
    else:
        results = []
        with cf.ProcessPoolExecutor(max_workers=jobs) as pool:
            futs = {pool.submit(_run_one, s, str(out)): s for s in sources}
            for f in cf.as_completed(futs):
                s = futs[f]
                try:
                    results.append(f.result())
                    log(f"done {s} ({results[-1]['wall_time_s']:.1f} s)")
                except Exception as exc:  # noqa: BLE001
                    errors[s] = f"{type(exc).__name__}: {exc}"
    for r in results:
        outputs[r["source"]] = Output(r["source"], Path(r["directory"]), r["summary"], r["run"],
                                      r["wall_time_s"])
    return outputs, errors


def _sources_of(checks: list[Check]) -> list[str]:
    # longest first, so a pool of 2 finishes early
    order = ["probe-motion-2d", "taylor-vs-grid", "bench-contact", "bench-dynamics",
             "contact-forces", "bspline-hull", "models", "probe-closed-form-pinv",
             "ablation-bounds", "bench-bounds", "probe-bernstein"]
    srcs = list(dict.fromkeys(c.experiment for c in checks))
    return sorted(srcs, key=lambda s: order.index(s) if s in order else len(order))


def load_reference(path: Path) -> dict[str, Any]:
    """The reference file (``{"checks": {}}`` when it does not exist)."""
    path = Path(path)
    if not path.exists():
        return {"checks": {}}
    return json.loads(path.read_text())


def run_checks(checks: list[Check], reference: dict[str, Any], out: Path | None = None,
               jobs: int = 1, log: Callable[[str], None] | None = None
               ) -> tuple[list[CheckResult], dict[str, Output], dict[str, str]]:
    """Run the sources of ``checks`` quick and evaluate every check against ``reference``."""
    runnable = [c for c in checks if available(c) is None]
    tmp = None
    if out is None:
        tmp = tempfile.TemporaryDirectory(prefix="repro-check-")
        out = Path(tmp.name)
    try:
        outputs, errors = run_sources(_sources_of(runnable), Path(out), jobs, log)
        results = []
        refs = reference.get("checks", {})
        for c in checks:
            why = available(c)
            if why is not None:
                results.append(CheckResult(c.name, c.experiment, c.comparison, c.tolerance,
                                           refs.get(c.name, {}).get("value"), None, True, True,
                                           f"{c.name}: skipped ({why})"))
                continue
            r = evaluate(c, outputs.get(c.experiment), refs.get(c.name))
            if c.experiment in errors:
                r.message = f"{c.name}: {c.experiment} failed: {errors[c.experiment]}"
            results.append(r)
        return results, outputs, errors
    finally:
        if tmp is not None:
            tmp.cleanup()


def reference_record(results: list[CheckResult], outputs: dict[str, Output],
                     checks: list[Check]) -> dict[str, Any]:
    """The reference file content: every check's value now, with the run provenance."""
    from repro.results.runinfo import environment, git_commit, package_versions

    by = {c.name: c for c in checks}
    entries = {}
    for r in results:
        c = by[r.name]
        if r.value is None or (r.skipped and not c.reference_optional):
            continue
        if c.requires is not None and not _tracked(c.requires):
            continue            # never record a reference for code that is not committed
        entries[r.name] = {"experiment": c.experiment, "what": c.what,
                           "comparison": c.comparison, "tolerance": jsonable(c.tolerance),
                           "value": r.value}
    sources = {}
    for s, o in sorted(outputs.items()):
        sources[s] = {"wall_time_s": round(o.wall_time_s, 2),
                      "seed": o.run.get("seed", o.summary.get("seed")),
                      "config": o.run.get("config"), "git_commit": o.run.get("git_commit")}
    import datetime as _dt
    return {
        "generated_by": "make check-reference (repro check --write-reference); never edit by hand",
        "date": _dt.datetime.now(_dt.UTC).isoformat(timespec="seconds"),
        "git_commit": git_commit(), "environment": environment(), "versions": package_versions(),
        "sources": sources, "checks": entries,
    }


def _tracked(module: str) -> bool:
    """Whether the package of ``module`` is committed and unmodified (git).

    References are recorded only for code that CI will run.
    """
    import importlib.util
    import subprocess

    spec = importlib.util.find_spec(module)
    if spec is None or spec.origin is None:
        return False
    path = Path(spec.origin)
    try:
        tracked = subprocess.run(["git", "ls-files", "--error-unmatch", path.name],
                                 cwd=path.parent, capture_output=True, timeout=10)
        dirty = subprocess.run(["git", "status", "--porcelain", "--", "."], cwd=path.parent,
                               capture_output=True, text=True, timeout=10)
    except (OSError, subprocess.SubprocessError):
        return False
    return tracked.returncode == 0 and dirty.returncode == 0 and not dirty.stdout.strip()


def write_reference(path: Path, record: dict[str, Any]) -> Path:
    """Write the reference JSON and its markdown twin (``reference.md``)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(record, indent=2, default=str) + "\n")
    rows = [{"check": k, "experiment": v["experiment"], "comparison": v["comparison"],
             "tolerance": _short(v["tolerance"]), "reference": _short(v["value"], 80),
             "what": v["what"]} for k, v in record["checks"].items()]
    from repro.results.tables import to_markdown
    md = ["# CI accuracy checks: quick-run references", "",
          f"Generated by `make check-reference` on {record['date']} at commit "
          f"`{record['git_commit']}` ({record['environment']['cpu']}, "
          f"{record['environment']['cores']} cores); never edit by hand.  `make check` re-runs "
          "the quick experiments and compares each value with its reference.", "",
          to_markdown(pd.DataFrame(rows)), "",
          "Quick-run wall times [s]: " + ", ".join(
              f"{s} {v['wall_time_s']:g}" for s, v in record["sources"].items()), ""]
    path.with_suffix(".md").write_text("\n".join(md))
    return path


def config_drift(reference: dict[str, Any], outputs: dict[str, Output]) -> list[str]:
    """Experiments whose quick configuration differs from the one of the reference."""
    notes = []
    for s, o in outputs.items():
        ref = reference.get("sources", {}).get(s, {}).get("config")
        now = o.run.get("config")
        if ref is not None and now is not None and jsonable(ref) != jsonable(now):
            keys = sorted(k for k in set(ref) | set(now) if ref.get(k) != now.get(k))
            notes.append(f"{s}: quick configuration changed since the reference ({keys})")
    return notes


def staleness(root: Path | None = None) -> dict[str, list[str]]:
    """Committed results whose fingerprints differ from the tree at ``root`` (the repository).

    Returns ``{paper_results/<dir>/run.json: [why, ...]}`` (empty when every result is
    fresh); see :func:`repro.results.fingerprint.stale_results`.
    """
    from repro.results.fingerprint import ROOT, stale_results

    return stale_results(ROOT if root is None else Path(root))


def pending_regeneration(root: Path | None = None) -> dict[str, dict[str, str]]:
    """The acknowledged stale results (:data:`PENDING`; empty when the file is absent).

    Raises:
        InputError: the file is not a JSON object of ``{result: {target, reason}}``.
    """
    from repro.errors import InputError
    from repro.results.fingerprint import ROOT

    path = (ROOT if root is None else Path(root)) / PENDING
    if not path.is_file():
        return {}
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise InputError(f"{PENDING}: not readable JSON ({exc})") from exc
    if not isinstance(data, dict):
        raise InputError(f"{PENDING}: a JSON object of result -> {{target, reason}} expected")
    for k, v in data.items():
        if not (isinstance(v, dict) and isinstance(v.get("target"), str)
                and isinstance(v.get("reason"), str)):
            raise InputError(f"{PENDING}: entry {k!r} needs string fields 'target' and "
                             "'reason'")
    return data


def split_staleness(stale: dict[str, list[str]], pending: dict[str, dict[str, str]]
                    ) -> tuple[dict[str, list[str]], dict[str, list[str]], list[str]]:
    """(stale and not acknowledged, stale and pending, listed as pending but fresh)."""
    bad = {k: v for k, v in stale.items() if k not in pending}
    ack = {k: v for k, v in stale.items() if k in pending}
    fresh = sorted(k for k in pending if k not in stale)
    return bad, ack, fresh


def report_staleness(stale: dict[str, list[str]], printer: Callable[[str], None],
                     pending: dict[str, dict[str, str]] | None = None) -> int:
    """Print one line per stale committed result (what changed); the number of failures.

    A stale result listed in ``pending`` gets a PENDING line (its target and reason) and
    does not count; an unlisted one a FAIL line; a listed result that is fresh a FAIL line
    (remove its entry).
    """
    pending = pending or {}
    bad, ack, fresh = split_staleness(stale, pending)
    for rel, why in bad.items():
        printer(f"FAIL: stale result {rel}: " + "; ".join(why)
                + " — regenerate it (its make target)")
    for rel, why in ack.items():
        p = pending[rel]
        printer(f"PENDING: stale result {rel} (`{p['target']}`; not regenerated: "
                f"{p['reason']}): " + "; ".join(why[:2]) + (" ..." if len(why) > 2 else ""))
    for rel in fresh:
        printer(f"FAIL: {rel} is listed in {PENDING} but matches the tree: remove its entry")
    return len(bad) + len(fresh)


def main(patterns: list[str] | None = None, reference_path: Path | str | None = None,
         write: bool = False, out: Path | str | None = None, jobs: int | None = None,
         list_only: bool = False, printer: Callable[[str], None] = print,
         stale_only: bool = False, root: Path | str | None = None) -> int:
    """The ``repro check`` command; returns the exit code (0 all pass, 1 a check failed).

    Args:
        patterns: check names or experiments to run (default: all).
        reference_path: the reference file (default: the committed one).
        write: record the current values as the reference.
        out: keep the quick runs here (default: a temporary directory).
        jobs: worker processes for the quick runs.
        list_only: list the selected checks without running them.
        printer: where the report lines go.
        stale_only: only compare the committed results' fingerprints with the tree.
        root: repository root whose committed results are checked for staleness
            (default: this one).
    """
    from repro.results.tables import to_markdown

    # the staleness of the committed results is part of the full check (no selection)
    stale = staleness(None if root is None else Path(root)) \
        if (stale_only or not patterns) and not list_only else {}
    if not list_only:
        from repro.results.runinfo import lock_info
        lock = lock_info()
        if lock["matches"] is False:
            printer(f"note: the installed environment differs from {lock['file']} "
                    f"({len(lock['differences'])} packages: "
                    + "; ".join(lock["differences"][:5]) + ") — `make venv` installs the locked "
                    "versions; results made here record the differences")
    pending = pending_regeneration(None if root is None else Path(root)) \
        if (stale_only or not patterns) and not list_only else {}
    if stale_only:
        n_bad = report_staleness(stale, printer, pending)
        n_ack = len(split_staleness(stale, pending)[1])
        printer(f"{len(stale)} stale committed result(s), {n_ack} of them pending "
                "regeneration" if stale else
                "every committed result matches the tree (code, scenarios, data)")
        return 1 if n_bad else 0
    checks = select(patterns)
    if list_only:
        printer(to_markdown(pd.DataFrame([{
            "check": c.name, "experiment": c.experiment, "comparison": c.comparison,
            "tolerance": _short(c.tolerance), "what": c.what} for c in checks])))
        return 0
    root = Path(__file__).resolve().parents[2]
    ref_path = Path(reference_path) if reference_path else root / REFERENCE
    reference = load_reference(ref_path)
    jobs = jobs or min(2, os.cpu_count() or 1)
    t0 = time.perf_counter()
    results, outputs, errors = run_checks(checks, reference, None if out is None else Path(out),
                                          jobs, log=lambda s: printer(f"  {s}"))
    printer(to_markdown(pd.DataFrame([r.as_row() for r in results])))
    for note in config_drift(reference, outputs):
        printer(f"note: {note} — regenerate with `make check-reference` if deliberate")
    for s, e in errors.items():
        printer(f"ERROR: {s} failed: {e}")
    failed = [r for r in results if not r.passed]
    for r in results:
        if r.skipped:
            printer(r.message)
    wall = time.perf_counter() - t0
    if write:
        # drifts from the old reference are what a new reference records; failures of the
        # invariant bounds (and runs that could not extract a value) block it
        bad = [r for r in failed if r.value is None or r.comparison not in NEEDS_REFERENCE]
        for r in failed:
            printer(("FAIL: " if r in bad else "updated: ") + r.message)
        if bad or errors:
            printer("reference NOT written: these checks fail on their own bounds or could not "
                    "run: " + ", ".join(r.name for r in bad) + (
                        f"; failed runs: {sorted(errors)}" if errors else ""))
            return 1
        record = reference_record(results, outputs, checks)
        if patterns and reference.get("checks"):
            # a partial re-record (``repro check NAME --write-reference``): the other
            # checks keep their references and sources
            record["checks"] = {**reference["checks"], **record["checks"]}
            record["sources"] = {**reference.get("sources", {}), **record["sources"]}
            record["partial_update"] = sorted(c.name for c in checks)
        write_reference(ref_path, record)
        printer(f"wrote {ref_path} ({len(record['checks'])} reference values, {wall:.0f} s)")
        return 0
    for r in failed:
        printer(f"FAIL: {r.message}")
    n_bad = report_staleness(stale, printer, pending)
    n_skip = sum(r.skipped for r in results)
    printer(f"{len(results) - len(failed) - n_skip} passed, {len(failed)} failed, "
            f"{n_skip} skipped in {wall:.0f} s; {len(stale)} stale committed result(s)")
    return 1 if failed or errors or n_bad else 0
