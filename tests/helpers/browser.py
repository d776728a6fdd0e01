"""Headless Chromium for the viewer tests (Debian package ``chromium``; .ci/run installs it)."""

from __future__ import annotations

import shutil
import subprocess
import tempfile
from pathlib import Path

FLAGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
         "--disable-background-networking", "--disable-component-update", "--disable-sync"]


def chromium() -> str | None:
    """Path of the Chromium binary, or None."""
    for name in ("chromium", "chromium-browser", "google-chrome"):
        p = shutil.which(name)
        if p:
            return p
    return None


def run(url: str, *extra: str, size: tuple[int, int] = (800, 600), budget_ms: int = 15000,
        timeout: float = 180.0) -> subprocess.CompletedProcess:
    """Chromium on ``url`` with a fresh empty profile; ``extra`` flags (``--screenshot=``,
    ``--dump-dom``); JavaScript runs for ``budget_ms`` of virtual time first."""
    exe = chromium()
    if exe is None:
        raise RuntimeError("chromium not found")
    with tempfile.TemporaryDirectory() as prof:
        cmd = [exe, *FLAGS, f"--user-data-dir={prof}", f"--window-size={size[0]},{size[1]}",
               f"--virtual-time-budget={budget_ms}", *extra, url]
        return subprocess.run(cmd, capture_output=True, text=True, timeout=timeout)


def screenshot(path: Path, out: Path, query: str = "", size=(800, 600)):
    """RGB array of a screenshot of the local page ``path``."""
    import numpy as np
    from PIL import Image

    r = run(Path(path).resolve().as_uri() + query, f"--screenshot={out}", size=size)
    if not Path(out).exists():
        raise RuntimeError(f"no screenshot (rc {r.returncode}): {r.stderr[-2000:]}")
    return np.asarray(Image.open(out).convert("RGB")).astype(int)


def dom(path: Path, query: str = "") -> str:
    """The DOM of the local page after its scripts ran."""
    return run(Path(path).resolve().as_uri() + query, "--dump-dom").stdout
