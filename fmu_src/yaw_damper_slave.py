"""FMI 2.0 co-simulation slave ``YawDamper``: a yaw-rate damper for the capsule FMU.

Input ``r`` [rad/s], the body yaw rate (the capsule's output ``capsule.r``); output
``moment_z`` [N m], the yaw moment to apply (to the capsule's input
``capsule.moment_ext_z``):

    moment_z = clip(-gain * r, -moment_limit, moment_limit)

A rate damper without state, and a direct feedthrough: the output is computed from
the input as last set whenever it is read (``fmi2GetReal`` after ``fmi2SetReal``, in
initialization mode and between steps: the slave is :attr:`~.fmi2.Fmi2Slave.feedthrough`)
and at the end of each step, the input held over it. The model description says so:
``moment_z`` depends on ``r`` at communication points, and on ``r``, ``gain`` and
``moment_limit`` in initialization mode.

Statuses: ``gain`` and ``moment_limit`` must be finite and > 0; a refused value makes
``fmi2ExitInitializationMode`` (and a read of the output before it) return fmi2Error
with a message naming the parameter and its accepted range, and an FMU state holding
one is refused the same way at ``fmi2DeSerializeFMUstate`` and ``fmi2SetFMUstate``. A
non-finite input is refused where it is used: a read of the output answers fmi2Error,
a step fmi2Discard (the output stays what it was), each naming ``r``.

Run by parafmu's FMI binary (Python side in :mod:`.fmi2`); every call is cheap Python.
"""

from __future__ import annotations

import math
from collections.abc import Mapping

from .fmi2 import Fmi2Slave, SlaveError, Status

#: Start values of the parameters (the defaults).
DEFAULTS = {"gain": 1000.0, "moment_limit": 1e9}
#: The accepted range of each parameter, as the refusals state it.
ACCEPTED = {"gain": "a finite number > 0 [N.m.s/rad]",
            "moment_limit": "a finite number > 0 [N.m]"}


def refused(values: Mapping) -> str | None:
    """Why the parameter values ``values`` (name → value; ``gain``, ``moment_limit``)
    are refused, or None: each a finite number > 0."""
    for name in ACCEPTED:
        value = float(values[name])
        if not (math.isfinite(value) and value > 0.0):
            return f"{name} = {value!r}: accepted {ACCEPTED[name]}"
    return None


def moment(gain: float, moment_limit: float, r: float) -> float:
    """The damper's law: ``-gain * r`` [N m] clipped to ±``moment_limit``."""
    return min(max(-gain * r, -moment_limit), moment_limit)


class YawDamperSlave(Fmi2Slave):
    """Yaw-rate damper: moment_z = -gain * r, clipped to ±moment_limit; SI units."""

    feedthrough = True

    def __init__(self, instance_name, resources, logging_on=False):
        super().__init__(instance_name, resources, logging_on)
        self._gain = self.declare(
            "gain", "Real", "parameter", "fixed", DEFAULTS["gain"],
            "damping gain K: moment_z = -K r before the clip [N.m.s/rad]", unit="N.m.s/rad")
        self._limit = self.declare(
            "moment_limit", "Real", "parameter", "fixed", DEFAULTS["moment_limit"],
            "largest magnitude of moment_z: the actuator's limit [N.m]", unit="N.m")
        self._r = self.declare(
            "r", "Real", "input", "continuous", 0.0,
            "body yaw rate r, about body z (connect capsule.r) [rad/s]", unit="rad/s")
        self._moment = self.declare(
            "moment_z", "Real", "output", "continuous", None,
            "yaw moment about body z, -gain * r clipped to +-moment_limit, from r as last "
            "set (connect to capsule.moment_ext_z) [N.m]", unit="N.m", initial="calculated",
            depends_on=("gain", "moment_limit", "r"))

    def _parameters(self, reals) -> dict:
        return {v.name: float(reals[v.index]) for v in (self._gain, self._limit)}

    def _publish(self, where: str) -> None:
        """moment_z from the parameters and the input as set; SlaveError naming the
        value refused."""
        why = refused(self._parameters(self.reals))
        if why:
            raise SlaveError(f"{where}: {why}")
        r = float(self.reals[self._r.index])
        if not math.isfinite(r):
            raise SlaveError(f"{where}: the input r = {r!r} is not finite: accepted a "
                             f"finite number [rad/s]")
        self.reals[self._moment.index] = moment(float(self.reals[self._gain.index]),
                                                float(self.reals[self._limit.index]), r)

    def calculate_values(self):
        self._publish("moment_z read")

    def exit_initialization_mode(self):
        self._publish("initialisation failed")

    def checked_state(self, data):
        """A state holds parameter values that initialise (fmi2DeSerializeFMUstate and
        fmi2SetFMUstate); its output is computed again from them at fmi2SetFMUstate."""
        state = super().checked_state(data)
        why = refused(self._parameters(state.reals))
        if why:
            raise SlaveError(f"the FMU state is refused: {why}")
        return state

    def restore_extra(self, state):
        self._publish("fmi2SetFMUstate")

    def do_step(self, current_time, step_size):
        r = float(self.reals[self._r.index])
        if not math.isfinite(r):
            self.log(f"fmi2DoStep from t = {current_time:.6g} s over {step_size:.6g} s: the "
                     f"input r = {r!r} is not finite; accepted a finite number [rad/s]",
                     Status.DISCARD)
            return Status.DISCARD
        self.clock[0] = float(current_time) + float(step_size)
        self._publish("fmi2DoStep")
        return None
