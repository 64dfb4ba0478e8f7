"""The ``parafmu simulate-test`` and ``parafmu identify`` subcommands.

    parafmu simulate-test CASE --noise NOISE --seed S [--turbulence SIGMA_W]
                          [--fmu FILE] --out TEST.csv
    parafmu identify TEST.csv [TEST2.csv ...] --case CASE [--case CASE2 ...]
                     --free chute.CN_alpha,chute.CA,...
                     [--method oe|ee] [--start auto|ee|case] [--bounds NAME=LO:HI,...]
                     [--turbulence SIGMA_W] [--json] [--report DIR]
"""

from __future__ import annotations

import json
import math
import sys
import time
from pathlib import Path


def turbulence_intensity(text: str) -> float:
    """``--turbulence``: σ_w as a number [m/s] or a quantity (``"3 ft/s"``).

    Raises
    ------
    ValueError
        Not a speed, or negative.
    """
    from ..model.units import read
    try:
        value = float(text)
    except ValueError:
        value = read(text, "m/s", "--turbulence").value
    if not (math.isfinite(value) and value >= 0.0):
        raise ValueError(f"--turbulence {text!r}: must be a finite speed >= 0 (sigma_w, m/s)")
    return value


def parse_bounds(text: str | None) -> dict:
    """``--bounds NAME=LOW:HIGH,...`` [SI] as {name: (low, high)}.

    Raises
    ------
    ValueError
        Saying the accepted form, with an example.
    """
    form = "accepted NAME=LOW:HIGH[,NAME=LOW:HIGH...] in SI, e.g. chute.CA=0.5:1.2"
    out = {}
    for part in (text or "").split(","):
        if not part.strip():
            continue
        name, eq, span = part.partition("=")
        low, colon, high = span.partition(":")
        try:
            pair = (float(low), float(high))
        except ValueError:
            pair = None
        if not (eq and colon and pair and all(map(math.isfinite, pair))):
            raise ValueError(f"--bounds {part.strip()!r}: {form}")
        out[name.strip()] = pair
    return out


def _simulate_test(args) -> int:
    from ..model.cases import load_case
    from .data import write_test
    from .noise import read_noise, sample_every
    from .synthetic import simulate_test

    case = load_case(args.case)
    sensors = read_noise(args.noise, case.params.n_chutes)
    for sensor in sensors:            # said before the run
        sample_every(sensor, case.step)
    out = Path(args.out)
    if not out.parent.is_dir():
        raise ValueError(f"--out {out}: the folder {out.parent} does not exist")
    sigma = turbulence_intensity(args.turbulence) if args.turbulence is not None else 0.0
    test = simulate_test(case, sensors, args.seed, turbulence=sigma, fmu=args.fmu)
    write_test(test, out)
    print(f"{case.id}: {len(sensors)} signals, {len(test.time)} rows to "
          f"t = {test.time[-1]:.6g} s (seed {args.seed}"
          + (f", Dryden sigma_w = {sigma:g} m/s" if sigma else "") + f") written to {out}")
    return 0


def _identify(args) -> int:
    from ..model.cases import load_case
    from .api import identify, identify_tests
    from .data import read_test
    from .experiments import joined
    from .response import ModelRunError

    if len(args.case) not in (1, len(args.test)):
        raise ValueError(f"--case given {len(args.case)} times for {len(args.test)} tests: "
                         "give it once (one model for all) or once per test, in order")
    cases = [load_case(c) for c in args.case]
    cases = cases * len(args.test) if len(cases) == 1 else cases
    tests = [read_test(t, c.params.n_chutes) for t, c in zip(args.test, cases)]
    several = len(tests) > 1
    if several and args.method != "oe":
        raise ValueError("--method ee: equation error takes one test; several tests are "
                         "identified by output error (--method oe)")
    if several and args.turbulence is not None:
        raise ValueError("--turbulence: bounds under turbulence take one test")
    free = [name.strip() for name in args.free.split(",") if name.strip()]
    bounds = parse_bounds(args.bounds)
    report = Path(args.report) if args.report else None
    if report is not None and report.exists() and not report.is_dir():
        raise ValueError(f"--report {report}: exists and is not a folder")
    progress = None if args.json else (lambda line: print(line, file=sys.stderr))
    begin = time.perf_counter()
    try:
        if several:
            est = identify_tests(tests, cases, free, bounds=bounds, executor=args.executor,
                                 progress=progress)
        else:
            sigma = turbulence_intensity(args.turbulence) if args.turbulence is not None else 0.0
            est = identify(tests[0], cases[0], free, method=args.method, start=args.start,
                           bounds=bounds, executor=args.executor, turbulence=sigma,
                           progress=progress)
    except ModelRunError as exc:
        raise ValueError(f"the model cannot run: {exc}") from None
    seconds = time.perf_counter() - begin
    for warning in est.warnings:
        print(f"parafmu identify: warning: {warning}", file=sys.stderr)
    label = " + ".join(c.id for c in cases) if several else cases[0].id
    if args.json:
        print(json.dumps(est.as_dict(), indent=2))
    else:
        print(table_text(est, label, args.method, seconds, cases[0].params))
    if report is not None:
        from .report import write_report
        written = write_report(est, joined(tests) if several else tests[0], report,
                               title=f"{label}: {cases[0].title}", params=cases[0].params,
                               method=args.method, seconds=seconds)
        print(f"report written to {written}", file=sys.stderr if args.json else sys.stdout)
    return 0 if est.converged else 1


def table_text(est, case_id: str, method: str, seconds: float, params=None) -> str:
    """The printed summary of an estimate: parameters, correlations, residuals, and
    (``params`` given: the model identified) what its C_N_alphadot multiplies."""
    how = ("output error" if method == "oe" else "equation error")
    state = (f"converged in {est.iterations} iterations" if est.converged
             else f"NOT converged: {est.reason}")
    lines = [f"{case_id}: {how}, {state} ({est.runs} model runs, {seconds:.2f} s)",
             f"std: {est.bounds}", ""]
    width = max(len(n) for n in est.names + ["parameter"])
    lines.append(f"{'parameter':<{width}}  {'estimate':>12}  {'std':>10}  {'std %':>7}  "
                 f"{'CRB white':>10}  unit")
    for n, v, s, c, u in zip(est.names, est.values, est.std, est.crb, est.units):
        rel = f"{100 * s / abs(v):7.3f}" if v else "      -"
        lines.append(f"{n:<{width}}  {v:12.6g}  {s:10.3g}  {rel}  {c:10.3g}  {u}")
    if len(est.names) > 1:
        lines += ["", "correlation"]
        for n, row in zip(est.names, est.correlation):
            lines.append(f"{n:<{width}}  " + "  ".join(f"{x:+6.3f}" for x in row))
    lines += ["", "residual RMS (SI)"]
    for n, r in est.residual_rms.items():
        lines.append(f"  {n:<16} {r:.4g}")
    if params is not None:
        from .report import alphadot_text
        lines += ["", f"C_N_alphadot: {alphadot_text(params)}"]
    return "\n".join(lines)


def add_parsers(sub) -> None:
    """Register ``simulate-test`` and ``identify`` on an argparse subparsers object."""
    p = sub.add_parser("simulate-test", help="a synthetic drop test: a case through the "
                                             "FMU, sampled by noisy sensors")
    p.add_argument("case", help="case file (TOML)")
    p.add_argument("--noise", required=True,
                   help="noise file (TOML: per signal sigma, rate, bias)")
    p.add_argument("--seed", type=int, required=True, help="seed of the noise and turbulence")
    p.add_argument("--turbulence", metavar="SIGMA_W",
                   help="Dryden turbulence of vertical intensity sigma_w (m/s, or with a "
                        "unit: '3 ft/s') through the FMU's wind inputs")
    p.add_argument("--fmu", help="FMU to run (default: build one into dist/chutesN)")
    p.add_argument("--out", required=True, help="test CSV to write (headers 'name [unit]')")
    p.set_defaults(func=_simulate_test)
    p = sub.add_parser("identify", help="estimate model parameters from a drop test")
    p.add_argument("test", nargs="+",
                   help="drop-test CSV (time and FMU output columns); several are "
                        "identified together (the system's parameters shared; init.*, "
                        "chute.init_*, windfield.*, atmosphere.* and bias.* each test's "
                        "own, named NAME@k)")
    p.add_argument("--case", required=True, action="append",
                   help="case file of the model (TOML): once for all tests, or once per "
                        "test in order (each drop's initial state)")
    p.add_argument("--free", required=True, metavar="A,B,...",
                   help="free parameters: chute.X (all canopies), chute[i].X, group.X "
                        "(e.g. init.v_e, capsule.inertia_yy), TABLE[k].COLUMN (e.g. "
                        "capsule.attach[1].z), bias.SIGNAL")
    p.add_argument("--method", choices=("oe", "ee"), default="oe",
                   help="oe: output-error maximum likelihood (default); ee: equation error")
    p.add_argument("--start", choices=("auto", "ee", "case"), default="auto",
                   help="output error's start values: equation error where it applies "
                        "(auto, the default), ee, or the case's values")
    p.add_argument("--bounds", metavar="NAME=LOW:HIGH,...",
                   help="narrow free parameters' ranges [SI] (default: their declared "
                        "accepted ranges), e.g. chute.CA=0.5:1.2")
    p.add_argument("--executor", choices=("threads", "processes", "serial"),
                   default="serial", help="where the sensitivity runs go (default serial: "
                        "fastest in benchmarks/identify_bench.py, the runs being 7 ms)")
    p.add_argument("--turbulence", metavar="SIGMA_W",
                   help="the test flew through Dryden turbulence of vertical intensity "
                        "sigma_w (m/s, or with a unit): the bounds include the response "
                        "to it, from 32 histories run through the model")
    p.add_argument("--json", action="store_true", help="print the estimates as JSON (SI)")
    p.add_argument("--report", metavar="DIR", help="write figures and a Markdown summary")
    p.set_defaults(func=_identify)
