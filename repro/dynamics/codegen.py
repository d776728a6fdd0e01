"""CasADi functions compiled to C, cached on disk, with the virtual machine as fallback.

A *library* is a set of named :class:`casadi.Function` objects (e.g. the values and the
per-output-block Jacobians of one Taylor-jet graph, :mod:`repro.dynamics.jet_functions`)
together with the numeric metadata their caller needs to use them (sparsity patterns,
row ranges: numpy arrays).  :func:`load_library` returns it

* **warm**: from the cache directory, without building any CasADi graph — the key is a
  hash of what determines the graph (the caller's description: model fingerprint,
  order, contact points, ...; the source text of the modules that build it; the CasADi
  version; the compiler and its flags), not of the graph itself;
* **cold**: by calling the caller's ``build()``, generating one C file per function
  (CasADi's code generator), compiling them (one compiler process per file, up to
  ``jobs`` at a time) and linking one shared library, then storing it atomically in the
  cache (a lock file serialises concurrent builders of the same key);
* **virtual machine**: the functions of ``build()`` as they are, when no C compiler is
  found or compilation fails (a warning on the ``repro.dynamics.codegen`` logger says
  so) or when the caller asks for it.

Compiler flags (measured on the Taylor-jet Jacobians of HRP-2, ``make bench-dynamics``):
``-O0``.  The generated functions are one straight-line basic block of 10^4 - 10^6
scalar operations on stack locals; gcc's register allocation at ``-O1`` and above is
super-linear in its size (52,000 operations: 31 s at ``-O1`` against 2.2 s at ``-O0``;
160,000: 6.8 s at ``-O0``, at ``-O1`` not finished in minutes) for a run time only
~1.6x shorter.  ``-ffp-contract=off`` keeps the arithmetic that of the virtual machine
(no fused multiply-add contraction): the same numbers on every run and machine.
``$REPRO_CC`` (else ``$CC``, else ``gcc``, ``cc``, ``clang``) and ``$REPRO_CFLAGS``
override; both are part of the key.

Cache directory: ``$REPRO_CACHE`` if set, else ``$XDG_CACHE_HOME/repro``, else
``$HOME/.cache/repro`` (never inside the repository); one sub-directory per key under
``codegen/``.  Deleting it is always safe (the next use rebuilds).
"""

from __future__ import annotations

import contextlib
import fcntl
import hashlib
import json
import logging
import os
import shutil
import subprocess
import tempfile
import time
from collections.abc import Callable, Iterable
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from repro.errors import InputError

log = logging.getLogger(__name__)

#: Default compiler flags (see the module docstring for the measurements behind them).
DEFAULT_CFLAGS = ("-O0", "-ffp-contract=off")
#: Backends of :func:`load_library`.
BACKENDS = ("compiled", "vm")
#: Layout version of a cached library (bumped when the stored files change meaning).
CACHE_LAYOUT = 1

_COMPILER_CACHE: dict[str, tuple[str, str] | None] = {}


def cache_dir() -> Path:
    """The cache root.

    ``$REPRO_CACHE``, else ``$XDG_CACHE_HOME/repro``, else ``$HOME/.cache/repro``.
    """
    env = os.environ.get("REPRO_CACHE")
    if env:
        return Path(env).expanduser()
    xdg = os.environ.get("XDG_CACHE_HOME")
    if xdg:
        return Path(xdg).expanduser() / "repro"
    return Path.home() / ".cache" / "repro"


def compiler_flags() -> tuple[str, ...]:
    """The C flags: ``$REPRO_CFLAGS`` split on whitespace, else :data:`DEFAULT_CFLAGS`."""
    env = os.environ.get("REPRO_CFLAGS")
    return tuple(env.split()) if env else DEFAULT_CFLAGS


def find_compiler() -> tuple[str, str] | None:
    """(path, version line) of a working C compiler, or None.

    Tries ``$REPRO_CC``, ``$CC``, ``gcc``, ``cc``, ``clang`` in that order and keeps the
    first that compiles a one-line shared library (checked once per process).
    """
    cands = [os.environ.get("REPRO_CC"), os.environ.get("CC"), "gcc", "cc", "clang"]
    key = "|".join(c or "" for c in cands)
    if key in _COMPILER_CACHE:
        return _COMPILER_CACHE[key]
    found = None
    for c in cands:
        path = shutil.which(c) if c else None
        if path is None:
            continue
        with tempfile.TemporaryDirectory() as d:
            src = Path(d) / "probe.c"
            src.write_text("double repro_probe(double x) { return 2.0 * x; }\n")
            res = subprocess.run([path, "-shared", "-fPIC", str(src), "-o",
                                  str(Path(d) / "probe.so")], capture_output=True, text=True,
                                 check=False)
        if res.returncode == 0:
            ver = subprocess.run([path, "--version"], capture_output=True, text=True,
                                 check=False).stdout.splitlines()
            found = (path, ver[0] if ver else path)
            break
    _COMPILER_CACHE[key] = found
    return found


def source_fingerprint(objects: Iterable[Any]) -> str:
    """sha256 of the source text of ``objects`` (modules, classes or functions).

    In the given order: the "source of the graph" part of a cache key.
    """
    import inspect

    h = hashlib.sha256()
    for m in objects:
        h.update(getattr(m, "__qualname__", m.__name__).encode())
        h.update(inspect.getsource(m).encode())
    return h.hexdigest()


def array_fingerprint(*arrays: Any) -> str:
    """sha256 of numeric arrays (dtype float64, C order, shapes included)."""
    h = hashlib.sha256()
    for a in arrays:
        a = np.ascontiguousarray(np.asarray(a, dtype=float))
        h.update(str(a.shape).encode())
        h.update(a.tobytes())
    return h.hexdigest()


@dataclass
class Library:
    """Named CasADi functions and their numeric metadata.

    Attributes:
        functions: name -> ``casadi.Function`` (compiled externals, or the VM originals).
        meta: name -> numpy array (whatever the builder stored: sparsity patterns, ...).
        info: JSON-able description (what the builder stored, plus sizes).
        backend: ``"compiled"`` or ``"vm"`` (what the functions actually are).
        source: ``"cache"`` (warm load), ``"built"`` (cold compile now) or ``"vm"``.
        key: the cache key (sha256 hex).
        path: the library directory (None for the VM).
        build_s: time to build the graphs [s] (0 on a warm load).
        compile_s: wall time of code generation + compilation + linking [s].
        compile_cpu_s: CPU time of the compiler processes [s].
        load_s: time to load the shared library and wrap its functions [s].
        c_bytes: size of the generated C [bytes] (cold compile), so_bytes: of the library.
    """

    functions: dict[str, Any]
    meta: dict[str, np.ndarray]
    info: dict[str, Any]
    backend: str
    source: str
    key: str
    path: Path | None = None
    build_s: float = 0.0
    compile_s: float = 0.0
    compile_cpu_s: float = 0.0
    load_s: float = 0.0
    c_bytes: int = 0
    so_bytes: int = 0
    timings: dict[str, float] = field(default_factory=dict)


#: build() -> (functions by name, numeric metadata by name, JSON-able info)
Builder = Callable[[], tuple[dict[str, Any], dict[str, np.ndarray], dict[str, Any]]]


def library_key(description: dict[str, Any], compiler: tuple[str, str] | None = None) -> str:
    """The cache key of a library described by ``description``, for a compiler.

    Args:
        description: JSON-able, what determines the graphs (module docstring).
        compiler: (path, version line) of :func:`find_compiler`, or None (the VM).
    """
    import casadi as ca

    doc = {"description": description, "casadi": ca.__version__, "layout": CACHE_LAYOUT,
           "compiler": None if compiler is None else compiler[1], "flags": compiler_flags()}
    return hashlib.sha256(json.dumps(doc, sort_keys=True, default=str).encode()).hexdigest()


def load_library(description: dict[str, Any], build: Builder, backend: str = "compiled",
                 jobs: int | None = None) -> Library:
    """The library of ``description``: warm from the cache, else built (and compiled).

    Args:
        description: JSON-able, everything that determines the graphs ``build`` makes.
        build: returns (functions, metadata arrays, info); called only when needed.
        backend: ``"compiled"`` (C, cached; the VM with a warning when no compiler works)
            or ``"vm"`` (CasADi's virtual machine, nothing compiled or cached).
        jobs: compiler processes at a time (default: ``$REPRO_COMPILE_JOBS``, else the
            number of CPUs, at most 4).

    Returns:
        a :class:`Library`.
    """
    if backend not in BACKENDS:
        raise InputError(f"backend: expected one of {', '.join(BACKENDS)}, got {backend!r}")
    if backend == "vm":
        return _vm_library(description, build, reason=None)
    comp = find_compiler()
    if comp is None:
        return _vm_library(description, build,
                           reason="no working C compiler ($REPRO_CC, $CC, gcc, cc, clang)")
    key = library_key(description, comp)
    root = cache_dir() / "codegen"
    final = root / key[:32]
    lib = _load_cached(final, key)
    if lib is not None:
        return lib
    root.mkdir(parents=True, exist_ok=True)
    with _locked(root / f"{key[:32]}.lock"):
        lib = _load_cached(final, key)  # another process may have finished meanwhile
        if lib is not None:
            return lib
        t0 = time.perf_counter()
        funcs, meta, info = build()
        build_s = time.perf_counter() - t0
        try:
            stats = _compile(funcs, meta, info, description, key, root, final, comp[0],
                             jobs)
        except (OSError, subprocess.SubprocessError, RuntimeError) as err:
            log.warning("compiling %s failed (%s): CasADi virtual machine instead",
                        info.get("name", "library"), err)
            lib = _vm_library(description, build, reason=None, built=(funcs, meta, info))
            lib.build_s = build_s
            return lib
    lib = _load_cached(final, key)
    if lib is None:  # pragma: no cover - the library was just written
        raise RuntimeError(f"compiled library {final} could not be loaded")
    lib.source = "built"
    lib.build_s = build_s
    lib.compile_s, lib.compile_cpu_s, lib.c_bytes = stats
    log.info("compiled %s: build %.1f s, compile %.1f s (CPU %.1f s), %.1f MB of C -> %s",
             info.get("name", "library"), build_s, lib.compile_s, lib.compile_cpu_s,
             lib.c_bytes / 1e6, final)
    return lib


def _vm_library(description, build, reason, built=None) -> Library:
    if reason is not None:
        log.warning("%s: CasADi virtual machine instead of compiled code (slower)", reason)
    t0 = time.perf_counter()
    funcs, meta, info = build() if built is None else built
    return Library(funcs, meta, info, "vm", "vm", library_key(description), None,
                   build_s=time.perf_counter() - t0)


@contextlib.contextmanager
def _locked(path: Path):
    with open(path, "a+") as fh:
        fcntl.flock(fh, fcntl.LOCK_EX)
        try:
            yield
        finally:
            fcntl.flock(fh, fcntl.LOCK_UN)


def _load_cached(final: Path, key: str) -> Library | None:
    import casadi as ca

    manifest = final / "manifest.json"
    if not manifest.exists():
        return None
    t0 = time.perf_counter()
    try:
        doc = json.loads(manifest.read_text())
        if doc.get("key") != key:
            return None
        so = final / doc["library"]
        funcs = {key_: ca.external(cname, str(so)) for key_, cname in doc["functions"].items()}
        with np.load(final / "meta.npz") as z:
            meta = {k: z[k] for k in z.files}
    except (OSError, ValueError, KeyError, RuntimeError) as err:
        log.warning("cached library %s unusable (%s): rebuilding", final, err)
        shutil.rmtree(final, ignore_errors=True)
        return None
    return Library(funcs, meta, doc["info"], "compiled", "cache", key, final,
                   load_s=time.perf_counter() - t0, compile_s=doc.get("compile_s", 0.0),
                   compile_cpu_s=doc.get("compile_cpu_s", 0.0), c_bytes=doc.get("c_bytes", 0),
                   so_bytes=so.stat().st_size)


def _compile(funcs, meta, info, description, key, root: Path, final: Path, cc: str,
             jobs: int | None) -> tuple[float, float, int]:
    """Generate, compile and link into a temporary directory, then rename it to ``final``.

    Returns (wall time [s], compiler CPU time [s], bytes of C).
    """
    import casadi as ca

    if jobs is None:
        jobs = int(os.environ.get("REPRO_COMPILE_JOBS", "0")) or min(4, os.cpu_count() or 1)
    t0 = time.perf_counter()
    tmp = Path(tempfile.mkdtemp(prefix="build-", dir=root))
    try:
        names = list(funcs)
        srcs = []
        for i, name in enumerate(names):
            fname = f"f{i}.c"
            cg = ca.CodeGenerator(fname, {"with_header": False})
            cg.add(funcs[name])
            cg.generate(str(tmp) + os.sep)
            srcs.append(tmp / fname)
        c_bytes = sum(s.stat().st_size for s in srcs)
        flags = list(compiler_flags())
        # largest first, so that the slowest compile starts first
        order = sorted(range(len(srcs)), key=lambda i: -srcs[i].stat().st_size)

        def one(i: int) -> None:
            obj = srcs[i].with_suffix(".o")
            res = subprocess.run([cc, "-c", "-fPIC", *flags, str(srcs[i]), "-o", str(obj)],
                                 capture_output=True, text=True, check=False)
            if res.returncode != 0:
                raise RuntimeError(f"{cc} failed on {srcs[i].name}: {res.stderr[-2000:]}")

        c0 = os.times()
        with ThreadPoolExecutor(max_workers=max(1, jobs)) as ex:
            list(ex.map(one, order))
        c1 = os.times()
        cpu = (c1.children_user - c0.children_user) + (c1.children_system - c0.children_system)
        so = tmp / "lib.so"
        res = subprocess.run([cc, "-shared", "-fPIC", *[str(s.with_suffix(".o")) for s in srcs],
                              "-o", str(so)], capture_output=True, text=True, check=False)
        if res.returncode != 0:
            raise RuntimeError(f"{cc} failed to link: {res.stderr[-2000:]}")
        for s in srcs:
            s.unlink()
            s.with_suffix(".o").unlink()
        np.savez(tmp / "meta.npz", **meta)
        wall = time.perf_counter() - t0
        doc = {"key": key, "library": "lib.so",
               "functions": {nm: funcs[nm].name() for nm in names}, "info": info,
               "description": description, "compile_s": wall, "compile_cpu_s": float(cpu),
               "c_bytes": int(c_bytes), "compiler": cc, "flags": flags,
               "created": time.strftime("%Y-%m-%dT%H:%M:%S")}
        (tmp / "manifest.json").write_text(json.dumps(doc, indent=1, default=str))
        if final.exists():
            shutil.rmtree(final)
        tmp.rename(final)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    return wall, float(cpu), int(c_bytes)


__all__ = ["BACKENDS", "DEFAULT_CFLAGS", "Library", "array_fingerprint", "cache_dir",
           "compiler_flags", "find_compiler", "library_key", "load_library",
           "source_fingerprint"]
