"""A self-contained HTML page of a :class:`repro.viz.scene.Scene`.

The meshcat viewer (three.js) with a time slider and playback, everything
embedded, nothing fetched at run time.

Why meshcat: a maintained WebGL viewer that robotics users already know (Pinocchio's
``MeshcatVisualizer``, Drake, Crocoddyl's display), with orbit controls, a scene tree to
toggle objects and an animation player (meshcat's ``Animations`` panel: play, pause,
time slider in seconds of motion time, time scale); a hand-written viewer would have
none of that tested.  The scene is written with meshcat-python's own objects
(:mod:`meshcat.geometry`, :mod:`meshcat.commands`, :mod:`meshcat.animation`), lowered to
its msgpack commands without a server; the page embeds meshcat's viewer bundle
(``meshcat/viewer/dist/main.min.js`` of the installed wheel, 0.85 MB) and the commands,
both gzip-compressed and base64-encoded, inflated in the browser by the standard
``DecompressionStream`` (Chrome/Edge 80+, Firefox 113+, Safari 16.4+).  Object UUIDs are
derived from the node names so that the same motion gives the same file.

The page sets ``document.body.dataset.ready`` to ``"1"`` once the scene is loaded
(``"error"`` and a message in the caption otherwise) and exposes ``window.viewer``;
``?t=SECONDS`` in the URL pauses the animation at that time (used by the browser test).
"""

from __future__ import annotations

import base64
import gzip
import html as _html
import struct
import uuid
from pathlib import Path

import numpy as np

from repro.errors import InputError
from repro.viz.scene import (
    Box,
    Capsule,
    Cone,
    Cylinder,
    Mesh,
    Polygon,
    Scene,
    Shape,
    Sphere,
    placement,
    translation,
)

#: Groups drawn on top of everything (no depth test): force arrows and the CoM.
OVERLAY_GROUPS = ("forces", "com")
_RX90 = placement(np.array([[1.0, 0, 0], [0, 0, -1.0], [0, 1.0, 0]]), None)  # y -> z


def _rgb(c) -> int:
    r, g, b = (int(round(255 * float(x))) for x in c[:3])
    return (r << 16) | (g << 8) | b


def _uuid(name: str) -> str:
    return str(uuid.uuid5(uuid.NAMESPACE_URL, "repro-viz/" + name))


def _objects(shape: Shape, name: str, overlay: bool, grid_lines: bool = False):
    """The meshcat (geometry, material, placement (4, 4) in the shape frame) of a shape."""
    import meshcat.geometry as g

    kw = {}
    if overlay:
        kw = {"depthTest": False, "transparent": True}
    mat = g.MeshLambertMaterial(color=_rgb(shape.color), opacity=float(shape.opacity), **kw)
    out = []
    if isinstance(shape, Box):
        out.append((g.Box(list(shape.size)), np.eye(4)))
    elif isinstance(shape, Sphere):
        out.append((g.Sphere(shape.radius), np.eye(4)))
    elif isinstance(shape, Capsule):
        out.append((g.Cylinder(shape.length, shape.radius),
                    translation([0, 0, shape.length / 2]) @ _RX90))
        out.append((g.Sphere(shape.radius), np.eye(4)))
        out.append((g.Sphere(shape.radius), translation([0, 0, shape.length])))
    elif isinstance(shape, Cylinder):
        out.append((g.Cylinder(shape.length, radiusTop=shape.radius_top,
                               radiusBottom=shape.radius_bottom),
                    translation([0, 0, shape.length / 2]) @ _RX90))
    elif isinstance(shape, Cone):
        out.append((g.Cylinder(shape.height, radiusTop=shape.radius, radiusBottom=0.0),
                    translation([0, 0, shape.height / 2]) @ _RX90))
    elif isinstance(shape, Polygon | Mesh):
        V, F = shape.triangles()
        out.append((g.TriangularMeshGeometry(np.asarray(V, np.float32),
                                             np.asarray(F, np.uint32)), np.eye(4)))
    else:
        raise InputError(f"shape: no meshcat form for {type(shape).__name__}")
    res = []
    for i, (geo, P) in enumerate(out):
        geo.uuid = _uuid(f"{name}/geo{i}")
        m = g.MeshLambertMaterial(color=mat.color, opacity=mat.opacity, **kw)
        m.uuid = _uuid(f"{name}/mat{i}")
        res.append((geo, m, P))
    return res


def _quat_xyzw(R: np.ndarray) -> list[float]:
    import pinocchio as pin

    return [float(x) for x in pin.Quaternion(np.asarray(R, dtype=float)).coeffs()]


def _grid_object(scene: Scene, step: float = 0.5):
    """Floor grid lines (meshcat LineSegments) over the floor polygon."""
    import meshcat.geometry as g

    floor = [nd for nd in scene.nodes if nd.group == "floor"]
    if not floor:
        return None
    V = np.array([v for nd in floor for s, _ in nd.shapes for v in s.triangles()[0]])
    lo, hi = V.min(0), V.max(0)
    z = float(lo[2]) + 5e-4
    pts = []
    for x in np.arange(np.ceil(lo[0] / step) * step, hi[0] + 1e-9, step):
        pts += [[x, lo[1], z], [x, hi[1], z]]
    for y in np.arange(np.ceil(lo[1] / step) * step, hi[1] + 1e-9, step):
        pts += [[lo[0], y, z], [hi[0], y, z]]
    geo = g.PointsGeometry(np.asarray(pts, dtype=np.float32).T)
    geo.uuid = _uuid("grid/geo")
    mat = g.LineBasicMaterial(color=0x999999)
    mat.uuid = _uuid("grid/mat")
    obj = g.LineSegments(geo, mat)
    obj.uuid = _uuid("grid/obj")
    return obj


def commands(scene: Scene, fps: float | None = None, play: bool = True,
             camera: tuple[np.ndarray, np.ndarray] | None = None) -> list[dict]:
    """The lowered meshcat commands (dicts) that build and animate ``scene``.

    Args:
        scene: the scene to draw.
        fps: frames per second of the animation clips (default from ``scene.t``).
        play: start playing (looping) when the page opens.
        camera: (eye, target) [m] (default: a three-quarter view framing the scene).
    """
    from meshcat.animation import Animation, AnimationClip, AnimationTrack
    from meshcat.commands import SetAnimation, SetObject, SetProperty, SetTransform
    from meshcat.path import Path as MPath

    if scene.n < 1:
        raise InputError("scene: no frames")
    if fps is None:
        fps = 1.0 / float(np.median(np.diff(scene.t))) if scene.n > 1 else 1.0
    frames = [float(x) for x in scene.t * fps]
    cmds: list[dict] = []

    def path(*parts: str) -> MPath:
        return MPath(tuple(p for part in parts for p in part.split("/") if p))

    cmds.append(SetProperty("visible", False, path("Axes")).lower())
    cmds.append(SetProperty("visible", False, path("Grid")).lower())
    cmds.append(SetProperty("visible", False, path("Background")).lower())  # white
    grid = _grid_object(scene)
    if grid is not None:
        cmds.append(SetObject(grid, path=path("repro", "floor_grid")).lower())
    clips: dict = {}
    for nd in scene.nodes:
        base = path("repro", nd.name)
        overlay = nd.group in OVERLAY_GROUPS
        for i, (shape, P) in enumerate(nd.shapes):
            for j, (geo, mat, Q) in enumerate(_objects(shape, f"{nd.name}/{i}", overlay)):
                from meshcat.geometry import Mesh as MMesh

                obj = MMesh(geo, mat)
                obj.uuid = _uuid(f"{nd.name}/{i}/{j}/obj")
                p = path("repro", nd.name, f"s{i}_{j}")
                cmds.append(SetObject(obj, path=p).lower())
                cmds.append(SetTransform(P @ Q, p).lower())
        M0 = nd.pose(0) if nd.poses is not None else np.eye(4)
        if nd.scale is not None:
            M0 = nd.poses[0] if nd.poses is not None else np.eye(4)
        cmds.append(SetTransform(M0, base).lower())
        if nd.scale is not None:
            cmds.append(SetProperty("scale", [float(x) for x in nd.scale[0]], base).lower())
        if nd.visible is not None:
            cmds.append(SetProperty("visible", bool(nd.visible[0]), base).lower())
        tracks = {}
        if nd.poses is not None and scene.n > 1 and not np.allclose(nd.poses, nd.poses[0]):
            tracks["position"] = AnimationTrack(
                "position", "vector3", list(frames),
                [[float(x) for x in M[:3, 3]] for M in nd.poses])
            tracks["quaternion"] = AnimationTrack(
                "quaternion", "quaternion", list(frames), [_quat_xyzw(M[:3, :3])
                                                            for M in nd.poses])
        if nd.scale is not None and scene.n > 1:
            tracks["scale"] = AnimationTrack("scale", "vector3", list(frames),
                                             [[float(x) for x in s] for s in nd.scale])
        if nd.visible is not None and scene.n > 1 and not np.all(nd.visible == nd.visible[0]):
            tracks["visible"] = AnimationTrack("visible", "boolean", list(frames),
                                               [bool(v) for v in nd.visible])
        if tracks:
            clips[base] = AnimationClip(tracks, fps=fps, name="default")
    eye, _ = camera if camera is not None else _default_view(scene)
    e = np.asarray(eye, dtype=float)  # three.js world is (x, z, -y) of ours; the orbit
    cmds.append(SetProperty("position", [float(e[0]), float(e[2]), float(-e[1])],  # target
                            path("Cameras", "default", "rotated", "<object>")).lower())
    if clips:
        cmds.append(SetAnimation(Animation(clips, default_framerate=fps), play=play,
                                 repetitions=100000).lower())
    return cmds


def _default_view(scene: Scene) -> tuple[np.ndarray, np.ndarray]:
    from repro.viz.raster import default_camera

    cam = default_camera(scene, fov=75.0, margin=1.3)  # meshcat's camera: 75 deg
    return np.asarray(cam.eye), np.asarray(cam.target)


def _viewer_js() -> bytes:
    import meshcat

    p = Path(meshcat.__file__).parent / "viewer" / "dist" / "main.min.js"
    return p.read_bytes()


def _notices() -> str:
    import meshcat

    p = Path(meshcat.__file__).parent / "viewer" / "dist" / "main.min.js.LICENSE.txt"
    txt = p.read_text() if p.exists() else ""
    return ("The embedded viewer is meshcat's (MIT License, Robin Deits and contributors), "
            "bundling three.js (MIT), dat.gui (Apache-2.0), msgpack-lite, ieee754, "
            "event-lite and ccapture.js (MIT/BSD); their notices:\n" + txt).replace("--", "- -")


def _pack(cmds: list[dict]) -> bytes:
    import umsgpack

    out = bytearray()
    for c in cmds:
        b = umsgpack.packb(c, force_float_precision="single")
        out += struct.pack("<I", len(b)) + b
    return bytes(out)


def _b64gz(data: bytes) -> str:
    return base64.b64encode(gzip.compress(data, compresslevel=9, mtime=0)).decode("ascii")


_PAGE = """<!DOCTYPE html>
<html lang="en">
<head>
<meta charset="utf-8">
<title>{title}</title>
<style>
body {{ margin: 0; font: 13px/1.35 sans-serif; }}
#meshcat-pane {{ width: 100vw; height: 100vh; overflow: hidden; }}
#caption {{ position: absolute; left: 8px; top: 8px; max-width: 40vw; padding: 5px 8px;
  font-size: 12px;
  background: rgba(255, 255, 255, 0.85); border-radius: 4px; color: #222; }}
#caption ul {{ margin: 4px 0 0 0; padding-left: 16px; }}
</style>
</head>
<body>
<div id="meshcat-pane"></div>
<div id="caption"><b>{title}</b>
<ul>{legend}</ul>
<div>Play, pause and the time slider [s]: <i>Open Controls</i> &rarr; <i>Animations</i>.
Drag to orbit, scroll to zoom.</div></div>
<!--
{notices}
-->
<script id="viewer-js" type="application/octet-stream">{js}</script>
<script id="scene-data" type="application/octet-stream">{data}</script>
<script>
(async () => {{
  const bytes = id => Uint8Array.from(atob(document.getElementById(id).textContent.trim()),
                                      c => c.charCodeAt(0));
  const gunzip = async b => new Uint8Array(await new Response(
      new Blob([b]).stream().pipeThrough(new DecompressionStream("gzip"))).arrayBuffer());
  const js = new TextDecoder().decode(await gunzip(bytes("viewer-js")));
  const s = document.createElement("script");
  s.textContent = js;
  document.head.appendChild(s);
  const viewer = new MeshCat.Viewer(document.getElementById("meshcat-pane"));
  window.viewer = viewer;
  const data = await gunzip(bytes("scene-data"));
  const dv = new DataView(data.buffer, data.byteOffset, data.byteLength);
  let off = 0, n = 0;
  while (off < data.length) {{
    const len = dv.getUint32(off, true);
    off += 4;
    viewer.handle_command_bytearray(data.slice(off, off + len));
    off += len;
    n += 1;
  }}
  const target = {target};  // orbit centre [m] (ours: z up; three.js: y up)
  viewer.controls.target.set(target[0], target[2], -target[1]);
  viewer.controls.update();
  const t = new URLSearchParams(window.location.search).get("t");
  if (t !== null && viewer.animator) {{
    viewer.animator.pause();
    viewer.animator.seek(parseFloat(t));
  }}
  document.body.dataset.commands = String(n);
  document.body.dataset.ready = "1";
}})().catch(e => {{
  document.getElementById("caption").textContent = "viewer failed: " + e;
  document.body.dataset.ready = "error";
}});
</script>
</body>
</html>
"""


def page(scene: Scene, fps: float | None = None, play: bool = True,
         camera: tuple[np.ndarray, np.ndarray] | None = None) -> str:
    """The HTML text of the page (module docstring)."""
    cam = camera if camera is not None else _default_view(scene)
    cmds = commands(scene, fps, play, cam)
    target = "[" + ", ".join(f"{float(x):.6f}" for x in cam[1]) + "]"
    legend = "".join(f"<li>{_html.escape(x)}</li>" for x in scene.legend)
    return _PAGE.format(title=_html.escape(scene.title), legend=legend, notices=_notices(),
                        js=_b64gz(_viewer_js()), data=_b64gz(_pack(cmds)), target=target)


def write_html(scene: Scene, path: str | Path, fps: float | None = None, play: bool = True,
               camera: tuple[np.ndarray, np.ndarray] | None = None) -> dict:
    """Write the page of ``scene`` to ``path``; returns ``bytes`` and ``commands``."""
    text = page(scene, fps, play, camera)
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(text, encoding="utf-8")
    return {"bytes": path.stat().st_size, "path": path}


__all__ = ["OVERLAY_GROUPS", "commands", "page", "write_html"]
