"""Solve a motion problem: the outer loops around the one IPOPT driver.

``solve(problem)`` runs, for every robot and every constraint method:

1. **continuation** on the drift tolerance (``constraints.drift_continuation``: looser
   bands first, each warm-starting the next, solved to tol 1e-3 only; a numerical
   device, not a parameter of the motion);
2. **exchange method** for the collision rows (``constraints.collision = "exchange"``):
   the (slot, pair) rows start with those whose smallest coefficient at the initial
   guess is below ``collision_activation`` [m]; after each solve every pair on every
   slot is evaluated, rows below the activation distance join the set, and the problem
   is re-solved (warm start) while a row outside the set is violated, at most
   ``collision_rounds`` solves (``"all"`` imposes every row from the start); the
   robot–environment rows (``constraints.environment``) take the same rounds, a row
   active when its best candidate's smallest coefficient is below its obstacle's margin
   plus ``collision_activation``, and the separating face of every box row updated after
   each solve (:func:`repro.dynamics.environment.separating_faces`: the face proving the
   most clearance; an imposed row switches only for ``environment_switch`` [m] more);
3. **margin loop** (``method = "taylor_model"``): every row family built on polynomials
   (torques, the closed-form forces through D2, contact drift, collision distances)
   tightened per interval by the rigorous margins of its polynomial
   (:mod:`repro.motion.margins`), re-solved until the certificate of every family proves
   its limits at the solution;
4. **multi-start** (``solver.multistart = k > 0``): k further runs of the chain from the
   initial guess plus seeded Gaussian noise (``numpy.random.default_rng(seed)``, σ =
   ``multistart_scale`` [m, rad]) on the free control points; the best successful one is
   returned and every start recorded.

5. **guess and recovery** (``solver.guess``, ``solver.recovery``): the chain starts at
   the key postures interpolated in time, or (``guess = "contacts"``) at the
   contact-satisfying, balance-aware guess of :mod:`repro.motion.guesses`.  When the
   chain fails, the stages of ``solver.recovery`` are tried in order, each a full chain,
   until one succeeds:

   * ``"elastic"``: the elastic problem of :mod:`repro.motion.diagnosis` from the same
     start (always run first: it is the failure's diagnosis, attached as
     ``extras["diagnosis"]``); when it reaches zero slack the problem is feasible from
     its iterate and the chain is warm-started there (relaxed → exact rows);
   * ``"contacts"``: the chain from the contact guess (skipped when it was the start);
   * ``"slow"``: the same scenario ``slow_factor`` times slower (every time scaled;
     slower motions need smaller torques and friction) solved from the start, its
     control points — the same path on a uniformly scaled knot vector — then the start
     of the requested duration (slow → requested duration).

   Every IPOPT solve of every stage is a row of ``rounds`` (column ``stage``); a stage
   that succeeds is recorded in ``extras["recovered_by"]``.

The returned :class:`repro.motion.ipopt.Solution` is the last run's, with iterations and
times summed over every run, ``rounds`` a table of the runs, and ``success`` False unless
the last IPOPT run succeeded, no collision row outside the set is violated and (for
``taylor_model``) the certificate proved every row.
"""

from __future__ import annotations

import math
import tempfile
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from repro.errors import SolverError
from repro.motion import ipopt
from repro.motion.problem import Problem
from repro.motion.transcription import Transcription, slot_transforms


def collision_minima(prob: Problem, P: np.ndarray) -> np.ndarray:
    """(S, n_pairs) smallest coefficient of every sphere-pair distance on every slot at
    control points P [m] (Bernstein coefficients of the interpolants; samples for grid)."""
    C = prob.distances.values(P)
    _, T = slot_transforms(prob)
    return np.einsum("ikm,ikr->imr", T, C).min(axis=1)


def environment_minima(prob: Problem, P: np.ndarray) -> np.ndarray:
    """(S, n_rows, F) smallest coefficient of every candidate (a box's faces) of every
    robot–environment row on every slot at control points P [m] (-inf where a row has
    fewer candidates; Bernstein coefficients, samples for grid)."""
    from repro.dynamics.environment import candidate_minima

    _, T = slot_transforms(prob)
    return candidate_minima(prob.environment, P, T)


class _Chain:
    """One run of continuation + exchange (+ margin loop) from one start."""

    def __init__(self, prob: Problem, opts: dict[str, Any], log_dir: Path,
                 show_progress: bool, tag: str = ""):
        self.prob, self.opts, self.log_dir = prob, opts, log_dir
        self.show_progress, self.tag = show_progress, tag
        self.cons = prob.scenario.constraints
        self.records: list[dict] = []
        self.sols: list[ipopt.Solution] = []
        self.cost_ref: float | None = None
        self.active = None
        self.drift_stage: float | None = None
        self.tightening: dict[str, tuple[np.ndarray, np.ndarray]] = {}
        self.row_active: dict[str, np.ndarray] = {}
        self.env_active = None

    def transcription(self, full: bool = False) -> Transcription:
        """The transcription of the current state of the loops (``full``: every torque and
        force row, for the exchange method's check)."""
        tr = Transcription(self.prob, self.active, self.drift_stage, check=not full,
                           row_active=None if full else self.row_active,
                           environment_active=self.env_active)
        if self.tightening:
            for fam, (lo, hi) in self.tightening.items():
                if fam in tr.by_name:
                    tr.by_name[fam].tighten(lo, hi)
            tr.refresh_bounds()
            bad = {f.name: float(np.max(f.lb - f.ub)) for f in tr.families
                   if np.any(f.lb > f.ub)}
            if bad:
                exc = SolverError(
                    "taylor_model: the margins leave no room between the limits of "
                    + ", ".join(f"{k} (overlap {v:.3g} in row units)" for k, v in bad.items())
                    + ": refine the intervals or raise the order", "margin_infeasible")
                exc.families = bad  # type: ignore[attr-defined]
                raise exc
        return tr

    def run(self, tr: Transcription, x: np.ndarray) -> ipopt.Solution:
        o = self.opts
        if self.drift_stage is not None:
            # an intermediate continuation stage only has to bring the motion within the
            # looser band for the next stage to start near-feasible: stop at the first
            # iterate that is feasible (rows to 1e-3, scaled) with a modest optimality error
            # (0.1) instead of converging (measured on flexing-hrp2 quick: the converging
            # stage oscillated for 200+ iterations around an optimum the next stage leaves)
            o = {**o, "tol": max(o["tol"], 1e-3), "acceptable_tol": 1e-1,
                 "acceptable_iter": 1, "acceptable_constr_viol_tol": 1e-3}
        n = len(self.sols) + 1
        log = self.log_dir / f"ipopt{self.tag}_{n:02d}.log"
        sol = ipopt.solve(tr, x, o, log, self.show_progress, self.cost_ref)
        self.sols.append(sol)
        return sol

    def _row_distances(self, x: np.ndarray) -> dict[str, np.ndarray]:
        """Scaled distance of every row of the exchanged families to its nearest bound at
        x (negative: violated)."""
        full = self.transcription(full=True)
        ev = full.evaluation(x, False)
        out = {}
        for name in self.cons["exchange"]:
            f = full.by_name.get(name)
            if f is not None:
                v = f.values(ev)
                out[name] = np.minimum(v - f.lb, f.ub - v)
        return out

    def exchange(self, x: np.ndarray) -> tuple[ipopt.Solution, np.ndarray]:
        """Solves while a row outside the exchange sets (collision pairs; the torque and
        force rows of ``constraints.exchange``) is violated at the solution, each round
        adding the rows within the activation distance, at most ``collision_rounds``."""
        prob, cons = self.prob, self.cons
        ex = bool(cons["exchange"])
        if ex and not self.row_active:
            thr = float(cons["exchange_activation"])
            self.row_active = {k: d <= thr for k, d in self._row_distances(x).items()}
        mode = cons["collision"]
        env_ex = self.env_active is not None and cons["environment"] == "exchange"
        rounds = int(cons["collision_rounds"]) if (mode == "exchange" or ex or env_ex) else 1
        sol = None
        for _ in range(rounds):
            tr = self.transcription()
            sol = self.run(tr, x)
            x = sol.extras["x"]
            sl = tr.slices.get("collision", slice(0, 0))
            rec = {"solve": len(self.sols), "status": sol.status,
                   "iterations": sol.iterations, "solve_time_s": sol.solve_time,
                   "cost": sol.cost, "rows": tr.ng, "collision_rows": sl.stop - sl.start,
                   "drift_stage_m": (tr.drift_tolerance)}
            outside_any = False
            if self.active is not None:
                mins = collision_minima(prob, sol.P)
                outside = ~self.active & (mins < cons["collision_margin"] - 1e-6)
                rec["violated_outside_set"] = int(outside.sum())
                rec["min_distance_m"] = float(mins.min())
                self.active = self.active | (~self.active
                                             & (mins < cons["collision_activation"]))
                outside_any |= bool(outside.any())
            if self.env_active is not None:
                outside_any |= self._environment_round(sol.P, rec, tr)
            if ex:
                thr = float(cons["exchange_activation"])
                for name, d in self._row_distances(x).items():
                    m = self.row_active[name]
                    out = ~m & (d < -1e-6)
                    rec[f"{name}_rows_active"] = int(m.sum())
                    rec[f"{name}_violated_outside_set"] = int(out.sum())
                    self.row_active[name] = m | (d <= thr)
                    outside_any |= bool(out.any())
            self.records.append(rec)
            if self.active is None and self.env_active is None and not ex:
                break
            if not outside_any:
                sol.extras["exchange"] = "converged"
                break
            sol.extras["exchange"] = "rows violated outside the set"
            if not sol.success:
                break
        return sol, x

    def _environment_start(self, P: np.ndarray) -> None:
        """Separating faces at the start (the best candidate) and the initial set."""
        from repro.dynamics.environment import separating_faces

        env = self.prob.environment
        mins = environment_minima(self.prob, P)
        env.set_choice(separating_faces(mins))
        best = mins.max(axis=2)
        margin = np.array([r.margin for r in env.rows])[None, :]
        self.env_active = ((best < margin + self.cons["collision_activation"])
                           if self.cons["environment"] == "exchange"
                           else np.ones(best.shape, dtype=bool))

    def _environment_round(self, P: np.ndarray, rec: dict, tr: Transcription) -> bool:
        """After a solve: rows outside the set violated (on their best candidate), the
        separating faces updated, the set grown.  Returns whether a row outside was
        violated."""
        from repro.dynamics.environment import separating_faces

        env, cons = self.prob.environment, self.cons
        mins = environment_minima(self.prob, P)
        margin = np.array([r.margin for r in env.rows])[None, :]
        best = mins.max(axis=2)
        outside = ~self.env_active & (best < margin - 1e-6)
        new = separating_faces(mins, env.choice, self.env_active,
                               float(cons["environment_switch"]))
        sl = tr.slices.get("environment", slice(0, 0))
        rec["environment_rows"] = sl.stop - sl.start
        rec["environment_violated_outside_set"] = int(outside.sum())
        rec["environment_clearance_m"] = float((best - margin).min())
        rec["environment_face_switches"] = int((new != env.choice)[self.env_active].sum())
        env.set_choice(new)
        if cons["environment"] == "exchange":
            self.env_active = self.env_active | (best < margin + cons["collision_activation"])
        return bool(outside.any())

    def solve(self, x: np.ndarray) -> ipopt.Solution:
        prob, cons = self.prob, self.cons
        if prob.environment is not None:
            self._environment_start(prob.x0)
        if prob.distances is not None:
            mins0 = collision_minima(prob, prob.x0)
            self.active = ((mins0 < cons["collision_activation"])
                           if cons["collision"] == "exchange" else np.ones_like(mins0, bool))
        if self.cost_ref is None:
            self.cost_ref = max(Transcription(prob, self.active).evaluate(x, False)["cost"],
                                1e-12)
        for stage in sorted(cons["drift_continuation"], reverse=True):
            self.drift_stage = stage
            _, x = self.exchange(x)
        self.drift_stage = None
        if prob.method == "taylor_model":
            sol = self._margin_loop(x)
        else:
            sol, _ = self.exchange(x)
        return self._totals(sol)

    # ------------------------------------------------------------------ taylor_model
    def _margin_loop(self, x: np.ndarray) -> ipopt.Solution:
        """Every polynomial family (torque, closed-form force, drift, collision) that its
        certificate does not prove tightened by the rigorous margins of its polynomial
        (:mod:`repro.motion.margins`, on subdivided intervals), re-solved until the
        certificate of every family proves its limits at the solution, at most
        ``constraints.margin_rounds`` solves.  Margins only grow (the elementwise maximum
        of ``margin_inflate`` × the measured ones); round 0 is the plain rows.  When the
        margins close a family's band the loop stops ``margin_infeasible`` naming it."""
        from repro.motion import margins as mg

        prob, cons = self.prob, self.cons
        order, depth = cons["certify_order"], cons["certify_max_depth"]
        inflate = float(cons["margin_inflate"])
        tr0 = self.transcription()
        qs = mg.quantities(prob, tr0)
        acc: dict[str, tuple[np.ndarray, np.ndarray]] = {}
        rounds, sol, status = [], None, "not_certified"
        blocked: dict[str, float] = {}
        for r in range(int(cons["margin_rounds"])):
            self.tightening = {k: v for k, v in acc.items()}
            try:
                sol, x = self.exchange(x)
            except SolverError as exc:
                if exc.status != "margin_infeasible":
                    raise
                status = "margin_infeasible"
                blocked = getattr(exc, "families", {})
                rounds.append({"round": r, "solve": len(self.sols),
                               "blocked": ", ".join(blocked),
                               **{f"{k}_overlap": v for k, v in blocked.items()}})
                break
            if not sol.success:
                status = "solver_failed"
                break
            cert = mg.certify_all(prob, qs, sol, order, depth)
            rec = {"round": r, "solve": len(self.sols)}
            ok = True
            for fam, c in cert.items():
                s = c["summary"]
                rec[f"{fam}_status"] = s["status"]
                for k in ("proved", "violated", "undecided"):
                    rec[f"{fam}_{k}"] = s[k]
                ok &= s["status"] == "proved"
            if ok:
                status = "certified"
                rounds.append(rec)
                break
            for q in qs:
                # a proved family needs no (more) margin: tightening it could only take
                # room from the others (its rows keep any margin of earlier rounds)
                if cert[q.family]["summary"]["status"] == "proved":
                    continue
                lo, hi = mg.polynomial_margin(q.function(sol), prob.edges, q.coefficients(sol),
                                              max(order, prob.order))
                lo, hi = inflate * lo, inflate * hi
                if q.family in acc:
                    lo, hi = np.minimum(acc[q.family][0], lo), np.maximum(acc[q.family][1], hi)
                acc[q.family] = (lo, hi)
                rec[f"{q.family}_margin"] = float(max(hi.max(), -lo.min()))
            rounds.append(rec)
        sol = sol if sol is not None else self.sols[-1]
        sol.extras["margin_loop"] = status
        sol.extras["margin_rounds"] = pd.DataFrame(rounds)
        sol.extras["margin_max"] = {k: float(max(v[1].max(), -v[0].min()))
                                    for k, v in acc.items()}
        if status != "certified":
            sol.success = False
            sol.status = f"{sol.status}; margin loop {status}" + (
                f" ({', '.join(blocked)})" if blocked else "")
        return sol

    def _totals(self, sol: ipopt.Solution) -> ipopt.Solution:
        sols = self.sols
        sol.rounds = pd.DataFrame(self.records)
        sol.iterations = int(sum(s.iterations for s in sols))
        sol.solve_time = float(sum(s.solve_time for s in sols))
        sol.t_function = float(sum(s.t_function for s in sols))
        sol.t_linear_algebra = float(sum(s.t_linear_algebra for s in sols))
        sol.extras["t_construct"] = float(sum(s.extras["t_construct"] for s in sols))
        sol.extras["t_setup"] = float(sum(s.extras["t_setup"] for s in sols))
        sol.extras["solves"] = len(sols)
        sol.extras["cost_ref"] = self.cost_ref
        sol.extras["statuses"] = [s.status for s in sols]
        if sol.extras.get("exchange") == "rows violated outside the set":
            sol.success = False
            sol.status = f"{sol.status}; exchange method did not converge"
        return sol


def solve(prob: Problem, log_dir: str | Path | None = None, show_progress: bool = False,
          seed: int = 0, **overrides: Any) -> ipopt.Solution:
    """Solve a problem with its scenario's method and solver settings (module docstring).

    Args:
        prob: from :func:`repro.motion.problem.build`.
        log_dir: where the IPOPT logs go (default: a temporary directory).
        show_progress: IPOPT's iteration table on the console.
        seed: multi-start seed.
        overrides: solver options overriding the scenario's (same keys).

    Raises:
        ScenarioError: ``solver.hessian = "exact"`` where an evaluator has no curvature
            graph or it would be too large (the message says which).
    """
    opts = {**prob.scenario.solver, **overrides}
    if opts["hessian"] == "exact":
        Transcription(prob, check=False).check_exact_hessian()
    log_dir = Path(log_dir) if log_dir is not None else Path(tempfile.mkdtemp(
        prefix="repro_ipopt_"))
    log_dir.mkdir(parents=True, exist_ok=True)
    tr0 = Transcription(prob)
    x0 = tr0.x_of(prob.x0)
    guess_table = None
    if opts["guess"] == "contacts":
        from repro.motion import guesses

        P, guess_table = guesses.contact_guess(prob)
        x0 = tr0.x_of(P)
    chain = _Chain(prob, opts, log_dir, show_progress)
    sol = chain.solve(x0.copy())
    sol.rounds = sol.rounds.assign(stage="direct")
    if guess_table is not None:
        sol.extras["guess"] = guess_table
    if not sol.success and opts["recovery"]:
        if _margin_failure(sol):
            # the taylor_model margin loop failed: its margins, not the start, leave no room
            # (or the loop ran out of rounds); another start cannot change the margins of
            # the final rows, so the failure is reported as it is, without recovery stages
            sol.extras["recovery"] = [{"stage": "none", "reason": (
                "taylor_model margin loop failure (" + str(sol.status) + "): a new start "
                "does not change the rigorous margins; refine the intervals or raise the "
                "order")}]
            sol.extras["recovered_by"] = None
        else:
            try:
                sol = recover(prob, opts, log_dir, show_progress, chain, x0, sol)
            except SolverError as exc:  # a stage that cannot be built: the failure stands
                sol.extras["recovery"] = [{"stage": "error", "reason": str(exc)}]
                sol.extras["recovered_by"] = None
    k = int(opts["multistart"])
    if k <= 0:
        return sol
    rng = np.random.default_rng(seed)
    scale = float(opts["multistart_scale"])
    sols, starts = [sol], [x0.copy()]
    nxp = tr0.nx_p
    for s in range(k):
        xs = x0.copy()
        xs[:nxp] += rng.normal(0.0, scale, nxp)
        if tr0.qp:  # the forces start at the closed form of the perturbed motion
            xs = tr0.x_of(tr0.P_of(xs))
        starts.append(xs)
        ch = _Chain(prob, opts, log_dir, show_progress, tag=f"_start{s + 1:02d}")
        ch.cost_ref = chain.cost_ref
        sols.append(ch.solve(xs))
    costs = [si.cost if si.success else math.nan for si in sols]
    ok = [c for c in costs if not math.isnan(c)]
    okw = [i for i, si in enumerate(sols) if si.success]
    best = min(okw, key=lambda i: sols[i].cost) if okw else 0
    out = sols[best]
    out.multistart_costs = costs
    out.extras["multistart"] = {
        "seed": int(seed), "scale": scale, "starts": len(sols), "best": int(best),
        "runs": [{"start": i, "distance": float(np.linalg.norm(st - x0)),
                  "status": si.status, "success": bool(si.success),
                  "iterations": int(si.iterations), "cost": float(si.cost)}
                 for i, (st, si) in enumerate(zip(starts, sols, strict=True))],
        "cost_spread": float(max(ok) - min(ok)) if ok else math.nan,
        "cost_std": float(np.std(ok)) if ok else math.nan, "successful": len(ok)}
    out.extras["multistart_starts"] = np.array(starts)
    out.solve_time = float(sum(si.solve_time for si in sols))
    out.extras["t_construct"] = float(sum(si.extras.get("t_construct", 0.0) for si in sols))
    return out


def _margin_failure(sol: ipopt.Solution) -> bool:
    """Whether a failed solution is a ``taylor_model`` margin-loop failure: margins that
    leave no room, or rounds exhausted without a certificate (not an IPOPT failure inside
    the loop, which a new start may cure)."""
    return sol.extras.get("margin_loop") in ("margin_infeasible", "not_certified")


def slowed(sc, factor: float):
    """The scenario with every time [s] (duration, key postures, phases, β ramps) scaled
    by ``factor``: the same path, ``factor`` times slower."""
    from repro.motion import scenario as _scenario

    raw = sc.to_dict()
    raw["duration"] = sc.duration * factor
    for p in raw["postures"].values():
        p["time"] = p["time"] * factor
    for ph in raw["phases"]:
        ph["start"], ph["end"] = ph["start"] * factor, ph["end"] * factor
    for c in raw["contacts"].values():
        if "ramp" in c:
            c["ramp"] = c["ramp"] * factor
    return _scenario.from_dict(raw, source=sc.source)


def recover(prob: Problem, opts: dict[str, Any], log_dir: Path, show_progress: bool,
            chain: _Chain, x0: np.ndarray, failed: ipopt.Solution) -> ipopt.Solution:
    """The recovery stages after a failed chain (module docstring, item 5).

    Returns:
        The first successful stage's solution (``extras["recovered_by"]``), or the failed
        direct solution; either way with ``extras["diagnosis"]`` (the elastic diagnosis
        of the direct solve) and every solve of every stage in ``rounds``.
    """
    from repro.motion import diagnosis as dg

    records = [failed.rounds]
    stages: list[dict[str, Any]] = []
    tr = chain.transcription()
    tr.refresh_bounds()
    try:
        diag = dg.diagnose(tr, x0, opts, chain.cost_ref or 1.0,
                           log=log_dir / "ipopt_elastic.log")
    except SolverError as exc:
        diag = dg.from_error(exc, "elastic")
    failed.extras["diagnosis"] = diag
    el = diag.elastic
    records.append(pd.DataFrame([{"stage": "elastic", "solve": 0,
                                  "status": el.status if el else diag.status,
                                  "iterations": el.iterations if el else 0,
                                  "solve_time_s": el.solve_time if el else 0.0,
                                  "cost": el.cost if el else math.nan,
                                  "slack_max": diag.slack_max,
                                  "diagnosis": diag.status}]))
    starts: list[tuple[str, Any]] = []
    for st in opts["recovery"]:
        if st == "elastic" and diag.feasible and diag.x is not None:
            starts.append(("elastic", lambda: diag.x))
        elif st == "contacts" and opts["guess"] != "contacts":
            def _contacts():
                from repro.motion import guesses

                P, tab = guesses.contact_guess(prob)
                stages.append({"stage": "contacts", "guess": tab})
                return Transcription(prob).x_of(P)
            starts.append(("contacts", _contacts))
        elif st == "slow":
            def _slow():
                from repro.motion import problem as _problem

                f = float(opts["slow_factor"])
                pb = _problem.build(slowed(prob.scenario, f))
                ch = _Chain(pb, opts, log_dir, show_progress, tag="_slow")
                s_ = ch.solve(Transcription(pb).x_of(pb.x0))
                records.append(s_.rounds.assign(stage=f"slow x{f:g}"))
                stages.append({"stage": "slow", "factor": f, "status": s_.status,
                               "success": bool(s_.success)})
                return Transcription(prob).x_of(s_.P)
            starts.append(("slow", _slow))
    out = failed
    for name, make in starts:
        try:
            xs = make()
        except SolverError as exc:
            stages.append({"stage": name, "error": str(exc)})
            continue
        ch = _Chain(prob, opts, log_dir, show_progress, tag=f"_from_{name}")
        ch.cost_ref = chain.cost_ref
        sol = ch.solve(xs)
        records.append(sol.rounds.assign(stage=f"from {name}"))
        if sol.success:
            out = sol
            out.extras["recovered_by"] = name
            break
    out.extras["diagnosis"] = diag
    out.extras["recovery"] = stages
    allr = pd.concat(records, ignore_index=True)
    out.iterations = int(allr["iterations"].sum())
    out.solve_time = float(allr["solve_time_s"].sum())
    out.rounds = allr
    if out is failed:
        out.extras["recovered_by"] = None
    return out


__all__ = ["collision_minima", "environment_minima", "recover", "slowed", "solve"]
