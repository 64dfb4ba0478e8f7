"""Issue 12's wind-aerodynamics finding and the experiment-design helper.

The case-6 system with the physical (wind) aerodynamics, released at 13 deg: a light
canopy swings at about sqrt(g/L) whatever C_N_alpha is, so C_N_alpha shows mostly as
damping (through the swing's own contribution to alpha) beside C_N_alphadot, and the
two are not separable from the GPS, accelerometer and track data; a riser load cell
separates them."""

import dataclasses
import math
from pathlib import Path

import numpy as np
import pytest

from parafmu.identify import compare_designs, identify, read_noise
from parafmu.identify.noise import Sensor
from parafmu.identify.synthetic import add_noise, truth_run
from parafmu.model import load_case
from parafmu.model.simulation import Simulator

EXAMPLES = Path(__file__).resolve().parents[1] / "identify" / "examples"
FREE = ["chute.CN_alpha", "chute.CN_alphadot", "chute.CA"]
TRUTH = np.array([0.85, 0.304, 0.85])
WIND_RELEASE = {"aero.angle": 0, "aero.q_fixed": 0.0, "chute.init_flyout_rate": 0.0,
                "chute.init_flyout": math.radians(13.0)}
LOAD_CELL = Sensor("chute[1].tension", 50.0, 50.0)      # 50 N at 50 Hz


def _shared(changes, n=2):
    out = {}
    for key, value in changes.items():
        if key.startswith("chute."):
            out.update({f"chute[{i}].{key[6:]}": value for i in range(1, n + 1)})
        else:
            out[key] = value
    return out


@pytest.fixture(scope="module")
def wind_case():
    case = load_case(EXAMPLES / "drop06_pendulum.toml")
    return dataclasses.replace(case, params=case.params.with_values(_shared(WIND_RELEASE)))


@pytest.fixture(scope="module")
def sensors():
    return read_noise(EXAMPLES / "noise_drop06.toml")


def _swing_half_period(params) -> float:
    run = Simulator(params).run(45.0, 0.01)
    x = run["chute[1].r_e"] - run["capsule.r_e"]
    x = x - x[-1000:].mean()
    crossings = run["time"][np.flatnonzero(np.diff(np.sign(x)) != 0)]
    return float(np.mean(np.diff(crossings[:6])))


def test_a_light_canopy_swings_at_the_gravity_pendulum_frequency(wind_case):
    """SPEC 6: with wind aerodynamics omega_n -> sqrt(g/L_C), zeta -> V/(2 sqrt(g L_C))."""
    length = wind_case.params.chutes[0].riser_length
    omega = math.sqrt(9.80665 / length)
    zeta = 10.4 / (2 * math.sqrt(9.80665 * length))
    half = math.pi / (omega * math.sqrt(1 - zeta ** 2))      # 7.0 s
    measured = _swing_half_period(wind_case.params)
    assert measured == pytest.approx(half, rel=0.08)
    doubled = _swing_half_period(wind_case.params.with_values(
        {"chute[1].CN_alpha": 1.7, "chute[2].CN_alpha": 1.7}))
    assert abs(doubled / measured - 1) < 0.05     # geometric aero: 1/sqrt(2), 29 % shorter


def test_design_helper_flags_the_release_and_finds_a_design_within_5_percent(wind_case, sensors):
    designs = {"release 13 deg": {},
               "release 13 deg + riser load cell": {"sensors": sensors + [LOAD_CELL]},
               "gust 3 m/s East at 5 s": {"chute.init_flyout": 0.0, "windfield.shear_time": 5.0,
                                          "windfield.shear_e": 3.0}}
    ranked = {p.design: p for p in compare_designs(wind_case, FREE, designs, sensors)}
    release = ranked["release 13 deg"]
    # measured: CN_alpha 5.2 %, CN_alphadot 5.3 %, correlation +0.992
    assert np.all(release.relative[:2] > 0.04) and release.correlation[0, 1] > 0.98
    gust = ranked["gust 3 m/s East at 5 s"]
    assert np.all(gust.relative[:2] > 0.05) and gust.correlation[0, 1] > 0.98
    cell = ranked["release 13 deg + riser load cell"]
    # measured: CN_alpha 1.6 %, CN_alphadot 1.7 %, correlation +0.941
    assert np.all(cell.relative[:2] < 0.05) and abs(cell.correlation[0, 1]) < 0.95
    assert next(iter(compare_designs(wind_case, FREE, designs, sensors))).design == \
        "release 13 deg + riser load cell"


def test_identification_reports_the_poor_separation_and_the_load_cell_cures_it(
        wind_case, sensors, fmu):
    run = truth_run(wind_case, fmu)
    poor = identify(add_noise(run, sensors, wind_case.step, np.random.default_rng(1)),
                    wind_case, FREE, start="case")
    assert poor.converged
    assert poor.correlation[0, 1] > 0.95
    assert any("chute.CN_alpha and chute.CN_alphadot are not separately identifiable" in w
               for w in poor.warnings)
    assert np.all(poor.std[:2] / TRUTH[:2] > 0.03)
    good = identify(add_noise(run, sensors + [LOAD_CELL], wind_case.step,
                              np.random.default_rng(1)), wind_case, FREE, start="case")
    assert good.converged and not [w for w in good.warnings if "identifiable" in w]
    # equation error cannot see this canopy's small alpha through the kinematics' noise
    # (R2 0.04 measured): the automatic start keeps the case's C_N values, and converges
    lines = []
    auto = identify(add_noise(run, sensors + [LOAD_CELL], wind_case.step,
                              np.random.default_rng(1)), wind_case, FREE, progress=lines.append)
    assert any("its C_N values are not used" in line for line in lines)
    assert auto.start[0] == 0.85 and auto.start[1] == 0.304 and auto.converged
    assert np.all(good.std[:2] / TRUTH[:2] < 0.05)
    assert np.all(np.abs(good.values - TRUTH) < 3 * good.std)
