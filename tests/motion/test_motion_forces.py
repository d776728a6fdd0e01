"""constraints.forces = "qp_forces": force polynomials as decision variables.

References: repro.contact (closed_form_2d, wrench_of_forces_2d) for the balance
map, Pinocchio (repro.verification.verify.sample: D2, joint torques, closed-form forces)
for the forces and torques at the interval starts, the generic-RNEA
QPTorqueFunction against the Pinocchio-based dense verification, scipy quadrature
for the Bernstein Gram matrix, the closed-form solve as a feasible point of the
forces-as-variables problem.
"""

from __future__ import annotations

import json

import numpy as np
import pandas as pd
import pytest
from scipy.integrate import quad

from repro import studies, trajectory
from repro.bounds.bernstein import bernstein_gram
from repro.errors import InputError, ScenarioError
from repro.motion import ipopt, problem, scenario
from repro.motion.transcription import Transcription
from repro.studies._motion_cases import case_scenario
from repro.studies.forces_2d import QUICK_CONSTRAINTS
from repro.trajectory import forces as forces_file
from repro.verification import verify
from repro.verification.forces import QPTorqueFunction, verify_forces

FLEX = scenario.scenario_dir() / "2d-flexing.toml"


def _scenario(forces: str) -> scenario.Scenario:
    """The forces-2d quick scenario (quick flexing, taylor on one interval per span)."""
    return case_scenario("2d-flexing", True).with_overrides(
        constraints={**QUICK_CONSTRAINTS, "forces": forces})


@pytest.fixture(scope="module")
def qp_problem():
    return problem.build(_scenario("qp_forces"))


@pytest.fixture(scope="module")
def study(tmp_path_factory):
    """The forces-2d experiment, quick: closed form and qp_forces on the quick flexing."""
    out = tmp_path_factory.mktemp("forces2d")
    summary = studies.run("forces-2d", out=out, quick=True, show_progress=False)
    d = out / "paper_results" / "forces_2d_quick"
    return {"summary": summary, "dir": d, "out": out,
            "df": pd.read_csv(d / "results.csv"),
            "qp": d / "trajectories" / "2d-flexing_qp_forces",
            "cf": d / "trajectories" / "2d-flexing_closed_form"}


def test_balance_rows_and_start_point(qp_problem):
    pb = qp_problem
    tr = Transcription(pb)
    n, N = pb.order, pb.n_intervals
    # 3 (n + 1) balance equalities per interval, full rank, with the force variables free
    bal = tr.by_name["balance"]
    assert bal.n_rows == 3 * (n + 1) * N
    assert tr.n_equalities == tr.equality_rank == 3 * (n + 1) * N
    act = sum(len(pb.interval_stance[i].contacts) for i in range(N))
    assert tr.n_force == 2 * (n + 1) * act
    assert tr.nx == int((~pb.fixed).sum()) + tr.n_force
    # taylor: the torque rows are the Bernstein coefficients of the degree-2n polynomial
    # (exact product Taylor_n(J)ᵀ·F); taylor_model keeps the order-n truncation
    assert tr.by_name["torque"].m == 2 * n + 1
    # W of each phase: the wrench of the local forces at the targets (repro.contact), W K = -I
    from repro.contact import Contact2D, closed_form_2d, wrench_of_forces_2d

    rng = np.random.default_rng(1)
    for ph in pb.phases:
        st = ph.stance
        assert np.allclose(st.W @ st.K_local, -np.eye(3), atol=1e-12)
        cs = []
        for k in ph.contacts:
            cd = pb.contacts[k]
            n2 = cd.normal[[0, 2]]
            R = np.column_stack([[n2[1], -n2[0]], n2])
            cs += [Contact2D(cd.targets[j, [0, 2]], R, 0.3, cd.beta, cd.alpha)
                   for j in range(len(cd.point_index))]
        F = rng.normal(0.0, 100.0, (len(cs), 2))
        assert np.allclose(st.W @ F.reshape(-1), wrench_of_forces_2d(cs, F), atol=1e-9)
        d2 = np.array([40.0, 10.0, -560.0])
        assert np.allclose((st.K_local @ d2).reshape(-1, 2), closed_form_2d(cs, d2), atol=1e-9)
    # the start point: the closed form of the initial motion, which balances exactly
    x0 = tr.x_of(pb.x0)
    g = tr.evaluate(x0, False)["g"]
    assert np.abs(g[tr.slices["balance"]]).max() < 1e-12
    fb = tr.forces_by_point(tr.forces_of(x0))  # Bernstein coefficient 0 = value at start
    traj = trajectory.from_solution(pb, pb.x0)
    s = verify.sample(traj)
    # the verification's points are every robot contact point: map the motion's onto them
    from repro import models
    from repro.trajectory.contacts import stance

    vpts = stance(traj, models.load(traj.robot)).points
    idx = [next(j for j, (cf, _, loc) in enumerate(vpts)
                if cf == pt.contact_frame and np.allclose(loc, pt.local)) for pt in pb.points]
    for i in range(N):
        m = int(np.argmin(np.abs(s.t - pb.edges[i]) + 10.0 * (s.phase != pb.interval_phase[i])))
        assert np.allclose(fb[i, 0], s.forces[m][idx], atol=1e-6 * 560)


def test_bernstein_gram_is_the_integral():
    h, n = 0.3, 4
    G = bernstein_gram(n, h)
    from math import comb

    def b(i, t):
        s = t / h
        return comb(n, i) * s ** i * (1 - s) ** (n - i)

    ref = np.array([[quad(lambda t, i=i, j=j: b(i, t) * b(j, t), 0, h)[0] for j in range(n + 1)]
                    for i in range(n + 1)])
    assert np.allclose(G, ref, rtol=1e-12, atol=1e-15)


@pytest.mark.slow
def test_forces_2d_quick_table(study):
    df = study["df"]
    assert list(df.forces) == ["closed_form", "qp_forces"]
    assert df.success.all(), list(df.status)
    assert (df.scenario == "2d-flexing").all() and (df.constraint_method == "taylor").all()
    cf, qp = df.iloc[0], df.iloc[1]
    assert np.isclose(qp.cost_vs_closed_form, qp.cost / cf.cost) and cf.cost_vs_closed_form == 1
    assert qp.n_variables == cf.n_variables  # control points (forces: extra NLP variables)
    assert qp.n_constraints > cf.n_constraints  # + the balance equalities
    assert qp.force_regularization > 0 and np.isnan(cf.force_regularization)
    assert cf.qp_certificate == "not applicable" and np.isnan(cf.qp_viol_torque_Nm)
    # the force rows are linear in the variables: held to IPOPT's bound relaxation (1e-8 of
    # the rows scaled by m g, ~6e-6 N), not more
    assert qp.qp_viol_friction_N <= 1e-5 and qp.qp_viol_unilaterality_N <= 1e-5
    for f in ("comparison", "flexing_forces"):
        assert (study["out"] / "figures" / f"forces_2d_{f}_quick.png").stat().st_size > 1e4
    assert study["summary"]["2d-flexing"]["qp_forces"]["success"]
    print(df[["forces", "cost", "solve_time_s", "iterations", "viol_torque_Nm",
              "qp_viol_torque_Nm", "qp_balance_residual_N"]].to_string())


@pytest.mark.slow
def test_qp_solution_satisfies_its_rows(study, qp_problem):
    """The saved motion and forces, put back into the NLP: balance equalities and the cones
    hold; and the closed-form optimum (feasible here) leads IPOPT lower."""
    tr = Transcription(qp_problem)
    traj = trajectory.load(study["qp"])
    fp = forces_file.load(study["qp"])
    x = tr.x_of(traj.control_points, tr.forces_from_points(fp.coefficients, fp.points))
    v = tr.evaluate(x, False)
    g = v["g"]
    assert np.abs(g[tr.slices["balance"]]).max() < 1e-8
    sl = tr.slices["force"]
    assert (g[sl] - tr.lbg[sl]).min() > -1e-8
    row = study["df"].iloc[1]
    assert np.isclose(v["cost"] - v["force_regularization"], row.cost, rtol=1e-5)
    # the closed-form solve's motion and forces are a feasible point of this problem
    P_cf = trajectory.load(study["cf"]).control_points
    x_cf = tr.x_of(P_cf)
    v_cf = tr.evaluate(x_cf, False)
    assert np.abs(v_cf["g"][tr.slices["balance"]]).max() < 1e-10
    warm = ipopt.solve(tr, x_cf, qp_problem.scenario.solver)
    assert warm.success
    # this problem's cost of that point: ∫ΣΓ² of the exact product Taylor_n(J)ᵀ·F instead
    # of the closed-form NLP's own polynomial — close, not equal
    cf_cost = v_cf["cost"] - v_cf["force_regularization"]
    assert abs(cf_cost / study["df"].iloc[0].cost - 1) < 0.05
    assert warm.cost <= v_cf["cost"] * (1 + 1e-9)
    print(f"closed form {cf_cost:.1f} (+ reg {v_cf['force_regularization']:.1f}); qp from it "
          f"{warm.cost:.1f} (incl. reg)")


@pytest.mark.slow
def test_qp_forces_verification_is_consistent(study, qp_problem):
    """Balance residual: zero at every interval start (the Taylor polynomial is exact
    there), growing like τ^(n+1) inside (the Taylor remainder of D2); the generic
    QPTorqueFunction equals Pinocchio's rnea with the re-balanced forces."""
    pb = qp_problem
    traj = trajectory.load(study["qp"])
    fp = forces_file.load(study["qp"])
    row = study["df"].iloc[1]
    side = json.loads((study["qp"] / "trajectory.json").read_text())["contact_model"]
    assert side["forces"] == "qp_forces" and side["forces_file"] == "forces.json"
    s = verify.sample(traj)
    maps = _phase_maps(traj, fp)
    i = np.clip(np.clip(np.searchsorted(fp.edges, s.t, side="right") - 1, 0,
                        fp.n_intervals - 1), maps.first[s.phase], maps.last[s.phase])
    F = fp(s.t, i)
    r = s.d2 + np.einsum("mjk,mk->mj", maps.W[s.phase], F.reshape(len(s.t), -1))
    tau = s.t - fp.edges[i]
    at_start = tau < 1e-12
    assert at_start.sum() >= pb.n_intervals and np.abs(r[at_start]).max() < 1e-6
    # local order: log-log slope of the worst residual against τ on (0.05 h, 0.5 h)
    h = float(pb.edges[1] - pb.edges[0])
    bins = np.linspace(0.05, 0.5, 10) * h
    worst = np.array([np.abs(r[np.abs(tau - b) < 1.5e-3]).max() for b in bins])
    slope = np.polyfit(np.log(bins), np.log(worst), 1)[0]
    assert pb.order + 0.5 <= slope <= pb.order + 1.8, slope
    assert np.isclose(row.qp_balance_residual_N, np.abs(r[:, 1:]).max(), rtol=1e-5)
    # Γ with F* = F + K (D2 + W F): generic RNEA on floats vs Pinocchio's rnea with the
    # forces as external forces (a third path, beside verify_forces' Jacobians)
    tf = QPTorqueFunction(traj, fp)
    idx = np.arange(7, len(s.t), 151)
    idx = idx[np.min(np.abs(s.t[idx, None] - fp.edges[None, :]), axis=1) > 1e-6]
    g_pin = _dense_torques(traj, fp, s)
    assert np.abs(tf(s.t[idx]) - g_pin[idx]).max() < 1e-8 * np.abs(g_pin).max()
    v = verify_forces(traj, fp, certificate=False)
    assert np.isclose(v.max_violation["torque"],
                      max(0.0, float(np.max(np.abs(g_pin) - pb.robot.torque_limit))),
                      rtol=1e-9, atol=1e-9)
    assert np.isclose(v.max_violation["torque"], row.qp_viol_torque_Nm, rtol=1e-5, atol=1e-9)
    # at the interval starts (r = 0, F* = F) the NLP's torque rows (Bernstein coefficient
    # 0 = the value at the start) equal that torque
    tr = Transcription(pb)
    x = tr.x_of(traj.control_points, tr.forces_from_points(fp.coefficients, fp.points))
    gam0 = tr.by_name["torque"].rows_of(tr.evaluation(x, False))[:, 0]
    assert np.abs(gam0 - tf(pb.edges[:-1])).max() < 1e-8 * np.abs(gam0).max()


def _dense_torques(traj, fp, s):
    """Γ with F* at the samples s, through verify_forces' Pinocchio path (re-run)."""
    import pinocchio as pin

    from repro import models

    robot = models.load(traj.robot)
    maps = _phase_maps(traj, fp)
    i = np.clip(np.clip(np.searchsorted(fp.edges, s.t, side="right") - 1, 0,
                        fp.n_intervals - 1), maps.first[s.phase], maps.last[s.phase])
    F = fp(s.t, i)
    r = s.d2 + np.einsum("mjk,mk->mj", maps.W[s.phase], F.reshape(len(s.t), -1))
    Fs = F + np.einsum("mkj,mj->mk", maps.K[s.phase], r).reshape(F.shape)
    model, data = robot.model, robot.model.createData()
    out = np.empty((len(s.t), robot.n_actuated))
    fids = [model.getFrameId(p["frame"]) for p in fp.points]
    for m in range(len(s.t)):
        fext = [pin.Force.Zero() for _ in range(model.njoints)]
        pin.framesForwardKinematics(model, data, s.q[m])
        for p in np.flatnonzero(maps.active[s.phase[m]]):
            M = data.oMf[fids[p]]
            pos = M.act(np.asarray(fp.points[p]["local"]))
            fw = maps.A[s.phase[m], p] @ Fs[m, p]
            f3 = np.array([fw[0], 0.0, fw[1]])
            jid = model.frames[fids[p]].parentJoint
            oMi = data.oMi[jid]
            # the world force at the world point, expressed in the joint frame
            fj = oMi.actInv(pin.Force(f3, np.cross(pos, f3)))
            fext[jid] += fj
        tau = pin.rnea(model, data, s.q[m], s.v[m], s.a[m], fext)
        out[m] = tau[robot.n_base:]
    return out


def test_qp_forces_refused_with_grid_and_file_checks(tmp_path):
    with pytest.raises(ScenarioError, match=r"^constraints\.forces"):
        problem.build(scenario.load(FLEX, quick=True).with_overrides(
            constraints={"method": "grid", "forces": "qp_forces"}))
    with pytest.raises(InputError, match="not found"):
        forces_file.load(tmp_path)
    (tmp_path / "forces.json").write_text(json.dumps({"format": "other"}))
    with pytest.raises(InputError, match="repro-forces"):
        forces_file.load(tmp_path)


@pytest.mark.slow
def test_repro_verify_reads_the_forces_file(study, capsys):
    """`repro verify` on a qp_forces directory verifies the optimiser's forces too (the
    forces file the trajectory names), to the numbers of the study's own verification."""
    from repro.app.cli import main as cli_main

    row = study["df"].iloc[1]
    assert row.forces == "qp_forces"
    capsys.readouterr()
    res = verify.verify(trajectory.load(study["qp"]), certificate=False)
    assert res.forces_mode.startswith("qp_forces")  # the file's forces, corrected
    assert cli_main(["verify", str(study["qp"]), "--no-certificate", "--json"]) == \
        (0 if res.passed else 1)
    out = json.loads(capsys.readouterr().out)
    assert out["verdict"] == res.verdict
    q = out["qp_forces"]
    # the results table keeps 6 significant digits
    assert np.isclose(q["max_violation_torque"], row.qp_viol_torque_Nm, rtol=1e-5, atol=1e-9)
    assert np.isclose(q["balance_force_N"], row.qp_balance_residual_N, rtol=1e-5)
    assert np.isclose(q["balance_moment_Nm"], row.qp_balance_residual_Nm, rtol=1e-5)
    # a closed-form motion has no forces file: no qp_forces entry
    res_cf = verify.verify(trajectory.load(study["cf"]), certificate=False)
    assert cli_main(["verify", str(study["cf"]), "--no-certificate", "--json"]) == \
        (0 if res_cf.passed else 1)
    assert "qp_forces" not in json.loads(capsys.readouterr().out)


def _phase_maps(traj, forces):
    """Per phase of a planar trajectory file, from repro.contact directly (a reference
    independent of repro.trajectory.functions): the closed-form map K (ph, 2n, 3), the
    wrench W (ph, 3, 2n) of local forces at the targets, the contact frames A (ph, n, 2,
    2), the active points (ph, n), over the forces file's points; the first and last
    interval of each phase."""
    from types import SimpleNamespace

    from repro.contact import Contact2D, closed_form_map_2d, wrench_of_forces_2d

    keys = [(p["contact_frame"], tuple(p["local"])) for p in forces.points]
    npt, n_ph, cm = len(keys), len(traj.phases), traj.contact_model
    K = np.zeros((n_ph, 2 * npt, 3))
    W = np.zeros((n_ph, 3, 2 * npt))
    A = np.tile(np.eye(2), (n_ph, npt, 1, 1))
    active = np.zeros((n_ph, npt), dtype=bool)
    for k, ph in enumerate(traj.phases):
        cs, idx = [], []
        for c in ph["contacts"]:
            nrm = np.asarray(c["normal"], dtype=float)
            n2 = np.array([nrm[0], nrm[2]]) / np.hypot(nrm[0], nrm[2])
            R = np.column_stack([[n2[1], -n2[0]], n2])
            for loc, tg in zip(c["points_local"], c["targets"], strict=True):
                pi = keys.index((c["frame"], tuple(float(v) for v in loc)))
                tg = np.asarray(tg, dtype=float)
                cs.append(Contact2D(tg[[0, 2]], R, cm["mu"], c.get("beta", cm["beta"]),
                                    c.get("alpha", cm["alpha"])))
                idx.append(pi)
                A[k, pi] = R
                active[k, pi] = True
        Kc = closed_form_map_2d(cs)
        unit = np.eye(2 * len(idx)).reshape(-1, len(idx), 2)
        for j, pi in enumerate(idx):
            K[k, 2 * pi:2 * pi + 2] = Kc[2 * j:2 * j + 2]
            for c in range(2):
                W[k, :, 2 * pi + c] = wrench_of_forces_2d(cs, unit[2 * j + c])
    e = forces.edges
    starts = np.array([p["start"] for p in traj.phases])
    iph = np.clip(np.searchsorted(starts, 0.5 * (e[:-1] + e[1:]), side="right") - 1, 0,
                  n_ph - 1)
    first = np.array([np.flatnonzero(iph == k).min() for k in range(n_ph)])
    last = np.array([np.flatnonzero(iph == k).max() for k in range(n_ph)])
    return SimpleNamespace(K=K, W=W, A=A, active=active, first=first, last=last)
