"""Trim: equilibrium descents, glides, flyout equilibria and maypole orbits.

A descent is never an equilibrium of position, so a trim holds the velocities and the
relative (swing, flyout, riser stretch) states constant and leaves position free: the
capsule's position is fixed where it starts and ``control.find_operating_point``
solves for the rest, with

* **free speed** (aerodynamics from the air speed): every acceleration zero
  (``deriv_indices`` of the velocity states) and every canopy at rest relative to the
  capsule (outputs ``chute[i].dv_*`` = 0); the given components of the capsule's
  velocity are held (vertical descent: North and East = 0; glide: North = 0);
* **held speed** (``aero.q_fixed`` set: the speed does not enter the aerodynamics,
  and the prescribed q∞ need not balance the weight exactly): the velocities are
  held at the start values and the canopies' accelerations relative to the capsule
  (outputs ``chute[i].da_*``) vanish.

The maypole is the held-speed trim in a frame turning at the orbit rate (see
:mod:`.system`). Every trim reports its residual; a trim whose residual exceeds
``tolerance`` raises :class:`TrimError`.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass, field

import control
import numpy as np

from parafmu.model.initial import initial_state
from parafmu.model.parameters import FT, LBF

from .system import (derivatives, inertial_to_turning, nonlinear_system, output_list,
                     state_names, turning_to_inertial)

KINDS = ("descent", "glide", "flyout", "maypole")


class TrimError(RuntimeError):
    """No trim was found (the message gives the residual)."""


@dataclass
class Trim:
    """An operating point of the model.

    Attributes
    ----------
    kind : str
    params : Parameters
    state, inputs : ndarray
        The trim state (in the turning frame for a maypole) and wind input.
    rate : float
        Turning rate of the state's frame [rad/s] (maypole), else 0.
    residual : float
        Largest remaining acceleration of the solved conditions [m/s2] or relative
        velocity [m/s].
    system : control.NonlinearIOSystem
        The system the trim belongs to.
    """

    kind: str
    params: object
    state: np.ndarray
    inputs: np.ndarray
    rate: float
    residual: float
    system: object = field(repr=False)

    def outputs(self) -> dict[str, float]:
        """Every output at the trim, by name (SI)."""
        y = self.system.output(0.0, self.state, self.inputs)
        return dict(zip(output_list(self.params.n_chutes), y))

    def table(self):
        """The trim's key figures as a DataFrame: SI value, report value and unit."""
        import pandas as pd

        y = self.outputs()
        x = turning_to_inertial(self.state, self.rate)
        speed = float(np.linalg.norm(x[3:6]))
        rows = [("descent speed", speed, "m/s", speed / FT, "ft/s"),
                ("flight-path angle from vertical", math.atan2(math.hypot(x[3], x[4]), x[5]),
                 "rad", math.degrees(math.atan2(math.hypot(x[3], x[4]), x[5])), "deg"),
                ("mean dynamic pressure", y["q"], "Pa", y["q"] / (LBF / FT**2), "psf")]
        for i in range(1, self.params.n_chutes + 1):
            rows += [(f"chute[{i}] flyout", y[f"chute[{i}].flyout"], "rad",
                      math.degrees(y[f"chute[{i}].flyout"]), "deg"),
                     (f"chute[{i}] angle of attack", y[f"chute[{i}].alpha"], "rad",
                      math.degrees(y[f"chute[{i}].alpha"]), "deg"),
                     (f"chute[{i}] riser tension", y[f"chute[{i}].tension"], "N",
                      y[f"chute[{i}].tension"] / LBF, "lbf")]
        if self.rate:
            rows.append(("orbit rate", self.rate, "rad/s", math.degrees(self.rate), "deg/s"))
        rows.append(("trim residual", self.residual, "SI", self.residual, "SI"))
        return pd.DataFrame(rows, columns=["quantity", "SI", "SI unit", "report", "report unit"])


def trim(params, kind: str = "descent", rate: float | None = None, tolerance: float = 1e-8) -> Trim:
    """Find the trim of ``kind`` near the parameters' initial state.

    Parameters
    ----------
    params : Parameters
        The model; its ``init.*`` and ``chute[i].init_*`` values are the first guess
        (and the held velocity when q is fixed).
    kind : {"descent", "glide", "flyout", "maypole"}
        ``descent``: vertical (capsule North and East velocity held at 0);
        ``glide``: the capsule's North velocity held at 0, the East velocity free;
        ``flyout``: canopies at their flyout equilibrium; ``maypole``: canopies
        orbiting at ``rate`` (default ``chute[1].init_azimuth_rate``).
    tolerance : float
        Largest accepted residual (SI).

    Raises
    ------
    TrimError
        The solver did not reach ``tolerance``.
    """
    if kind not in KINDS:
        raise ValueError(f"kind = {kind!r}: accepted {', '.join(KINDS)}")
    n = params.n_chutes
    if kind == "maypole":
        rate = params.chutes[0].init_azimuth_rate if rate is None else float(rate)
        if rate == 0.0:
            raise ValueError("maypole trim: rate (or chute[1].init_azimuth_rate) must be nonzero")
    else:
        rate = 0.0
    # the first guess: the start angles, every body moving with the centre of mass
    at_rest = {f"chute[{i}].{rate_}": 0.0 for i in range(1, n + 1)
               for rate_ in ("init_flyout_rate", "init_azimuth_rate")}
    guess = initial_state(params.with_values({"init.equilibrium": False, **at_rest}))
    if rate:
        # the guess orbits: in the turning frame every body moves with the capsule
        guess = inertial_to_turning(guess, rate)
        for b in range(1, n + 1):
            guess[6 * b + 3:6 * b + 6] = guess[3:6]
    system = nonlinear_system(params, rate=rate)
    names = state_names(n)
    outputs = output_list(n)
    capsule_position = [0, 1, 2]
    velocities = [6 * b + j for b in range(n + 1) for j in (3, 4, 5)]
    held_speed = params.aero.q_fixed > 0.0 or kind in ("flyout", "maypole")
    derivs = np.zeros(len(names))
    if held_speed:
        fixed = capsule_position + velocities
        # find_operating_point needs at least one derivative condition: the capsule's
        # North position rate, which is its (held) North velocity, holds trivially
        deriv_rows = [0]
        derivs[0] = guess[3]
        conditions = [outputs.index(f"chute[{i}].da_{a}") for i in range(1, n + 1) for a in "ned"]
    else:
        held = {"descent": [3, 4], "glide": [3]}[kind]
        fixed = capsule_position + held
        deriv_rows = velocities
        conditions = [outputs.index(f"chute[{i}].dv_{a}") for i in range(1, n + 1) for a in "ned"]
    y0 = np.zeros(len(outputs))
    with warnings.catch_warnings():
        # the conditions outnumber the free states on purpose (least squares, "lm")
        warnings.filterwarnings("ignore", message="number of constraints")
        point = _operating_point(system, guess, y0, fixed, conditions, deriv_rows, derivs)
    x = np.asarray(point.states, dtype=float)
    y = system.output(0.0, x, np.zeros(3))
    xdot = derivatives(0.0, x, np.zeros(3), params, rate)
    residual = max([abs(y[k]) for k in conditions] + [abs(xdot[k] - derivs[k]) for k in deriv_rows])
    if not np.isfinite(residual) or residual > tolerance:
        raise TrimError(f"{kind} trim not found: residual {residual:.3g} (SI) after the solve "
                        f"(tolerance {tolerance:g})")
    return Trim(kind, params, x, np.zeros(3), rate, float(residual), system)


def _operating_point(system, guess, y0, fixed, conditions, deriv_rows, derivs):
    return control.find_operating_point(
        system, guess, np.zeros(3), y0, state_indices=fixed, input_indices=[0, 1, 2],
        output_indices=conditions, deriv_indices=deriv_rows, derivs=derivs,
        root_method="lm", root_kwargs={"options": {"xtol": 1e-15, "ftol": 1e-15}},
        return_result=True)
