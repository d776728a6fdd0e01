"""Fingerprints of what a result was computed from: code, scenario files, data tables.

Every ``run.json`` records three fingerprints (:func:`fingerprints`), each a
SHA-256 over the files it covers plus the per-file hashes, so that a result
can be compared with the tree later (:func:`stale`) and the staleness message
can name the files that changed:

``code``
    the ``repro/`` sources the experiment can execute: the *static import
    closure* of its study module (:func:`import_closure`), i.e. every module
    named by an ``import`` statement — at module level or inside a function —
    followed transitively, plus the package ``__init__`` files on the way, the
    runner (:mod:`repro.studies`, :mod:`repro.app.cli`) and the thin script
    ``experiments/<slug>.py``.  Why not ``sys.modules`` after the run: the
    suite imports lazily inside functions (so what is loaded depends on the
    branch taken) and the sweeps and checks run cases in worker processes
    whose imports the parent never sees; a record made from ``sys.modules``
    could miss code that ran and call a result fresh when it is not.  Why not
    all of ``repro/``: then every edit anywhere (a new figure style, the Drake
    peer) would mark every committed result stale, and "regenerate what a change
    alters" would mean regenerating everything.  The closure over-approximates
    what ran (an import in an untaken branch counts), never under-approximates
    it, except for imports by computed names (``importlib.import_module``): the
    two registries that do that (:mod:`repro.studies`, :mod:`repro.app.commands`)
    dispatch to modules that are roots of the closure themselves.
    ``tests/results/test_fingerprint.py`` checks the closure contains every
    ``repro`` module a quick run actually loads.
``scenarios``
    the shipped scenario files ``experiments/scenarios/*.toml`` when the code
    closure includes the scenario loader (:mod:`repro.motion.scenario`), else
    nothing.  All shipped scenarios, not only the ones the experiment names:
    studies find them by name at run time (:func:`repro.motion.scenario.shipped`),
    which no static analysis sees.
``data``
    the data tables of the robot models, every file of ``repro/models/data/``
    but its documentation (``*.md``) when the closure includes :mod:`repro.models`.

Installed third-party packages are recorded separately (every distribution's
version and the lock file's hash: :mod:`repro.results.runinfo`).

Hashes are of file contents (not git objects), so a fingerprint can be computed
from a tarball as well as from a clone; line endings are not normalised.
"""

from __future__ import annotations

import ast
import hashlib
import json
from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

#: The repository root (the folder holding ``repro/``).
ROOT = Path(__file__).resolve().parents[2]

#: Modules every experiment run goes through (the runner), besides its study module.
RUNNER = ("repro.studies", "repro.app.cli", "repro.app.commands.run", "repro.results.runinfo")

#: Kinds of fingerprint, in the order they are recorded.
KINDS = ("code", "scenarios", "data")


def _module_file(module: str, root: Path) -> Path | None:
    """The source file of ``module`` under ``root`` (package ``__init__`` or module file)."""
    parts = module.split(".")
    base = root.joinpath(*parts)
    for cand in (base / "__init__.py", base.with_suffix(".py")):
        if cand.is_file():
            return cand
    return None


def _imports(path: Path, module: str, is_package: bool) -> set[str]:
    """Every ``repro`` module named by an import statement of ``path`` (any depth)."""
    tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
    package = module if is_package else module.rpartition(".")[0]
    out: set[str] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            out.update(a.name for a in node.names)
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")
                base = base[: len(base) - (node.level - 1)] if node.level > 1 else base
                prefix = ".".join(base + ([node.module] if node.module else []))
            else:
                prefix = node.module or ""
            out.add(prefix)
            # ``from repro.models import hrp2`` imports the submodule repro.models.hrp2
            out.update(f"{prefix}.{a.name}" for a in node.names if a.name != "*")
    return {m for m in out if m == "repro" or m.startswith("repro.")}


def import_closure(roots: Iterable[str], root: Path = ROOT) -> list[str]:
    """Modules reachable from ``roots`` by import statements, with their parent packages.

    Args:
        roots: dotted module names (``repro.studies.flexing``).
        root: the repository root.

    Returns:
        The sorted dotted names of every ``repro`` module of the closure whose
        source exists under ``root`` (names that are attributes, e.g. the
        function in ``from repro.x import f``, are dropped).
    """
    seen: set[str] = set()
    todo = list(roots)
    while todo:
        mod = todo.pop()
        if mod in seen:
            continue
        path = _module_file(mod, root)
        if path is None:
            continue
        seen.add(mod)
        parts = mod.split(".")
        todo.extend(".".join(parts[:i]) for i in range(1, len(parts)))   # parent packages
        todo.extend(_imports(path, mod, path.name == "__init__.py") - seen)
    return sorted(seen)


def _sha(data: bytes) -> str:
    return hashlib.sha256(data).hexdigest()


def file_hashes(paths: Iterable[Path], root: Path = ROOT) -> dict[str, str]:
    """``{path relative to root (posix): sha256 of its bytes}``, sorted by path."""
    out = {}
    for p in paths:
        p = Path(p)
        out[p.resolve().relative_to(root.resolve()).as_posix()] = _sha(p.read_bytes())
    return dict(sorted(out.items()))


def combine(files: dict[str, str]) -> str:
    """One hash of a ``{path: sha256}`` mapping (order-independent)."""
    return _sha(json.dumps(dict(sorted(files.items())), separators=(",", ":")).encode())


@dataclass(frozen=True)
class Fingerprint:
    """One fingerprint: the combined hash and the per-file hashes it covers."""

    kind: str
    files: dict[str, str]

    @property
    def sha256(self) -> str:
        """The combined hash of the covered files."""
        return combine(self.files)

    def to_dict(self) -> dict[str, Any]:
        """The fingerprint as JSON-ready data (combined hash and per-file hashes)."""
        return {"sha256": self.sha256, "files": dict(self.files)}


def fingerprints(module: str, script: Path | None = None, root: Path = ROOT
                 ) -> dict[str, Fingerprint]:
    """The three fingerprints (:data:`KINDS`) of the experiment of study module ``module``.

    Args:
        module: the study module (``repro.studies.flexing``).
        script: the experiment's script (``experiments/flexing.py``), hashed with the
            code when it exists.
        root: the repository root.
    """
    mods = import_closure([module, *RUNNER], root)
    code = [_module_file(m, root) for m in mods]
    if script is not None and Path(script).is_file():
        code.append(Path(script))
    out = {"code": Fingerprint("code", file_hashes([p for p in code if p], root))}
    scen = sorted((root / "experiments" / "scenarios").glob("*.toml")) \
        if "repro.motion.scenario" in mods else []
    out["scenarios"] = Fingerprint("scenarios", file_hashes(scen, root))
    data = sorted(p for p in (root / "repro" / "models" / "data").glob("*")
                  if p.is_file() and p.suffix != ".md") if "repro.models" in mods else []
    out["data"] = Fingerprint("data", file_hashes(data, root))
    return out


def record(module: str, script: Path | None = None, root: Path = ROOT) -> dict[str, Any]:
    """The ``fingerprints`` entry of ``run.json``: ``{kind: {sha256, files}}`` plus the module."""
    fps = fingerprints(module, script, root)
    return {"module": module,
            "script": (Path(script).resolve().relative_to(root.resolve()).as_posix()
                       if script is not None and Path(script).is_file() else None),
            **{k: fp.to_dict() for k, fp in fps.items()}}


def stale(recorded: dict[str, Any] | None, root: Path = ROOT) -> list[str]:
    """Why a result with fingerprint record ``recorded`` no longer matches the tree at ``root``.

    Recomputes the fingerprints of the recorded study module against ``root``
    and lists, per kind, the files added, removed or changed.

    Returns:
        An empty list when the result matches the tree; else one line per
        difference, e.g. ``"code: changed repro/motion/nlp.py"``; a record
        without fingerprints gives one line saying so.
    """
    if not recorded or "module" not in recorded:
        return ["no fingerprint recorded (result written before fingerprints existed)"]
    script = root / recorded["script"] if recorded.get("script") else None
    try:
        now = fingerprints(recorded["module"], script, root)
    except (OSError, SyntaxError) as exc:
        return [f"cannot fingerprint the tree: {type(exc).__name__}: {exc}"]
    out = []
    for kind in KINDS:
        old = (recorded.get(kind) or {}).get("files")
        if old is None:
            out.append(f"{kind}: not recorded")
            continue
        new = now[kind].files
        if combine(old) == combine(new):
            continue
        changed = sorted(k for k in set(old) & set(new) if old[k] != new[k])
        added = sorted(set(new) - set(old))
        removed = sorted(set(old) - set(new))
        parts = ([f"changed {', '.join(changed)}"] if changed else []) + \
            ([f"added {', '.join(added)}"] if added else []) + \
            ([f"removed {', '.join(removed)}"] if removed else [])
        out.append(f"{kind}: " + "; ".join(parts))
    return out


def run_records(root: Path = ROOT, slug: str | None = None) -> list[Path]:
    """The committed run records under ``<root>/paper_results`` (``run.json``, ``*.run.json``).

    Quick-run folders (``*_quick``) are skipped; ``slug`` limits the search to one folder.
    """
    pr = Path(root) / "paper_results"
    dirs = [pr / slug] if slug else sorted(p for p in pr.glob("*") if p.is_dir())
    out = []
    for d in dirs:
        if d.name.endswith("_quick") or not d.is_dir():
            continue
        out += sorted(d.glob("run.json")) + sorted(d.glob("*.run.json"))
    return out


def stale_results(root: Path = ROOT, slug: str | None = None) -> dict[str, list[str]]:
    """``{run record path relative to root: why it is stale}`` for every stale committed result.

    A result is stale when one of its fingerprints differs from the tree at ``root``
    (:func:`stale`), or when it records none; a record that is not valid JSON is
    stale too.  Fresh results are not listed.
    """
    out = {}
    for p in run_records(root, slug):
        rel = p.relative_to(root).as_posix()
        try:
            rec = json.loads(p.read_text())
        except (OSError, json.JSONDecodeError) as exc:
            out[rel] = [f"unreadable: {exc}"]
            continue
        why = stale(rec.get("fingerprints"), Path(root))
        if why:
            out[rel] = why
    return out
