"""Ablation ``ablation-contact-weights``: μ and the weights β, α of Eq. 9 on the closed form.

The friction coefficient μ and the weights β (hand contacts) and α
(tangential) of Eq. 9, on the paper's closed-form forces (Eqs. 9–15).

One case = (μ, β_hands, α) applied to every stance and wrench of the bench-contact
test set (3D HRP-2 [and Talos] double support, single support, flexing with both
hands on a table; planar hrp2_2d stances; static and dynamic wrenches).  The
forces depend on β and α only, Eq. 8 on μ too.  Measured: fraction of problems
where the closed form violates Eq. 8 (cone or unilaterality beyond 1e-6 m g),
the same restricted to the problems where admissible forces exist (exact-cone
SOCP, Clarabel), worst cone and unilaterality violations relative to m g, the
hands' share of the vertical load on the flexing stances (static), and the
closed form's cost relative to the SOCP optimum of the same weighted cost where
the SOCP is feasible (how much the cones change the minimiser).
Table ``paper_results/ablations/contact_weights.csv``, figure
``figures/ablations_contact_weights.png``.
"""

from __future__ import annotations

import functools
import warnings

import numpy as np
import pandas as pd

from repro.contact import (
    ContactSOCP,
    closed_form,
    closed_form_2d,
    cone_violation,
    objective,
    stance_arrays,
    unilaterality_violation,
)
from repro.contact.planar import solve_qp_2d
from repro.errors import InfeasibleContactError, SolverError
from repro.results import sweeps
from repro.results.plotting import plt, savefig
from repro.studies import RunContext
from repro.studies import _ablations_common as _ac
from repro.studies._ablations_common import (
    contact_test_set,
    figure_path,
    table_path,
    with_weights,
)

NAME = "ablation-contact-weights"
RESULTS_DIR = _ac.RESULTS_DIR
RUN_JSON = _ac.run_json("contact_weights")
DESCRIPTION = "ablation: μ and β/α of Eq. 9 on the closed-form forces (Eq. 8 violations, load)"
DEFAULT_SEED = 7


def config(quick: bool) -> dict:
    """The grid of μ, β_hands and α (a small one for quick runs)."""
    if quick:
        return {"mus": [0.3, 0.8], "beta_hands": [0.25, 4.0], "alphas": [0.5, 2.0]}
    return {"mus": [0.2, 0.3, 0.5, 0.8, 1.0], "beta_hands": [0.1, 0.25, 1.0, 4.0, 10.0],
            "alphas": [0.25, 0.5, 1.0, 2.0, 4.0]}


def _base(quick: bool, seed: int) -> list:
    """One problem per (robot, stance, wrench): the β = α = 1 variant at the first μ."""
    problems, _ = contact_test_set(quick, seed)
    pinv = [p for p in problems if p.variant == "pinv"]
    mu0 = min(p.mu for p in pinv)
    return [p for p in pinv if p.mu == mu0]


def _planar_metrics(contacts, F):
    mu = np.array([c.mu for c in contacts])
    return (float(max(0.0, np.max(np.abs(F[:, 0]) - mu * F[:, 1]))),
            float(max(0.0, -F[:, 1].min())),
            0.5 * float(np.sum(np.array([[c.beta * c.alpha, c.beta] for c in contacts])
                               * F ** 2)))


def measure(p: dict, seed: int) -> dict:
    """One (μ, β_hands, α) over the test set."""
    rows = []
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        for pr in _base(p["quick_set"], p["set_seed"]):
            cs = with_weights(pr, p["mu"], p["beta_hands"], p["alpha"])
            if pr.planar:
                F = closed_form_2d(cs, pr.wrench)
                cv, uv, obj = _planar_metrics(cs, F)
                try:
                    s = solve_qp_2d(cs, pr.wrench, solver="quadprog")
                    ref = float(s.objective)
                except (InfeasibleContactError, SolverError):
                    ref = None
                share = F[-1, 1] / F[:, 1].sum() if pr.stance == "2d_feet_hand" else np.nan
            else:
                F = closed_form(cs, pr.wrench)
                _, _, mu, _ = stance_arrays(cs)
                cv, uv, obj = cone_violation(F, mu), unilaterality_violation(F), \
                    objective(cs, F)
                try:
                    ref = float(ContactSOCP(cs, weight=pr.weight).solve(pr.wrench).objective)
                except (InfeasibleContactError, SolverError):
                    ref = None
                hands = np.array(["hand" in c.name for c in cs])
                share = F[hands, 2].sum() / F[:, 2].sum() if hands.any() else np.nan
            tol = 1e-6 * pr.weight
            rows.append({"stance": f"{pr.robot}/{pr.stance}", "violates": cv > tol or uv > tol,
                         "feasible": ref is not None, "cv": cv / pr.weight, "uv": uv / pr.weight,
                         "share": share, "cost_ratio": obj / ref if ref else np.nan,
                         "static": pr.wrench_kind == "static"})
    d = pd.DataFrame(rows)
    feas = d[d.feasible]
    flex = d[d.static & d.share.notna()]
    return {
        "problems": int(len(d)), "feasible_problems": int(len(feas)),
        "fraction_violating_eq8": float(d.violates.mean()),
        "fraction_violating_eq8_feasible": float(feas.violates.mean()) if len(feas) else np.nan,
        "max_cone_violation_rel_weight": float(d.cv.max()),
        "max_unilaterality_violation_rel_weight": float(d.uv.max()),
        "hands_share_static_mean": float(flex.share.mean()) if len(flex) else np.nan,
        "min_cost_ratio_to_socp": float(feas.cost_ratio.min()) if len(feas) else np.nan,
    }


def cases(cfg: dict, quick: bool, seed: int) -> list[dict]:
    """One case per (μ, β_hands, α) of ``cfg``, on the test set of ``quick`` and ``seed``."""
    return sweeps.grid(mu=cfg["mus"], beta_hands=cfg["beta_hands"], alpha=cfg["alphas"],
                       quick_set=[bool(quick)], set_seed=[int(seed)])


def figure(df: pd.DataFrame, path) -> None:
    """Draw the sweep's table ``df`` into ``path``."""
    ok = df[df.status == "ok"]
    mus = sorted(ok.mu.unique())
    fig, ax = plt.subplots(1, 3, figsize=(15, 4.2))
    mid = mus[len(mus) // 2]
    piv = ok[ok.mu == mid].pivot_table(index="alpha", columns="beta_hands",
                                       values="fraction_violating_eq8_feasible")
    im = ax[0].imshow(100 * piv.to_numpy(), origin="lower", cmap="viridis", aspect="auto")
    ax[0].set_xticks(range(piv.shape[1]), [f"{b:g}" for b in piv.columns])
    ax[0].set_yticks(range(piv.shape[0]), [f"{a:g}" for a in piv.index])
    ax[0].set_xlabel("β of the hand contacts")
    ax[0].set_ylabel("α (tangential weight)")
    ax[0].set_title(f"closed form violates Eq. 8 [% of feasible problems], μ = {mid:g}",
                    fontsize=9)
    ax[0].grid(False)
    fig.colorbar(im, ax=ax[0])
    for a_ in sorted(ok.alpha.unique()):
        g = ok[(ok.alpha == a_) & (ok.beta_hands == 1.0 if (ok.beta_hands == 1.0).any()
                                   else ok.beta_hands == ok.beta_hands.min())]
        g = g.sort_values("mu")
        ax[1].plot(g.mu, 100 * g.fraction_violating_eq8_feasible, "o-", label=f"α = {a_:g}")
    ax[1].set_xlabel("μ")
    ax[1].set_ylabel("violates Eq. 8 [% of feasible problems]")
    ax[1].set_title("versus μ (β_hands = 1)", fontsize=9)
    ax[1].legend(fontsize=7)
    for a_ in sorted(ok.alpha.unique()):
        g = ok[(ok.alpha == a_) & (ok.mu == mid)].sort_values("beta_hands")
        ax[2].semilogx(g.beta_hands, 100 * g.hands_share_static_mean, "o-", label=f"α = {a_:g}")
    ax[2].set_xlabel("β of the hand contacts")
    ax[2].set_ylabel("hands' share of the vertical load [%] (static, mean)")
    ax[2].set_title("load moved by β", fontsize=9)
    ax[2].legend(fontsize=7)
    fig.suptitle("Ablation: μ, β, α on the closed-form contact forces (bench-contact test set)",
                 fontsize=10)
    fig.tight_layout()
    savefig(fig, path)


@functools.cache
def _cfg_note(n: int) -> str:
    return (f"{n} problems per case (bench-contact test set, β = α = 1 variant, every stance and "
            "wrench) with the case's μ, β of the hand contacts (feet β = 1) and α of every "
            "contact.  violating = cone or unilaterality violation > 1e-6 m g; _feasible: over "
            "the problems where the exact-cone SOCP (planar: exact QP) finds admissible forces; "
            "cost ratio: closed-form cost / SOCP optimum of the same weighted cost (≤ 1: the "
            "closed form is the unconstrained minimiser).")


def run(ctx: RunContext) -> dict:
    """Run the sweep (resumable) and write its table and figure; returns the summary."""
    cfg = config(ctx.quick)
    ctx.config.update({**cfg, "quick_set": ctx.quick, "set_seed": ctx.seed})
    n = len(_base(ctx.quick, ctx.seed))
    sw = sweeps.Sweep(NAME, cases(cfg, ctx.quick, ctx.seed), measure,
                      table_path(ctx, "contact_weights"), seed=ctx.seed,
                      title="Ablation: μ and β/α on the closed-form contact forces",
                      note=_cfg_note(n))
    df = sweeps.run_sweep(sw, show_progress=ctx.show_progress)
    figure(df, figure_path(ctx, "contact_weights"))
    ok = df[df.status == "ok"]
    out = {"sweep": sweeps.summary(df), "table": str(sw.results), "problems_per_case": n}
    if len(ok):
        best = ok.loc[ok.fraction_violating_eq8_feasible.idxmin()]
        worst = ok.loc[ok.fraction_violating_eq8_feasible.idxmax()]
        out["least_violating"] = {k: float(best[k]) for k in
                                  ("mu", "beta_hands", "alpha", "fraction_violating_eq8_feasible")}
        out["most_violating"] = {k: float(worst[k]) for k in
                                 ("mu", "beta_hands", "alpha", "fraction_violating_eq8_feasible")}
    return out
