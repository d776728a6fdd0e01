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


def short_number(v: float, digits: int = 2) -> str:
    """``v`` with ``digits`` significant digits, without an exponent between 1e-3 and 1e5."""
    if v == 0:
        return "0"
    a = abs(v)
    if a >= 10 ** digits and a < 1e5:
        return f"{v:.0f}"
    if 1e-3 <= a < 1e5:
        return f"{v:.{digits}g}"
    return f"{v:.{max(digits - 1, 0)}e}"


def value_barh(ax, y, values, colors, fmt: str = "auto", failed=None, height: float = 0.6,
               offset: float = 0.0, label: str | None = None, log: bool = False,
               linthresh: float = 1e-3):
    """Horizontal bars with each value written beside its bar; the axis keeps room for them.

    A zero reads "0" (on a linear axis, or a ``symlog`` one with ``log=True``, whose
    linear range below ``linthresh`` shows zero), so a panel whose values are all zero is
    still readable; the x range reaches past the largest bar (no bar is cut).  ``failed``
    (booleans) hatches the bars of failed cases.  ``fmt="auto"``: :func:`short_number`.

    Returns:
        The bar container.
    """
    import numpy as np

    vals = np.nan_to_num(np.asarray(values, dtype=float), nan=0.0)
    y = np.asarray(y, dtype=float) + offset
    hatch = None if failed is None else ["//" if f else None for f in failed]
    bars = ax.barh(y, vals, height=height, color=colors, label=label, hatch=hatch)
    top = max(float(np.max(vals)) if vals.size else 0.0, 0.0)
    if log:
        ax.set_xscale("symlog", linthresh=linthresh)
        right = max(top, linthresh) * 30.0
        e0, e1 = int(np.floor(np.log10(linthresh))), int(np.ceil(np.log10(right)))
        step = max(1, (e1 - e0 + 3) // 4)                # at most ~4 decade ticks
        ax.set_xticks([0.0] + [10.0 ** e for e in range(e0, e1 + 1, step)])
    else:
        right = 1.3 * top if top > 0 else 1.0
    right = max(right, getattr(ax, "_value_barh_right", 0.0))   # grouped calls share the axis
    ax._value_barh_right = right
    ax.set_xlim(0, right)
    for yi, v in zip(y, vals, strict=True):
        x = v * 1.15 if log else v + 0.02 * right
        txt = short_number(v) if fmt == "auto" else ("0" if v == 0 else format(v, fmt))
        ax.text(max(x, 0.0), yi, txt, va="center", fontsize=6.5)
    return bars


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
