"""``repro solve SCENARIO.toml``: build, solve, save, verify and report one scenario.

The run goes through :func:`repro.motion.pipeline.run_scenario` (the one call below,
:func:`run`'s adapter :func:`solve_file`): the key postures are checked first (an
inadmissible one is named with its cause, exit 2), then IPOPT runs with its iteration
table (iteration, objective, infeasibility) on the terminal and its log file in
``OUT/ipopt/``, the trajectory is saved to ``OUT/trajectory.{json,npz}`` and verified
(dense samples at ``verify.rate``, the certificate), and ``OUT/solve.json`` records the
report printed at the end.

Exit code as ``repro verify``: 0 the motion passes (IPOPT succeeded and every verified
family is within its tolerance, certificate not violated: the verification's verdict,
:func:`verdict`), 1 it fails (the failing families are printed), 2 unusable input (a
named error).
"""

from __future__ import annotations

import argparse
import json
import time
import tomllib
from pathlib import Path
from typing import Any

from repro.errors import ScenarioError

HELP = "solve one scenario file: build, solve (IPOPT progress), save, verify, report"


def add_arguments(p: argparse.ArgumentParser) -> None:
    """The command's options."""
    p.add_argument("scenario", help="scenario TOML file (see `repro new-scenario`)")
    p.add_argument("--quick", action="store_true",
                   help="apply the scenario's [quick] overrides (coarse, for a first try)")
    p.add_argument("--out", default=None,
                   help="output directory (default: ./<scenario name>[-quick]); created")
    p.add_argument("--no-certificate", action="store_true",
                   help="skip the rigorous certificate in the verification")
    p.add_argument("--seed", type=int, default=0, help="multi-start seed (recorded)")


def read_scenario(path: str | Path, quick: bool = False):
    """Load a scenario file with named errors for an unusable path.

    Raises:
        ScenarioError: missing file, a directory, not UTF-8, TOML syntax, invalid field.
    """
    from repro.motion import scenario

    p = Path(path)
    if not p.exists():
        raise ScenarioError(f"scenario file {str(p)!r} not found")
    if p.is_dir():
        raise ScenarioError(f"scenario file {str(p)!r} is a directory; give a .toml file")
    try:
        text = p.read_bytes().decode("utf-8")
    except UnicodeDecodeError as exc:
        raise ScenarioError(f"{p.name}: not UTF-8 text (byte {exc.start}); a scenario is a "
                            f"UTF-8 TOML file") from None
    try:
        raw = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioError(f"{p.name}: TOML syntax error: {exc}") from None
    return scenario.from_dict(raw, source=str(p), quick=quick)


def out_dir(arg: str | None, name: str, quick: bool) -> Path:
    """The output directory (created); a path that exists as a file is an error."""
    d = Path(arg) if arg is not None else Path.cwd() / (name + ("-quick" if quick else ""))
    if d.exists() and not d.is_dir():
        raise ScenarioError(f"--out: {str(d)!r} exists and is a file; give a directory")
    d.mkdir(parents=True, exist_ok=True)
    return d


def check_postures(sc) -> dict[str, Any]:
    """Solve the key postures before the motion.

    Solve the key postures before the motion (the motion's own memoised solver), so
    that an inadmissible one is reported by its key with its cause.
    """
    from repro.errors import SolverError
    from repro.motion.problem import solve_posture

    out = {}
    for k, p in sc.postures.items():
        try:
            out[k] = solve_posture(p.posture, sc.robot, p.params)
        except SolverError as exc:
            raise ScenarioError(f"postures.{k} ({p.posture}): {exc}") from None
        if not out[k].balanced:
            raise ScenarioError(f"postures.{k} ({p.posture}): not statically balanced (CoM "
                                f"margin {out[k].com_margin:.3g} m, LP margin "
                                f"{out[k].force_margin:.3g} N)")
    return out


def verdict(result) -> tuple[bool, list[str]]:
    """The verification's verdict of a solved motion (:mod:`repro.verification.result`).

    The motion passes when its solve succeeded and every family is within its tolerance
    with a certificate that is not violated.  Returns (passes, failing checks and
    families as text, with their worst time and value).
    """
    v = result.verification
    fails = [f"{c.name}: {c.status} ({c.detail})" for c in v.checks if not c.passed]
    fails += [f"{k}: {f.reason}" for k, f in v.families.items() if not f.passed]
    return v.passed, fails


def solve_file(path: str | Path, quick: bool = False, out: str | Path | None = None,
               certificate: bool = True, seed: int = 0, show_progress: bool = True
               ) -> tuple[Any, dict[str, Any], Path]:
    """Load, check, solve and verify a scenario file.

    Load, check, solve and verify a scenario file (the adapter around
    :func:`repro.motion.pipeline.run_scenario`).  Returns (MotionResult, report, out dir).
    """
    from repro.motion.pipeline import run_scenario

    sc = read_scenario(path, quick)
    d = out_dir(None if out is None else str(out), sc.name, quick)
    t0 = time.perf_counter()
    check_postures(sc)
    t_post = time.perf_counter() - t0
    res = run_scenario(sc, out_dir=d, show_progress=show_progress, seed=seed,
                       certificate=certificate)
    ok, fails = verdict(res)
    logs = sorted(str(p) for p in (d / "ipopt").glob("*.log")) if (d / "ipopt").is_dir() else []
    s, v = res.solution, res.verification
    report = {
        "scenario": sc.name, "source": str(Path(path).resolve()), "quick": quick,
        "robot": sc.robot, "seed": seed, "out": str(d),
        "status": s.status, "success": bool(s.success), "iterations": int(s.iterations),
        "cost": float(s.cost), "solve_time_s": float(s.solve_time),
        "build_time_s": float(res.build_time), "verify_time_s": float(res.verify_time),
        "posture_time_s": t_post,
        "ipopt_logs": logs,
        "trajectory": None if res.trajectory_path is None else str(res.trajectory_path),
        "verification": {k: val for k, val in v.to_dict().items() if k != "times_s"},
        "verdict": "pass" if ok else "fail", "failing": fails,
        "verdict_note": "the verification's verdict (repro.verification.result)",
    }
    (d / "solve.json").write_text(json.dumps(report, indent=2, default=str))
    return res, report, d


def run(args: argparse.Namespace) -> int:
    """Run the command; returns its exit code."""
    res, rep, d = solve_file(args.scenario, quick=args.quick, out=args.out,
                             certificate=not args.no_certificate, seed=args.seed)
    v = rep["verification"]
    lines = [
        "",
        f"scenario   {rep['scenario']} ({'quick' if rep['quick'] else 'full'}) on {rep['robot']}",
        f"IPOPT      {rep['status']} after {rep['iterations']} iterations, "
        f"{rep['solve_time_s']:.1f} s (build {rep['build_time_s']:.1f} s, verify "
        f"{rep['verify_time_s']:.1f} s); cost {rep['cost']:.6g}",
        f"IPOPT log  {', '.join(rep['ipopt_logs']) or '(none)'}",
        f"trajectory {rep['trajectory']}",
        "verified   " + ", ".join(f"{k[len('max_violation_'):]} {val:.3g}"
                                  for k, val in v.items() if k.startswith("max_violation_"))
        + f"; drift {v['max_drift_m']:.3g} m; certificate {v['certificate']}",
        f"verdict    {rep['verdict'].upper()}" + (f": {'; '.join(rep['failing'])}"
                                                  if rep["failing"] else ""),
        f"report     {d / 'solve.json'}",
    ]
    print("\n".join(lines))
    return 0 if rep["verdict"] == "pass" else 1
