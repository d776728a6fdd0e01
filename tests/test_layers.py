"""The layer order of the package (CONTRIBUTING.md) holds for the bottom layers.

The import graph is read from the sources (``tests/helpers/imports.py``, module-
and function-level imports alike), so a lazy import cannot hide a cycle.
"""

from __future__ import annotations

import pytest

from tests.helpers import imports

BOTTOM = ("repro.errors", "repro.units", "repro.scalars", "repro.curves", "repro.bounds")


def _bottom(module: str) -> bool:
    return any(module == b or module.startswith(b + ".") for b in BOTTOM)


@pytest.fixture(scope="module")
def graph() -> list[imports.Edge]:
    return imports.edges()


def test_the_graph_sees_module_and_function_level_imports(graph):
    g = graph
    assert imports.Edge("repro.bounds.evaluators", "repro.bounds.arguments",
                        next(e.line for e in g if e.source == "repro.bounds.evaluators"
                             and e.target == "repro.bounds.arguments"), False) in g
    assert any(e.local for e in g)  # the upper layers still have lazy imports
    # a cycle made of a module-level and a function-level import is found
    demo = [imports.Edge("a", "b", 1, False), imports.Edge("b", "c", 1, True),
            imports.Edge("c", "a", 9, True), imports.Edge("c", "d", 2, False)]
    assert imports.cycles(demo) == [["a", "b", "c"]]


def test_no_import_cycle_touches_the_bottom_layers(graph):
    bad = [c for c in imports.cycles(graph) if any(_bottom(m) for m in c)]
    assert bad == []


def test_bottom_layers_import_only_their_own_layer_and_those_below(graph):
    g = graph
    up = [e for e in imports.upward(g) if _bottom(e.source)]
    assert up == []
    assert all(_bottom(e.target) for e in g if _bottom(e.source))


def test_bottom_layers_import_repro_modules_at_module_level_only(graph):
    assert [e for e in graph if _bottom(e.source) and e.local] == []


def test_every_module_has_a_layer():
    assert [m for m in imports.modules() if m != "repro" and imports.layer(m) < 0] == []
