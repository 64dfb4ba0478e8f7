"""Benchmark: one output-error identification of 3 parameters from a 60 s drop test.

The case-6 drop (identify/examples) run to 60 s, sampled by its noise file (seed 1),
identified from start values off by -15 %, +15 % and +5 % (C_N_alpha, C_N_alphadot,
C_A; at fixed q a C_A 15 % low would fall through the 1524 m before 60 s) with the
sensitivity runs in turn, in a thread pool and in a process pool of 2; prints the
wall time, the model runs and the time per run, and the ratio of each pool to the
serial loop, measured in this process. The bar (issue 12): under 60 s.

    .venv/bin/python benchmarks/identify_bench.py
"""

import dataclasses
import time
from pathlib import Path

import numpy as np

from parafmu.identify.free import resolve
from parafmu.identify.noise import read_noise
from parafmu.identify.output_error import output_error
from parafmu.identify.response import Problem
from parafmu.identify.synthetic import add_noise
from parafmu.model import load_case
from parafmu.model.simulation import Simulator

EXAMPLES = Path(__file__).resolve().parents[1] / "identify" / "examples"
FREE = ["chute.CN_alpha", "chute.CN_alphadot", "chute.CA"]


def main():
    case = load_case(EXAMPLES / "drop06_pendulum.toml")
    case = dataclasses.replace(case, stop_time=60.0)
    sensors = read_noise(EXAMPLES / "noise_drop06.toml")
    run = Simulator(case.params).run(case.stop_time, case.step)
    test = add_noise(run, sensors, case.step, np.random.default_rng(1))
    start = case.params.with_values({f"chute[{i}].{k}": v for i in (1, 2) for k, v in (
        ("CN_alpha", 0.85 * 0.85), ("CN_alphadot", 0.304 * 1.15), ("CA", 0.85 * 1.05))})
    times = {}
    for executor in ("serial", "threads", "processes"):
        problem = Problem(start, resolve(start, FREE, test.names), test, case.step,
                          executor=executor, workers=2)
        problem.sensitivities(problem.start)     # warm the pool (process start-up)
        problem.runs = 0
        begin = time.perf_counter()
        est = output_error(problem)
        seconds = time.perf_counter() - begin
        problem.close()
        times[executor] = seconds
        print(f"{executor:>9}: {seconds:6.2f} s, {est.runs} model runs "
              f"({1e3 * seconds / est.runs:.1f} ms each), {est.iterations} iterations, "
              f"converged {est.converged}; "
              + ", ".join(f"{n} = {v:.5g} +- {s:.2g}" for n, v, s in
                          zip(est.names, est.values, est.std)))
    for executor in ("threads", "processes"):
        print(f"{executor} / serial wall time: {times[executor] / times['serial']:.2f}")
    print(f"bar: under 60 s -> {'met' if max(times.values()) < 60 else 'NOT met'}")


if __name__ == "__main__":
    main()
