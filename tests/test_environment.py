"""Atmosphere and wind against independent values."""

import math

import numpy as np
import pytest
from ambiance import Atmosphere

from parafmu.model.atmosphere import density, us1976
from parafmu.model.parameters import G, Parameters, pack
from parafmu.model.wind import wind_at

ALTITUDES = [0.0, 500.0, 1524.0, 3000.0, 5000.0, 8000.0, 11000.0, 12500.0, 15000.0,
             17500.0, 20000.0]


@pytest.mark.parametrize("h", ALTITUDES)
def test_us1976_density_matches_ambiance(h):
    assert us1976(h)[0] == pytest.approx(Atmosphere(h).density[0], rel=1e-4)


@pytest.mark.parametrize("h", ALTITUDES)
def test_us1976_temperature_and_pressure_match_ambiance(h):
    rho, temp, press = us1976(h)
    atm = Atmosphere(h)
    assert temp == pytest.approx(atm.temperature[0], rel=1e-5)
    assert press == pytest.approx(atm.pressure[0], rel=1e-4)


def test_us1976_sea_level_is_the_standard():
    rho, temp, press = us1976(0.0)
    assert (temp, press) == (288.15, 101325.0)
    assert rho == pytest.approx(1.2250, abs=5e-5)


def test_exponential_model_is_appendix_b():
    a, b = 0.002377 * 515.3788184, 0.0000299 / 0.3048
    h = 5000 * 0.3048
    # A e^(-B h) at 5,000 ft is the appendix's 2.05e-3 slug/ft3 to its three digits
    assert density(1, h, 0.0, a, b) / 515.3788184 == pytest.approx(2.05e-3, abs=5e-6)
    assert density(0, h, 1.1, a, b) == 1.1


def _glob(**windfield):
    p = Parameters().with_values({f"windfield.{k}": v for k, v in windfield.items()})
    return pack(p)


def test_wind_is_field_plus_input_with_step_shear():
    glob, _, profile = _glob(n=1.0, e=2.0, shear_time=5.0, shear_n=10.0, shear_d=-3.0)
    u = np.array([0.5, 0.0, 0.25])
    assert wind_at(4.999, 100.0, u, glob, profile) == (1.5, 2.0, 0.25)
    assert wind_at(5.0, 100.0, u, glob, profile) == (11.5, 2.0, -2.75)


def test_wind_profile_is_linear_in_altitude_and_held_outside():
    glob, _, profile = _glob(profile=((0.0, 0.0, 0.0, 0.0), (1000.0, 10.0, -4.0, 2.0),
                                      (2000.0, 10.0, 0.0, 0.0)))
    u = np.zeros(3)
    assert wind_at(0.0, 250.0, u, glob, profile) == pytest.approx((2.5, -1.0, 0.5))
    assert wind_at(0.0, 1500.0, u, glob, profile) == pytest.approx((10.0, -2.0, 1.0))
    assert wind_at(0.0, -10.0, u, glob, profile) == (0.0, 0.0, 0.0)
    assert wind_at(0.0, 9000.0, u, glob, profile) == (10.0, 0.0, 0.0)
