"""The README's "Use the components" snippets run as they are, and print what they say.

Every ```python block of that section is executed in a fresh namespace in a temporary
working directory; the block that solves an NLP (``run_scenario``) is slow.  After each
block, the numbers it computed are checked against what its text claims (against
dense sampling, the weight, the certificate's verdicts, the solver's status), so a
snippet that runs but shows something else fails too.
"""

from __future__ import annotations

import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
SECTION = "## Use the components"


def _blocks() -> list[str]:
    text = (ROOT / "README.md").read_text(encoding="utf-8")
    assert SECTION in text, f"README.md lacks the section {SECTION!r}"
    body = text.split(SECTION, 1)[1]
    body = re.split(r"^## ", body, maxsplit=1, flags=re.M)[0]
    return re.findall(r"^```python\n(.*?)^```", body, flags=re.S | re.M)


BLOCKS = _blocks()


def _id(code: str) -> str:
    for key in ("run_scenario", "certify(", "closed_form", "TaylorModel"):
        if key in code:
            return key.strip("(")
    return "block"


def test_the_section_has_the_four_snippets():
    assert [_id(b) for b in BLOCKS] == ["TaylorModel", "closed_form", "certify",
                                        "run_scenario"]


def _check(name: str, ns: dict) -> None:
    if name == "TaylorModel":  # the last evaluator of the loop: the rigorous one
        assert ns["ev"].name == "taylor_model" and ns["hi"].max() >= ns["true_max"]
    elif name == "closed_form":
        from repro.units import GRAVITY

        assert ns["F"].shape == (4, 3)
        assert abs(ns["F"][:, 2].sum() - 50.0 * GRAVITY) < 1e-9
    elif name == "certify":
        from repro.bounds import certificate_summary

        assert certificate_summary(ns["ok"])["status"] == "proved"
        assert certificate_summary(ns["bad"])["status"] == "violated"
        assert ns["bad"]["worst_value"].max() > ns["peak"] - 1e-3
    elif name == "run_scenario":
        assert ns["res"].success, ns["res"].solution.status
        assert Path(ns["res"].trajectory_path).is_file()


PARAMS = [pytest.param(b, id=_id(b), marks=[pytest.mark.slow] if "run_scenario" in b else [])
          for b in BLOCKS]


@pytest.mark.parametrize("code", PARAMS)
def test_snippet_runs(code, tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    ns: dict = {"__name__": "__readme__"}
    exec(compile(code, "README.md[Use the components]", "exec"), ns)  # noqa: S102
    out = capsys.readouterr().out
    assert out.strip(), "a snippet prints what it shows"
    _check(_id(code), ns)
