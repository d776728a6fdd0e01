"""The self-contained page: nothing fetched, the commands decode to the scene, same file
for the same motion; and in a real browser (headless Chromium) the robot is on screen."""

import base64
import gzip
import re
import struct
from pathlib import Path

import numpy as np
import pytest

from repro import trajectory
from repro.viz import html, motion
from tests.helpers import browser

pytest.importorskip("meshcat")
ROOT = Path(__file__).resolve().parents[2] / "paper_results"
HRP2 = ROOT / "flexing/hrp2_taylor/trajectory.json"
T_SHOT = 1.5  # [s] hands on the table


@pytest.fixture(scope="module")
def scene():
    return motion.build_scene(trajectory.load(HRP2), 10.0)


def _decode(text: str, element: str) -> bytes:
    m = re.search(rf'<script id="{element}" type="application/octet-stream">(.*?)</script>',
                  text, re.S)
    return gzip.decompress(base64.b64decode(m.group(1)))


def test_page_is_self_contained_and_deterministic(scene):
    text = html.page(scene)
    body = re.sub(r"<!--.*?-->", "", text, flags=re.S)  # third-party notices
    assert not re.search(r"https?://", body)
    assert not re.search(r"<(script|img|link|iframe)[^>]*(src|href)=", body)
    assert "DecompressionStream" in body
    import meshcat

    js = Path(meshcat.__file__).parent / "viewer/dist/main.min.js"
    assert _decode(text, "viewer-js") == js.read_bytes()
    assert html.page(scene) == text


def test_commands_carry_the_motion(scene):
    import umsgpack

    data = _decode(html.page(scene), "scene-data")
    cmds, off = [], 0
    while off < len(data):
        (n,) = struct.unpack_from("<I", data, off)
        cmds.append(umsgpack.unpackb(data[off + 4:off + 4 + n]))
        off += 4 + n
    assert off == len(data)
    anim = [c for c in cmds if c["type"] == "set_animation"]
    assert len(anim) == 1
    clips = {a["path"]: a["clip"] for a in anim[0]["animations"]}
    rk = next(nd for nd in scene.nodes if nd.name == "robot/rk")
    clip = clips["/repro/robot/rk"]
    assert clip["fps"] == pytest.approx(10.0)
    pos = next(t for t in clip["tracks"] if t["name"] == ".position")
    assert [k["time"] for k in pos["keys"]] == pytest.approx(list(scene.t * 10.0))
    got = np.array([k["value"] for k in pos["keys"]])
    assert np.allclose(got, rk.poses[:, :3, 3], atol=1e-6)  # float32
    vis = next(t for t in clips["/repro/forces/r_hand/shaft"]["tracks"]
               if t["name"] == ".visible")
    node = next(nd for nd in scene.nodes if nd.name == "forces/r_hand/shaft")
    assert [k["value"] for k in vis["keys"]] == [bool(v) for v in node.visible]
    n_obj = sum(c["type"] == "set_object" for c in cmds)
    assert n_obj > 40


@pytest.mark.slow
@pytest.mark.skipif(browser.chromium() is None,
                    reason="chromium is not installed (Debian package; .ci/run installs it)")
def test_browser_shows_the_robot(scene, tmp_path):
    """Headless Chromium renders the page; the screenshot is not blank and differs from
    the same page without the robot where the robot's projected box lies."""
    w, h = 800, 600
    with_robot, without = tmp_path / "robot.html", tmp_path / "empty.html"
    html.write_html(scene, with_robot)
    html.write_html(scene.without("robot"), without)
    q = f"?t={T_SHOT}"
    d = browser.dom(with_robot, q)
    assert 'data-ready="1"' in d, d[-3000:]
    n_cmd = len(html.commands(scene))
    assert f'data-commands="{n_cmd}"' in d
    a = browser.screenshot(with_robot, tmp_path / "a.png", q, (w, h))
    b = browser.screenshot(without, tmp_path / "b.png", q, (w, h))
    assert a.shape == (h, w, 3)
    gray = a.mean(axis=2)
    assert gray.std() > 10 and len(np.unique(a.reshape(-1, 3), axis=0)) > 200  # not blank
    diff = np.abs(a - b).max(axis=2) > 40
    assert diff.sum() > 0.01 * w * h, diff.sum()
    # the difference is the robot: its bluish grey (robot.ROBOT_COLOR, shaded) dominates
    px = a[diff]
    bluish = (px[:, 2] > px[:, 0] + 8) & (np.abs(px[:, 0] - px[:, 1]) < 40)
    assert bluish.mean() > 0.5, bluish.mean()
