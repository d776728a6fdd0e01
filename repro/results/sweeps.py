"""Sweeps for the ablations: a grid of cases, parallel, resumable, local cores or a cluster.

A :class:`Sweep` is a list of cases (dicts of JSON scalars: the parameters) and
a case function ``f(params, seed) -> dict`` (the measured numbers) defined at
module level (it is pickled to the workers).  :func:`run_sweep`

* skips the cases already in the results CSV (keyed by their parameters, the
  ``case_key`` column: a canonical JSON of the parameters), so an interrupted
  sweep resumes where it stopped and a grown grid runs only its new cases;
* runs the others serially (``jobs=1``), on the local cores
  (``concurrent.futures.ProcessPoolExecutor``) or on a Dask cluster
  (``dask=ADDRESS`` or a ``distributed.Client``; optional dependency group
  ``cluster``), writing the CSV after every finished case (atomic replace);
* records per case its seed (derived from the sweep seed and the parameters,
  so it does not depend on the order or the machine), wall time, and status
  (``ok``, or ``error: <exception>`` for a case function that raised: reported,
  never dropped, and re-run on the next resume);
* shows progress with :func:`repro.results.progress.progress`.

On a cluster the workers import the case function by name: they need the same
``repro`` (``pip install -e '.[cluster]'`` on every worker, same commit) and the
data it reads; results come back to the submitting process, which alone writes
the CSV.

``REPRO_JOBS`` and ``REPRO_DASK`` (environment) set the defaults of ``jobs``
and ``dask``, so that ``experiments/ablations.py --jobs N --dask ADDRESS``
reaches the sweeps of every ablation experiment without changing the
experiment registry.
"""

from __future__ import annotations

import concurrent.futures as cf
import hashlib
import json
import math
import os
import time
from collections.abc import Callable, Iterable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from repro.errors import InputError
from repro.results.progress import progress

META = ("case_key", "seed", "status", "wall_time_s")


@dataclass
class Sweep:
    """A grid of cases and the function measuring one case.

    Attributes:
        name: used in progress bars and messages.
        cases: the parameter dicts (values: str, int, float, bool or None).
        function: ``function(params: dict, seed: int) -> dict`` of measured numbers;
            a module-level callable (pickled to worker processes).
        results: the CSV file of the sweep (created, appended, resumed).
        seed: base seed; case seeds are derived from it and the parameters.
        title, note: heading and paragraph of the markdown twin of the CSV.
    """

    name: str
    cases: list[dict[str, Any]]
    function: Callable[[dict[str, Any], int], dict[str, Any]]
    results: Path
    seed: int = 0
    title: str | None = None
    note: str | None = None

    def __post_init__(self):
        self.results = Path(self.results)
        keys = [case_key(c) for c in self.cases]
        if len(set(keys)) != len(keys):
            dup = sorted({k for k in keys if keys.count(k) > 1})
            raise InputError(f"sweep {self.name!r}: duplicate cases {dup[:3]}")
        for c in self.cases:
            for k, v in c.items():
                if k in META:
                    raise InputError(f"sweep {self.name!r}: parameter name {k!r} is reserved")
                if not (v is None or isinstance(v, (str, bool, int, float))):
                    raise InputError(f"sweep {self.name!r}: parameter {k}={v!r} is not a JSON "
                                     "scalar")


def grid(**axes: Iterable[Any]) -> list[dict[str, Any]]:
    """Cartesian product of the axes: ``grid(order=[2, 4], intervals=[8, 16])``."""
    out: list[dict[str, Any]] = [{}]
    for k, vals in axes.items():
        vals = list(vals)
        if not vals:
            raise InputError(f"grid axis {k!r} is empty")
        out = [{**c, k: _scalar(v)} for c in out for v in vals]
    return out


def _scalar(v: Any) -> Any:
    if isinstance(v, np.generic):
        return v.item()
    return v


def case_key(params: dict[str, Any]) -> str:
    """Canonical JSON of the parameters (sorted keys; ints and floats kept apart)."""
    return json.dumps({k: _scalar(v) for k, v in params.items()}, sort_keys=True)


def case_seed(base: int, params: dict[str, Any]) -> int:
    """Seed of one case: a hash of (base, parameters), independent of order and machine."""
    h = hashlib.sha256(f"{int(base)}|{case_key(params)}".encode()).digest()
    return int.from_bytes(h[:4], "little") & 0x7FFFFFFF


def _call(function: Callable, params: dict[str, Any], seed: int) -> dict[str, Any]:
    """Worker side: run one case, catching its failure into the row."""
    t0 = time.perf_counter()
    try:
        out = function(dict(params), seed)
        if not isinstance(out, dict):
            raise TypeError(f"case function returned {type(out).__name__}, not a dict")
        status = "ok"
    except Exception as exc:  # noqa: BLE001  (a failed case is a reported result)
        out, status = {}, f"error: {type(exc).__name__}: {exc}"
    for k in out:
        if k in params or k in META:
            raise InputError(f"case function returned reserved/parameter key {k!r}")
    return {**params, "case_key": case_key(params), "seed": seed, "status": status,
            "wall_time_s": time.perf_counter() - t0, **out}


def load(path: Path) -> pd.DataFrame:
    """Rows already in a sweep's CSV (empty frame when absent)."""
    path = Path(path)
    if not path.exists():
        return pd.DataFrame()
    df = pd.read_csv(path, keep_default_na=True)
    if "case_key" not in df.columns:
        raise InputError(f"{path} is not a sweep results file (no case_key column)")
    return df


def _write_csv(df: pd.DataFrame, path: Path) -> None:
    tmp = path.with_name(path.name + ".tmp")
    df.to_csv(tmp, index=False, float_format="%.6g")
    os.replace(tmp, path)


def _order(df: pd.DataFrame, sweep: Sweep) -> pd.DataFrame:
    params = list(dict.fromkeys(k for c in sweep.cases for k in c))
    rest = [c for c in df.columns if c not in params and c not in META]
    cols = [c for c in params if c in df.columns] + ["seed", "status"] + rest + \
        ["wall_time_s", "case_key"]
    order = {case_key(c): i for i, c in enumerate(sweep.cases)}
    df = df.assign(_o=df["case_key"].map(order).fillna(len(order))).sort_values("_o", kind="stable")
    return df[[c for c in cols if c in df.columns]].reset_index(drop=True)


def _client(dask: Any):
    if dask is None:
        return None, False
    try:
        import distributed
    except ImportError as exc:
        raise InputError("--dask needs the optional dependency group 'cluster' "
                         "(pip install 'repro[cluster]')") from exc
    if isinstance(dask, distributed.Client):
        return dask, False
    return distributed.Client(str(dask)), True


def run_sweep(sweep: Sweep, jobs: int | None = None, dask: Any = None,
              show_progress: bool | None = None, retry_failed: bool = True,
              write_markdown: bool = True) -> pd.DataFrame:
    """Run the cases of ``sweep`` not yet in its CSV; return every row (old and new).

    Args:
        sweep: the sweep.
        jobs: worker processes on this machine (default ``$REPRO_JOBS`` or 1; 1 = serial,
            in this process).
        dask: a Dask scheduler address (``tcp://host:8786``) or a ``distributed.Client``
            (default ``$REPRO_DASK``); overrides ``jobs``.
        show_progress: progress bar (default: when interactive).
        retry_failed: re-run the cases whose stored status is an error.
        write_markdown: also write the markdown twin (``repro.results.tables.write_table``).
    """
    if jobs is None:
        jobs = int(os.environ.get("REPRO_JOBS", "1") or 1)
    if dask is None:
        dask = os.environ.get("REPRO_DASK") or None
    done = load(sweep.results)
    if len(done) and retry_failed:
        done = done[done["status"].astype(str) == "ok"]
    have = set(done["case_key"]) if len(done) else set()
    todo = [c for c in sweep.cases if case_key(c) not in have]
    rows = done.to_dict("records") if len(done) else []
    sweep.results.parent.mkdir(parents=True, exist_ok=True)

    def finish(row):
        rows.append(row)
        _write_csv(_order(pd.DataFrame(rows), sweep), sweep.results)

    seeds = [case_seed(sweep.seed, c) for c in todo]
    bar = progress(range(len(todo)), desc=f"{sweep.name} ({len(have)} done)", total=len(todo),
                   enabled=show_progress)
    it = iter(bar)
    client, own = _client(dask)
    try:
        if client is not None:
            import distributed
            futs = [client.submit(_call, sweep.function, c, s, pure=False)
                    for c, s in zip(todo, seeds, strict=True)]
            for f in distributed.as_completed(futs):
                finish(f.result())
                next(it, None)
        elif jobs <= 1 or len(todo) <= 1:
            for c, s in zip(todo, seeds, strict=True):
                finish(_call(sweep.function, c, s))
                next(it, None)
        else:
            with cf.ProcessPoolExecutor(max_workers=jobs) as pool:
                futs = [pool.submit(_call, sweep.function, c, s)
                        for c, s in zip(todo, seeds, strict=True)]
                for f in cf.as_completed(futs):
                    finish(f.result())
                    next(it, None)
    finally:
        if own:
            client.close()
    df = _order(pd.DataFrame(rows), sweep) if rows else pd.DataFrame(columns=list(META))
    if write_markdown and len(df):
        from repro.results.tables import MAX_COLUMNS, SUMMARY, to_markdown
        md = [f"# {sweep.title or sweep.name}", ""]
        if sweep.note:
            md += [sweep.note.strip(), ""]
        md += ["Generated by the sweep (repro.results.sweeps); do not edit by hand.  "
               "`seed`: the case's "
               "seed; `status`: ok or the error the case raised; resumable: cases already in "
               f"`{sweep.results.name}` are skipped.", ""]
        params = list(dict.fromkeys(k for c in sweep.cases for k in c))
        const = [k for k in params if k in df and df[k].nunique(dropna=False) == 1
                 and len(df) > 1]
        if const:
            md += ["Same for every case: " + ", ".join(f"{k} = {df[k].iloc[0]}" for k in const)
                   + ".", ""]
        view = df.drop(columns=["case_key", *const])
        if len(view.columns) > MAX_COLUMNS:        # a short view; every column is in the CSV
            keep = [k for k in params if k in view] + ["status"] + [
                c for c in ("ipopt_status", *SUMMARY) if c in view and c not in params]
            keep = list(dict.fromkeys(keep))
            rest = [c for c in view.columns if c not in keep]
            md += [to_markdown(view[keep]),
                   f"Short view: {len(keep)} of {len(view.columns)} columns.  Every column is "
                   f"in [`{sweep.results.name}`]({sweep.results.name}) (also: "
                   + ", ".join(f"`{c}`" for c in rest) + ").", ""]
        else:
            md.append(to_markdown(view))
        sweep.results.with_suffix(".md").write_text("\n".join(md))
    return df


def summary(df: pd.DataFrame) -> dict[str, Any]:
    """Counts of a sweep's rows by status (for run.json)."""
    st = df["status"].astype(str) if len(df) else pd.Series([], dtype=str)
    return {"cases": int(len(df)), "ok": int((st == "ok").sum()),
            "errors": int(st.str.startswith("error").sum()),
            "wall_time_s_total": float(df["wall_time_s"].sum()) if len(df) else 0.0,
            "wall_time_s_max": float(df["wall_time_s"].max()) if len(df) else math.nan}
