#!/usr/bin/env python3
"""Benchmark of the batch path: the direct model against a C RK4 loop, and a Monte
Carlo study of 1,000 dispersed descents on 1 and 2 local Dask workers.

1. **Per run.** 100 s of case 7 (``cases/case07_flyout.toml``) with elastic risers from
   30 km, 10,000 communication steps of 0.01 s (one RK4 step each), timed as
   ``Simulator(params).run(100, 0.01)`` (construction excluded, as in
   ``kernel_bench.py``) and as the C reference ``benchmarks/c_reference/descent.c``
   (compiled here with ``cc -O2``, called through ctypes, recording the state and the
   riser tensions after every step) from the same initial state. Best of ``--repeat``
   each, in this process; the ratio's bar is 3. The C and the model must agree: the
   largest difference of any state over the run, relative to that state's largest
   magnitude, and of the tensions, is printed against the bar 1e-9. The same is done
   for the ``wind`` angle of attack (case 7 with ``aero.angle = "wind"`` and its
   dynamic pressure from the air speed).
2. **Monte Carlo.** 1,000 runs of a 100 s descent (case 1 from 3,420 ft with elastic
   risers at 0.01 s; capsule mass, both canopies' C_A, the release altitude and the
   wind dispersed) through ``run_study`` on a LocalCluster of 1 and of 2 worker
   processes: the wall time with the cluster's start (the bar: < 60 s with 2
   workers) and without it, and the speed-up from 1 to 2 workers. The two tables are
   checked to be identical.

The machine is shared: take the best of a few invocations.
"""

from __future__ import annotations

import argparse
import ctypes
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
STOP, STEP = 100.0, 0.01
C_SOURCE = ROOT / "benchmarks" / "c_reference" / "descent.c"
#: The bars of issue 13.
RATIO_BAR, AGREEMENT_BAR, STUDY_BAR = 3.0, 1e-9, 60.0


def compile_reference(folder: Path) -> ctypes.CDLL:
    """The C reference as a shared library, compiled with the system's C compiler
    (``$CC``, else cc or gcc) at -O2."""
    from parafmu.fmu_src.packaging import c_compiler
    try:
        cc = c_compiler()
    except RuntimeError as exc:
        sys.exit(f"montecarlo_bench: {exc}")
    library = folder / "descent.so"
    subprocess.run([*cc, "-O2", "-shared", "-fPIC", "-o", str(library), str(C_SOURCE), "-lm"],
                   check=True)
    lib = ctypes.CDLL(str(library))
    pointer = np.ctypeslib.ndpointer(dtype=np.float64, flags="C_CONTIGUOUS")
    lib.descent_run.argtypes = [ctypes.c_double, pointer, ctypes.c_double, ctypes.c_long,
                                ctypes.c_int, pointer, pointer, ctypes.c_void_p]
    lib.descent_run.restype = ctypes.c_int
    return lib


def reference_arrays(params) -> tuple[np.ndarray, np.ndarray]:
    """The C reference's parameter arrays (its enums P_*, C_*) from the parameters."""
    from parafmu.model.choices import RiserModel
    assert params.riser.model == RiserModel.ELASTIC and params.atmosphere.model == 0
    w = params.windfield
    glob = np.array([params.capsule.mass, params.environment.gravity, params.atmosphere.rho0,
                     params.aero.q_fixed, float(params.aero.angle), params.aero.linear_limit,
                     w.n, w.e, w.d, w.shear_time, w.shear_n, w.shear_e, w.shear_d])
    chutes = np.array([[c.mass, c.reference_area, c.CA, c.CN0, c.CN_alpha, c.alpha_trim,
                        c.CN_alphadot * c.damping_length, c.riser_length, c.riser_stiffness,
                        c.riser_damping] for c in params.chutes])
    return glob, np.ascontiguousarray(chutes)


def scenarios():
    """(name, parameters): case 7 with elastic risers from 30 km, geometric and wind."""
    from parafmu.model.cases import load_case
    from parafmu.model.choices import AeroAngle, RiserModel
    case7 = load_case(ROOT / "cases" / "case07_flyout.toml").params
    geometric = case7.with_values({"riser.model": RiserModel.ELASTIC, "init.h": 30000.0})
    wind = geometric.with_values({"aero.angle": AeroAngle.WIND, "aero.q_fixed": 0.0})
    return [("case 7, geometric", geometric), ("case 7, wind angle", wind)]


def compare(lib, name, params, repeat: int) -> float:
    """Time the direct model and the C reference on one scenario; their ratio."""
    from parafmu.model.simulation import Simulator
    n = params.n_chutes
    size = 6 * (n + 1)
    glob, chutes = reference_arrays(params)
    steps = int(round(STOP / STEP))
    history = np.empty((steps, size + n))

    def c_run(record=True):
        x = Simulator(params).x.copy()
        start = time.perf_counter()
        lib.descent_run(0.0, x, STEP, steps, n, glob, chutes,
                        history.ctypes.data if record else None)
        return time.perf_counter() - start

    def model_run():
        sim = Simulator(params)
        start = time.perf_counter()
        table = sim.run(STOP, STEP)
        return time.perf_counter() - start, table

    model_run()
    c_run()
    t_model = min(model_run()[0] for _ in range(repeat))
    t_c = min(c_run() for _ in range(repeat))
    t_bare = min(c_run(record=False) for _ in range(repeat))
    _, table = model_run()
    history[:] = np.nan
    c_run()
    bodies = ["capsule"] + [f"chute[{i}]" for i in range(1, n + 1)]
    states = [f"{b}.{s}" for b in bodies for s in ("r_n", "r_e", "r_d", "v_n", "v_e", "v_d")]
    worst_state = max(np.max(np.abs(table[s][1:] - history[:, k]))
                      / max(np.max(np.abs(table[s])), 1e-300) for k, s in enumerate(states))
    worst_tension = max(np.max(np.abs(table[f"chute[{i}].tension"][1:] - history[:, size + i - 1]))
                        / np.max(np.abs(table[f"chute[{i}].tension"])) for i in range(1, n + 1))
    ratio = t_model / t_c
    print(f"{name:<20} direct model {t_model * 1e3:7.2f} ms   C {t_c * 1e3:6.2f} ms   "
          f"ratio {ratio:5.2f} (bar {RATIO_BAR:g}: {'met' if ratio <= RATIO_BAR else 'NOT met'})")
    print(f"{'':<20} C without recording the history {t_bare * 1e3:6.2f} ms: ratio "
          f"{t_model / t_bare:5.2f}")
    agree = max(worst_state, worst_tension)
    print(f"{'':<20} agreement: states {worst_state:.2e}, tensions {worst_tension:.2e} "
          f"(relative; bar {AGREEMENT_BAR:g}: {'met' if agree <= AGREEMENT_BAR else 'NOT met'})")
    return ratio


STUDY_CASE = (ROOT / "cases" / "case01_constant_density.toml").read_text() \
    .replace('h = "5000 ft"', 'h = "3420 ft"') \
    .replace('model = "rigid"', 'model = "elastic"') \
    .replace('stop_time = "140 s"', 'stop_time = "200 s"') \
    .replace('step = "0.1 s"', 'step = "0.01 s"')
STUDY_DISPERSIONS = """
["capsule.mass"]
dist = "normal"
mean = "20862.9 lb"
std = "300 lb"
["chute.CA"]
dist = "uniform"
low = 0.80
high = 0.90
independent = true
["init.h"]
dist = "normal"
mean = "3420 ft"
std = "50 ft"
["windfield.n"]
dist = "normal"
mean = "5 ft/s"
std = "3 ft/s"
["windfield.e"]
dist = "normal"
mean = "0 ft/s"
std = "3 ft/s"
"""


def study(folder: Path, runs: int) -> None:
    """1,000 dispersed descents on 1 and 2 local workers."""
    from distributed import Client, LocalCluster
    import pandas as pd
    from parafmu.model.cases import load_case
    from parafmu.montecarlo import load_dispersions, run_study
    (folder / "case.toml").write_text(STUDY_CASE)
    (folder / "disp.toml").write_text(STUDY_DISPERSIONS)
    case = load_case(folder / "case.toml")
    dispersions = load_dispersions(folder / "disp.toml")
    import os
    print(f"load average before the study: {os.getloadavg()[0]:.2f} on {os.cpu_count()} cores "
          "(the scaling needs 2 idle cores)")
    results = {}
    for workers in (1, 2):
        start = time.perf_counter()
        with LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                          dashboard_address=":0") as cluster, Client(cluster) as client:
            client.wait_for_workers(workers)
            ready = time.perf_counter()
            cpu_before = sum(client.run(time.process_time).values())
            table = run_study(case, dispersions, runs, 1, client=client, progress=False)
            done = time.perf_counter()
            cpu = sum(client.run(time.process_time).values()) - cpu_before
        total, compute = done - start, done - ready
        landed = int((table["status"] == "ok").sum())
        results[workers] = (total, compute, table)
        print(f"{runs} runs on {workers} worker{'s' if workers > 1 else ' '}: {total:6.2f} s "
              f"with the cluster's start, {compute:6.2f} s after it ({compute / runs * 1e3:.1f} "
              f"ms/run); {landed} landed, mean touchdown "
              f"{table['touchdown_time'].mean():.1f} s; the workers used {cpu:.1f} CPU s "
              f"({cpu / compute:.2f} cores)")
    pd.testing.assert_frame_equal(results[1][2], results[2][2], check_exact=True)
    total2 = results[2][0]
    print(f"scaling 1 -> 2 workers: {results[1][1] / results[2][1]:.2f}x (after the start), "
          f"{results[1][0] / total2:.2f}x (with it); the tables are identical")
    print(f"{runs} runs on 2 workers in {total2:.1f} s (bar < {STUDY_BAR:g} s: "
          f"{'met' if total2 < STUDY_BAR else 'NOT met'})")


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--repeat", type=int, default=10, help="timings per variant (best)")
    parser.add_argument("--runs", type=int, default=1000, help="runs of the study")
    parser.add_argument("--no-study", action="store_true", help="only the per-run timing")
    args = parser.parse_args(argv)
    with tempfile.TemporaryDirectory() as tmp:
        lib = compile_reference(Path(tmp))
        for name, params in scenarios():
            compare(lib, name, params, args.repeat)
        if not args.no_study:
            study(Path(tmp), args.runs)
    return 0


if __name__ == "__main__":
    sys.exit(main())
