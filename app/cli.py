"""The ``parafmu`` command line: build the FMU, run a case, verify every case.

    parafmu build [--chutes N] [--out DIR]
    parafmu run CASE [--fmu FILE] [--csv FILE]
    parafmu verify [--fmu FILE] [--report DIR] [CASE ...]
    parafmu trim | linearize | modes | sweep CASE [--kind K] [--json]
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path


def _build(args) -> int:
    from ..fmu_src.build import build_fmu
    build_fmu(args.out, chutes=args.chutes)
    return 0


def _run(args) -> int:
    from ..model.cases import load_case
    from .runner import run_case_fmu
    case = load_case(args.case)
    fmu = Path(args.fmu) if args.fmu else _ensure_fmu(case.params.n_chutes)
    result = run_case_fmu(case, fmu)
    import numpy as np
    out = args.csv or f"{case.id}.csv"
    names = result.dtype.names
    np.savetxt(out, np.column_stack([result[n] for n in names]), delimiter=",",
               header=",".join(names), comments="")
    print(f"{case.id}: {len(result)} rows to t = {result['time'][-1]:g} s written to {out}")
    return 0


def _verify(args) -> int:
    from .verify import verify
    return verify(cases=args.cases or None, fmu=args.fmu, report_dir=args.report)


def _ensure_fmu(n_chutes: int, out="dist") -> Path:
    from ..fmu_src.build import build_fmu
    return build_fmu(Path(out) / f"chutes{n_chutes}", chutes=n_chutes)


def main(argv=None) -> int:
    """Entry point of the ``parafmu`` console script."""
    parser = argparse.ArgumentParser(prog="parafmu", description=__doc__.split("\n\n")[0])
    sub = parser.add_subparsers(dest="command", required=True)
    p = sub.add_parser("build", help="build the CapsuleParachutes FMU")
    p.add_argument("--chutes", type=int, default=2, help="number of parachutes N (default 2)")
    p.add_argument("--out", default="dist", help="destination folder (default dist/)")
    p.set_defaults(func=_build)
    p = sub.add_parser("run", help="run one case file through the FMU with fmpy")
    p.add_argument("case", help="case file (TOML; its format: docs/case-files.md)")
    p.add_argument("--fmu", help="FMU to run (default: build one)")
    p.add_argument("--csv", help="output CSV (default CASEID.csv)")
    p.set_defaults(func=_run)
    p = sub.add_parser("verify", help="run every case through the FMU, compare with the "
                                      "references, write the report")
    p.add_argument("cases", nargs="*", help="case files (default: all shipped cases)")
    p.add_argument("--fmu", help="FMU to verify (default: build one per parachute count)")
    p.add_argument("--report", default="report", help="report folder (default report/)")
    p.set_defaults(func=_verify)
    from ..linearize.cli import add_parsers
    add_parsers(sub)
    args = parser.parse_args(argv)
    try:
        return args.func(args)
    except (ValueError, OSError) as exc:  # case and parameter errors name their key
        print(f"parafmu {args.command}: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
