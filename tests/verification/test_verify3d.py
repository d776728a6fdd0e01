"""3D verification of motions (repro.verification.verify dispatching to repro.verification.spatial)
against independent references: Pinocchio's rnea with external forces, its centroidal
dynamics, repro.dynamics (generic RNEA, TorquePolynomials), repro.contact (grasp
matrix), a HiGHS LP on inner/outer pyramids, an analytic rectangle CoP margin.

The test motion (built here, no optimiser): hrp2 interpolating the key postures
half_sitting -> hands_on_table(0.60, 0.45) -> half_sitting with the phases of
experiments/scenarios/flexing-hrp2.toml (feet; feet + hands; feet), the control
points of the hands phase all equal to the hands-on-table posture, those of the
transitions linear blends (so the feet drift during the transitions; the motion
is not balanced everywhere: the CoM of hands_on_table is ahead of the soles)."""

from __future__ import annotations

import copy
import json

import numpy as np
import pinocchio as pin
import pytest
from scipy.optimize import linprog

from repro import models, postures, trajectory
from repro.contact import (
    Contact,
    closed_form_map,
    pyramid_rows,
    wrench_of_forces,
)
from repro.curves.bspline import BSpline
from repro.errors import InfeasibleContactError, InputError
from repro.trajectory import Trajectory
from repro.verification import dynamic as report
from repro.verification import spatial as verify3d
from repro.verification import verify

MU = 0.3


def flexing_trajectory(robot, hs, ht, duration=3.0, n_ctrl=18, hand_beta=3.0, ramp=0.0,
                       edges=None) -> Trajectory:
    """Cubic B-spline through the key postures, phases at T/3 and 2T/3 (knots)."""
    sp = BSpline(3, n_ctrl, duration)
    bp = np.asarray(sp.breakpoints)
    t1, t2 = duration / 3, 2 * duration / 3
    s1, s2 = int(np.argmin(abs(bp - t1))), int(np.argmin(abs(bp - t2)))
    assert abs(bp[s1] - t1) < 1e-12 and abs(bp[s2] - t2) < 1e-12
    w = np.zeros(n_ctrl)
    w[s1:s2 + 3] = 1.0  # control points s1 .. s2+2: all of spans s1 .. s2-1
    for c in range(3, s1):
        w[c] = (c - 2) / (s1 - 2)
    for c in range(s2 + 3, n_ctrl - 3):
        w[c] = (n_ctrl - 3 - c) / (n_ctrl - 3 - (s2 + 2))
    P = hs.q[None] + w[:, None] * (ht.q - hs.q)[None]

    def contact(key, frame, q, beta=1.0, r=0.0):
        return {"key": key, "frame": frame,
                "points_local": robot.contact(frame).points.tolist(),
                "targets": robot.contact_points(q, frame).tolist(),
                "normal": [0.0, 0.0, 1.0], "beta": beta, "alpha": 1.0, "ramp": r}

    feet = [contact("r_foot", "r_sole", hs.q), contact("l_foot", "l_sole", hs.q)]
    hands = [contact("r_hand", "r_hand", ht.q, hand_beta, ramp),
             contact("l_hand", "l_hand", ht.q, hand_beta, ramp)]
    phases = [{"start": 0.0, "end": t1, "contacts": feet},
              {"start": t1, "end": t2, "contacts": feet + hands},
              {"start": t2, "end": duration, "contacts": copy.deepcopy(feet)}]
    cm = {"mu": MU, "beta": 1.0, "alpha": 1.0, "fmin": 1.0, "forces": "closed_form"}
    return Trajectory(robot.name, [*robot.base_coordinates, *robot.joint_names],
                      list(robot.joint_names), 3, np.asarray(sp.knots, dtype=float).copy(),
                      P, duration, phases, cm, edges, "test-flexing", "key postures")


@pytest.fixture(scope="module")
def hrp2():
    robot = models.load("hrp2")
    hs = postures.half_sitting(robot)
    ht = postures.hands_on_table(robot, height=0.60, distance=0.45)
    return robot, hs, ht


@pytest.fixture(scope="module")
def flex(hrp2):
    robot, hs, ht = hrp2
    tr = flexing_trajectory(robot, hs, ht)
    return tr, verify.verify(tr)


def _interior(s, tr):
    """Indices of samples that are not the left side of a switch nor the ends."""
    dup = np.zeros(len(s.t), dtype=bool)
    dup[1:] = np.diff(s.t) == 0.0
    dup[:-1] |= np.diff(s.t) == 0.0
    return np.flatnonzero(~dup & (s.t > 0) & (s.t < tr.duration))


def _stance(tr, k):
    """The phase's stance built from the file only (the NLP's contact model)."""
    cs = []
    for c in tr.phases[k]["contacts"]:
        for j, p in enumerate(c["targets"]):
            cs.append(Contact.from_normal(p, c["normal"], MU, c["beta"], c["alpha"],
                                          f"{c['key']}[{j}]"))
    return cs


def _stance_forces(s, tr, robot, i):
    """Local forces (n, 3) of sample i in the stance order of its phase."""
    names = [f"{c['frame']}[{j}]" for c in tr.phases[s.phase[i]]["contacts"]
             for j in range(len(c["targets"]))]
    return s.forces[i, [s.point_names.index(n) for n in names]]


# --------------------------------------------------------------------------- dynamics
def test_samples_shapes_and_rate(flex, hrp2):
    tr, v = flex
    robot = hrp2[0]
    s = v.samples
    # 1 kHz over 3 s, the knots off that grid, plus the left side of the two switches
    m = np.union1d(np.linspace(0.0, 3.0, 3001), tr.spline().breakpoints).size + 2
    n_pts = sum(len(c.points) for c in robot.contact_frames.values())
    assert s.t.shape == (m,) and s.d2.shape == (m, 6) and s.gamma.shape == (m, 30)
    assert s.forces.shape == (m, n_pts, 3) and s.forces_world.shape == (m, n_pts, 3)
    assert s.drift.shape == s.active.shape == (m, n_pts)
    assert len(s.point_names) == n_pts and "r_sole[3]" in s.point_names
    assert np.all(np.diff(s.t) >= 0) and np.max(np.diff(s.t)) <= 1e-3 + 1e-12
    # inactive points carry no force and no drift
    assert np.all(s.forces[~s.active] == 0.0) and np.all(np.isnan(s.drift[~s.active]))
    for sw in (1.0, 2.0):
        k = np.flatnonzero(s.t == sw)
        assert len(k) == 2 and list(s.phase[k]) == [int(sw) - 1, int(sw)]


def test_d2_base_rows_vs_centroidal_vs_generic_rnea(flex, hrp2):
    tr, v = flex
    robot, _, ht = hrp2
    s = v.samples
    scale = np.abs(s.d2).max()
    d2c = verify3d.centroidal_wrench(s.com, s.dhg, robot.total_mass, robot.model.gravity.linear)
    assert np.abs(d2c - s.d2).max() < 1e-10 * scale
    from repro.dynamics import split

    idx = np.arange(0, len(s.t), 151)
    _, w = split(robot.model, s.q[idx], s.v[idx], s.a[idx])
    assert np.abs(w - s.d2[idx]).max() < 1e-10 * scale
    # hands phase: the posture is constant, D2 is the weight at the CoM (repro.contact)
    from repro.contact import weight_wrench

    k = np.flatnonzero(s.phase == 1)[10]
    ref = weight_wrench(robot.total_mass, robot.com(ht.q), 9.81)
    assert np.abs(s.d2[k] - ref).max() < 1e-9 * scale
    # the motion is not static elsewhere
    assert np.abs(s.d2 - verify3d.centroidal_wrench(
        s.com, 0 * s.dhg, robot.total_mass, robot.model.gravity.linear)).max() > 1.0


def test_forces_balance_d2_and_pinocchio_fext_gives_gamma(flex, hrp2):
    """Σ G F + D2 = 0 (repro.contact's grasp matrix); and pin.rnea with the contact forces
    as external forces has zero base rows and the sampled Γ as joint rows (sign check)."""
    tr, v = flex
    robot = hrp2[0]
    s = v.samples
    model = robot.model
    data = model.createData()
    scale = np.abs(s.d2).max()
    for i in np.arange(0, len(s.t), 97):
        k = s.phase[i]
        F = _stance_forces(s, tr, robot, i)
        assert np.abs(wrench_of_forces(_stance(tr, k), F) + s.d2[i]).max() < 1e-9 * scale
        pin.forwardKinematics(model, data, s.q[i])
        pin.updateFramePlacements(model, data)
        fext = pin.StdVec_Force()
        for _ in range(model.njoints):
            fext.append(pin.Force.Zero())
        for p in np.flatnonzero(s.active[i]):
            name, j = s.point_names[p].split("[")
            cf = robot.contact(name)
            x = data.oMf[cf.frame_id].act(cf.points[int(j[:-1])])
            jid = model.frames[cf.frame_id].parentJoint
            Mj = data.oMi[jid]
            fw = s.forces_world[i, p]
            f = pin.Force(Mj.rotation.T @ fw, Mj.rotation.T @ np.cross(x - Mj.translation, fw))
            fext[jid] = fext[jid] + f
        tau = pin.rnea(model, data, s.q[i], s.v[i], s.a[i], fext)
        # the base rows vanish up to the moment of the forces about the drift of the
        # points from the targets where the closed form placed them
        assert np.abs(tau[:3]).max() < 1e-9 * scale
        lever = np.nansum(s.drift[i] * np.linalg.norm(s.forces_world[i], axis=1))
        assert np.abs(tau[3:6]).max() < 1e-9 * scale + lever
        if k == 1:  # hands phase: q is the targets' posture, drift 0
            assert np.abs(tau[3:6]).max() < 1e-9 * scale
        assert np.abs(tau[6:] - s.gamma[i]).max() < 1e-9 * np.abs(s.gamma).max()


def test_gamma_dense_vs_torque_function_vs_torque_polynomials(flex, hrp2):
    from repro.dynamics import ContactPhase, TorquePolynomials, world_force_map

    tr, v = flex
    robot = hrp2[0]
    s = v.samples
    scale = np.abs(s.gamma).max()
    # generic RNEA on floats (the function the certificate encloses)
    idx = _interior(s, tr)[::37]
    tf = verify.torque_function(tr)
    assert isinstance(tf, verify3d.TorqueFunction3D)
    assert np.abs(tf(s.t[idx]) - s.gamma[idx]).max() < 1e-9 * scale
    # TorquePolynomials (Chebyshev path, Pinocchio C++), phases from the file as the NLP
    edges = verify.certificate_edges(tr)
    mids = 0.5 * (edges[:-1] + edges[1:])
    phases = []
    for k, ph in enumerate(tr.phases):
        cs = _stance(tr, k)
        Kw = world_force_map(closed_form_map(cs), np.stack([c.rotation for c in cs]))
        ivs = np.flatnonzero((mids > ph["start"]) & (mids < ph["end"]))
        phases.append(ContactPhase([robot.contact(c["frame"]) for c in ph["contacts"]],
                                   Kw, ivs))
    order = 4
    tp = TorquePolynomials(robot, tr.spline(), edges, order, path="chebyshev", phases=phases)
    vals = tp.values(tr.control_points)
    h = np.diff(tp.edges)
    tn = (tp.edges[:-1, None] + h[:, None] * tp.cheb_nodes[None, :]).ravel()
    y = vals.evaluate(tp.edges, tn)
    sn = verify3d.sample_at(tr, tn)
    assert np.abs(y[:, :30] - sn.gamma).max() < 1e-8 * scale
    assert np.abs(y[:, 30:] - sn.d2).max() < 1e-8 * np.abs(s.d2).max()
    assert np.abs(tf(tn) - sn.gamma).max() < 1e-9 * scale


def test_drift_zero_at_the_targets_posture_and_measures_a_shift(flex, hrp2):
    tr, v = flex
    robot, hs, ht = hrp2
    s = v.samples
    hands = s.phase == 1
    assert np.nanmax(s.drift[hands]) < 1e-10  # q == hands_on_table: every contact on target
    assert np.nanmax(s.drift[0]) < 1e-10  # t = 0: half-sitting
    assert np.nanmax(s.drift) > 1e-4  # the naive blend moves the feet in between
    # move the right-hand target by 1 cm: its drift over the hands phase is exactly 1 cm
    t2 = copy.deepcopy(tr)
    c = t2.phases[1]["contacts"][2]
    assert c["frame"] == "r_hand"
    c["targets"] = (np.asarray(c["targets"]) + [0.006, 0.0, 0.008]).tolist()
    s2 = verify3d.sample_at(t2, np.linspace(1.05, 1.95, 7))
    p = s2.point_names.index("r_hand[0]")
    assert np.allclose(s2.drift[:, p], 0.01, atol=1e-10)


# --------------------------------------------------------------------------- balance
def _lp_feasible(stance, d2, facets, inner) -> bool:
    """Forces in (inner or outer) pyramids balancing D2: HiGHS LP feasibility."""
    n = len(stance)
    C = pyramid_rows(MU, facets, inner)
    G = np.concatenate([np.vstack([np.cross(c.position, c.rotation.T).T, c.rotation])
                        for c in stance], axis=1)
    A_ub = np.zeros((n * facets, 3 * n))
    for i in range(n):
        A_ub[i * facets:(i + 1) * facets, 3 * i:3 * i + 3] = C
    res = linprog(np.zeros(3 * n), A_ub=A_ub, b_ub=np.zeros(n * facets), A_eq=G, b_eq=-d2,
                  bounds=[(None, None)] * (3 * n), method="highs")
    return res.status == 0


def test_socp_balance_check_against_closed_form_and_lp(flex, hrp2):
    from repro.contact import ContactSOCP

    tr, v = flex
    robot = hrp2[0]
    s = v.samples
    ft = np.linalg.norm(s.forces[..., :2], axis=-1)
    fn = s.forces[..., 2]
    in_cone = np.all(~s.active | ((ft <= MU * fn + 1e-9) & (fn >= -1e-9)), axis=1)
    socps = {k: ContactSOCP(_stance(tr, k), fmin=0.0, weight=robot.total_mass * 9.81)
             for k in range(3)}
    got = {"cf_in_cone": 0, "socp_infeasible": 0}
    for i in range(0, len(s.t), 41):
        st = _stance(tr, s.phase[i])
        try:
            socps[s.phase[i]].solve(s.d2[i])
            feasible = True
        except InfeasibleContactError:
            feasible = False
        if in_cone[i]:
            got["cf_in_cone"] += 1
            assert feasible, s.t[i]
        got["socp_infeasible"] += not feasible
        if _lp_feasible(st, s.d2[i], 8, inner=True):
            assert feasible, s.t[i]
        if not _lp_feasible(st, s.d2[i], 8, inner=False):
            assert not feasible, s.t[i]
    assert got["cf_in_cone"] > 0 and got["socp_infeasible"] > 0  # both cases occur
    c = v.socp
    assert c["samples"] == len(s.t) and c["failed"] == 0
    # the SOCP's own forces: in the exact cones, balancing D2, and equal to the closed form
    # wherever the closed form is in the cones (same strictly convex cost of Eq. 9)
    Fs = v.socp_forces
    assert np.array_equal(v.socp_samples, np.arange(len(s.t)))
    bad = np.isnan(Fs).any(axis=(1, 2))
    assert bad.sum() == c["infeasible"]
    mg = robot.total_mass * 9.81
    for i in np.flatnonzero(~bad)[::23]:
        F = _stance_forces(type(s)(**{**s.__dict__, "forces": Fs}), tr, robot, i)
        assert np.abs(wrench_of_forces(_stance(tr, s.phase[i]), F) + s.d2[i]).max() < 1e-6 * mg
        assert np.all(np.linalg.norm(F[:, :2], axis=1) <= MU * F[:, 2] + 1e-6 * mg)
        if in_cone[i]:
            assert np.abs(Fs[i] - s.forces[i]).max() < 1e-5 * mg
    assert np.all(Fs[~bad][~s.active[~bad]] == 0.0)
    assert c["feasible"] + c["infeasible"] == c["samples"] and c["infeasible"] > 0
    # the verification's families agree with the exact cone recomputed here
    assert v.max_violation["friction"] == pytest.approx(
        max(0.0, np.max(np.where(s.active, ft - MU * fn, -np.inf))), rel=1e-12)
    assert v.max_violation["unilaterality"] == pytest.approx(
        max(0.0, np.max(np.where(s.active, -fn, -np.inf))), rel=1e-12)


def test_cop_margin_equals_the_rectangle_formula(flex, hrp2):
    tr, v = flex
    s = v.samples
    for key, frame in (("r_foot", "r_sole"), ("l_foot", "l_sole")):
        ids = [s.point_names.index(f"{frame}[{j}]") for j in range(4)]
        X = np.asarray(tr.phases[0]["contacts"][0 if key == "r_foot" else 1]["targets"])[:, :2]
        lo, hi = X.min(0), X.max(0)  # the soles are axis-aligned rectangles (yaw 0)
        fn = s.forces[:, ids, 2]
        tot = fn.sum(1)
        c = (fn @ X) / tot[:, None]
        inside = np.minimum(c - lo, hi - c).min(1)
        out = -np.hypot(*np.maximum(np.maximum(lo - c, c - hi), 0.0).T)
        m = np.where(np.all((c >= lo) & (c <= hi), axis=1), inside, out)
        m = np.where(tot > 0, m, -np.inf)
        assert v.cop_margin[key] == pytest.approx(m.min(), abs=1e-12)
        # in the hands phase the CoP is inside (the posture is balanced)
        assert m[s.phase == 1].min() > 0.0
    assert min(v.cop_margin.values()) < 0.0  # the blend tips over the toes before contact


def test_polygon_margin_inside_outside():
    sq = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]])
    x = np.array([[0.5, 0.5], [0.1, 0.7], [2.0, 0.5], [2.0, 2.0], [-0.3, -0.4]])
    m = verify3d.polygon_margin(sq, x)
    assert np.allclose(m, [0.5, 0.1, -1.0, -np.sqrt(2.0), -0.5])


# --------------------------------------------------------------------------- certificate
@pytest.mark.slow
def test_certificate_contains_the_sampled_torques_and_finds_a_violation(flex, hrp2):
    from repro.bounds import certificate_summary, certify

    tr, v = flex
    robot = hrp2[0]
    s = v.samples
    cert = v.certificate
    assert v.certificate_summary["status"] == "proved"
    assert len(cert) == 15 * robot.n_actuated
    idx = _interior(s, tr)
    for _, row in cert.iterrows():
        sel = idx[(s.t[idx] >= row.t_start) & (s.t[idx] <= row.t_end)]
        g = s.gamma[sel, int(row.dim)]
        assert row.lower_bound <= g.min() + 1e-9 and g.max() <= row.upper_bound + 1e-9
    # limits 10 % below the sampled peak of the most loaded joint: proved violated there,
    # at a time where the dense samples exceed it too
    j = int(np.argmax(v.peak_torque_ratio))
    lim = np.asarray(robot.torque_limit, dtype=float).copy()
    peak = np.abs(s.gamma[:, j]).max()
    lim[j] = 0.9 * peak
    c2 = certify(verify.torque_function(tr), verify.certificate_edges(tr), -lim, lim,
                 order=4, max_depth=4)
    summ = certificate_summary(c2)
    assert summ["status"] == "violated"
    bad = c2[c2.verdict == "violated"]
    assert set(bad.dim) == {j}
    assert bad.worst_excess.max() == pytest.approx(0.1 * peak, rel=1e-3)


# --------------------------------------------------------------------------- report, files
def test_dynamic_report_on_3d_samples(flex, hrp2):
    tr, v = flex
    robot, hs, ht = hrp2
    s = v.samples
    rep = report.dynamic_report(s, tr.robot, active_fraction=0.85)
    # ratio from the base-row D2 (independent of dhg): moments moved to the CoM
    mg = robot.total_mass * 9.81
    F = s.d2[:, 3:]
    M_G = s.d2[:, :3] - np.cross(s.com, F)
    dev = np.concatenate([M_G, F - np.array([0.0, 0.0, -mg])], axis=1)
    ratio = np.linalg.norm(dev, axis=1) / mg
    assert rep["dynamic_ratio_peak"] == pytest.approx(ratio.max(), rel=1e-9)
    assert rep["dynamic_ratio_force_peak"] == pytest.approx(
        np.linalg.norm(dev[:, 3:], axis=1).max() / mg, rel=1e-9)
    assert rep["dynamic_ratio_moment_peak"] == pytest.approx(
        np.linalg.norm(dev[:, :3], axis=1).max() / mg, rel=1e-9)
    with pytest.raises(InputError, match="samples"):
        report.dynamic_report(s, "hrp2_2d")
    assert rep["dynamic_ratio_peak"] > 0.05
    amp = np.abs(ht.q - hs.q)[6:]
    assert rep["max_amplitude_rad"] == pytest.approx(amp.max(), rel=1e-9)
    assert rep["com_excursion_m"] == pytest.approx(
        np.linalg.norm(robot.com(ht.q) - robot.com(hs.q)), rel=1e-6)
    assert rep["active_torque_limits"] == [
        n for n, p in zip(robot.joint_names, v.peak_torque_ratio, strict=True) if p >= 0.85]
    assert rep["active_torque_limits"]  # the knees are above 85 % of their limit


@pytest.mark.slow
def test_save_load_and_cli_reverify_to_the_same_numbers(flex, tmp_path, capsys):
    from repro.app.cli import main

    tr, v = flex
    path = tr.save(tmp_path / "flex3d")
    tl = trajectory.load(path)
    assert np.array_equal(tl.control_points, tr.control_points)
    # the key-posture blend is not a valid motion (drift, friction): exit code 1
    assert not v.passed
    assert main(["verify", str(path), "--json"]) == 1
    out = json.loads(capsys.readouterr().out)
    ref = v.to_dict()
    ref.pop("times_s")
    for k, val in ref.items():
        if isinstance(val, str):
            assert out[k] == val, k
        elif isinstance(val, int | float) or (isinstance(val, list) and k != "checks"):
            assert out[k] == pytest.approx(val, rel=1e-12, abs=1e-15), k
    assert out["verdict"] == v.verdict and out["families"].keys() == v.families.keys()
    assert out["certificate"] == "proved" and out["socp"]["infeasible"] > 0
    assert out["dynamic"]["dynamic_ratio_peak"] == pytest.approx(
        report.dynamic_report(v.samples, "hrp2")["dynamic_ratio_peak"], rel=1e-12)


# --------------------------------------------------------------------------- ramps
def test_beta_ramp_lowers_the_arriving_hands_share(hrp2):
    robot, hs, ht = hrp2
    base = flexing_trajectory(robot, hs, ht)
    edges = np.unique(np.concatenate([np.asarray(base.spline().breakpoints),
                                      np.arange(0.0, 3.0, 0.1), [3.0]]))
    tr = flexing_trajectory(robot, hs, ht, ramp=0.3, edges=edges)
    with pytest.raises(InputError, match="edges"):
        verify.sample(flexing_trajectory(robot, hs, ht, ramp=0.3))
    t = np.array([1.05, 1.5, 1.95])
    s0, s1 = verify3d.sample_at(base, t), verify3d.sample_at(tr, t)
    p = s0.point_names.index("r_hand[0]")
    assert np.allclose(s0.d2, s1.d2)
    assert s1.forces[0, p, 2] < 0.3 * s0.forces[0, p, 2]  # 0.05 s after arriving
    assert s1.forces[1, p, 2] == pytest.approx(s0.forces[1, p, 2], rel=1e-12)  # mid-phase
    assert s1.forces[2, p, 2] < 0.3 * s0.forces[2, p, 2]  # 0.05 s before leaving
    for i in range(3):
        F = _stance_forces(s1, tr, robot, i)
        assert np.abs(wrench_of_forces(_stance(tr, 1), F) + s1.d2[i]).max() < 1e-9 * 600
    tf = verify.torque_function(tr)
    assert np.abs(tf(t) - s1.gamma).max() < 1e-9 * np.abs(s1.gamma).max()


# --------------------------------------------------------------------------- bad inputs
def _edit(path, value):
    def f(tr):
        obj = tr
        for k in path[:-1]:
            obj = obj[k] if isinstance(obj, (list, dict)) else getattr(obj, k)
        if isinstance(obj, (list, dict)):
            obj[path[-1]] = value
        else:
            setattr(obj, path[-1], value)
    return f


BAD = [
    (_edit(("phases", 0, "contacts", 0, "frame"), "r_foot"), "phases[0].contacts[0].frame"),
    (_edit(("phases", 1, "contacts", 2, "targets"), [[0.0, 0.0]]),
     "phases[1].contacts[2].targets"),
    (_edit(("phases", 0, "contacts", 1, "normal"), [0.0, 0.0, 2.0]),
     "phases[0].contacts[1].normal"),
    (_edit(("phases", 1, "contacts", 3, "beta"), 0.0), "phases[1].contacts[3].beta"),
    (_edit(("phases", 0, "contacts", 0, "points_local"), [[0.0, 0.0, 0.0]] * 4),
     "phases[0].contacts[0].points_local"),
    (_edit(("phases", 1, "start"), 1.1), "phases[1].start/end"),
    (_edit(("phases", 2, "end"), 2.5), "phases[-1].end"),
    (_edit(("phases", 1, "contacts"), []), "phases[1].contacts"),
    (_edit(("contact_model", "mu"), -0.1), "contact_model.mu"),
    (_edit(("coordinates",), ["x"] * 36), "coordinates"),
    (_edit(("phases", 1, "contacts", 2, "ramp"), 0.2), "edges"),
]


@pytest.mark.parametrize("edit, field", BAD, ids=[b[1] for b in BAD])
def test_bad_inputs_name_the_field(flex, edit, field):
    tr = copy.deepcopy(flex[0])
    edit(tr)
    with pytest.raises(InputError) as exc:
        verify.verify(tr, certificate=False, socp_every=50)
    assert field in str(exc.value)


def test_bad_arguments_name_the_argument(flex):
    tr = flex[0]
    with pytest.raises(InputError, match="rate"):
        verify.sample(tr, rate=500.0)
    with pytest.raises(InputError, match="socp_every"):
        verify.verify(tr, socp_every=0, certificate=False)
    with pytest.raises(InputError, match="t:"):
        verify3d.sample_at(tr, [4.0])
    from repro.errors import DegenerateContactError

    t2 = copy.deepcopy(tr)
    t2.phases[1]["contacts"] = t2.phases[1]["contacts"][2:3]  # one hand only: Ω singular
    with pytest.raises(DegenerateContactError, match=r"phases\[1\]"):
        verify.sample(t2)


# --------------------------------------------------------------------------- talos
def test_talos_dense_sampling_matches_the_generic_and_centroidal_routes():
    robot = models.load("talos")
    hs = postures.half_sitting(robot)
    ht = postures.hands_on_table(robot)
    tr = flexing_trajectory(robot, hs, ht, duration=1.5, n_ctrl=12)
    s = verify.sample(tr)
    assert s.d2.shape[1] == 6 and s.forces.shape[1:] == (10, 3)
    d2c = verify3d.centroidal_wrench(s.com, s.dhg, robot.total_mass,
                                     robot.model.gravity.linear)
    assert np.abs(d2c - s.d2).max() < 1e-10 * np.abs(s.d2).max()
    idx = _interior(s, tr)[::29]
    assert np.abs(verify.torque_function(tr)(s.t[idx]) - s.gamma[idx]).max() < \
        1e-9 * np.abs(s.gamma).max()
    assert np.nanmax(s.drift[s.phase == 1]) < 1e-10
