"""The live line of a solve and the logging of the package (issue 21 item 5)."""

from __future__ import annotations

import ast
import io
import logging
import math
from pathlib import Path

from repro.results.progress import SolveProgress

ROOT = Path(__file__).resolve().parents[2]


def test_live_line_shows_iteration_objective_infeasibility_elapsed():
    out = io.StringIO()
    live = SolveProgress("2d-flexing taylor", log_file="x/ipopt_01.log", enabled=True,
                         stream=out, min_interval=0.0)
    live.start()
    assert live.on_iteration(0, 12517.8, 1.5e-3, 2.0e-1, 0.25) is True
    live.on_iteration(1, 12000.0, float("nan"), None, 0.5)
    final = live.finish("Solve_Succeeded")
    text = out.getvalue()
    assert text.startswith("solving 2d-flexing taylor (IPOPT log: x/ipopt_01.log)\n")
    assert "\r2d-flexing taylor: iter    0  objective 12517.8  inf_pr 1.50e-03  " \
           "inf_du 2.00e-01      0.2 s" in text
    assert "inf_pr nan  inf_du -" in text                       # odd values never raise
    assert final.endswith("Solve_Succeeded") and text.endswith("Solve_Succeeded\n")
    assert live.iterations == 1


def test_live_line_is_silent_when_not_interactive_but_logged(caplog):
    out = io.StringIO()
    live = SolveProgress("case", enabled=False, stream=out, log_every=2)
    with caplog.at_level(logging.DEBUG, logger="repro.progress"):
        with live:
            for it in range(5):
                live.on_iteration(it, 1.0 / (it + 1), 1e-3, 1e-4)
    assert out.getvalue() == ""
    debug = [r.getMessage() for r in caplog.records if r.levelno == logging.DEBUG]
    assert [m.split("iter")[1].split()[0] for m in debug] == ["0", "2", "4"]
    info = [r.getMessage() for r in caplog.records if r.levelno == logging.INFO]
    assert info[0] == "solving case" and "iter    4" in info[-1]
    assert math.isfinite(live.last[-1])


def _prints_outside_main(path: Path) -> list[int]:
    tree = ast.parse(path.read_text())
    main_blocks = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.If) and "__main__" in ast.unparse(node.test):
            main_blocks.update(id(n) for n in ast.walk(node))
    return [n.lineno for n in ast.walk(tree)
            if isinstance(n, ast.Call) and isinstance(n.func, ast.Name) and n.func.id == "print"
            and id(n) not in main_blocks]


def test_library_code_logs_instead_of_printing():
    """``print`` only in the CLI face (repro/app/) and in ``__main__`` blocks."""
    found = {}
    for p in sorted((ROOT / "repro").rglob("*.py")):
        rel = p.relative_to(ROOT).as_posix()
        if rel.startswith("repro/app/"):
            continue
        lines = _prints_outside_main(p)
        if lines:
            found[rel] = lines
    assert not found, f"bare print() in library code: {found}"
