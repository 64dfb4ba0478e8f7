"""Misuse of the FMU through the FMI calls (fmpy's low-level FMU2Slave): FMI 2.0
statuses, a log message naming the variable or call, no crash, no NaN.

fmi2Error for an illegal call sequence, a variable that cannot be set, a bad argument
or a refused parameter (the instance then enters its error state: only reset, free,
the getters and the FMU-state calls are allowed); fmi2Discard for a step that would
leave the domain (the state stays at the start of the step; FMI 2.0 then allows no
step and no set until fmi2SetFMUstate restores a state taken before it). Every call
in every state: tests/test_fmi_state_table.py.
"""

import math

import numpy as np
import pytest
from fmpy import extract, read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import fmi2Discard, fmi2Error, fmi2OK

from parafmu.app.runner import Instance


@pytest.fixture(scope="module")
def unpacked(fmu):
    return read_model_description(str(fmu)), extract(str(fmu))


class Log(list):
    """Collects the FMU's log messages (status, text)."""

    def __call__(self, status, message):
        self.append((status, message))

    def texts(self):
        return [m for _, m in self]


def started(unpacked, values=None, initialise=True, logging=True):
    log = Log()
    inst = Instance(*unpacked, values or {}, "misuse", logger=log, initialise=initialise,
                    logging_on=logging)
    inst.log = log
    return inst


def status_of(call, *args):
    """The call's fmi2Status (fmpy raises on anything above a warning: caught)."""
    try:
        call(*args)
        return fmi2OK
    except FMICallException as exc:
        return exc.status


def said(inst, *parts):
    return any(all(p in m for p in parts) for m in inst.log.texts())


def vr(inst, name):
    return inst.vrs[name].valueReference


def finite_outputs(inst):
    return all(math.isfinite(v) for v in inst.slave.getReal(inst.outputs()))


@pytest.mark.parametrize("step, text", [
    (0.0, "communicationStepSize = 0: accepted > 0 [s]"),
    (-0.1, "communicationStepSize = -0.1: accepted > 0 [s]"),
    (math.nan, "communicationStepSize = nan: accepted > 0 [s]"),
    (1e9, "needs 1e+11 integrator steps"),
])
def test_bad_step_sizes_are_errors_and_reset_recovers(unpacked, step, text):
    inst = started(unpacked)
    assert status_of(inst.slave.doStep, 0.0, step) == fmi2Error
    assert said(inst, text), inst.log
    assert finite_outputs(inst)
    # the error state: stepping is an illegal call until fmi2Reset
    assert status_of(inst.slave.doStep, 0.0, 0.01) == fmi2Error
    assert said(inst, "fmi2DoStep: illegal call sequence", "'error'")
    inst.slave.reset()
    inst.initialise({})
    assert status_of(inst.slave.doStep, 0.0, 0.01) == fmi2OK and finite_outputs(inst)
    inst.close()


def test_non_finite_wind_input_is_discarded_and_the_step_can_be_retried(unpacked):
    inst = started(unpacked)
    before = inst.slave.getReal(inst.outputs())
    state = inst.slave.getFMUstate()
    inst.slave.setReal([vr(inst, "wind.e")], [math.inf])
    assert status_of(inst.slave.doStep, 0.0, 0.01) == fmi2Discard
    assert said(inst, "the wind input wind.e = inf is not finite", "[m/s]")
    assert inst.slave.getReal(inst.outputs()) == before
    # retried from the state before the step (stepFailed allows no set, no step)
    inst.slave.setFMUstate(state)
    inst.slave.setReal([vr(inst, "wind.e")], [0.0])
    assert status_of(inst.slave.doStep, 0.0, 0.01) == fmi2OK and finite_outputs(inst)
    inst.slave.freeFMUstate(state)
    inst.close()


def test_setting_a_fixed_parameter_after_initialisation_is_an_error(unpacked):
    inst = started(unpacked)
    before = inst.slave.getReal(inst.outputs())
    assert status_of(inst.slave.setReal, [vr(inst, "capsule.mass")], [1.0]) == fmi2Error
    assert said(inst, "capsule.mass is a fixed parameter", "before fmi2ExitInitializationMode")
    # the value is ignored, and the instance is in its error state
    assert inst.slave.getReal([vr(inst, "capsule.mass")]) != [1.0]
    assert inst.slave.getReal(inst.outputs()) == before
    assert status_of(inst.slave.doStep, 0.0, 0.01) == fmi2Error
    inst.close()


@pytest.mark.parametrize("name, value, text", [
    ("h", 5.0, "h is an output: it cannot be set"),
    ("chute[1].tension", 0.0, "chute[1].tension is an output"),
])
def test_setting_an_output_is_an_error(unpacked, name, value, text):
    inst = started(unpacked)
    assert status_of(inst.slave.setReal, [vr(inst, name)], [value]) == fmi2Error
    assert said(inst, text), inst.log
    inst.close()


def test_unknown_and_mistyped_value_references_are_errors(unpacked):
    inst = started(unpacked)
    assert status_of(inst.slave.getReal, [9999]) == fmi2Error
    assert said(inst, "value reference 9999 is not a Real variable")
    inst.close()
    inst = started(unpacked, initialise=False)
    integer = vr(inst, "riser.model")
    assert status_of(inst.slave.setReal, [integer], [1.0]) == fmi2Error
    assert said(inst, f"value reference {integer} is not a Real variable")
    inst.close()
    inst = started(unpacked, initialise=False)
    assert status_of(inst.slave.setInteger, [vr(inst, "capsule.mass")], [1]) == fmi2Error
    assert said(inst, "is not a Integer variable") or said(inst, "is not an Integer variable")
    inst.close()


def illegal(inst, call, *args):
    assert status_of(call, *args) == fmi2Error
    assert said(inst, "illegal call sequence"), inst.log


def test_illegal_call_sequences_are_errors(unpacked):
    inst = started(unpacked, initialise=False)
    illegal(inst, inst.slave.doStep, 0.0, 0.01)
    inst.close()
    inst = started(unpacked, initialise=False)
    illegal(inst, inst.slave.exitInitializationMode)
    inst.close()
    inst = started(unpacked, initialise=False)
    illegal(inst, inst.slave.terminate)
    inst.close()
    inst = started(unpacked, initialise=False)
    inst.slave.setupExperiment(startTime=0.0)
    inst.slave.enterInitializationMode()
    illegal(inst, inst.slave.enterInitializationMode)
    inst.close()
    inst = started(unpacked, initialise=False)
    inst.slave.enterInitializationMode()
    illegal(inst, inst.slave.setupExperiment, None, 0.0)
    inst.close()
    inst = started(unpacked, initialise=False)
    illegal(inst, inst.slave.getReal, [vr(inst, "h")])   # no value before initialisation
    inst.close()


def test_do_step_after_terminate_is_an_error(unpacked):
    inst = started(unpacked)
    inst.slave.doStep(0.0, 0.01)
    inst.slave.terminate()
    h = inst.slave.getReal([vr(inst, "h")])
    illegal(inst, inst.slave.doStep, 0.01, 0.01)
    assert inst.slave.getReal([vr(inst, "h")]) == h
    inst.slave.freeInstance()


def test_initialising_again_after_steps_is_an_error(unpacked):
    inst = started(unpacked)
    for k in range(50):
        inst.slave.doStep(0.01 * k, 0.01)
    h = inst.slave.getReal([vr(inst, "h")])
    illegal(inst, inst.slave.enterInitializationMode)
    assert inst.slave.getReal([vr(inst, "h")]) == h      # the run is not restarted
    inst.close()


def test_errors_reach_the_logger_with_logging_off(unpacked):
    inst = started(unpacked, {"capsule.mass": 20000.0}, logging=False)
    assert status_of(inst.slave.setReal, [vr(inst, "h")], [1.0]) == fmi2Error
    assert said(inst, "h is an output")
    inst.close()
    with pytest.raises(FMICallException) as info:
        started(unpacked, {"capsule.mass": -1.0}, logging=False)
    assert info.value.status == fmi2Error


def test_log_categories(unpacked):
    inst = started(unpacked, {"init.h": 5.0, "init.v_d": 10.42, "init.equilibrium": True})
    assert status_of(inst.slave.setDebugLogging, True, ["logNoSuchThing"]) == fmi2Error
    assert said(inst, "unknown log category 'logNoSuchThing'")
    inst.close()
    # only discards: the ground contact is reported, the calls are not
    inst = started(unpacked, {"init.h": 5.0, "init.v_d": 10.42, "init.equilibrium": True})
    state = inst.slave.getFMUstate()
    inst.slave.setDebugLogging(True, ["logStatusDiscard"])
    del inst.log[:]
    assert status_of(inst.slave.doStep, 0.0, 0.5) == fmi2Discard
    assert said(inst, "reach the ground")
    assert all(status == fmi2Discard for status, _ in inst.log), inst.log
    # logging off: discards and errors are still reported, other messages are not
    inst.slave.setDebugLogging(False, [])
    inst.slave.setFMUstate(state)
    del inst.log[:]
    assert status_of(inst.slave.doStep, 0.0, 0.5) == fmi2Discard and said(inst, "reach the ground")
    inst.slave.setFMUstate(state)
    assert status_of(inst.slave.doStep, 0.0, -1.0) == fmi2Error and said(inst, "communicationStepSize")
    assert {status for status, _ in inst.log} == {fmi2Discard, fmi2Error}
    inst.slave.freeFMUstate(state)
    inst.close()


def test_the_step_to_the_ground_discards_again_from_the_state_before_it(unpacked):
    inst = started(unpacked, {"init.h": 5.0, "init.v_d": 10.42, "init.equilibrium": True})
    state = inst.slave.getFMUstate()
    statuses = []
    for _ in range(3):
        statuses.append(status_of(inst.slave.doStep, 0.0, 0.5))
        h = inst.slave.getReal([vr(inst, "h")])[0]
        assert h == pytest.approx(5.0)      # the state stays at the last valid one
        inst.slave.setFMUstate(state)
    assert statuses == [fmi2Discard] * 3
    assert said(inst, "reach the ground")
    # a shorter step, reaching only down to the ground, is accepted
    assert status_of(inst.slave.doStep, 0.0, 0.25) == fmi2OK and finite_outputs(inst)
    inst.slave.freeFMUstate(state)
    inst.close()


def test_a_step_or_a_set_after_a_discard_is_an_illegal_call(unpacked):
    """FMI 2.0 section 4.2.4: stepFailed allows no fmi2DoStep and no fmi2Set*."""
    for call in ("doStep", "setReal"):
        inst = started(unpacked, {"init.h": 5.0, "init.v_d": 10.42, "init.equilibrium": True})
        assert status_of(inst.slave.doStep, 0.0, 0.5) == fmi2Discard
        if call == "doStep":
            assert status_of(inst.slave.doStep, 0.0, 0.25) == fmi2Error
        else:
            assert status_of(inst.slave.setReal, [vr(inst, "wind.e")], [0.0]) == fmi2Error
        assert said(inst, f"fmi2{call[0].upper()}{call[1:]}: illegal call sequence",
                    "'step failed'"), inst.log
        inst.close()


def test_two_instances_do_not_share_state(unpacked):
    a = started(unpacked, {"init.h": 3000.0})
    b = started(unpacked, {"init.h": 1000.0, "capsule.mass": 5000.0})
    for k in range(100):
        a.slave.doStep(0.01 * k, 0.01)
        b.slave.doStep(0.01 * k, 0.01)
    ha = a.slave.getReal([vr(a, "h")])[0]
    hb = b.slave.getReal([vr(b, "h")])[0]
    alone = started(unpacked, {"init.h": 3000.0})
    for k in range(100):
        alone.slave.doStep(0.01 * k, 0.01)
    assert ha == alone.slave.getReal([vr(alone, "h")])[0]
    assert hb < 1000.0 and ha < 3000.0 and hb != ha - 2000.0
    for inst in (a, b, alone):
        inst.close()


def test_reset_after_a_refused_initialisation_runs_with_good_values(unpacked):
    inst = started(unpacked, initialise=False)
    with pytest.raises(FMICallException) as info:
        inst.initialise({"capsule.mass": -1.0})
    assert info.value.status == fmi2Error and said(inst, "capsule.mass", "> 0 [kg]")
    inst.slave.reset()
    inst.initialise({"capsule.mass": 20000.0})
    for k in range(10):
        inst.slave.doStep(0.01 * k, 0.01)
    assert finite_outputs(inst)
    inst.close()


def test_fmu_state_from_a_non_finite_input_is_refused(unpacked):
    inst = started(unpacked)
    inst.slave.setReal([vr(inst, "wind.e")], [math.inf])
    state = inst.slave.getFMUstate()
    inst.slave.setReal([vr(inst, "wind.e")], [0.0])
    inst.slave.doStep(0.0, 0.01)
    assert status_of(inst.slave.setFMUstate, state) == fmi2Error
    assert said(inst, "wind.e", "not finite")
    assert finite_outputs(inst)
    inst.slave.freeFMUstate(state)
    inst.close()


@pytest.mark.parametrize("garbled", [b"{}", b"", b"PARAFMU\x01" + bytes(16), None])
def test_garbled_serialised_states_are_errors(unpacked, garbled):
    inst = started(unpacked)
    if garbled is None:   # a real state with its model state made NaN
        state = inst.slave.getFMUstate()
        data = bytearray(inst.slave.serializeFMUstate(state))
        data[-8:] = np.array([np.nan]).tobytes()
        garbled = bytes(data)
    assert status_of(inst.slave.deSerializeFMUstate, garbled) == fmi2Error
    assert said(inst, "fmi2DeSerializeFMUstate")
    inst.close()
