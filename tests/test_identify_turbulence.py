"""Dryden turbulence through the FMU's wind inputs: the FMU follows the direct model
driven by the same wind history, the generator is seeded, output error's corrected
bounds widen on the residuals turbulence leaves, and the bounds from the model with
the turbulence's intensity (process_noise) cover the truth."""

import dataclasses
import multiprocessing
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np
import pytest

from parafmu.identify import identify, read_noise
from parafmu.identify.noise import Sensor
from parafmu.identify.dryden import dryden_wind, dryden_winds
from parafmu.identify.process_noise import measurement_noise
from parafmu.identify.synthetic import (add_noise, held_inputs, seed_streams, truth_run,
                                        turbulence_input)
from parafmu.model.simulation import Simulator

from conftest import wind_drop

EXAMPLES = Path(__file__).resolve().parents[1] / "identify" / "examples"
FREE = ["chute.CN_alpha", "chute.CN_alphadot", "chute.CA"]


@pytest.fixture(scope="module")
def wind_case():
    return wind_drop(20.0)


def test_fmu_with_turbulence_inputs_follows_the_direct_model(wind_case, fmu):
    wind = turbulence_input(wind_case, 0.5, np.random.default_rng(2))
    assert np.std(wind["wind.e"]) > 0.1
    run = truth_run(wind_case, fmu, wind)
    inputs = held_inputs(wind)
    direct = Simulator(wind_case.params, wind=inputs[0]).run_inputs(inputs, wind_case.step)
    still = Simulator(wind_case.params).run(wind_case.stop_time, wind_case.step)
    moved = np.max(np.abs(run["chute[1].r_e"] - still["chute[1].r_e"]))
    assert moved > 1.0                      # the turbulence moves the canopy by metres
    assert np.array_equal(direct["time"], run["time"])
    # every output, each read at the end of a step under that step's wind (measured:
    # 6e-13 m of a 4 m displacement, 5e-11 of a tension; angles away from +-pi)
    for name in direct.dtype.names[1:]:
        if name.endswith("prox_angle"):
            continue
        scale = max(1.0, np.max(np.abs(run[name])))
        assert np.max(np.abs(run[name] - direct[name])) < 1e-9 * scale, name


def test_run_inputs_without_wind_is_run(wind_case):
    steps = int(round(wind_case.stop_time / wind_case.step))
    a = Simulator(wind_case.params).run_inputs(np.zeros((steps, 3)), wind_case.step)
    b = Simulator(wind_case.params).run(wind_case.stop_time, wind_case.step)
    assert all(np.array_equal(a[n], b[n]) for n in b.dtype.names)
    with pytest.raises(ValueError, match=r"wind: a finite \(K, 3\) array"):
        Simulator(wind_case.params).run_inputs(np.full((3, 3), np.nan), 0.01)


def test_measurement_noise_from_first_differences():
    """White noise of sigma 0.3 on a swing of amplitude 5 and 10 s period sampled at
    50 Hz: half the mean square of the first differences is sigma^2 plus the swing's
    A^2 sin^2(pi dt / T) (= 0.0099 of it); the mean square would be 12.6."""
    dt = 0.02
    t = np.arange(0.0, 45.0, dt)
    v = 5.0 * np.sin(2 * np.pi * t / 10.0) + 0.3 * np.random.default_rng(7).standard_normal(len(t))
    expected = 0.09 + 25.0 * np.sin(np.pi * dt / 10.0) ** 2
    # sampling spread of a variance from 2250 differences: about 3 %
    assert measurement_noise({"s": v})["s"] == pytest.approx(expected, rel=0.1)


def test_many_dryden_histories_have_the_intensity_from_the_start():
    """dryden_winds: each axis's variance over 4000 histories is sigma^2 at every time,
    the start (stationary) and the end alike, above 2000 ft where the field is
    isotropic; a single history from the same filters has the same spectrum."""
    t = np.arange(0.0, 5.0, 0.01)
    winds = dryden_winds(t, 3000.0, 10.0, 0.4, np.random.default_rng(3), 4000)
    assert winds.shape == (4000, len(t), 3)
    for k in (0, len(t) - 1):
        # spread of a variance over 4000 samples: sqrt(2/4000) = 2.2 %
        assert np.allclose(winds[:, k].var(axis=0), 0.16, rtol=0.09)
    # one step's correlation: exp(-dt/tau) of the u filter, tau = 533.4 m / 10 m/s
    u0, u1 = winds[:, 0, 0], winds[:, 1, 0]
    assert np.corrcoef(u0, u1)[0, 1] == pytest.approx(np.exp(-0.01 / 53.34), abs=1e-4)
    single = dryden_wind(t, 3000.0, 10.0, 0.4, np.random.default_rng(3))
    assert single.shape == (len(t), 3) and np.all(np.isfinite(single))


def test_streams_are_seeded_and_independent():
    a_noise, a_turb = seed_streams(5)
    b_noise, b_turb = seed_streams(5)
    assert a_noise.standard_normal() == b_noise.standard_normal()
    assert a_turb.standard_normal() == b_turb.standard_normal()
    assert seed_streams(5)[0].standard_normal() != seed_streams(5)[1].standard_normal()


def test_corrected_bounds_widen_under_turbulence(wind_case, fmu):
    case = dataclasses.replace(wind_case, stop_time=45.0)
    sensors = read_noise(EXAMPLES / "noise_drop06.toml") + [Sensor("chute[1].tension", 50.0,
                                                                    50.0)]
    noise_rng, turb_rng = seed_streams(3)
    run = truth_run(case, fmu, turbulence_input(case, 0.05, turb_rng))
    est = identify(add_noise(run, sensors, case.step, noise_rng), case, FREE, start="case")
    assert est.converged
    # measured: corrected / white 1.5, 1.6 and 1.4 (white residuals: 0.9 .. 1.1)
    assert np.all(est.std / est.crb > 1.3), est.std / est.crb


#: What :func:`_turbulent_drop` works on, set before its processes are forked.
_DROPS: dict = {}


def _turbulent_drop(seed: int):
    """One turbulent drop of seed ``seed`` identified: (converged, bounds, values, std)."""
    case, fmu, sensors = _DROPS["case"], _DROPS["fmu"], _DROPS["sensors"]
    noise_rng, turb_rng = seed_streams(seed)
    run = truth_run(case, fmu, turbulence_input(case, 0.1, turb_rng))
    est = identify(add_noise(run, sensors, case.step, noise_rng), case, FREE, start="case",
                   turbulence=0.1)
    return est.converged, est.bounds, est.values, est.std


@pytest.mark.slow
def test_bounds_under_turbulence_cover_the_truth(wind_case, fmu):
    """30 turbulent drops (sigma_w = 0.1 m/s) through the FMU, identified with the
    turbulence's intensity given: the truth lies within 3 std of every estimate in at
    least 27 of 30 seeds, and the errors' RMS in std is near 1 (the bounds are
    honest). Measured: 30 of 30, RMS 1.27, 1.30, 1.08; the coloured-residual
    correction alone covered 2 of 10 (C_A off by up to 100 of its bounds)."""
    case = dataclasses.replace(wind_case, stop_time=45.0)
    truth = np.array([case.params.chutes[0].CN_alpha, case.params.chutes[0].CN_alphadot,
                      case.params.chutes[0].CA])
    sensors = read_noise(EXAMPLES / "noise_drop06.toml") + [Sensor("chute[1].tension", 50.0,
                                                                    50.0)]
    _DROPS.update(case=case, fmu=fmu, sensors=sensors)
    # two processes (forked: the drop's data are inherited, not sent): the seeds are
    # independent, and the tests run one at a time on a 2-core machine
    context = multiprocessing.get_context("fork")
    with ProcessPoolExecutor(max_workers=2, mp_context=context) as pool:
        drops = list(pool.map(_turbulent_drop, range(30)))
    z = []
    for seed, (converged, bounds, values, std) in enumerate(drops):
        assert converged and "turbulence of sigma_w = 0.1 m/s" in bounds, seed
        z.append((values - truth) / std)
    z = np.abs(np.array(z))
    assert np.sum(np.all(z < 3.0, axis=1)) >= 27, z
    rms = np.sqrt(np.mean(z ** 2, axis=0))
    assert np.all((0.5 < rms) & (rms < 2.0)), rms


def test_turbulence_option_is_checked(wind_case):
    test = add_noise(Simulator(wind_case.params).run(2.0, wind_case.step),
                     read_noise(EXAMPLES / "noise_drop06.toml"), wind_case.step,
                     np.random.default_rng(0))
    with pytest.raises(ValueError, match=r"turbulence = -0.1: accepted a finite sigma_w >= 0"):
        identify(test, wind_case, FREE, turbulence=-0.1)
    with pytest.raises(ValueError, match=r"method = 'oe'"):
        identify(test, wind_case, ["chute.CA"], method="ee", turbulence=0.1)
    with pytest.raises(ValueError, match=r"realisations = 1: accepted an integer >= 2"):
        identify(test, wind_case, FREE, turbulence=0.1, realisations=1)


def test_run_inputs_stops_at_the_ground_with_the_points_reached(wind_case):
    from parafmu.model.simulation import DomainError
    params = wind_case.params.with_values({"init.h": 30.0})
    full = None
    try:
        Simulator(params).run(20.0, wind_case.step)
    except DomainError as exc:
        full = exc.partial
    assert full is not None and len(full) < 2001       # the descent reaches the ground
    with pytest.raises(DomainError, match="the capsule would reach the ground") as info:
        Simulator(params).run_inputs(np.zeros((2000, 3)), wind_case.step)
    partial = info.value.partial
    # the same points as the constant-input run, up to the last good step
    assert len(partial) == len(full)
    assert np.array_equal(partial["h"], full["h"]) and partial["time"][-1] == full["time"][-1]
