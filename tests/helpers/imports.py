"""The import graph of the ``repro`` package: cycles and layer order (not a test module).

``python -m tests.helpers.imports`` prints every import cycle among ``repro``
modules (module-level and function-level imports alike) and every import of a
higher layer by a lower one.  ``tests/test_layers.py`` asserts both for the
bottom layers.
"""

from __future__ import annotations

import ast
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]

#: The layers, bottom first (CONTRIBUTING.md): a module may import its own layer and those
#: before it.  Prefixes of module names; a module belongs to the last layer that matches.
LAYERS: tuple[tuple[str, ...], ...] = (
    ("repro.errors", "repro.units"),
    ("repro.scalars",),
    ("repro.curves",),
    ("repro.bounds",),
    ("repro.models",),
    ("repro.dynamics",),
    ("repro.contact",),
    ("repro.postures",),
    ("repro.trajectory",),
    ("repro.verification",),   # verifies a trajectory file; motion.pipeline verifies solutions
    ("repro.motion",),
    ("repro.peers",),
    ("repro.results",),
    ("repro.replay",),
    ("repro.viz",),
    ("repro.studies",),
    ("repro.app",),
)


@dataclass(frozen=True)
class Edge:
    """``source`` imports ``target`` at ``line``; ``local`` if inside a function."""

    source: str
    target: str
    line: int
    local: bool


def modules(root: Path = ROOT) -> dict[str, Path]:
    """Every module of the ``repro`` package: dotted name -> file."""
    out = {}
    for p in sorted((root / "repro").rglob("*.py")):
        parts = p.relative_to(root).with_suffix("").parts
        name = ".".join(parts[:-1] if parts[-1] == "__init__" else parts)
        out[name] = p
    return out


def _resolve(name: str, known: dict[str, Path]) -> str | None:
    parts = name.split(".")
    while parts:
        if ".".join(parts) in known:
            return ".".join(parts)
        parts.pop()
    return None


def edges(root: Path = ROOT) -> list[Edge]:
    """Every import of a ``repro`` module by another (``TYPE_CHECKING`` blocks excluded)."""
    known = modules(root)
    out = []
    for name, path in known.items():
        pkg = name if path.name == "__init__.py" else name.rpartition(".")[0]
        for node, local in _imports(ast.parse(path.read_text()), False):
            if isinstance(node, ast.Import):
                targets = [a.name for a in node.names]
            else:
                base = node.module or ""
                if node.level:
                    up = pkg.split(".")[: len(pkg.split(".")) - node.level + 1]
                    base = ".".join(up + ([base] if base else []))
                targets = [f"{base}.{a.name}" if f"{base}.{a.name}" in known else base
                           for a in node.names]
            for t in targets:
                r = _resolve(t, known) if t.startswith("repro") else None
                if r is not None and r != name:
                    out.append(Edge(name, r, node.lineno, local))
    return list(dict.fromkeys(out))


def _imports(tree: ast.AST, local: bool) -> Iterator[tuple[ast.Import | ast.ImportFrom, bool]]:
    for node in ast.iter_child_nodes(tree):
        if isinstance(node, ast.If) and "TYPE_CHECKING" in ast.unparse(node.test):
            continue
        if isinstance(node, (ast.Import, ast.ImportFrom)):
            yield node, local
        inner = local or isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef, ast.Lambda))
        yield from _imports(node, inner)


def cycles(graph: list[Edge]) -> list[list[str]]:
    """The strongly connected components with more than one module (Tarjan), sorted."""
    adj: dict[str, set[str]] = {}
    for e in graph:
        adj.setdefault(e.source, set()).add(e.target)
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on: set[str] = set()
    out: list[list[str]] = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        on.add(v)
        for w in sorted(adj.get(v, ())):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                out.append(sorted(comp))

    for v in sorted(adj):
        if v not in index:
            visit(v)
    return sorted(out)


def package(module: str) -> str:
    """The top-level package of ``module`` (``repro.bounds.registry`` -> ``repro.bounds``)."""
    return ".".join(module.split(".")[:2])


def package_edges(graph: list[Edge]) -> list[Edge]:
    """The edges between different top-level packages (for package-level cycles)."""
    return [Edge(package(e.source), package(e.target), e.line, e.local) for e in graph
            if package(e.source) != package(e.target)]


def layer(module: str) -> int:
    """Index of the layer of ``module`` in :data:`LAYERS` (-1: none)."""
    found = -1
    for i, prefixes in enumerate(LAYERS):
        if any(module == p or module.startswith(p + ".") for p in prefixes):
            found = i
    return found


def upward(graph: list[Edge]) -> list[Edge]:
    """Imports of a higher layer by a lower one."""
    return [e for e in graph if layer(e.target) > layer(e.source) >= 0]


def main() -> None:
    """Print the cycles, the upward imports and the count of function-level imports."""
    g = edges()
    cyc = cycles(g)
    print(f"{len(cyc)} import cycle(s) among repro modules:")
    for c in cyc:
        print("  " + " <-> ".join(c))
        for e in g:
            if e.source in c and e.target in c:
                print(f"      {e.source}:{e.line} -> {e.target}"
                      f"{' (function-level)' if e.local else ''}")
    pc = cycles(package_edges(g))
    print(f"{len(pc)} cycle(s) among the top-level packages:")
    for c in pc:
        print("  " + " <-> ".join(c))
    up = upward(g)
    print(f"{len(up)} import(s) of a higher layer by a lower one:")
    for e in up:
        print(f"  {e.source}:{e.line} -> {e.target}{' (function-level)' if e.local else ''}")
    local = [e for e in g if e.local]
    print(f"{len({(e.source, e.line) for e in local})} function-level import statements of "
          f"repro modules")


if __name__ == "__main__":
    main()
