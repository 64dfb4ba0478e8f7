"""The model as a python-control nonlinear system, with named signals.

:func:`nonlinear_system` wraps the model's own right-hand side
``parafmu.model.dynamics.f(t, x, u, params)`` (no second copy of the equations) in a
``control.nlsys``:

* states ``capsule.r_n … capsule.v_d, chute[i].r_n … chute[i].v_d`` (NED, SI);
* inputs ``wind.n, wind.e, wind.d`` [m/s];
* outputs: every FMU output (``h``, ``chute[i].flyout`` …) followed by each canopy's
  velocity and acceleration relative to the capsule, ``chute[i].dv_n|e|d`` [m/s] and
  ``chute[i].da_n|e|d`` [m/s2] — the quantities a trim holds at zero.

With ``rate`` ≠ 0 the states are taken in a frame turning at Ω = rate about the Down
axis through the origin (the maypole's relative equilibrium): positions r and
velocities relative to the frame v_rot = v − Ω×r, so that

    ṙ = v_rot,   v̇_rot = a(r, v_rot + Ω×r) − 2Ω×v_rot − Ω×(Ω×r)

at the instant the frames coincide; the relative velocities and accelerations in the
outputs are then those seen in the turning frame.
"""

from __future__ import annotations

# python-control reserves '.' in signal names (for subsystems); the FMU's names appear
# with '_' in its place: ``chute[1].flyout`` → ``chute[1]_flyout``.

import control
import numpy as np

from parafmu.model import layout
from parafmu.model.dynamics import f
from parafmu.model.interface import INPUT_NAMES
from parafmu.model.outputs import compute_outputs, output_names
from parafmu.model.workspace import workspace

INPUTS = list(INPUT_NAMES)


def state_names(n_chutes: int) -> list[str]:
    """Names of the states, in vector order (see :mod:`parafmu.model.layout`)."""
    return [name for name, _, _ in layout.state_names(n_chutes)]


def relative_output_names(n_chutes: int) -> list[str]:
    """Names of the relative velocities and accelerations appended to the outputs."""
    return [f"chute[{i}].{kind}_{a}" for i in range(1, n_chutes + 1)
            for kind in ("dv", "da") for a in "ned"]


def output_list(n_chutes: int) -> list[str]:
    """All output names of the nonlinear system, in order."""
    return [name for name, _, _ in output_names(n_chutes)] + relative_output_names(n_chutes)


def _omega(rate: float) -> np.ndarray:
    return np.array([0.0, 0.0, rate])


def turning_to_inertial(x_rot, rate: float) -> np.ndarray:
    """Inertial state of a turning-frame state (the frames coinciding)."""
    x = np.array(x_rot, dtype=float)
    layout.velocities(x)[:] += np.cross(_omega(rate), layout.positions(x))
    return x


def inertial_to_turning(x, rate: float) -> np.ndarray:
    """Turning-frame state of an inertial state (the frames coinciding)."""
    return turning_to_inertial(x, -rate)


def derivatives(t, x_rot, u, params, rate: float = 0.0) -> np.ndarray:
    """ẋ of the (turning-frame, if rate ≠ 0) state."""
    if rate == 0.0:
        return f(t, x_rot, u, params)
    x = turning_to_inertial(x_rot, rate)
    xdot = f(t, x, u, params)
    om = _omega(rate)
    out = np.empty_like(xdot)
    r, v_rot = layout.positions(x_rot), layout.velocities(x_rot)
    layout.positions(out)[:] = v_rot
    layout.velocities(out)[:] = (layout.velocities(xdot) - 2.0 * np.cross(om, v_rot)
                                 - np.cross(om, np.cross(om, r)))
    return out


def outputs(t, x_rot, u, params, rate: float = 0.0) -> np.ndarray:
    """The output vector (see the module text)."""
    x = turning_to_inertial(x_rot, rate) if rate else np.asarray(x_rot, dtype=float)
    glob, chutes, tables = params.packed
    n = chutes.shape[0]
    y = np.empty(len(output_names(n)))
    compute_outputs(float(t), np.ascontiguousarray(x), np.asarray(u, dtype=float), glob,
                    chutes, tables, *workspace(n), y)
    xdot = derivatives(t, x_rot, u, params, rate)
    v, a = layout.velocities(x_rot), layout.velocities(xdot)
    rel = np.concatenate([v[1:] - v[0], a[1:] - a[0]], axis=1)   # per canopy: dv, da
    return np.concatenate([y, rel.ravel()])


def signal(name: str) -> str:
    """The python-control signal name of an FMU-style name (``.`` → ``_``)."""
    return name.replace(".", "_")


def nonlinear_system(params, rate: float = 0.0, name: str = "capsule_parachutes"):
    """The model as a ``control.nlsys`` (turning at ``rate`` [rad/s] if given).

    Parameters
    ----------
    params : parafmu.model.parameters.Parameters
    rate : float
        Turning rate Ω of the state's frame about the Down axis [rad/s].

    Returns
    -------
    control.NonlinearIOSystem
    """
    n = params.n_chutes
    return control.nlsys(
        lambda t, x, u, _: derivatives(t, x, u, params, rate),
        lambda t, x, u, _: outputs(t, x, u, params, rate),
        states=[signal(s) for s in state_names(n)], inputs=[signal(s) for s in INPUTS],
        outputs=[signal(s) for s in output_list(n)], name=name)
