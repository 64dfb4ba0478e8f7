"""FMI 2.0 co-simulation slave ``WindGust``: a wind source for the capsule FMU's inputs.

Outputs ``wind.n``, ``wind.e``, ``wind.d`` [m/s] (air velocity, North East Down), each
a constant base value plus a step of a given size at a given time:

    wind.x(t) = base_x + (step_x if t >= step_time else 0)

evaluated at the communication points. A co-simulation master hands the value at a
communication point t to the connected inputs for the step that starts at t, so the
step acts from the first communication point at or after ``step_time`` on: exactly
what fmpy does with an input signal that repeats the time point ``step_time``
(``parafmu.app.runner.wind_input``). "At or after" uses the tolerance fmpy uses for
time points (``math.isclose``, relative 1e-9), so a step time on the communication grid
is met even where the master sums the steps in floating point.

Run by parafmu's FMI binary (Python side in :mod:`.fmi2`); every call is cheap Python.
"""

from __future__ import annotations

import math

from .fmi2 import Fmi2Slave, SlaveError

AXES = (("n", "North"), ("e", "East"), ("d", "Down"))
#: relative tolerance of "t at step_time" (fmpy's input time points use math.isclose)
TIME_RTOL = 1e-9


class WindGustSlave(Fmi2Slave):
    """Constant wind plus a step (gust front) at a given time; SI units."""

    def __init__(self, instance_name, resources, logging_on=False):
        super().__init__(instance_name, resources, logging_on)
        self._base = [self.declare(f"base_{axis}", "Real", "parameter", "fixed", 0.0,
                                   f"wind {word} before the step [m/s]", unit="m/s")
                      for axis, word in AXES]
        self._step_size = [self.declare(f"step_{axis}", "Real", "parameter", "fixed", 0.0,
                                        f"change of the wind {word} at step_time [m/s]",
                                        unit="m/s") for axis, word in AXES]
        self._step_time = self.declare(
            "step_time", "Real", "parameter", "fixed", 0.0,
            "time of the step [s]: it acts from the first communication point at or after "
            "it (<= start time: from the start)", unit="s")
        self._outputs = [self.declare(f"wind.{axis}", "Real", "output", "discrete", None,
                                      f"wind (air velocity) {word} [m/s]", unit="m/s",
                                      initial="calculated") for axis, word in AXES]

    def _publish(self) -> None:
        t, ts = self.clock[0], self.reals[self._step_time.index]
        stepped = t >= ts or math.isclose(t, ts, rel_tol=TIME_RTOL)
        for base, step, out in zip(self._base, self._step_size, self._outputs):
            value = self.reals[base.index]
            self.reals[out.index] = value + self.reals[step.index] if stepped else value

    def _refused(self, reals) -> str | None:
        """Why the parameter values in ``reals`` are refused, or None: each a finite
        number, and so each wind after the step."""
        for v in self._base + self._step_size + [self._step_time]:
            value = float(reals[v.index])
            if not math.isfinite(value):
                return f"{v.name} = {value!r}: accepted a finite number [{v.unit}]"
        for base, step, out in zip(self._base, self._step_size, self._outputs):
            after = float(reals[base.index]) + float(reals[step.index])
            if not math.isfinite(after):
                return (f"{out.name} = {base.name} + {step.name} = {after!r} after the step: "
                        f"accepted a finite number [{out.unit}]")
        return None

    def calculate_values(self):
        self._publish()

    def exit_initialization_mode(self):
        why = self._refused(self.reals)
        if why:
            raise SlaveError(f"initialisation failed: {why}")
        self._publish()

    def checked_state(self, data):
        """A state holds parameter values that initialise (fmi2DeSerializeFMUstate and
        fmi2SetFMUstate); its outputs are computed again from them at fmi2SetFMUstate."""
        state = super().checked_state(data)
        why = self._refused(state.reals)
        if why:
            raise SlaveError(f"the FMU state is refused: {why}")
        return state

    def restore_extra(self, state):
        self._publish()

    def do_step(self, current_time, step_size):
        self.clock[0] = float(current_time) + float(step_size)
        self._publish()
