"""The built FMU's model description: names, units, structure, validators."""

import zipfile
from xml.etree import ElementTree as ET

import pytest
from fmpy import read_model_description
from fmpy.validation import validate_fmu

from parafmu.model.outputs import output_names
from parafmu.model.interface import INPUTS
from parafmu.model.parameters import TABLES, ChuteParameters, Parameters

from conftest import fmutool_check, mode


@pytest.fixture(scope="module")
def description(fmu):
    return read_model_description(str(fmu))


@pytest.fixture(scope="module")
def xml(fmu):
    with zipfile.ZipFile(fmu) as z:
        return ET.fromstring(z.read("modelDescription.xml"))


def test_the_fmu_file_has_the_mode_the_umask_gives(fmu):
    """Packed in a temporary folder and renamed, the FMU is an ordinary file: 0666 less
    the umask of the session that built it (the tests run under one umask)."""
    from parafmu.model.files import umask
    assert mode(fmu) == 0o666 & ~umask()
    assert sorted(p.name for p in fmu.parent.iterdir()) == [fmu.name]   # no .partial


def test_fmpy_validate_reports_no_problems(fmu):
    assert validate_fmu(str(fmu)) == []


def test_fmutool_check_reports_no_problems(fmu):
    text = fmutool_check(fmu)
    assert "ERROR" not in text.upper().replace("NO SEMANTIC ERROR", "")


def test_identity_and_capabilities(description):
    assert description.fmiVersion == "2.0"
    assert description.coSimulation.modelIdentifier == "CapsuleParachutes"
    assert description.defaultExperiment.stepSize == "0.01" or float(
        description.defaultExperiment.stepSize) == 0.01


def test_variables_are_generated_from_the_parameter_object(description):
    names = {v.name: v for v in description.modelVariables}
    defaults = Parameters(chutes=(ChuteParameters(),) * 2)
    for name, meta, value in defaults.named_values():
        v = names.pop(name)
        assert v.causality == "parameter"
        if meta["kind"] == "real":
            assert float(v.start) == pytest.approx(value, rel=1e-15)
            assert v.unit == meta["unit"]
    for name, unit, _ in output_names(2):
        v = names.pop(name)
        assert v.causality == "output" and v.initial == "calculated" and v.unit == unit
    for name, _, _ in INPUTS:
        assert names.pop(name).causality == "input"
    # what is left are the table parameters
    assert names and all(n.startswith(tuple(TABLES)) for n in names)


def test_every_variable_is_described_and_every_real_has_a_unit(description):
    for v in description.modelVariables:
        assert v.description and len(v.description) > 8, v.name
        if v.type == "Real":
            assert v.unit and v.declaredType is not None, v.name


def test_display_units_in_report_units(description):
    units = {u.name: {d.name: d.factor for d in u.displayUnits} for u in description.unitDefinitions}
    assert units["m"]["ft"] == pytest.approx(1 / 0.3048)
    assert units["N"]["lbf"] == pytest.approx(1 / 4.4482216152605)
    assert units["Pa"]["psf"] == pytest.approx(1 / 47.88025898, rel=1e-9)
    assert units["rad"]["deg"] == pytest.approx(57.29577951308232)


def test_every_output_is_an_initial_unknown(xml):
    structure = xml.find("ModelStructure")
    outputs = [u.get("index") for u in structure.find("Outputs")]
    initial = [u.get("index") for u in structure.find("InitialUnknowns")]
    assert outputs and outputs == initial


def test_chute_count_is_a_build_option(fmu_factory):
    description = read_model_description(str(fmu_factory(3)))
    names = {v.name for v in description.modelVariables}
    assert "chute[3].area" in names and "chute[3].tension" in names
    assert "chute[4].area" not in names
