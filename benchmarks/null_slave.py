"""A do-nothing slave made the way the capsule FMU is made: parafmu's FMI binary, value
buffers, and a compiled step (a numba cfunc) that only advances the clock.

Packaged by ``bench.py`` two ways: ``NullParafmu.fmu`` with as many outputs as the
capsule FMU has (``OUTPUTS``), and ``NullInterface.fmu`` with the capsule FMU's whole
interface (``VARIABLES``: every parameter, input and output, with the same names, types
and units, so that a host reads the same model description and sets the same start
values). Its cost under a host is what the host, the FMI calls and the binary cost,
without the model. The benchmark replaces ``OUTPUTS`` or ``VARIABLES`` when it packages
the file.
"""

import numpy as np

from .fmi2 import Fmi2Slave

#: the capsule FMU's number of outputs (bench.py writes it: len(output_names(2)))
OUTPUTS = 48
#: (name, type, causality, start, unit) of every variable, or None: y0.. and u0..u2
VARIABLES = None
#: the declarations of the first instance in the process, shared by the next ones (as
#: the capsule FMU's instances share theirs)
_SHARED = []


class NullSlave(Fmi2Slave):
    """Outputs y0, y1, … that stay 0; inputs u0..u2; a step that does nothing."""

    def __init__(self, instance_name, resources, logging_on=False):
        super().__init__(instance_name, resources, logging_on)
        if _SHARED:
            self.share_declarations(_SHARED[0])
            return
        self._declare()
        _SHARED.append(self.declarations())

    def _declare(self):
        if VARIABLES is not None:
            for name, kind, causality, start, unit in VARIABLES:
                variability = {"parameter": "fixed", "input": "continuous",
                               "output": "continuous"}[causality]
                self.declare(name, kind, causality, variability,
                             None if causality == "output" else start, "unused",
                             unit=unit or None,
                             initial="calculated" if causality == "output" else None)
            return
        for k in range(3):
            self.declare(f"u{k}", "Real", "input", "continuous", 0.0, "unused input [1]")
        for k in range(OUTPUTS):
            self.declare(f"y{k}", "Real", "output", "continuous", None, "always 0 [1]",
                         initial="calculated")

    def exit_initialization_mode(self):
        step = _compiled_step()
        self.set_compiled_step(step.address, np.zeros(1, dtype=np.int64), [self.clock])


_STEP = []


def _compiled_step():
    """The do-nothing step, compiled once per process (as the capsule's is)."""
    if not _STEP:
        from numba import cfunc, types

        @cfunc(types.int32(types.CPointer(types.CPointer(types.float64)),
                           types.CPointer(types.int64), types.float64, types.float64))
        def step(buffers, dims, t, h):
            buffers[0][0] = t + h
            return 0

        _STEP.append(step)
    return _STEP[0]
