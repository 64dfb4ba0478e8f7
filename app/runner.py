"""Run a case file through the built FMU with fmpy.

The case's parameter object gives every start value (by the FMU's variable names); the
communication step is the case's ``[run] step`` (fmpy's ``output_interval``).
"""

from __future__ import annotations

import numpy as np

from ..model.parameters import TABLES, replace_windfield, table_rows


class IncompleteRun(RuntimeError):
    """The FMU stopped before the case's stop time (fmi2Discard or an error)."""


def start_values(params) -> dict:
    """FMU start values of every parameter of ``params``."""
    values = {name: value for name, meta, value in params.named_values()}
    for name, (_, columns) in TABLES.items():
        rows = table_rows(params, name)
        values[f"{name}_points"] = len(rows)
        for k, row in enumerate(rows):
            for (column, _, _), value in zip(columns, row):
                values[f"{name}[{k + 1}].{column}"] = value
    return values


def wind_input(params, stop_time: float):
    """The case's constant and step-shear wind as an fmpy input signal, and the
    parameters with that wind removed from the wind field (profiles stay)."""
    w = params.windfield
    base = np.array([w.n, w.e, w.d])
    shear = np.array([w.shear_n, w.shear_e, w.shear_d])
    if w.shear_time <= 0.0:
        rows = [(0.0, *(base + shear)), (stop_time, *(base + shear))]
    else:
        rows = [(0.0, *base), (w.shear_time, *base), (w.shear_time, *(base + shear)),
                (stop_time, *(base + shear))]
    signal = np.array(rows, dtype=[("time", float), ("wind.n", float), ("wind.e", float),
                                   ("wind.d", float)])
    return signal, replace_windfield(params, n=0.0, e=0.0, d=0.0, shear_n=0.0, shear_e=0.0,
                                     shear_d=0.0)


def run_case_fmu(case, fmu, *, wind_as_input: bool = False, output=None, **kwargs):
    """Simulate ``case`` with the FMU at path ``fmu``; returns fmpy's structured array.

    Parameters
    ----------
    wind_as_input : bool
        Drive the case's constant and shear wind through the ``wind.*`` inputs instead
        of the FMU's wind-field parameters.
    output : list of str, optional
        Outputs to record (default all).

    Raises
    ------
    IncompleteRun
        The run ended before the stop time.
    """
    import fmpy

    params = case.params
    signal = None
    if wind_as_input:
        signal, params = wind_input(params, case.stop_time)
    result = fmpy.simulate_fmu(
        str(fmu), start_time=0.0, stop_time=case.stop_time, output_interval=case.step,
        start_values=start_values(params), input=signal, output=output, **kwargs)
    if result["time"][-1] < case.stop_time - 1e-9 * max(1.0, case.stop_time):
        raise IncompleteRun(f"{case.id}: the FMU stopped at t = {result['time'][-1]:g} s "
                            f"before the stop time {case.stop_time:g} s")
    return result


def _callbacks(logger):
    """fmpy callbacks whose logger receives (status, message) — None: fmpy's default.

    The message is taken as the FMU passes it: parafmu's FMU gives the finished text
    as the format string, with its own '%' doubled, and no further arguments. fmpy's
    logger proxy is not used: it keeps one target per process, which would be left
    dangling when this instance's callback is gone."""
    if logger is None:
        return None
    from fmpy import calloc, free
    from fmpy.fmi2 import (fmi2CallbackAllocateMemoryTYPE, fmi2CallbackFreeMemoryTYPE,
                           fmi2CallbackFunctions, fmi2CallbackLoggerTYPE)

    def receive(component, instance, status, category, message):
        logger(status, message.decode(errors="replace").replace("%%", "%"))

    callbacks = fmi2CallbackFunctions()
    callbacks.logger = fmi2CallbackLoggerTYPE(receive)
    callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
    callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
    callbacks._keep = receive        # the ctypes callback must outlive the instance
    return callbacks


class Instance:
    """One FMU instance (fmpy ``FMU2Slave``) initialised with the given start values."""

    def __init__(self, description, folder, values, name, logger=None, initialise=True,
                 logging_on=None):
        from fmpy.fmi2 import FMU2Slave
        self.vrs = {v.name: v for v in description.modelVariables}
        self.slave = FMU2Slave(guid=description.guid, unzipDirectory=folder,
                               modelIdentifier=description.coSimulation.modelIdentifier,
                               instanceName=name)
        # the callbacks must outlive the C++ instance: kept here until close()
        self.callbacks = _callbacks(logger)
        if logging_on is None:
            logging_on = logger is not None
        self.slave.instantiate(callbacks=self.callbacks, loggingOn=logging_on)
        if not initialise:
            return
        try:
            self.initialise(values)
        except Exception:
            self.slave.freeInstance()   # allowed after fmi2Error
            raise

    def initialise(self, values):
        """setupExperiment, enterInitializationMode, the start values, exit."""
        self.slave.setupExperiment(startTime=0.0)
        self.slave.enterInitializationMode()
        for key, value in values.items():
            v = self.vrs[key]
            if v.type == "Real":
                self.slave.setReal([v.valueReference], [float(value)])
            elif v.type == "Integer":
                self.slave.setInteger([v.valueReference], [int(value)])
            else:
                self.slave.setBoolean([v.valueReference], [bool(value)])
        self.slave.exitInitializationMode()

    def state_vector(self, n) -> np.ndarray:
        """The model state (capsule and N canopies: r, v NED) read from the outputs."""
        names = []
        for body in ["capsule"] + [f"chute[{i}]" for i in range(1, n + 1)]:
            names += [f"{body}.{c}" for c in ("r_n", "r_e", "r_d", "v_n", "v_e", "v_d")]
        return np.array(self.slave.getReal([self.vrs[k].valueReference for k in names]))

    def outputs(self) -> list[int]:
        """Value references of every output."""
        return [v.valueReference for v in self.vrs.values() if v.causality == "output"]

    def close(self):
        """Terminate (where the instance still can) and free the instance."""
        try:
            self.slave.terminate()
        except Exception:   # an instance in its error state: only freeInstance is allowed
            pass
        self.slave.freeInstance()
