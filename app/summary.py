"""``report/summary.md`` (and ``summary.json``): the verification tables, every number
with its unit, and the cases' notes with the figures they quote computed from the run.

A case's note or assumption may quote a figure of the run as ``{name:format unit}``,
e.g. ``{swing_e_peak:.0f deg}``: ``name`` is a figure of :data:`.figures.FIGURES`,
``format`` a Python format spec, ``unit`` the unit printed. The report writes the
figure the run gives (``21 deg``), so the text cannot drift from the run.
"""

from __future__ import annotations

import json
import re
from pathlib import Path

import numpy as np

from ..model.units import convert
from .figures import FIGURES, error_basis, figure, history
from .labels import describe, display_unit, to_report

QUOTE = re.compile(r"\{(\w+):([^{}\s]*)\s+([^{}]+)\}")


def case_texts(case) -> list[tuple[str, str]]:
    """(where, text) of every note and assumption of ``case`` that the report prints."""
    texts = [(f"[meta] assumptions[{k + 1}]", text)
             for k, text in enumerate(case.meta.get("assumptions", []))]
    texts += [(f"[expected.{e.name}] note", e.note) for e in case.expected if e.note]
    return texts


def check_quotes(case) -> None:
    """Check that every ``{name:format unit}`` in ``case``'s texts names a known figure
    in a unit of its dimension, before any run.

    Raises
    ------
    ValueError
        Naming the case file, the text and the quote.
    """
    for where, text in case_texts(case):
        for match in QUOTE.finditer(text):
            name, spec, unit = match.groups()
            prefix = f"{case.path.name}: {where}: {match.group(0)}"
            if name not in FIGURES:
                raise ValueError(f"{prefix}: unknown figure {name!r} "
                                 f"(known: {', '.join(sorted(FIGURES))})")
            si_unit = FIGURES[name][1]
            try:
                convert(1.0, si_unit, unit)
                format(1.0, spec)
            except Exception as exc:   # pint and format raise several kinds
                raise ValueError(f"{prefix}: cannot show {name} (SI unit {si_unit}) "
                                 f"as {spec!r} {unit!r}: {exc}") from None


def quote_figures(text: str, result, params) -> str:
    """``text`` with each ``{name:format unit}`` replaced by the figure of the run."""
    def value(match):
        name, spec, unit = match.groups()
        value_si, si_unit = figure(name, result, params)
        return f"{format(convert(value_si, si_unit, unit), spec)} {unit}"
    return QUOTE.sub(value, text)


def write_summary(rows, report: Path) -> None:
    """Write ``summary.md`` and ``summary.json`` for the verified ``rows`` (dicts of
    :func:`.verify.verify_case`) into the folder ``report``."""
    lines = ["# parafmu verification report", "",
             "Every case run through the built FMU with fmpy and compared with its "
             "independent reference. A history's error is max |FMU − reference| over the "
             "run; its relative error divides that by the error scale (the reference "
             "history's largest magnitude, or its half amplitude for the oscillation "
             "cases). Stated figures are reproduced to the digits the appendix states. "
             "Relative errors and tolerances are dimensionless (–).", "",
             "## Histories", "",
             "| case | appendix | output | unit | max \\|FMU − ref.\\| | error scale | "
             "max rel. error [–] | tolerance [–] | |",
             "|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        c = r["case"]
        metric = c.reference.get("metric", "magnitude")
        for name, err in r["errors"].items():
            q = describe(name)
            ref = np.asarray(r["reference"][name])
            largest = to_report(np.max(np.abs(history(r["result"], name) - ref)), q.si_unit)[0]
            scale, basis = error_basis(ref, metric)
            scale = to_report(scale, q.si_unit)[0]
            mark = "ok" if err <= r["tolerance"] else "**FAIL**"
            lines.append(f"| {c.id} | {c.meta.get('appendix', '')} | {q.label} (`{name}`) | "
                         f"{q.shown_unit} | {largest:.2e} | {scale:.5g} ({basis}) | {err:.2e} | "
                         f"{r['tolerance']:.0e} | {mark} |")
    lines += ["", "## Stated figures", "",
              "| case | figure | unit | expected | computed | tolerance | | appendix states |",
              "|---|---|---|---|---|---|---|---|"]
    notes = []
    for r in rows:
        c = r["case"]
        for f in r["figures"]:
            appendix = f["appendix"] or "(same)"
            if f["note"]:
                notes.append(f"{c.id}, {f['description']}: "
                             f"{quote_figures(f['note'], r['result'], c.params)}")
                appendix += f" [{len(notes)}]"
            expected = f["stated"].split(maxsplit=1)[0]
            lines.append(f"| {c.id} | {f['description']} | {display_unit(f['unit'])} | {expected} | "
                         f"{f['computed']:.6g} | ±{f['tolerance']:g} | "
                         f"{'ok' if f['ok'] else '**FAIL**'} | {appendix} |")
    if notes:
        lines += [""] + [f"[{k}] {n}" for k, n in enumerate(notes, 1)]
    lines += ["", "## Figures", "",
              "Each panel: FMU and reference above, FMU − reference below in the same unit; "
              "the shaded band is the accepted error (tolerance × error scale) where it "
              "fits the panel, and shades the whole panel where the error is far smaller. "
              "Long oscillations: the whole run as the range over one period, beside the "
              "first and last periods.", ""]
    for r in rows:
        c = r["case"]
        lines += [f"### {c.id} — {c.title}", "", f"![{c.id}]({c.id}.png)", ""]
        for note in c.meta.get("assumptions", []):
            lines.append(f"- {quote_figures(note, r['result'], c.params)}")
        lines.append("")
    (report / "summary.md").write_text("\n".join(lines), encoding="utf-8")
    data = [{"case": r["case"].id, "ok": r["ok"], "errors": r["errors"],
             "figures": r["figures"]} for r in rows]
    (report / "summary.json").write_text(json.dumps(data, indent=1), encoding="utf-8")
