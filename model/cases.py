"""Case files: one TOML file per verification case, in the report's units.

A case file has these tables (every key optional unless said):

``[meta]`` (required)
    ``id``, ``title``, ``appendix``, ``source``, ``assumptions`` (list of strings: what
    the appendix does not state and this case chooses), ``figures`` (list of strings).
``[system]``
    ``chutes``: number of parachutes (default 2).
``[capsule]``, ``[atmosphere]``, ``[aero]``, ``[riser]``, ``[windfield]``, ``[init]``,
``[solver]``
    Parameters by their field names (see :mod:`.parameters`), e.g.
    ``mass = "20862.9 lb"``; quantities as strings with units, dimensionless numbers
    plain, enumerations by name (``model = "exponential"``). ``windfield.profile`` is
    a list of rows ``["h", "n", "e", "d"]`` with units, ``aero.table`` a list of rows
    ``["alpha", C_A, C_N]``.
``[chute]``, ``[chute.1]``, ``[chute.2]`` …
    Per-parachute parameters: ``[chute]`` applies to all, ``[chute.<i>]`` to one. A
    canopy's size is ``area`` (S0) or ``D0`` (D0 = sqrt(4 S0/pi)): give either; both
    must agree to 0.1 %.
``[run]`` (required)
    ``stop_time``, ``step`` (the communication step).
``[reference]``
    ``kind`` (a function of :mod:`.references`), ``compare`` (output names compared
    with it), ``tolerance``, and ``metric``: ``magnitude`` (default: the error
    relative to the history's largest magnitude) or ``amplitude`` (relative to the
    half peak-to-peak amplitude of the motion; constant histories fall back to
    magnitude).
``[expected.<name>]``
    A stated figure: ``figure`` (what is computed, see ``app/figures``), ``value``
    (with unit, as the report states it), ``description``; optional ``tolerance``
    (with unit) — by default half a unit of the last digit stated — and, where the
    physics gives another number than the appendix states, ``appendix`` (its figure)
    and ``note`` (why).

Unknown tables and keys, and values out of range, raise :class:`CaseError` naming the
key (``cases/case01.toml: [chute] aera: unknown key``).
"""

from __future__ import annotations

import tomllib
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import Any

from .parameters import GROUPS, TABLES, ChuteParameters, ParameterError, Parameters
from .units import decimals_tolerance, parse

_META_KEYS = {"id", "title", "appendix", "source", "assumptions", "figures"}
_RUN_KEYS = {"stop_time", "step"}
_REFERENCE_KEYS = {"kind", "compare", "tolerance", "metric"}
_EXPECTED_KEYS = {"figure", "value", "description", "tolerance", "appendix", "note"}
_TOP_KEYS = {"meta", "system", "chute", "run", "reference", "expected"} | set(GROUPS)


class CaseError(ValueError):
    """A case file is malformed; the message names the file and the key."""


@dataclass(frozen=True)
class Expected:
    """A figure the report states, to be reproduced."""

    name: str
    figure: str
    stated: str
    value: float          # in the stated unit
    unit: str
    tolerance: float      # in the stated unit
    description: str = ""
    appendix: str = ""    # the appendix's own figure, where the physics gives another
    note: str = ""


@dataclass(frozen=True)
class Case:
    """A loaded case: parameters, run settings, reference and stated figures."""

    path: Path
    meta: dict
    params: Parameters
    stop_time: float
    step: float
    reference: dict = field(default_factory=dict)
    expected: tuple = ()

    @property
    def id(self) -> str:
        return self.meta["id"]

    @property
    def title(self) -> str:
        return self.meta.get("title", "")


def load_case(path) -> Case:
    """Read and validate a case file.

    Parameters
    ----------
    path : str or Path
        The case file (TOML, the report's units; the format is in the module text).

    Returns
    -------
    Case
        Its ``params`` (SI, validated), run settings (``stop_time``, ``step`` [s]),
        reference and stated figures.

    Raises
    ------
    CaseError
        The file cannot be read, has an unknown table or key, or a value out of range.
    """
    path = Path(path)
    try:
        data = tomllib.loads(path.read_text(encoding="utf-8"))
    except (OSError, tomllib.TOMLDecodeError) as exc:
        raise CaseError(f"{path}: {exc}") from None
    try:
        return _build(path, data)
    except ParameterError as exc:
        raise CaseError(f"{path}: {exc}") from None
    except ValueError as exc:
        if isinstance(exc, CaseError):
            raise
        raise CaseError(f"{path}: {exc}") from None


def _unknown(where: str, keys, allowed) -> None:
    extra = sorted(set(keys) - set(allowed))
    if extra:
        raise CaseError(f"{where} {extra[0]}: unknown key (accepted: {', '.join(sorted(allowed))})")


def _group_values(where: str, table: dict, cls) -> dict:
    """Convert a table of one parameter group to SI field values."""
    declared = {name: meta for name, meta, _ in cls.declared()}
    tables = _TABLES.get(cls, {})
    _unknown(where, table, set(declared) | set(tables))
    values = {}
    for key, raw in table.items():
        name = f"{where} {key}"
        if key in tables:
            if not isinstance(raw, list):
                raise CaseError(f"{name}: expected a list of rows")
            values[key] = tuple(_table_row(f"{name}[{k + 1}]", row, tables[key])
                                for k, row in enumerate(raw))
            continue
        meta = declared[key]
        if meta["kind"] == "real":
            values[key] = parse(raw, meta["unit"], name)
        else:
            values[key] = raw
    return values


#: Table-valued keys: group → key → units of the columns (from :data:`TABLES`).
_TABLES = {}
for _name, (_, _columns) in TABLES.items():
    _prefix, _key = _name.split(".")
    _TABLES.setdefault(GROUPS[_prefix], {})[_key] = tuple(u for _, u, _ in _columns)


def _table_row(name: str, row, units) -> tuple:
    if not isinstance(row, list) or len(row) != len(units):
        raise CaseError(f"{name}: expected a row of {len(units)} values ({', '.join(units)})")
    return tuple(parse(v, u, name) for v, u in zip(row, units))


def _build(path: Path, data: dict) -> Case:
    _unknown(f"{path.name}:", data, _TOP_KEYS)
    if "meta" not in data or "id" not in data["meta"]:
        raise CaseError(f"{path.name}: [meta] id is required")
    meta = data["meta"]
    _unknown(f"{path.name}: [meta]", meta, _META_KEYS)
    system = data.get("system", {})
    _unknown(f"{path.name}: [system]", system, {"chutes"})
    n = system.get("chutes", 2)
    if not isinstance(n, int) or isinstance(n, bool) or not 1 <= n <= 16:
        raise CaseError(f"{path.name}: [system] chutes = {n!r}: an integer 1..16")

    chute_table = dict(data.get("chute", {}))
    per_chute = {k: chute_table.pop(k) for k in list(chute_table) if isinstance(chute_table[k], dict)}
    common = _group_values(f"{path.name}: [chute]", chute_table, ChuteParameters)
    chutes = []
    for i in range(1, n + 1):
        own = _group_values(f"{path.name}: [chute.{i}]", per_chute.pop(str(i), {}), ChuteParameters)
        values = {**common, **own}
        if "D0" in values and "area" not in values:   # the size given by its diameter
            values["area"] = 0.0
        chutes.append(ChuteParameters(**values))
    if per_chute:
        raise CaseError(f"{path.name}: [chute.{sorted(per_chute)[0]}]: no such parachute "
                        f"(the case has {n})")
    groups = {prefix: cls(**_group_values(f"{path.name}: [{prefix}]", data.get(prefix, {}), cls))
              for prefix, cls in GROUPS.items()}
    params = Parameters(chutes=tuple(chutes), **groups)

    if "run" not in data:
        raise CaseError(f"{path.name}: [run] with stop_time and step is required")
    run = data["run"]
    _unknown(f"{path.name}: [run]", run, _RUN_KEYS)
    stop_time = parse(run.get("stop_time"), "s", f"{path.name}: [run] stop_time")
    step = parse(run.get("step"), "s", f"{path.name}: [run] step")
    if not 0 < step <= stop_time:
        raise CaseError(f"{path.name}: [run] step = {step:g} s: accepted 0 < step <= stop_time")

    reference = dict(data.get("reference", {}))
    _unknown(f"{path.name}: [reference]", reference, _REFERENCE_KEYS)

    expected = []
    for name, entry in data.get("expected", {}).items():
        where = f"{path.name}: [expected.{name}]"
        if not isinstance(entry, dict):
            raise CaseError(f"{where}: expected a table with figure and value")
        _unknown(where, entry, _EXPECTED_KEYS)
        if "figure" not in entry or "value" not in entry:
            raise CaseError(f"{where}: figure and value are required")
        stated = str(entry["value"])
        parts = stated.split(maxsplit=1)
        try:
            value = float(parts[0])
        except ValueError:
            raise CaseError(f"{where} value: {stated!r} is not a number with a unit") from None
        unit = parts[1] if len(parts) > 1 else "1"
        tolerance = (parse(entry["tolerance"], unit, f"{where} tolerance")
                     if "tolerance" in entry else decimals_tolerance(stated))
        expected.append(Expected(name, entry["figure"], stated, value, unit, tolerance,
                                 entry.get("description", ""), str(entry.get("appendix", "")),
                                 entry.get("note", "")))
    return Case(path, meta, params, stop_time, step, reference, tuple(expected))


def case_files(folder=None) -> list[Path]:
    """The case files shipped with parafmu (or those in ``folder``), sorted."""
    if folder is None:
        from importlib.resources import files
        return sorted(Path(str(p)) for p in files("parafmu.cases").iterdir()
                      if p.name.endswith(".toml"))
    return sorted(Path(folder).glob("*.toml"))
