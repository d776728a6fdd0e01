"""repro.motion.nlp.Solver: reuse of the built nlpsol, IPOPT's derivative checker, multi-start.

References: IPOPT's own derivative checker judged against an independent
bound on the forward-difference error (second central differences and the
measured rounding level of every row, from function values only); a fresh
solver as the reference of a reused one.
"""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

from repro.errors import ScenarioError
from repro.motion import nlp, problem, scenario

FLEX = scenario.scenario_dir() / "2d-flexing.toml"


@pytest.fixture(scope="module")
def quick_problem():
    sc = scenario.load(FLEX, quick=True).with_overrides(
        constraints={"method": "taylor", "intervals_per_span": 1})
    return problem.build(sc)


def _start(pb, seed: int = 0, sigma: float = 0.01) -> np.ndarray:
    """A physical test point: the initial guess with its free control points moved."""
    rng = np.random.default_rng(seed)
    x = (pb.x0 + rng.normal(0.0, sigma, pb.x0.shape) * ~pb.fixed).reshape(-1)
    return np.clip(x, pb.lbx.reshape(-1), pb.ubx.reshape(-1))


# --------------------------------------------------------------------------- solver reuse
@pytest.mark.slow
def test_solver_is_built_once_and_logs_are_split(quick_problem, tmp_path):
    s = nlp.Solver(quick_problem, log_dir=tmp_path / "reused", max_iter=4)
    a = s.solve()
    b = s.solve(a.P)
    assert a.extras["t_construct"] > 0 and not a.extras["solver_reused"]
    assert b.extras["t_construct"] == 0.0 and b.extras["solver_reused"]
    for sol in (a, b):  # one IPOPT run per log file, cut from the instance's journal
        text = open(sol.log).read()
        assert text.count("This is Ipopt") == 1 and text.count("EXIT:") == 1
        assert "OverallAlgorithm" in text
    # the reused solver gives what a freshly built one gives from the same start
    c = nlp.Solver(quick_problem, log_dir=tmp_path / "fresh", max_iter=4).solve(a.P)
    assert c.extras["t_construct"] > 0
    assert b.iterations == c.iterations and b.status == c.status
    assert np.allclose(b.P, c.P, rtol=0, atol=1e-12) and np.isclose(b.cost, c.cost, rtol=1e-12)


# --------------------------------------------------------------------------- derivative checker
def _forward_difference_bound(pb, x: np.ndarray, h: float) -> tuple[np.ndarray, np.ndarray]:
    """Independent bound on |forward difference − derivative| for f (row 0) and every g row.

    With step h_j = h·max(1, |x_j|) (IPOPT's), the forward difference of F_r along x_j
    differs from ∂F_r/∂x_j by (h_j/2)·F_r'' (truncation) plus at most 2·ρ_r/h_j
    (rounding of the two evaluations, ρ_r the rounding level of row r).  F_r'' is the
    second central difference with step 1e-4; ρ_r is half the largest second
    difference with step 1e-10 over all variables (curvature contributes ~1e-20 there:
    what remains is rounding).  Both from function values only.  Bound: twice each
    term.  Returns (bound (1 + n_g, n_x), rounding level (1 + n_g,)).
    """
    tr = pb.nlp
    n = x.size
    fg = ca.Function("fg", [tr.x], [ca.vertcat(tr.f, tr.g)]).map(n)
    I = np.eye(n)
    F0 = np.asarray(ca.Function("fg1", [tr.x], [ca.vertcat(tr.f, tr.g)])(x)).ravel()[:, None]

    def second_difference(step):
        X = x[:, None]
        return np.asarray(fg(X + step * I)) - 2 * F0 + np.asarray(fg(X - step * I))

    d2 = second_difference(1e-4) / 1e-8
    rho = np.max(np.abs(second_difference(1e-10)), axis=1) / 2
    hj = h * np.maximum(1.0, np.abs(x))
    return hj[None, :] * np.abs(d2) + 8.0 * rho[:, None] / hj[None, :], rho


@pytest.mark.slow
def test_ipopt_derivative_checker_flags_only_forward_difference_error(quick_problem):
    """IPOPT's checker (first order) at a physical start point: every entry it flags is
    within the forward-difference error bound, i.e. no derivative error above it.

    IPOPT flags an entry when |approx − exact| >= tol·max(|approx|, tol): for tiny
    derivatives an absolute 1e-8 at tol = 1e-4, far below the truncation error
    h/2·|F''| of the drift rows (scaled by 1/ε = 5e4, |F''| ~ 1e5) and the rounding of
    rows whose intermediate values are large; so flags are expected and say nothing by
    themselves.  The entries beyond the independent bound would be real errors: none.
    """
    pb = quick_problem
    tr = pb.nlp
    h, tol = 1e-7, 1e-4
    x = _start(pb)
    s = nlp.Solver(pb, max_iter=1, derivative_test="first-order", derivative_test_tol=tol,
                   derivative_test_perturbation=h, derivative_test_radius=0.0,
                   derivative_test_print_all=True)
    dc = s.solve(x).derivative_check
    E = dc["entries"]
    n_x, n_g = pb.n_params, tr.lbg.size
    # every variable (the 54 fixed control points included: the checker works on the full
    # NLP before fixed_variable_treatment = make_parameter removes them) x (f, every g row)
    assert len(E) == n_x * (1 + n_g) and E.col.max() == n_x - 1
    assert dc["errors"] == int(E.flagged.sum()) > 0
    # the entries agree with CasADi's Jacobian of the same functions (up to the rounding
    # of the two evaluation orders, ~1e-12 on the rows scaled by 1/ε)
    J = np.asarray(ca.DM(ca.Function("J", [tr.x], [ca.jacobian(tr.g, tr.x)])(x)).full())
    jg = E[E.kind == "jac_g"]
    assert np.allclose(jg.exact.to_numpy(), J[jg.row, jg.col], rtol=1e-10, atol=1e-10)
    bound, rho = _forward_difference_bound(pb, x, h)
    r = np.where(E.kind == "grad_f", 0, E.row + 1)
    d = np.abs(E.approx - E.exact).to_numpy()
    b = bound[r, E.col]
    flagged = E.flagged.to_numpy()
    unexplained = flagged & (d > b)
    assert not unexplained.any(), E[unexplained].head()
    assert np.max(d[flagged] / b[flagged]) <= 1.0
    # the rows scaled by 1/ε carry the rounding (ρ ~ 1e-11 vs 1e-15 for torques)
    pose = tr.slices["contact_pose"]
    torque = tr.slices["torque"]
    rho_pose = rho[pose.start + 1:pose.stop + 1].max()
    assert rho_pose > 1e3 * rho[torque.start + 1:torque.stop + 1].max()
    # the criterion has teeth: a Jacobian wrong by 0.1 % on the torque rows is caught
    wrong = E.exact.to_numpy() * np.where((E.kind == "jac_g") & (E.row >= torque.start)
                                          & (E.row < torque.stop), 1.001, 1.0)
    dw = np.abs(E.approx.to_numpy() - wrong)
    assert int(np.sum(dw > b)) > 100


def test_derivative_test_settings_validated():
    raw = scenario.load(FLEX).to_dict()
    raw["solver"]["derivative_test_radius"] = -1.0
    with pytest.raises(ScenarioError, match=r"^solver\.derivative_test_radius"):
        scenario.from_dict(raw)
    raw["solver"]["derivative_test_radius"] = 0.0
    raw["solver"]["derivative_test_print_all"] = "yes"
    with pytest.raises(ScenarioError, match=r"^solver\.derivative_test_print_all"):
        scenario.from_dict(raw)


# --------------------------------------------------------------------------- multi-start
@pytest.mark.slow
def test_multistart_seeds_give_different_starts_and_record_the_spread(quick_problem):
    pb = quick_problem
    free = ~pb.fixed.reshape(-1)
    x_ref = pb.x0.reshape(-1)
    scale = 0.02
    out = {}
    for seed in (0, 1):
        sol = nlp.solve(pb, seed=seed, multistart=1, multistart_scale=scale)
        ms = sol.extras["multistart"]
        starts = sol.extras["multistart_starts"]
        assert ms["seed"] == seed and ms["starts"] == 2 == len(sol.multistart_costs)
        # start 0 is the initial guess; start 1 moves the free control points only
        assert np.array_equal(starts[0], x_ref)
        d = starts[1] - x_ref
        assert np.all(d[~free] == 0.0) and np.all(d[free] != 0.0)
        assert 0.5 * scale < np.std(d[free]) < 1.5 * scale  # σ = multistart_scale
        assert np.isclose(ms["runs"][1]["distance"], np.linalg.norm(d))
        ok = [c for c in sol.multistart_costs if np.isfinite(c)]
        assert len(ok) == ms["successful"] >= 1
        assert ms["cost_spread"] == pytest.approx(max(ok) - min(ok), abs=1e-9)
        assert sol.success and sol.cost == pytest.approx(min(ok))
        out[seed] = (starts[1], sol.multistart_costs, ms["cost_spread"])
        print(f"seed {seed}: costs {sol.multistart_costs}, spread {ms['cost_spread']:.3g}")
    # different seeds, different perturbed starts (and the same seed is reproducible:
    # numpy.random.default_rng(seed) drawn once per free variable)
    assert np.abs(out[0][0] - out[1][0]).max() > 0.01
    again = np.random.default_rng(1).normal(0.0, scale, int(free.sum()))
    assert np.allclose(out[1][0][free] - x_ref[free], again, rtol=0, atol=1e-15)


def test_ipopt_timing_statistics_parse_cpu_and_wall(tmp_path):
    """The timing parser reads IPOPT's user CPU, sys and wall times (a real IPOPT log)."""
    import casadi as ca

    from repro.motion.nlp import _parse_timing

    line = "OverallAlgorithm....................:     12.500 (sys:      0.250 wall:     20.000)"
    t = _parse_timing(line)
    assert (t["overall"], t["overall_sys"], t["overall_wall"]) == (12.5, 0.25, 20.0)
    assert _parse_timing("OverallAlgorithm....: 3.0") == {"overall": 3.0}   # older format
    x = ca.MX.sym("x", 2)
    log = tmp_path / "ipopt.log"
    s = ca.nlpsol("s", "ipopt", {"x": x, "f": (x[0] - 1) ** 2 + (x[1] - 2) ** 4},
                  {"ipopt": {"print_timing_statistics": "yes", "output_file": str(log),
                             "file_print_level": 5, "print_level": 0, "sb": "yes"},
                   "print_time": False})
    s(x0=[0.0, 0.0])
    t = _parse_timing(log.read_text())
    assert {"overall", "overall_wall", "function_evaluations", "function_evaluations_wall"} \
        <= set(t)
    assert 0.0 <= t["function_evaluations_wall"] <= t["overall_wall"] + 1e-3
