"""Lookahead: the steps a steady host will ask for, computed together by the FMU's step.

A host that holds the FMU's inputs and steps on a regular grid (``fmpy.simulate_fmu``,
a regression run, a system run between two changes of the wind) asks for steps the
FMU can foresee. Computed one per call, each step starts after the host's own code has
taken the processor's caches, and costs about a third more than the same step in a
loop (0.2-0.4 µs of its 1 µs under fmpy, measured for issue 8; taken from the table,
0.17-0.22 µs less). So once the host has asked for ``s`` steps in a row that one of
the rules below foresaw, under the same input, a call computes up to
``L = min(MAX_ROWS, 1 + s // 4)`` steps in one loop: the step asked for and the next
``L - 1`` the rule foresees. Each is kept in a table with its key; a later call whose
key is in the table takes its result from there.

A step's key is everything its result depends on, compared bit for bit: the start
time t and length h, the input u, the state x and each riser's peak tension so far
(the parameters are the simulator's own, and a new simulator gets a new table). Its
result (the end state, peak tensions and outputs) is bit for bit that of the step
computed alone: the same code from the same values (the derivative the integrator
keeps between steps is bit for bit the one it replaces, :mod:`.integrator`). So the
table changes the cost of a run, never its values; a host that does something not
foreseen (changes an input, sets an FMU state, steps elsewhere) finds no key and gets
its step computed as before.

The rules, for the step after the j-th one since the rules' origin (t0, h0), which is
the first step, or the last one no grid rule foresaw:

* grid: t' = t0 + (j+1)·h0, h' = (t0 + (j+2)·h0) - t': a host stepping from one point
  of a grid to the next (fmpy, :func:`.integrator.run_steps`);
* fixed: t' = t0 + (j+1)·h0, h' = h0: ``doStep(t0 + k·h, h)`` (fmusim);
* sum: t' = t + h, h' = h: a host adding h to its clock.

The rule with the longest run fills the table. Work done and not used is bounded: a
run of s foreseen steps leaves at most s/4 steps computed and unused when it ends (a
host whose input changes at every step gets one step per call, as without a table).
No step is foreseen past the experiment's stop time, when the host has set one.

Tables (:func:`tables`): ``keys`` (MAX_ROWS + 1) × (2 + n + N), row i the key of step
i (t, h, x, peak tensions; row i + 1 holds the end state of step i); ``results``
MAX_ROWS × m, the outputs at the end of step i; ``steady`` the bookkeeping, named by
:data:`A`.
"""

import math
from enum import IntEnum

import numpy as np

from .integrator import OK, same_float, step_into_row
from .jit import inline
from .workspace import W, borrow

#: Most steps computed in one call (a table of 64 rows of 2 canopies is 35 KB).
MAX_ROWS = 64
#: Foreseen steps in a row before the table has two rows (see the module text).
RUN_PER_ROW = 4

#: The fields of ``steady``: the table's rows and next row, the last step and its
#: input, the rules' origin, each rule's run of foreseen steps, the stop time and the
#: input the table was computed under.
A = IntEnum("A", {name: k for k, name in enumerate((
    "rows", "next", "started", "last_t", "last_h", "u_n", "u_e", "u_d", "origin",
    "first_h", "index", "run_grid", "run_fixed", "run_sum", "stop", "table_u_n", "table_u_e",
    "table_u_d"))})
GRID, FIXED, SUM = range(3)


def tables(n_state: int, n_chutes: int, n_outputs: int, stop_time: float | None):
    """Empty lookahead tables (keys, results, steady) for a simulator of N canopies
    with ``n_state`` states and ``n_outputs`` outputs, up to ``stop_time`` [s] (None:
    none set)."""
    steady = np.zeros(len(A))
    steady[A.stop] = math.inf if stop_time is None else stop_time
    return (np.zeros((MAX_ROWS + 1, 2 + n_state + n_chutes)), np.zeros((MAX_ROWS, n_outputs)),
            steady)


@inline
def _foreseen(rule, j, t, h, steady):
    """The step (t', h') that ``rule`` foresees after step (t, h), the j-th since the
    origin."""
    t0, h0 = steady[A.origin], steady[A.first_h]
    if rule == SUM:
        return t + h, h
    t_next = t0 + (j + 1.0) * h0
    if rule == FIXED:
        return t_next, h0
    return t_next, (t0 + (j + 2.0) * h0) - t_next


@inline
def observe(t, h, u, steady):
    """Count the step (t, h) under u, asked for now, in each rule's run."""
    steady = borrow(steady)
    if steady[A.started] == 0.0:
        steady[A.started] = 1.0
        steady[A.origin], steady[A.first_h], steady[A.index] = t, h, 0.0
        steady[A.run_grid] = steady[A.run_fixed] = steady[A.run_sum] = 0.0
    else:
        same_input = True
        for j in range(3):
            if not same_float(u[j], steady[A.u_n + j]):
                same_input = False
        j, t_last, h_last = steady[A.index], steady[A.last_t], steady[A.last_h]
        on_grid = False
        for rule in range(3):
            t_rule, h_rule = _foreseen(rule, j, t_last, h_last, steady)
            hit = same_float(t_rule, t) and same_float(h_rule, h)
            if hit and rule != SUM:
                on_grid = True
            run = A.run_grid + rule
            steady[run] = steady[run] + 1.0 if hit and same_input else 0.0
        if on_grid:
            steady[A.index] = j + 1.0
        else:
            steady[A.origin], steady[A.first_h], steady[A.index] = t, h, 0.0
    steady[A.last_t], steady[A.last_h] = t, h
    for j in range(3):
        steady[A.u_n + j] = u[j]


@inline
def length(steady):
    """How many steps the call computes: 1 + (longest run) // RUN_PER_ROW, at most
    MAX_ROWS, and the rule of that run."""
    rule = GRID
    for other in (FIXED, SUM):
        if steady[A.run_grid + other] > steady[A.run_grid + rule]:
            rule = other
    rows = 1 + int(steady[A.run_grid + rule]) // RUN_PER_ROW
    return min(rows, MAX_ROWS), rule


@inline
def _state_to(row, x, work, keys):
    """The state and peak tensions now into row ``row`` of the keys."""
    n = x.shape[0]
    for j in range(n):
        keys[row, 2 + j] = x[j]
    for i in range(work.shape[0]):
        keys[row, 2 + n + i] = work[i, W.peak_tension]


@inline
def _restore(row, x, work, y, keys, results):
    """The state, peak tensions and outputs at the end of step row: row + 1's key."""
    n = x.shape[0]
    for j in range(n):
        x[j] = keys[row + 1, 2 + j]
    for i in range(work.shape[0]):
        work[i, W.peak_tension] = work[i, W.peak_trial] = keys[row + 1, 2 + n + i]
    for j in range(y.shape[1]):
        y[0, j] = results[row, j]


@inline
def serve(t, h, x, u, work, y, clock, keys, results, steady):
    """Whether the table's next row is the step (t, h) from the state now: then that
    step is done from the table (state, peak tensions, outputs and clock)."""
    x, u, work, y = borrow(x), borrow(u), borrow(work), borrow(y)
    keys, results, steady = borrow(keys), borrow(results), borrow(steady)
    row = int(steady[A.next])
    if row >= int(steady[A.rows]):
        return False
    if not (same_float(keys[row, 0], t) and same_float(keys[row, 1], h)):
        return False
    for j in range(3):
        if not same_float(steady[A.table_u_n + j], u[j]):
            return False
    n = x.shape[0]
    for j in range(n):
        if not same_float(keys[row, 2 + j], x[j]):
            return False
    for i in range(work.shape[0]):
        if not same_float(keys[row, 2 + n + i], work[i, W.peak_tension]):
            return False
    _restore(row, x, work, y, keys, results)
    clock[0] = t + h
    steady[A.next] = row + 1.0
    return True


@inline
def fill(t, h, rows, rule, x, max_step, u, glob, chutes, tables, stages, work, acc, matrix,
         y, clock, keys, results, steady):
    """Compute the step (t, h) and up to rows - 1 foreseen by ``rule`` into the table;
    leave the first one done. Returns the first step's status (a foreseen step that
    fails ends the table before it: it is computed again, and refused, when asked)."""
    x, u, glob, chutes, tables = (borrow(x), borrow(u), borrow(glob), borrow(chutes),
                                  borrow(tables))
    stages, work, acc, matrix, y = (borrow(stages), borrow(work), borrow(acc), borrow(matrix),
                                    borrow(y))
    keys, results, steady = borrow(keys), borrow(results), borrow(steady)
    stop = steady[A.stop]
    j = steady[A.index]
    done = 0
    while done < rows:
        if done > 0:
            t, h = _foreseen(rule, j + done - 1.0, t, h, steady)
            if not t + 0.5 * h < stop:
                break
        keys[done, 0], keys[done, 1] = t, h
        _state_to(done, x, work, keys)
        status = step_into_row(t, x, h, max_step, u, glob, chutes, tables, stages, work, acc,
                               matrix, results, done)
        if status != OK:
            if done == 0:
                steady[A.rows] = steady[A.next] = 0.0
                return status
            break
        done += 1
    _state_to(done, x, work, keys)
    steady[A.rows], steady[A.next] = float(done), 1.0
    for k in range(3):
        steady[A.table_u_n + k] = u[k]
    _restore(0, x, work, y, keys, results)
    clock[0] = keys[0, 0] + keys[0, 1]
    return OK
