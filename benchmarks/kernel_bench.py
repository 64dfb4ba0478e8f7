#!/usr/bin/env python3
"""Benchmark of the compiled step: microseconds per communication step of the model.

Times ``Simulator(params).run(100.0, 0.01)`` — 10,000 communication steps of 0.01 s,
one RK4 step each (``solver.max_step`` = 0.01 s), the outputs recorded at every
step, the whole loop compiled (:func:`parafmu.model.integrator.run_steps`) — for the
two scenarios of ``benchmarks/bench.py``:

* ``descent``: the default system (two canopies, elastic risers), equilibrium start
  at 30 km, ``init.v_d`` = 10.42 m/s;
* ``flyout``: case 7 (``cases/case07_flyout.toml``) with elastic risers, from 30 km.

The simulator is built outside the timing (initial state, workspace); each timing is
the best of ``--repeat`` runs after one warm-up run (compilation), printed as µs per
step (the machines are shared: take the best of several invocations). ``--profile``
also times the pieces of the step alone, each called in a compiled loop as a step
calls it: the right-hand side (three or four per RK4 step: the first stage of a step
reuses the derivative evaluated for the outputs of the step before) and the outputs
(one per communication step).
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
STOP, STEP = 100.0, 0.01


def scenarios():
    """(name, parameters) of the timed runs (the same as ``benchmarks/bench.py``)."""
    from parafmu.model.cases import load_case
    from parafmu.model.choices import RiserModel
    from parafmu.model.parameters import Parameters
    descent = Parameters().with_values({"init.h": 30000.0, "init.v_d": 10.42,
                                        "riser.model": RiserModel.ELASTIC, "init.equilibrium": True})
    flyout = load_case(ROOT / "cases" / "case07_flyout.toml")
    flyout = flyout.params.with_values({"riser.model": RiserModel.ELASTIC, "init.h": 30000.0})
    return [("descent", descent), ("flyout", flyout)]


def time_run(params, repeat: int) -> float:
    """Best wall time [s] of ``Simulator(params).run(STOP, STEP)`` (construction excluded)."""
    from parafmu.model.simulation import Simulator
    Simulator(params).run(STOP, STEP)          # compile / load the cache
    best = float("inf")
    for _ in range(repeat):
        sim = Simulator(params)
        start = time.perf_counter()
        sim.run(STOP, STEP)
        best = min(best, time.perf_counter() - start)
    return best


def profile(params, repeat: int, calls: int = 10000) -> dict[str, float]:
    """Best time [ns] per call of the right-hand side and of the outputs alone, as a
    step calls them (state in a row of the stage array, borrowed arrays)."""
    import numpy as np
    from parafmu.model.dynamics import rhs_row
    from parafmu.model.integrator import STAGE, K, stepper_workspace
    from parafmu.model.jit import kernel
    from parafmu.model.outputs import outputs_row
    from parafmu.model.simulation import Simulator
    from parafmu.model.workspace import borrow

    @kernel
    def rhs_loop(count, S, u, glob, chutes, tables, work, acc, matrix):
        S, u, glob, chutes = borrow(S), borrow(u), borrow(glob), borrow(chutes)
        tables, work, acc, matrix = borrow(tables), borrow(work), borrow(acc), borrow(matrix)
        for k in range(count):
            rhs_row(k * 1e-12, S, STAGE, K, u, glob, chutes, tables, work, acc, matrix)

    @kernel
    def outputs_loop(count, S, u, glob, chutes, tables, work, acc, matrix, Y):
        S, u, glob, chutes = borrow(S), borrow(u), borrow(glob), borrow(chutes)
        tables, work, acc, matrix = borrow(tables), borrow(work), borrow(acc), borrow(matrix)
        Y = borrow(Y)
        for k in range(count):
            outputs_row(k * 1e-12, S, STAGE, u, glob, chutes, tables, work, acc, matrix, Y, 0)

    sim = Simulator(params)
    glob, chutes, tables = params.packed
    stages, work, acc, matrix = stepper_workspace(params.n_chutes)
    stages[STAGE, :sim.x.shape[0]] = sim.x
    y = np.empty((1, sim.y.shape[0]))
    found = {}
    for name, call in (
            ("rhs", lambda n: rhs_loop(n, stages, sim.u, glob, chutes, tables, work, acc,
                                       matrix)),
            ("outputs", lambda n: outputs_loop(n, stages, sim.u, glob, chutes, tables, work,
                                               acc, matrix, y))):
        call(1)
        best = float("inf")
        for _ in range(repeat):
            start = time.perf_counter()
            call(calls)
            best = min(best, time.perf_counter() - start)
        found[name] = best / calls * 1e9
    return found


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--repeat", type=int, default=20)
    parser.add_argument("--profile", action="store_true",
                        help="also time the right-hand side and the outputs alone")
    args = parser.parse_args(argv)
    steps = int(round(STOP / STEP))
    for name, params in scenarios():
        seconds = time_run(params, args.repeat)
        line = (f"{name:8s} {seconds * 1e3:8.2f} ms for {steps} steps = "
                f"{seconds / steps * 1e6:6.3f} us/step (best of {args.repeat})")
        if args.profile:
            parts = profile(params, args.repeat)
            line += "; " + ", ".join(f"{k} {v:.0f} ns/call" for k, v in parts.items())
        print(line, flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
