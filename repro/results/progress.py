"""Progress bars that show on a terminal and stay quiet in CI and in pipes."""

from __future__ import annotations

import os
import sys
from collections.abc import Iterable
from typing import TypeVar

from tqdm.auto import tqdm

T = TypeVar("T")


def interactive() -> bool:
    """True when progress should be shown: stderr is a terminal and not in CI."""
    return sys.stderr.isatty() and not os.environ.get("CI")


def progress(iterable: Iterable[T], desc: str = "", total: int | None = None,
             enabled: bool | None = None) -> Iterable[T]:
    """Wrap ``iterable`` in a tqdm bar when :func:`interactive` (or ``enabled``)."""
    show = interactive() if enabled is None else enabled
    return tqdm(iterable, desc=desc, total=total, disable=not show, leave=False)
