"""Any planet: ``environment.gravity`` against closed forms (Mars, Titan), its range,
and Earth's default unchanged."""

import math

import numpy as np
import pytest

from parafmu.model.parameters import ParameterError, Parameters
from parafmu.model.simulation import Simulator

MARS, TITAN = 3.72076, 1.352


@pytest.mark.parametrize("gravity, rho", [(MARS, 0.0081), (TITAN, 5.4), (9.80665, 1.225)])
def test_terminal_descent_in_constant_density_matches_the_closed_form(gravity, rho):
    """Locked risers in constant density from the terminal speed: the descent rate stays
    V = sqrt(2 m g / (rho S C_A)) and h = h0 - V t (closed form, written here)."""
    params = Parameters().with_values({
        "environment.gravity": gravity, "atmosphere.model": "constant",
        "atmosphere.rho0": rho, "riser.model": "locked", "init.h": 8000.0})
    area = sum(c.reference_area for c in params.chutes)
    v_term = math.sqrt(2.0 * params.total_mass * gravity / (rho * area * params.chutes[0].CA))
    sim = Simulator(params.with_values({"init.v_d": v_term, "init.equilibrium": True}))
    r = sim.run(20.0, 0.1)
    assert np.max(np.abs(r["capsule.v_d"] - v_term)) <= 1e-9 * v_term
    assert np.max(np.abs(r["h"] - (8000.0 - v_term * r["time"]))) <= 1e-8 * 8000.0
    assert np.max(np.abs(r["capsule.a_d"])) <= 1e-9 * gravity


def test_free_fall_without_drag_accelerates_at_the_planets_gravity():
    """Tiny canopies in the thinnest air: the capsule falls at g (drag below 1e-12 g)."""
    params = Parameters().with_values({
        "environment.gravity": MARS, "chute[1].area": 1e-3, "chute[2].area": 1e-3,
        "atmosphere.model": "constant", "atmosphere.rho0": 1e-6,
        "riser.model": "locked", "init.h": 5000.0, "init.v_d": 0.0})
    r = Simulator(params).run(1.0, 0.1)
    assert r["capsule.a_d"][-1] == pytest.approx(MARS, rel=1e-9)
    assert r["capsule.v_d"][-1] == pytest.approx(MARS * 1.0, rel=1e-9)
    assert r["h"][-1] == pytest.approx(5000.0 - 0.5 * MARS, rel=1e-12)


@pytest.mark.parametrize("value", [-9.8, -1e-9, 31.0, math.inf, math.nan])
def test_gravity_out_of_range_is_refused_by_name(value):
    with pytest.raises(ParameterError, match=r"environment\.gravity"):
        Parameters().with_values({"environment.gravity": value})


def test_earth_is_the_default_and_none_is_allowed():
    assert Parameters().environment.gravity == 9.80665
    assert Parameters().with_values({"environment.gravity": 0.0}).environment.gravity == 0.0
