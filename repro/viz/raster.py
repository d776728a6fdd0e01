"""Raster and vector images of a :class:`repro.viz.scene.Scene` with matplotlib (Agg).

The GIF of a motion and the snapshots of Fig. 1.

Why matplotlib: it runs headless everywhere the suite runs (no OpenGL, EGL or OSMesa,
no browser), it draws the very triangles the HTML page shows, and it writes PDF/SVG
for publication figures.  The renderer is a painter's algorithm on the scene's
triangles: a pinhole (or orthographic) :class:`Camera`, back faces of closed shapes
culled, the remaining triangles drawn far to near with Lambert shading (a light above
the camera, ambient :data:`AMBIENT`).  Large faces (tables, walls) are subdivided to
:data:`MAX_EDGE` so that depth sorting holds; the floor, its grid and the support
polygon are drawn first (everything else is above the floor).  Painter's algorithm
can misorder two interpenetrating triangles of similar depth; at the sizes used here
that shows as a few pixels at the joints between capsules.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from repro.errors import InputError
from repro.results.plotting import plt
from repro.viz.scene import Scene

AMBIENT = 0.38
MAX_EDGE = 0.08  # [m]
GRID_STEP = 0.5  # [m]
BACKGROUND = (1.0, 1.0, 1.0)
#: Groups drawn flat on the floor before depth sorting; groups drawn on top of the rest.
FLAT_GROUPS = ("floor", "support")
OVERLAY_GROUPS = ("forces", "com")


@dataclass(frozen=True)
class Camera:
    """A camera at ``eye`` looking at ``target`` (z up) [m].

    ``fov`` is the vertical field of view [deg] of a pinhole camera; with
    ``ortho_half_height`` [m] set the projection is orthographic (a true scale bar),
    the image spanning ±ortho_half_height vertically.
    """

    eye: tuple[float, float, float]
    target: tuple[float, float, float]
    fov: float = 30.0
    ortho_half_height: float | None = None

    @classmethod
    def orbit(cls, target, distance: float, azimuth: float, elevation: float,
              fov: float = 30.0, ortho_half_height: float | None = None) -> Camera:
        """The camera at ``distance`` [m] from ``target``.

        At ``azimuth`` [deg] about z from +x and ``elevation`` [deg] above the
        horizontal.
        """
        a, e = np.radians(azimuth), np.radians(elevation)
        t = np.asarray(target, dtype=float)
        eye = t + distance * np.array([np.cos(a) * np.cos(e), np.sin(a) * np.cos(e), np.sin(e)])
        return cls(tuple(float(x) for x in eye), tuple(float(x) for x in t), fov,
                   ortho_half_height)

    def basis(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(right, up, forward) unit vectors of the image."""
        f = np.asarray(self.target, dtype=float) - np.asarray(self.eye, dtype=float)
        f = f / np.linalg.norm(f)
        r = np.cross(f, [0.0, 0.0, 1.0])
        if np.linalg.norm(r) < 1e-9:
            r = np.array([1.0, 0.0, 0.0])
        r = r / np.linalg.norm(r)
        return r, np.cross(r, f), f

    def project(self, P: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Image coordinates (m, 2) (vertical span ±1) and depths (m,) [m] of points P."""
        r, u, f = self.basis()
        d = np.asarray(P, dtype=float) - np.asarray(self.eye, dtype=float)
        x, y, z = d @ r, d @ u, d @ f
        if self.ortho_half_height is not None:
            s = 1.0 / self.ortho_half_height
            return np.column_stack([x * s, y * s]), z
        k = 1.0 / np.tan(np.radians(self.fov) / 2)
        zz = np.maximum(z, 1e-6)
        return np.column_stack([k * x / zz, k * y / zz]), z


def default_camera(scene: Scene, azimuth: float = -72.0, elevation: float = 10.0,
                   fov: float = 30.0, ortho: bool = False, aspect: float = 4 / 3,
                   margin: float = 1.08) -> Camera:
    """A camera that frames the scene's region (``scene.target``, ``scene.extent``)."""
    h = margin * 0.5 * scene.extent / min(1.0, aspect)
    if ortho:
        return Camera.orbit(scene.target, 10.0, azimuth, elevation, fov, h)
    dist = h / np.tan(np.radians(fov) / 2)
    return Camera.orbit(scene.target, dist, azimuth, elevation, fov)


def subdivide(V: np.ndarray, F: np.ndarray, max_edge: float) -> tuple[np.ndarray, np.ndarray]:
    """Split triangles (1 -> 4, at edge midpoints) until no edge exceeds ``max_edge`` [m].

    Vertices are duplicated per triangle.
    """
    T = V[F]  # (f, 3, 3)
    for _ in range(8):
        e = np.linalg.norm(T - np.roll(T, -1, axis=1), axis=2).max(axis=1)
        big = e > max_edge
        if not big.any():
            break
        B = T[big]
        a, b, c = B[:, 0], B[:, 1], B[:, 2]
        ab, bc, ca = (a + b) / 2, (b + c) / 2, (c + a) / 2
        new = np.concatenate([np.stack(x, axis=1) for x in
                              ((a, ab, ca), (ab, b, bc), (ca, bc, c), (ab, bc, ca))])
        T = np.concatenate([T[~big], new])
    return T.reshape(-1, 3), np.arange(len(T) * 3).reshape(-1, 3)


def _triangles(scene: Scene, k: int, groups, detail: int, cache: dict | None = None):
    """World triangles (t, 3, 3), RGBA (t, 4), cull and flat flags and groups at frame k.

    ``cache``: tessellations reused across frames.
    """
    cache = {} if cache is None else cache
    tris, cols, closed, flat, rob = [], [], [], [], []
    for nd in scene.nodes:
        if (groups is not None and nd.group not in groups) or not nd.shown(k):
            continue
        static = nd.poses is None and nd.scale is None
        M = nd.pose(k)
        for i, (shape, P) in enumerate(nd.shapes):
            key = (id(nd), i, detail)
            if static and key in cache:
                T, closed_i = cache[key]
            else:
                if (id(shape), detail) not in cache:
                    cache[(id(shape), detail)] = shape.triangles(detail)
                V, F = cache[(id(shape), detail)]
                if len(F) == 0:
                    continue
                W = M @ P
                Vw = V @ W[:3, :3].T + W[:3, 3]
                if nd.group == "environment":
                    Vw, F = subdivide(Vw, F, MAX_EDGE)
                T = Vw[F]
                closed_i = shape.closed and np.linalg.det(W[:3, :3]) > 0
                if static:
                    cache[key] = (T, closed_i)
            tris.append(T)
            cols.append(np.tile([*shape.color, shape.opacity], (len(T), 1)))
            closed.append(np.full(len(T), closed_i))
            flat.append(np.full(len(T), nd.group in FLAT_GROUPS))
            rob.append(np.full(len(T), nd.group))
    if not tris:
        z = np.zeros(0, bool)
        return np.zeros((0, 3, 3)), np.zeros((0, 4)), z, z, np.zeros(0, dtype=object)
    return (np.concatenate(tris), np.concatenate(cols), np.concatenate(closed),
            np.concatenate(flat), np.concatenate(rob))


def draw(ax, scene: Scene, k: int, cam: Camera, *, groups=None, detail: int = 14,
         grid: bool = True, rasterized: bool = False, aspect: float = 4 / 3,
         cache: dict | None = None, antialiased: bool = True) -> dict:
    """Draw frame k of ``scene`` seen by ``cam`` on a 2D matplotlib axis.

    Args:
        ax: the matplotlib axis.
        scene: the scene.
        k: the frame index.
        cam: the camera.
        groups: node groups to draw (default: all).
        detail: segments around the axis of round shapes.
        grid: draw the floor grid (:data:`GRID_STEP`).
        rasterized: rasterise the triangles in vector output (text stays vector).
        aspect: image width / height (the axis spans ±aspect × ±1).
        cache: tessellations to reuse across frames (a dict kept by the caller).
        antialiased: antialias the triangles (off: faster, aliased silhouettes).

    Returns:
        Facts for tests: ``n_triangles`` drawn, ``robot_box`` (2, 2) image-coordinate box
        of the robot's triangles (or None).
    """
    from matplotlib.collections import LineCollection, PolyCollection

    T, C, closed, flat, grp = _triangles(scene, k, groups, detail, cache)
    rob = grp == "robot"
    overlay_mask = np.isin(grp, OVERLAY_GROUPS)
    if rob.any():
        pxy, _ = cam.project(T[rob].reshape(-1, 3))
        box = np.stack([pxy.min(0), pxy.max(0)])
    else:
        box = None
    r, u, f = cam.basis()
    eye = np.asarray(cam.eye, dtype=float)
    n = np.cross(T[:, 1] - T[:, 0], T[:, 2] - T[:, 0])
    nn = np.linalg.norm(n, axis=1)
    ok = nn > 1e-14
    over = overlay_mask
    T, C, closed, flat, n, nn, over = T[ok], C[ok], closed[ok], flat[ok], n[ok], nn[ok], over[ok]
    n = n / nn[:, None]
    cen = T.mean(axis=1)
    view = cen - eye if cam.ortho_half_height is None else np.tile(f, (len(T), 1))
    facing = np.einsum("ij,ij->i", n, view) < 0
    keep = ~closed | facing
    T, C, flat, n, cen, over = T[keep], C[keep], flat[keep], n[keep], cen[keep], over[keep]
    light = -f + 0.6 * u - 0.3 * r
    light = light / np.linalg.norm(light)
    lam = np.abs(n @ light)
    shade = AMBIENT + (1 - AMBIENT) * lam
    rgba = C.copy()
    rgba[:, :3] = np.clip(C[:, :3] * shade[:, None], 0, 1)
    xy, depth = cam.project(T.reshape(-1, 3))
    xy = xy.reshape(-1, 3, 2)
    depth = depth.reshape(-1, 3)
    front = depth.min(axis=1) > 1e-3
    order_flat = np.flatnonzero(flat & front)
    rest = np.flatnonzero(~flat & front)
    rest = rest[np.argsort(-depth[rest].mean(axis=1), kind="stable")]
    top = np.isin(np.arange(len(T)), np.flatnonzero(over))[rest]
    rest = np.concatenate([rest[~top], rest[top]])  # overlays (forces, CoM) on top
    ax.set_facecolor(BACKGROUND)
    # floor and support polygon first, with the grid between them
    floor_first = [i for i in order_flat if not _is_support(C[i])]
    supp = [i for i in order_flat if _is_support(C[i])]
    for idx in (floor_first,):
        if idx:
            ax.add_collection(PolyCollection(xy[idx], facecolors=rgba[idx], edgecolors=rgba[idx],
                                             linewidths=0.3, rasterized=rasterized),
                              autolim=False)
    if grid:
        segs = _grid_segments(scene, cam)
        if len(segs):
            ax.add_collection(LineCollection(segs, colors=[(0.6, 0.6, 0.6, 1.0)], linewidths=0.6,
                                             rasterized=rasterized), autolim=False)
    if supp:
        ax.add_collection(PolyCollection(xy[supp], facecolors=rgba[supp], edgecolors="none",
                                         rasterized=rasterized), autolim=False)
    if len(rest):
        ec = rgba[rest].copy()
        ec[:, 3] = np.where(ec[:, 3] >= 1.0, 1.0, 0.0)
        ax.add_collection(PolyCollection(xy[rest], facecolors=rgba[rest], edgecolors=ec,
                                         linewidths=0.6, rasterized=rasterized,
                                         antialiaseds=antialiased), autolim=False)
    ax.set_xlim(-aspect, aspect)
    ax.set_ylim(-1, 1)
    ax.set_aspect("equal")
    ax.axis("off")
    return {"n_triangles": int(len(order_flat) + len(rest)), "robot_box": box}


def _is_support(c: np.ndarray) -> bool:
    from repro.viz.overlays import SUPPORT_COLOR

    return bool(np.allclose(c[:3], SUPPORT_COLOR) and c[3] < 1)


def _grid_segments(scene: Scene, cam: Camera) -> np.ndarray:
    """Projected floor grid lines within the floor square."""
    floor = [nd for nd in scene.nodes if nd.group == "floor"]
    if not floor:
        return np.zeros((0, 2, 2))
    V = np.array([v for nd in floor for s, _ in nd.shapes for v in s.triangles()[0]])
    lo, hi = V.min(0), V.max(0)
    z = float(lo[2]) + 1e-4
    segs = []
    for x in np.arange(np.ceil(lo[0] / GRID_STEP) * GRID_STEP, hi[0] + 1e-9, GRID_STEP):
        segs.append([[x, lo[1], z], [x, hi[1], z]])
    for y in np.arange(np.ceil(lo[1] / GRID_STEP) * GRID_STEP, hi[1] + 1e-9, GRID_STEP):
        segs.append([[lo[0], y, z], [hi[0], y, z]])
    S = np.array(segs)
    # clip each line to the part in front of the camera (sample it)
    out = []
    for a, b in S:
        s = np.linspace(0, 1, 24)[:, None]
        P = a + s * (b - a)
        xy, d = cam.project(P)
        m = d > 0.05
        for i in range(len(P) - 1):
            if m[i] and m[i + 1]:
                out.append([xy[i], xy[i + 1]])
    return np.array(out)


def render_frame(scene: Scene, k: int, cam: Camera, width: int = 480, height: int = 360,
                 groups=None, caption: str | None = None, cache: dict | None = None,
                 detail: int = 14) -> tuple[np.ndarray, dict]:
    """RGB image (height, width, 3) uint8 of frame k, and :func:`draw`'s facts."""
    dpi = 100
    fig = plt.figure(figsize=(width / dpi, height / dpi), dpi=dpi)
    ax = fig.add_axes([0, 0, 1, 1])
    facts = draw(ax, scene, k, cam, groups=groups, aspect=width / height, cache=cache,
                 detail=detail)
    if caption:
        ax.text(-width / height + 0.03, 0.96, caption, fontsize=7, va="top", ha="left",
                family="DejaVu Sans", color="0.1")
    fig.canvas.draw()
    img = np.asarray(fig.canvas.buffer_rgba())[..., :3].copy()
    plt.close(fig)
    return img, facts


def write_gif(scene: Scene, path: str | Path, cam: Camera | None = None, *,
              width: int = 480, height: int = 360, colors: int = 96, detail: int = 12,
              groups=None) -> dict:
    """Write the animated GIF of ``scene`` (one image per frame, real time, looping).

    With a shared adaptive palette of ``colors`` colours.

    Returns:
        ``frames``, ``bytes``, ``fps`` and the per-frame facts of :func:`draw`.
    """
    from PIL import Image

    if scene.n < 2:
        raise InputError("scene: a GIF needs at least two frames")
    cam = default_camera(scene, aspect=width / height) if cam is None else cam
    imgs, facts = [], []
    cache: dict = {}
    for k in range(scene.n):
        img, f = render_frame(scene, k, cam, width, height, groups=groups,
                              caption=f"{scene.title}\nt = {scene.t[k]:.2f} s", cache=cache,
                              detail=detail)
        imgs.append(img)
        facts.append(f)
    sample = np.concatenate([imgs[i] for i in np.linspace(0, len(imgs) - 1, 6).astype(int)])
    pal = Image.fromarray(sample).quantize(colors=colors, method=Image.Quantize.MEDIANCUT)
    frames = [Image.fromarray(im).quantize(palette=pal, dither=Image.Dither.NONE) for im in imgs]
    dt = np.diff(scene.t, append=scene.t[-1] + (scene.t[-1] - scene.t[-2]))
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    frames[0].save(path, save_all=True, append_images=frames[1:],
                   duration=[max(20, int(round(1000 * d))) for d in dt], loop=0,
                   optimize=False, disposal=1)
    return {"frames": len(frames), "bytes": path.stat().st_size, "facts": facts,
            "camera": cam, "size": (width, height)}


__all__ = ["Camera", "default_camera", "draw", "render_frame", "subdivide", "write_gif"]
