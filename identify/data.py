"""Drop-test data: measured signals on their own sample times, read from and written to CSV.

A test file is CSV with a ``time`` column [s] and one column per measured signal, named
by the FMU's output names (``capsule.v_d``, ``chute[1].r_e``, ``chute[1].tension``; the
list is :func:`parafmu.model.outputs.output_names`). Headers are ``name`` (SI) or
``name [unit]`` in any unit pint knows with the signal's dimension (``capsule.v_d
[ft/s]``, ``chute[1].flyout [deg]``, ``time [ms]``). Each sensor keeps its own sample
rate: a cell is empty or ``nan`` where the sensor has no sample at that time.

Inside, a test is a :class:`TestData`: the time column and, per signal, its values in
SI (NaN where no sample). Units are converted once, here.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..model.files import atomic_file
from ..model.outputs import output_names
from ..model.parameters import MAX_CHUTES
from ..model.units import UnitError, read

#: A header: the name (no spaces), then optionally ``[unit]``.
_HEADER = re.compile(r"^\s*(?P<name>[^\s\[]+(?:\[\d+\][^\s\[]*)?)\s*(?:\[(?P<unit>[^\]]*)\])?\s*$")


class DataError(ValueError):
    """A test file or a test's signals cannot be used; the message names the file and
    the column."""


def signal_units(n_chutes: int = MAX_CHUTES) -> dict[str, str]:
    """The SI unit of every output an identification may use, by name (``time``: s)."""
    return {"time": "s"} | {name: unit for name, unit, _ in output_names(n_chutes)}


@dataclass
class TestData:
    """One drop test: sample times and measured signals (SI).

    Attributes
    ----------
    time : ndarray, shape (K,)
        Sample times [s], strictly increasing.
    signals : dict of str to ndarray, shape (K,)
        Each measured signal by its FMU output name, in its SI unit; NaN where that
        sensor has no sample.
    source : str
        Where the data came from (a file name), for messages.
    """

    __test__ = False     # not a pytest test class, despite its name

    time: np.ndarray
    signals: dict = field(default_factory=dict)
    source: str = "test data"

    def samples(self, name: str) -> tuple[np.ndarray, np.ndarray]:
        """(times, values) of the samples of one signal (its NaN rows dropped)."""
        values = self.signals[name]
        keep = np.isfinite(values)
        return self.time[keep], values[keep]

    @property
    def names(self) -> list[str]:
        """The measured signals, in column order."""
        return list(self.signals)


def check_signals(test: TestData, n_chutes: int) -> None:
    """Raise :class:`DataError` if a signal is no output of an ``n_chutes`` system or has
    no sample, or the time column is not strictly increasing and finite."""
    known = signal_units(n_chutes)
    if len(test.time) < 2 or not np.all(np.isfinite(test.time)) or np.any(np.diff(test.time) <= 0):
        raise DataError(f"{test.source}: column time: needs at least two finite times, "
                        "strictly increasing")
    if not test.signals:
        raise DataError(f"{test.source}: no signal columns besides time (name them by the "
                        "FMU's outputs, e.g. capsule.v_d)")
    for name, values in test.signals.items():
        if name not in known:
            raise DataError(f"{test.source}: column {name}: not an output of the "
                            f"{n_chutes}-parachute model ({_outputs_hint(n_chutes)})")
        if not np.any(np.isfinite(values)):
            raise DataError(f"{test.source}: column {name}: no samples (all empty or NaN)")


def check_model_signals(test: TestData, params) -> None:
    """Raise :class:`DataError` if a signal is an output the model ``params`` holds at
    zero: a rigid capsule's attitude, rates, aerodynamics or attach loads on a point
    capsule, an attach point or harness leg the case does not have
    (:func:`parafmu.identify.capsule.signal_problem`)."""
    from .capsule import signal_problem
    for name in test.signals:
        problem = signal_problem(params, name)
        if problem:
            raise DataError(f"{test.source}: column {name}: {problem}")


def _outputs_hint(n_chutes: int) -> str:
    names = [name for name, _, _ in output_names(n_chutes)]
    return "accepted: " + ", ".join(names[:6]) + f", … ({len(names)} in all)"


def read_test(path, n_chutes: int = MAX_CHUTES) -> TestData:
    """Read a drop-test CSV file.

    Parameters
    ----------
    path : str or Path
        The CSV file: a ``time`` column and columns named by FMU outputs, headers
        ``name`` (SI) or ``name [unit]``; empty or ``nan`` cells where a sensor has no
        sample.
    n_chutes : int
        The number of parachutes of the model the data is for (names checked against it).

    Returns
    -------
    TestData
        Times and signals in SI.

    Raises
    ------
    DataError
        The file cannot be read; a header is no output name or its unit is unknown or
        of another dimension; a cell is not a number; no time column. The message
        names the file and the column.
    """
    import pandas as pd

    path = Path(path)
    try:
        frame = pd.read_csv(path, dtype=str, keep_default_na=False, skipinitialspace=True)
    except (OSError, UnicodeDecodeError, pd.errors.ParserError, pd.errors.EmptyDataError) as exc:
        raise DataError(f"{path}: cannot be read as CSV ({exc})") from None
    known = signal_units(n_chutes)
    columns: dict[str, np.ndarray] = {}
    for header in frame.columns:
        name, factor = _column(path, str(header), known, n_chutes)
        if name in columns:
            raise DataError(f"{path}: column {name}: given twice")
        columns[name] = _numbers(path, name, frame[header]) * factor
    if "time" not in columns:
        raise DataError(f"{path}: no time column (the first column should be 'time [s]')")
    time = columns.pop("time")
    test = TestData(time, columns, str(path))
    check_signals(test, n_chutes)
    return test


def _column(path: Path, header: str, known: dict, n_chutes: int) -> tuple[str, float]:
    """The signal name of a header and the factor from its unit to SI."""
    match = _HEADER.match(header)
    if not match:
        raise DataError(f"{path}: column {header!r}: expected 'name' or 'name [unit]'")
    name, unit = match.group("name"), match.group("unit")
    if name not in known:
        raise DataError(f"{path}: column {name}: not an output of the {n_chutes}-parachute "
                        f"model ({_outputs_hint(n_chutes)})")
    si = known[name]
    if unit is None or unit.strip() in ("", si):
        return name, 1.0
    try:
        return name, read(f"1 {unit.strip()}", si, f"column {name}").value
    except UnitError as exc:
        raise DataError(f"{path}: {exc}") from None


def _numbers(path: Path, name: str, cells) -> np.ndarray:
    out = np.empty(len(cells))
    for k, cell in enumerate(cells):
        text = cell.strip()
        if text == "" or text.lower() == "nan":
            out[k] = math.nan
            continue
        try:
            out[k] = float(text)
        except ValueError:
            raise DataError(f"{path}: column {name}, row {k + 1}: {text!r} is not a number") from None
        if not math.isfinite(out[k]):
            raise DataError(f"{path}: column {name}, row {k + 1}: {text!r} is not finite")
    return out


def write_test(test: TestData, path) -> Path:
    """Write a test as CSV, headers ``name [SI unit]``, empty cells where no sample; the
    whole file or none (written to a temporary name, then renamed).

    Parameters
    ----------
    test : TestData
    path : str or Path
        The CSV file (its folder must exist).

    Returns
    -------
    Path
        The file written.
    """
    path = Path(path)
    if not path.parent.is_dir():
        raise DataError(f"{path}: the folder {path.parent} does not exist")
    units = signal_units()
    header = ["time [s]"] + [f"{name} [{units[name]}]" for name in test.signals]
    columns = [test.time] + list(test.signals.values())
    with atomic_file(path, "w") as out:
        out.write(",".join(header) + "\n")
        for row in zip(*columns):
            out.write(",".join("" if not math.isfinite(v) else repr(float(v)) for v in row)
                      + "\n")
    return path
