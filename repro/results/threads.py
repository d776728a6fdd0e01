"""Fixed thread counts for the numerical libraries, so that solves are repeatable.

A multi-threaded BLAS splits sums over threads, and the order of a
floating-point sum changes its last bits; an interior-point solve that takes
different steps from different bits can end at a different iteration count
(issue 20 measured 57, 71 and 88 IPOPT iterations for one configuration).  The
suite therefore fixes the thread count of every OpenBLAS / MKL / BLIS /
OpenMP runtime in the process — numpy's and scipy's OpenBLAS, and the OpenBLAS
that CasADi's IPOPT + MUMPS link (``libcasadi-tp-openblas``) — to
:data:`DEFAULT_THREADS` (``1``), or to ``$REPRO_THREADS`` when set.

Two mechanisms, both needed:

* environment variables (:data:`VARIABLES`), read by each runtime when it is
  loaded: :func:`pin_threads` sets them, and it is called by the entry points
  (:mod:`repro.app.cli`, hence every ``experiments/*.py`` script and ``make``
  target) *before* numpy is imported; a variable the user set explicitly is
  respected (and recorded);
* ``threadpoolctl`` for the runtimes already loaded (a notebook or pytest that
  imported numpy first): :func:`pin_threads` also limits them at run time.

:func:`settings` is what ``run.json`` records (``threads``).  CasADi's own
``map(..., "thread", n)`` evaluations are independent per call (no shared sum)
and are not affected.
"""

from __future__ import annotations

import os
import sys
from typing import Any

#: Thread count used unless ``$REPRO_THREADS`` says otherwise.
DEFAULT_THREADS = 1

#: Environment variables read by the BLAS / OpenMP runtimes at load time.
VARIABLES = ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS",
             "BLIS_NUM_THREADS", "VECLIB_MAXIMUM_THREADS", "NUMEXPR_NUM_THREADS")

_limiter: Any = None


def wanted() -> int:
    """The thread count to use: ``$REPRO_THREADS`` (a positive integer) or the default."""
    raw = os.environ.get("REPRO_THREADS", "").strip()
    if not raw:
        return DEFAULT_THREADS
    try:
        n = int(raw)
    except ValueError:
        n = 0
    if n < 1:
        from repro.errors import InputError
        raise InputError(f"REPRO_THREADS must be a positive integer, got {raw!r}")
    return n


def pin_threads(n: int | None = None) -> dict[str, Any]:
    """Fix the thread count of every BLAS / OpenMP runtime (see the module docstring).

    Args:
        n: threads; default :func:`wanted`.  Variables already set in the
            environment are left as they are (the user's choice wins).

    Returns:
        :func:`settings` after pinning.
    """
    global _limiter
    n = wanted() if n is None else int(n)
    for var in VARIABLES:
        os.environ.setdefault(var, str(n))
    if "numpy" in sys.modules or "scipy" in sys.modules:   # runtimes already loaded
        try:
            from threadpoolctl import threadpool_limits
        except ImportError:  # pragma: no cover - a core dependency
            pass
        else:
            _limiter = threadpool_limits(limits=int(os.environ["OPENBLAS_NUM_THREADS"]))
    return settings()


def settings() -> dict[str, Any]:
    """The thread settings in force: the variables and each loaded runtime's thread count."""
    out: dict[str, Any] = {"REPRO_THREADS": os.environ.get("REPRO_THREADS"),
                           **{v: os.environ.get(v) for v in VARIABLES}}
    try:
        from threadpoolctl import threadpool_info
        out["runtimes"] = sorted(
            ({"api": i.get("internal_api"), "version": i.get("version"),
              "threads": i.get("num_threads"),
              "library": os.path.basename(i.get("filepath", ""))}
             for i in threadpool_info()), key=lambda d: d["library"])
    except ImportError:  # pragma: no cover
        out["runtimes"] = "threadpoolctl not installed"
    return out
