"""The package's public surface: the functions a user imports, each a function (not a
module of the same name) with a numpydoc docstring; and the layouts declared once."""

import importlib
import inspect

import numpy as np
import pytest

PUBLIC = [
    ("parafmu.model", "load_case"),
    ("parafmu.app", "run_case"),
    ("parafmu.linearize", "trim"),
    ("parafmu.linearize", "linearize"),
    ("parafmu.linearize", "modes"),
    ("parafmu.linearize", "sweep"),
    ("parafmu.linearize", "margins"),
    ("parafmu.fmu_src", "build_fmu"),
    ("parafmu.identify", "identify"),
    ("parafmu.identify", "simulate_test"),
    ("parafmu.identify", "read_test"),
    ("parafmu.identify", "write_test"),
    ("parafmu.identify", "read_noise"),
    ("parafmu.identify", "equation_error"),
    ("parafmu.identify", "dryden_wind"),
    ("parafmu.identify", "compare_designs"),
    ("parafmu.identify", "wind_nuisance"),
    ("parafmu.montecarlo", "load_dispersions"),
    ("parafmu.montecarlo", "run_study"),
    ("parafmu.montecarlo", "write_study"),
]


@pytest.mark.parametrize("package, name", PUBLIC)
def test_public_function_is_exported_with_a_numpydoc_docstring(package, name):
    value = getattr(importlib.import_module(package), name)
    assert inspect.isfunction(value), f"{package}.{name} is {type(value).__name__}"
    doc = inspect.getdoc(value) or ""
    for section in ("Parameters\n----------", "Returns\n-------"):
        assert section in doc, f"{package}.{name}: no {section.splitlines()[0]} section"
    documented = set(inspect.signature(value).parameters) - {"kwargs", "args"}
    for parameter in documented:
        assert f"{parameter} :" in doc or f"{parameter}:" in doc, \
            f"{package}.{name}: parameter {parameter} not documented"


def test_from_import_gives_the_function():
    from parafmu.linearize import modes, trim
    assert callable(trim) and callable(modes)


def test_state_layout_names_every_state_in_vector_order():
    from parafmu.model import layout
    names = [name for name, _, _ in layout.state_names(2)]
    assert names[:6] == ["capsule.r_n", "capsule.r_e", "capsule.r_d",
                         "capsule.v_n", "capsule.v_e", "capsule.v_d"]
    assert names[12:] == [f"chute[2].{c}" for c in ("r_n", "r_e", "r_d", "v_n", "v_e", "v_d")]
    x = np.arange(18.0)
    assert layout.positions(x)[2].tolist() == [12.0, 13.0, 14.0]
    assert layout.velocities(x)[1].tolist() == [9.0, 10.0, 11.0]
    layout.velocities(x)[0] = -1.0         # a view: writes go to the vector
    assert x[3:6].tolist() == [-1.0, -1.0, -1.0]


def test_output_indices_follow_the_declaration():
    from parafmu.model.outputs import O, OC, chute_block, output_names
    names = [name for name, _, _ in output_names(3)]
    assert names[O.capsule_v_d] == "capsule.v_d" and names[O.swing] == "swing"
    assert names[chute_block(1) + OC.tension] == "chute[1].tension"
    assert names[chute_block(3) + OC.prox_angle] == "chute[3].prox_angle"
    assert len(names) == chute_block(4)


def test_fmu_declares_the_interface_names():
    """The FMU's variables are the interface's: inputs, table cells, outputs."""
    from parafmu.model.interface import INPUT_NAMES, table_cells
    from parafmu.fmu_src.build import variable_units
    units = variable_units(2)
    for name in INPUT_NAMES:
        assert units[name] == "m/s"
    cells = table_cells("aero.table")
    assert cells[0][:2] == ("aero.table[1].alpha", "rad") and cells[1][0] == "aero.table[1].CA"
    assert all(units[name] == unit for name, unit, _ in cells)


def test_one_table_of_report_units():
    """The FMU's display factors, the CSV's report units and the trim table agree with
    the definitions (1 ft = 0.3048 m, 1 lbf = 4.4482216152605 N)."""
    from parafmu.app.results import REPORT_UNITS
    from parafmu.fmu_src.packaging import UNITS
    from parafmu.model.report_units import to_report
    assert REPORT_UNITS["m"] == ("ft", 0.3048)
    assert UNITS["Pa"][1][0][0] == "psf"
    assert UNITS["Pa"][1][0][1] == pytest.approx(0.3048**2 / 4.4482216152605, rel=1e-15)
    value, unit = to_report(100.0, "N")
    assert unit == "lbf" and value == pytest.approx(100.0 / 4.4482216152605, rel=1e-15)
    assert to_report(2.0, "s") == (2.0, "s")


def test_built_fmu_has_exactly_the_interface_variables(fmu):
    """The slave's declarations and the interface's list are the same, in order, with
    the same units."""
    from fmpy import read_model_description
    from parafmu.model.interface import variables
    description = read_model_description(str(fmu))
    declared = [(v.name, v.causality, v.type, (v.unit or "") if v.type == "Real" else "")
                for v in description.modelVariables]
    assert declared == [(name, causality, kind, unit)
                        for name, causality, kind, unit in variables(2)]


def test_identify_imports_only_the_layers_below_it():
    """SPEC 2: model <- fmu_src, linearize, identify <- app; identify never imports app."""
    import ast
    from pathlib import Path
    folder = Path(__file__).resolve().parents[1] / "identify"
    for path in folder.glob("*.py"):
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.ImportFrom):
                module = ("." * node.level) + (node.module or "")
                assert not module.startswith("..app") and "parafmu.app" not in module, \
                    f"{path.name} imports {module}"
            elif isinstance(node, ast.Import):
                assert not any(a.name.startswith("parafmu.app") for a in node.names), path.name
