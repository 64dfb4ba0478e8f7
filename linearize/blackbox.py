"""Linearise the built FMU as a black box, through its parameters, outputs and state.

Coordinates (rigid risers, any N): z = (v_cm,n, v_cm,e, v_cm,d, then per canopy
a_i, b_i, ȧ_i, ḃ_i) with (a_i, b_i) the canopy's horizontal offset from its riser's
lower end (the capsule; a rigid capsule's attach point) over its riser length — the
swing and flyout coordinates, free of the azimuth's singularity at zero flyout; a
rigid capsule adds its 3-2-1 Euler angles and body rates (φ, θ, ψ, p, q, r), so
that z has the attitude's three degrees of freedom and no more, as the model's own
linear state (:mod:`.coordinates`). Every z can be started through the FMU's
parameters (``init.v_*``, ``chute[i].init_flyout | init_azimuth | init_flyout_rate |
init_azimuth_rate``, ``init.phi|theta|psi``, ``init.p|q|r``: the canopies' start is
taken from their riser's lower end, moving with the capsule's rates) and read back
from its outputs (positions and velocities, ``capsule.phi`` … ``capsule.r``). A
harness's confluence is a body of the state the FMU neither starts anywhere but on
its legs nor outputs: a harness is refused.

For each coordinate j the FMU is started at z* ± δ·e_j (a canopy whose offset at z*
is under 1e-9 of its riser's length taken as vertical: the start's azimuth is
singular there); its time derivative there is
the Richardson extrapolation ż ≈ [4(z(h) − z(0)) − (z(2h) − z(0))]/(2h), the two steps
taken from the same state with ``fmi2GetFMUstate`` / ``fmi2SetFMUstate``; column j of
A is the central difference of ż. Its eigenvalues are those of the swing, flyout,
capsule and centre-of-mass motions, to compare with :func:`.modes.linearize` of the
model.
"""

from __future__ import annotations

import math

import numpy as np

from parafmu.model import layout
from parafmu.model.choices import RiserModel
from parafmu.model.capsule import euler_of
from parafmu.model.initial import euler_to_quaternion, quaternion_matrix

#: The FMU outputs of a rigid capsule's attitude read into z (after the canopies).
ATTITUDE_OUTPUTS = ("capsule.phi", "capsule.theta", "capsule.psi", "capsule.p",
                    "capsule.q", "capsule.r")


def _euler(R) -> np.ndarray:
    """3-2-1 Euler angles (φ, θ, ψ) of R, body to NED (the model's outputs')."""
    return np.array(euler_of(tuple(float(c) for c in np.ravel(R)))[:3])


def _coordinates(r, v, attitude, params) -> np.ndarray:
    """z of the bodies' positions r and velocities v (capsule, then the canopies) and a
    rigid capsule's (φ, θ, ψ, p, q, r)."""
    n = params.n_chutes
    masses = [params.capsule.mass] + [c.mass for c in params.chutes]
    v_cm = sum(m * v[b] for b, m in enumerate(masses)) / sum(masses)
    R, omega = np.eye(3), np.zeros(3)
    if params.rigid_capsule:
        R = quaternion_matrix(euler_to_quaternion(*attitude[:3]))
        omega = R @ np.asarray(attitude[3:], dtype=float)
    z = list(v_cm)
    for i, chute in enumerate(params.chutes, start=1):
        arm = (R @ np.array(params.capsule.attach[chute.attach - 1], dtype=float)
               if params.rigid_capsule and chute.attach else np.zeros(3))
        length = chute.riser_length
        d = r[i] - r[0] - arm
        w = v[i] - v[0] - np.cross(omega, arm)
        z += [d[0] / length, d[1] / length, w[0] / length, w[1] / length]
    if params.rigid_capsule:
        z += list(attitude)
    return np.array(z)


def reduced_coordinates(x, params) -> np.ndarray:
    """z of a model state x (inertial), see the module text."""
    _refuse_harness(params)
    count = params.n_chutes + 1
    attitude = None
    if params.rigid_capsule:
        q = layout.attitude(x, params.n_chutes)
        attitude = np.concatenate([_euler(quaternion_matrix(q[:4])), q[4:]])
    return _coordinates(layout.positions(x, count), layout.velocities(x, count), attitude,
                        params)


def _refuse_harness(params):
    if params.has_harness:
        raise ValueError(f"harness.legs = {params.harness.legs}: the black-box "
                         "coordinates need no harness (0): the FMU neither outputs nor "
                         "starts the confluence's own state")


def _start_values(z, n, rigid=False) -> dict:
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
    if rigid:
        names = ("init.phi", "init.theta", "init.psi", "init.p", "init.q", "init.r")
        values.update(dict(zip(names, z[3 + 4 * n:9 + 4 * n])))
    return values


#: A canopy's horizontal offset below this share of its riser's length is taken as
#: none: the start's flyout and azimuth are singular at zero flyout, and a rate across
#: an offset of 1e-12 would need an azimuth rate of 1e7 rad/s.
VERTICAL = 1e-9


def _vertical_where_nearly(z, n) -> np.ndarray:
    """z with each canopy's offset (a_i, b_i) set to 0 where it is under
    :data:`VERTICAL` (a trim's vertical riser, left at round-off): the operating point
    moves by that much at most, and the starts at z ± δ·e_j are exact."""
    z = z.copy()
    for i in range(n):
        offset = slice(3 + 4 * i, 5 + 4 * i)
        if math.hypot(*z[offset]) < VERTICAL:
            z[offset] = 0.0
    return z


def fmu_state_matrix(fmu, params, z_star, delta=1e-5, h=2e-4) -> np.ndarray:
    """The matrix A of ż = A·(z − z*) estimated from the FMU at ``fmu``.

    Parameters
    ----------
    fmu : path
        The built FMU (its parameter list must match ``params``' number of canopies).
    params : Parameters
        The parameters the FMU runs with (rigid risers: the coordinates z hold the
        whole relative state; a rigid capsule without a harness).
    z_star : array_like
        The operating point in the coordinates of :func:`reduced_coordinates`.

    Raises
    ------
    ValueError
        ``riser.model`` is not rigid, or ``harness.legs`` is not 0.
    """
    from fmpy import extract, read_model_description

    from parafmu.fmu_src.instance import Instance
    from parafmu.model.interface import fmu_values as start_values

    if params.riser.model != RiserModel.RIGID:
        raise ValueError("riser.model: the black-box coordinates need rigid risers (0)")
    _refuse_harness(params)
    description = read_model_description(str(fmu))
    folder = extract(str(fmu))
    n = params.n_chutes
    rigid = params.rigid_capsule
    base = start_values(params)
    z_star = _vertical_where_nearly(np.asarray(z_star, dtype=float), n)

    def read(inst):
        state = inst.state_vector(n)
        attitude = None
        if rigid:
            attitude = np.array(inst.slave.getReal(
                [inst.vrs[name].valueReference for name in ATTITUDE_OUTPUTS]))
        return _coordinates(layout.positions(state), layout.velocities(state), attitude,
                            params)

    def rate(z, tag):
        inst = Instance(description, folder, {**base, **_start_values(z, n, rigid)}, tag)
        try:
            z0 = read(inst)
            state = inst.slave.getFMUstate()
            inst.slave.doStep(0.0, h)
            z1 = read(inst)
            inst.slave.setFMUstate(state)
            inst.slave.doStep(0.0, 2 * h)
            z2 = read(inst)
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
