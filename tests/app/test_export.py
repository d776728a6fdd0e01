"""``repro export``: the dense samples of a trajectory file in the exchange convention.

References, independent of the export's own path (the verification's Pinocchio
sampler on the composite base):

* the verification's generic Γ(t) (:func:`repro.verification.verify.torque_function`:
  Horner on the spline, the suite's own RNEA on the composite base, closed-form forces)
  at the exported times: torques equal to 1e-9 relative;
* Pinocchio's **free-flyer** twin (``RobotModel.freeflyer_model``) fed with the exported
  quaternion q, base-frame v, a and the exported world contact forces at the robot's
  contact points: ``rnea − Σ J_pᵀ F_p`` gives the exported torques (1e-9 relative), and
  the base rows of ``rnea`` moved to the world origin equal the wrench of the exported
  forces at the file's contact targets (Eq. 9's balance, where the closed form is
  exact; at the robot's points it is off by the contact drift);
* the files reload (npz and csv) to the same numbers.

Inputs: the committed ``paper_results/2d_flexing/trajectory.json`` (planar) and
``paper_results/flexing/hrp2_taylor/trajectory.json`` (3D), read only.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

from repro import models, trajectory
from repro.app import export
from repro.app.cli import main
from repro.verification import verify

ROOT = Path(__file__).resolve().parents[2]
FILES = {"2d": ROOT / "paper_results/2d_flexing/trajectory.json",
         "3d": ROOT / "paper_results/flexing/hrp2_taylor/trajectory.json"}
REL = 1e-9


def _case(kind: str, tmp: Path) -> dict:
    src = FILES[kind]
    out = {"src": src, "mem": export.sample(src, 1000.0)}
    for fmt in export.FORMATS:
        p = export.export(src, 1000.0, fmt, tmp / f"{kind}.{fmt}")
        out[fmt] = export.load(p)
    return out


@pytest.fixture(scope="module")
def planar(tmp_path_factory) -> dict:
    return _case("2d", tmp_path_factory.mktemp("export2d"))


@pytest.fixture(scope="module")
def spatial(tmp_path_factory) -> dict:
    return _case("3d", tmp_path_factory.mktemp("export3d"))


def _right_side(tr, em) -> np.ndarray:
    """Samples whose phase is the one on the right at their time (not a switch's left side)."""
    T = tr.duration
    starts = np.array([p["start"] for p in tr.phases])
    right = np.clip(np.searchsorted(starts, np.minimum(em.t + 1e-9 * T, T), side="right") - 1,
                    0, len(starts) - 1)
    return em.phase == right


def _reloads(c: dict) -> None:
    mem = c["mem"]
    for fmt in export.FORMATS:
        em = c[fmt]
        for k in ("t", "phase", "q", "v", "a", "tau", "forces"):
            np.testing.assert_array_equal(getattr(em, k), getattr(mem, k), err_msg=f"{fmt} {k}")
        assert em.q_names == mem.q_names and em.v_names == mem.v_names
        assert em.point_names == mem.point_names and em.joint_names == mem.joint_names
        assert em.meta["robot"] == mem.meta["robot"] and em.meta["rate_hz"] == 1000.0


def _against_torque_function(c: dict) -> None:
    tr = trajectory.load(c["src"])
    em = c["npz"]
    ok = _right_side(tr, em)
    assert ok.sum() >= 1000 * tr.duration  # every grid sample (the switch extras excluded)
    ref = np.asarray(verify.torque_function(tr)(em.t[ok]), dtype=float)
    scale = np.abs(ref).max()
    err = np.abs(em.tau[ok] - ref).max()
    assert err <= REL * scale, (err, scale)


def _against_freeflyer(c: dict, every: int = 25) -> None:
    tr = trajectory.load(c["src"])
    robot = models.load(tr.robot)
    em = c["csv"]
    ff = robot.freeflyer_model
    data = ff.createData()
    pts = [(f"{name}[{j}]", cf.frame, np.asarray(p, dtype=float))
           for name, cf in robot.contact_frames.items()
           for j, p in enumerate(np.atleast_2d(cf.points))]
    assert [p[0] for p in pts] == em.point_names
    assert em.q.shape[1] == ff.nq and em.v.shape[1] == ff.nv
    np.testing.assert_allclose(np.linalg.norm(em.q[:, 3:7], axis=1), 1.0, atol=1e-12)
    scale = np.abs(em.tau).max()
    wscale = robot.total_mass * 9.81
    for i in range(0, len(em.t), every):
        q, v, a = em.q[i], em.v[i], em.a[i]
        tau = pin.rnea(ff, data, q, v, a).copy()
        pin.computeJointJacobians(ff, data, q)
        pin.updateFramePlacements(ff, data)
        gen = np.zeros(ff.nv)
        for p, (_, frame, loc) in enumerate(pts):
            F = em.forces[i, p]
            if not np.any(F):
                continue
            fid = ff.getFrameId(frame)
            r = data.oMf[fid].rotation @ loc
            J = pin.getFrameJacobian(ff, data, fid, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)
            Jp = J[:3] - pin.skew(r) @ J[3:]
            gen += Jp.T @ F
        res = tau - gen
        assert np.abs(res[6:] - em.tau[i]).max() <= REL * scale, i
        # Eq. 9 at the targets: (R f_b, R n_b + p x R f_b) = (sum F, sum target x F)
        R = pin.Quaternion(q[3:7]).toRotationMatrix()
        f_w = R @ tau[:3]
        n_w = R @ tau[3:6] + np.cross(q[:3], f_w)
        tg = {c["frame"]: np.asarray(c["targets"], dtype=float)
              for c in tr.phases[em.phase[i]]["contacts"]}
        sum_f, sum_n = np.zeros(3), np.zeros(3)
        for p, (name, _, _) in enumerate(pts):
            contact, j = name[:-1].split("[")
            if contact in tg:
                sum_f += em.forces[i, p]
                sum_n += np.cross(tg[contact][int(j)], em.forces[i, p])
            else:
                assert not np.any(em.forces[i, p]), (i, name)  # not in contact: no force
        assert np.abs(f_w - sum_f).max() <= REL * wscale, (i, f_w - sum_f)
        assert np.abs(n_w - sum_n).max() <= REL * wscale, (i, n_w - sum_n)  # [N·m], 1 m arm


@pytest.mark.slow
def test_planar_reloads(planar):
    _reloads(planar)


@pytest.mark.slow
def test_planar_torques_equal_the_verification(planar):
    _against_torque_function(planar)


@pytest.mark.slow
def test_planar_freeflyer_inverse_dynamics(planar):
    _against_freeflyer(planar)


@pytest.mark.slow
def test_planar_layout(planar):
    em = planar["npz"]
    tr = trajectory.load(FILES["2d"])
    robot = models.load(tr.robot)
    assert em.q_names[:7] == ["base_x", "base_y", "base_z", "base_qx", "base_qy", "base_qz",
                              "base_qw"]
    assert em.joint_names == list(robot.joint_names) == em.q_names[7:]
    assert np.all(em.q[:, 1] == 0.0) and np.all(em.forces[..., 1] == 0.0)  # the x-z plane
    # every switch time twice: the left phase first
    for k, ph in enumerate(tr.phases[1:]):
        at = np.flatnonzero(np.isclose(em.t, ph["start"], rtol=0, atol=1e-12))
        assert len(at) >= 2 and em.phase[at[0]] == k and em.phase[at[-1]] == k + 1


@pytest.mark.slow
def test_spatial_reloads(spatial):
    _reloads(spatial)


@pytest.mark.slow
def test_spatial_torques_equal_the_verification(spatial):
    _against_torque_function(spatial)


@pytest.mark.slow
def test_spatial_freeflyer_inverse_dynamics(spatial):
    _against_freeflyer(spatial, every=60)


@pytest.mark.parametrize("argv, needle", [
    (["export", "no/such/trajectory.json"], "not found"),
    (["export", str(FILES["2d"]), "--rate", "abc"], "rate"),
    (["export", str(FILES["2d"]), "--rate", "100"], ">= 1000"),
    (["export", str(FILES["2d"]), "--rate", "nan"], "rate"),
    (["export", str(FILES["2d"]), "--rate", "1e9"], "samples"),
    (["export", str(FILES["2d"]), "--format", "xls"], "available: csv, npz"),
])
def test_bad_input_named_error_exit_2(argv, needle, capsys, tmp_path):
    rc = main([*argv, "--out", str(tmp_path / "x.npz")])
    err = capsys.readouterr().err
    assert rc == 2
    assert "repro: error:" in err and needle in err
    assert "Traceback" not in err
    assert not (tmp_path / "x.npz").exists()


def test_out_is_a_directory(capsys, tmp_path):
    rc = main(["export", str(FILES["2d"]), "--out", str(tmp_path)])
    err = capsys.readouterr().err
    assert rc == 2 and "is a directory" in err and "Traceback" not in err


def test_load_refuses_a_non_export(tmp_path):
    from repro.errors import InputError

    p = tmp_path / "x.npz"
    np.savez(p, t=np.zeros(3))
    with pytest.raises(InputError, match="lacks"):
        export.load(p)
    with pytest.raises(InputError, match="not found"):
        export.load(tmp_path / "none.csv")


def test_refuses_a_qp_forces_motion(tmp_path):
    import json

    from repro.errors import InputError

    d = json.loads(FILES["2d"].read_text())
    d["contact_model"] = {**d["contact_model"], "forces": "qp_forces",
                          "forces_file": "forces.json"}
    p = tmp_path / "trajectory.json"
    p.write_text(json.dumps(d))
    with pytest.raises(InputError, match="closed-form forces of Eq. 9 only"):
        export.sample(p)
