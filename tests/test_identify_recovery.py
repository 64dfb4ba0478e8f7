"""Issue 12's proof on the case-6 damped pendulum (Appendix F, geometric aerodynamics
at fixed q): a 45 s drop swinging first to 13 deg, measured by capsule GPS velocity
(0.1 m/s, 10 Hz), accelerometers (0.05 m/s2, 50 Hz) and a canopy track (0.5 m, 10 Hz);
the truth is the case's C_N_alpha = 0.85, C_N_alphadot = 0.304, C_A = 0.85, run
through the built FMU once, the model identified is the direct one."""

from pathlib import Path

import numpy as np
import pytest

from parafmu.identify import identify, read_noise
from parafmu.identify.least_squares import equation_error
from parafmu.identify.synthetic import add_noise, truth_run
from parafmu.model import load_case

EXAMPLES = Path(__file__).resolve().parents[1] / "identify" / "examples"
FREE = ["chute.CN_alpha", "chute.CN_alphadot", "chute.CA"]
TRUTH = np.array([0.85, 0.304, 0.85])


@pytest.fixture(scope="module")
def drop(fmu):
    case = load_case(EXAMPLES / "drop06_pendulum.toml")
    sensors = read_noise(EXAMPLES / "noise_drop06.toml")
    return case, sensors, truth_run(case, fmu)


def test_the_swing_is_the_designed_one(drop):
    case, _, run = drop
    assert np.degrees(run["chute[1].flyout"].max()) == pytest.approx(13.0, abs=0.1)
    assert run["time"][-1] == pytest.approx(45.0)


def test_output_error_recovers_the_coefficients_within_2_percent_and_3_sigma(drop):
    case, sensors, run = drop
    test = add_noise(run, sensors, case.step, np.random.default_rng(12))
    est = identify(test, case, FREE, start="case", executor="serial")
    assert est.converged and est.iterations <= 10
    error = est.values - TRUTH
    assert np.all(np.abs(error) < 0.02 * TRUTH)
    assert np.all(np.abs(error) < 3 * est.std)
    relative = est.std / TRUTH
    # measured: CN_alpha 0.04-0.05 %, CN_alphadot 0.48-0.50 %, CA 0.0007 %
    assert relative[0] < 1e-3 and relative[1] < 1e-2 and relative[2] < 1e-4
    assert not [w for w in est.warnings if "identifiable" in w]
    # the estimated noise is the sensors' (the covariance estimated in the loop)
    for sensor in sensors:
        assert est.noise_std[sensor.signal] == pytest.approx(sensor.sigma, rel=0.1)


def test_equation_error_start_values_within_20_percent(drop):
    case, sensors, run = drop
    for seed in range(3):
        test = add_noise(run, sensors, case.step, np.random.default_rng(100 + seed))
        result = equation_error(test, case.params, FREE)
        got = np.array([result.values[n] for n in FREE])
        assert np.all(np.abs(got / TRUTH - 1) < 0.2), got
        assert result.normal_r2 > 0.9          # measured 0.96: the swing's force shows


@pytest.mark.slow
def test_over_30_seeds_the_bounds_are_honest_and_unbiased(drop):
    """The sample spread of the estimates lies within 0.5x..2x the mean corrected
    bound, and their mean within 1 % of the truth (measured in 3.5 to 8 s on the
    shared 2 cores: ratios 0.89, 0.98, 1.09; mean errors 2e-5, -9e-4, 4e-7)."""
    case, sensors, run = drop
    values, bounds = [], []
    for seed in range(30):
        test = add_noise(run, sensors, case.step, np.random.default_rng(seed))
        est = identify(test, case, FREE, start="case", executor="serial")
        assert est.converged
        values.append(est.values)
        bounds.append(est.std)
    values, bounds = np.array(values), np.array(bounds)
    ratio = values.std(axis=0, ddof=1) / bounds.mean(axis=0)
    assert np.all((0.5 < ratio) & (ratio < 2.0)), ratio
    assert np.all(np.abs(values.mean(axis=0) / TRUTH - 1) < 0.01)
