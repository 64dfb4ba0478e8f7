"""The communication step as a C function: what the FMU's binary calls in fmi2DoStep.

``step(buffers, dims, t, h) -> int32`` is a numba ``cfunc`` that calls the step of
:func:`.integrator.advance` (:func:`.integrator.step_into`, the one compiled step):
the binary calls it through its address with no Python in between. ``buffers`` holds pointers to the float64 arrays of one
:class:`.simulation.Simulator` (in :data:`BUFFERS` order), ``dims`` their shapes
(:func:`simulator_buffers` or :func:`pack` writes both). Each call computes exactly the
step it is asked for. It returns

* 0 (``integrator.OK``): the step is done, the outputs written and the clock at t + h;
* an ``integrator`` failure code (non-finite result, ground reached): the state and
  the outputs are those of the start of the step;
* :data:`BAD_INPUT`: a wind input is not finite (nothing done);
* :data:`TOO_MANY_SUBSTEPS`: the step needs more than :data:`MAX_SUBSTEPS` RK4 steps
  of ``glob[G.solver_max_step]`` (``solver.max_step``, or the elastic risers' stable
  step where smaller: :attr:`.parameters.Parameters.internal_step`; nothing done).

Without numba (``PARAFMU_NO_JIT``) there is no C function: :func:`step_function`
returns None and the FMU steps through Python (:meth:`.simulation.Simulator.step`).
"""

import math

import numpy as np

from .integrator import step_into
from .jit import JIT, c_function, variable
from .parameters import G

#: Largest number of RK4 substeps one communication step may take (about a minute).
MAX_SUBSTEPS = 1e7
BAD_INPUT = 10
TOO_MANY_SUBSTEPS = 11
#: The arrays the step reads and writes, in pointer order, with their number of
#: dimensions (their shapes follow each other in ``dims``).
BUFFERS = (("x", 1), ("u", 1), ("glob", 1), ("chutes", 2), ("tables", 3), ("stages", 2),
           ("work", 2), ("acc", 2), ("matrix", 1), ("y", 1), ("clock", 1))


if JIT:
    from numba import carray


def _step(buffers, dims, t, h):
    x = carray(buffers[0], (dims[0],))
    u = carray(buffers[1], (dims[1],))
    glob = carray(buffers[2], (dims[2],))
    chutes = carray(buffers[3], (dims[3], dims[4]))
    tables = carray(buffers[4], (dims[5], dims[6], dims[7]))
    stages = carray(buffers[5], (dims[8], dims[9]))
    work = carray(buffers[6], (dims[10], dims[11]))
    acc = carray(buffers[7], (dims[12], dims[13]))
    matrix = carray(buffers[8], (dims[14],))
    y = carray(buffers[9], (dims[15],))
    clock = carray(buffers[10], (dims[16],))
    for j in range(u.shape[0]):
        if not math.isfinite(u[j]):
            return BAD_INPUT
    max_step = glob[G.solver_max_step]
    if h / max_step > MAX_SUBSTEPS:
        return TOO_MANY_SUBSTEPS
    status = step_into(t, x, h, max_step, u, glob, chutes, tables, stages, work, acc, matrix, y,
                       variable(0))
    if status == 0:
        clock[0] = t + h
    return status


_COMPILED = []


def step_function():
    """The compiled step (a numba cfunc: compiled once per process, cached on disk
    with the other kernels), or None without numba."""
    if not JIT:
        return None
    if not _COMPILED:
        from numba import types

        signature = types.int32(types.CPointer(types.CPointer(types.float64)),
                                types.CPointer(types.int64), types.float64, types.float64)
        _COMPILED.append(c_function(signature)(_step))
    return _COMPILED[0]


def pack(arrays: dict) -> tuple[np.ndarray, list[np.ndarray]]:
    """``dims`` (int64) and the buffer list of the named arrays (see :data:`BUFFERS`)."""
    buffers, dims = [], []
    for name, ndim in BUFFERS:
        a = arrays[name]
        if a.dtype != np.float64 or a.ndim != ndim or not a.flags.c_contiguous:
            raise ValueError(f"compiled step: {name} must be a contiguous {ndim}-d float64 array")
        buffers.append(a)
        dims.extend(a.shape)
    return np.array(dims, dtype=np.int64), buffers


def simulator_buffers(sim, clock: np.ndarray):
    """``dims`` and the buffers of the compiled step of Simulator ``sim`` (its clock
    the one-element array ``clock``)."""
    stages, work, acc, matrix = sim.workspace
    return pack(dict(x=sim.x, u=sim.u, glob=sim.glob, chutes=sim.chutes, tables=sim.tables,
                     stages=stages, work=work, acc=acc, matrix=matrix, y=sim.y, clock=clock))
