"""Fig. 1 from the 3D scene: PNG at 200 dpi and PDF, one robot per snapshot."""

from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from repro import trajectory
from repro.studies import _flexing_figure as F

HRP2 = Path(__file__).resolve().parents[2] / "paper_results/flexing/hrp2_taylor/trajectory.json"


@pytest.mark.slow
def test_fig1_png_and_pdf(tmp_path):
    tr = trajectory.load(HRP2)
    out = F.fig1(tr, tmp_path / "fig1.png", label="test", n=3)
    assert np.allclose(out["times"], [0.0, tr.duration / 2, tr.duration])
    im = Image.open(tmp_path / "fig1.png")
    assert im.info["dpi"][0] == pytest.approx(F.DPI, abs=1)
    pdf = (tmp_path / "fig1.pdf").read_bytes()
    assert pdf.startswith(b"%PDF") and len(pdf) > 50_000
    boxes = out["robot_boxes"]
    assert all(b is not None and np.all(b[1] > b[0]) for b in boxes)
    # the robot moves: its projected box at mid-motion differs from the start
    assert not np.allclose(boxes[0], boxes[1], atol=1e-3)
