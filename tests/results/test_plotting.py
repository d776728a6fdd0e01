"""The shared figure style: PNG at 200 dpi + PDF beside it, deterministic, fixed colours."""

from __future__ import annotations

from PIL import Image

from repro.results import plotting
from repro.results.plotting import method_color, plt, savefig


def _fig():
    fig, ax = plt.subplots(figsize=(2.0, 1.5))
    ax.plot([0, 1], [0, 1], color=method_color("taylor"))
    return fig


def test_savefig_writes_png_at_200_dpi_and_a_pdf(tmp_path):
    p = savefig(_fig(), tmp_path / "f.png")
    assert p.exists() and p.with_suffix(".pdf").exists()
    assert p.with_suffix(".pdf").read_bytes()[:5] == b"%PDF-"
    with Image.open(p) as im:
        dpi = im.info.get("dpi")
        assert dpi is not None and round(dpi[0]) == plotting.DPI == 200
    # deterministic: the same figure twice gives the same bytes
    q = savefig(_fig(), tmp_path / "g.png")
    assert p.read_bytes() == q.read_bytes()
    assert p.with_suffix(".pdf").read_bytes() == q.with_suffix(".pdf").read_bytes()


def test_method_colours_are_fixed_and_distinct():
    core = ["grid", "taylor", "chebyshev", "taylor_model"]
    assert len({method_color(m) for m in core}) == 4
    assert method_color("grid-13") == method_color("grid") == plotting.METHOD_COLORS["grid"]
    assert method_color("Taylor order 4") == method_color("taylor")
    assert method_color("taylor_model") != method_color("taylor")
    assert method_color("something new") == method_color("something new")
