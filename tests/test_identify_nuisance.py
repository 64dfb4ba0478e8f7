"""Nuisance parameters: a wind profile along the descent and sensor biases, estimated
with the aerodynamics, recovered within their bounds."""

import dataclasses
from pathlib import Path

import numpy as np
import pytest

from parafmu.identify import identify, read_noise, wind_nuisance
from parafmu.identify.free import resolve
from parafmu.identify.noise import Sensor
from parafmu.identify.synthetic import add_noise
from parafmu.model.simulation import Simulator

from conftest import wind_drop

EXAMPLES = Path(__file__).resolve().parents[1] / "identify" / "examples"


@pytest.fixture(scope="module")
def wind_case():
    return wind_drop(30.0)


def test_a_wind_profile_and_a_bias_are_recovered_with_the_coefficients(wind_case):
    model, names = wind_nuisance(wind_case, rows=4, components="e")
    assert names == [f"windfield.profile[{k}].e" for k in (1, 2, 3, 4)]
    rows = model.params.windfield.profile
    true_wind = (1.5, -1.0, 2.0, 0.5)                      # East, m/s, bottom to top
    truth_params = dataclasses.replace(model.params, windfield=dataclasses.replace(
        model.params.windfield, profile=tuple((r[0], 0.0, w, 0.0)
                                              for r, w in zip(rows, true_wind))))
    run = Simulator(truth_params).run(wind_case.stop_time, wind_case.step)
    sensors = read_noise(EXAMPLES / "noise_drop06.toml") + [
        Sensor("chute[1].tension", 50.0, 50.0)]
    sensors = [dataclasses.replace(s, bias=0.02) if s.signal == "capsule.a_e" else s
               for s in sensors]
    test = add_noise(run, sensors, wind_case.step, np.random.default_rng(4))
    free = ["chute.CN_alpha", "chute.CN_alphadot", "bias.capsule.a_e"] + names
    est = identify(test, model, free, start="case")
    assert est.converged
    truth = np.array([0.85, 0.304, 0.02, *true_wind])
    assert np.all(np.abs(est.values - truth) < 3 * est.std), (est.values, est.std)
    assert np.all(est.std[3:] < 0.1)                      # the wind to better than 0.1 m/s


def test_table_cells_are_named_and_bounded(wind_case):
    model, names = wind_nuisance(wind_case, rows=2)
    (free,) = resolve(model.params, ["windfield.profile[2].n"])
    assert free.unit == "m/s" and (free.low, free.high) == (-300.0, 300.0)
    with pytest.raises(ValueError, match=r"windfield.profile\[3\].n: the case's "
                                         r"windfield.profile has 2 rows"):
        resolve(model.params, ["windfield.profile[3].n"])
    with pytest.raises(ValueError, match="has a wind profile of its own"):
        wind_nuisance(model)
