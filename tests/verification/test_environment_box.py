"""Boxes in the robot-environment family (issue 18 item 3).

A box is checked with its exact Euclidean signed distance (dense samples) and certified
through its supporting planes (:func:`repro.verification.families._box_certificate`).
References: the distance against a bounded projection by scipy (outside) and the
nearest face plane (inside); the dense samples against the robot model's own sphere
centres (Pinocchio ``framesForwardKinematics``); the certificate on committed motions
with a box added to a copy of the file, placed from the motion's own sphere positions
(the 3D table is the one of ``experiments/scenarios/flexing-hrp2-table.toml``).
"""

from __future__ import annotations

import json
import shutil
import tomllib
from pathlib import Path

import numpy as np
import pytest
from scipy.optimize import minimize

from repro import models, trajectory
from repro.app.cli import main
from repro.dynamics import obstacles as obs
from repro.dynamics.environment import default_frames
from repro.trajectory.tolerances import DEFAULTS
from repro.verification import verify

ROOT = Path(__file__).resolve().parents[2]
FLEX3D = ROOT / "paper_results" / "flexing" / "hrp2_taylor"
TABLE = ROOT / "experiments" / "scenarios" / "flexing-hrp2-table.toml"
BASE2D = ROOT / "paper_results" / "motion_2d" / "trajectories" / \
    "2d-flexing_taylor_model_order4_intervals_per_span2"
SEED = 20261217


# --------------------------------------------------------------------------- geometry
def _random_box(rng) -> obs.Box:
    R = obs.rotation_rpy(rng.uniform(-np.pi, np.pi, 3))
    return obs.Box("b", center=tuple(rng.normal(size=3)), size=tuple(rng.uniform(0.1, 1.0, 3)),
                   rotation=tuple(map(tuple, R)))


def _reference_distance(box: obs.Box, x: np.ndarray) -> float:
    """Outside: min ‖x − p‖ over p in the box (scipy, bounded in the box frame); inside:
    minus the distance to the nearest face plane."""
    R, c, h = box.R, np.asarray(box.center), 0.5 * np.asarray(box.size)
    normals = [s * R[:, a] for a in range(3) for s in (1.0, -1.0)]
    offsets = [n @ c + h[a // 2] for a, n in zip(range(6), normals, strict=True)]
    depth = min(o - n @ x for n, o in zip(normals, offsets, strict=True))
    if depth >= 0:
        return -depth
    res = minimize(lambda u: float(np.sum((c + R @ u - x) ** 2)), np.zeros(3),
                   jac=lambda u: 2.0 * R.T @ (c + R @ u - x), method="L-BFGS-B",
                   bounds=list(zip(-h, h, strict=True)), options={"ftol": 1e-15, "gtol": 1e-12})
    return float(np.sqrt(res.fun))


def test_signed_distance_matches_projection_and_planes_are_lower_bounds():
    rng = np.random.default_rng(SEED)
    n_inside = 0
    for _ in range(20):
        box = _random_box(rng)
        c, h = np.asarray(box.center), 0.5 * np.asarray(box.size)
        # points around the box: inside, near faces / edges / corners, and far
        X = c + (box.R @ (rng.uniform(-2.0, 2.0, (30, 3)) * h).T).T
        r = rng.uniform(0.0, 0.1, len(X))
        d = obs.signed_distance(box, X, r)
        ref = np.array([_reference_distance(box, x) for x in X]) - r
        np.testing.assert_allclose(d, ref, atol=1e-7)
        n_inside += int(np.sum(ref + r < 0))
        # every supporting-plane row is a lower bound of the exact distance
        rows = np.stack(obs.face_rows(box, X, r), axis=-1)
        assert rows.shape == (len(X), 26)
        assert np.all(rows <= d[:, None] + 1e-12)
        # ... and the best face is exact inside the box
        inside = ref + r < 0
        np.testing.assert_allclose(rows[inside, :6].max(axis=1), d[inside], atol=1e-12)
    assert n_inside > 50  # the inside (negative) branch is exercised


def test_planes_are_tight_in_face_regions_and_within_cos_22_5_at_edges():
    box = obs.Box("b", center=(0.0, 0.0, 0.0), size=(1.0, 1.0, 1.0))
    above = np.array([[0.1, -0.2, 0.8]])  # over the +z face: 0.3 m
    assert np.stack(obs.face_rows(box, above, 0.0), -1).max() == pytest.approx(0.3, abs=1e-15)
    edge = np.array([[0.5 + 0.1, 0.0, 0.5 + 0.1]])  # off the +x+z edge along its bisector
    best = np.stack(obs.face_rows(box, edge, 0.0), -1).max()
    assert best == pytest.approx(obs.signed_distance(box, edge, 0.0)[0], abs=1e-15)
    edge2 = np.array([[0.5 + 0.1, 0.0, 0.5 + 0.04]])  # off the bisector
    d = obs.signed_distance(box, edge2, 0.0)[0]
    best = np.stack(obs.face_rows(box, edge2, 0.0), -1).max()
    assert np.cos(np.pi / 8) * d - 1e-15 <= best < d


# --------------------------------------------------------------------------- 3D motion
@pytest.fixture(scope="module")
def flex3d():
    return trajectory.load(FLEX3D), models.load("hrp2")


def _table(robot, shift: float = 0.0) -> dict:
    """The table of flexing-hrp2-table.toml (frames: its default rule), moved along x."""
    ob = tomllib.loads(TABLE.read_text(encoding="utf-8"))["environment"][0]
    fr = default_frames(robot, ["r_hand", "l_hand"])
    c = list(ob["center"])
    c[0] += shift
    return {"kind": "box", "name": ob["name"], "center": c, "size": list(ob["size"]),
            "rotation": np.eye(3).tolist(), "margin": float(ob["margin"]), "frames": list(fr)}


def _with(tr, environment):
    tr = trajectory.Trajectory(**{**tr.__dict__})
    tr.environment = environment
    return tr


def test_dense_box_distances_equal_the_models_sphere_centres(flex3d):
    tr, robot = flex3d
    table = _table(robot)
    table["margin"] = 0.01
    res = verify.verify(_with(tr, [table]), families=["environment"], certificate=False,
                        socp_every=1000)
    f, s = res.families["environment"], res.samples
    box = obs.from_dict(table)
    ref_min = np.inf
    for i in range(0, len(s.t), 250):
        ref = [_reference_distance(box, c) - r for fr, c, r in robot.sphere_centers(s.q[i])
               if fr in table["frames"]]
        np.testing.assert_allclose(s.environment[i], ref, atol=1e-7)
        ref_min = min(ref_min, min(ref))
    assert f.rows == len(ref)
    # the family's excess is margin − d, its worst at a named pair and time
    assert f.dense_max == pytest.approx(0.01 - s.environment.min())
    assert f.dense_max >= 0.01 - ref_min - 1e-9
    assert f.dense_where.startswith("table~")


def test_committed_flexing_enters_the_table_violated(flex3d):
    """The no-obstacle flexing solution puts a thigh sphere into the table's front panel
    (the scenario's comment: 0.7 cm)."""
    tr, robot = flex3d
    res = verify.verify(_with(tr, [_table(robot)]), families=["environment"], socp_every=1000)
    f = res.families["environment"]
    c = f.certificate
    assert res.verdict == "fail: environment" and c.status == "violated"
    assert f.dense_max > f.tolerance and c.where.startswith("table~")
    assert c.worst_value == pytest.approx(f.dense_max, rel=1e-2)
    # the certified lower bound of the margin is below the sampled worst margin
    assert c.margin <= f.tolerance - f.dense_max + 1e-12


def test_table_moved_away_is_proved_with_a_lower_bound_margin(flex3d):
    tr, robot = flex3d
    res = verify.verify(_with(tr, [_table(robot, shift=0.10)]), families=["environment"],
                        socp_every=1000)
    f = res.families["environment"]
    c = f.certificate
    assert f.passed and c.status == "proved"
    assert c.counts["proved"] == len(c.table) and c.counts["violated"] == 0
    dmin = float(res.samples.environment.min())
    assert dmin > 0.05
    assert 0 < c.margin <= f.tolerance + dmin + 1e-12  # rigorous: below the sampled minimum
    assert c.margin > 0.5 * dmin  # and not vacuous


def test_a_corner_near_the_knee_is_undecided_unbisected_and_proved_by_bisection(flex3d):
    """A 10 cm crate whose corner is 1 cm (along its diagonal) from the right knee sphere
    in the middle of the motion; order-1 Taylor models so that one interval is too
    coarse: undecided without bisection, proved with it (each half its own plane)."""
    tr, robot = flex3d
    q = verify.verify(tr, families=["position"], certificate=False, socp_every=1000
                      ).samples.q
    fr, c, r = next(x for x in robot.sphere_centers(q[len(q) // 2]) if x[0] == "rk_link")
    corner = c + (r + 0.01) * np.ones(3) / np.sqrt(3)
    box = {"kind": "box", "name": "crate", "center": (corner + 0.05).tolist(),
           "size": [0.1, 0.1, 0.1], "frames": ["rk_link"]}
    out = {}
    for depth in (0, 6):
        res = verify.verify(_with(tr, [box]), families=["environment"], socp_every=1000,
                            certify_order=1, certify_max_depth=depth)
        out[depth] = res.families["environment"]
    dmin = -out[6].dense_max
    assert 0 < dmin < 0.01
    assert out[0].certificate.status == "undecided" and out[0].passed
    c6 = out[6].certificate
    assert c6.status == "proved" and c6.table["depth"].max() >= 1
    assert 0 <= c6.margin <= out[6].tolerance + dmin


def test_a_jet_of_a_box_distance_is_refused(flex3d):
    from repro.bounds.enclosure import enclose
    from repro.errors import InputError
    from repro.scalars.intervals import Interval
    from repro.scalars.jet import Jet
    from repro.trajectory.functions import MotionFunctions

    tr, robot = flex3d
    mf = MotionFunctions(_with(tr, [_table(robot)]), robot)
    assert mf.environment_box_rows() == list(range(len(mf.environment_rows())))
    f, K = mf.environment_plane_rows([0, 1])
    assert K == 26 and f(np.array([0.5, 1.0])).shape == (2, 52)
    # the certificate's Taylor-model enclosure of the rows contains their float values
    a, b = np.array([0.5, 1.2]), np.array([0.6, 1.25])
    enc = enclose(f, a, b, 4, "mid")
    for i in range(2):
        v = f(np.linspace(a[i], b[i], 21))
        assert np.all(enc.total.lo[i] <= v.min(axis=0)) and np.all(v.max(axis=0) <= enc.total.hi[i])
    t = np.array([0.5, 0.5 + 1e-3])
    with pytest.raises(InputError, match="not smooth"):
        mf.environment_distances(Jet.variable(Interval(t[:1], t[1:]), 2))


def test_a_box_written_by_the_pipeline_round_trips_and_a_bad_one_is_refused(flex3d, tmp_path):
    from repro.errors import InputError

    tr, robot = flex3d
    box = obs.Box("crate", margin=0.02, frames=("rk_link",), center=(0.4, -0.1, 0.2),
                  size=(0.3, 0.2, 0.1), rotation=tuple(map(tuple, obs.rotation_rpy(
                      (0.1, -0.2, 0.7)))))
    out = _with(tr, [box.to_dict()])
    out.tolerances = DEFAULTS.to_dict()
    back = trajectory.load(out.save(tmp_path / "ok"))
    assert obs.from_dict(back.environment[0]) == box
    bad = box.to_dict()
    bad["rotation"] = (np.asarray(bad["rotation"]) * (1 + 1e-8)).tolist()
    with pytest.raises(InputError, match=r"environment\[0\]\.rotation"):
        _with(out, [bad]).save(tmp_path / "bad")


# --------------------------------------------------------------------------- CLI (2D)
@pytest.fixture(scope="module")
def base2d(tmp_path_factory):
    tr = trajectory.load(BASE2D)
    tr.tolerances = DEFAULTS.replace(drift=1e-4).to_dict()
    return tr.save(tmp_path_factory.mktemp("base2d"))


def _sphere_track(path: Path):
    """(t, frame, k, world centres (m, 3), radius) of the 2D motion's knee sphere."""
    res = verify.verify(trajectory.load(path), certificate=False, socp_every=1000,
                        families=["position"])
    robot = models.load("hrp2_2d")
    s = res.samples
    idx = [j for j, (fr, _, _) in enumerate(robot.sphere_centers(s.q[0])) if fr == "knee_link"]
    C = np.array([[robot.sphere_centers(q)[j][1] for j in idx] for q in s.q[::50]])
    allC = np.array([[c for _, c, _ in robot.sphere_centers(q)] for q in s.q[::50]])
    return C, allC


def _write_env(base: Path, tmp: Path, env: list[dict], name: str) -> Path:
    d = tmp / name
    d.mkdir()
    shutil.copy(base, d / "trajectory.json")
    if base.with_suffix(".npz").exists():
        shutil.copy(base.with_suffix(".npz"), d / "trajectory.npz")
    doc = json.loads((d / "trajectory.json").read_text(encoding="utf-8"))
    doc["environment"] = env
    (d / "trajectory.json").write_text(json.dumps(doc), encoding="utf-8")
    return d / "trajectory.json"


def _run(capsys, *args) -> tuple[int, str]:
    capsys.readouterr()
    code = main(["verify", *map(str, args)])
    out = capsys.readouterr()
    return code, out.out + out.err


def test_cli_box_through_the_knee_exits_1_and_clear_box_exits_0(base2d, tmp_path, capsys):
    C, allC = _sphere_track(base2d)
    mid = C[len(C) // 2, 0]  # the knee sphere's centre in the middle of the motion
    through = {"kind": "box", "name": "crate", "center": mid.tolist(), "size": [0.1, 1.0, 0.1],
               "rotation": np.eye(3).tolist(), "frames": ["knee_link"]}
    code, out = _run(capsys, _write_env(base2d, tmp_path, [through], "through"))
    assert code == 1, out
    assert "environment" in next(x for x in out.splitlines() if x.startswith("verdict:"))
    assert "violated" in out and "crate~knee_link[" in out
    far = allC[..., 0].max() + 0.5  # every sphere centre stays behind x = far - 0.5
    clear = {**through, "name": "wall", "center": [far, 0.0, float(mid[2])],
             "frames": None}
    clear.pop("frames")
    code, out = _run(capsys, _write_env(base2d, tmp_path, [clear], "clear"))
    assert code == 0, out
    row = next(x for x in out.splitlines() if x.strip().startswith("environment"))
    assert "proved" in row and "wall~" in row


@pytest.mark.parametrize("field, value, named", [
    ("rotation", (np.eye(3) * 1.001).tolist(), "environment[0].rotation"),
    ("rotation", [[0.0, 1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]], "environment[0].rotation"),
    ("rotation", [[1.0, 0.0], [0.0, 1.0]], "environment[0].rotation"),
    ("size", [0.1, -0.2, 0.3], "environment[0].size"),
    ("size", [0.1, 0.2], "environment[0].size"),
    ("center", "origin", "environment[0].center"),
])
def test_cli_bad_box_fields_exit_2_naming_the_field(base2d, tmp_path, capsys, field, value,
                                                     named):
    box = {"kind": "box", "name": "crate", "center": [2.0, 0.0, 0.5], "size": [0.1, 1.0, 0.1]}
    box[field] = value
    code, out = _run(capsys, _write_env(base2d, tmp_path, [box], "bad"))
    assert code == 2, out
    assert named in out, out
