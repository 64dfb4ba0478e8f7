"""Dryden turbulence through the FMU's wind inputs: the FMU follows the direct model
driven by the same wind history, the generator is seeded, and output error's
corrected bounds widen on the residuals turbulence leaves."""

import dataclasses
from pathlib import Path

import numpy as np
import pytest

from parafmu.identify import identify, read_noise
from parafmu.identify.noise import Sensor
from parafmu.identify.synthetic import _streams, add_noise, truth_run, turbulence_input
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
    sim = Simulator(wind_case.params, wind=(wind["wind.n"][0], wind["wind.e"][0],
                                            wind["wind.d"][0]))
    east = [sim.y[sim.names.index("chute[1].r_e")]]
    for k in range(1, len(wind)):
        sim.step(wind_case.step)
        sim.set_wind((wind["wind.n"][k], wind["wind.e"][k], wind["wind.d"][k]))
        east.append(sim.y[sim.names.index("chute[1].r_e")])
    still = Simulator(wind_case.params).run(wind_case.stop_time, wind_case.step)
    moved = np.max(np.abs(run["chute[1].r_e"] - still["chute[1].r_e"]))
    assert moved > 1.0                      # the turbulence moves the canopy by metres
    # measured: 5e-13 m of a 4 m displacement (round-off)
    assert np.max(np.abs(run["chute[1].r_e"] - np.array(east))) < 1e-9


def test_streams_are_seeded_and_independent():
    a_noise, a_turb = _streams(5)
    b_noise, b_turb = _streams(5)
    assert a_noise.standard_normal() == b_noise.standard_normal()
    assert a_turb.standard_normal() == b_turb.standard_normal()
    assert _streams(5)[0].standard_normal() != _streams(5)[1].standard_normal()


def test_corrected_bounds_widen_under_turbulence(wind_case, fmu):
    case = dataclasses.replace(wind_case, stop_time=45.0)
    sensors = read_noise(EXAMPLES / "noise_drop06.toml") + [Sensor("chute[1].tension", 50.0,
                                                                    50.0)]
    noise_rng, turb_rng = _streams(3)
    run = truth_run(case, fmu, turbulence_input(case, 0.05, turb_rng))
    est = identify(add_noise(run, sensors, case.step, noise_rng), case, FREE, start="case")
    assert est.converged
    # measured: corrected / white 1.5, 1.6 and 1.4 (white residuals: 0.9 .. 1.1)
    assert np.all(est.std / est.crb > 1.3), est.std / est.crb
