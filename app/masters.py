"""Run a case through the built FMU in two independent co-simulation masters.

* **libcosim** (DNV's Open Simulation Platform, through ``libcosimpy``): fixed-step
  execution with integer-nanosecond time, start values set with the setter of each
  variable's type, outputs recorded by a time-series observer.
* **Ecos** (through ``ecospy``; the native library needs Debian's ``libtbb12``): a
  simulation structure with a parameter set, stepped one communication step at a time
  (``step(1)``, not ``step_until``) and read after every step.

Both return the same kind of structured array as :func:`parafmu.app.runner.run_case_fmu`
(fields ``time`` and the outputs, on the grid 0, step, …, stop_time) with the case's
start values and communication step. With ``wind_fmu`` the case's constant and step
wind is taken from the capsule's parameters and produced instead by the ``WindGust``
FMU (:mod:`parafmu.fmu_src.build_wind`), whose outputs ``wind.n|e|d`` are connected to
the capsule's inputs of the same names: the same system as fmpy driving the capsule
with :func:`parafmu.app.runner.wind_input`.

Failures raise with what failed: :class:`MasterError` for a model that cannot load, a
start value or connection the master refuses, a start value that did not take effect
or a model that would fail its initialisation; :class:`~parafmu.app.runner.IncompleteRun`
for a run that stopped before the stop time.

Two behaviours of the masters shape this module (both checked on libcosimpy 0.0.6 and
ecospy 0.7.2):

* A model that fails ``fmi2ExitInitializationMode`` (the capsule FMU answers fmi2Error,
  naming the parameter) makes libcosim abort the whole process (an uncaught
  ``cosim::error``, ``std::terminate``), and Ecos ignores the failure and runs on with
  unset (zero) outputs.
  The initialisation the FMU will do is therefore run here first, in-process with the
  same model code (:func:`preflight`): a case the FMU would refuse raises a
  :class:`MasterError` naming the parameter, before any master sees it.
* Ecos ignores every status a model returns from ``fmi2DoStep``: a refused step
  (``fmi2Discard``, e.g. ground reached) leaves the capsule's outputs frozen while the
  time runs on (each further step is an illegal call after the discard, answered
  fmi2Error, which Ecos ignores as well). A step after which the capsule's position has not moved although its
  velocity is not zero cannot be a step of the model, so it is reported as the end
  of the run (:class:`IncompleteRun`).

* Neither master checks much before it crashes: libcosimpy segfaults on an FMU path
  it cannot load, Ecos on an FMU without a binary for the platform, and Ecos applies a
  parameter set without telling which names it used. Every FMU is therefore read
  first (file, model description, co-simulation interface, binary for this platform,
  every start value's name), and after the run the start values are read back from
  the master and compared with those meant.

libcosimpy 0.0.6 also drops the last sample of a time series read from step 0 (it
counts the returned samples by the step numbers that are not 0); the samples are read
here through the same C function with its own count. libcosim logs to stdout; its
level is set to ERROR here (the FMU's reason for a refused step is logged at DEBUG).
"""

from __future__ import annotations

import math
from ctypes import POINTER, c_double, c_int, c_int64, c_size_t, c_uint32
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..model.interface import INPUT_NAMES
from ..model.layout import state_names
from ..model.parameters import ParameterError, replace_windfield
from .runner import IncompleteRun, start_values

#: Instance names of the capsule and the wind source in every master and in the OSP file.
CAPSULE = "capsule"
WIND = "wind"
#: (wind-source output, capsule input) pairs.
WIND_CONNECTIONS = tuple((name, name) for name in INPUT_NAMES)
#: Capsule outputs always recorded: the Ecos step check and the initialisation check.
_WATCHED = tuple(name for name, _, _ in state_names(0)) + ("rho",)
_PARAMETER_SET = "parafmu"


class MasterError(RuntimeError):
    """A co-simulation master refused a model, a start value or a connection, or a
    model would fail its initialisation."""


# -- the system: models, start values, connections ----------------------------------

@dataclass
class Model:
    """One FMU instance of a system: instance name, FMU path, start values by name."""

    name: str
    path: Path
    values: dict
    types: dict = field(default_factory=dict)     # variable name -> FMI type name
    outputs: list = field(default_factory=list)   # output names, model-description order

    def typed(self, name):
        """The start value of ``name`` as the Python type of the variable's FMI type."""
        kind = self.types[name]
        value = self.values[name]
        if kind == "Real":
            return float(value)
        if kind == "Integer":
            return int(value)
        if kind == "Boolean":
            return bool(value)
        raise MasterError(f"{self.name}: start value of {name} has the unsupported type {kind}")


def wind_source_values(params):
    """Start values of the ``WindGust`` FMU that produce the case's constant and step
    wind, and the parameters with that wind removed (profiles stay): the connected
    counterpart of :func:`parafmu.app.runner.wind_input`."""
    w = params.windfield
    values = {f"base_{a}": float(getattr(w, a)) for a in "ned"}
    values.update({f"step_{a}": float(getattr(w, f"shear_{a}")) for a in "ned"})
    values["step_time"] = float(w.shear_time)
    return values, replace_windfield(params, n=0.0, e=0.0, d=0.0, shear_n=0.0, shear_e=0.0,
                                     shear_d=0.0)


def wind_at(values: dict, time: float) -> list[float]:
    """The wind source's outputs at ``time`` (its rule, for the preflight)."""
    ts = values["step_time"]
    stepped = time >= ts or math.isclose(time, ts, rel_tol=1e-9)
    return [values[f"base_{a}"] + (values[f"step_{a}"] if stepped else 0.0) for a in "ned"]


def _read_description(path: Path, role: str):
    import fmpy
    from fmpy import read_model_description

    path = Path(path)
    if not path.is_file():
        raise MasterError(f"{role} FMU {path}: no such file")
    try:
        description = read_model_description(str(path))
    except Exception as exc:  # a broken archive or description
        raise MasterError(f"{role} FMU {path} cannot be loaded: {exc}") from exc
    if description.coSimulation is None:
        raise MasterError(f"{role} FMU {path} has no co-simulation interface")
    if fmpy.platform not in fmpy.supported_platforms(str(path)):
        # Ecos 0.7 crashes (segmentation fault) on an FMU without a binary for the host
        raise MasterError(f"{role} FMU {path} has no binary for this platform "
                          f"({fmpy.platform})")
    return description


def _model(name: str, path, values: dict) -> Model:
    description = _read_description(Path(path), name)
    types = {v.name: v.type for v in description.modelVariables}
    unknown = sorted(set(values) - set(types))
    if unknown:
        raise MasterError(f"{name} FMU {path} has no variable(s) {', '.join(unknown)}")
    outputs = [v.name for v in description.modelVariables if v.causality == "output"]
    return Model(name, Path(path), dict(values), types, outputs)


@dataclass
class System:
    """A case as a system of FMUs: the capsule alone, or wind source → capsule."""

    case: object
    models: list
    connections: list            # (source instance, output, sink instance, input)
    initial_wind: list           # wind input of the capsule at the start [m/s]
    params: object               # the capsule's parameters (wind removed if connected)
    steps: int

    @property
    def capsule(self) -> Model:
        return self.models[0]

    @property
    def step_ns(self) -> int:
        return round(self.case.step * 1e9)


def communication_steps(case) -> int:
    """Number of communication steps of ``case`` (its stop time must be on the grid)."""
    n = round(case.stop_time / case.step)
    if n < 1 or not math.isclose(n * case.step, case.stop_time, rel_tol=1e-9):
        raise ValueError(f"{case.id}: stop time {case.stop_time:g} s is not a multiple of "
                         f"the communication step {case.step:g} s")
    return n


def build_system(case, fmu, wind_fmu=None) -> System:
    """The models, start values and connections that run ``case``."""
    params = case.params
    models, connections, wind = [], [], [0.0, 0.0, 0.0]
    if wind_fmu is not None:
        wind_values, params = wind_source_values(params)
        wind = wind_at(wind_values, 0.0)
        models.append(_model(WIND, wind_fmu, wind_values))
        connections = [(WIND, src, CAPSULE, dst) for src, dst in WIND_CONNECTIONS]
    models.insert(0, _model(CAPSULE, fmu, start_values(params)))
    return System(case, models, connections, wind, params, communication_steps(case))


def preflight(system: System) -> None:
    """Run the initialisation the FMUs will run (same model code, in-process).

    Raises
    ------
    MasterError
        The capsule (or the wind source) would fail ``fmi2ExitInitializationMode``;
        the message names the parameter. libcosim would abort the process on it and
        Ecos would run on without it.
    """
    from ..model.simulation import DomainError, Simulator

    case = system.case
    for model in system.models[1:]:
        for name, value in model.values.items():
            if not math.isfinite(value):
                raise MasterError(f"{case.id}: {model.name} FMU would fail its "
                                  f"initialisation: {name} = {value!r}: accepted a finite number")
    try:
        Simulator(system.params, start_time=0.0, wind=system.initial_wind)
    except (ParameterError, DomainError) as exc:
        raise MasterError(f"{case.id}: the capsule FMU would fail its initialisation "
                          f"({exc}); not handed to the master") from exc


def _recorded(system: System, output) -> tuple[list, list]:
    """(names returned, names recorded): the requested outputs plus the watched ones."""
    capsule = system.capsule
    names = list(capsule.outputs) if output is None else list(output)
    missing = [n for n in names if n not in capsule.outputs]
    if missing:
        raise MasterError(f"capsule FMU has no output(s) {', '.join(missing)}")
    return names, names + [n for n in _WATCHED if n not in names]


def _structured(times, columns: dict, names) -> np.ndarray:
    result = np.empty(len(times), dtype=[("time", np.float64)] + [(n, np.float64) for n in names])
    result["time"] = times
    for name in names:
        result[name] = columns[name]
    return result


def _check_applied(master: str, model: Model, read: dict) -> None:
    wrong = [f"{k} = {read[k]!r} (set {model.typed(k)!r})" for k in model.values
             if read[k] != model.typed(k)]
    if wrong:
        raise MasterError(f"{master}: start values of {model.name} did not take effect: "
                          + "; ".join(wrong[:5]) + (" …" if len(wrong) > 5 else ""))


def _incomplete(case, master: str, time: float, reason: str) -> IncompleteRun:
    return IncompleteRun(f"{case.id}: {master} stopped at t = {time:.6g} s before the stop "
                         f"time {case.stop_time:g} s: {reason}")


# -- libcosim -------------------------------------------------------------------------

_LIBCOSIM_READY = False


def _libcosim():
    """Import libcosimpy with its log output at ERROR (it logs to stdout otherwise)."""
    global _LIBCOSIM_READY
    from libcosimpy import CosimLogging

    if not _LIBCOSIM_READY:
        CosimLogging.log_output_level(CosimLogging.CosimLogLevel.ERROR)
        _LIBCOSIM_READY = True
    import libcosimpy.CosimEnums as enums
    import libcosimpy.CosimExecution as execution
    import libcosimpy.CosimObserver as observer
    import libcosimpy.CosimSlave as slave
    return execution, slave, observer, enums


def _libcosim_error() -> str:
    from libcosimpy._internal import get_last_error_message

    return (get_last_error_message() or "no message").strip()


def _libcosim_samples(observer, index: int, reference: int, count: int):
    """(values, step numbers, times [ns]) of a real time series from step 0."""
    from libcosimpy._internal import libcosimc, wrap_function
    from libcosimpy.CosimObserver import CosimObserver

    function = wrap_function(
        lib=libcosimc(), funcname="cosim_observer_slave_get_real_samples",
        argtypes=[POINTER(CosimObserver), c_int, c_uint32, c_int64, c_size_t,
                  POINTER(c_double), POINTER(c_int64), POINTER(c_int64)],
        restype=c_int64)
    values, steps, times = (c_double * count)(), (c_int64 * count)(), (c_int64 * count)()
    got = function(observer.ptr(), index, reference, 0, count, values, steps, times)
    if got < 0:
        raise MasterError(f"libcosim: reading the recorded samples failed: {_libcosim_error()}")
    return (np.array(values[:got]), np.array(steps[:got], dtype=np.int64),
            np.array(times[:got], dtype=np.int64))


class _LibcosimSetup:
    """Slave indices and variable descriptions of an execution (built or loaded)."""

    def __init__(self, execution, names):
        _, _, _, enums = _libcosim()
        self.execution = execution
        self.index, self.variables = {}, {}
        for name in names:
            index = execution.slave_index_from_instance_name(name)
            if index is None:
                raise MasterError(f"libcosim: the execution has no instance {name!r}")
            self.index[name] = index
            self.variables[name] = {v.name.decode(): v for v in execution.slave_variables(index)}
        self.enums = enums

    def variable(self, instance, name):
        try:
            return self.variables[instance][name]
        except KeyError:
            raise MasterError(f"libcosim: {instance} has no variable {name!r}") from None


def _libcosim_set_start_values(setup: _LibcosimSetup, model: Model) -> None:
    """Set every start value with the setter of the variable's type; check each."""
    ex, enums = setup.execution, setup.enums
    setters = {enums.CosimVariableType.REAL: ex.real_initial_value,
               enums.CosimVariableType.INTEGER: ex.integer_initial_value,
               enums.CosimVariableType.BOOLEAN: ex.boolean_initial_value}
    index = setup.index[model.name]
    for name in model.values:
        variable = setup.variable(model.name, name)
        kind = enums.CosimVariableType(variable.type)
        if kind not in setters:
            raise MasterError(f"libcosim: {model.name}.{name} has the unsupported type {kind.name}")
        value = model.typed(name)
        if not setters[kind](index, variable.reference, value):
            raise MasterError(f"libcosim refused the start value {model.name}.{name} = "
                              f"{value!r} ({kind.name}): {_libcosim_error()}")


def _libcosim_read_back(setup: _LibcosimSetup, observer, model: Model) -> dict:
    enums = setup.enums
    readers = {enums.CosimVariableType.REAL: observer.last_real_values,
               enums.CosimVariableType.INTEGER: observer.last_integer_values,
               enums.CosimVariableType.BOOLEAN: observer.last_boolean_values}
    by_type: dict = {}
    for name in model.values:
        variable = setup.variable(model.name, name)
        by_type.setdefault(enums.CosimVariableType(variable.type), []).append(
            (name, variable.reference))
    read = {}
    for kind, items in by_type.items():
        values = readers[kind](setup.index[model.name], [vr for _, vr in items])
        read.update({name: value for (name, _), value in zip(items, values)})
    return read


def run_libcosim_execution(execution, system: System, names, recorded, check_models=()):
    """Step a prepared libcosim execution over the case and return the outputs.

    ``check_models``: models whose start values are read back after the run and
    compared with the values meant (a value that did not take effect raises).
    """
    _, _, observers, enums = _libcosim()
    case, n, step_ns = system.case, system.steps, system.step_ns
    setup = _LibcosimSetup(execution, [m.name for m in system.models])
    series = observers.CosimObserver.create_time_series()
    last = observers.CosimObserver.create_last_value()
    if not (execution.add_observer(series) and execution.add_observer(last)):
        raise MasterError(f"libcosim: adding the observers failed: {_libcosim_error()}")
    capsule = setup.index[CAPSULE]
    references = {name: setup.variable(CAPSULE, name).reference for name in recorded}
    for name, reference in references.items():
        if not series.start_time_series(capsule, reference, enums.CosimVariableType.REAL):
            raise MasterError(f"libcosim: observing capsule.{name} failed: {_libcosim_error()}")
    ok = execution.step(n)
    reached = execution.status().current_time
    if not ok or reached != n * step_ns:
        raise _incomplete(case, "libcosim", reached * 1e-9, _libcosim_error() + (
            " (libcosim logs the FMU's reason for a refused step at its DEBUG level)"))
    for model in check_models:
        _check_applied("libcosim", model, _libcosim_read_back(setup, last, model))
    columns, times = {}, None
    for name, reference in references.items():
        values, steps, stamps = _libcosim_samples(series, capsule, reference, n + 1)
        if len(values) != n + 1 or not np.array_equal(steps, np.arange(n + 1)):
            raise MasterError(f"libcosim recorded {len(values)} samples of capsule.{name} "
                              f"(steps {steps[:1]}…{steps[-1:]}), expected steps 0…{n}")
        if times is None:
            if not np.array_equal(stamps, np.arange(n + 1, dtype=np.int64) * step_ns):
                raise MasterError("libcosim recorded samples off the communication grid")
            times = stamps * 1e-9
        columns[name] = values
    return _structured(times, columns, names)


def _libcosim_build(system: System):
    execution_mod, slave_mod, _, _ = _libcosim()
    execution = execution_mod.CosimExecution.from_step_size(system.step_ns)
    slaves = []
    for model in system.models:
        slave = slave_mod.CosimLocalSlave(fmu_path=str(model.path), instance_name=model.name)
        if not slave.ptr():
            raise MasterError(f"libcosim cannot load the {model.name} FMU {model.path}: "
                              f"{_libcosim_error()}")
        slaves.append(slave)
        if execution.add_local_slave(slave) < 0:
            raise MasterError(f"libcosim cannot add the {model.name} FMU {model.path}: "
                              f"{_libcosim_error()}")
    setup = _LibcosimSetup(execution, [m.name for m in system.models])
    for model in system.models:
        _libcosim_set_start_values(setup, model)
    for source, output, sink, input_ in system.connections:
        status = execution.connect_real_variables(
            setup.index[source], setup.variable(source, output).reference,
            setup.index[sink], setup.variable(sink, input_).reference)
        if status != 0:
            raise MasterError(f"libcosim refused the connection {source}.{output} → "
                              f"{sink}.{input_}: {_libcosim_error()}")
    return execution, slaves


def run_case_libcosim(case, fmu, output=None, *, wind_fmu=None) -> np.ndarray:
    """Simulate ``case`` with the FMU at ``fmu`` in libcosim.

    Parameters
    ----------
    output : list of str, optional
        Outputs to return (default all, in model-description order).
    wind_fmu : path, optional
        The ``WindGust`` FMU: the case's wind comes from it through connections.

    Raises
    ------
    MasterError, IncompleteRun
    """
    system = build_system(case, fmu, wind_fmu)
    names, recorded = _recorded(system, output)
    preflight(system)
    execution, slaves = _libcosim_build(system)
    try:
        return run_libcosim_execution(execution, system, names, recorded, system.models)
    finally:
        del execution, slaves


# -- Ecos -----------------------------------------------------------------------------

def _ecos():
    import ecospy
    ecospy.EcosLib.set_log_level("err")
    return ecospy


def _ecos_read(sim, model: Model, name: str):
    identifier = f"{model.name}::{name}"
    kind = model.types[name]
    if kind == "Real":
        return sim.get_real(identifier)
    if kind == "Integer":
        return sim.get_integer(identifier)
    return sim.get_bool(identifier)


def _ecos_check_steps(case, columns: dict, times) -> None:
    """Ecos ignores fmi2DoStep statuses: a step after which the capsule did not move
    although it has a velocity is a step the FMU refused."""
    position = np.stack([columns[f"capsule.r_{a}"] for a in "ned"], axis=1)
    velocity = np.stack([columns[f"capsule.v_{a}"] for a in "ned"], axis=1)
    if not (np.all(np.isfinite(position[0])) and columns["rho"][0] > 0.0):
        raise MasterError(f"{case.id}: under Ecos the capsule FMU has no initial state "
                          "(its initialisation failed; Ecos does not report it)")
    frozen = np.all(position[1:] == position[:-1], axis=1) & np.any(velocity[:-1] != 0.0, axis=1)
    if np.any(frozen):
        k = int(np.argmax(frozen))
        raise _incomplete(case, "Ecos", times[k],
                          "the capsule FMU refused the step (its state stopped advancing; "
                          "Ecos ignores the fmi2Discard status)")


def run_case_ecos(case, fmu, output=None, *, wind_fmu=None) -> np.ndarray:
    """Simulate ``case`` with the FMU at ``fmu`` in Ecos (same arguments and result as
    :func:`run_case_libcosim`).

    Raises
    ------
    MasterError, IncompleteRun
    """
    ecospy = _ecos()
    system = build_system(case, fmu, wind_fmu)
    names, recorded = _recorded(system, output)
    preflight(system)
    structure = ecospy.EcosSimulationStructure()
    try:
        for model in system.models:
            try:
                structure.add_model(model.name, str(model.path))
            except Exception as exc:
                raise MasterError(f"Ecos cannot load the {model.name} FMU {model.path}: "
                                  f"{exc}") from exc
        values = {f"{m.name}::{k}": m.typed(k) for m in system.models for k in m.values}
        if not structure.add_parameter_set(_PARAMETER_SET, values):
            raise MasterError(f"Ecos refused the start values: {ecospy.EcosLib.get_last_error()}")
        for source, output_, sink, input_ in system.connections:
            structure.make_real_connection(f"{source}::{output_}", f"{sink}::{input_}")
        try:
            sim = ecospy.EcosSimulation(structure=structure, step_size=case.step)
        except Exception as exc:
            raise MasterError(f"Ecos cannot build the simulation: {exc}") from exc
        with sim:
            if not sim.init(0.0, _PARAMETER_SET):
                raise MasterError(f"{case.id}: Ecos initialisation failed: "
                                  f"{ecospy.EcosLib.get_last_error()}")
            for model in system.models:
                _check_applied("Ecos", model, {k: _ecos_read(sim, model, k) for k in model.values})
            identifiers = [f"{CAPSULE}::{name}" for name in recorded]
            rows = np.empty((system.steps + 1, len(recorded)))
            times = np.empty(system.steps + 1)
            times[0] = sim.get_time()
            rows[0] = [sim.get_real(i) for i in identifiers]
            for k in range(1, system.steps + 1):
                times[k] = sim.step(1)
                rows[k] = [sim.get_real(i) for i in identifiers]
            try:
                sim.terminate()
            except Exception as exc:
                raise MasterError(f"Ecos: terminate failed: {exc}") from exc
    finally:
        structure.free()
    columns = {name: rows[:, j] for j, name in enumerate(recorded)}
    _ecos_check_steps(case, columns, times)
    if not math.isclose(times[-1], case.stop_time, rel_tol=1e-9):
        raise _incomplete(case, "Ecos", times[-1], "the time did not reach the stop time")
    return _structured(times, columns, names)


#: master name -> run function
MASTERS = {"libcosim": run_case_libcosim, "ecos": run_case_ecos}


def run_case_connected(case, fmu, wind_fmu, master: str = "libcosim", output=None):
    """Simulate ``case`` as the system wind source FMU → capsule FMU in ``master``
    (``"libcosim"`` or ``"ecos"``)."""
    if master not in MASTERS:
        raise ValueError(f"master = {master!r}: accepted one of {', '.join(MASTERS)}")
    return MASTERS[master](case, fmu, output, wind_fmu=wind_fmu)
