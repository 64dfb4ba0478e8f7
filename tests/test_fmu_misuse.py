"""Misuse of the FMU through the FMI calls: status, log message, no crash, no NaN.

pythonfmu 0.7 lets a slave answer only OK, Discard (doStep returns False) or Fatal
(a Python exception); where FMI 2.0 prescribes fmi2Error the FMU answers Discard when
the instance stays usable (doStep misuse) and Fatal otherwise, always with a log
message naming the variable or call.
"""

import math

import pytest
from fmpy import extract, read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import fmi2Discard

from parafmu.app.runner import Instance


@pytest.fixture(scope="module")
def unpacked(fmu):
    return read_model_description(str(fmu)), extract(str(fmu))


class Log(list):
    """Collects the FMU's log messages."""

    def __call__(self, status, message):
        self.append(message)


def started(unpacked, values=None, initialise=True):
    log = Log()
    inst = Instance(*unpacked, values or {}, "misuse", logger=log, initialise=initialise)
    inst.log = log
    return inst


def do_step(inst, t, dt):
    """fmi2DoStep's status (fmpy raises on anything but OK: catch it)."""
    try:
        inst.slave.doStep(t, dt)
        return 0
    except FMICallException as exc:
        return int(str(exc).split("status ")[1].split()[0])


@pytest.mark.parametrize("step, text", [
    (0.0, "communicationStepSize = 0.0: accepted > 0 [s]"),
    (-0.1, "communicationStepSize = -0.1: accepted > 0 [s]"),
    (math.nan, "communicationStepSize = nan: accepted > 0 [s]"),
    (1e9, "needs 1e+11 integrator steps"),
])
def test_bad_step_sizes_are_discarded_with_a_message(unpacked, step, text):
    inst = started(unpacked)
    status = do_step(inst, 0.0, step)
    assert status == fmi2Discard and any(text in m for m in inst.log), inst.log
    # the instance stays usable and its outputs finite
    assert do_step(inst, 0.0, 0.01) == 0
    assert all(math.isfinite(v) for v in inst.slave.getReal(inst.outputs()))
    inst.close()


def test_non_finite_wind_input_is_discarded(unpacked):
    inst = started(unpacked)
    inst.slave.setReal([inst.vrs["wind.e"].valueReference], [math.inf])
    status = do_step(inst, 0.0, 0.01)
    assert status == fmi2Discard
    assert any("wind input" in m and "not finite" in m for m in inst.log), inst.log
    inst.slave.setReal([inst.vrs["wind.e"].valueReference], [0.0])
    assert do_step(inst, 0.0, 0.01) == 0
    inst.close()


def test_setting_a_fixed_parameter_after_initialisation_is_refused(unpacked):
    inst = started(unpacked)
    before = inst.slave.getReal(inst.outputs())
    for name in ("capsule.mass", "aero.table[3].CN"):
        inst.slave.setReal([inst.vrs[name].valueReference], [1.0])
        assert any(f"{name} is a fixed parameter" in m for m in inst.log), inst.log
    # the value is ignored, and the instance refuses to go on
    assert inst.slave.getReal([inst.vrs["capsule.mass"].valueReference]) != [1.0]
    assert inst.slave.getReal(inst.outputs()) == before
    assert do_step(inst, 0.0, 0.01) == fmi2Discard
    assert any("fixed parameter was set after it" in m for m in inst.log)
    inst.close()


def test_do_step_before_initialisation_is_discarded(unpacked):
    inst = started(unpacked, initialise=False)
    assert do_step(inst, 0.0, 0.01) == fmi2Discard
    assert any("no successful initialisation" in m for m in inst.log), inst.log
    inst.slave.freeInstance()


def test_do_step_after_ground_contact_keeps_discarding(unpacked):
    inst = started(unpacked, {"init.h": 5.0, "init.v_d": 10.42, "init.equilibrium": True})
    statuses = [do_step(inst, 0.5 * k, 0.5) for k in range(3)]
    assert statuses[0] == fmi2Discard
    assert statuses == [fmi2Discard] * 3    # the state stays at the last valid one
    h = inst.slave.getReal([inst.vrs["h"].valueReference])[0]
    assert h == pytest.approx(5.0)
    inst.close()


def test_two_instances_do_not_share_state(unpacked):
    a = started(unpacked, {"init.h": 3000.0})
    b = started(unpacked, {"init.h": 1000.0, "capsule.mass": 5000.0})
    for k in range(100):
        assert do_step(a, 0.01 * k, 0.01) == 0 and do_step(b, 0.01 * k, 0.01) == 0
    ha = a.slave.getReal([a.vrs["h"].valueReference])[0]
    hb = b.slave.getReal([b.vrs["h"].valueReference])[0]
    alone = started(unpacked, {"init.h": 3000.0})
    for k in range(100):
        do_step(alone, 0.01 * k, 0.01)
    assert ha == alone.slave.getReal([alone.vrs["h"].valueReference])[0]
    assert hb < 1000.0 and ha < 3000.0 and hb != ha - 2000.0
    for inst in (a, b, alone):
        inst.close()
