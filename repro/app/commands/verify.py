"""``repro verify FILE``: re-verify a saved motion without the optimiser.

Prints the verdict and the per-family table (``--json``: the full dict); exit code 0
only when the motion passes, 1 when it fails (the failing families are printed with
their worst time and value), 2 for unusable input (a named error on stderr).

With ``--scenario S.toml`` the physics, limits and tolerances come from the scenario and
its robot model, and the command refuses (exit 2, the differing fields named) a file
whose recorded physics (μ, β, α, fmin, forces mode), model fingerprint or limits differ
from the scenario's; without it the file's own physics and tolerances are used and its
recorded fingerprint and limits are checked against the robot model (a mismatch fails
the motion).
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any

HELP = ("re-verify a saved motion (trajectory.json / .npz / dir): verdict and per-family "
        "table; exit 0 pass, 1 fail, 2 unusable input")


def add_arguments(v: argparse.ArgumentParser) -> None:
    """The arguments of ``repro verify`` (verify a trajectory file)."""
    v.add_argument("file", help="trajectory.json, trajectory.npz or their directory")
    v.add_argument("--scenario", metavar="S.toml",
                   help="check against this scenario's physics, limits and tolerances "
                        "(refuses a file planned with others)")
    v.add_argument("--quick", action="store_true",
                   help="with --scenario: its [quick] variant")
    v.add_argument("--rate", type=float, default=None,
                   help="dense sampling rate [Hz] (>= 1000; default 1000 or the scenario's)")
    v.add_argument("--no-certificate", action="store_true",
                   help="skip the rigorous certificates (dense check only)")
    v.add_argument("--certify-order", type=int, default=None, help="Taylor-model order")
    v.add_argument("--certify-max-depth", type=int, default=None, help="max bisections")
    v.add_argument("--socp-every", type=int, default=None,
                   help="SOCP balance check on every k-th sample")
    v.add_argument("--json", action="store_true", help="print the full result as JSON")


def _scenario(path: str, quick: bool) -> Any:
    """The scenario (the one place this command touches repro.motion)."""
    from repro.motion import scenario

    return scenario.load(path, quick=quick)


def _settings(args: argparse.Namespace, sc: Any) -> dict[str, Any]:
    base = {"rate": 1000.0, "certify_order": 6, "certify_max_depth": 6, "socp_every": 1}
    if sc is not None:
        base.update({k: sc.verify[k] for k in base if k in sc.verify})
    for k in base:
        if getattr(args, k) is not None:
            base[k] = getattr(args, k)
    return base


def run(args: argparse.Namespace) -> int:
    """Run ``repro verify``; returns the exit code (0 pass, 1 fail; 2 via a named error)."""
    from repro import models, trajectory
    from repro.trajectory.tolerances import Tolerances
    from repro.verification import dynamic as report
    from repro.verification import verify
    from repro.verification.provenance import check_scenario

    if args.quick and not args.scenario:
        from repro.errors import InputError

        raise InputError("--quick: only with --scenario")
    tr = trajectory.load(args.file)
    sc = _scenario(args.scenario, args.quick) if args.scenario else None
    robot = models.load(sc.robot if sc is not None else tr.robot)
    tols = None
    if sc is not None:
        check_scenario(tr, sc, robot)
        # the scenario's [tolerances] overrides, its drift band constraints.drift_tolerance
        tols = Tolerances.from_dict(sc.tolerances or None, "tolerances").replace(
            drift=float(sc.constraints["drift_tolerance"]))
    st = _settings(args, sc)
    res = verify.verify(tr, rate=st["rate"], certify_order=st["certify_order"],
                        certify_max_depth=st["certify_max_depth"],
                        socp_every=st["socp_every"], certificate=not args.no_certificate,
                        robot=robot, tolerances=tols)
    if args.json:
        out = res.to_dict()
        out.pop("times_s", None)
        out["dynamic"] = report.dynamic_report(res.samples, tr.robot)
        ff = tr.contact_model.get("forces_file")
        if ff and tr.directory is not None and (Path(tr.directory) / ff).exists():
            from repro.trajectory import forces
            from repro.verification.forces import verify_forces

            qv = verify_forces(tr, forces.load(Path(tr.directory) / ff), rate=st["rate"],
                               certificate=not args.no_certificate,
                               certify_order=st["certify_order"],
                               certify_max_depth=st["certify_max_depth"], robot=robot)
            out["qp_forces"] = {k: v for k, v in qv.to_dict().items() if k != "times_s"}
        print(json.dumps(out, indent=2, default=str))
    else:
        src = f"scenario {sc.name}" + (" (quick)" if args.quick else "") if sc is not None \
            else "the file's physics and tolerances"
        print(f"{args.file}: {tr.robot}, {len(tr.phases)} phases, {tr.duration:g} s; "
              f"checked against {src}")
        print(res.format())
    return 0 if res.passed else 1
