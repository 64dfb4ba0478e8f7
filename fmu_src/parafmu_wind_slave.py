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

The module has a distinctive name because pythonfmu imports the slave script under its
own name in the host's interpreter: a second FMU (the capsule) lives in the same
process. ``__init__`` only registers the variables; there is no heavy import.
"""

from __future__ import annotations

import math

from pythonfmu import Fmi2Causality, Fmi2Slave, Fmi2Variability, Real
from pythonfmu.enums import Fmi2Initial, Fmi2Status

AXES = (("n", "North"), ("e", "East"), ("d", "Down"))
#: relative tolerance of "t at step_time" (fmpy's input time points use math.isclose)
TIME_RTOL = 1e-9


class WindGust(Fmi2Slave):
    """Constant wind plus a step (gust front) at a given time; SI units."""

    author = "parafmu developers"
    description = ("Wind source: constant base wind plus a step at step_time, outputs "
                   "wind.n|e|d [m/s] for the CapsuleParachutes wind inputs")
    license = "MIT"
    version = "0.1.0"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self._base = [0.0, 0.0, 0.0]
        self._step = [0.0, 0.0, 0.0]
        self._step_time = 0.0
        self._time = 0.0
        for k, (axis, word) in enumerate(AXES):
            self.register_variable(Real(
                f"base_{axis}", causality=Fmi2Causality.parameter,
                variability=Fmi2Variability.fixed, start=0.0,
                description=f"wind {word} before the step [m/s]",
                getter=lambda k=k: self._base[k],
                setter=lambda v, k=k: self._base.__setitem__(k, float(v))))
        for k, (axis, word) in enumerate(AXES):
            self.register_variable(Real(
                f"step_{axis}", causality=Fmi2Causality.parameter,
                variability=Fmi2Variability.fixed, start=0.0,
                description=f"change of the wind {word} at step_time [m/s]",
                getter=lambda k=k: self._step[k],
                setter=lambda v, k=k: self._step.__setitem__(k, float(v))))
        self.register_variable(Real(
            "step_time", causality=Fmi2Causality.parameter,
            variability=Fmi2Variability.fixed, start=0.0,
            description=("time of the step [s]: it acts from the first communication "
                         "point at or after it (<= start time: from the start)"),
            getter=lambda: self._step_time,
            setter=lambda v: setattr(self, "_step_time", float(v))))
        for k, (axis, word) in enumerate(AXES):
            self.register_variable(Real(
                f"wind.{axis}", causality=Fmi2Causality.output,
                variability=Fmi2Variability.discrete, initial=Fmi2Initial.calculated,
                description=f"wind (air velocity) {word} [m/s]",
                getter=lambda k=k: self._value(k)))

    def _stepped(self) -> bool:
        t, ts = self._time, self._step_time
        return t >= ts or math.isclose(t, ts, rel_tol=TIME_RTOL)

    def _value(self, k: int) -> float:
        return self._base[k] + self._step[k] if self._stepped() else self._base[k]

    def setup_experiment(self, start_time, stop_time=None, tolerance=None):
        self._time = float(start_time)

    def exit_initialization_mode(self):
        names = [f"base_{a}" for a, _ in AXES] + [f"step_{a}" for a, _ in AXES] + ["step_time"]
        values = self._base + self._step + [self._step_time]
        for name, value in zip(names, values):
            if not math.isfinite(value):
                message = f"{name} = {value!r}: accepted a finite number"
                self.log(f"initialisation failed: {message}", Fmi2Status.error)
                raise ValueError(message)

    def do_step(self, current_time, step_size):
        if not (math.isfinite(current_time) and math.isfinite(step_size) and step_size > 0.0):
            self.log(f"doStep: t = {current_time!r}, communicationStepSize = {step_size!r}: "
                     "accepted finite t and a step > 0 [s]", Fmi2Status.error)
            return False
        self._time = float(current_time) + float(step_size)
        return True
