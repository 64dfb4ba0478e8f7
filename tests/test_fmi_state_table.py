"""The FMI 2.0 co-simulation state machine, call by call and state by state.

The standard's table ("The allowed function calls in the respective states", FMI 2.0.x
section 4.2.4, State Machine of Calling Sequence from Master to Slave) is written out
below (ALLOWED) for the states the FMU enters: instantiated, initializationMode,
stepComplete, stepFailed, terminated and error. It never enters stepInProgress or
stepCanceled (no asynchronous steps: fmi2DoStep never returns fmi2Pending) nor fatal
(fmi2Fatal is never returned). The walk puts a fresh instance into each state and makes
each FMI call there through the binary's C functions (ctypes: the raw fmi2Status, no
wrapper): an allowed call answers as the FMU documents it, a refused one answers
fmi2Error with "illegal call sequence" and the state in its log message.

Also here, each with its own test, the points of issue 25 section 3:

* a step past the stop time of fmi2SetupExperiment is fmi2Error (section 2.1.6: "if
  the environment tries to compute past stopTime the FMU has to return fmi2Status =
  fmi2Error"), and a stop time before the start time is refused;
* stepFailed allows no fmi2DoStep and no fmi2Set*; fmi2SetFMUstate leaves it for the
  state the FMU state was taken in ("fmi2SetFMUstate transitions to the given state",
  the section's figure);
* fmi2GetFMUstate is allowed in the error state (the table's note 7).
"""

from __future__ import annotations

import ctypes
from ctypes import POINTER, byref, c_char_p, c_double, c_int, c_size_t, c_uint, c_void_p

import pytest
from fmpy import extract, read_model_description

from parafmu.fmu_src.instance import Instance

from test_fmu_misuse import status_of   # the call's fmi2Status, fmpy's raise caught

OK, WARNING, DISCARD, ERROR = 0, 1, 2, 3
DO_STEP_STATUS, PENDING_STATUS, LAST_SUCCESSFUL_TIME, TERMINATED_STATUS = 0, 1, 2, 3

STATES = ("instantiated", "initializationMode", "stepComplete", "stepFailed", "terminated",
          "error")
#: the state's name in the FMU's "not allowed in state '…'" message
STATE_TEXT = {"instantiated": "instantiated", "initializationMode": "initialization mode",
              "stepComplete": "step complete", "stepFailed": "step failed",
              "terminated": "terminated", "error": "error"}

# FMI 2.0.x section 4.2.4, the table of allowed calls, the columns of the states above
# (x, or a number: allowed when that condition on the variable holds: 1, 2, 3, 6 which
# variables may be set or got, 7 "always, but retrieved values are usable for debugging
# only", 8 "always, but if status is other than fmi2Terminated, retrieved values are
# useable for debugging only"). fmi2GetTypesPlatform, fmi2GetVersion (no instance) and
# fmi2Instantiate (none yet) are outside the walk.
_ = ""
TABLE = """
                              inst  init  sc    sf    term  err
fmi2SetDebugLogging           x     x     x     x     x     x
fmi2FreeInstance              x     x     x     x     x     x
fmi2SetupExperiment           x     _     _     _     _     _
fmi2EnterInitializationMode   x     _     _     _     _     _
fmi2ExitInitializationMode    _     x     _     _     _     _
fmi2Terminate                 _     _     x     x     _     _
fmi2Reset                     x     x     x     x     x     x
fmi2GetReal                   _     2     x     8     x     7
fmi2GetInteger                _     2     x     8     x     7
fmi2GetBoolean                _     2     x     8     x     7
fmi2GetString                 _     2     x     8     x     7
fmi2SetReal                   1     3     6     _     _     _
fmi2SetInteger                1     3     6     _     _     _
fmi2SetBoolean                1     3     6     _     _     _
fmi2SetString                 1     3     6     _     _     _
fmi2GetFMUstate               x     x     x     8     x     7
fmi2SetFMUstate               x     x     x     x     x     x
fmi2FreeFMUstate              x     x     x     x     x     x
fmi2SerializedFMUstateSize    x     x     x     x     x     x
fmi2SerializeFMUstate         x     x     x     x     x     x
fmi2DeSerializeFMUstate       x     x     x     x     x     x
fmi2GetDirectionalDerivative  _     x     x     8     x     7
fmi2SetRealInputDerivatives   x     x     x     _     _     _
fmi2GetRealOutputDerivatives  _     _     x     8     x     7
fmi2DoStep                    _     _     x     _     _     _
fmi2CancelStep                _     _     _     _     _     _
fmi2GetStatus                 _     _     x     x     x     _
fmi2GetRealStatus             _     _     x     x     x     _
fmi2GetIntegerStatus          _     _     x     x     x     _
fmi2GetBooleanStatus          _     _     x     x     x     _
fmi2GetStringStatus           _     _     x     x     x     _
"""
ALLOWED = {row.split()[0]: {state for state, cell in zip(STATES, row.split()[1:]) if cell != "_"}
           for row in TABLE.strip().splitlines()[1:]}

GROUND = {"init.h": 5.0, "init.v_d": 10.42, "init.equilibrium": True}


class Log(list):
    def __call__(self, status, message):
        self.append((status, message))

    def said(self, *parts):
        return any(all(p in m for p in parts) for _, m in self)


@pytest.fixture(scope="module")
def unpacked(fmu):
    return read_model_description(str(fmu)), extract(str(fmu))


@pytest.fixture(scope="module")
def lib(unpacked):
    """The FMU's binary with the FMI 2.0 prototypes (fmi2Functions.h)."""
    description, folder = unpacked
    name = description.coSimulation.modelIdentifier
    dll = ctypes.CDLL(f"{folder}/binaries/linux64/{name}.so")
    vrs, ints = POINTER(c_uint), POINTER(c_int)
    prototypes = {
        "fmi2SetDebugLogging": (c_void_p, c_int, c_size_t, c_void_p),
        "fmi2SetupExperiment": (c_void_p, c_int, c_double, c_double, c_int, c_double),
        "fmi2EnterInitializationMode": (c_void_p,),
        "fmi2ExitInitializationMode": (c_void_p,),
        "fmi2Terminate": (c_void_p,),
        "fmi2Reset": (c_void_p,),
        "fmi2GetReal": (c_void_p, vrs, c_size_t, POINTER(c_double)),
        "fmi2GetInteger": (c_void_p, vrs, c_size_t, ints),
        "fmi2GetBoolean": (c_void_p, vrs, c_size_t, ints),
        "fmi2GetString": (c_void_p, vrs, c_size_t, POINTER(c_char_p)),
        "fmi2SetReal": (c_void_p, vrs, c_size_t, POINTER(c_double)),
        "fmi2SetInteger": (c_void_p, vrs, c_size_t, ints),
        "fmi2SetBoolean": (c_void_p, vrs, c_size_t, ints),
        "fmi2SetString": (c_void_p, vrs, c_size_t, POINTER(c_char_p)),
        "fmi2GetFMUstate": (c_void_p, POINTER(c_void_p)),
        "fmi2SetFMUstate": (c_void_p, c_void_p),
        "fmi2FreeFMUstate": (c_void_p, POINTER(c_void_p)),
        "fmi2SerializedFMUstateSize": (c_void_p, c_void_p, POINTER(c_size_t)),
        "fmi2SerializeFMUstate": (c_void_p, c_void_p, c_char_p, c_size_t),
        "fmi2DeSerializeFMUstate": (c_void_p, c_char_p, c_size_t, POINTER(c_void_p)),
        "fmi2GetDirectionalDerivative": (c_void_p, vrs, c_size_t, vrs, c_size_t,
                                         POINTER(c_double), POINTER(c_double)),
        "fmi2SetRealInputDerivatives": (c_void_p, vrs, c_size_t, ints, POINTER(c_double)),
        "fmi2GetRealOutputDerivatives": (c_void_p, vrs, c_size_t, ints, POINTER(c_double)),
        "fmi2DoStep": (c_void_p, c_double, c_double, c_int),
        "fmi2CancelStep": (c_void_p,),
        "fmi2GetStatus": (c_void_p, c_int, ints),
        "fmi2GetRealStatus": (c_void_p, c_int, POINTER(c_double)),
        "fmi2GetIntegerStatus": (c_void_p, c_int, ints),
        "fmi2GetBooleanStatus": (c_void_p, c_int, ints),
        "fmi2GetStringStatus": (c_void_p, c_int, POINTER(c_char_p)),
    }
    for function, argtypes in prototypes.items():
        getattr(dll, function).argtypes = argtypes
        getattr(dll, function).restype = c_int
    dll.fmi2FreeInstance.argtypes, dll.fmi2FreeInstance.restype = (c_void_p,), None
    assert set(prototypes) | {"fmi2FreeInstance"} == set(ALLOWED)
    return dll


def instance_in(unpacked, state, values=None):
    """A fresh instance driven into ``state`` (fmpy for the way there), and its log."""
    log = Log()
    values = GROUND if state == "stepFailed" else (values or {})
    inst = Instance(*unpacked, values, f"walk-{state}", logger=log,
                    initialise=state not in ("instantiated", "initializationMode"))
    slave = inst.slave
    if state == "initializationMode":
        slave.setupExperiment(startTime=0.0)
        slave.enterInitializationMode()
    elif state == "stepFailed":
        assert status_of(slave.doStep, 0.0, 0.5) == DISCARD     # the ground: refused
    elif state in ("stepComplete", "terminated", "error"):
        slave.doStep(0.0, 0.01)
        if state == "terminated":
            slave.terminate()
        elif state == "error":
            assert status_of(slave.doStep, 0.01, -1.0) == ERROR   # a bad step size
    del log[:]
    return inst, log


def vr(inst, name):
    return inst.vrs[name].valueReference


def _arrays(ctype, *values):
    return (ctype * max(1, len(values)))(*values)


def call(lib, inst, function, state):
    """Make FMI call ``function`` on the instance with arguments it accepts where it is
    allowed (a variable meeting the table's condition for the state, a state of the
    instance's own); its fmi2Status (None for fmi2FreeInstance)."""
    c = inst.slave.component
    f = getattr(lib, function)
    h = _arrays(c_uint, vr(inst, "h"))
    none = _arrays(c_uint)
    if function == "fmi2FreeInstance":
        return f(c)
    if function == "fmi2SetDebugLogging":
        return f(c, 1, 0, None)
    if function == "fmi2SetupExperiment":
        return f(c, 0, 0.0, 0.0, 0, 0.0)
    if function in ("fmi2EnterInitializationMode", "fmi2ExitInitializationMode",
                    "fmi2Terminate", "fmi2Reset", "fmi2CancelStep"):
        return f(c)
    if function == "fmi2GetReal":          # an output: condition 2
        return f(c, h, 1, _arrays(c_double, 0.0))
    if function == "fmi2SetReal":          # conditions 1 and 3: a fixed parameter; 6: an input
        name = "capsule.mass" if state in ("instantiated", "initializationMode") else "wind.e"
        value = inst.vrs[name].start
        return f(c, _arrays(c_uint, vr(inst, name)), 1,
                 _arrays(c_double, float(value) if value is not None else 0.0))
    if function in ("fmi2GetInteger", "fmi2GetBoolean", "fmi2SetInteger", "fmi2SetBoolean"):
        return f(c, none, 0, _arrays(c_int))    # no Integer, Boolean output or input
    if function in ("fmi2GetString", "fmi2SetString"):
        return f(c, none, 0, _arrays(c_char_p))  # no String variable
    if function == "fmi2DoStep":
        return f(c, 0.01, 0.01, 0)
    if function in ("fmi2GetStatus", "fmi2GetIntegerStatus"):
        return f(c, DO_STEP_STATUS, byref(c_int()))
    if function == "fmi2GetRealStatus":
        return f(c, LAST_SUCCESSFUL_TIME, byref(c_double()))
    if function == "fmi2GetBooleanStatus":
        return f(c, TERMINATED_STATUS, byref(c_int()))
    if function == "fmi2GetStringStatus":
        return f(c, PENDING_STATUS, byref(c_char_p()))
    if function == "fmi2GetDirectionalDerivative":
        u = _arrays(c_uint, vr(inst, "wind.e"))
        return f(c, u, 1, h, 1, _arrays(c_double, 1.0), _arrays(c_double, 0.0))
    if function == "fmi2SetRealInputDerivatives":
        return f(c, _arrays(c_uint, vr(inst, "wind.e")), 1, _arrays(c_int, 1),
                 _arrays(c_double, 0.0))
    if function == "fmi2GetRealOutputDerivatives":
        return f(c, h, 1, _arrays(c_int, 1), _arrays(c_double, 0.0))
    # the FMU-state calls: on a state of the instance's own, taken just before (the
    # table allows fmi2GetFMUstate in every state: asserted on its own row)
    saved = c_void_p()
    if function != "fmi2GetFMUstate":
        assert lib.fmi2GetFMUstate(c, byref(saved)) == OK
    size = c_size_t()
    if function in ("fmi2SerializeFMUstate", "fmi2DeSerializeFMUstate"):
        assert lib.fmi2SerializedFMUstateSize(c, saved, byref(size)) == OK
    try:
        if function == "fmi2GetFMUstate":
            return f(c, byref(saved))
        if function == "fmi2SetFMUstate":
            return f(c, saved)
        if function == "fmi2FreeFMUstate":
            return f(c, byref(saved))
        if function == "fmi2SerializedFMUstateSize":
            return f(c, saved, byref(size))
        buffer = ctypes.create_string_buffer(size.value)
        if function == "fmi2SerializeFMUstate":
            return f(c, saved, buffer, size.value)
        assert lib.fmi2SerializeFMUstate(c, saved, buffer, size.value) == OK
        copy = c_void_p()
        status = f(c, buffer, size.value, byref(copy))
        lib.fmi2FreeFMUstate(c, byref(copy))
        return status
    finally:
        lib.fmi2FreeFMUstate(c, byref(saved))


#: what an allowed call answers, where not fmi2OK
ANSWER = {
    # no asynchronous steps: no status of a pending step, no integer status
    "fmi2GetStatus": DISCARD, "fmi2GetIntegerStatus": DISCARD, "fmi2GetStringStatus": DISCARD,
    # providesDirectionalDerivative, canInterpolateInputs false, maxOutputDerivativeOrder 0
    "fmi2GetDirectionalDerivative": ERROR, "fmi2SetRealInputDerivatives": ERROR,
    "fmi2GetRealOutputDerivatives": ERROR,
}


@pytest.mark.parametrize("state", STATES)
def test_every_call_in_every_state_follows_the_standards_table(unpacked, lib, state):
    """Allowed where FMI 2.0.x section 4.2.4's table has a mark, else "illegal call
    sequence" (fmi2Error) naming the call and the state; each call on a fresh instance."""
    wrong = []
    for function, states in ALLOWED.items():
        inst, log = instance_in(unpacked, state)
        status = call(lib, inst, function, state)
        illegal = log.said(f"{function}: illegal call sequence: not allowed in state "
                           f"'{STATE_TEXT[state]}'")
        if state in states:
            expected = None if function == "fmi2FreeInstance" else ANSWER.get(function, OK)
            if illegal or status != expected:
                wrong.append(f"{function} allowed in {state}: answered {status}, "
                             f"expected {expected}: {log}")
            if expected == ERROR and not log.said(function, "not provided"):
                wrong.append(f"{function} in {state}: no 'not provided' message: {log}")
        elif status != ERROR or not illegal:
            wrong.append(f"{function} refused in {state}: answered {status}: {log}")
        if function != "fmi2FreeInstance":
            inst.slave.freeInstance()
    assert not wrong, "\n".join(wrong)


# -- the stop time (FMI 2.0.x section 2.1.6) ---------------------------------------------

def experiment(unpacked, start=0.0, stop=None):
    """An instance set up with ``stop`` (None: no stop time) and initialised."""
    log = Log()
    inst = Instance(*unpacked, {}, "stop", logger=log, initialise=False)
    inst.slave.setupExperiment(startTime=start, stopTime=stop)
    inst.slave.enterInitializationMode()
    inst.slave.exitInitializationMode()
    return inst, log


def test_a_step_past_the_stop_time_is_an_error(unpacked):
    inst, log = experiment(unpacked, stop=1.0)
    h = [inst.vrs["h"].valueReference]
    before = inst.slave.getReal(h)
    assert status_of(inst.slave.doStep, 0.0, 5.0) == ERROR
    assert log.said("fmi2DoStep: computing past the stop time", "ends at 5 s",
                    "stopTime = 1 s", "2.1.6"), log
    assert inst.slave.getReal(h) == before                  # nothing computed
    # the error state: no step, until fmi2Reset (which drops the stop time)
    assert status_of(inst.slave.doStep, 0.0, 0.5) == ERROR
    inst.slave.reset()
    inst.initialise({})
    inst.slave.doStep(0.0, 5.0)
    inst.close()


def test_steps_up_to_the_stop_time_are_accepted_to_a_round_off(unpacked):
    """Steps onto the stop time, as masters compute them (ten steps of 0.1 s summed end
    at 0.9999999999999999 s), and ends past it by round-off only: up to 1e-9 max(1 s,
    |stopTime|) (math.isclose's relative tolerance, to which fmpy steps)."""
    inst, log = experiment(unpacked, stop=1.0)
    t = 0.0
    for _ in range(10):
        inst.slave.doStep(t, 0.1)
        t += 0.1
    assert t != 1.0 and abs(t - 1.0) < 1e-15
    inst.close()
    for end, status in [(1.0 + 5e-10, OK), (1.0 + 2e-9, ERROR)]:
        inst, log = experiment(unpacked, stop=1.0)
        assert status_of(inst.slave.doStep, 0.0, end) == status, (end, log)
        inst.close()
    for end, status in [(100.0 + 5e-8, OK), (100.0 + 2e-7, ERROR)]:   # relative: 1e-7 s
        inst, log = experiment(unpacked, stop=100.0)
        assert status_of(inst.slave.doStep, 0.0, end) == status, (end, log)
        inst.close()


def test_without_a_stop_time_any_step_is_accepted(unpacked):
    inst, log = experiment(unpacked, stop=None)
    inst.slave.doStep(0.0, 5.0)
    inst.close()


def test_the_stop_time_is_part_of_the_fmu_state(unpacked):
    """A state of an instance with a stop time, restored into one without: the stop
    time comes with it (the slave keeps it; the binary reads it from there)."""
    a, _ = experiment(unpacked, stop=1.0)
    blob = a.slave.serializeFMUstate(a.slave.getFMUstate())
    a.close()
    b, log = experiment(unpacked, stop=None)
    b.slave.setFMUstate(b.slave.deSerializeFMUstate(blob))
    assert status_of(b.slave.doStep, 0.0, 5.0) == ERROR
    assert log.said("computing past the stop time", "stopTime = 1 s")
    b.close()


@pytest.mark.parametrize("start, stop", [(2.0, 1.0), (0.0, -1e-3), (0.0, float("nan"))])
def test_a_stop_time_before_the_start_time_is_an_error(unpacked, start, stop):
    log = Log()
    inst = Instance(*unpacked, {}, "stop", logger=log, initialise=False)
    assert status_of(inst.slave.setupExperiment, None, start, stop) == ERROR
    assert log.said("fmi2SetupExperiment: stopTime = ", f"is before startTime = {start:g}"), log
    # the error state
    assert status_of(inst.slave.enterInitializationMode) == ERROR
    inst.slave.freeInstance()


def test_a_stop_time_equal_to_the_start_time_or_undefined_is_accepted(unpacked, lib):
    inst = Instance(*unpacked, {}, "stop", initialise=False)
    inst.slave.setupExperiment(startTime=1.0, stopTime=1.0)
    inst.slave.freeInstance()
    inst = Instance(*unpacked, {}, "stop", initialise=False)
    # stopTimeDefined = fmi2False: stopTime is "meaningless" (section 2.1.6)
    assert lib.fmi2SetupExperiment(inst.slave.component, 0, 0.0, 2.0, 0, 1.0) == OK
    inst.slave.enterInitializationMode()
    inst.slave.exitInitializationMode()
    inst.slave.doStep(2.0, 5.0)
    inst.close()


# -- stepFailed ----------------------------------------------------------------------------

def test_set_fmu_state_leaves_step_failed_for_step_complete(unpacked):
    """After fmi2Discard the status getters answer, and fmi2SetFMUstate with a state
    taken in stepComplete goes back there: fmi2SetReal and fmi2DoStep are allowed again,
    and the run is the one that never tried the refused step."""
    log = Log()
    inst = Instance(*unpacked, GROUND, "failed", logger=log)
    slave, h = inst.slave, [vr(inst, "h")]
    slave.doStep(0.0, 0.1)
    state = slave.getFMUstate()
    slave.doStep(0.1, 0.1)
    reference = slave.getReal(h)
    slave.setFMUstate(state)
    assert status_of(slave.doStep, 0.1, 0.5) == DISCARD
    assert slave.getRealStatus(LAST_SUCCESSFUL_TIME) == pytest.approx(0.1)
    assert slave.getBooleanStatus(TERMINATED_STATUS)       # the FMU asks to end the run
    slave.setFMUstate(state)
    assert not slave.getBooleanStatus(TERMINATED_STATUS)
    slave.setReal([vr(inst, "wind.e")], [0.0])
    slave.doStep(0.1, 0.1)
    assert slave.getReal(h) == reference
    assert not log.said("illegal call sequence"), log
    slave.freeFMUstate(state)
    inst.close()


def test_a_state_taken_in_step_failed_restores_step_failed(unpacked):
    """ "fmi2SetFMUstate transitions to the given state": one taken after a discard
    brings the instance back to stepFailed, from stepComplete."""
    log = Log()
    inst = Instance(*unpacked, GROUND, "failed", logger=log)
    slave = inst.slave
    before = slave.getFMUstate()
    assert status_of(slave.doStep, 0.0, 0.5) == DISCARD
    failed = slave.getFMUstate()
    slave.setFMUstate(before)
    slave.doStep(0.0, 0.1)
    slave.setFMUstate(failed)
    assert slave.getBooleanStatus(TERMINATED_STATUS)
    assert status_of(slave.doStep, 0.0, 0.1) == ERROR
    assert log.said("fmi2DoStep: illegal call sequence", "'step failed'")
    for s in (before, failed):
        slave.freeFMUstate(s)
    inst.close()


# -- the error state -----------------------------------------------------------------------

@pytest.mark.parametrize("origin", ["instantiated", "initialisation", "stepping"])
def test_get_fmu_state_is_allowed_in_the_error_state(unpacked, origin):
    """Note 7 of the table: fmi2GetFMUstate in error (its values for debugging). Its
    state serialises and restores to the error state, unless it holds a value that
    would not initialise (then it is refused, as any such state); a state taken before
    the error restores the run, which goes on as it would have."""
    log = Log()
    inst = Instance(*unpacked, {}, "error", logger=log, initialise=origin == "stepping")
    slave = inst.slave
    h = [vr(inst, "h")]
    if origin == "instantiated":
        assert status_of(slave.setReal, h, [1.0]) == ERROR           # an output set
    elif origin == "initialisation":
        slave.setupExperiment(startTime=0.0)
        slave.enterInitializationMode()
        slave.setReal([vr(inst, "capsule.mass")], [-1.0])
        assert status_of(slave.exitInitializationMode) == ERROR       # refused
    else:
        slave.doStep(0.0, 0.01)
        good = slave.getFMUstate()
        reference = []
        for k in range(1, 4):
            slave.doStep(0.01 * k, 0.01)
            reference.append(slave.getReal(h))
        slave.setFMUstate(good)
        assert status_of(slave.doStep, 0.01, -1.0) == ERROR
    error_state = slave.getFMUstate()
    assert not log.said("fmi2GetFMUstate: illegal call sequence")
    blob = slave.serializeFMUstate(error_state)
    if origin == "initialisation":
        # it holds the refused capsule.mass = -1: a state that would not initialise is
        # refused where it is read back (issue 25 section 2), naming the value
        assert status_of(slave.deSerializeFMUstate, blob) == ERROR
        assert status_of(slave.setFMUstate, error_state) == ERROR
        assert log.said("capsule.mass")
        slave.freeFMUstate(error_state)
        slave.freeInstance()
        return
    copy = slave.deSerializeFMUstate(blob)
    slave.setFMUstate(copy)
    assert status_of(slave.doStep, 0.01, 0.01) == ERROR              # still the error state
    assert log.said("fmi2DoStep: illegal call sequence", "'error'")
    if origin == "stepping":
        slave.setFMUstate(good)                                      # back to stepComplete
        again = []
        for k in range(1, 4):
            slave.doStep(0.01 * k, 0.01)
            again.append(slave.getReal(h))
        assert again == reference
        slave.freeFMUstate(good)
    for s in (error_state, copy):
        slave.freeFMUstate(s)
    slave.freeInstance()


def test_an_error_in_terminated_leaves_the_instance_terminated(unpacked):
    """The figure of section 4.2.4 leads to error from the states "under evaluation"
    (instantiated to slaveInitialized) only: after fmi2Terminate a refused call answers
    fmi2Error and the instance stays terminated (fmi2GetStatus, which error does not
    allow, still answers)."""
    log = Log()
    inst = Instance(*unpacked, {}, "terminated", logger=log)
    slave = inst.slave
    slave.doStep(0.0, 0.01)
    slave.terminate()
    assert status_of(slave.doStep, 0.01, 0.01) == ERROR
    assert log.said("fmi2DoStep: illegal call sequence", "'terminated'")
    assert slave.getRealStatus(LAST_SUCCESSFUL_TIME) == pytest.approx(0.01)
    assert status_of(slave.terminate) == ERROR
    assert log.said("fmi2Terminate: illegal call sequence", "'terminated'")
    slave.freeInstance()
