"""Provenance of every experiment run: ``run.json`` next to the results.

The record holds the configuration, the seed, the version of *every* installed
distribution (``importlib.metadata``), the hash of the lock file
(``requirements.lock``) and whether the environment matches it, the thread
counts of the numerical runtimes (:mod:`repro.results.threads`), the
fingerprints of the code, scenario files and data tables the experiment ran
with (:mod:`repro.results.fingerprint`), the CPU, the date and the git commit,
so that any table can be traced back to how it was made and compared with the
tree (``make check`` reports a result whose fingerprints differ as stale).

Paths inside the repository are recorded relative to its root, so a record does
not name the folder the clone happened to live in.
"""

from __future__ import annotations

import datetime as _dt
import json
import os
import platform
import subprocess
import time
from importlib import metadata
from pathlib import Path
from typing import Any

import numpy as np

from repro.results.fingerprint import ROOT

#: The lock file (``make lock``): ``pip freeze`` of the environment of the committed results.
LOCK_FILE = ROOT / "requirements.lock"

#: The packages named in short human-readable headers (REPORT.md, bench-contact); run.json
#: records every installed distribution (:func:`all_package_versions`).
PACKAGES = (
    "repro", "numpy", "scipy", "pin", "proxsuite", "osqp", "qpsolvers", "cvxpy", "casadi",
    "clarabel", "daqp", "quadprog", "matplotlib", "pandas", "example-robot-data", "mujoco",
)


def package_versions(names: tuple[str, ...] = PACKAGES) -> dict[str, str]:
    """Installed version of each package, ``"not installed"`` when absent."""
    out = {}
    for name in names:
        try:
            out[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            out[name] = "not installed"
    return out


def _canonical(name: str) -> str:
    return name.lower().replace("_", "-").replace(".", "-")


def all_package_versions() -> dict[str, str]:
    """Version of every installed distribution, by canonical name (sorted)."""
    out = {}
    for dist in metadata.distributions():
        name = dist.metadata["Name"]
        if name:
            out[_canonical(name)] = dist.version
    return dict(sorted(out.items()))


def read_lock(path: Path = LOCK_FILE) -> dict[str, str]:
    """``{canonical name: version}`` pinned by a pip-freeze style lock file (``name==version``)."""
    pins = {}
    for line in Path(path).read_text().splitlines():
        line = line.split("#", 1)[0].strip()
        if "==" in line and not line.startswith("-"):
            name, ver = line.split("==", 1)
            pins[_canonical(name.split("[", 1)[0].strip())] = ver.split(";", 1)[0].strip()
    return pins


def lock_info(path: Path = LOCK_FILE, installed: dict[str, str] | None = None
              ) -> dict[str, Any]:
    """The lock file's hash and how the installed environment differs from it.

    Returns:
        ``{"file", "sha256", "matches", "differences"}``: ``differences`` lists
        ``name: locked X, installed Y`` (``not installed`` when absent) for every
        pinned package whose installed version differs; packages installed but not
        locked are not differences (e.g. the optional Drake group).  Without a lock
        file: ``{"file": None, ...}`` and ``matches`` None.
    """
    path = Path(path)
    if not path.exists():
        return {"file": None, "sha256": None, "matches": None, "differences": []}
    import hashlib

    installed = all_package_versions() if installed is None else installed
    pins = read_lock(path)
    diff = [f"{n}: locked {v}, installed {installed.get(n, 'not installed')}"
            for n, v in sorted(pins.items()) if installed.get(n) != v]
    return {"file": portable(path), "sha256": hashlib.sha256(path.read_bytes()).hexdigest(),
            "matches": not diff, "differences": diff}


def portable(x: str | Path) -> str:
    """``x`` relative to the repository root when it is a path inside it, else unchanged."""
    s = str(x)
    if not os.path.isabs(s):
        return s
    try:
        return Path(s).resolve().relative_to(ROOT.resolve()).as_posix()
    except ValueError:
        return s


def cpu_name() -> str:
    """Model name of the CPU (from ``/proc/cpuinfo`` on Linux)."""
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


def git_commit(path: Path | None = None) -> str:
    """Commit of the working tree, ``-dirty`` appended when tracked *code* has changes.

    Generated outputs (``paper_results/``, ``figures/``) do not count: a
    ``make all`` rewrites them one experiment after the other, and the later
    runs must still record the clean commit of the code they ran.
    """
    cwd = Path(path or Path(__file__).resolve().parent)
    try:
        sha = subprocess.run(["git", "rev-parse", "HEAD"], cwd=cwd, capture_output=True,
                             text=True, check=True, timeout=10).stdout.strip()
        dirty = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no", "--",
                                ":/", ":!/paper_results", ":!/figures"],
                               cwd=cwd, capture_output=True, text=True, timeout=10).stdout
        return sha + ("-dirty" if dirty.strip() else "")
    except (OSError, subprocess.SubprocessError):
        return "unknown"


def environment() -> dict[str, Any]:
    """Machine description: CPU, core count, Python, platform."""
    return {
        "cpu": cpu_name(),
        "cores": os.cpu_count(),
        "python": platform.python_version(),
        "platform": platform.platform(),
    }


def jsonable(x: Any) -> Any:
    """``x`` with numpy arrays/scalars and paths turned into plain JSON types (recursively)."""
    if isinstance(x, dict):
        return {str(k): jsonable(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [jsonable(v) for v in x]
    if isinstance(x, np.ndarray):
        return x.tolist()
    if isinstance(x, np.generic):
        return x.item()
    if isinstance(x, Path):
        return portable(x)
    if isinstance(x, str) and x.startswith(os.sep):
        return portable(x)
    return x


def write_run_json(directory: Path, name: str, config: dict[str, Any], seed: int | None,
                   started: float, extra: dict[str, Any] | None = None,
                   filename: str = "run.json", fingerprints: dict[str, Any] | None = None
                   ) -> Path:
    """Write ``directory/<filename>`` (``run.json``) describing one experiment run.

    Args:
        directory: where the results of the run were written.
        name: experiment name.
        config: the configuration the run used (everything that changes results).
        seed: the seed of every random generator of the run (``None`` if none).
        started: ``time.time()`` at the start of the run [s].
        extra: anything else worth recording (measured summary numbers...).
        filename: the record's file name (experiments sharing a directory name theirs).
        fingerprints: :func:`repro.results.fingerprint.record` of the experiment (what
            ``make check`` compares with the tree).
    """
    from repro.results.threads import settings as thread_settings

    versions = all_package_versions()
    directory = Path(directory)
    directory.mkdir(parents=True, exist_ok=True)
    record = {
        "experiment": name,
        "config": jsonable(config),
        "seed": seed,
        "date": _dt.datetime.now(_dt.UTC).isoformat(timespec="seconds"),
        "wall_time_s": round(time.time() - started, 3),
        "git_commit": git_commit(),
        "environment": environment(),
        "threads": thread_settings(),
        "lock": lock_info(installed=versions),
        "fingerprints": fingerprints,
        "versions": versions,
    }
    if extra:
        record["extra"] = jsonable(extra)
    path = directory / filename
    path.write_text(json.dumps(record, indent=2) + "\n")
    return path
