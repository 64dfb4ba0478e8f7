"""Linearise the built FMU as a black box, through its parameters, outputs and state.

Coordinates (rigid risers, any N): z = (v_cm,n, v_cm,e, v_cm,d, then per canopy
a_i, b_i, ȧ_i, ḃ_i) with (a_i, b_i) the canopy's horizontal offset from the capsule
over its riser length — the swing and flyout coordinates, free of the azimuth's
singularity at zero flyout. Every z can be started through the FMU's parameters
(``init.v_*`` and ``chute[i].init_flyout | init_azimuth | init_flyout_rate |
init_azimuth_rate``) and read back from its outputs (positions and velocities).

For each coordinate j the FMU is started at z* ± δ·e_j; its time derivative there is
the Richardson extrapolation ż ≈ [4(z(h) − z(0)) − (z(2h) − z(0))]/(2h), the two steps
taken from the same state with ``fmi2GetFMUstate`` / ``fmi2SetFMUstate``; column j of
A is the central difference of ż. Its eigenvalues are those of the swing, flyout and
centre-of-mass motions, to compare with :func:`.modes.linearize` of the model.
"""

from __future__ import annotations

import math

import numpy as np

from parafmu.model import layout
from parafmu.model.choices import RiserModel


def reduced_coordinates(x, params) -> np.ndarray:
    """z of a model state x (inertial), see the module text."""
    n = params.n_chutes
    masses = [params.capsule.mass] + [c.mass for c in params.chutes]
    r, v = layout.positions(x), layout.velocities(x)
    v_cm = sum(m * v[b] for b, m in enumerate(masses)) / sum(masses)
    z = list(v_cm)
    for i in range(1, n + 1):
        length = params.chutes[i - 1].riser_length
        d, w = r[i] - r[0], v[i] - v[0]
        z += [d[0] / length, d[1] / length, w[0] / length, w[1] / length]
    return np.array(z)


def _start_values(z, n) -> dict:
    values = {"init.v_n": z[0], "init.v_e": z[1], "init.v_d": z[2],
              "init.equilibrium": False}
    for i in range(1, n + 1):
        a, b, ad, bd = z[3 + 4 * (i - 1):7 + 4 * (i - 1)]
        s = math.hypot(a, b)
        flyout = math.asin(min(s, 1.0))
        if s > 1e-14:
            azimuth = math.atan2(b, a)
            ca, sa = math.cos(azimuth), math.sin(azimuth)
            flyout_rate = (ad * ca + bd * sa) / math.cos(flyout)
            azimuth_rate = (-ad * sa + bd * ca) / s
        else:   # at zero flyout the azimuth is the direction of the rate
            azimuth, flyout_rate, azimuth_rate = math.atan2(bd, ad), math.hypot(ad, bd), 0.0
        values.update({f"chute[{i}].init_flyout": flyout, f"chute[{i}].init_azimuth": azimuth,
                       f"chute[{i}].init_flyout_rate": flyout_rate,
                       f"chute[{i}].init_azimuth_rate": azimuth_rate})
    return values


def fmu_state_matrix(fmu, params, z_star, delta=1e-5, h=2e-4) -> np.ndarray:
    """The matrix A of ż = A·(z − z*) estimated from the FMU at ``fmu``.

    Parameters
    ----------
    fmu : path
        The built FMU (its parameter list must match ``params``' number of canopies).
    params : Parameters
        The parameters the FMU runs with (rigid risers: the coordinates z hold the
        whole relative state).
    z_star : array_like
        The operating point in the coordinates of :func:`reduced_coordinates`.
    """
    from fmpy import extract, read_model_description

    from parafmu.fmu_src.instance import Instance
    from parafmu.model.interface import fmu_values as start_values

    if params.riser.model != RiserModel.RIGID:
        raise ValueError("riser.model: the black-box coordinates need rigid risers (0)")
    description = read_model_description(str(fmu))
    folder = extract(str(fmu))
    n = params.n_chutes
    base = start_values(params)
    z_star = np.asarray(z_star, dtype=float)

    def rate(z, tag):
        inst = Instance(description, folder, {**base, **_start_values(z, n)}, tag)
        try:
            z0 = reduced_coordinates(inst.state_vector(n), params)
            state = inst.slave.getFMUstate()
            inst.slave.doStep(0.0, h)
            z1 = reduced_coordinates(inst.state_vector(n), params)
            inst.slave.setFMUstate(state)
            inst.slave.doStep(0.0, 2 * h)
            z2 = reduced_coordinates(inst.state_vector(n), params)
            inst.slave.freeFMUstate(state)
        finally:
            inst.close()
        return (4.0 * (z1 - z0) - (z2 - z0)) / (2.0 * h), z0

    size = len(z_star)
    A = np.empty((size, size))
    for j in range(size):
        step = np.zeros(size)
        step[j] = delta
        up, z_up = rate(z_star + step, f"bb{j}+")
        down, z_down = rate(z_star - step, f"bb{j}-")
        A[:, j] = (up - down) / (z_up[j] - z_down[j])
    return A
