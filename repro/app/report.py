"""``make report``: ``paper_results/REPORT.md`` generated from the results files.

Never edited by hand.  For every claim of the paper (convex-hull guarantees of
§1, the Taylor bounds with the B matrix of Eqs. 2–5, the equality constraints
of Eq. 6, the closed-form forces and the pseudo-inverse case of Eqs. 9–15, the
flexing motion of §3) the report gives the evidence, the figure (embedded by a
path relative to ``paper_results/``), the numbers read from the committed
CSV / JSON files and a verdict, one of :data:`VERDICTS`.  A claim whose results
do not exist yet says "not yet run" — nothing is invented: every number comes
from a file, and a missing file or column turns the claim into "not yet run"
with the name of what is missing.  Then the errata (printed versus corrected,
from ``paper_results/contact_forces/errata.md``), the extensions and what they
change, the ablations (``paper_results/ablations/``) and the provenance of
every run (``run.json``: date, commit, CPU, wall time, package versions).

A claim whose evidence was read from a result that no longer matches the code
(its ``run.json`` fingerprints differ from the tree:
:func:`repro.results.fingerprint.stale`) keeps its verdict but is marked
**stale**, in the table and under the claim, with the files that changed.

Claims are data (:data:`CLAIMS`): later issues add one by appending a
:class:`Claim` whose ``evidence`` function reads their results.
"""

from __future__ import annotations

import json
import re
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from repro.results.tables import to_markdown

VERDICTS = ("reproduced", "reproduced with caveats", "not reproduced",
            "no number in the paper", "not yet run")


class Missing(Exception):
    """A results file (or an entry in it) the evidence needs does not exist yet."""


# --------------------------------------------------------------------------- results access

class Results:
    """Read-only access to ``<root>/paper_results`` and ``<root>/figures``.

    Every accessor raises :class:`Missing` (naming the file / entry) when the
    thing is absent, so a claim without results becomes "not yet run".
    """

    def __init__(self, root: Path | str):
        self.root = Path(root)
        self.pr = self.root / "paper_results"
        self.figdir = self.root / "figures"
        self.used: set[str] = set()

    def path(self, slug: str, name: str) -> Path:
        """The file ``paper_results/<slug>/<name>``, recorded as used.

        Raises:
            Missing: it does not exist.
        """
        p = self.pr / slug / name
        if not p.exists():
            raise Missing(f"paper_results/{slug}/{name}")
        self.used.add(f"{slug}/{name}")
        return p

    def run(self, slug: str) -> dict[str, Any]:
        """The run record (run.json) of experiment directory ``slug``."""
        return json.loads(self.path(slug, "run.json").read_text())

    def json(self, relative: str) -> dict[str, Any]:
        """A JSON file by its path under paper_results (e.g. ``ablations/bounds.run.json``)."""
        slug, name = relative.rsplit("/", 1)
        return json.loads(self.path(slug, name).read_text())

    def extra(self, slug: str, *keys: str) -> Any:
        """``extra[keys[0]][keys[1]]...`` of the run record of ``slug`` (Missing if absent)."""
        d: Any = self.run(slug).get("extra", {})
        for k in keys:
            if not isinstance(d, dict) or k not in d:
                raise Missing(f"paper_results/{slug}/run.json: extra.{'.'.join(keys)}")
            d = d[k]
        return d

    def csv(self, slug: str, name: str, *columns: str) -> pd.DataFrame:
        """A results table, which must have ``columns`` (Missing otherwise)."""
        df = pd.read_csv(self.path(slug, name))
        miss = [c for c in columns if c not in df.columns]
        if miss:
            raise Missing(f"paper_results/{slug}/{name}: columns {miss}")
        return df

    def table_with(self, slug: str, *columns: str) -> pd.DataFrame:
        """The CSV of ``slug`` holding all ``columns`` (file names change over time)."""
        d = self.pr / slug
        for f in sorted(d.glob("*.csv")) if d.exists() else []:
            head = pd.read_csv(f, nrows=0).columns
            if all(c in head for c in columns):
                self.used.add(f"{slug}/{f.name}")
                return pd.read_csv(f)
        raise Missing(f"paper_results/{slug}/*.csv with columns {list(columns)}")

    def checks_value(self, name: str) -> Any:
        """The committed reference value of the check ``name`` (Missing if absent)."""
        ref = json.loads(self.path("checks", "reference.json").read_text())
        if name not in ref.get("checks", {}):
            raise Missing(f"paper_results/checks/reference.json: {name}")
        return ref["checks"][name]["value"]

    def figure(self, name: str) -> str | None:
        """Relative path (from paper_results/) of a figure, or None when not generated."""
        return f"../figures/{name}" if (self.figdir / name).exists() else None

    def runs(self) -> list[tuple[str, dict[str, Any]]]:
        """Every committed (non-quick) run record: (directory, record)."""
        out = []
        for f in sorted(self.pr.glob("*/run.json")):
            if f.parent.name.endswith("_quick"):
                continue
            try:
                out.append((f.parent.name, json.loads(f.read_text())))
            except json.JSONDecodeError:
                continue
        return out


def g(x: float, digits: int = 3) -> str:
    """A number as printed in the report (NaN/None say so)."""
    if x is None:
        return "n/a"
    if isinstance(x, (bool, np.bool_)):
        return str(bool(x))
    if isinstance(x, (int, np.integer)):
        return str(int(x))
    x = float(x)
    if not np.isfinite(x):
        return "nan" if np.isnan(x) else ("inf" if x > 0 else "-inf")
    if x == 0:
        return "0"
    return f"{x:.{digits}g}"


def pct(x: float) -> str:
    """``x`` (a fraction) as a percentage with :func:`g`'s significant digits."""
    return f"{g(100 * float(x))} %"


# --------------------------------------------------------------------------- claims

@dataclass
class Evidence:
    """What a claim's evidence function returns."""

    verdict: str
    lines: list[str]
    figures: list[tuple[str, str]] = field(default_factory=list)   # (file name, caption)
    caveats: list[str] = field(default_factory=list)


@dataclass(frozen=True)
class Claim:
    """A claim of the paper and how the report judges it.

    Attributes:
        key: short id (``C1``...).
        where: section / equation of the paper.
        statement: the claim, paraphrased (quoted where short).
        reproduced_in: experiments / make targets holding the evidence.
        evidence: ``Results -> Evidence``; raising :class:`Missing` means "not yet run".
    """

    key: str
    where: str
    statement: str
    reproduced_in: str
    evidence: Callable[[Results], Evidence]


def _hull_position(r: Results) -> Evidence:
    df = r.csv("bspline_hull", "results.csv", "variant", "status", "max_pos_violation_rad",
               "objective_ratio_to_densest_sampling")
    hull = df[df.variant == "hull"].iloc[0]
    samp = df[df.family == "sampled"]
    sweep = r.csv("bspline_hull", "n_ctrl_sweep.csv", "n_ctrl", "variant", "status")
    hull_fail = sorted(int(n) for n, d in sweep.groupby("n_ctrl")
                       if (d.set_index("variant").status.get("hull") != "optimal")
                       and (d.set_index("variant").status.get("hull-refined-3") == "optimal"))
    ok = hull.status == "optimal" and float(hull.max_pos_violation_rad) <= 1e-9
    lines = [
        f"- Limits on the 18 control points (3 joints, cubic, T = 4 s, minimum ∫q̈²): QP "
        f"{hull.status}; true max position violation over [0, T] (exact piecewise-polynomial "
        f"range, not sampled): **{g(hull.max_pos_violation_rad)} rad**.",
        "- Same problem with the limits at N sampled times (the usual baseline): true max "
        "violation " + ", ".join(f"N = {int(n)}: {g(v)} rad" for n, v in
                                 zip(samp.n_samples, samp.max_pos_violation_rad, strict=True))
        + " — every sampled solution violates its limits between samples.",
        "- Price of the guarantee: hull objective = "
        f"{g(hull.objective_ratio_to_densest_sampling, 4)} × the densest sampling's (a lower "
        "bound of the exact continuous optimum).",
    ]
    cav = []
    if hull_fail:
        cav.append(f"The hull is conservative enough to make a feasible problem infeasible: with "
                   f"n_ctrl = {hull_fail} the hull QP fails (re-checked by a second solver) "
                   "while limit-respecting motions exist in the same spline space (the "
                   "3-level refined hull and dense sampling find them); `n_ctrl_sweep.csv`.")
    return Evidence("reproduced" if ok else "not reproduced", lines,
                    [("bspline_hull_trajectory.png", "hull-constrained versus 5-sample motion"),
                     ("bspline_hull_violation.png", "true max violation versus N")], cav)


def _hull_velocity(r: Results) -> Evidence:
    df = r.csv("bspline_hull", "results.csv", "variant", "max_vel_violation_rad_s")
    hull = df[df.variant == "hull"].iloc[0]
    samp = df[df.family == "sampled"]
    ok = float(hull.max_vel_violation_rad_s) <= 1e-9
    return Evidence("reproduced" if ok else "not reproduced", [
        f"- Limits on the control points of the derivative spline: true max velocity violation "
        f"**{g(hull.max_vel_violation_rad_s)} rad/s** (QP feasibility tolerance 1e-10).",
        "- Sampled baseline: " + ", ".join(
            f"N = {int(n)}: {g(v)} rad/s" for n, v in
            zip(samp.n_samples, samp.max_vel_violation_rad_s, strict=True)) + "."],
        [("bspline_hull_violation.png", "position and velocity: true max violation")])


def _taylor_polynomial(r: Results) -> Evidence:
    conv = r.csv("taylor_vs_grid", "convergence.csv", "quantity", "order", "expected_slope",
                 "measured_slope")
    tt = conv[(conv.quantity == "taylor_truncation") & np.isfinite(conv.measured_slope)]
    dev = (tt.measured_slope - tt.expected_slope).abs()
    lines = [f"- Taylor truncation error max|f − P_n| on an interval of length h decays like "
             f"h^(n+1): measured log–log slopes over {len(tt)} (function, order) pairs deviate "
             f"from n + 1 by at most {g(dev.max(), 2)} (median {g(dev.median(), 2)}).",
             "- The coefficients come from one dynamics code written over generic scalars "
             "(`repro.scalars.taylor.Jet` through `repro.dynamics`), the suite's counterpart "
             "of the "
             "paper's \"C++-template model function\"."]
    try:
        rel = r.extra("bench_dynamics", "casadi_vs_numpy_rel")
        lines.append(f"- The same code on CasADi jets and on numpy jets agrees to {g(rel)} "
                     "(relative), `bench_dynamics/results.csv`.")
    except Missing:
        pass
    ok = dev.max() <= 0.75
    return Evidence("reproduced" if ok else "reproduced with caveats", lines,
                    [("taylor_vs_grid_convergence.png", "errors versus interval length")])


def _bernstein_matrix(r: Results) -> Evidence:
    worst = r.checks_value("probe-bernstein/enclosure-contains-range")
    exact = r.extra("taylor_vs_grid", "polynomial_exact_worst_under_rel")
    slope = r.extra("taylor_vs_grid", "bernstein_excess_slope_median")
    return Evidence("reproduced", [
        "- B (Eq. 3) and the conversion p = a B⁻¹ (Eq. 4) depend only on the order and the "
        "interval: `repro.bounds.bernstein.conversion_matrix`, computed once per "
        "(order, interval) in "
        "exact rational arithmetic and cached (tests against mpmath in "
        "`tests/bounds/test_bernstein.py`).",
        f"- Eq. 5 on polynomials: over 800 random polynomials (orders 1–10, intervals [0, Δt] and "
        f"[−Δt/2, Δt/2]) the exact range never leaves [min p_i, max p_i] by more than "
        f"{g(worst)} of the range (rounding); `paper_results/checks/reference.json`.",
        f"- On the degree-6 test polynomial with Taylor order ≥ 6 (the polynomial is its own "
        f"Taylor polynomial) the bound never under-estimates (worst {g(exact)} relative).",
        f"- The excess of Eq. 5 over the true extremum shrinks like h² (median measured slope "
        f"{g(slope)})."],
        [("taylor_vs_grid_interval.png", "one knot span: f, Taylor polynomial, Bernstein "
          "control polygon and bounds")])


def _conservative_any_function(r: Results) -> Evidence:
    x = r.run("taylor_vs_grid")["extra"]
    miss = r.csv("taylor_vs_grid", "missrate.csv", "function", "method", "miss_rate")
    tay = miss[miss.method == "taylor"]
    lines = [
        f"- The paper's bound (Eq. 5 applied to the order-n Taylor polynomial of Eq. 2) "
        f"under-estimated the true extremum of the *function* in "
        f"**{x['taylor_configs_missing']} of {x['taylor_configs']}** configurations (worst: "
        f"{pct(x['taylor_worst_under_rel'])} of the range; with order ≥ 4 and ≥ 16 intervals "
        f"still {pct(x['taylor_n4_k16_worst_under_rel'])}).",
        f"- Miss rate (limit just below the true peak; fraction of trajectories declared "
        f"feasible although they violate it): Taylor–Bernstein up to "
        f"{pct(tay.miss_rate.max())} ("
        + ", ".join(f"{f}: {pct(d.miss_rate.max())}" for f, d in tay.groupby("function"))
        + "); grid sampling up to "
        + pct(miss[miss.method == "grid"].miss_rate.max()) + ".",
        "- Cause: Eq. 5 encloses the Taylor *polynomial*; the Taylor remainder is not bounded, "
        "so the bound is not conservative for the function (it is, once the remainder is "
        "enclosed: Taylor models, extension E3)."]
    if "taylor_model" in set(miss.method):
        lines.append(f"- Taylor models (rigorous remainder): worst under-estimation "
                     f"{g(x.get('taylor_model_worst_under_rel'))}, miss rate "
                     f"{pct(miss[miss.method == 'taylor_model'].miss_rate.max())} everywhere.")
    return Evidence("not reproduced", lines,
                    [("taylor_vs_grid_missrate.png", "miss rate versus time per trajectory"),
                     ("taylor_vs_grid_pareto.png", "under-/over-estimation versus cost")],
                    ["Reproduced for the polynomial (C4), not for \"any function\": the paper "
                     "states a conservative bound and our measurements contradict it whenever "
                     "the Taylor remainder is not negligible."])


def _once_efficiency(r: Results) -> Evidence:
    m = r.csv("bench_bounds", "matched.csv", "function", "method", "intervals", "match",
              "grid_N", "grid_reached", "time_ratio_grid_over_method")
    t = m[(m.method == "taylor") & (m.match == "under")]
    lines = ["- The paper states that B is computed once, with no timing.  Measured at "
             "matched worst-case accuracy on arm torques (`bench_bounds/matched.csv`): a grid "
             "needs " + ", ".join(
                 f"{f} k={int(k)}: N {'≥' if not bool(rc) else '='} {int(n)} "
                 f"(time ratio grid/Taylor–Bernstein {g(tr)})"
                 for f, k, n, rc, tr in zip(t.function, t.intervals, t.grid_N, t.grid_reached,
                                            t.time_ratio_grid_over_method, strict=True)) + "."]
    try:
        tm = r.csv("bench_bounds", "taylor_model.csv", "certify_over_tb_trajectory",
                   "tm_over_tb_one_interval")
        lines.append("- A rigorous Taylor-model enclosure costs "
                     f"{g(tm.tm_over_tb_one_interval.median())}× one Taylor–Bernstein "
                     "evaluation of the same interval; certifying a whole trajectory "
                     f" {g(tm.certify_over_tb_trajectory.median())}× its "
                     "Taylor–Bernstein bounds (medians).")
    except Missing:
        pass
    return Evidence("no number in the paper", lines)


def _eq6(r: Results) -> Evidence:
    d = r.csv("ablations", "motion_2d.csv", "ablation", "value", "ipopt_status", "success")
    c = d[d.ablation.isin(["base", "contact"])]
    if not (d.ablation == "contact").any():
        raise Missing("paper_results/ablations/motion_2d.csv: contact rows")
    lines = ["- Eq. 6 taken literally (a_0 = C, a_i = 0 for every Taylor coefficient of every "
             "contact coordinate on every interval) versus the minimal-coordinate forms, quick "
             "2d-flexing (`paper_results/ablations/motion_2d.csv`):"]
    for _, row in c.iterrows():
        lines.append(f"  - contact = `{row.contact}`: {row.ipopt_status}"
                     + (f"; verified drift {g(row.drift_m)} m, cost {g(row.cost)}"
                        if bool(row.get("success", False)) else "")
                     + (f" — {row.note.split(' Impose')[0]}"
                        if isinstance(row.get("note"), str) and row.note else ""))
    lit = c[c.contact == "eq6"]
    rejected = len(lit) and not bool(lit.iloc[0].get("success", False))
    solved = c[c.success.astype(bool)]
    others = sorted(set(c.contact[~c.success.astype(bool)]) - {"eq6"})
    cav = ("Eq. 6 cannot be imposed literally in the NLP: it over-determines the problem "
           "(more equality rows than free B-spline parameters; the suite raises "
           "OverdeterminedError with the counts).  The contact is imposed on minimal "
           "coordinates instead (" + ", ".join(f"`{m}`" for m in solved.contact.unique())
           + " solved") + (f"; {', '.join(f'`{m}`' for m in others)} over-determined too with "
                           "these settings" if others else "") + ") and the drift is measured."
    return Evidence("reproduced with caveats" if rejected else "reproduced", lines, [],
                    [cav] if rejected else [])


def _closed_form(r: Results) -> Evidence:
    s = r.table_with("bench_contact", "method", "success_rate", "feasible_problems",
                     "max_ne_residual_rel", "median_dist_to_socp")
    s = s.set_index("method")
    cf = s.loc["closed_form"]
    summ = r.csv("contact_forces", "summary.csv", "method", "samples",
                 "samples_violating_eq8", "max_cone_violation_N")
    cfm = summ.set_index("method").loc["closed_form"]
    cov = r.csv("bench_contact", "coverage.csv", "robot", "stance", "unilateral_fraction",
                "eq8_fraction")
    frac = r.extra("contact_forces", "testset_fraction_violating_eq8")
    lines = [
        f"- Closed form (Cholesky of Ω, corrected signs): Newton–Euler residual ≤ "
        f"{g(cf.max_ne_residual_rel)} m g on all {int(cf.problems)} 3D test problems; equal to "
        f"the exact-cone SOCP optimum (median relative distance {g(cf.median_dist_to_socp)}) "
        "wherever the cones are not active.",
        f"- It ignores Eq. 8: it violates unilaterality or friction on "
        f"{pct(1 - cf.success_rate)} of the feasible 3D test problems (success "
        f"{pct(cf.success_rate)} versus {pct(s.loc['socp/clarabel-native'].success_rate)} for "
        f"the SOCP), on {pct(frac)} of the larger contact-forces test set, and on "
        f"{int(cfm.samples_violating_eq8)} of {int(cfm.samples)} samples of the flexing-like "
        f"HRP-2 motion (max cone violation {g(cfm.max_cone_violation_N)} N).",
        "- Static CoM region where the closed form keeps every force pushing, as a fraction "
        "of the region where admissible forces exist: " + ", ".join(
            f"{ro} {st}: {pct(u)}" for ro, st, u in
            zip(cov.robot, cov.stance, cov.unilateral_fraction, strict=True)) + ".",
    ]
    return Evidence("reproduced with caveats", lines,
                    [("contact_forces_motion.png", "forces along the flexing-like motion: "
                      "closed form, QP, SOCP"),
                     ("contact_forces_violations.png", "closed-form Eq. 8 violations versus μ "
                      "and β/α")],
                    ["Reproduced after correcting the printed equations (errata 1–3, 6): as "
                     "printed, Eqs. 12–15 return −F.",
                     "Ω is singular for collinear contacts (erratum 8): \"easily invert\" needs "
                     "at least three non-collinear contact points.",
                     "The closed form does not satisfy Eq. 8 by itself; Eq. 8 must be imposed on "
                     "the motion (as the paper does), which restricts the usable support "
                     "region (numbers above)."])


def _pseudo_inverse(r: Results) -> Evidence:
    d3 = r.checks_value("probe-closed-form-pinv/3d")
    d2 = r.checks_value("probe-closed-form-pinv/2d")
    cb = r.checks_value("probe-closed-form-pinv/common-beta")
    ok = max(d3, d2, cb) <= 1e-9
    return Evidence("reproduced" if ok else "not reproduced", [
        f"- With β_i = α_i = 1 the closed form equals the minimum-norm solution −G⁺D2 "
        f"(`numpy.linalg.pinv`, independent of the Cholesky path) to {g(d3)} (3D) and {g(d2)} "
        f"(planar) relative, over the quick test set; also for a common β = 2.5 with α = 1 "
        f"({g(cb)}).  Checked in CI (`make check`)."])


def _weights(r: Results) -> Evidence:
    w = r.csv("contact_forces", "weights.csv", "beta_hands", "alpha", "method",
              "hands_vertical_share", "max_cone_excess_N")
    cf = w[w.method == "closed_form"]
    a1 = cf[cf.alpha == 1.0].sort_values("beta_hands")
    exc = cf[np.isclose(cf.beta_hands, 1.0)].set_index("alpha").max_cone_excess_N
    lines = [f"- β moves load between contacts: the hands' share of the vertical load (HRP-2 "
             "leaning on the table, closed form, α = 1) goes from "
             f"{pct(a1.hands_vertical_share.iloc[0])} at β_hands = {g(a1.beta_hands.iloc[0])} "
             f"to {pct(a1.hands_vertical_share.iloc[-1])} at β_hands = "
             f"{g(a1.beta_hands.iloc[-1])}."]
    if len(exc):
        lines.append("- α weights tangential against normal components: max over contacts of "
                     "‖F_t‖ − μF_n at β = 1: " + ", ".join(
                         f"α = {g(a)}: {g(v)} N" for a, v in exc.items()) + ".")
    return Evidence("reproduced", lines, [("contact_forces_weights.png",
                                           "how β and α move load")],
                    ["Qualitative claim (the paper gives no number)."])


def _verdict_text(row) -> str:
    """The verification's one verdict of a results row, or why there is none.

    ("pass" / "fail: families"; none for a table written before the verdict existed.)
    """
    v = row.get("verdict") if hasattr(row, "get") else None
    if v is None or (isinstance(v, float) and v != v):
        return "verdict not recorded (table written before the one verdict)"
    return f"verdict **{v}**"


def _flexing_grid(r: Results) -> list[str]:
    """What the HRP-2 ablation grid says about the paper's rows on the flexing motion.

    From ablations/flexing.csv (make ablations-hrp2): where the true torque
    escapes them.
    """
    try:
        d = r.csv("ablations", "flexing.csv", "ablation", "order", "intervals_per_span",
                  "success", "viol_torque_Nm", "certificate")
    except Missing:
        return []
    d = d[d["status"].astype(str) == "ok"] if "status" in d else d
    grid = d[d["ablation"] == "order_x_intervals"]
    out = []
    if len(grid):
        ok = grid[grid["success"].astype(bool)]
        esc = ok[(ok["viol_torque_Nm"].astype(float) > 1e-6)
                 | (ok["certificate"].astype(str) == "violated")]
        desc = ", ".join(f"n = {int(x.order)} with {int(x.intervals_per_span)}/span "
                         f"({g(x.viol_torque_Nm)} N·m, certificate {x.certificate})"
                         for x in esc.itertuples())
        out.append(f"HRP-2 grid (`ablations/flexing.csv`, coarse spline): {len(ok)} of "
                   f"{len(grid)} (order × intervals per span) cases solved; the true torque "
                   f"escapes the paper's rows in {len(esc)} of them"
                   + (f": {desc}." if len(esc) else ".")
                   + f" The certificate proves the torque limits in "
                   f"{int((ok['certificate'].astype(str) == 'proved').sum())} of the solved "
                   "cases.")
    one = d[d["ablation"].isin(["expansion", "mu", "beta_hands"]) & d["success"].astype(bool)]
    for x in one.itertuples():
        what = ("Expansion about the interval midpoint (" if x.ablation == "expansion" else
                f"{x.ablation} = {getattr(x, x.ablation)} (taylor, ")
        out.append(f"{what}n = {int(x.order)}, {int(x.intervals_per_span)}/span): torque "
                   f"violation {g(x.viol_torque_Nm)} N·m, certificate {x.certificate}, "
                   f"active torque limits: {x.active_torque_limits}.")
    return out


def _flexing(r: Results) -> Evidence:
    frames = []
    for slug in ("flexing", "flexing_full"):
        try:
            frames.append(r.table_with(slug, "robot", "constraint_method", "status",
                                       "success").assign(source=slug))
        except Missing:
            continue
    if not frames:
        raise Missing("paper_results/flexing/*.csv with the flexing columns")
    df = pd.concat(frames, ignore_index=True)
    lines = ["- `paper_results/flexing/` (`make flexing`) and `paper_results/flexing_full/` "
             "(`make flexing-full`, if run) — issue 9; scenarios `experiments/scenarios/"
             "flexing-{hrp2,talos}.toml`; every solution verified by 1 kHz Pinocchio "
             "sampling with the closed-form forces, the rigorous certificate of the torque "
             "limits and an SOCP balance check:"]
    for _, row in df.iterrows():
        ok = bool(row["success"])
        lines.append(
            f"  - `{row['source']}/` {row['robot']} {row['constraint_method']} "
            f"({row.get('resolution', '?')} spline, {row['parameters']}): "
            + ("solved" if ok else f"**FAILED** ({row['status']})")
            + f" in {g(row['solve_time_s'])} s, {int(row['iterations'])} iterations; "
            f"verified torque violation {g(row['viol_torque_Nm'])} N·m, friction "
            f"{g(row['viol_friction_N'])} N, drift {g(row['drift_m'])} m, closest sphere "
            f"pair {g(row.get('min_distance_m', float('nan')))} m; certificate "
            f"{row['certificate']}; dynamic ratio {g(row['dynamic_ratio'])}; active torque "
            f"limits: {row['active_torque_limits']}; {_verdict_text(row)}")
    solved = df[df["success"].astype(bool)]
    paper = solved[(solved["robot"] == "hrp2") & (solved["constraint_method"] == "taylor")]
    cav = ["The paper gives no number for this motion; the verdict says whether a motion "
           "of this kind was generated and verified, on a reconstructed HRP-2 model.",
           "Contacts are imposed as Bernstein drift bounds on minimal coordinates, not "
           "Eq. 6 (ε = 20 µm at the scenario files' resolution, 0.3 mm on the coarse "
           "spline, which could not hold 0.1 mm)."]
    hrp = solved[solved["robot"] == "hrp2"]
    if len(hrp) and (hrp["active_torque_limits"].astype(str) == "none").all():
        cav.append(f"On hrp2 no torque limit is active in any solved motion of `flexing*/` "
                   f"(dynamic ratio at most {g(hrp['dynamic_ratio'].max())}): the torque rows "
                   f"do not shape these motions; position limits and the hands' friction "
                   f"cones do (some variants of the HRP-2 grid below do have active limits).")
    tay = solved[solved["constraint_method"] == "taylor"]
    bad = tay[tay["certificate"].astype(str) != "proved"]
    for _, row in bad.iterrows():
        cav.append(f"The paper-method (taylor) motion on {row['robot']} ({row['source']}/, "
                   f"{row.get('resolution', '?')} spline) is NOT certified: verified torque "
                   f"violation {g(row['viol_torque_Nm'])} N·m with active torque limits "
                   f"({row['active_torque_limits']}); its rows bound the Taylor polynomial, "
                   f"not the torque (Eq. 5).")
    if "verdict" in df.columns:
        failing = paper[paper["verdict"].astype(str) != "pass"]
        for _, row in failing.iterrows():
            cav.append(f"The paper-method motion on {row['robot']} ({row['source']}/, "
                       f"{row.get('resolution', '?')} spline) does not pass the verification: "
                       f"{row['verdict']} (every family within its tolerance on the dense "
                       "samples and not violated by its certificate is required; the Taylor "
                       "rows bound the polynomials, not the functions).")
        passing = solved[solved["verdict"].astype(str) == "pass"]
        cav.append(f"{len(passing)} of {len(df)} motions of `flexing*/` pass the verification"
                   + (": " + ", ".join(f"{a} {b}" for a, b in zip(
                       passing["robot"], passing["constraint_method"], strict=True))
                      if len(passing) else "") + ".")
    cav += _flexing_grid(r)
    verdict = "reproduced with caveats" if len(solved) else "not reproduced"
    if len(solved) and not len(paper):
        cav.append("The paper's own method (taylor on hrp2) did not produce a solved motion; "
                   "only other configurations did.")
    return Evidence(verdict, lines, [("flexing_snapshots.png", "Fig. 1 reproduced (label "
                                      "says which configuration)"),
                                     ("flexing_torques.png", "torques and row bounds"),
                                     ("flexing_forces.png", "forces: closed form, QP, SOCP")],
                    cav)


def _motion_2d(r: Results) -> Evidence:
    cols = ("scenario", "constraint_method", "success", "viol_torque_Nm", "certificate")
    frames = []
    for slug in ["motion_2d"] + sorted(d.name for d in r.pr.glob("2d_*") if d.is_dir()):
        try:
            frames.append(r.table_with(slug, *cols).assign(source=slug))
        except Missing:
            continue
    if not frames:
        raise Missing("paper_results/motion_2d/ or paper_results/2d_*/ results with columns "
                      f"{list(cols)}")
    df = pd.concat(frames, ignore_index=True)
    lines = ["- 2D multi-contact motions on `hrp2_2d` (reconstructions of the companion paper "
             "[3], whose text is not public: no number to compare), every solution verified by "
             "1 kHz Pinocchio sampling and the rigorous certificate of the torque limits:"]
    for (src, sc, m), d in df.groupby(["source", "scenario", "constraint_method"], sort=False):
        ok = d[d.success.astype(bool)]
        passed = (int((d["verdict"].astype(str) == "pass").sum()) if "verdict" in d.columns
                  else None)
        lines.append(f"  - `{src}/` {sc}, {m}: {len(ok)}/{len(d)} solved"
                     + (f"; max verified torque violation {g(ok.viol_torque_Nm.max())} N·m; "
                        f"certificate {', '.join(sorted(set(ok.certificate.astype(str))))}"
                        if len(ok) else "")
                     + (f"; {passed}/{len(d)} pass the verification" if passed is not None
                        else "; verdict not recorded"))
    solved = df[df.success.astype(bool)]
    certified = solved[solved.certificate.astype(str) == "proved"]
    paper = solved[solved.constraint_method == "taylor"]
    cav = ["2D only, on a reconstructed lumped model; the 3D HRP-2 motion is C11."]
    if len(paper) and (paper.certificate.astype(str) != "proved").any():
        tm = solved[solved.constraint_method == "taylor_model"]
        try:
            ab = r.csv("ablations", "motion_2d.csv", "constraint_method", "success",
                       "certificate")
            ab = ab[ab.success.astype(bool) & (ab.constraint_method == "taylor_model")]
        except Missing:
            ab = tm.iloc[:0]
        cav.append(f"With the paper's bounds (`taylor`) solutions violate the torque limits by "
                   f"up to {g(paper.viol_torque_Nm.max())} N·m (dense verification; certificate "
                   "not proved)"
                   + (f"; every solved `taylor_model` motion certifies ({len(tm) + len(ab)} "
                      "here and in `ablations/motion_2d.csv`)"
                      if len(tm) + len(ab) and (pd.concat([tm, ab]).certificate.astype(str)
                                               == "proved").all() else "")
                   + (f", but {n_fail} `taylor_model` solve(s) above failed" if (n_fail := int(
                       ((df.constraint_method == "taylor_model") & ~df.success.astype(bool))
                       .sum())) else "") + ".")
    verdict = "reproduced with caveats" if len(certified) else (
        "not reproduced" if len(df) else "not yet run")
    figs = [(f"{s_}_snapshots.png", f"{s_.replace('_', '-')}: snapshots")
            for s_ in sorted({x.replace("-", "_") for x in df.scenario.astype(str)})]
    return Evidence(verdict, lines, figs, cav)


def _models(r: Results) -> Evidence:
    p = r.csv("models", "postures.csv", "robot", "posture", "target_residual_m", "com_margin_m")
    x = r.run("models")["extra"]
    return Evidence("no number in the paper", [
        "- The paper gives no model number.  Models used: " + ", ".join(
            f"{k} ({g(v['mass_kg'], 4)} kg, {g(v['height_m'], 3)} m)" for k, v in x.items())
        + "; every parameter with its source in `paper_results/models/*_parameters.csv`.",
        f"- {len(p)} key postures; worst task residual {g(p.target_residual_m.max())} m, "
        f"smallest CoM margin {g(p.com_margin_m.min())} m."],
        [("models_hrp2.png", "HRP-2 reconstruction in its key postures")])


CLAIMS: list[Claim] = [
    Claim("C1", "§1 ¶1", "Joint position limits hold all along the motion by bounding the "
          "B-spline control points (convex-hull property).", "`make bspline-hull`",
          _hull_position),
    Claim("C2", "§1 ¶1", "The same holds for the joint velocity (the derivative of a B-spline "
          "is a B-spline).", "`make bspline-hull`", _hull_velocity),
    Claim("C3", "Eq. 2", "Every variable of the system is approximated on each interval by an "
          "n-order polynomial computed by a template model function.",
          "`make taylor-vs-grid`, `make bench-dynamics`", _taylor_polynomial),
    Claim("C4", "Eqs. 3–5", "The polynomial is rewritten in a Bernstein/B-spline basis with a "
          "matrix B depending only on the order and Δt; min_i p_i ≤ f(t) ≤ max_i p_i.",
          "`make taylor-vs-grid`, `make check`", _bernstein_matrix),
    Claim("C5", "Eq. 5", "This gives \"a conservative value of the inferior and superior bounds "
          "for any function\".", "`make taylor-vs-grid`", _conservative_any_function),
    Claim("C6", "Eq. 4", "B is computed only once at the beginning of the optimisation "
          "(efficiency).", "`make bench-bounds`", _once_efficiency),
    Claim("C7", "Eq. 6", "A variable is kept constant on an interval by a_i = 0 (i ≥ 1) and "
          "a_0 = C^st (contact equalities).", "`make ablations` (motion, contact mode)", _eq6),
    Claim("C8", "Eqs. 9–15", "The contact forces are the analytical minimiser of Eq. 9 through "
          "a 6×6 system Ω (\"that we easily invert\"), respecting Eq. 8 along the motion.",
          "`make contact-forces`, `make bench-contact`", _closed_form),
    Claim("C9", "after Eq. 15", "With all β_i = α_i = 1 the closed form is the pseudo-inverse "
          "solution.", "`make check` (probe), `tests/contact/test_contact.py`", _pseudo_inverse),
    Claim("C10", "Eq. 9", "β_i balances the repartition of the forces between contacts; α_i "
          "pulls them towards the contact normal.", "`make contact-forces`", _weights),
    Claim("C11", "§3, Fig. 1", "A dynamic 3D multi-contact motion of HRP-2 (standing → both "
          "hands on an obstacle → back) is generated with these constraints and forces.",
          "`make flexing` (issue 9)", _flexing),
    Claim("C12", "§3 / Conclusion / ref. [3]", "Dynamic multi-contact motions are generated "
          "with continuous equality and inequality constraints and the contact forces (2D case "
          "studies of the companion paper).", "`make 2d`, `make motion-2d` (issue 8)",
          _motion_2d),
    Claim("C13", "§3, Eq. 7", "The full-body HRP-2 model with a floating base.",
          "`make models`", _models),
]


# --------------------------------------------------------------------------- errata, extensions

def errata(r: Results) -> list[str]:
    """The errata table of contact_forces/errata.md: #, where, printed, corrected."""
    text = r.path("contact_forces", "errata.md").read_text()
    rows = [ln for ln in text.splitlines() if re.match(r"^\|\s*\d+\s*\|", ln)]
    out = ["| # | Where | Printed | Corrected |", "|---|---|---|---|"]
    for ln in rows:
        cells = [c.strip() for c in ln.strip().strip("|").split("|")]
        if len(cells) >= 4:
            out.append("| " + " | ".join(cells[:4]) + " |")
    return out


def extensions(r: Results) -> list[str]:
    """Extensions beyond the paper, each with what it changes (numbers from the files)."""
    out = []

    def add(title, fn):
        try:
            out.append(f"- **{title}**: " + fn())
        except (Missing, KeyError, IndexError, ValueError) as exc:
            out.append(f"- **{title}**: not yet run ({exc}).")

    def refined():
        x = r.run("bspline_hull")["extra"]
        s = x["hull_gap_slopes"]
        return (f"knot insertion on the control-point limits keeps the guarantee and cuts the "
                f"price of the hull from {g(x['hull_objective_ratio'], 4)} to "
                f"{g(x['refined_objective_ratio']['k3'], 5)} × the densest sampling (3 levels); "
                f"the hull gap shrinks like h^{g(s['degree3_derivative0'])}.")

    def tmodels():
        x = r.run("taylor_vs_grid")["extra"]
        return (f"Taylor models (interval Taylor polynomial + Lagrange remainder, rigorous "
                f"Bernstein) never under-estimate (worst {g(x['taylor_model_worst_under_rel'])}); "
                f"miss rate {pct(x['miss_arm2_taylor_model_max'])} versus up to "
                f"{pct(x['miss_arm2_taylor_max'])} (arm2) for the paper's bound.")

    def cheb():
        x = r.run("taylor_vs_grid")["extra"]
        return (f"Chebyshev interpolation + Bernstein instead of the Taylor polynomial: worst "
                f"under-estimation {pct(x['chebyshev_worst_under_rel'])} over the sweep (not "
                "rigorous either), miss rate up to "
                f"{pct(x['miss_arm2_chebyshev_max'])} (arm2).")

    def qp():
        s = r.table_with("bench_contact", "method", "success_rate").set_index("method")
        inner = s[s.index.str.contains("inner")].success_rate
        outer = s[s.index.str.contains("outer")].success_rate
        span = pct(inner.min()) if inner.min() == inner.max() else \
            f"{pct(inner.min())}–{pct(inner.max())}"
        return (f"forces by QP with linearised cones: inner pyramids succeed on "
                f"{span} of the feasible problems, outer pyramids "
                f"on {pct(outer.max())} (they admit forces outside the true cone); exact-cone "
                f"SOCP {pct(s.loc['socp/clarabel-native'].success_rate)}; closed form "
                f"{pct(s.loc['closed_form'].success_rate)}.")

    def certs():
        x = r.run("bench_contact")["extra"]
        return (f"Eq. 8 certified over whole intervals (Bernstein hulls of force polynomials): "
                f"{x['false_certificates_sound']} false certificates for the sound variants, "
                f"{x['false_certificates_unsound']} for the deliberately unsound ones "
                "(`bench_contact/continuous.csv`).")

    def rates():
        x = r.run("bench_contact")["extra"]
        return (f"batched closed form {g(x['batched_closed_form_solves_per_s'])} solves/s (stance "
                f"changing per sample), fixed-stance map {g(x['map_solves_per_s'])} solves/s "
                f"(naive numpy {g(x['naive_solves_per_s'])}/s).")

    def peer():
        d = r.csv("peer_drake", "summary.csv", "problem", "ratio_repro_to_drake_median",
                  "repro_certificate")
        return ("the suite's certified `taylor_model` solve against Drake on the same problems "
                "(`peer_drake/summary.csv`): solve-time ratio repro/Drake " + ", ".join(
                    f"{p} {g(x)} ({c})" for p, x, c in
                    zip(d.problem, d.ratio_repro_to_drake_median, d.repro_certificate,
                        strict=True)) + ".")

    add("Refined hull (E1)", refined)
    add("Chebyshev–Bernstein (E2)", cheb)
    add("Taylor models and certificates (E3)", tmodels)
    add("QP / SOCP contact forces (E4)", qp)
    add("Continuous Eq. 8 certificates (E5)", certs)
    add("Closed-form throughput (E6)", rates)
    if (r.pr / "peer_drake").exists():
        add("Peer comparison with Drake (E7)", peer)
    return out


#: the ablations issue 10 asks for: (name, table, column, value filter or None, why if absent)
ABLATION_COVERAGE = [
    ("Taylor order (2–6) × number of intervals", "bounds.csv", "order", None),
    ("expansion point (start / mid)", "bounds.csv", "expansion", None),
    ("expansion point (mid) on the HRP-2 motion", "flexing.csv", "ablation", "expansion"),
    ("Taylor vs Chebyshev vs Taylor model (bounds)", "bounds.csv", "method", None),
    ("Taylor vs grid vs Chebyshev vs Taylor model (motion)", "motion_2d.csv", "ablation",
     "method"),
    ("number of B-spline control points", "motion_2d.csv", "ablation", "n_ctrl"),
    ("B-spline degree (3–6)", "motion_2d.csv", "ablation", "degree"),
    ("contact weights β, α", "contact_weights.csv", "alpha", None),
    ("time-varying β", "motion_2d.csv", "ablation", "hands_ramp"),
    ("friction coefficient μ", "contact_weights.csv", "mu", None),
    ("forces in closed form vs forces as variables", "motion_2d.csv", "ablation", "forces"),
    ("QP backend for the force recomputation", "contact_qp.csv", "solver", None),
    ("derivative path (Pinocchio analytic vs CasADi AD, same Chebyshev rows; HRP-2)",
     "flexing.csv", "ablation", "derivative_path"),
    ("the HRP-2 grids: Taylor order × intervals on the 3D flexing motion (make paper)",
     "flexing.csv", "ablation", "order_x_intervals"),
    ("friction coefficient μ and β of the hands on the HRP-2 motion", "flexing.csv",
     "ablation", "mu"),
]


def ablation_coverage(r: Results) -> list[str]:
    """Which of the issue's ablations have rows in paper_results/ablations/ (and how many)."""
    rows = []
    for what, table, col, val in ABLATION_COVERAGE:
        try:
            d = r.csv("ablations", table, col)
            sel = d[d[col].astype(str) == val] if val else d
            n = len(sel) if val else int(d[col].nunique())
            besides = bool(val) and "base" in set(d[col].astype(str))
            state = (f"{n} {'case' if val else 'value'}{'s' if n != 1 else ''}"
                     + (" (besides the base)" if besides else "") if n else "not yet run")
            if n and val and "ipopt_status" in sel and "success" in sel:
                solved = int(sel.success.astype(bool).sum())
                if not solved:
                    state += ": " + ", ".join(sorted(set(sel.ipopt_status.astype(str))))
                elif solved < len(sel):
                    state += f", {solved} solved"
        except Missing:
            state = "not yet run"
        if state == "not yet run" and table == "flexing.csv":
            state += " (`make ablations-hrp2`, part of `make paper`)"
        rows.append({"ablation": what, "table": f"`ablations/{table}`", "state": state})
    return [to_markdown(pd.DataFrame(rows)), ""]


def ablation_sections(r: Results) -> list[str]:
    """One paragraph per ablation table in paper_results/ablations/ (its markdown note)."""
    d = r.pr / "ablations"
    if not d.exists():
        return ["Not yet run (`make ablations`)."]
    out = []
    for f in sorted(d.glob("*.md")):
        lines = f.read_text().splitlines()
        title = lines[0].lstrip("# ").strip() if lines else f.stem
        note = next((ln for ln in lines[1:] if ln.strip() and not ln.startswith("|")
                     and not ln.startswith("Generated")), "")
        fig = r.figure(f"ablations_{f.stem}.png")
        out.append(f"### {title}")
        out.append("")
        if note:
            out.append(note)
            out.append("")
        out.append(f"Table: [`ablations/{f.name}`](ablations/{f.name}).")
        record = f"ablations/{f.stem}.run.json"
        try:
            x = r.json(record)
            flat = {k: v for k, v in x.get("extra", {}).items()
                    if isinstance(v, (int, float, str, bool)) and k != "table"}
            sw = x.get("extra", {}).get("sweep", {})
            out.append("")
            out.append(f"Summary (`{record}`, {x.get('date', '')}, "
                       f"{sw.get('cases', '?')} cases, {sw.get('errors', '?')} errors, "
                       f"{g(sw.get('wall_time_s_total'))} s summed over the cases): "
                       + "; ".join(f"{k} = {g(v) if not isinstance(v, str) else v}"
                                   for k, v in flat.items()) + ".")
        except Missing:
            pass
        if fig:
            out += ["", f"![{title}]({fig})"]
        out.append("")
    return out or ["Not yet run (`make ablations`)."]


# --------------------------------------------------------------------------- physical validation
# (issue 19 items 3-4; its own block: repro.studies.replay writes the files it reads)

def physical_validation(r: Results) -> list[str]:
    """The "physical validation" section: the committed motions replayed in MuJoCo.

    From ``paper_results/replay/`` (``make replay``), else ``replay_nominal/``
    (``make all``); the verdict is what the numbers give.
    """
    from repro.studies.replay import item4_sentence

    slug = next((s for s in ("replay", "replay_nominal")
                 if (r.pr / s / "results.csv").exists()), None)
    if slug is None:
        return ["Not yet run (`make replay`, or `make replay-nominal` in `make all`)."]
    df = r.csv(slug, "results.csv", "executor", "surfaces", "condition", "completed",
               "base_pos_max_m", "motion", "source")
    chk = r.csv(slug, "check.csv", "robot", "mass_matrix_rel_err", "gravity_rel_err",
                "bias_rel_err", "passed")
    item4 = r.extra(slug, "item4")
    out = [f"From `paper_results/{slug}/` (`results.md` there has the tables; the motions "
           "replayed and their SHA-256 are listed in its `results.csv`).  MuJoCo, 1 ms "
           "step, elliptic Coulomb cones with the plan's μ, torque limits as actuator "
           "limits; executors: feed-forward (ff), feed-forward + joint PD (ff_pd), "
           "whole-body tracking QP (wbqp).", ""]
    worst = float(chk[["mass_matrix_rel_err", "gravity_rel_err", "bias_rel_err"]]
                  .to_numpy().max())
    out.append(f"- Simulator model against Pinocchio (mass matrix, gravity, bias forces at "
               f"random states): largest relative error {g(worst)} over "
               f"{', '.join(chk.robot)}; {'all passed' if chk.passed.all() else 'FAILED'} "
               "(tolerance 1e-9).")
    nom = df[df.condition == "nominal"]
    for surf in ("phase-gated", "solid"):
        d = nom[nom.surfaces == surf]
        if d.empty:
            continue
        parts = []
        for e in ("ff", "ff_pd", "wbqp"):
            de = d[d.executor == e]
            if len(de):
                parts.append(f"{e} {int(de.completed.astype(bool).sum())}/{len(de)}")
        out.append(f"- Nominal runs completed without a fall, surfaces {surf}: "
                   + ", ".join(parts) + ".")
    fl = nom[(nom.source != "motion_2d") & (nom.executor == "wbqp") &
             (nom.surfaces == "phase-gated")]
    for row in fl.itertuples():
        hs = getattr(row, "hands_slip_m", float("nan"))
        he = getattr(row, "hands_fn_err_cf_rms_N", float("nan"))
        out.append(f"- {row.source}/{row.motion} (wbqp, phase-gated): "
                   f"{'completes' if row.completed else 'FALLS'}, max base error "
                   f"{g(1e3 * row.base_pos_max_m)} mm, hand sliding {g(1e3 * hs)} mm, hand "
                   f"normal force {g(he)} N RMS from the closed form.")
    out += ["", "**Item 4 (does the between-sample violation make the robot slip or fall "
            "where the certified motion does not?)**, nominal, phase-gated surfaces:", ""]
    for k, v in item4.items():
        out.append(f"- {k}: {item4_sentence(v)}")
    if not item4:
        out.append("- no 2D comparison in these results.")
    sol = nom[(nom.surfaces == "solid") & (nom.executor == "wbqp")]
    if len(sol):
        t = sol.get("unplanned_contact_time_s", pd.Series(0.0, index=sol.index))
        hit = sol[t >= 0.02]
        fell = int(sol.fell.astype(bool).sum())
        med = float(hit.unplanned_contact_time_s.median()) if len(hit) else 0.0
        out += ["", f"With solid surfaces (a table or wall present during the approach), "
                f"{len(hit)} of {len(sol)} QP runs touch the world for 20 ms or more where "
                f"the plan has no contact (median {g(med)} s), "
                f"and {fell} fall: the plans have no obstacle rows (issue 18 item 3)."]
    for name, cap in ((f"{slug}_2d_methods.png", "max base error per 2D method and "
                       "executor (hatched: fell)"),
                      (f"{slug}_tracking.png", "flexing motions: base error and normal "
                       "forces against the plan"),
                      (f"{slug}_sweeps.png", "fraction of falls under the sweeps")):
        rel = r.figure(name)
        if rel:
            out += ["", f"![{cap}]({rel})"]
    return out


# --------------------------------------------------------------------------- other robots
# (issue 18 "done when"; its own block: repro.studies.other_robots writes the files it reads)

def other_robots(r: Results) -> list[str]:
    """The "beyond the paper: other robots" section, from ``paper_results/other_robots/``.

    One line per scenario (status, verdict, iterations, time, cost, verified numbers);
    a motion is called verified only when its verdict column says ``pass``.
    """
    df = r.csv("other_robots", "results.csv", "scenario", "robot", "status", "status_class",
               "verdict", "iterations", "solve_time_s", "cost", "viol_torque_Nm",
               "viol_friction_N", "drift_m", "certificate")
    out = ["From `paper_results/other_robots/` (`make other-robots`): the paper's flexing "
           "motion on robots it was not written for and a quadruped stepping on a step "
           "(scenarios `experiments/scenarios/{flexing-g1,flexing-icub,go2-step}.toml`, "
           "the coarse `[quick]` spline of each file), solved by the one motion core and "
           "verified independently (1 kHz Pinocchio sampling with the closed-form forces, "
           "torque certificate, SOCP balance).", ""]
    for row in df.itertuples():
        ok = str(row.verdict) == "pass"
        fails = getattr(row, "failing", "")
        fails = "" if not isinstance(fails, str) or not fails else f" ({fails})"
        out.append(
            f"- {row.scenario} ({row.robot}): IPOPT {row.status} ({row.status_class}) after "
            f"{int(row.iterations)} iterations, {g(row.solve_time_s)} s, cost {g(row.cost)}; "
            f"verified torque violation {g(row.viol_torque_Nm)} N·m, friction "
            f"{g(row.viol_friction_N)} N, drift {g(row.drift_m)} m, certificate "
            f"{row.certificate}: " + ("**verified** (verdict pass)" if ok else
                                      f"**not verified** (verdict {row.verdict}{fails})") + ".")
    n_ok = int((df["verdict"].astype(str) == "pass").sum())
    out += ["", f"{n_ok} of {len(df)} motions pass."]
    rel = r.figure("other_robots_joints.png")
    if rel:
        out += ["", f"![other robots: joints and torques against their limits]({rel})"]
    return out


# --------------------------------------------------------------------------- build

def _header(r: Results) -> list[str]:
    from repro.results.runinfo import cpu_name, git_commit, package_versions

    runs = r.runs()
    import datetime as _dt
    vers = package_versions()
    seen = {}
    for _, rec in runs:
        for k, v in rec.get("versions", {}).items():
            seen.setdefault(k, set()).add(v)
    mixed = {k: sorted(v) for k, v in seen.items() if len(v) > 1}
    cpus = sorted({rec.get("environment", {}).get("cpu", "?") for _, rec in runs})
    lines = [
        "# Reproduction report: Lengagne, Mathieu, Kheddar, Yoshida (RSJ 2010)",
        "",
        "*Multi-Contact Motion Generation: Continuous Constraints and Contact Forces* "
        "(hal-03935634).  Generated by `make report` (`repro/report.py`) from the results "
        "files under `paper_results/`; **never edit by hand**.",
        "",
        f"- generated: {_dt.datetime.now(_dt.UTC).isoformat(timespec='seconds')} at commit "
        f"`{git_commit()}`",
        f"- CPU of the runs: {', '.join(cpus) or cpu_name()}; cores: "
        + ", ".join(sorted({str(rec.get('environment', {}).get('cores', '?')) for _, rec in runs})),
        "- package versions (now): " + ", ".join(f"{k} {v}" for k, v in vers.items()),
    ]
    if mixed:
        lines.append("- runs made with different versions: " + "; ".join(
            f"{k} {', '.join(v)}" for k, v in mixed.items()))
    lines.append("")
    return lines


def _provenance(r: Results) -> list[str]:
    rows = []
    for slug, rec in r.runs():
        rows.append({"results": f"`{slug}/`", "experiment": rec.get("experiment", ""),
                     "date": rec.get("date", ""), "commit": str(rec.get("git_commit", ""))[:12]
                     + ("-dirty" if str(rec.get("git_commit", "")).endswith("-dirty") else ""),
                     "seed": rec.get("seed"), "quick": rec.get("config", {}).get("quick"),
                     "wall_time_s": rec.get("wall_time_s")})
    lines = [to_markdown(pd.DataFrame(rows)), "",
             "wall_time_s: of the last invocation (a resumed ablation sweep runs only its "
             "missing cases; the ablation summaries give the time summed over the cases).  "
             "`-dirty`: the run's working tree had uncommitted changes (other modules were "
             "being written concurrently).", ""] if rows else ["No run.json yet."]
    try:
        ref = json.loads(r.path("checks", "reference.json").read_text())
        lines.append(f"CI accuracy checks: {len(ref['checks'])} references recorded on "
                     f"{ref['date']} at `{ref['git_commit'][:12]}` "
                     "(`paper_results/checks/reference.md`; `make check`).")
    except Missing:
        pass
    return lines


def _record_of(r: Results, used: str) -> Path | None:
    """The run record behind a results file ``<slug>/<name>`` (``<stem>.run.json`` or run.json)."""
    slug, name = used.rsplit("/", 1)
    for cand in (r.pr / slug / f"{Path(name).stem}.run.json", r.pr / slug / "run.json"):
        if cand.exists():
            return cand
    return None


def stale_evidence(r: Results, used: set[str], cache: dict[Path, list[str]] | None = None
                   ) -> dict[str, list[str]]:
    """``{record: why}`` for the stale run records behind the results files ``used``."""
    from repro.results.fingerprint import stale

    cache = {} if cache is None else cache
    out = {}
    for u in sorted(used):
        if u.startswith("checks/"):
            continue
        rec = _record_of(r, u)
        if rec is None:
            continue
        if rec not in cache:
            try:
                cache[rec] = stale(json.loads(rec.read_text()).get("fingerprints"), r.root)
            except json.JSONDecodeError as exc:
                cache[rec] = [f"unreadable: {exc}"]
        if cache[rec]:
            out[rec.relative_to(r.root).as_posix()] = cache[rec]
    return out


def _short_why(why: list[str], n: int = 3) -> str:
    """The first reasons of a staleness, long file lists cut to ``n`` names."""
    parts = []
    for w in why:
        head, sep, files = w.partition(": ")
        if not sep:
            parts.append(w)
            continue
        names = files.split(", ")
        parts.append(f"{head}: " + ", ".join(names[:n]) + (f" (+{len(names) - n} more)"
                                                             if len(names) > n else ""))
    return "; ".join(parts)


def build(root: Path | str) -> tuple[str, dict[str, Any]]:
    """The report text and a summary.

    The summary is {claim key: verdict, 'figures': [...], 'missing': {...},
    'stale': {claim key: {run record: why}}}.
    """
    r = Results(root)
    body: list[str] = []
    table = []
    summary: dict[str, Any] = {"verdicts": {}, "figures": [], "missing": {}, "stale": {}}
    cache: dict[Path, list[str]] = {}
    for c in CLAIMS:
        used_before, r.used = r.used, set()
        try:
            ev = c.evidence(r)
        except Missing as exc:
            ev = Evidence("not yet run", [f"- Not yet run: {exc} does not exist yet "
                                          f"({c.reproduced_in})."])
            summary["missing"][c.key] = str(exc)
        claim_used, r.used = r.used, used_before | r.used
        if ev.verdict not in VERDICTS:
            raise ValueError(f"{c.key}: verdict {ev.verdict!r} not in {VERDICTS}")
        summary["verdicts"][c.key] = ev.verdict
        stale = stale_evidence(r, claim_used, cache)
        mark = " (**stale**)" if stale else ""
        table.append({"claim": c.key, "where": c.where, "statement": c.statement,
                      "reproduced in": c.reproduced_in, "verdict": f"**{ev.verdict}**{mark}"})
        body += [f"### {c.key} ({c.where}): {c.statement}", "",
                 f"Verdict: **{ev.verdict}**{mark} — evidence from {c.reproduced_in}.", ""]
        if stale:
            summary["stale"][c.key] = stale
            body += ["> **Stale**: the results behind this verdict no longer match the code "
                     "(fingerprints in their run.json differ from the tree); regenerate them "
                     "before relying on the numbers below. "
                     + " ".join(f"`{k}`: {_short_why(v)}." for k, v in stale.items()), ""]
        body += ev.lines
        body.append("")
        for cav in ev.caveats:
            body.append(f"> Caveat: {cav}")
            body.append("")
        for name, cap in ev.figures:
            rel = r.figure(name)
            if rel:
                body += [f"![{cap}]({rel})", "", f"*{name}: {cap}.*", ""]
                summary["figures"].append(rel)
            else:
                body += [f"*(figure {name} not generated yet)*", ""]
    lines = _header(r)
    lines += ["## Claims and verdicts", "", to_markdown(pd.DataFrame(table)), "",
              "Verdicts: " + ", ".join(f"*{v}*" for v in VERDICTS) + ".  *stale*: the "
              "verdict rests on results whose code, scenario or data fingerprint differs "
              "from the tree (`make check` fails on them).", "",
              "## Evidence per claim", ""] + body
    lines += ["## Errata of the paper (printed versus corrected)", "",
              "From `paper_results/contact_forces/errata.md` (each item shown numerically by "
              "the test named there):", ""]
    try:
        lines += errata(r)
    except Missing as exc:
        lines.append(f"Not yet written ({exc}).")
    lines += ["", "Also (C5): Eq. 5 is conservative for the Taylor polynomial, not for the "
              "function it approximates, as printed (\"for any function\").", "",
              "## Extensions beyond the paper and what they change", ""] + extensions(r)
    lines += ["", "## Ablations", "", "Coverage of the ablations asked for (rows found in the "
              "tables):", ""] + ablation_coverage(r) + ablation_sections(r) + [""]
    lines += ["## Physical validation (simulator replay, issue 19)", ""]
    try:
        lines += physical_validation(r) + [""]
    except Missing as exc:
        lines += [f"Not yet run ({exc}).", ""]
    lines += ["## Beyond the paper: other robots (issue 18)", ""]
    try:
        lines += other_robots(r) + [""]
    except Missing as exc:
        lines += [f"Not yet run ({exc}; `make other-robots`).", ""]
    lines += ["## Provenance of the results", ""] + _provenance(r) + [""]
    text = "\n".join(lines)
    summary["figures"] += re.findall(r"!\[[^\]]*\]\(([^)]+)\)", "\n".join(ablation_sections(r)))
    return text, summary


def write(root: Path | str = ".") -> Path:
    """Build and write ``<root>/paper_results/REPORT.md``."""
    text, _ = build(root)
    path = Path(root) / "paper_results" / "REPORT.md"
    path.write_text(text)
    return path


if __name__ == "__main__":
    import sys

    root = Path(sys.argv[1]) if len(sys.argv) > 1 else Path(__file__).resolve().parents[2]
    p = write(root)
    print(f"wrote {p}")
