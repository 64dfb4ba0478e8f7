"""The FMU's interface, declared once: its inputs, its parameter variables and the
rule that names table cells; the outputs are :mod:`.outputs`', the states
:mod:`.layout`'s.

The capsule FMU has

* the inputs :data:`INPUTS`: :data:`WIND_INPUTS` (``wind.n|e|d`` [m/s], the external
  wind, NED), then :data:`LOAD_INPUTS` (``capsule.force_ext_n|e|d`` [N], a force at the
  capsule's CG, NED; ``capsule.moment_ext_x|y|z`` [N m], a moment on a rigid capsule,
  body axes), in the order of the model's input vector u;
* one variable per scalar parameter of :mod:`.parameters`, named by its field
  (``capsule.mass``, ``chute[2].CA``), and per table of :data:`.parameters.TABLES`
  the count :func:`table_points_name` and the cells :func:`table_cell_name`;
* the outputs of :func:`.outputs.output_names`.

:func:`fmu_values` maps a parameter set to these variables' values (what a host sets),
and the FMU slave, the build's unit table, the runner, the masters and the
linearisation read the names from here.
"""

from __future__ import annotations

from typing import Any

from .layout import N_INPUTS
from .parameters import (TABLES, Parameters, table_cell_name, table_points_name,
                         table_row_name, table_rows)

__all__ = ["WIND_INPUTS", "INPUT_NAMES", "LOAD_INPUTS", "INPUTS", "ALL_INPUT_NAMES", "table_points_name", "table_cell_name",
           "table_row_name", "table_cells", "variables", "fmu_values"]

#: (name, unit, description) of the FMU's inputs, in order.
WIND_INPUTS = (
    ("wind.n", "m/s", "external wind, North (added to the wind field)"),
    ("wind.e", "m/s", "external wind, East (added to the wind field)"),
    ("wind.d", "m/s", "external wind, Down (added to the wind field)"),
)
#: The wind inputs' names alone.
INPUT_NAMES = tuple(name for name, _, _ in WIND_INPUTS)
#: (name, unit, description) of the external loads' inputs, in order.
LOAD_INPUTS = (
    ("capsule.force_ext_n", "N", "external force at the capsule's CG, North"),
    ("capsule.force_ext_e", "N", "external force at the capsule's CG, East"),
    ("capsule.force_ext_d", "N", "external force at the capsule's CG, Down"),
    ("capsule.moment_ext_x", "N.m", "external moment on a rigid capsule, body x"),
    ("capsule.moment_ext_y", "N.m", "external moment on a rigid capsule, body y"),
    ("capsule.moment_ext_z", "N.m", "external moment on a rigid capsule, body z"),
)
#: Every input, in the order of the model's input vector u (:data:`.layout.N_INPUTS`).
INPUTS = WIND_INPUTS + LOAD_INPUTS
#: Every input's name.
ALL_INPUT_NAMES = tuple(name for name, _, _ in INPUTS)
assert len(INPUTS) == N_INPUTS


def table_cells(table: str) -> list[tuple[str, str, str]]:
    """(name, unit, meaning) of every cell the FMU exposes for a table, row by row."""
    capacity, columns = TABLES[table]
    return [(table_cell_name(table, k, column), unit, meaning)
            for k in range(1, capacity + 1) for column, unit, meaning in columns]


def fmu_values(params: Parameters) -> dict[str, Any]:
    """The FMU variables' values for a parameter set (its start values): every scalar
    by its FMU name, enumerations as integers, and each table as its row count and
    cells."""
    values: dict[str, Any] = {name: value for name, _, value in params.named_values()}
    for table, (_, columns) in TABLES.items():
        rows = table_rows(params, table)
        values[table_points_name(table)] = len(rows)
        for k, row in enumerate(rows, 1):
            for (column, _, _), value in zip(columns, row):
                values[table_cell_name(table, k, column)] = value
    return values


def variables(n_chutes: int) -> list[tuple[str, str, str, str]]:
    """(name, causality, type, SI unit) of every variable of the FMU for N canopies, in
    the FMU's order: the scalar parameters, each table's count and cells, the inputs,
    the outputs. ``type`` is the FMI type (Real, Integer, Boolean); unit "" where none."""
    from .outputs import output_names
    from .parameters import ChuteParameters
    kinds = {"real": "Real", "enum": "Integer", "bool": "Boolean"}
    defaults = Parameters(chutes=(ChuteParameters(),) * n_chutes)
    rows = [(name, "parameter", kinds[meta["kind"]], meta["unit"] if meta["kind"] == "real"
             else "") for name, meta, _ in defaults.named_values()]
    for table in TABLES:
        rows.append((table_points_name(table), "parameter", "Integer", ""))
        rows += [(name, "parameter", "Real", unit) for name, unit, _ in table_cells(table)]
    rows += [(name, "input", "Real", unit) for name, unit, _ in INPUTS]
    rows += [(name, "output", "Real", unit) for name, unit, _ in output_names(n_chutes)]
    return rows
