"""Provenance of every experiment run: ``run.json`` next to the results.

The record holds the configuration, the seed, the versions of the packages the
suite depends on (``importlib.metadata``), the CPU, the date and the git
commit, so that any table can be traced back to how it was made.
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
        return str(x)
    return x


def write_run_json(directory: Path, name: str, config: dict[str, Any], seed: int | None,
                   started: float, extra: dict[str, Any] | None = None,
                   filename: str = "run.json") -> Path:
    """Write ``directory/<filename>`` (``run.json``) describing one experiment run.

    Args:
        directory: where the results of the run were written.
        name: experiment name.
        config: the configuration the run used (everything that changes results).
        seed: the seed of every random generator of the run (``None`` if none).
        started: ``time.time()`` at the start of the run [s].
        extra: anything else worth recording (measured summary numbers...).
        filename: the record's file name (experiments sharing a directory name theirs).
    """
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
        "versions": package_versions(),
    }
    if extra:
        record["extra"] = jsonable(extra)
    path = directory / filename
    path.write_text(json.dumps(record, indent=2) + "\n")
    return path
