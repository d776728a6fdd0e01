"""The GIF: one frame per frame time, the robot moves, and the robot is where its
projected box says (compared with the same GIF without the robot); the CLI."""

from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from repro import trajectory
from repro.app import cli
from repro.viz import motion, raster, samples

ROOT = Path(__file__).resolve().parents[2] / "paper_results"
WALL = ROOT / "2d_reach_wall/trajectory.json"
W, H = 240, 180


def _frames(path: Path) -> list[np.ndarray]:
    im = Image.open(path)
    out = []
    for k in range(im.n_frames):
        im.seek(k)
        out.append(np.asarray(im.convert("RGB")).astype(int))
    return out


@pytest.fixture(scope="module")
def gifs(tmp_path_factory):
    d = tmp_path_factory.mktemp("gif")
    tr = trajectory.load(WALL)
    sc = motion.build_scene(tr, 5.0)
    cam = raster.default_camera(sc, aspect=W / H)
    a = raster.write_gif(sc, d / "a.gif", cam, width=W, height=H)
    raster.write_gif(sc.without("robot"), d / "b.gif", cam, width=W, height=H)
    return tr, sc, a, _frames(d / "a.gif"), _frames(d / "b.gif")


def test_one_frame_per_frame_time(gifs):
    tr, sc, a, fa, fb = gifs
    n = len(samples.frame_times(tr.duration, 5.0))
    assert a["frames"] == n == len(fa) == len(fb) == sc.n
    assert fa[0].shape == (H, W, 3)


def test_the_robot_is_drawn_where_it_projects(gifs):
    tr, sc, a, fa, fb = gifs
    for k in (0, sc.n // 2, sc.n - 1):
        diff = np.abs(fa[k] - fb[k]).max(axis=2) > 30
        assert diff.sum() > 0.02 * W * H
        (x0, y0), (x1, y1) = a["facts"][k]["robot_box"]
        asp = W / H
        px0, px1 = (x0 / asp + 1) / 2 * W, (x1 / asp + 1) / 2 * W
        py0, py1 = (1 - y1) / 2 * H, (1 - y0) / 2 * H
        ys, xs = np.nonzero(diff)
        inside = (xs >= px0 - 2) & (xs <= px1 + 2) & (ys >= py0 - 2) & (ys <= py1 + 2)
        assert inside.mean() > 0.97


def test_frames_change_over_time(gifs):
    tr, sc, a, fa, fb = gifs
    moved = np.abs(fa[0] - fa[sc.n // 2]).max(axis=2) > 30
    assert moved.sum() > 0.01 * W * H
    # the empty scene changes only where overlays (forces, CoM) move
    assert (np.abs(fb[0] - fb[sc.n // 2]).max(axis=2) > 30).sum() < moved.sum()


def test_cli_writes_both_and_names_bad_input(tmp_path, capsys):
    out_h, out_g = tmp_path / "m.html", tmp_path / "m.gif"
    rc = cli.main(["animate", str(WALL), "--html", str(out_h), "--gif", str(out_g),
                   "--fps", "4", "--size", "160x120"])
    assert rc == 0 and out_h.stat().st_size > 100_000 and Image.open(out_g).n_frames == 11
    for argv, msg in ((["animate", str(WALL)], "--html, --gif"),
                      (["animate", str(tmp_path / "none.json"), "--gif", str(out_g)],
                       "not found"),
                      (["animate", str(WALL), "--gif", str(out_g), "--size", "big"], "--size"),
                      (["animate", str(WALL), "--gif", str(out_g), "--fps", "0"], "fps")):
        assert cli.main(argv) == 2
        assert msg in capsys.readouterr().err
