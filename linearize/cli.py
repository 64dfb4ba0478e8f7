"""The ``parafmu trim | linearize | modes | sweep`` subcommands (on a case file)."""

from __future__ import annotations

import json
import math
import sys

import numpy as np

from parafmu.model.choices import AeroAngle


def default_kind(params) -> str:
    """The trim a case suggests: maypole (orbit rate), flyout (geometric trim angle, or
    a wind-angle trim angle with canopies that start apart), glide (a wind-angle trim
    angle with one canopy or canopies on one another), else vertical descent."""
    chute = params.chutes[0]
    if chute.init_azimuth_rate:
        return "maypole"
    if chute.alpha_trim and params.aero.angle == AeroAngle.GEOMETRIC:
        return "flyout"
    if chute.alpha_trim:
        apart = params.n_chutes > 1 and (
            any(c.init_flyout > 0.0 for c in params.chutes)
            and len({round(math.fmod(c.init_azimuth, 2 * math.pi), 9)
                     for c in params.chutes}) > 1)
        return "flyout" if apart else "glide"
    return "descent"


def sweep_values(text: str) -> np.ndarray:
    """The C_N_alphadot values of ``sweep --values FROM:TO:COUNT``.

    Raises
    ------
    ValueError
        Saying the accepted form, with an example.
    """
    form = ("accepted FROM:TO:COUNT, two numbers and a whole number of values >= 1, "
            "e.g. --values=-0.2:0.4:13 (13 values from -0.2 to 0.4)")
    parts = text.split(":")
    if len(parts) != 3:
        raise ValueError(f"--values {text!r}: {len(parts)} part{'s' if len(parts) != 1 else ''}"
                         f" separated by ':'; {form}")
    try:
        start, stop = float(parts[0]), float(parts[1])
    except ValueError:
        raise ValueError(f"--values {text!r}: FROM and TO must be numbers; {form}") from None
    if not (math.isfinite(start) and math.isfinite(stop)):
        raise ValueError(f"--values {text!r}: FROM and TO must be finite; {form}")
    try:
        count = int(parts[2])
    except ValueError:
        count = 0
    if count < 1:
        raise ValueError(f"--values {text!r}: COUNT = {parts[2]!r} must be a whole number "
                         f">= 1; {form}")
    values = np.linspace(start, stop, count)
    # a grid point meant as zero comes out a rounding away from it (-0.2:0.4:13 gives
    # 2.8e-17): it is zero
    values[np.abs(values) <= 1e-12 * max(abs(start), abs(stop))] = 0.0
    return values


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
        p.add_argument("--tolerance", type=float, default=None,
                       help="largest accepted trim residual, relative to each body's "
                            "force scale (default 1e-9)")
        p.add_argument("--stage", type=int, default=None,
                       help="the configuration of canopies that inflate or reef: reefed "
                            "stage K (1 .. the most reef_stages + 1, the last full open); "
                            "default full open")
        if name == "linearize":
            p.add_argument("--out", help="write A, B, C, D and the signal names (.npz)")
        if name == "sweep":
            p.add_argument("--values", default="-0.2:0.4:13",
                           help="C_N_alphadot values FROM:TO:COUNT (default -0.2:0.4:13; "
                                "write --values=FROM:TO:COUNT when FROM is negative)")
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
    from .trim import TrimError
    try:
        return _command(args)
    except TrimError as exc:       # no trim within the tolerance: said, exit status 1
        print(f"parafmu {args.command}: {exc}", file=sys.stderr)
        return 1


def _command(args) -> int:
    from parafmu.model.cases import load_case

    from .modes import linearize, modes, modes_table
    from .trim import TOLERANCE, TrimError, trim

    from .configuration import configured

    case = load_case(args.case)
    kind = args.kind or default_kind(case.params)
    tolerance = TOLERANCE if args.tolerance is None else args.tolerance
    try:
        configuration = configured(case.params, args.stage)[1]
    except ValueError as exc:
        print(f"parafmu {args.command}: --stage: {exc}", file=sys.stderr)
        return 2
    if args.command == "sweep":
        from .sweep import find_neutral, sweep, sweep_figure
        table = sweep(case.params, sweep_values(args.values), kind, tolerance=tolerance,
                      stage=args.stage)
        if args.figure:
            sweep_figure(table, args.figure)
        try:
            neutral = find_neutral(case.params, kind, tolerance=tolerance, stage=args.stage)
            extra = {"neutral_CN_alphadot": neutral.value, "neutral_mode": neutral.mode,
                     "unstable": f"{neutral.unstable_side} the neutral value",
                     "design": "stable" if neutral.design_stable else "unstable"}
        except (ValueError, TrimError) as exc:   # none within the scan, or a trim fails
            extra = {"neutral_CN_alphadot": None, "neutral_search": str(exc)}
        extra["configuration"] = configuration
        _print(table.drop(columns=["pattern"]), args.json, extra)
        return 0
    if args.command == "margins":
        import pandas as pd
        from .margins import margins
        m = margins(case.params, kind, tolerance=tolerance, stage=args.stage)
        frame = pd.DataFrame([
            ("gain margin (every C_N_alpha and C_N_alphadot scaled)", m.gain_margin,
             "factor"),
            ("phase margin", m.phase_margin, "deg"),
            ("crossover frequency", m.crossover, "rad/s"),
            ("delay margin (tolerable aerodynamic lag)", m.delay_margin, "s"),
            ("C_N_alpha limit (a pole unstable below)", m.cn_alpha_limit, "1/rad"),
            ("C_N_alphadot limit (a mode unstable beyond)", m.cn_alphadot_limit, "1")],
            columns=["margin", "value", "unit"])
        extra = {"case": case.id, "kind": kind, "configuration": configuration}
        for label, mode in (("gain margin mode", m.gain_margin_mode),
                            ("C_N_alpha limit mode", m.cn_alpha_mode),
                            ("C_N_alphadot limit mode", m.cn_alphadot_mode)):
            if mode:
                extra[label] = mode
        if m.failures:
            extra["not found"] = m.failures
        _print(frame, args.json, extra)
        return 0
    point = trim(case.params, kind, tolerance=tolerance, stage=args.stage)
    said = {"case": case.id, "kind": kind, "configuration": configuration}
    if args.command == "trim":
        _print(point.table(), args.json, said)
    elif args.command == "modes":
        _print(modes_table(modes(point)), args.json, said)
    else:
        sys_ = linearize(point)
        if args.out:
            np.savez(args.out, A=sys_.A, B=sys_.B, C=sys_.C, D=sys_.D,
                     states=sys_.state_labels, inputs=sys_.input_labels,
                     outputs=sys_.output_labels)
        import pandas as pd
        lam = np.linalg.eigvals(sys_.A)
        frame = pd.DataFrame({"eigenvalue": lam})
        _print(frame, args.json, {**said, "states": sys_.nstates,
                                  "inputs": sys_.ninputs, "outputs": sys_.noutputs})
    return 0
