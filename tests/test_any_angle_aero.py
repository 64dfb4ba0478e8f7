"""Aerodynamics at any angle of attack (wind definition, linear law): the linear law
inside ``aero.linear_limit``, the resultant along the relative wind C_A·(cos α, sin α)
from 3× it; a fast sideways drop against a drag-only point mass (C_D = C_A)."""

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from parafmu.model.aerodynamics import beyond_linear
from parafmu.model.parameters import ParameterError, Parameters
from parafmu.model.simulation import Simulator

DROP = {"init.h": 3000.0, "init.v_e": 50.0, "init.v_d": 10.0}


def point_mass_drop(params, times):
    """A point mass of the system's mass with the canopies' drag q·S·C_A along the
    relative wind (still air, constant density), integrated to 1e-12: (East, Down)
    displacement and the Down velocity at ``times``."""
    m = params.total_mass
    area = sum(c.reference_area for c in params.chutes)
    k = 0.5 * params.atmosphere.rho0 * area * params.chutes[0].CA / m
    g = params.environment.gravity

    def motion(_, y):
        speed = math.hypot(y[2], y[3])
        return [y[2], y[3], -k * speed * y[2], g - k * speed * y[3]]

    sol = solve_ivp(motion, (0.0, times[-1]), [0.0, 0.0, DROP["init.v_e"], DROP["init.v_d"]],
                    method="DOP853", rtol=1e-12, atol=1e-12, t_eval=times)
    return sol.y[0], sol.y[1], sol.y[3]


@pytest.mark.parametrize("limit_deg, drift_bar, fall_bar", [
    # the default: the linear law's second-order terms (1 - cos 20 deg = 6 % on C_A) act
    # while the flow turns through the linear range
    (20.0, 1e-3, 5e-3),
    # a 1 deg linear range: the resultant nearly everywhere, the point mass itself
    (1.0, 2e-6, 2e-5),
])
def test_locked_drop_never_climbs_and_follows_the_drag_only_point_mass(limit_deg, drift_bar,
                                                                       fall_bar):
    """The issue's drop (50 m/s East, 10 m/s down, locked risers): the old law climbed
    13.9 m in 2.2 s and drifted 12 m; now the altitude only falls and the drift and the
    fall are the drag-only point mass's."""
    params = Parameters().with_values({**DROP, "riser.model": "locked",
                                       "aero.linear_limit": math.radians(limit_deg)})
    r = Simulator(params).run(20.0, 0.01)
    east, down, v_down = point_mass_drop(params, r["time"])
    assert np.all(np.diff(r["h"]) < 0.0)
    assert abs(r["capsule.r_e"][-1] - east[-1]) <= drift_bar * east[-1]      # 27.5 m
    fallen = DROP["init.h"] - r["h"]
    assert np.max(np.abs(fallen - down)) <= fall_bar * down[-1]             # 202 m
    assert r["capsule.v_d"][-1] == pytest.approx(v_down[-1], rel=1e-6)


def test_rigid_drop_dissipates_energy_and_reaches_the_same_terminal_speed():
    """Rigid risers: the heavy capsule swings up under the canopies that the flow slows
    first (physics of the model: the capsule has no drag), but the aerodynamic force
    never adds energy, and the descent settles at the point mass's terminal speed."""
    params = Parameters().with_values({**DROP, "riser.model": "rigid"})
    r = Simulator(params).run(100.0, 0.01)
    masses = [params.capsule.mass] + [c.mass for c in params.chutes]
    bodies = ["capsule", "chute[1]", "chute[2]"]
    g = params.environment.gravity
    energy = sum(m * (0.5 * (r[f"{b}.v_n"] ** 2 + r[f"{b}.v_e"] ** 2 + r[f"{b}.v_d"] ** 2)
                      - g * r[f"{b}.r_d"]) for m, b in zip(masses, bodies))
    assert np.max(np.diff(energy)) < 0.0
    area = sum(c.reference_area for c in params.chutes)
    v_term = math.sqrt(2.0 * params.total_mass * g
                       / (params.atmosphere.rho0 * area * params.chutes[0].CA))
    assert r["capsule.v_d"][-1] == pytest.approx(v_term, rel=1e-3)
    # the swing decays (about tenfold in 20 s): compare two 10 s windows 40 s apart

    def envelope(start):
        return np.max(np.abs(r["capsule.v_e"][(r["time"] >= start) & (r["time"] < start + 10)]))
    assert envelope(80.0) <= envelope(40.0) / 50.0


@pytest.mark.parametrize("alpha_deg", [0.0, 3.0, 9.999])
def test_inside_the_linear_range_the_law_is_unchanged(alpha_deg):
    limit = math.radians(10.0)   # any limit: the function takes it
    assert beyond_linear(0.85, 0.1234, math.radians(alpha_deg), 0.85, limit) == (0.85, 0.1234)


@pytest.mark.parametrize("alpha_deg", [30.0, 45.0, 79.0, 120.0, 180.0])
def test_from_three_limits_on_it_is_the_drag_resultant(alpha_deg):
    alpha = math.radians(alpha_deg)
    c_axial, c_normal = beyond_linear(0.85, 0.85 * alpha, alpha, 0.85, math.radians(10.0))
    assert c_axial == pytest.approx(0.85 * math.cos(alpha), abs=1e-15)
    assert c_normal == pytest.approx(0.85 * math.sin(alpha), abs=1e-15)


def test_the_blend_is_continuous_and_bounded():
    limit = math.radians(10.0)
    alphas = np.linspace(0.0, math.pi, 20001)
    values = np.array([beyond_linear(0.85, 0.85 * a, a, 0.85, limit) for a in alphas])
    assert np.max(np.abs(np.diff(values, axis=0))) < 1e-3          # no jump anywhere
    assert np.max(np.abs(values)) <= max(0.85, 0.85 * 3 * limit) + 1e-12   # bounded


@pytest.mark.parametrize("value", [0.0, math.radians(0.5), math.radians(61.0), -0.1, math.nan])
def test_linear_limit_out_of_range_is_refused_by_name(value):
    with pytest.raises(ParameterError, match=r"aero\.linear_limit"):
        Parameters().with_values({"aero.linear_limit": value})
