"""The parameters an identification estimates, by name.

A free parameter is written as

* ``chute.X``: the field X of every canopy at once (one value shared by all: the
  canopies are taken to be alike), e.g. ``chute.CN_alpha``;
* ``chute[i].X``: canopy i's own, e.g. ``chute[2].CA``;
* ``group.X`` for the other groups' real parameters: ``capsule.mass``, ``init.v_e``
  (an initial-state offset is its ``init.*`` or ``chute.init_*`` parameter);
* ``bias.SIGNAL``: a constant offset of a measured signal (a nuisance parameter of the
  sensor, e.g. ``bias.capsule.a_d``): the model's output plus the bias is compared
  with the measurement;
* ``TABLE[k].COLUMN``: a cell of a row the case's table has, e.g.
  ``windfield.profile[3].e`` (the wind along the descent as nuisance parameters: see
  :func:`parafmu.identify.wind_nuisance`) or ``aero.table[2].CN``;
* a rigid capsule's inertia ``capsule.inertia_yy``, attach geometry
  ``capsule.attach[1].z`` and aerodynamics ``capsule.aero_Cmq``,
  ``capsule.aero_table[2].Cm``: refused, with the reason, where the case's model does
  not use them (a point capsule, an attach row no riser ends at, no aerodynamic table:
  :mod:`.capsule`).

Any *real* parameter declared in :mod:`parafmu.model.parameters` may be freed (the
names are read from the declarations, so a parameter added there is free-able at
once); enumerations and flags may not. The bounds of a free parameter are its declared
accepted range, narrowed by the user's.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass, fields

import numpy as np

from . import capsule
from ..model.parameters import (GROUPS, TABLE_VALID, TABLES, ChuteParameters, Parameters,
                                table_rows)

#: Prefix of a sensor-bias nuisance parameter.
BIAS = "bias."


@dataclass(frozen=True)
class Free:
    """One estimated parameter.

    Attributes
    ----------
    name : str
        As written (``chute.CN_alpha``, ``chute[2].CA``, ``bias.capsule.a_d``).
    targets : tuple of str
        The FMU parameter names it sets (empty for a bias).
    signal : str or None
        The biased signal of a ``bias.*`` parameter.
    unit : str
        SI unit.
    start : float
        Start value (the case's value; 0 for a bias).
    low, high : float
        Bounds (closed).
    """

    name: str
    targets: tuple
    signal: str | None
    unit: str
    start: float
    low: float
    high: float

    @property
    def is_bias(self) -> bool:
        return self.signal is not None


class FreeVectors:
    """``start``, ``low`` and ``high`` as arrays, from a ``free`` list of :class:`Free`
    (what an identification problem gives its estimator)."""

    free: list

    @property
    def start(self) -> np.ndarray:
        return np.array([f.start for f in self.free])

    @property
    def low(self) -> np.ndarray:
        return np.array([f.low for f in self.free])

    @property
    def high(self) -> np.ndarray:
        return np.array([f.high for f in self.free])


def _real_fields(cls) -> dict:
    return {f.name: f.metadata for f in fields(cls) if f.metadata.get("kind") == "real"}


def _bounds(meta: dict) -> tuple[float, float]:
    """The closed bounds of a declared range (an open end moved in by a relative 1e-9)."""
    lo = max(meta["low"], meta["valid_low"])
    hi = min(meta["high"], meta["valid_high"])
    if meta["low_open"] and lo == meta["low"]:
        lo = lo + 1e-9 * max(1.0, abs(lo))
    if meta["high_open"] and hi == meta["high"]:
        hi = hi - 1e-9 * max(1.0, abs(hi))
    return lo, hi


def accepted_names(params: Parameters) -> str:
    """The forms a free parameter may take, with examples, for error messages."""
    chute = ", ".join(sorted(_real_fields(ChuteParameters))[:6])
    return (f"chute.X (all canopies) or chute[1..{params.n_chutes}].X with X a real canopy "
            f"parameter ({chute}, …), group.X for capsule, init, … (e.g. init.v_e, "
            f"capsule.inertia_yy of a rigid capsule), TABLE[k].COLUMN for a table cell "
            f"(e.g. capsule.attach[1].z), or bias.SIGNAL for a measured signal (e.g. "
            f"bias.capsule.a_d)")


def resolve(params: Parameters, names, signals=(), bounds=None) -> list[Free]:
    """The free parameters ``names`` of a problem on ``params``.

    Parameters
    ----------
    params : Parameters
        The model (its values are the start values).
    names : list of str
        Free parameters (see the module text).
    signals : collection of str
        The measured signals (a bias must be of one).
    bounds : dict, optional
        name → (low, high) [SI] narrowing the declared range.

    Returns
    -------
    list of Free

    Raises
    ------
    ValueError
        A name that is no real parameter (with the accepted forms), a repeated one, a
        shared ``chute.X`` whose canopies differ at the start, or bounds outside the
        declared range or not containing the start value.
    """
    bounds = dict(bounds or {})
    out, seen = [], set()
    for name in names:
        name = name.strip()
        if not name:
            continue
        free = _one(params, name, set(signals))
        for target in free.targets or (free.name,):
            if target in seen:
                raise ValueError(f"free parameter {name}: {target} is already free")
            seen.add(target)
        if name in bounds:
            lo, hi = (float(b) for b in bounds.pop(name))
            if not (free.low <= lo < hi <= free.high):
                raise ValueError(f"bounds of {name}: ({lo:g}, {hi:g}) must lie within "
                                 f"{free.low:g} .. {free.high:g} [{free.unit}] and low < high")
            free = Free(free.name, free.targets, free.signal, free.unit, free.start, lo, hi)
        if not free.low <= free.start <= free.high:
            raise ValueError(f"free parameter {name}: start value {free.start:g} "
                             f"[{free.unit}] outside its bounds {free.low:g} .. {free.high:g}")
        out.append(free)
    if bounds:
        raise ValueError(f"bounds given for {sorted(bounds)[0]}, which is not free")
    if not out:
        raise ValueError("no free parameter given (e.g. chute.CN_alpha,chute.CA)")
    return out


_CELL = re.compile(r"^(?P<table>[a-z]+\.[a-z_]+)\[(?P<row>\d+)\]\.(?P<column>\w+)$")


def table_cell(name: str):
    """(table, row index from 0, column index) of a table-cell name, or None."""
    match = _CELL.match(name)
    if not match or match.group("table") not in TABLES:
        return None
    columns = [c for c, _, _ in TABLES[match.group("table")][1]]
    if match.group("column") not in columns:
        return None
    return match.group("table"), int(match.group("row")) - 1, columns.index(match.group("column"))


def _one(params: Parameters, name: str, signals: set) -> Free:
    # a capsule's parameter the model does not use is refused first (a point capsule's
    # tables have no rows: the reason is its model, not the row count)
    problem = capsule.parameter_problem(params, name)
    if problem:
        raise ValueError(f"free parameter {name}: {problem}")
    free = _declared(params, name, signals)
    if name in capsule.POSITIVE_WITH_TABLE and params.capsule.aero_table:
        # the coefficients' reference: the model refuses 0 with a table
        low = max(free.low, 1e-9 * max(1.0, abs(free.start)))
        free = Free(free.name, free.targets, None, free.unit, free.start, low, free.high)
    return free


def _declared(params: Parameters, name: str, signals: set) -> Free:
    """The free parameter ``name`` with its declared unit, start value and bounds."""
    cell = table_cell(name)
    if cell is not None:
        table, row, column = cell
        rows = table_rows(params, table)
        if not 0 <= row < len(rows):
            raise ValueError(f"free parameter {name}: the case's {table} has "
                             f"{len(rows)} rows")
        low, high, _ = TABLE_VALID[table][column]
        unit = TABLES[table][1][column][1]
        return Free(name, (name,), None, unit, float(rows[row][column]), low, high)
    if name.startswith(BIAS):
        signal = name[len(BIAS):]
        if signal not in signals:
            shown = ", ".join(sorted(signals)) or "none"
            raise ValueError(f"free parameter {name}: {signal!r} is not a measured signal "
                             f"(measured: {shown})")
        from .data import signal_units
        return Free(name, (), signal, signal_units(params.n_chutes)[signal], 0.0,
                    -math.inf, math.inf)
    prefix, _, key = name.partition(".")
    unknown = ValueError(f"free parameter {name}: not a real parameter; accepted: "
                         f"{accepted_names(params)}")
    if prefix == "chute" or (prefix.startswith("chute[") and prefix.endswith("]")):
        meta = _real_fields(ChuteParameters).get(key)
        if meta is None:
            raise unknown
        if prefix == "chute":
            indices = range(1, params.n_chutes + 1)
        else:
            try:
                i = int(prefix[6:-1])
            except ValueError:
                raise unknown from None
            if not 1 <= i <= params.n_chutes:
                raise ValueError(f"free parameter {name}: no canopy {prefix[6:-1]} (the model "
                                 f"has chute[1] .. chute[{params.n_chutes}])")
            indices = (i,)
        values = {getattr(params.chutes[i - 1], key) for i in indices}
        if len(values) > 1:
            raise ValueError(f"free parameter {name}: the canopies start with different "
                             f"values ({', '.join(f'{v:g}' for v in sorted(values))}); "
                             f"free them one by one (chute[1].{key}, …)")
        targets = tuple(f"chute[{i}].{key}" for i in indices)
        start = values.pop()
    elif prefix in GROUPS:
        meta = _real_fields(GROUPS[prefix]).get(key)
        if meta is None:
            raise unknown
        targets, start = (name,), getattr(getattr(params, prefix), key)
    else:
        raise unknown
    return Free(name, targets, None, meta["unit"], float(start), *_bounds(meta))
