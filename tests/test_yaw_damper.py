"""The ``YawDamper`` controller FMU alone (fmpy's low-level FMU2Slave and simulate_fmu).

* it passes fmpy's validation and fmutool's check; every variable has a description
  and a unit; the model structure says that the output depends on the input (and, in
  initialization mode, on the parameters);
* the output is -gain * r clipped to +-moment_limit, a direct feedthrough of the
  input as last set: read after a set (initialization mode and between steps) and
  after a step;
* it runs in the project's C host;
* a refused parameter is fmi2Error at initialisation naming it and its range, and a
  non-finite input fmi2Error where the output is read, fmi2Discard where a step is
  taken; an FMU state holding a refused parameter is refused;
* the packaging refuses dependencies on a variable that is not an input or parameter.
"""

import math
import zipfile

import fmpy
import numpy as np
import pytest
from fmpy import extract, read_model_description
from fmpy.fmi2 import fmi2Discard, fmi2Error
from fmpy.validation import validate_fmu

from conftest import fmutool_check
from parafmu.app.runner import Instance
from parafmu.fmu_src import fmi2, packaging
from parafmu.fmu_src.yaw_damper_slave import moment, refused
from test_fmu_misuse import Log, status_of

GAIN, LIMIT = 2500.0, 4000.0


@pytest.fixture(scope="module")
def unpacked(yaw_damper_fmu):
    return read_model_description(str(yaw_damper_fmu)), extract(str(yaw_damper_fmu))


def damper(unpacked, values=None, initialise=True):
    log = Log()
    inst = Instance(*unpacked, values or {}, "damper", logger=log, initialise=initialise,
                    logging_on=True)
    inst.log = log
    inst.vr = {name: v.valueReference for name, v in inst.vrs.items()}
    return inst


def set_r(inst, r):
    inst.slave.setReal([inst.vr["r"]], [r])


def read(inst):
    return inst.slave.getReal([inst.vr["moment_z"]])[0]


# -- the model description ------------------------------------------------------------

def test_passes_fmpy_validation_and_fmutool_check(yaw_damper_fmu):
    assert validate_fmu(str(yaw_damper_fmu)) == []
    fmutool_check(yaw_damper_fmu)


def test_variables_units_and_dependencies(unpacked):
    description, _ = unpacked
    assert description.coSimulation.modelIdentifier == "YawDamper"
    variables = {v.name: v for v in description.modelVariables}
    assert {n: (v.causality, v.variability, v.unit) for n, v in variables.items()} == {
        "gain": ("parameter", "fixed", "N.m.s/rad"),
        "moment_limit": ("parameter", "fixed", "N.m"),
        "r": ("input", "continuous", "rad/s"),
        "moment_z": ("output", "continuous", "N.m")}
    assert all(v.description and v.declaredType is not None for v in variables.values())
    assert float(variables["gain"].start) > 0 and float(variables["moment_limit"].start) > 0
    (output,) = description.outputs
    assert output.variable.name == "moment_z"
    assert [v.name for v in output.dependencies] == ["r"]
    assert output.dependenciesKind == ["dependent"]
    (initial,) = description.initialUnknowns
    assert initial.variable.name == "moment_z"
    assert [v.name for v in initial.dependencies] == ["gain", "moment_limit", "r"]
    units = {u.name: {d.name: d.factor for d in u.displayUnits}
             for u in description.unitDefinitions}
    assert units["N.m"]["lbf.ft"] == pytest.approx(1 / (4.4482216152605 * 0.3048))


def test_documentation_page_states_the_ranges_and_dependencies(yaw_damper_fmu):
    with zipfile.ZipFile(yaw_damper_fmu) as z:
        page = z.read("documentation/index.html").decode()
    assert "a finite number &gt; 0 [N.m.s/rad]" in page
    assert "a finite number &gt; 0 [N.m]" in page
    assert "<th>depends directly on</th>" in page
    assert ("<td><code>gain</code>, <code>moment_limit</code>, <code>r</code></td></tr>"
            in page)


# -- the law: -gain * r, clipped, a direct feedthrough ---------------------------------

@pytest.mark.parametrize("r", [0.0, 0.3, -1.2, 1.6, -1.6, 1e6, -1e6])
def test_output_is_minus_gain_times_r_clipped(unpacked, r):
    expected = min(max(-GAIN * r, -LIMIT), LIMIT)
    assert moment(GAIN, LIMIT, r) == expected
    inst = damper(unpacked, {"gain": GAIN, "moment_limit": LIMIT}, initialise=False)
    inst.slave.setupExperiment(startTime=0.0)
    inst.slave.enterInitializationMode()
    inst.slave.setReal([inst.vr["gain"], inst.vr["moment_limit"]], [GAIN, LIMIT])
    set_r(inst, r)
    assert read(inst) == expected                    # initialization mode
    inst.slave.exitInitializationMode()
    assert read(inst) == expected
    set_r(inst, -r / 2)
    assert read(inst) == moment(GAIN, LIMIT, -r / 2)  # step complete: read after a set
    inst.slave.doStep(0.0, 0.1)
    assert read(inst) == moment(GAIN, LIMIT, -r / 2)  # after the step: r held
    set_r(inst, r)
    inst.slave.doStep(0.1, 0.1)
    assert read(inst) == expected
    assert abs(read(inst)) <= LIMIT
    inst.close()


def test_saturates_at_the_limit_from_either_side(unpacked):
    inst = damper(unpacked, {"gain": GAIN, "moment_limit": LIMIT})
    for r, expected in ((LIMIT / GAIN * 2, -LIMIT), (-LIMIT / GAIN * 2, LIMIT),
                        (LIMIT / GAIN / 2, -LIMIT / 2)):
        set_r(inst, r)
        assert read(inst) == expected
    inst.close()


def test_simulate_fmu_with_an_input_signal(yaw_damper_fmu):
    """fmpy sets the input at t, steps to t + h and records there before it sets the
    next: the output recorded at t + h is the law of the input at t, as last set."""
    times = np.linspace(0.0, 1.0, 11)
    signal = np.array(list(zip(times, np.sin(3 * times))),
                      dtype=[("time", float), ("r", float)])
    result = fmpy.simulate_fmu(str(yaw_damper_fmu), stop_time=1.0, output_interval=0.1,
                               start_values={"gain": 500.0}, input=signal,
                               output=["moment_z"])
    assert len(result) == 11 and result["moment_z"][0] == 0.0
    assert np.allclose(result["moment_z"][1:], -500.0 * np.sin(3 * result["time"][:-1]),
                       rtol=1e-12, atol=1e-9)


def test_runs_in_a_c_host(yaw_damper_fmu, tmp_path):
    """The project's C host (no Python of its own, nothing preloaded): r set at the
    start and held, the output the law of it at every point, the initial one too."""
    from parafmu.fmu_src.chost import build_host, clean_env, run_host

    run = run_host(yaw_damper_fmu, stop=1.0, step=0.1,
                   start_values={"gain": GAIN, "moment_limit": LIMIT, "r": 0.4},
                   env=clean_env(), host=build_host(tmp_path / "chost"), timeout=60)
    assert run.returncode == 0, run.stderr
    assert run.result.dtype.names == ("time", "moment_z") and len(run.result) == 11
    assert np.all(run.result["moment_z"] == -GAIN * 0.4)


# -- refusals -------------------------------------------------------------------------

@pytest.mark.parametrize("name, value, accepted", [
    ("gain", 0.0, "a finite number > 0 [N.m.s/rad]"),
    ("gain", -1.0, "a finite number > 0 [N.m.s/rad]"),
    ("gain", math.nan, "a finite number > 0 [N.m.s/rad]"),
    ("gain", math.inf, "a finite number > 0 [N.m.s/rad]"),
    ("moment_limit", 0.0, "a finite number > 0 [N.m]"),
    ("moment_limit", -5.0, "a finite number > 0 [N.m]"),
    ("moment_limit", math.inf, "a finite number > 0 [N.m]"),
])
def test_refused_parameter_is_an_error_naming_it(unpacked, name, value, accepted):
    said = f"{name} = {value!r}: accepted {accepted}"
    assert refused({"gain": GAIN, "moment_limit": LIMIT, name: value}) == said
    inst = damper(unpacked, initialise=False)
    inst.slave.setupExperiment(startTime=0.0)
    inst.slave.enterInitializationMode()
    inst.slave.setReal([inst.vr[name]], [value])
    assert status_of(inst.slave.exitInitializationMode) == fmi2Error
    assert f"initialisation failed: {said}" in inst.log.texts(), inst.log.texts()
    inst.slave.freeInstance()
    # read before initialisation ends: refused the same way, no NaN handed out
    inst = damper(unpacked, initialise=False)
    inst.slave.setupExperiment(startTime=0.0)
    inst.slave.enterInitializationMode()
    inst.slave.setReal([inst.vr[name]], [value])
    assert status_of(read, inst) == fmi2Error
    assert f"moment_z read: {said}" in inst.log.texts(), inst.log.texts()
    inst.slave.freeInstance()


def test_defaults_initialise(unpacked):
    inst = damper(unpacked)
    set_r(inst, 0.5)
    assert read(inst) == -1000.0 * 0.5
    inst.close()


def test_non_finite_input_is_refused_where_it_is_used(unpacked):
    inst = damper(unpacked, {"gain": GAIN})
    set_r(inst, 0.1)
    inst.slave.doStep(0.0, 0.1)
    assert read(inst) == -GAIN * 0.1
    set_r(inst, math.nan)
    assert status_of(inst.slave.doStep, 0.1, 0.1) == fmi2Discard
    assert any("fmi2DoStep from t = 0.1 s over 0.1 s: the input r = nan is not finite; "
               "accepted a finite number [rad/s]" in m for m in inst.log.texts())
    assert read(inst) == -GAIN * 0.1          # step failed: the output stays
    inst.slave.freeInstance()
    inst = damper(unpacked, {"gain": GAIN})
    set_r(inst, math.inf)
    assert status_of(read, inst) == fmi2Error
    assert any("moment_z read: the input r = inf is not finite" in m for m in inst.log.texts())
    inst.slave.freeInstance()


def test_fmu_state_restores_the_output_and_refuses_a_bad_gain(unpacked):
    inst = damper(unpacked, {"gain": GAIN})
    set_r(inst, 0.2)
    inst.slave.doStep(0.0, 0.1)
    state = inst.slave.getFMUstate()
    set_r(inst, -0.7)
    inst.slave.doStep(0.1, 0.1)
    assert read(inst) == GAIN * 0.7
    inst.slave.setFMUstate(state)
    assert read(inst) == -GAIN * 0.2
    inst.slave.freeFMUstate(state)
    inst.close()
    inst = damper(unpacked, initialise=False)
    inst.slave.setupExperiment(startTime=0.0)
    inst.slave.enterInitializationMode()
    inst.slave.setReal([inst.vr["gain"]], [-3.0])
    bad = inst.slave.getFMUstate()
    assert status_of(inst.slave.deSerializeFMUstate,
                     bytes(inst.slave.serializeFMUstate(bad))) == fmi2Error
    assert status_of(inst.slave.setFMUstate, bad) == fmi2Error
    assert ("the FMU state is refused: gain = -3.0: accepted a finite number > 0 "
            "[N.m.s/rad]") in inst.log.texts(), inst.log.texts()
    inst.slave.freeFMUstate(bad)
    inst.slave.freeInstance()


# -- the packaging's dependencies -------------------------------------------------------

class _Broken(fmi2.Fmi2Slave):
    def __init__(self, depends_on):
        super().__init__("broken", "", False)
        self.declare("y", "Real", "output", "continuous", None, "an output [1]", unit="1",
                     initial="calculated", depends_on=depends_on)
        self.declare("z", "Real", "output", "continuous", None, "another output [1]",
                     unit="1", initial="calculated")


@pytest.mark.parametrize("depends_on, said", [
    (("nope",), "y depends on nope, which is not a variable"),
    (("z",), "y depends on z, which is an output"),
])
def test_dependencies_on_anything_but_inputs_and_parameters_are_refused(depends_on, said):
    with pytest.raises(ValueError, match=said):
        packaging.model_description(_Broken(depends_on), model_identifier="Broken", guid="",
                                    description="", default_experiment={})


def test_depends_on_is_for_outputs_only():
    slave = fmi2.Fmi2Slave("x", "", False)
    with pytest.raises(ValueError, match="u: depends_on is declared for outputs only"):
        slave.declare("u", "Real", "input", "continuous", 0.0, "an input [1]", unit="1",
                      depends_on=("v",))


def test_outputs_without_stated_dependencies_keep_fmis_default():
    """An output declared without depends_on (every output of the capsule FMU) has no
    dependencies attribute: FMI 2.0 then takes it to depend on every known."""
    from xml.etree import ElementTree as ET
    xml = ET.fromstring(packaging.model_description(
        _Broken(()), model_identifier="Broken", guid="", description="",
        default_experiment={}))
    for tag in ("Outputs", "InitialUnknowns"):
        y, z = xml.find("ModelStructure").find(tag)
        assert (y.get("dependencies"), y.get("dependenciesKind")) == ("", "")
        assert "dependencies" not in z.attrib and "dependenciesKind" not in z.attrib
