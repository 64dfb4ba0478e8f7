"""The ``parafmu trim | linearize | modes | sweep`` subcommands (on a case file)."""

from __future__ import annotations

import json
import math
import sys

import numpy as np


def default_kind(params) -> str:
    """The trim a case suggests: maypole (orbit rate), flyout (geometric trim angle),
    glide (wind-angle trim angle), else vertical descent."""
    chute = params.chutes[0]
    if chute.init_azimuth_rate:
        return "maypole"
    if chute.alpha_trim and params.aero.angle == 1:
        return "flyout"
    if chute.alpha_trim:
        return "glide"
    return "descent"


def add_parsers(sub) -> None:
    """Register the subcommands on an argparse ``add_subparsers`` object."""
    for name, text in (("trim", "find the trim of a case (position left free)"),
                       ("linearize", "linear state-space model at the trim"),
                       ("modes", "modes at the trim, named by shape"),
                       ("sweep", "modes against C_N_alphadot, and its neutral value"),
                       ("margins", "stability margins of the aerodynamic loop")):
        p = sub.add_parser(name, help=text)
        p.add_argument("case", help="case file (TOML)")
        p.add_argument("--kind", choices=("descent", "glide", "flyout", "maypole"),
                       help="trim kind (default: from the case)")
        p.add_argument("--json", action="store_true", help="machine-readable output")
        if name == "linearize":
            p.add_argument("--out", help="write A, B, C, D and the signal names (.npz)")
        if name == "sweep":
            p.add_argument("--values", default="-0.2:0.4:13",
                           help="C_N_alphadot values FROM:TO:COUNT (default -0.2:0.4:13)")
            p.add_argument("--figure", help="write the sweep figure (PNG)")
        p.set_defaults(func=_run)


def _records(frame):
    out = frame.to_dict(orient="records")
    for row in out:
        for key, value in row.items():
            if isinstance(value, complex):
                row[key] = [value.real, value.imag]
            elif isinstance(value, float) and not math.isfinite(value):
                row[key] = None
    return out


def _print(frame, as_json, extra=None):
    if as_json:
        print(json.dumps({"table": _records(frame), **(extra or {})}, indent=1, default=float))
    else:
        import pandas as pd
        with pd.option_context("display.width", 160, "display.max_columns", 20,
                               "display.float_format", "{:.6g}".format):
            print(frame.to_string(index=False))
        for key, value in (extra or {}).items():
            print(f"{key}: {value}")


def _run(args) -> int:
    from parafmu.model.cases import load_case

    from .modes import linearize, modes, modes_table
    from .trim import trim

    case = load_case(args.case)
    kind = args.kind or default_kind(case.params)
    if args.command == "sweep":
        from .sweep import neutral_cn_alphadot, sweep, sweep_figure
        start, stop, count = args.values.split(":")
        table = sweep(case.params, np.linspace(float(start), float(stop), int(count)), kind)
        neutral = neutral_cn_alphadot(case.params, kind)
        if args.figure:
            sweep_figure(table, args.figure)
        _print(table, args.json, {"neutral_CN_alphadot": neutral})
        return 0
    if args.command == "margins":
        import pandas as pd
        from .margins import margins
        m = margins(case.params, kind)
        frame = pd.DataFrame([
            ("gain margin on aerodynamic stiffness", m.gain_margin, "factor"),
            ("phase margin", m.phase_margin, "deg"),
            ("crossover frequency", m.crossover, "rad/s"),
            ("delay margin (tolerable aerodynamic lag)", m.delay_margin, "s"),
            ("C_N_alpha limit (swing unstable below)", m.cn_alpha_limit, "1/rad"),
            ("C_N_alphadot limit (swing unstable below)", m.cn_alphadot_limit, "1")],
            columns=["margin", "value", "unit"])
        _print(frame, args.json, {"case": case.id, "kind": kind})
        return 0
    point = trim(case.params, kind)
    if args.command == "trim":
        _print(point.table(), args.json, {"case": case.id, "kind": kind})
    elif args.command == "modes":
        _print(modes_table(modes(point)), args.json, {"case": case.id, "kind": kind})
    else:
        sys_ = linearize(point)
        if args.out:
            np.savez(args.out, A=sys_.A, B=sys_.B, C=sys_.C, D=sys_.D,
                     states=sys_.state_labels, inputs=sys_.input_labels,
                     outputs=sys_.output_labels)
        import pandas as pd
        lam = np.linalg.eigvals(sys_.A)
        frame = pd.DataFrame({"eigenvalue": lam})
        _print(frame, args.json, {"case": case.id, "kind": kind, "states": sys_.nstates,
                                  "inputs": sys_.ninputs, "outputs": sys_.noutputs})
    return 0
