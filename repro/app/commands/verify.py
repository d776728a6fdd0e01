"""``repro verify FILE``: re-verify a saved motion without the optimiser."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

HELP = ("re-verify a saved motion (trajectory.json / .npz / dir; a qp_forces motion's "
        "forces file too)")


def add_arguments(v: argparse.ArgumentParser) -> None:
    """The arguments of ``repro verify`` (verify a trajectory file)."""
    v.add_argument("file", help="trajectory.json, trajectory.npz or their directory")
    v.add_argument("--rate", type=float, default=1000.0, help="dense sampling rate [Hz] (>= 1000)")
    v.add_argument("--no-certificate", action="store_true", help="skip the rigorous certificate")
    v.add_argument("--certify-order", type=int, default=6, help="Taylor-model order")
    v.add_argument("--certify-max-depth", type=int, default=6, help="max bisections")


def run(args: argparse.Namespace) -> int:
    """Run ``repro verify``; returns the exit code."""
    from repro import trajectory
    from repro.verification import dynamic as report
    from repro.verification import verify

    tr = trajectory.load(args.file)
    res = verify.verify(tr, rate=args.rate, certify_order=args.certify_order,
                        certify_max_depth=args.certify_max_depth,
                        certificate=not args.no_certificate)
    out = res.to_dict()
    out.pop("times_s", None)
    out["dynamic"] = report.dynamic_report(res.samples, tr.robot)
    ff = tr.contact_model.get("forces_file")
    if ff:  # a qp_forces motion: also verify the optimiser's forces (its file)
        from repro.motion import qp_forces

        here = Path(args.file)
        fp = qp_forces.load((here if here.is_dir() else here.parent) / ff)
        qv = qp_forces.verify_forces(tr, fp, rate=args.rate,
                                     certificate=not args.no_certificate,
                                     certify_order=args.certify_order,
                                     certify_max_depth=args.certify_max_depth)
        out["qp_forces"] = {k: v for k, v in qv.to_dict().items() if k != "times_s"}
    print(json.dumps(out, indent=2, default=str))
    return 0
