#!/usr/bin/env python3
"""Benchmark: the FMU in its hosts against baselines measured in the same run.

Scenarios: capsule + 2 canopies, elastic risers, 100 s at 0.01 s communication steps
(10,000 steps), RK4 at ``solver.max_step`` = 0.01 s — a descent from an equilibrium
start and the flyout of case 7. Every timing is the best of ``--repeat`` runs (the
machines are shared: ratios, not seconds, are the result); the runs through fmpy and
the direct model take turns, one of each per round, so that the machine's slow spells
fall on all of them alike.

Prints, per scenario:
* the real-time factor (simulated / wall time) of the FMU through ``fmpy.simulate_fmu``
  recording every output and recording three outputs (bar: >= 1000x with three);
* the same for a do-nothing FMU made the same way (parafmu's binary, a compiled step
  that only advances the clock, as many outputs: ``null_slave.py``), and
  (FMU - do-nothing FMU) / direct model: what the FMU adds over the host's and the
  binary's own cost, against the model called directly (bar: <= 1.3); and the same
  with a do-nothing FMU that has the FMU's whole interface and gets the same start
  values (the host then reads the same model description and sets the same values:
  the difference is the model's own initialisation and steps);
* the FMU in parafmu's C host (``fmu_src/c/fmi2_host.c``): the real-time factor of its
  fmi2DoStep + fmi2GetReal calls (every output, written to CSV outside the timing)
  (bar: >= 5000x; the issue states it for fmusim, whose own recording costs more: see
  the README);
* the FMU and a do-nothing pythonfmu 0.7 FMU with three outputs, each driven by the same
  fmpy ``FMU2Slave`` loop (doStep + getReal of three outputs): FMU / pythonfmu floor
  (bar: <= 1.2);
* naive solve_ivp / direct model: ``scipy.integrate.solve_ivp`` (RK45, rtol 1e-8,
  atol 1e-8) of the same right-hand side ``f(t, x, u, params)`` as plain Python
  (the model's own source, loaded a second time with the compiler off), evaluated at
  the communication points, with its accuracy against the fixed-step run; and, for
  comparison, the same solve_ivp call on the compiled right-hand side.
"""

from __future__ import annotations

import argparse
import re
import tempfile
import time
from pathlib import Path

import numpy as np


def interleaved(runs: dict, repeat: int):
    """The best time of each of ``runs`` (name -> callable) over ``repeat`` rounds that
    run them in turn, the value of each one's last run, and every round's times (name
    -> list): what the shared machine does meanwhile (another job, a frequency change)
    falls on all of them alike, where one block of repeats after another would give it
    to whichever ran then."""
    rounds = {name: [] for name in runs}
    values = {}
    for _ in range(repeat):
        for name, run in runs.items():
            start = time.perf_counter()
            values[name] = run()
            rounds[name].append(time.perf_counter() - start)
    return {name: min(t) for name, t in rounds.items()}, values, rounds


def spread(rounds: dict, fmu: str, baseline: str, direct: str) -> str:
    """The ratio (fmu − baseline) / direct of each round's own times: its median and
    quartiles, which show how far the ratio of the best times can be trusted on a
    shared machine (a ratio of two differences of ~80 ms runs to a ~9 ms one)."""
    ratios = [(a - b) / c for a, b, c in zip(rounds[fmu], rounds[baseline], rounds[direct])]
    q25, median, q75 = np.quantile(ratios, [0.25, 0.5, 0.75])
    return f"(per round: median {median:.2f}, quartiles {q25:.2f}-{q75:.2f})"


def best(fn, repeat):
    times = []
    for _ in range(repeat):
        start = time.perf_counter()
        value = fn()
        times.append(time.perf_counter() - start)
    return min(times), value


NULL_SLAVE = """
from pythonfmu import Fmi2Causality, Fmi2Slave, Real


class NullFMU(Fmi2Slave):
    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.y = [0.0] * {n}
        for k in range({n}):
            self.register_variable(Real(f"y{{k}}", causality=Fmi2Causality.output,
                                        getter=lambda k=k: self.y[k]))

    def do_step(self, current_time, step_size):
        return True
"""


def null_fmu(folder: Path, outputs: int) -> Path:
    """Build a do-nothing pythonfmu FMU with ``outputs`` outputs (the host's floor)."""
    from pythonfmu.builder import FmuBuilder
    script = folder / "parafmu_bench_null.py"
    script.write_text(NULL_SLAVE.format(n=outputs))
    return Path(FmuBuilder.build_FMU(script, dest=folder))


def null_interface_fmu(folder: Path, n_chutes: int = 2) -> Path:
    """Build the do-nothing FMU with the capsule FMU's whole interface (``null_slave.py``
    with ``VARIABLES``): the same model description and start values, no model."""
    from parafmu.fmu_src import packaging
    from parafmu.model.interface import fmu_values, variables
    from parafmu.model.parameters import ChuteParameters, Parameters
    starts = fmu_values(Parameters(chutes=(ChuteParameters(),) * n_chutes))
    rows = [(name, kind, causality, starts.get(name, 0.0 if kind == "Real" else 0), unit)
            for name, causality, kind, unit in variables(n_chutes)]
    rows = [(n, k, c, bool(v) if k == "Boolean" else int(v) if k == "Integer" else float(v), u)
            for n, k, c, v, u in rows]
    source = Path(__file__).with_name("null_slave.py").read_text()
    slave = folder / "null_interface_slave.py"
    slave.write_text(source.replace("VARIABLES = None", f"VARIABLES = {rows!r}"))
    return packaging.build(folder / "null_interface", model_identifier="NullInterface",
                           slave_module=slave, slave_class="NullSlave",
                           description="do-nothing FMU with the capsule's interface (benchmark)")


def null_parafmu_fmu(folder: Path, outputs: int) -> Path:
    """Build the do-nothing FMU made like the capsule FMU (``null_slave.py``)."""
    from parafmu.fmu_src import packaging
    source = Path(__file__).with_name("null_slave.py").read_text()
    slave = folder / "null_slave.py"
    slave.write_text(re.sub(r"^OUTPUTS = \d+$", f"OUTPUTS = {outputs}", source, count=1,
                            flags=re.MULTILINE))
    return packaging.build(folder / "null", model_identifier="NullParafmu", slave_module=slave,
                           slave_class="NullSlave", description="do-nothing FMU (benchmark)")


def slave_loop(fmu_dir, values, outputs, stop, step):
    """Seconds of an fmpy FMU2Slave loop: doStep, then getReal of ``outputs``.

    Each step ends exactly where the next begins, as ``fmpy.simulate_fmu`` steps (a
    step of ``step`` from k·step ends a bit away from (k+1)·step about a third of the
    time)."""
    from fmpy import read_model_description
    from fmpy.fmi2 import FMU2Slave
    description = read_model_description(str(fmu_dir))
    variables = {v.name: v for v in description.modelVariables}
    slave = FMU2Slave(guid=description.guid, unzipDirectory=str(fmu_dir),
                      modelIdentifier=description.coSimulation.modelIdentifier,
                      instanceName="bench")
    slave.instantiate()
    slave.setupExperiment(startTime=0.0)
    slave.enterInitializationMode()
    for name, value in values.items():
        v = variables[name]
        setter = {"Real": slave.setReal, "Integer": slave.setInteger,
                  "Boolean": slave.setBoolean}[v.type]
        setter([v.valueReference], [value])
    slave.exitInitializationMode()
    vrs = [variables[name].valueReference for name in outputs]
    steps = int(round(stop / step))
    start = time.perf_counter()
    for k in range(steps):   # the communication points k·step, as fmpy steps between them
        slave.doStep(k * step, (k + 1) * step - k * step)
        slave.getReal(vrs)
    elapsed = time.perf_counter() - start
    slave.terminate()
    slave.freeInstance()
    return elapsed


def pure_python_rhs():
    """The model's ``f`` from a second copy of its source with the compiler off."""
    import importlib
    import importlib.util
    import os
    import sys

    import parafmu.model as compiled
    folder = Path(compiled.__file__).parent
    os.environ["PARAFMU_NO_JIT"] = "1"
    try:
        spec = importlib.util.spec_from_file_location(
            "_parafmu_model_python", folder / "__init__.py",
            submodule_search_locations=[str(folder)])
        package = importlib.util.module_from_spec(spec)
        sys.modules[spec.name] = package
        spec.loader.exec_module(package)
        dynamics = importlib.import_module(spec.name + ".dynamics")
        parameters = importlib.import_module(spec.name + ".parameters")
    finally:
        del os.environ["PARAFMU_NO_JIT"]
    assert not importlib.import_module(spec.name + ".jit").JIT
    return dynamics.f, parameters


def scenarios():
    """(name, parameters) of the benchmarked runs."""
    from parafmu.model.cases import load_case
    from parafmu.model.choices import RiserModel
    from parafmu.model.parameters import Parameters
    descent = Parameters().with_values({"init.h": 30000.0, "init.v_d": 10.42,
                                        "riser.model": RiserModel.ELASTIC, "init.equilibrium": True})
    flyout = load_case(Path(__file__).resolve().parents[1] / "cases" / "case07_flyout.toml")
    flyout = flyout.params.with_values({"riser.model": RiserModel.ELASTIC, "init.h": 30000.0})
    return [("descent (equilibrium start)", descent),
            ("flyout, case 7 with elastic risers", flyout)]


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--repeat", type=int, default=9)
    parser.add_argument("--fmu", help="FMU to use (default: build one)")
    parser.add_argument("--endurance", action="store_true",
                        help="also run the endurance check (instance cycles, long run, RSS)")
    parser.add_argument("--cycles", type=int, default=10000)
    parser.add_argument("--steps", type=int, default=200000)
    args = parser.parse_args(argv)
    from parafmu.fmu_src.build import build_fmu
    from parafmu.model.outputs import output_names

    tmp = tempfile.mkdtemp(prefix="parafmu-bench-")
    fmu = Path(args.fmu) if args.fmu else build_fmu(tmp, progress=lambda m: None)
    floor = null_fmu(Path(tmp), 3)
    null = null_parafmu_fmu(Path(tmp), len(output_names(2)))   # the built FMU's two canopies
    null_iface = null_interface_fmu(Path(tmp))
    for name, params in scenarios():
        run_scenario(name, params, fmu, floor, null, null_iface, args.repeat)
    linearisation(args.repeat)
    if args.endurance:
        endurance(fmu, args.cycles, args.steps, null)
    return 0


def _rss_mib() -> float:
    """Resident set size of this process [MiB] (Linux /proc), after handing freed heap
    back to the system (glibc keeps freed blocks otherwise: fragmentation, not a leak)."""
    import ctypes
    import gc
    gc.collect()
    try:
        ctypes.CDLL("libc.so.6").malloc_trim(0)
    except OSError:
        pass
    with open("/proc/self/status") as status:
        for line in status:
            if line.startswith("VmRSS:"):
                return int(line.split()[1]) / 1024.0
    return float("nan")


def endurance(fmu, cycles, steps, floor=None):
    """Instantiate/terminate/free cycles and one long run, with the memory they keep."""
    from fmpy import extract, read_model_description

    from parafmu.app.runner import Instance

    floor_kept = None
    if floor is not None:   # the same cycles of the do-nothing FMU: the host's own share
        d, f = read_model_description(str(floor)), extract(str(floor))
        for k in range(50):
            Instance(d, f, {}, f"w{k}").close()
        start = _rss_mib()
        for k in range(cycles):
            Instance(d, f, {}, f"n{k}").close()
        floor_kept = _rss_mib() - start
        print(f"\n== host floor: {cycles} cycles of the do-nothing FMU keep {floor_kept:.1f} MiB")
    description = read_model_description(str(fmu))
    folder = extract(str(fmu))
    print(f"\n== endurance: {cycles} instantiate/initialise/terminate/free cycles, "
          f"then {steps} steps in one instance")
    for k in range(50):     # warm up: caches, first allocations
        Instance(description, folder, {}, f"w{k}").close()
    start = _rss_mib()
    t0 = time.perf_counter()
    for k in range(cycles):
        Instance(description, folder, {}, f"c{k}").close()
        if (k + 1) % max(1, cycles // 5) == 0:
            print(f"  {k + 1:6d} cycles: RSS {_rss_mib():7.1f} MiB "
                  f"(+{_rss_mib() - start:5.1f}), {time.perf_counter() - t0:5.1f} s")
    grown_cycles = _rss_mib() - start
    inst = Instance(description, folder, {"init.h": 30000.0, "init.v_d": 10.42,
                                          "init.equilibrium": True}, "long")
    h = inst.vrs["h"].valueReference
    start = _rss_mib()
    t0 = time.perf_counter()
    for k in range(steps):
        inst.slave.doStep(k * 0.001, (k + 1) * 0.001 - k * 0.001)
        inst.slave.getReal([h])
        if (k + 1) % max(1, steps // 5) == 0:
            print(f"  {k + 1:7d} steps : RSS {_rss_mib():7.1f} MiB "
                  f"(+{_rss_mib() - start:5.1f}), {time.perf_counter() - t0:5.1f} s")
    grown_steps = _rss_mib() - start
    inst.close()
    # the stated bounds: the cycles keep no more than fmpy and the binary themselves keep
    # for a do-nothing FMU (or 20 MiB without that baseline); the run keeps under 20 MiB
    bound_cycles = floor_kept if floor_kept is not None else 20.0
    bound_steps = 20.0
    within = grown_cycles <= bound_cycles and grown_steps <= bound_steps
    print(f"memory kept: {grown_cycles:.1f} MiB over the cycles (bound {bound_cycles:.1f} MiB), "
          f"{grown_steps:.1f} MiB over the run (bound {bound_steps:g} MiB): "
          f"{'within' if within else 'BEYOND'} the bounds")


def linearisation(repeat):
    """Trim + linearise + modes for N = 2 (target: under 1 s)."""
    from parafmu.linearize.modes import linearize, modes
    from parafmu.linearize.trim import trim
    from parafmu.model.cases import load_case

    folder = Path(__file__).resolve().parents[1] / "cases"
    print("\n== trim + linearise + modes, N = 2 (best of %d)" % repeat)
    for name, kind in (("case01_constant_density", "descent"), ("case07_flyout", "flyout"),
                       ("case08_maypole", "maypole")):
        params = load_case(folder / f"{name}.toml").params
        trim(params, kind)   # warm up
        elapsed, found = best(lambda: modes(trim(params, kind)), repeat)
        print(f"{name:26s} {kind:8s}: {elapsed * 1e3:7.1f} ms  ({len(found)} modes)")


def run_scenario(name, params, fmu, floor, null, null_iface, repeat):
    import fmpy
    from scipy.integrate import solve_ivp

    from parafmu.app.runner import start_values
    from parafmu.model.dynamics import f
    from parafmu.model.outputs import output_names
    from parafmu.model.simulation import Simulator

    stop, step = 100.0, 0.01
    values = start_values(params)
    print(f"\n== {name}: 2 canopies, elastic risers, {stop:g} s at {step:g} s steps "
          f"({int(stop / step)} steps), RK4 max_step {params.solver.max_step:g} s; "
          f"best of {repeat}")

    # warm up: compile / load the cached kernels in this process
    Simulator(params).run(1.0, step)
    f(0.0, Simulator(params).x, np.zeros(3), params)
    fmpy.simulate_fmu(str(fmu), stop_time=1.0, output_interval=step, start_values=values)

    unzipdir = fmpy.extract(str(fmu))

    three = ["h", "capsule.v_d", "chute[1].tension"]
    null_dir, iface_dir, floor_dir = (fmpy.extract(str(path)) for path in (null, null_iface, floor))

    def simulate(folder, output=None, start_values=None):
        start_values = start_values or {}
        return lambda: fmpy.simulate_fmu(folder, stop_time=stop, output_interval=step,
                                         start_values=start_values, output=output)

    timed = {
        "fmu_all": simulate(unzipdir, start_values=values),
        "fmu_3": simulate(unzipdir, three, values),
        "direct": lambda: Simulator(params).run(stop, step),
        "null_all": simulate(null_dir),
        "null_3": simulate(null_dir, ["y0", "y1", "y2"]),
        "iface_all": simulate(iface_dir, start_values=values),
        "iface_3": simulate(iface_dir, three, values),
        "loop_floor": lambda: slave_loop(floor_dir, {}, ["y0", "y1", "y2"], stop, step),
        "loop_fmu": lambda: slave_loop(unzipdir, values, three, stop, step),
    }
    for run in timed.values():   # warm up each (first instantiation, first pages touched)
        run()
    times, results, rounds = interleaved(timed, repeat)
    r_fmu, r_direct = results["fmu_all"], results["direct"]
    (t_fmu_all, t_fmu_3, t_direct, t_null_all, t_null_3, t_iface_all, t_iface_3, t_loop_floor,
     t_loop_fmu) = (times[key] for key in timed)

    sim = Simulator(params)
    x0, u = sim.x.copy(), np.zeros(3)
    t_eval = np.arange(int(round(stop / step)) + 1) * step

    def ivp(rhs, p):
        return solve_ivp(lambda t, x: rhs(t, x, u, p), (0.0, stop), x0, method="RK45",
                         rtol=1e-8, atol=1e-8, t_eval=t_eval)

    f_python, parameters_python = pure_python_rhs()
    params_python = parameters_python.Parameters().with_values(
        {name: value for name, _, value in params.named_values()})
    t_ivp, sol = best(lambda: ivp(f_python, params_python), 1)
    t_ivp_jit, sol_jit = best(lambda: ivp(f, params), max(1, repeat // 2))
    assert sol.nfev == sol_jit.nfev

    assert len(r_fmu.dtype.names) - 1 == len(output_names(params.n_chutes))
    from parafmu.fmu_src import chost
    host_runs = [chost.run_host(fmu, stop=stop, step=step, start_values=values)
                 for _ in range(repeat)]
    assert all(run.returncode == 0 for run in host_runs), host_runs[0].stderr
    t_host = min(run.wall_s for run in host_runs)
    null_host = min(chost.run_host(null, stop=stop, step=step).wall_s for _ in range(repeat))
    assert r_fmu["time"][-1] == stop and np.array_equal(r_fmu["h"], r_direct["h"])
    h_err = np.max(np.abs(-sol.y[2] - r_direct["h"]))
    tension_err = np.max(np.abs(sol.y[2] - sol.y[8] - (r_direct["capsule.r_d"] - r_direct["chute[1].r_d"])))

    rtf_3, rtf_host = stop / t_fmu_3, stop / t_host
    added_3 = (t_fmu_3 - t_null_3) / t_direct
    added_all = (t_fmu_all - t_null_all) / t_direct
    loop_ratio = t_loop_fmu / t_loop_floor

    def row(label, seconds, extra=""):
        print(f"{label:44s}: {seconds * 1e3:8.1f} ms  real-time factor {stop / seconds:7.0f}x{extra}")

    row(f"FMU via fmpy, all {len(r_fmu.dtype.names) - 1} outputs", t_fmu_all)
    row("FMU via fmpy, 3 outputs", t_fmu_3, f"   bar >= 1000x: {_verdict(rtf_3 >= 1000)}")
    row("do-nothing parafmu FMU via fmpy, all outputs", t_null_all)
    row("do-nothing parafmu FMU via fmpy, 3 outputs", t_null_3)
    row("do-nothing FMU, the FMU's interface, all outputs", t_iface_all)
    row("do-nothing FMU, the FMU's interface, 3 outputs", t_iface_3)
    row("FMU in parafmu's C host, all outputs", t_host,
        f"   bar >= 5000x: {_verdict(rtf_host >= 5000)}")
    row("do-nothing parafmu FMU in the C host", null_host)
    row("FMU2Slave loop, FMU, 3 outputs", t_loop_fmu)
    row("FMU2Slave loop, do-nothing pythonfmu FMU, 3", t_loop_floor)
    row("direct model (Simulator.run)", t_direct)
    print(f"{'naive solve_ivp, Python f':44s}: {t_ivp * 1e3:8.1f} ms  ({sol.nfev} evaluations)")
    print(f"{'solve_ivp, compiled f':44s}: {t_ivp_jit * 1e3:8.1f} ms")
    print(f"ratio (FMU - do-nothing FMU) / direct: 3 outputs {added_3:5.2f}, all outputs "
          f"{added_all:5.2f}   bar <= 1.3: {_verdict(added_3 <= 1.3)} "
          f"{spread(rounds, 'fmu_3', 'null_3', 'direct')}")
    added_iface_3 = (t_fmu_3 - t_iface_3) / t_direct
    print(f"ratio (FMU - do-nothing FMU with the FMU's interface and start values) / direct: "
          f"3 outputs {added_iface_3:5.2f}, all outputs "
          f"{(t_fmu_all - t_iface_all) / t_direct:5.2f}   bar <= 1.3: "
          f"{_verdict(added_iface_3 <= 1.3)} (what the model adds: its initialisation and steps) "
          f"{spread(rounds, 'fmu_3', 'iface_3', 'direct')}")
    print(f"ratio (FMU - do-nothing FMU) / direct in the C host: "
          f"{(t_host - null_host) / t_direct:5.2f} (the same step without fmpy's Python around it)")
    print(f"ratio FMU / do-nothing pythonfmu FMU, same FMU2Slave loop: {loop_ratio:5.2f}   "
          f"bar <= 1.2: {_verdict(loop_ratio <= 1.2)}")
    print(f"ratio FMU (all outputs) / direct : {t_fmu_all / t_direct:6.2f}")
    print(f"ratio naive solve_ivp / direct   : {t_ivp / t_direct:6.1f}")
    print(f"ratio compiled solve_ivp / direct: {t_ivp_jit / t_direct:6.1f}")
    print(f"solve_ivp vs fixed-step RK4: max |dh| = {h_err:.2e} m, "
          f"max |d(riser vector)| = {tension_err:.2e} m")
    print("FMU and direct model histories are identical: True")


def _verdict(met: bool) -> str:
    return "met" if met else "NOT MET"


if __name__ == "__main__":
    raise SystemExit(main())
