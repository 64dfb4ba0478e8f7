"""FMU state: get/set and serialise/deserialise restore the whole internal state."""

import numpy as np
import pytest
from fmpy import extract, read_model_description
from parafmu.app.runner import Instance, start_values

from conftest import case


@pytest.fixture(scope="module")
def unpacked(fmu):
    return read_model_description(str(fmu)), extract(str(fmu))


def instance(unpacked, values, name="a"):
    inst = Instance(*unpacked, values, name)
    return inst.slave, inst.outputs(), [inst.vrs[f"wind.{a}"].valueReference for a in "ned"]


def run(slave, outputs, wind, t0, steps, dt=0.01, gust_at=None):
    rows = []
    for k in range(steps):
        t = t0 + k * dt
        if gust_at is not None and k == gust_at:
            slave.setReal(wind, [2.0, -1.0, 0.5])
        slave.doStep(t, dt)
        rows.append(slave.getReal(outputs))
    return np.array(rows)


@pytest.mark.parametrize("name", ["case03", "case07"])
def test_rollback_reproduces_the_run_bit_for_bit(unpacked, name):
    c = case(name)
    slave, outputs, wind = instance(unpacked, start_values(c.params))
    run(slave, outputs, wind, 0.0, 50)
    state = slave.getFMUstate()
    first = run(slave, outputs, wind, 0.5, 100, gust_at=30)
    slave.setFMUstate(state)
    again = run(slave, outputs, wind, 0.5, 100, gust_at=30)
    assert np.array_equal(first, again)
    slave.freeFMUstate(state)
    slave.terminate()
    slave.freeInstance()


def test_serialised_state_restores_in_a_fresh_instance(unpacked):
    c = case("case07")
    values = start_values(c.params)
    slave, outputs, wind = instance(unpacked, values, "first")
    run(slave, outputs, wind, 0.0, 40, gust_at=10)     # the gust is part of the state
    blob = slave.serializeFMUstate(slave.getFMUstate())
    reference = run(slave, outputs, wind, 0.4, 120)
    slave.terminate()
    slave.freeInstance()
    fresh, outputs2, wind2 = instance(unpacked, {}, "second")   # defaults, then restore
    fresh.setFMUstate(fresh.deSerializeFMUstate(blob))
    restored = run(fresh, outputs2, wind2, 0.4, 120)
    assert np.array_equal(reference, restored)
    fresh.terminate()
    fresh.freeInstance()


def test_capabilities_declared(unpacked):
    md, _ = unpacked
    assert md.coSimulation.canGetAndSetFMUstate and md.coSimulation.canSerializeFMUstate


# -- no absurd state is accepted (issue 25 §2) ------------------------------------------
#
# A state is checked the same way at fmi2DeSerializeFMUstate and fmi2SetFMUstate: its
# parameters as at fmi2ExitInitializationMode, its model state within the physical
# bounds of parafmu.model.simulation.Simulator.restored, with finite outputs. A state
# refused is fmi2Error naming the value and its accepted range; the instance is then in
# its error state, from which fmi2SetFMUstate (of a good state) or fmi2Reset recover it.

import ctypes
import json
import math
import struct
import sys

from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import fmi2Error, fmi2OK

#: The values written over every 8 bytes of a serialised state.
HUGE = (1e300, sys.float_info.max, -1e300)
#: The binary's frame before the slave's bytes: magic, machine state, reserved, size.
FRAME = 24


class LastMessage:
    """The FMU's logger, keeping its messages (status, text) of the current trial."""

    def __init__(self):
        self.messages = []

    def __call__(self, status, message):
        self.messages.append((status, message))

    def text(self):
        return "\n".join(m for _, m in self.messages)


def logged(unpacked, values=None, initialise=True, name="absurd"):
    log = LastMessage()
    inst = Instance(*unpacked, values or {}, name, logger=log, initialise=initialise,
                    logging_on=False)
    inst.log = log
    return inst


def status_of(call, *args):
    """(fmi2Status, result) of an fmpy call, its exception caught."""
    try:
        return fmi2OK, call(*args)
    except FMICallException as exc:
        return exc.status, None


def layout(blob: bytes) -> dict:
    """Byte offsets in a serialised CapsuleParachutes state: ``clock``, ``reals``,
    ``x`` (the model state) and ``peak`` (the peak tensions), and the header."""
    (length,) = struct.unpack_from("<Q", blob, FRAME)
    header = json.loads(blob[FRAME + 8:FRAME + 8 + length])
    reals, integers, booleans = header["counts"]
    clock = FRAME + 8 + length
    x = clock + 8 + 8 * reals + 4 * (integers + booleans)
    at = dict(header=header, clock=clock, reals=clock + 8)
    if header["arrays"]:   # after initialisation
        at.update(x=x, peak=x + 8 * header["arrays"][0])
    return at


def written(blob: bytes, offset: int, value: float) -> bytes:
    data = bytearray(blob)
    data[offset:offset + 8] = struct.pack("<d", value)
    return bytes(data)


def into(state, data: bytes) -> None:
    """Write ``data`` over the memory of an FMU state the FMU gave (fmi2GetFMUstate):
    its frame and the slave's bytes, as a serialised state holds them."""
    ctypes.memmove(state, data, len(data))


def stepped(inst, t0, steps, dt=0.01):
    rows = []
    for k in range(steps):
        inst.slave.doStep(t0 + k * dt, dt)
        rows.append(inst.slave.getReal(inst.outputs()))
    return np.array(rows)


@pytest.fixture(scope="module")
def after_half_a_second(unpacked):
    """An instance stepped 0.5 s with its state serialised, and the 0.1 s that follow."""
    inst = logged(unpacked)
    stepped(inst, 0.0, 50)
    state = inst.slave.getFMUstate()
    blob = bytes(inst.slave.serializeFMUstate(state))
    after = stepped(inst, 0.5, 10)
    yield inst, state, blob, after
    inst.slave.freeFMUstate(state)
    inst.close()


def trial(inst, data, state=None):
    """Deserialise ``data`` (or write it into ``state`` and skip deserialising), set the
    state, read every output: (status of the deserialisation, status of the set, the
    outputs or None)."""
    inst.log.messages.clear()
    if state is None:
        status, state = status_of(inst.slave.deSerializeFMUstate, data)
        if status != fmi2OK:
            return status, None, None
        owned = state
    else:
        into(state, data)
        status, owned = fmi2OK, None
    try:
        set_status, _ = status_of(inst.slave.setFMUstate, state)
        if set_status != fmi2OK:
            return status, set_status, None
        get_status, outputs = status_of(inst.slave.getReal, inst.outputs())
        assert get_status == fmi2OK, inst.log.text()
        return status, set_status, outputs
    finally:
        if owned is not None:
            inst.slave.freeFMUstate(owned)


def test_the_reproduction_of_issue_25_is_refused_naming_the_state(after_half_a_second):
    """Every state 1e300, or one state DBL_MAX, after a 0.5 s step: it was fmi2OK at
    both calls, then q = inf, capsule.a_n = nan, chute[1].tension = inf."""
    inst, good, blob, after = after_half_a_second
    at = layout(blob)["x"]
    every = bytearray(blob)
    every[at:at + 8 * 18] = np.full(18, 1e300).tobytes()
    cases = [(bytes(every), "capsule.r_n = 1e+300 m is not accepted: within +-1e+08 m"),
             (written(blob, at + 8 * 5, sys.float_info.max),
              "capsule.v_d = 1.7976931348623157e+308 m/s: the speed of capsule, "
              "1.79769e+308 m/s, is not accepted: at most 100000 m/s"),
             (written(blob, at + 8 * 8, sys.float_info.max),
              "chute[1].r_d = 1.7976931348623157e+308 m is not accepted: altitude -r_d "
              "within -10000 .. 1e+06 m")]
    for data, text in cases:
        assert trial(inst, data)[0] == fmi2Error
        assert "the FMU state is refused: " in inst.log.text()
        assert text in inst.log.text(), inst.log.text()
        assert inst.log.messages[-1][0] == fmi2Error
    # the instance is usable again from a good state, exactly as before
    inst.slave.setFMUstate(good)
    assert np.array_equal(stepped(inst, 0.5, 10), after)


@pytest.mark.parametrize("where, value, text", [
    ("clock", 1e300, "time = 1e+300 s is not accepted: from the run's start time 0.0 s to "
                     "1e+09 s after it"),
    ("clock", -1.0, "time = -1.0 s is not accepted"),
    ("peak", 1e300, "chute[1].peak_tension = 1e+300 N is not accepted: within +-1e+13 N"),
    ("capsule.mass", math.nan, "it holds a refused parameter: capsule.mass = nan is not "
                               "accepted: a finite number > 0 [kg]"),
    ("chute[2].riser_length", 1e300, "chute[2].riser_length = 1e+300 is not accepted"),
    ("wind.e", 1e6, "wind.e = 1000000.0 m/s, wind.d = 0.0 m/s: the wind input, 1e+06 "
                    "m/s, is not accepted: at most 100000 m/s"),
    ("wind.n", 1e200, "the wind input, 1e+200 m/s, is not accepted"),
    ("x", 1.0, "capsule.r_d = 1.0 m is not accepted: the capsule above the ground"),
])
def test_an_absurd_state_is_an_error_naming_the_value_and_its_range(
        after_half_a_second, where, value, text):
    """Each bound, at fmi2DeSerializeFMUstate, and the same at fmi2SetFMUstate of the
    state the FMU gave with the same bytes."""
    inst, good, blob, after = after_half_a_second
    at = layout(blob)
    if where in at:
        offset = at[where] + (8 * 2 if where == "x" else 0)   # x: capsule.r_d
    else:
        reals = [v.name for v in sorted(inst.vrs.values(), key=lambda v: v.valueReference)
                 if v.type == "Real"]   # the buffer of Reals, in declaration order
        offset = at["reals"] + 8 * reals.index(where)
    data = written(blob, offset, value)
    inst.slave.setFMUstate(good)
    copy = inst.slave.getFMUstate()
    before = inst.slave.getReal(inst.outputs())
    try:
        assert trial(inst, data)[0] == fmi2Error
        assert text in inst.log.text(), inst.log.text()
        assert trial(inst, data, state=copy)[:2] == (fmi2OK, fmi2Error)
        assert text in inst.log.text(), inst.log.text()
        # a refused state changes nothing: the outputs are those before it
        assert inst.slave.getReal(inst.outputs()) == before
    finally:
        inst.slave.freeFMUstate(copy)
    inst.slave.setFMUstate(good)
    assert np.array_equal(stepped(inst, 0.5, 10), after)


def every_huge_write(blob):
    for offset in range(len(blob) - 7):
        for value in HUGE:
            yield offset, value, written(blob, offset, value)


def test_no_output_is_non_finite_after_a_state_is_accepted(after_half_a_second):
    """The bar of issue 25 §2: a huge double (1e300, DBL_MAX, -1e300) written at every
    byte offset of a state serialised after 0.5 s; deserialised, set, every output read.
    A refusal is fmi2Error at fmi2DeSerializeFMUstate (never at the set that follows:
    deserialising refuses what setting would); after fmi2OK from both, every output is
    finite. Then the good state runs on exactly as before."""
    inst, good, blob, after = after_half_a_second
    refused = accepted = 0
    for offset, value, data in every_huge_write(blob):
        status, set_status, outputs = trial(inst, data)
        if status == fmi2OK:
            assert set_status == fmi2OK, (offset, value, inst.log.text())
            assert all(math.isfinite(v) for v in outputs), (offset, value)
            accepted += 1
        else:
            assert status == fmi2Error, (offset, value, status)
            assert inst.log.messages and inst.log.messages[-1][0] == fmi2Error
            refused += 1
    assert refused + accepted == 3 * (len(blob) - 7)
    # what is accepted: bytes of outputs (computed again at the state), unused table
    # cells, and values that stay in range (a write across two values leaves tiny or
    # nearly unchanged ones)
    assert refused > len(blob)
    inst.slave.setFMUstate(good)
    assert np.array_equal(stepped(inst, 0.5, 10), after)


@pytest.mark.slow
def test_setting_refuses_exactly_what_deserialising_refuses(after_half_a_second):
    """The same writes, into the memory of a state the FMU gave (fmi2GetFMUstate), set
    without deserialising: fmi2SetFMUstate answers as fmi2DeSerializeFMUstate did,
    with finite outputs after fmi2OK. The writes are into the slave's bytes only: the
    binary's frame holds the size of the memory, which fmi2SetFMUstate has to trust (a
    host writing there writes past what the FMU gave it)."""
    inst, good, blob, after = after_half_a_second
    inst.slave.setFMUstate(good)
    copy = inst.slave.getFMUstate()
    try:
        for offset, value, data in every_huge_write(blob):
            if offset < FRAME:
                continue
            status, _, _ = trial(inst, data)
            _, set_status, outputs = trial(inst, data, state=copy)
            assert set_status == status, (offset, value, inst.log.text())
            if set_status == fmi2OK:
                assert all(math.isfinite(v) for v in outputs), (offset, value)
    finally:
        into(copy, blob)
        inst.slave.setFMUstate(copy)
        inst.slave.freeFMUstate(copy)
    assert np.array_equal(stepped(inst, 0.5, 10), after)


def in_initialisation_mode(unpacked, values):
    inst = logged(unpacked, initialise=False, name="before")
    inst.slave.setupExperiment(startTime=0.0)
    inst.slave.enterInitializationMode()
    for name, value in values.items():
        inst.slave.setReal([inst.vrs[name].valueReference], [value])
    return inst


def test_a_state_before_initialisation_with_a_nan_parameter_is_refused(unpacked):
    """Captured in initialisation mode holding capsule.mass = NaN: it was accepted by
    fmi2DeSerializeFMUstate and fmi2SetFMUstate, and refused only at the next call. It
    is refused at both now, as fmi2ExitInitializationMode would refuse it; a state
    captured there with good values still restores and initialises."""
    inst = in_initialisation_mode(unpacked, {"capsule.mass": math.nan})
    bad = inst.slave.getFMUstate()
    blob = bytes(inst.slave.serializeFMUstate(bad))
    inst.slave.setReal([inst.vrs["capsule.mass"].valueReference], [9000.0])
    good = inst.slave.getFMUstate()
    text = ("the FMU state is refused: its values would not initialise: capsule.mass = nan "
            "is not accepted: a finite number > 0 [kg]")
    assert status_of(inst.slave.deSerializeFMUstate, blob)[0] == fmi2Error
    assert text in inst.log.text(), inst.log.text()
    inst.log.messages.clear()
    assert status_of(inst.slave.setFMUstate, bad)[0] == fmi2Error
    assert text in inst.log.text(), inst.log.text()
    inst.slave.setFMUstate(good)       # back in initialisation mode, mass 9000 kg
    assert inst.slave.getReal([inst.vrs["capsule.mass"].valueReference]) == [9000.0]
    inst.slave.exitInitializationMode()
    assert np.isfinite(stepped(inst, 0.0, 10)).all()
    for state in (bad, good):
        inst.slave.freeFMUstate(state)
    inst.close()


@pytest.mark.parametrize("aligned", [
    True, pytest.param(False, marks=pytest.mark.slow)])
def test_no_output_is_non_finite_after_a_state_before_initialisation_is_accepted(
        unpacked, aligned):
    """The bar on a state captured in initialisation mode, the huge doubles written at
    every offset (slow: each state accepted builds the initial state) or over each of
    its 8-byte values: a state accepted gives finite outputs at once (fmi2GetReal
    computes them there)."""
    inst = in_initialisation_mode(unpacked, {})
    good = inst.slave.getFMUstate()
    blob = bytes(inst.slave.serializeFMUstate(good))
    for offset, value, data in every_huge_write(blob):
        if aligned and offset % 8 != layout(blob)["clock"] % 8:
            continue
        status, set_status, outputs = trial(inst, data)
        assert status in (fmi2OK, fmi2Error), (offset, value)
        if status == fmi2OK:
            assert set_status == fmi2OK, (offset, value, inst.log.text())
            assert all(math.isfinite(v) for v in outputs), (offset, value)
    inst.slave.setFMUstate(good)
    inst.slave.exitInitializationMode()
    assert np.isfinite(stepped(inst, 0.0, 10)).all()
    inst.slave.freeFMUstate(good)
    inst.close()


def test_the_wind_fmu_accepts_no_state_that_initialisation_would_refuse(wind_fmu):
    """WindGust.fmu: a state in initialisation mode holding base_n = NaN was accepted and
    then answered wind.n = nan with fmi2OK. Both calls refuse it now; the bar (every
    offset, the huge doubles) holds for a state after a step, whose outputs are
    computed again from its parameters and time when it is set."""
    unpacked_wind = read_model_description(str(wind_fmu)), extract(str(wind_fmu))
    inst = logged(unpacked_wind, initialise=False, name="wind")
    vrs = {name: v.valueReference for name, v in inst.vrs.items()}
    inst.slave.setupExperiment(startTime=0.0)
    inst.slave.enterInitializationMode()
    inst.slave.setReal([vrs["base_n"]], [math.nan])
    bad = inst.slave.getFMUstate()
    assert status_of(inst.slave.deSerializeFMUstate,
                     bytes(inst.slave.serializeFMUstate(bad)))[0] == fmi2Error
    assert status_of(inst.slave.setFMUstate, bad)[0] == fmi2Error
    assert "the FMU state is refused: base_n = nan: accepted a finite number [m/s]" \
        in inst.log.text(), inst.log.text()
    inst.slave.freeFMUstate(bad)
    inst.slave.reset()
    inst.initialise({"base_n": 3.0, "step_n": 1e308, "step_time": 0.05})
    inst.slave.doStep(0.0, 0.1)
    good = inst.slave.getFMUstate()
    blob = bytes(inst.slave.serializeFMUstate(good))
    outputs = [vrs[f"wind.{a}"] for a in "ned"]
    inst.outputs = lambda: outputs
    for offset, value, data in every_huge_write(blob):
        status, set_status, values = trial(inst, data)
        assert status in (fmi2OK, fmi2Error), (offset, value)
        if status == fmi2OK:
            assert set_status == fmi2OK and all(map(math.isfinite, values)), (offset, value)
    inst.slave.setFMUstate(good)
    assert inst.slave.getReal(outputs) == [3.0 + 1e308, 0.0, 0.0]
    inst.slave.freeFMUstate(good)
    inst.close()
