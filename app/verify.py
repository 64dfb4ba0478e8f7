"""``parafmu verify``: every case through the built FMU, against its reference.

For each case file: build (once per parachute count) and run the FMU with fmpy, compare
the compared outputs with the analytic reference (relative to each history's largest
magnitude), compute the stated figures in the stated units, and write
``report/<case>.png`` and ``report/summary.md`` (+ ``summary.json``).
"""

from __future__ import annotations

import json
import time
from pathlib import Path

from ..model import references
from ..model.cases import case_files, load_case
from ..model.units import convert
from .figures import figure, relative_errors
from .report import case_figure
from .runner import run_case_fmu


def verify_case(case, fmu) -> dict:
    """Run one case and return its comparison (errors, figures, pass/fail)."""
    from ..fmu_src.build import variable_units

    result = run_case_fmu(case, fmu)
    reference = references.histories(case, result["time"])
    names = list(case.reference["compare"])
    errors = relative_errors(result, reference, names, case.reference.get("metric", "magnitude"))
    tolerance = float(case.reference.get("tolerance", 1e-4))
    figures = []
    for e in case.expected:
        value_si, unit_si = figure(e.figure, result, case.params)
        value = convert(value_si, unit_si, e.unit)
        figures.append({"name": e.name, "description": e.description, "stated": e.stated,
                        "appendix": e.appendix, "note": e.note,
                        "computed": value, "unit": e.unit, "tolerance": e.tolerance,
                        "ok": abs(value - e.value) <= e.tolerance})
    ok = all(err <= tolerance for err in errors.values()) and all(f["ok"] for f in figures)
    return {"case": case, "result": result, "reference": reference, "errors": errors,
            "tolerance": tolerance, "figures": figures, "ok": ok,
            "units": variable_units(case.params.n_chutes)}


def verify(cases=None, fmu=None, report_dir="report", progress=print) -> int:
    """Verify ``cases`` (default all shipped); returns 0 when every case passes."""
    from ..fmu_src.build import build_fmu

    paths = [Path(c) for c in cases] if cases else case_files()
    loaded = [load_case(p) for p in paths]
    report = Path(report_dir)
    report.mkdir(parents=True, exist_ok=True)
    fmus = {}
    rows = []
    for k, case in enumerate(loaded, 1):
        n = case.params.n_chutes
        if fmu:
            fmus[n] = Path(fmu)
        elif n not in fmus:
            fmus[n] = build_fmu(Path("dist") / f"chutes{n}" if n != 2 else "dist",
                                chutes=n, progress=progress)
        start = time.perf_counter()
        progress(f"[{k}/{len(loaded)}] {case.id}: {case.title} ...")
        row = verify_case(case, fmus[n])
        case_figure(case, row["result"], row["reference"], row["errors"], row["units"],
                    report / f"{case.id}.png")
        worst = max(row["errors"].values())
        progress(f"[{k}/{len(loaded)}] {case.id}: {'ok' if row['ok'] else 'FAILED'} "
                 f"(max rel. error {worst:.1e}, {time.perf_counter() - start:.1f} s)")
        rows.append(row)
    _write_summary(rows, report)
    failed = [r["case"].id for r in rows if not r["ok"]]
    progress(f"report written to {report}/summary.md; "
             + (f"FAILED: {', '.join(failed)}" if failed else f"all {len(rows)} cases pass"))
    return 1 if failed else 0


def _write_summary(rows, report: Path) -> None:
    lines = ["# parafmu verification report", "",
             "Every case run through the built FMU with fmpy and compared with its "
             "independent reference. History errors are max |FMU − reference| over the "
             "run, relative to the history's largest magnitude; stated figures are "
             "reproduced to the digits the appendix states.", "",
             "## Histories", "", "| case | appendix | output | max rel. error | tolerance | |",
             "|---|---|---|---|---|---|"]
    for r in rows:
        c = r["case"]
        for name, err in r["errors"].items():
            mark = "ok" if err <= r["tolerance"] else "**FAIL**"
            lines.append(f"| {c.id} | {c.meta.get('appendix', '')} | `{name}` | {err:.2e} | "
                         f"{r['tolerance']:.0e} | {mark} |")
    lines += ["", "## Stated figures", "",
              "| case | figure | expected | computed | tolerance | | appendix states |",
              "|---|---|---|---|---|---|---|"]
    notes = []
    for r in rows:
        for f in r["figures"]:
            appendix = f["appendix"] or "(same)"
            if f["note"]:
                notes.append(f"- {r['case'].id}, {f['description']}: {f['note']}")
                appendix += f" [{len(notes)}]"
            lines.append(f"| {r['case'].id} | {f['description']} | {f['stated']} | "
                         f"{f['computed']:.6g}{'' if f['unit'] == '1' else ' ' + f['unit']} | ±{f['tolerance']:g} | "
                         f"{'ok' if f['ok'] else '**FAIL**'} | {appendix} |")
    if notes:
        lines += [""] + [f"[{k}] {n[2:]}" for k, n in enumerate(notes, 1)]
    lines += ["", "## Figures", ""]
    for r in rows:
        c = r["case"]
        lines += [f"### {c.id} — {c.title}", "", f"![{c.id}]({c.id}.png)", ""]
        for note in c.meta.get("assumptions", []):
            lines.append(f"- {note}")
        lines.append("")
    (report / "summary.md").write_text("\n".join(lines), encoding="utf-8")
    data = [{"case": r["case"].id, "ok": r["ok"], "errors": r["errors"],
             "figures": r["figures"]} for r in rows]
    (report / "summary.json").write_text(json.dumps(data, indent=1), encoding="utf-8")
