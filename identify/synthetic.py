"""Synthetic drop tests: a case run through the FMU, sampled by noisy sensors.

A test is made in three steps, each usable alone:

1. :func:`turbulence_input` (optional): a Dryden wind history (:mod:`.dryden`) along
   the canopy's path, its altitude and airspeed taken from a run of the direct model
   without turbulence; one seeded stream.
2. :func:`truth_run`: the case through the built FMU with fmpy (the turbulence fed
   through the ``wind.n|e|d`` inputs, on top of the case's own wind field), every
   output at every communication step.
3. :func:`add_noise`: each sensor of the noise file samples its signal at t = k/rate
   and adds its bias and Gaussian white noise of its σ; a second seeded stream.

:func:`simulate_test` does all three from one seed (the two streams are spawned from
it: the same seed gives the same test, with or without turbulence the same noise).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..model.interface import INPUT_NAMES, fmu_values
from ..model.outputs import output_names
from .data import TestData
from .noise import Sensor, sample_every


def seed_streams(seed: int) -> tuple[np.random.Generator, np.random.Generator]:
    """(noise stream, turbulence stream) of a seed: the two independent generators
    :func:`simulate_test` spawns from it, for a test made step by step."""
    noise, turbulence = np.random.SeedSequence(int(seed)).spawn(2)
    return np.random.default_rng(noise), np.random.default_rng(turbulence)


def path_of(params, stop_time: float, step: float) -> tuple:
    """(time, altitude [m], airspeed [m/s]) of canopy 1 on the step grid of a run of
    the direct model without turbulence: the path a Dryden field is laid along."""
    from ..model.simulation import Simulator
    table = Simulator(params).run(stop_time, step)
    wind = params.windfield
    vrel = np.hypot(np.hypot(table["chute[1].v_n"] - wind.n, table["chute[1].v_e"] - wind.e),
                    table["chute[1].v_d"] - wind.d)
    return np.asarray(table["time"]), -np.asarray(table["chute[1].r_d"]), vrel


def turbulence_input(case, sigma_w: float, rng) -> np.ndarray:
    """The ``wind.*`` input history of a Dryden field of vertical intensity ``sigma_w``
    [m/s] along the path of canopy 1 (from a direct run without turbulence), as
    fmpy's input array (``time`` and ``wind.n|e|d``, one row per step)."""
    from .dryden import dryden_wind
    time, altitude, vrel = path_of(case.params, case.stop_time, case.step)
    wind = dryden_wind(time, altitude, vrel, sigma_w, rng)
    signal = np.zeros(len(time), dtype=[("time", float)] + [(n, float) for n in INPUT_NAMES])
    signal["time"] = time
    for k, name in enumerate(INPUT_NAMES):
        signal[name] = wind[:, k]
    return signal


def held_inputs(signal) -> np.ndarray:
    """The rows (N, E, D) [m/s] of an fmpy input array as the inputs held over each
    step, for :meth:`parafmu.model.simulation.Simulator.run_inputs` (the last row,
    at the end, is held over no step)."""
    return np.column_stack([signal[name] for name in INPUT_NAMES])[:-1]


def truth_run(case, fmu, wind=None) -> np.ndarray:
    """The case through the FMU at ``fmu`` (every output, every step), with the
    ``wind.*`` input history ``wind`` (fmpy input array) or none."""
    import fmpy
    names = [n for n, _, _ in output_names(case.params.n_chutes)]
    return fmpy.simulate_fmu(str(fmu), start_time=0.0, stop_time=case.stop_time,
                             output_interval=case.step, start_values=fmu_values(case.params),
                             input=wind, output=names)


def add_noise(run, sensors: list[Sensor], step: float, rng, source: str = "synthetic") -> TestData:
    """Sample ``run`` (a structured array with ``time`` and the outputs on the step
    grid) with the sensors; NaN where a sensor has no sample.

    Raises
    ------
    parafmu.identify.noise.NoiseError
        A sensor whose sample interval is no whole number of ``step``.
    """
    time = np.asarray(run["time"], float)
    signals = {}
    for sensor in sensors:
        every = sample_every(sensor, step)
        values = np.full(len(time), np.nan)
        # samples at the grid points k·every (t = k / rate)
        index = np.arange(0, len(time), every)
        truth = np.asarray(run[sensor.signal], float)[index]
        values[index] = truth + sensor.bias + sensor.sigma * rng.standard_normal(len(index))
        signals[sensor.signal] = values
    rows = np.zeros(len(time), bool)
    for values in signals.values():
        rows |= np.isfinite(values)
    return TestData(time[rows], {n: v[rows] for n, v in signals.items()}, source)


def simulate_test(case, sensors: list[Sensor], seed: int, *, turbulence: float = 0.0,
                  fmu=None) -> TestData:
    """A synthetic drop test of a case.

    Parameters
    ----------
    case : parafmu.model.cases.Case
        The case (its parameters are the truth; run to its stop time at its step).
    sensors : list of Sensor
        The noise file's sensors (:func:`parafmu.identify.read_noise`).
    seed : int
        Seed of the noise and turbulence streams.
    turbulence : float
        Dryden vertical intensity σ_w [m/s] (0: none).
    fmu : path, optional
        The FMU to run (default: build one into ``dist/chutes<N>``).

    Returns
    -------
    TestData
        The sampled signals (rows where some sensor samples).

    Raises
    ------
    ValueError
        A sensor of an output the case holds at zero (a point capsule's attitude:
        :func:`parafmu.identify.capsule.signal_problem`).
    """
    from .capsule import signal_problem
    for sensor in sensors:
        problem = signal_problem(case.params, sensor.signal)
        if problem:
            raise ValueError(f"sensor {sensor.signal}: {problem}")
    noise_rng, turbulence_rng = seed_streams(seed)
    wind = turbulence_input(case, turbulence, turbulence_rng) if turbulence else None
    if fmu is None:   # as parafmu run does (identify may not import app: layers go down)
        from ..fmu_src.build import build_fmu
        n = case.params.n_chutes
        fmu = build_fmu(Path("dist") / f"chutes{n}", chutes=n, progress=lambda _: None)
    run = truth_run(case, Path(fmu), wind)
    return add_noise(run, sensors, case.step, noise_rng, f"{case.id} seed {seed}")
