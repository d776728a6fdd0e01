"""Command-line face of the suite: ``repro list``, ``repro run NAME``."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from repro import studies
from repro.errors import ReproError


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="repro", description=__doc__)
    sub = p.add_subparsers(dest="command", required=True)
    sub.add_parser("list", help="list all experiments")
    c = sub.add_parser("check", help="CI accuracy checks: quick runs vs committed references")
    c.add_argument("only", nargs="*", help="check names / experiments to run (default: all)")
    c.add_argument("--write-reference", action="store_true",
                   help="record the current values as the reference (make check-reference)")
    c.add_argument("--reference", default=None, help="reference file (default: the committed one)")
    c.add_argument("--out", default=None, help="keep the quick runs here (default: a temp dir)")
    c.add_argument("--jobs", type=int, default=None, help="parallel quick runs (default: 2)")
    c.add_argument("--list", action="store_true", help="list the checks and exit")
    r = sub.add_parser("run", help="run one experiment")
    r.add_argument("name", help="experiment name (see `repro list`)")
    r.add_argument("--quick", action="store_true",
                   help="reduced configuration for tests and CI (whole path, small sizes)")
    r.add_argument("--out", default=".",
                   help="root directory: tables go to OUT/paper_results, figures to OUT/figures")
    r.add_argument("--seed", type=int, default=None, help="seed (default: the experiment's)")
    r.add_argument("--no-progress", action="store_true", help="hide progress bars")
    v = sub.add_parser("verify", help="re-verify a saved motion (trajectory.json / .npz / dir; "
                       "a qp_forces motion's forces file too)")
    v.add_argument("file", help="trajectory.json, trajectory.npz or their directory")
    v.add_argument("--rate", type=float, default=1000.0, help="dense sampling rate [Hz] (>= 1000)")
    v.add_argument("--no-certificate", action="store_true", help="skip the rigorous certificate")
    v.add_argument("--certify-order", type=int, default=6, help="Taylor-model order")
    v.add_argument("--certify-max-depth", type=int, default=6, help="max bisections")
    return p


def main(argv: list[str] | None = None) -> int:
    """Entry point of the ``repro`` console script."""
    args = _parser().parse_args(argv)
    try:
        if args.command == "list":
            for name, desc in studies.describe().items():
                print(f"{name:22s} {desc}")
            return 0
        if args.command == "check":
            from repro import checks

            return checks.main(args.only, args.reference, args.write_reference, args.out,
                               args.jobs, args.list)
        if args.command == "run":
            summary = studies.run(args.name, out=args.out, quick=args.quick, seed=args.seed,
                                  show_progress=False if args.no_progress else None)
            print(json.dumps(summary, indent=2, default=str))
            return 0
        if args.command == "verify":
            from repro.motion import report, trajectory, verify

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
    except ReproError as exc:
        print(f"repro: error: {exc}", file=sys.stderr)
        return 2
    return 1


if __name__ == "__main__":
    sys.exit(main())
