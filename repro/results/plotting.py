"""The one figure style of the suite: Agg backend, sizes, a colour per method, PNG + PDF.

Every figure of the studies goes through this module:

* :data:`WIDTH` / :func:`figsize` — figure sizes [inch] for one panel, a row of
  panels or a grid, so that fonts come out the same size in every figure;
* :data:`METHOD_COLORS` / :func:`method_color` — one colour per constraint
  method, force model or tool, fixed across all figures (the grid baseline is
  grey in every figure, the paper's Taylor rows blue, ...); :func:`method_legend`
  draws the legend of the methods inside an axes;
* :func:`savefig` — a PNG at :data:`DPI` (200) and a vector PDF beside it, both
  with deterministic metadata (no creation date or software version), so that
  regenerating an unchanged figure gives identical files.

Legends go inside the axes that need them (``loc="best"``, framed), never in a
title: titles name what is plotted, legends explain colours.
"""

from __future__ import annotations

import logging
from collections.abc import Iterable
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
from matplotlib.patches import Patch  # noqa: E402

log = logging.getLogger(__name__)

#: Resolution of the PNG files [dots per inch].
DPI = 200

#: Width of a full-width figure [inch]; heights follow from :func:`figsize`.
WIDTH = 7.0

#: Vector format written beside each PNG.
VECTOR_FORMAT = "pdf"

plt.rcParams.update({
    "figure.dpi": 100,
    "savefig.dpi": DPI,
    "axes.grid": True,
    "grid.alpha": 0.3,
    "font.size": 8,
    "axes.titlesize": 8.5,
    "axes.labelsize": 8,
    "xtick.labelsize": 7,
    "ytick.labelsize": 7,
    "legend.fontsize": 7,
    "legend.framealpha": 0.85,
    "legend.loc": "best",
    "lines.linewidth": 1.2,
    "figure.constrained_layout.use": False,
    "svg.hashsalt": "repro",       # deterministic SVG ids
    "pdf.fonttype": 42,            # TrueType in PDFs (editable text)
})

#: One colour per method / force model / tool, the same in every figure.
METHOD_COLORS: dict[str, str] = {
    # continuous-constraint methods (paper: taylor; baseline: grid)
    "grid": "#7f7f7f",
    "taylor": "#1f77b4",
    "chebyshev": "#2ca02c",
    "taylor_model": "#d62728",
    "hull": "#9467bd",
    # contact-force models
    "closed_form": "#1f77b4",
    "qp": "#2ca02c",
    "qp_forces": "#ff7f0e",
    "socp": "#9467bd",
    # peers
    "drake": "#8c564b",
    "repro": "#1f77b4",
}

#: Colour of a limit line and of a failed case.
LIMIT_COLOR = "#d62728"
FAILED_COLOR = "#bbbbbb"

_EXTRA = ["#17becf", "#bcbd22", "#e377c2", "#8c564b", "#ff7f0e", "#9467bd"]


def method_color(method: str) -> str:
    """The fixed colour of ``method`` (a key of :data:`METHOD_COLORS`, or a stable extra one).

    Names are matched on their method part: ``"taylor order 4"`` and
    ``"taylor_model"`` get their own colours, ``"grid-13"`` the grid's.
    """
    key = str(method).strip().lower().replace("-", "_").replace(" ", "_")
    if key in METHOD_COLORS:
        return METHOD_COLORS[key]
    for name in sorted(METHOD_COLORS, key=len, reverse=True):
        if key.startswith(name):
            return METHOD_COLORS[name]
    return _EXTRA[sum(map(ord, key)) % len(_EXTRA)]


def method_legend(ax, methods: Iterable[str], loc: str = "best", **kw):
    """A legend of coloured patches, one per method, inside ``ax``."""
    handles = [Patch(color=method_color(m), label=str(m)) for m in dict.fromkeys(methods)]
    return ax.legend(handles=handles, loc=loc, **kw)


def figsize(rows: int = 1, cols: int = 1, width: float = WIDTH, aspect: float = 0.62,
            max_height: float = 9.0) -> tuple[float, float]:
    """Figure size [inch] of a ``rows`` × ``cols`` grid of panels ``width`` wide in all.

    Each panel is ``aspect`` as high as it is wide; the height is capped at ``max_height``.
    """
    h = min(max_height, rows * (width / cols) * aspect + 0.4)
    return (width, h)


def savefig(fig, path: Path, vector: bool = True) -> Path:
    """Save ``fig`` as PNG (:data:`DPI`) at ``path`` and as PDF beside it; close it.

    Args:
        fig: the figure.
        path: the PNG path (``.png``; another suffix is replaced).
        vector: also write ``path`` with the :data:`VECTOR_FORMAT` suffix.

    Returns:
        The PNG path.
    """
    path = Path(path).with_suffix(".png")
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=DPI, bbox_inches="tight", metadata={"Software": None})
    if vector:
        fig.savefig(path.with_suffix("." + VECTOR_FORMAT), bbox_inches="tight",
                    metadata={"Creator": None, "Producer": None, "CreationDate": None})
    plt.close(fig)
    log.debug("wrote figure %s%s", path, f" (+ .{VECTOR_FORMAT})" if vector else "")
    return path
