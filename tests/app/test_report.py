"""paper_results/REPORT.md generator (repro.app.report): built from the committed results,
every claim mentioned, every embedded figure present, verdicts driven by the numbers."""

from __future__ import annotations

import re
import shutil
from pathlib import Path

import pandas as pd

from repro.app import report

ROOT = Path(__file__).resolve().parents[2]


def test_report_builds_from_committed_results_and_mentions_every_claim():
    text, summ = report.build(ROOT)
    for c in report.CLAIMS:
        assert f"### {c.key} ({c.where})" in text
        assert summ["verdicts"][c.key] in report.VERDICTS
    for key in ("Eqs. 9–15", "Eq. 6", "Eqs. 3–5", "§3, Fig. 1", "§1 ¶1"):
        assert key in text
    assert "never edit by hand" in text
    for part in ("package versions", "CPU of the runs", "at commit", "## Errata",
                 "## Extensions", "## Provenance"):
        assert part in text
    # the errata table keeps printed and corrected side by side
    assert "| # | Where | Printed | Corrected |" in text


def test_every_embedded_figure_exists():
    text, summ = report.build(ROOT)
    paths = re.findall(r"!\[[^\]]*\]\(([^)]+)\)", text)
    assert paths, "the report embeds no figure"
    for rel in paths:
        assert (ROOT / "paper_results" / rel).resolve().exists(), rel
        assert not rel.startswith("/")


def test_numbers_come_from_the_csv():
    text, _ = report.build(ROOT)
    df = pd.read_csv(ROOT / "paper_results" / "bspline_hull" / "results.csv")
    v5 = df[df.variant == "sampled-5"].max_pos_violation_rad.iloc[0]
    assert f"N = 5: {report.g(v5)} rad" in text


def _copy(root: Path, slugs: list[str]) -> None:
    (root / "paper_results").mkdir(parents=True)
    for s in slugs:
        shutil.copytree(ROOT / "paper_results" / s, root / "paper_results" / s)
    shutil.copytree(ROOT / "figures", root / "figures")


def test_missing_results_say_not_yet_run(tmp_path):
    _copy(tmp_path, ["bspline_hull"])
    text, summ = report.build(tmp_path)
    assert summ["verdicts"]["C1"] == "reproduced"
    for key in ("C5", "C8", "C9", "C11"):
        assert summ["verdicts"][key] == "not yet run"
        assert key in summ["missing"]
    assert "Not yet run: paper_results/taylor_vs_grid/run.json does not exist yet" in text


def test_verdict_follows_the_numbers(tmp_path):
    _copy(tmp_path, ["bspline_hull"])
    f = tmp_path / "paper_results" / "bspline_hull" / "results.csv"
    df = pd.read_csv(f)
    df.loc[df.variant == "hull", "max_pos_violation_rad"] = 0.05
    df.to_csv(f, index=False)
    _, summ = report.build(tmp_path)
    assert summ["verdicts"]["C1"] == "not reproduced"
    assert summ["verdicts"]["C2"] == "reproduced"


def test_write_puts_the_report_under_paper_results(tmp_path):
    _copy(tmp_path, ["bspline_hull", "contact_forces"])
    p = report.write(tmp_path)
    assert p == tmp_path / "paper_results" / "REPORT.md"
    assert "Ω λ = +D2" in p.read_text()
