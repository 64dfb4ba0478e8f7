"""One FMU instance driven through fmpy's low-level ``FMU2Slave``, for the host-side
tools (the runner, the black-box linearisation): instantiate with a logger that
outlives it, initialise with start values, read the state, close.
"""

from __future__ import annotations

import numpy as np

from ..model.layout import state_names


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
        """The model state (capsule and N canopies, :mod:`parafmu.model.layout`), read
        from the outputs of the same names."""
        names = [name for name, _, _ in state_names(n)]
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
