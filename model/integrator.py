"""Fixed-step classical Runge–Kutta (RK4) over one communication step.

A communication step dt is split into ⌈dt/max_step⌉ equal substeps; a step that spans
the wind-shear time is first split there, so the integrator never steps across the
discontinuity. The input u is held constant over the step (co-simulation semantics).
Fixed steps make a run reproducible bit for bit and cheap to roll back. A step whose
end state or outputs are non-finite, or whose end state is below ground, is undone
(state and outputs as they were) and reported by its status code.
"""

import math

import numpy as np

from .dynamics import rhs
from .jit import kernel
from .outputs import N_CHUTE, N_GLOBAL, outputs_at
from .parameters import G
from .workspace import workspace

OK, NON_FINITE, GROUND = 0, 1, 2

# RK4 tableau: stage s is evaluated at x + _A[s]·h·k[s-1], t + _A[s]·h
_A = (0.0, 0.5, 0.5, 1.0)
_B = (1.0 / 6.0, 1.0 / 3.0, 1.0 / 3.0, 1.0 / 6.0)


def stepper_workspace(n_chutes: int) -> tuple[np.ndarray, ...]:
    """Scratch (stages, work, acc, matrix) for :func:`advance` with N canopies.

    ``stages`` (5 × max(6·(N+1), N_GLOBAL + N·N_CHUTE)) rows: the stage derivative,
    the stage state, the accumulated increment, and the backup of the state at the
    start of the step (each in its first 6·(N+1) columns); the backup of the outputs
    (the first N_GLOBAL + N·N_CHUTE columns).
    """
    width = max(6 * (n_chutes + 1), N_GLOBAL + N_CHUTE * n_chutes)
    return (np.zeros((5, width)),) + workspace(n_chutes)


@kernel
def _rk4(t, x, h, steps, u, glob, chutes, tables, stages, work, acc, matrix):
    n = x.shape[0]
    k, tmp, inc = stages[0], stages[1], stages[2]
    t0 = t
    for s in range(steps):
        ts = t0 + s * h
        for j in range(n):
            tmp[j] = x[j]
            inc[j] = 0.0
        for stage in range(4):
            if stage > 0:
                for j in range(n):
                    tmp[j] = x[j] + _A[stage] * h * k[j]
            rhs(ts + _A[stage] * h, tmp, u, glob, chutes, tables, k, work, acc, matrix)
            for j in range(n):
                inc[j] += _B[stage] * k[j]
        for j in range(n):
            x[j] += h * inc[j]


@kernel
def advance(t, x, dt, max_step, u, glob, chutes, tables, stages, work, acc, matrix, y):
    """Advance the state ``x`` in place from time t over dt [s]; outputs into ``y``.

    Returns
    -------
    int
        OK (0); NON_FINITE (1: a state or an output would be non-finite) or GROUND (2),
        in which case x and y are left as they were.
    """
    n = x.shape[0]
    backup = stages[3]
    for j in range(n):
        backup[j] = x[j]
    t_end = t + dt
    t_shear = glob[G.windfield_shear_time]
    if t < t_shear < t_end:
        first = t_shear - t
        steps = max(1, int(math.ceil(first / max_step * (1.0 - 1e-12))))
        _rk4(t, x, first / steps, steps, u, glob, chutes, tables, stages, work, acc, matrix)
        t = t_shear
    span = t_end - t
    steps = max(1, int(math.ceil(span / max_step * (1.0 - 1e-12))))
    _rk4(t, x, span / steps, steps, u, glob, chutes, tables, stages, work, acc, matrix)
    status = OK
    for j in range(n):
        if not math.isfinite(x[j]):
            status = NON_FINITE
    if status == OK and -x[2] <= 0.0:
        status = GROUND
    if status == OK:
        m = y.shape[0]
        y_backup = stages[4]
        for j in range(m):
            y_backup[j] = y[j]
        outputs_at(t_end, x, u, glob, chutes, tables, work, acc, matrix, y)
        for j in range(m):
            if not math.isfinite(y[j]):
                status = NON_FINITE
        if status != OK:
            for j in range(m):
                y[j] = y_backup[j]
    if status != OK:
        for j in range(n):
            x[j] = backup[j]
    return status


@kernel
def run_steps(t0, x, dt, steps, max_step, u, glob, chutes, tables, stages, work, acc, matrix,
              rows):
    """``steps`` communication steps of dt from t0, the outputs of step k into rows[k].

    The communication points are t0 + k·dt; each step runs from the time reached to
    the next point (as a master stepping to those points does), so that a run here and
    one through the FMU agree to the last bit.

    Returns
    -------
    (int, int)
        The number of steps done and the status of the first failed one (OK if none).
    """
    t = t0
    for k in range(steps):
        h = (t0 + (k + 1) * dt) - t
        status = advance(t, x, h, max_step, u, glob, chutes, tables, stages, work, acc,
                         matrix, rows[k])
        if status != OK:
            return k, status
        t += h
    return steps, OK
