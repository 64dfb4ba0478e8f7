"""Results tables of a run: units, column choice, output interval, CSV and touchdown.

A run's results are a pandas DataFrame: column ``time`` [s] and the FMU's outputs by
their names (``h``, ``capsule.v_d``, ``chute[1].flyout`` …), the unit of each column in
``frame.attrs["units"]``. They are SI, or the report's units (the FMU's display units:
ft, ft/s, ft/s2, lbf, psf, slug/ft3, deg) with :func:`in_units`. CSV files carry the
unit in each header, ``h [ft]``.
"""

from __future__ import annotations

import difflib
import math
import os
from pathlib import Path

import numpy as np

from ..model import report_units
from ..model.report_units import report_unit
from ..model.files import atomic_file

#: The unit systems of the results.
UNIT_SYSTEMS = ("si", "report")
#: SI unit → (report unit, its size in the SI unit): the FMU's display units (the one
#: table, :mod:`parafmu.model.report_units`).
REPORT_UNITS = {unit: report_unit(unit) for unit in report_units.UNITS
                if report_unit(unit)[0] != unit}
#: Relative slack when checking that the interval is a whole number of steps.
_MULTIPLE_RTOL = 1e-9


def output_every(interval, step: float) -> int:
    """The number of communication steps per output row for ``interval`` [s].

    Raises
    ------
    ValueError
        ``interval`` is not a positive multiple of ``step`` (the message gives the
        accepted values).
    """
    if interval is None:
        return 1
    try:
        value = float(interval)
    except (TypeError, ValueError):
        value = math.nan
    examples = ", ".join(f"{k * step:g}" for k in (1, 2, 5, 10))
    accepted = (f"accepted a positive multiple of the case's communication step "
                f"([run] step = {step:g} s), e.g. {examples} s")
    if not math.isfinite(value) or value <= 0.0:
        raise ValueError(f"output interval = {interval!r} s: {accepted}")
    ratio = value / step
    every = round(ratio)
    if every < 1 or abs(ratio - every) > _MULTIPLE_RTOL * ratio:
        lower = max(1, math.floor(ratio)) * step
        raise ValueError(f"output interval = {value:g} s is not a multiple of the "
                         f"communication step {step:g} s (the FMU is stepped by it; "
                         f"{value:g} s would fall between two steps): {accepted}; the "
                         f"nearest below is {lower:g} s")
    return every


def select_columns(columns, available: list[str]) -> list[str]:
    """The output names ``columns`` (a list, or text ``"a,b,c"``) checked against the
    FMU's outputs ``available``; all of them when ``columns`` is None.

    Raises
    ------
    ValueError
        Listing every unknown name, with the nearest known ones and the outputs.
    """
    if columns is None:
        return list(available)
    if isinstance(columns, str):
        columns = columns.split(",")
    wanted = [c.strip() for c in columns if c.strip() and c.strip() != "time"]
    unknown = [c for c in wanted if c not in available]
    if unknown:
        hints = []
        for name in unknown:
            near = difflib.get_close_matches(name, available, n=2, cutoff=0.6)
            hints.append(f"{name!r}" + (f" (did you mean {' or '.join(map(repr, near))}?)"
                                        if near else ""))
        raise ValueError(f"unknown output name{'s' if len(unknown) > 1 else ''}: "
                         f"{', '.join(hints)}; the FMU's outputs are {describe(available)} "
                         "(time is always the first column)")
    if not wanted:
        raise ValueError("no output names given: list them separated by commas, "
                         "e.g. h,capsule.v_d,chute[1].flyout")
    return list(dict.fromkeys(wanted))


def describe(names: list[str]) -> str:
    """The output names in short: the global ones, then the canopy ones once, as
    ``chute[1..N].<name>``."""
    chute = [n for n in names if n.startswith("chute[")]
    n = len({c.split("]")[0] for c in chute})
    per = list(dict.fromkeys(c.split("].", 1)[1] for c in chute))
    shown = [x for x in names if not x.startswith("chute[")]
    shown += [f"chute[1..{n}].{p}" if n > 1 else f"chute[1].{p}" for p in per]
    return ", ".join(shown)


def frame(times, rows, units: dict, params, touched_down: bool):
    """The SI results table of a run (see the module docstring).

    Parameters
    ----------
    times : list of float
        [s]
    rows : list of sequences
        The outputs at each time, in the order of ``units``.
    units : dict
        Output name → SI unit.
    params : parafmu.model.parameters.Parameters
        The run's parameters (the number of canopies).
    touched_down : bool
        The last row is the touchdown: ``attrs["touchdown"]`` is filled.
    """
    import pandas as pd

    table = pd.DataFrame(np.asarray(rows, dtype=float).reshape(len(times), len(units)),
                         columns=list(units))
    table.insert(0, "time", np.asarray(times, dtype=float))
    table.attrs["units"] = {"time": "s", **units}
    table.attrs["n_chutes"] = params.n_chutes
    table.attrs["rigid_capsule"] = params.rigid_capsule
    table.attrs["harness_legs"] = params.harness.legs
    table.attrs["touchdown"] = None
    if touched_down:
        table.attrs["touchdown"] = touchdown(table)
    return table


#: Units of angles: the SI angle units and their degree units.
ANGLE_SYSTEMS = ("rad", "deg")
_ANGLE_UNITS = ("rad", "rad/s", "1/rad")


def in_units(table, system: str, angles: str | None = None):
    """A copy of the results ``table`` in ``system`` (``"si"`` or ``"report"``), its
    angles in ``angles`` (``"rad"`` or ``"deg"``; default the system's own: rad in SI,
    deg in the report's units), so that degrees go with SI lengths too."""
    if system not in UNIT_SYSTEMS:
        raise ValueError(f"units = {system!r}: accepted one of {', '.join(UNIT_SYSTEMS)}")
    if angles is not None and angles not in ANGLE_SYSTEMS:
        raise ValueError(f"angles = {angles!r}: accepted one of {', '.join(ANGLE_SYSTEMS)}")
    angles = angles or ("rad" if system == "si" else "deg")
    out = table.copy()
    out.attrs = {**table.attrs, "units": dict(table.attrs["units"])}
    for name, unit in table.attrs["units"].items():
        convert = (angles == "deg") if unit in _ANGLE_UNITS else system == "report"
        if unit in REPORT_UNITS and convert:
            out[name], out.attrs["units"][name] = report_units.to_report(table[name], unit)
    if table.attrs.get("touchdown"):
        out.attrs["touchdown"] = touchdown(out)
    return out


def select(table, names: list[str]):
    """The results ``table`` with only ``time`` and the columns ``names``."""
    out = table[["time"] + [n for n in names if n != "time"]].copy()
    out.attrs = {**table.attrs,
                 "units": {n: table.attrs["units"][n] for n in out.columns}}
    return out


def touchdown(table) -> dict:
    """The touchdown, from the last row of a results ``table`` (its units).

    Returns
    -------
    dict
        ``time`` [s]; ``altitude`` of the capsule there and its ``altitude_unit``;
        ``speed_unit``, ``angle_unit``; ``bodies``: for the capsule and each canopy
        its ``descent_rate`` (Down velocity), ``horizontal_speed`` and, for a canopy,
        ``flyout`` (riser angle from the vertical); speeds are over the ground; ``swing`` the cluster's mean riser
        angle from the vertical.
    """
    last = table.iloc[-1]
    units = table.attrs["units"]
    bodies = []
    for k in range(table.attrs["n_chutes"] + 1):
        body = "capsule" if k == 0 else f"chute[{k}]"
        bodies.append({
            "body": body,
            "descent_rate": float(last[f"{body}.v_d"]),
            "horizontal_speed": float(math.hypot(last[f"{body}.v_n"], last[f"{body}.v_e"])),
            "flyout": float(last[f"{body}.flyout"]) if k else None})
    return {"time": float(last["time"]), "altitude": float(last["h"]),
            "altitude_unit": units["h"], "speed_unit": units["capsule.v_d"],
            "angle_unit": units["swing"], "bodies": bodies, "swing": float(last["swing"])}


def touchdown_text(td: dict) -> str:
    """The touchdown as lines of text: time, and each body's speeds and angle."""
    speed, angle = td["speed_unit"], td["angle_unit"]
    lines = [f"touchdown at t = {td['time']:.6f} s (capsule altitude "
             f"{td['altitude']:.6g} {td['altitude_unit']})",
             f"  {'body':<10} {f'descent rate [{speed}]':>20} "
             f"{f'horizontal speed [{speed}]':>24} {f'flyout angle [{angle}]':>20}"]
    for b in td["bodies"]:
        flyout = "" if b["flyout"] is None else f"{b['flyout']:.4f}"
        lines.append(f"  {b['body']:<10} {b['descent_rate']:>20.4f} "
                     f"{b['horizontal_speed']:>24.4f} {flyout:>20}")
    lines.append(f"  swing angle of the cluster (mean riser from the vertical): "
                 f"{td['swing']:.4f} {angle}")
    return "\n".join(lines)


def check_folder(path, what: str) -> Path:
    """``path`` as a Path whose folder exists, or ValueError naming the folder."""
    target = Path(path)
    folder = target.parent
    if not folder.is_dir():
        raise ValueError(f"{what} {target}: the folder {folder}{os.sep} does not exist "
                         f"(create it first: mkdir -p {folder})")
    if target.is_dir():
        raise ValueError(f"{what} {target} is a folder: give a file name")
    return target


def write_csv(table, path) -> Path:
    """Write ``table`` as CSV, headers ``name [unit]``; a whole file or none."""
    target = check_folder(path, "CSV file")
    units = table.attrs["units"]
    header = [f"{name} [{units[name]}]" for name in table.columns]
    with atomic_file(target, "w", newline="") as out:
        table.to_csv(out, index=False, header=header)   # shortest round-trip digits
    return target
